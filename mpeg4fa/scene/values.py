"""Field value types of the scene graph that are not numpy arrays or Python scalars: :class:`SourcePos`
(where a node or value was read) and :class:`SFImage`.  A module of its own so that the node-spec table
(:mod:`.nodespec`) and the node classes (:mod:`.nodes`) both use them without importing each other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SourcePos:
    """A 1-based position in a text source."""

    source: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.source}:{self.line}:{self.col}"


@dataclass(eq=False)
class SFImage:
    """SFImage value: width, height, components (1..4) and ``pixels`` (width*height,) int64."""

    width: int
    height: int
    components: int
    pixels: np.ndarray

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, SFImage) and (self.width, self.height, self.components)
                == (other.width, other.height, other.components) and np.array_equal(self.pixels, other.pixels))
