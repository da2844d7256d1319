"""Quality measures of animations: lip-sync (closure, protrusion, smoothness) on FAP curves and meshes."""

from __future__ import annotations

from .alignment import boundary_errors, closure_recall
from .articulation import articulation_summary, mesh_articulation
from .lipsync import (calibrate_jaw_gain, closure_calibration, interval_frames, jerk, lip_vertices, lipsync_quality, mesh_lip_gap,
                      mesh_quality, range_violations, turning_points)

__all__ = ["lipsync_quality", "mesh_quality", "mesh_lip_gap", "lip_vertices", "calibrate_jaw_gain", "closure_calibration",
           "interval_frames", "turning_points", "jerk", "range_violations", "boundary_errors", "closure_recall",
           "mesh_articulation", "articulation_summary"]
