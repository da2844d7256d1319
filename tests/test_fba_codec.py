"""FBA bitstream codec (MPEG4-FBA.md §7, DECISIONS.md D15): worked examples, bytes derived by hand from §7,
round trips (hypothesis), D15.9 emulation prevention."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpeg4fa.fap import FapStream
from mpeg4fa.fba import BitstreamError, FbaInfo, encode_fba, iter_fba, read_fba, write_fba
from mpeg4fa.fba.arith import adapt, adaptive, decode_segment, encode_segment
from mpeg4fa.fba.bits import BitReader
from mpeg4fa.fba.tables import decoded_fps, default_bounds, high_bound

START = "00000000000000000000000110111010"      # 0x000001BA
END = "00000000000000000000000110110001"        # 0x000001B1


def to_bytes(bits: str) -> bytes:
    bits = bits.replace(" ", "")
    assert len(bits) % 8 == 0, len(bits)
    return int(bits, 2).to_bytes(len(bits) // 8, "big")


def groups(*, g2: str | None = None) -> str:
    """The 10 group fields: marker 1 and type 0 for every group, except group 2 (FAPs 3..18) given as
    its mask bits (type 1)."""
    out = "100"                                   # group 1 (FAPs 1-2): none
    out += "101" + g2 if g2 is not None else "100"
    return out + "100" * 8


# ------------------------------------------------------------------------------------ D15 worked example

def test_d15_frame_rate_1000_1001():
    assert decoded_fps(29, 15, 1) == pytest.approx(29.907592407592, abs=1e-12)
    assert decoded_fps(29, 15, 1) == (29 + 15 / 16) * 1000 / 1001
    assert decoded_fps(25, 0, 0) == 25.0


def test_d15_default_alphabets():
    imax, imin, pmax, pmin = default_bounds(4)
    assert (imax[3], imin[3]) == (270, -270)        # ±⌈1080/60⌉·60 / 4
    assert imax[63] == 180                          # ⌈680/60⌉·60 = 720, / 4
    assert (pmax[3], pmin[3]) == (90, -90)          # inter ±360 / 4
    assert default_bounds(8)[0][3] == 135
    assert default_bounds(0)[0][3] == 1080           # fap_quant 0: no division
    assert high_bound(0) == 63 and high_bound(4) == 16 and high_bound(2) == 32


# Hand derivation (§7.7) of the intra segment for FAP 3, fap_quant 4, symbol 300 of 541 (uniform):
#   range 65536: high = 65536·241//541 - 1 = 29193, low = 65536·240//541 = 29073
#   shifts: both < HALF -> 0; both >= HALF -> 1 (x4: 25378/25619 -> ... ); < HALF -> 0 (x2);
#   then twice Q1 <= low, high < Q3 (2 opposite bits pending); stop at low 4352, high 35327.
#   flush: opposite 3, low < Q1 -> 0 then 111.   Bits: 0 1 1 1 0 0 | 0 1 1 1
SEG_300_OF_541 = "0111000111"
# Inter segment for FAP 3, difference +1 in a fresh ±90 model (181 symbols, symbol 91):
#   high = 65536·90//181 - 1 = 32585, low = 65536·89//181 = 32224
#   shifts: 0, then 1 five times (HALF subtracted), stop at low 30720, high 53887.
#   flush: opposite 1, low >= Q1 -> 1 then 0.   Bits: 0 11111 | 10
SEG_91_OF_181 = "01111110"

HEADER_29_97 = "1" + "01" + "1" + "00011101" + "1111" + "1" + "0"   # intra, FAPs, rate 29 + 15/16, ×1000/1001


def _example_bits() -> str:
    plane0 = HEADER_29_97 + "0" + "00100" + groups(g2="1" + "0" * 15) + "0" + "0" + "0000" + SEG_300_OF_541
    plane1 = "0" + "01" + "1" + "0011" + SEG_91_OF_181          # inter, skip 3 (frame 4)
    bits = START + plane0 + plane1
    bits += "1" * (-len(bits) % 8)
    return bits + END


def test_decoder_hand_derived_bytes():
    s = read_fba(to_bytes(_example_bits()))
    assert s.fps == (29 + 15 / 16) * 1000 / 1001
    assert s.frame_numbers.tolist() == [0, 4]
    assert s.mask.sum(axis=1).tolist() == [1, 1] and s.mask[:, 2].all()
    assert s.values[:, 2].tolist() == [480.0, 496.0]     # q = 300 - 270 = 30 -> 30·4·4; then +1·16


def test_encoder_hand_derived_bytes():
    fps = (29 + 15 / 16) * 1000 / 1001
    s = FapStream.empty(2, fps=fps)
    s.frame_numbers = np.array([0, 4])
    s.set_fap(3, np.array([480.0, 496.0]))
    data, rec = encode_fba(s, quant=4, intra_every=100)
    assert data == to_bytes(_example_bits())
    assert rec == s


def test_d15_alphabet_defaults_once():
    """A later intra plane with fap_quant 8 and no new bounds: FAP 3's alphabet is ±135 (per_intra) or still
    ±270 (once, VIS-DEC).  The same q = 30 is sent both ways: symbol 165 of 271, or symbol 300 of 541
    (SEG_300_OF_541, derived by hand above); either gives 30·4·8 = 960."""
    out = bytearray()
    encode_segment(out, [271], [165])
    seg_271 = "".join(map(str, out))
    plane0 = HEADER_29_97 + "0" + "00100" + groups(g2="1" + "0" * 15) + "000000" + SEG_300_OF_541

    def stream(seg: str) -> bytes:
        plane1 = HEADER_29_97 + "0" + "01000" + groups(g2="1" + "0" * 15) + "000000" + seg
        bits = START + plane0 + plane1
        return to_bytes(bits + "1" * (-len(bits) % 8) + END)

    assert read_fba(stream(seg_271)).values[:, 2].tolist() == [480.0, 960.0]
    assert read_fba(stream(SEG_300_OF_541), alphabet_defaults="once").values[:, 2].tolist() == [480.0, 960.0]
    # and the writer mirrors both modes
    s = FapStream.empty(2, fps=25)
    s.set_fap(3, np.array([480.0, 960.0]))
    for mode in ("per_intra", "once"):
        data, rec = encode_fba(s, quant=8, intra_every=1, alphabet_defaults=mode)
        assert read_fba(data, alphabet_defaults=mode) == rec


def test_d15_skip_frames():
    """Skips 0, 0, 2, 0 at 30 fps: frame numbers 0 1 4 5, times 0 1/30 4/30 5/30."""
    s = FapStream.empty(4, fps=30)
    s.frame_numbers = np.array([0, 1, 4, 5])
    s.set_fap(3, 0.0)
    r = read_fba(encode_fba(s)[0])
    assert r.fps == 30.0 and r.frame_numbers.tolist() == [0, 1, 4, 5]
    assert np.allclose(r.times, [0, 1 / 30, 4 / 30, 5 / 30])


def test_default_frame_rate_30():
    bits = START + "1" + "01" + "0" + "0" + "0" + "00100" + groups(g2="1" + "0" * 15) + "000000" + SEG_300_OF_541
    bits += "1" * (-len(bits) % 8) + END
    assert read_fba(to_bytes(bits)).fps == 30.0


# --------------------------------------------------------------------------------------- D15.9 stuffing

# fap_quant 0, FAP 3 = +1080 (symbol 2160 of 2161) and FAP 5 = +1860 (symbol 3720 of 3721), intra:
#   FAP 3: high = 65536//2161 - 1 = 29, low 0: 11 shifts of 0 (30·2^11 - 1 = 61439 >= HALF)
#   FAP 5: range 61440, high = 61440//3721 - 1 = 15, low 0: 12 shifts of 0 (16·2^12 - 1 = 65535)
#   23 zeros in a row: a 1 is stuffed after the 22nd; flush: opposite 1, low < Q1 -> 0 then 1.
#   The stuffed 1 lies within the last 14 bits of the 26-bit segment.
SEG_STUFFED = "0" * 22 + "1" + "0" + "01"


def _stuffed_bits() -> str:
    header = "1" + "01" + "1" + "00011001" + "0000" + "0" + "0" + "0"        # 25 fps
    plane = header + "00000" + groups(g2="1" + "0" + "1" + "0" * 13) + "000000" + SEG_STUFFED
    bits = START + plane
    return bits + "1" * (-len(bits) % 8) + END


def test_d15_9_stuffed_bit_in_last_14_bits_decoder():
    assert SEG_STUFFED.rfind("1", 0, 23) >= len(SEG_STUFFED) - 14
    s = read_fba(to_bytes(_stuffed_bits()))
    assert s.values[0, 2] == 1080.0 and s.values[0, 4] == 1860.0


def test_d15_9_stuffed_bit_in_last_14_bits_encoder():
    s = FapStream.empty(1, fps=25)
    s.set_fap(3, 1080.0)
    s.set_fap(5, 1860.0)
    data, rec = encode_fba(s, quant=0)
    assert data == to_bytes(_stuffed_bits())
    assert read_fba(data) == rec == s


def test_d15_9_zero_in_place_of_stuffed_bit_is_an_error():
    bits = _stuffed_bits()
    k = len(START) + bits[len(START):].index(SEG_STUFFED) + 22
    bad = bits[:k] + "0" + bits[k + 1:]
    with pytest.raises(BitstreamError, match="start-code emulation") as ei:
        read_fba(to_bytes(bad))
    assert ei.value.byte_offset == k // 8
    assert ei.value.location() == f"<bytes>:@{k // 8}"


def test_d15_9_rewind_exactly_14_bits():
    """Whatever follows a segment, the decoder ends 14 bits before where it read to."""
    out = bytearray()
    encode_segment(out, [541], [300])
    assert "".join(map(str, out)) == SEG_300_OF_541
    for tail in ("1" * 16, "01" * 8, "0" * 13 + "111"):
        bits = SEG_300_OF_541 + tail
        bits += "0" * (-len(bits) % 8)
        rd = BitReader(to_bytes(bits))
        syms: list[int] = []
        decode_segment(rd, [541], syms)
        assert syms == [300] and rd.tell() == len(SEG_300_OF_541)


# ------------------------------------------------------------------------------------ model adaptation

def test_adaptation_halves_at_max_frequency():
    r = adaptive(3)                                  # c = [3, 2, 1, 0]
    r = adapt(r, 0)                                  # f = [2, 1, 1]
    assert r.tolist() == [0, 1, 2, 4]
    r = np.array([0, 1, 2, 16383])                   # f (reversed order) = [1, 1, 16381], total = MAX
    r2 = adapt(r.copy(), 2)                          # halve: [1, 1, 8191] then f[s=2] (first entry) += 1
    assert r2.tolist() == [0, 2, 3, 8194]


def test_adaptive_segments_round_trip_through_halving():
    rng = np.random.default_rng(5)
    enc = [adaptive(5), adaptive(41)]
    dec = [adaptive(5), adaptive(41)]
    out = bytearray()
    syms = [[int(rng.choice(5, p=[.05, .1, .7, .1, .05])), int(rng.integers(18, 23))] for _ in range(9000)]
    for s in syms:
        encode_segment(out, enc, s)
    assert enc[0][-1] < 16383 and enc[1][-1] < 16383 and sum(enc[0].shape) > 0
    out += bytes(32)
    out += bytes(-len(out) % 8)
    rd = BitReader(np.packbits(np.frombuffer(bytes(out), np.uint8)).tobytes())
    for s in syms:
        got: list[int] = []
        decode_segment(rd, dec, got)
        assert got == s
    assert [d.tolist() for d in dec] == [e.tolist() for e in enc]


# ---------------------------------------------------------------------------------------- round trips

def _stream(T, seed, fap_ids=(3, 4, 5, 19, 31, 48, 52), fps=25.0) -> FapStream:
    rng = np.random.default_rng(seed)
    s = FapStream.empty(T, fps=fps)
    t = np.arange(T) / fps
    for k, f in enumerate(fap_ids):
        from mpeg4fa import spec
        amp = 0.4 * spec.fap(f).max_intra * spec.fap(f).quant_step
        s.set_fap(f, amp * np.sin(2 * np.pi * (0.7 + 0.3 * k) * t + rng.random()))
    return s


def test_write_fba_reconstructed_file(tmp_path):
    s = _stream(60, 1)
    s.mask[10:30, 0] = True
    s.viseme[10:30] = [4, 9, 50, 1]
    s.mask[20:40, 1] = True
    s.expression[20:40] = [1, 63, 6, 20, 1, 0]
    rec = write_fba(s, tmp_path / "x.fba", quant=2, reconstructed=tmp_path / "x.fap")
    from mpeg4fa.fap import read_fap
    back = read_fba(tmp_path / "x.fba")
    assert back == rec
    assert read_fap(tmp_path / "x.fap") == rec
    assert back.viseme[15].tolist() == [4, 9, 50, 1]
    assert back.expression[25].tolist() == [1, 63, 6, 20, 1, 0]    # 63, step 2: level 32 -> 64, kept in 0..63


def test_reconstruction_error_within_half_step():
    s = _stream(100, 2)
    for q in (1, 2, 5):
        _, rec = encode_fba(s, quant=q)
        from mpeg4fa import spec
        for f in (3, 4, 19, 48):
            step = spec.fap(f).quant_step * q
            err = np.abs(rec.values[:, f - 1] - s.values[:, f - 1]).max()
            assert err <= step / 2 + 1e-3, (f, q, err)


def test_iter_fba_chunks_equal_read(tmp_path):
    s = _stream(300, 3)
    write_fba(s, tmp_path / "a.fba")
    whole = read_fba(tmp_path / "a.fba")
    parts = list(iter_fba(tmp_path / "a.fba", chunk=7))
    assert len(parts) == 43
    assert FapStream.concatenate(parts) == whole
    with open(tmp_path / "a.fba", "rb") as f:
        assert FapStream.concatenate(list(iter_fba(f, chunk=50))) == whole
    assert read_fba(io.BytesIO((tmp_path / "a.fba").read_bytes())) == whole


def test_info_counts():
    s = _stream(75, 4)
    info = FbaInfo()
    data, _ = encode_fba(s, quant=1, intra_every=25)
    read_fba(data, info=info)
    assert info.planes == 75 and info.intra_planes == 3 and info.fap_quants == [1, 1, 1]
    assert info.bytes == len(data) and info.duration == 3.0
    assert info.bit_rate == pytest.approx(8 * len(data) / 3.0)


def test_new_bounds_sent_when_value_leaves_default_alphabet():
    s = FapStream.empty(2, fps=25)
    s.set_fap(3, np.array([7000.0, 7400.0]))          # default intra alphabet ±1080 steps of 4 (4320 MNS)
    info = FbaInfo()
    data, rec = encode_fba(s, quant=1)
    r = read_fba(data, info=info, range_check="default")
    assert info.new_bounds_planes >= 1
    assert r == rec and r.values[:, 2].tolist() == [7000.0, 7400.0]


frames = st.integers(1, 25)


@st.composite
def streams(draw):
    T = draw(frames)
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 31)))
    s = FapStream.empty(T, fps=draw(st.sampled_from([25.0, 30.0, 12.5, 30000 / 1001, 24.0])))
    s.frame_numbers = np.cumsum(rng.integers(1, draw(st.sampled_from([2, 3, 40])), T)) - 1
    n_masks = draw(st.integers(1, 3))
    masks = rng.random((n_masks, 68)) < draw(st.floats(0.0, 1.0))
    which = np.sort(rng.integers(0, n_masks, T))
    s.mask = masks[which]
    from mpeg4fa import spec
    lim = (1800 * spec.FAP_QUANT_STEP[1:]).astype(float)
    scale = draw(st.sampled_from([0.001, 0.05, 0.5]))
    v = rng.normal(size=(T, 68)) * lim * scale
    if draw(st.booleans()):
        v = np.cumsum(v * 0.2, axis=0)
    s.values = np.clip(v, -lim, lim).astype(np.float32)
    s.viseme = np.stack([rng.integers(0, 15, T), rng.integers(0, 15, T), rng.integers(0, 64, T),
                         rng.integers(0, 2, T)], 1).astype(np.int16)
    s.expression = np.stack([rng.integers(0, 7, T), rng.integers(0, 64, T), rng.integers(0, 7, T),
                             rng.integers(0, 64, T), rng.integers(0, 2, T), rng.integers(0, 2, T)], 1).astype(np.int16)
    return s


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams(), st.sampled_from([0, 1, 2, 3, 5, 8, 31]), st.integers(1, 12),
       st.sampled_from(["per_intra", "once"]))
def test_round_trip_property(s, quant, every, mode):
    """read_fba(encode_fba(s)) is exactly the reconstruction, for random streams (masks changing, gaps,
    FAP 1/2, values up to the bitstream limit), every quantiser, both alphabet modes (D15)."""
    data, rec = encode_fba(s, quant=quant, intra_every=every, alphabet_defaults=mode)
    assert read_fba(data, alphabet_defaults=mode) == rec
    assert rec.frame_numbers.tolist() == s.frame_numbers.tolist()
    assert np.array_equal(rec.mask, s.mask)
    if quant == 0:
        assert np.array_equal(rec.viseme[s.mask[:, 0]], s.viseme[s.mask[:, 0]])


# ------------------------------------------------------------------------------------- compiled kernel

def test_kernel_and_python_paths_agree(tmp_path):
    """The compiled inter-plane kernel (when built) gives exactly the pure-Python result, through model
    halving, intra planes, skips, FAP 1 planes (Python only) and a windowed file read."""
    from _support import optional
    from mpeg4fa.fba import _kernel

    if _kernel.load() is None:
        optional("kernel", _kernel.unavailable_reason() or "FBA kernel not built")
    s = _stream(1200, 9, fap_ids=(3, 4, 19, 48))
    s.frame_numbers = np.cumsum(np.where(np.arange(1200) % 50 == 7, 20, 1)) - 1
    s.mask[600:650, 0] = True
    s.viseme[600:650] = [2, 5, 30, 0]
    data, rec = encode_fba(s, quant=1, intra_every=1000)      # long inter runs: totals reach 16383
    fast = read_fba(data)
    slow = read_fba(data, kernel=False)
    assert fast == slow == rec
    p = tmp_path / "k.fba"
    p.write_bytes(data)
    assert FapStream.concatenate(list(iter_fba(p, chunk=100))) == rec


def test_kernel_stops_at_errors_like_python():
    from mpeg4fa.fba import _kernel

    if _kernel.load() is None:
        pytest.skip("FBA kernel not built")
    s = _stream(40, 10, fap_ids=(3, 4))
    data, _ = encode_fba(s, quant=1, intra_every=100)
    for cut in range(len(data) - 10, len(data)):
        errs = []
        for k in (True, False):
            try:
                read_fba(data[:cut], kernel=k)
                errs.append(None)
            except BitstreamError as e:
                errs.append((str(e), e.byte_offset))
        assert errs[0] == errs[1]


def test_model_halving_python_and_kernel():
    """16400 inter planes through one model: its total reaches MAX_FREQUENCY 16383 and is halved (§7.7)."""
    s = FapStream.empty(16400, fps=25)
    s.set_fap(3, np.where(np.arange(16400) % 3 == 0, 400.0, 404.0))
    data, rec = encode_fba(s, quant=1, intra_every=20000)
    assert read_fba(data, kernel=False) == rec
    assert read_fba(data) == rec


def test_d15_8_time_code_sets_the_frame_number():
    """A time code 0:00:02 on the third plane at 25 fps: frame 50; the next plane counts on (51)."""
    hdr = "1" + "01" + "1" + "00011001" + "0000" + "0"                 # intra, FAPs, 25 fps
    fields = "00100" + groups(g2="1" + "0" * 15) + "000000" + SEG_300_OF_541
    p0 = hdr + "0" + "0" + fields
    p1 = hdr + "0" + "0" + fields
    p2 = hdr + "1" + "00000" + "000000" + "1" + "000010" + "0" + fields   # time code h 0, m 0, marker, s 2
    p3 = "0" + "01" + "0" + SEG_91_OF_181
    bits = START + p0 + p1 + p2 + p3
    s = read_fba(to_bytes(bits + "1" * (-len(bits) % 8) + END))
    assert s.fps == 25.0 and s.frame_numbers.tolist() == [0, 1, 50, 51]
    assert s.values[:, 2].tolist() == [480.0, 480.0, 480.0, 496.0]


def test_encoder_kernel_gives_the_same_bytes():
    from mpeg4fa.fba import _kernel

    if _kernel.load() is None:
        pytest.skip("FBA kernel not built")
    for seed, q in ((11, 1), (12, 0), (13, 7)):
        s = _stream(400, seed, fap_ids=(3, 4, 19, 23, 48, 52, 63))
        s.mask[100:150, 1] = True
        s.expression[100:150] = [1, 40, 2, 20, 0, 0]
        a = encode_fba(s, quant=q, intra_every=200)
        b = encode_fba(s, quant=q, intra_every=200, kernel=False)
        assert a[0] == b[0] and a[1] == b[1]


def test_default_quant_codes_a_talking_head_under_2_kbit():
    """Issue 21's goal at the writers' default fap_quant (16): ~26 lip/jaw FAPs at 25 fps in <= 2 kbit/s, one
    intra plane per second; the largest error is half a step, QP_f * 16 / 2 (the §7.4 quantiser)."""
    from mpeg4fa import spec
    from mpeg4fa.cli.demo_cmd import FALLBACK_TIMINGS
    from mpeg4fa.fba.tables import DEFAULT_QUANT
    from mpeg4fa.speech import lipsync, parse_timings

    rows = [line.split() for line in FALLBACK_TIMINGS.splitlines()]
    text = "".join(f"{p} {float(a) + 1.4 * k:.2f} {float(b) + 1.4 * k:.2f}\n" for k in range(15) for p, a, b in rows)
    s = lipsync(parse_timings(text, "t.txt"), fps=25.0)
    moving = np.flatnonzero(s.mask[:, 2:].any(axis=0)) + 3
    assert DEFAULT_QUANT == 16 and 20 <= moving.size <= 30
    data, rec = encode_fba(s)
    assert read_fba(data) == rec
    assert 8 * len(data) / s.duration <= 2000
    for f in moving:
        err = np.abs(rec.values[:, f - 1] - s.values[:, f - 1]).max()
        assert err <= spec.fap(int(f)).quant_step * 16 / 2 + 1e-3, f
    fine, _ = encode_fba(s, quant=1)
    assert len(fine) > 1.8 * len(data)          # quant 1: the near-lossless stream, about twice the rate


def test_inter_bound_tables_are_sent_each_when_it_pays():
    """§7.6 lets an intra plane send the inter max and min tables separately.  FAP 3 rising +10 levels a frame
    (quant 1, QP 4) with drops of -290 levels: a fitted max table (m = 1: 60 instead of the default 360; 99
    symbols of alphabet 421 instead of 721 save ~76 bits, the table costs 18 markers + 5) pays; a fitted min
    table would be m = 5 (300 instead of 360: ~20 bits saved, less than its 23) and is not sent.  The flags
    follow the intra header (32 start + 18 + skip 1 + fap_quant 5 + groups 46 + gender + coding_type = bit
    104): 0 0 1 0."""
    v = (np.arange(100) % 30) * 40.0                  # +10 levels a frame, a drop of -290 levels every 30
    s = FapStream.empty(100, fps=25.0)
    s.set_fap(3, v)
    data, rec = encode_fba(s, quant=1, intra_every=100)
    assert read_fba(data) == rec
    assert np.allclose(rec.values[:, 2], v)
    bits = "".join(f"{b:08b}" for b in data)
    assert bits[104:108] == "0010"
