"""FAP streams: the :class:`FapStream` data model and ASCII ``.fap`` files (MPEG4-FBA.md §6.1, DECISIONS.md
D6, D10, D14).

Reading::

    >>> from mpeg4fa.fap import parse_fap
    >>> s = parse_fap("2.1 demo 25 1\\n" + "0 0 1" + " 0" * 65 + "\\n0 512\\n")
    >>> s.fps, s.n_frames, float(s.values[0, 2])
    (25.0, 1, 512.0)

- :func:`read_fap` / :func:`parse_fap`: a whole file -> FapStream (``stream.warnings`` holds Diagnostics);
- :func:`iter_fap`: FapStream chunks in O(chunk) memory;
- :func:`write_fap` (atomic) / :func:`format_fap`: canonical version-2.1 text, ``read(write(s)) == s``;
- :func:`check_values`: D10 checks for streams made in code;
- :func:`describe` / :func:`describe_text`: the summary ``mpeg4fa info X.fap`` prints.
"""

from __future__ import annotations

from .checks import check_values
from .describe import describe, describe_text
from .reader import BapFileError, iter_fap, parse_fap, read_fap
from .stream import FapStream
from .writer import format_fap, write_fap

__all__ = [
    "FapStream", "read_fap", "parse_fap", "iter_fap", "write_fap", "format_fap", "check_values", "describe",
    "describe_text", "BapFileError",
]
