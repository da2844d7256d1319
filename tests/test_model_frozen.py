"""Issue 17: a FaceModel is immutable once built (read-only arrays, tuples, frozen compiled tables), the decoder's
plans are cached by mpeg4fa.animate (weakly per model, not in the model), and mpeg4fa.model imports nothing of
mpeg4fa.animate."""

from __future__ import annotations

import ast
import dataclasses
import gc
import weakref
from pathlib import Path

import numpy as np
import pytest

import mpeg4fa
from mpeg4fa import decode
from mpeg4fa.animate import deform_frame, plan as _plan
from mpeg4fa.fap.stream import FapStream
from mpeg4fa.model import CoordTargets, FaceModel
from mpeg4fa.testing.faces import synthetic_face


def _model() -> FaceModel:
    return FaceModel.from_scene(synthetic_face(200, faps=(3, 4, 19), region=0.5))


def test_a_built_model_refuses_changes():
    model = _model()
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.source = "x"
    with pytest.raises(ValueError, match="read-only"):
        model.coords[0].neutral[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        model.feature_points[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        model.meshes[0].faces[0, 0] = 0
    with pytest.raises((TypeError, AttributeError)):
        model.meshes.append(model.meshes[0])
    with pytest.raises(TypeError):
        model.fapu["ES0"] = 1.0


def test_compiled_tables_are_a_frozen_dataclass_of_readonly_arrays():
    ct = _model().targets[0]
    assert isinstance(ct, CoordTargets) and len(ct) == 12          # 3 FAPs x 4 intervals
    with pytest.raises(dataclasses.FrozenInstanceError):
        ct.lo = np.zeros(12)
    for name in ("table", "entry", "interval", "fap_id", "select", "lo", "hi", "first", "last", "channels"):
        a = getattr(ct, name)
        assert isinstance(a, np.ndarray) and not a.flags.writeable and a.shape[0] == 12, name
    assert ct.channels.shape == (12, 2)
    assert isinstance(ct.indices, tuple) and isinstance(ct.disp, tuple) and isinstance(ct.names, tuple)
    assert not ct.indices[0].flags.writeable and not ct.disp[0].flags.writeable


def test_plans_live_in_animate_keyed_weakly_by_the_model():
    model = _model()
    decode(model, FapStream.empty(3))
    assert not any(isinstance(k, tuple) and k and k[0] == "plan" for k in model._cache)
    plan = _plan.plan_for(model)
    assert plan is _plan.plan_for(model) and plan.model is model
    assert _plan.plan_for(model, beyond="clamp") is not plan
    ref = weakref.ref(model)
    n = len(_plan._PLANS)
    del model, plan
    gc.collect()
    assert ref() is None and len(_plan._PLANS) <= n - 1              # the plans went with their model (others may too)


def test_deform_is_the_animate_function_and_the_model_method_agrees():
    model = _model()
    a = model.deform({3: 300, 19: -200})
    b = deform_frame(model, {3: 300, 19: -200})
    for p, q in zip(a, b):
        np.testing.assert_array_equal(p, q)


def test_mpeg4fa_model_does_not_import_mpeg4fa_animate():
    folder = Path(mpeg4fa.__file__).parent / "model"
    for path in sorted(folder.glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                mod = ("." * node.level) + (node.module or "")
                assert "animate" not in mod, f"{path.name}:{node.lineno} imports {mod}"
            elif isinstance(node, ast.Import):
                assert not any("animate" in a.name for a in node.names), f"{path.name}:{node.lineno}"
