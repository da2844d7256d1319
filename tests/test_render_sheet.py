"""Contact sheet (issue 12): the extremes chosen from the documented ranges (D10), the sheet stream, the
tiled PNG.  Expected values are computed here from faps.csv's B and QP, not taken from the code."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa import spec
from mpeg4fa.render.sheet import CAPS, FRACTION, sheet_entries, sheet_extremes, sheet_stream
from mpeg4fa.testing.heads import synthetic_head


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) uint8 image."""
    return img[..., :3].astype(np.float64) @ [0.299, 0.587, 0.114]


def test_extremes_are_a_capped_half_of_the_documented_range():
    # open_jaw: unidirectional, B·QP = 4320 MNS -> half is 2160, capped at 512: positive only
    assert sheet_extremes(3) == (None, 512.0)
    # close_t_l_eyelid: ±1080 IRISD -> ±540 (half closed; IRISD is capped only at the full range)
    assert sheet_extremes(19) == (-540.0, 540.0)
    # stretch_l_cornerlip: ±1200 MW -> half is 600, capped at 256 (a quarter of MW0)
    assert sheet_extremes(6) == (-256.0, 256.0)
    # head_yaw: ±316200 AU -> capped at 40000 AU = 0.4 rad
    assert sheet_extremes(49) == (-40000.0, 40000.0)
    for n in range(3, 69):
        f = spec.fap(n)
        neg, pos = sheet_extremes(n)
        hi = f.max_intra * f.quant_step
        assert 0 < pos <= hi * FRACTION + 0.5 and pos <= CAPS[f.units]
        assert (neg is None) == f.unidirectional
        if neg is not None:
            assert neg == -pos


def test_sheet_stream_transmits_every_fap_with_one_extreme_per_frame():
    entries = sheet_entries(high_level=True)
    assert [e.number for e in entries[:66]] == list(range(3, 69))
    assert len(entries) == 66 + 14 + 6
    st, where = sheet_stream(entries)
    n_uni = sum(spec.fap(n).unidirectional for n in range(3, 69))
    n_ctx = sum(bool(e.context) for e in entries)
    assert n_ctx == 5                          # the tongue FAPs 43-47, each with its own open-mouth neutral
    assert st.n_frames == 1 + (2 * 66 - n_uni) + n_ctx + 20
    assert st.mask.all()                       # nothing held over between frames (D6 "hold")
    assert not st.values[0].any() and not st.viseme[0].any() and not st.expression[0].any()
    for e, (neg, pos, neutral) in zip(entries, where):
        if e.kind == "fap":
            ctx = dict(e.context)
            assert (neutral != 0) == bool(ctx)
            row = st.values[pos]
            assert sorted(np.flatnonzero(row).tolist()) == sorted([e.number - 1] + [f - 1 for f in ctx])
            assert row[e.number - 1] == e.values[1]
            for frame in (neutral, neg, pos):
                if frame:      # the context in every cell of the block, its neutral one included
                    assert all(st.values[frame, f - 1] == v for f, v in ctx.items())
            if ctx:
                assert st.values[neutral, e.number - 1] == 0 and ctx[3] > 0     # the jaw opens the mouth
            if neg is not None:
                assert st.values[neg, e.number - 1] == -e.values[1]
        elif e.kind == "viseme":
            assert st.viseme[pos].tolist() == [e.number, 0, 63, 0] and not st.values[pos].any()
        else:
            assert st.expression[pos].tolist() == [e.number, 63, 0, 0, 0, 0]


def test_compose_sheet_tiles_and_labels(tmp_path):
    import imageio.v3 as iio

    from mpeg4fa.render.sheet import compose_sheet

    entries = sheet_entries(faps=[3, 4, 49])
    st, where = sheet_stream(entries)
    jaw, yaw = np.zeros(st.n_frames), np.zeros(st.n_frames)
    jaw[where[0][1]] = 1.0
    yaw[where[2][0]], yaw[where[2][1]] = -0.5, 0.5
    anim = synthetic_head(jaw, yaw)
    cell = 64
    img = compose_sheet(anim, entries, where, tmp_path / "s.png", cell=cell, columns=2, crop=False)
    label_h = max(14, cell // 8)
    assert img.shape == (2 * (cell + label_h), 2 * 3 * cell, 3)
    assert (iio.imread(tmp_path / "s.png") == img).all()
    # open_jaw block: no negative cell (blank), positive cell has more dark mouth pixels than neutral
    y = label_h
    neg, neu, pos = (img[y:y + cell, k * cell:(k + 1) * cell] for k in range(3))
    assert (neg[:, 1:] == 235).all()  # column 0 is the block separator
    dark = lambda im: int((luma(im) < 60).sum())  # noqa: E731
    assert dark(pos) > dark(neu)
    # head_yaw block (second row, first column): the three cells differ
    y2 = cell + 2 * label_h
    cells = [img[y2:y2 + cell, k * cell:(k + 1) * cell].astype(int) for k in range(3)]
    assert np.abs(cells[0] - cells[1]).mean() > 1 and np.abs(cells[2] - cells[1]).mean() > 1
    # labels: dark text pixels in each label strip
    assert (img[:label_h, :3 * cell].max(axis=2) < 80).sum() > 20
