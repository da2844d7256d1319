"""Bridges to the rigs people use today (issue 24; docs/rigs.md): Apple ARKit's 52 blendshapes (Live Link
Face CSV, JSON), Meta/Oculus's 15 visemes (per-frame weights, Azure/Polly viseme timelines), Rhubarb Lip Sync's
mouth cues, and glTF with a named rig.

    >>> from mpeg4fa.rigs import load_rig, stream_to_curves, curves_to_stream
    >>> rig = load_rig("arkit")                       # facedefs/rigs/arkit.toml (+ a user file)
    >>> curves = stream_to_curves(stream, rig)        # FAPs -> 52 weights + 9 angles per frame
    >>> back = curves_to_stream(curves, rig, fps=25)  # weights -> FAPs (bounded least squares)
"""

from __future__ import annotations

import numpy as np

from ..fap.stream import FapStream
from .capture import Curves, parse_arkit_csv, parse_arkit_json, read_arkit, write_arkit_csv, write_weight_json
from .mapping import (ARKIT_ANGLES, ARKIT_NAMES, OCULUS_NAMES, RHUBARB_CUES, Cues, Rig, load_cues, load_rig)
from .solve import (angles_from_faps, effective_faps, faps_from_angles, faps_to_weights, stream_from_faps,
                    visemes_from_stream, weights_to_faps)

__all__ = ["ARKIT_NAMES", "ARKIT_ANGLES", "OCULUS_NAMES", "RHUBARB_CUES", "Rig", "Cues", "Curves", "load_rig",
           "load_cues", "stream_to_curves", "curves_to_stream", "faps_to_weights", "weights_to_faps",
           "effective_faps", "read_arkit", "parse_arkit_csv", "parse_arkit_json", "write_arkit_csv",
           "write_weight_json", "visemes_from_stream"]


def stream_to_curves(stream: FapStream, rig: Rig) -> Curves:
    """Per-frame rig weights of a FAP stream: ARKit (52 weights by bounded least squares, 9 angles from
    FAPs 48–50 and 23–26) or Oculus (15 viseme weights: FAP 1 where transmitted, else solved)."""
    faps = effective_faps(stream, highlevel=rig.name == "arkit")
    if rig.name == "oculus":
        w = visemes_from_stream(rig, stream)
        return Curves(stream.times, w, list(rig.shapes), np.ones(len(rig.shapes), bool), source=stream.source)
    w = faps_to_weights(rig, faps)
    ang = angles_from_faps(rig, faps)
    return Curves(stream.times, w, list(rig.shapes), np.ones(len(rig.shapes), bool), ang,
                  [a.name for a in rig.angles], np.ones(len(rig.angles), bool), source=stream.source)


def curves_to_stream(curves: Curves, rig: Rig, fps: float = 25.0, name: str = "mpeg4fa retarget",
                     highlevel: bool = False) -> FapStream:
    """A FAP stream at ``fps`` from rig weights: the FAPs solved from the weights (bounded least squares on
    the mapping); ARKit angle columns present in the file and not all 0 set the head and eye rotation FAPs
    (they win over the eyeLook shapes).  ``highlevel`` (Oculus): FAP 1 with the two strongest visemes instead
    of low-level FAPs."""
    if highlevel and rig.name == "oculus":
        st = stream_from_faps(np.zeros((curves.n_frames, 68)), curves.times, fps, name,
                              covered=np.zeros(68, bool), source=curves.source)
        ft = st.frame_numbers / fps
        w = np.stack([np.interp(ft, curves.times, curves.weights[:, k]) for k in range(curves.weights.shape[1])], 1)
        w[:, 0] = 0.0
        order = np.argsort(-w, axis=1, kind="stable")
        v1, v2 = order[:, 0], order[:, 1]
        w1, w2 = w[np.arange(len(w)), v1], w[np.arange(len(w)), v2]
        v2 = np.where(w2 > 0, v2, 0)
        # D5: v1 gets b/63, v2 (63 - b)/63; with no second viseme, v2 = 0 (none) carries the rest
        b = np.where(w2 > 0, 63.0 * w1 / np.maximum(w1 + w2, 1e-12), 63.0 * np.minimum(w1, 1.0))
        b = np.round(b)
        st.mask[:, 0] = True
        st.viseme[:, 0] = np.where(w1 > 0, v1, 0)
        st.viseme[:, 1] = v2
        st.viseme[:, 2] = b.astype(np.int16)
        return st
    faps = weights_to_faps(rig, curves.weights)
    covered = rig.covered.copy()
    if rig.name == "arkit" and curves.angle_names:
        present = curves.angles_present & np.any(curves.angles != 0, axis=0)
        faps_from_angles(rig, curves.angles, faps, present)
        for k, a in enumerate(rig.angles):
            if a.fap and present[k]:
                covered[a.fap - 1] = True
    return stream_from_faps(faps, curves.times, fps, name, covered=covered, source=curves.source)
