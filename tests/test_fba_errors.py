"""FBA bitstream refusals (DECISIONS.md D15.2–D15.4): unsupported features name their byte offset; malformed
streams are ParseErrors at ``file:@OFFSET``; no partial output files; a short fuzz run over mutations of
valid streams (only mpeg4fa's error types)."""

from __future__ import annotations

import numpy as np
import pytest

from mpeg4fa.errors import Mpeg4faError, ParseError, UnsupportedError
from mpeg4fa.fap import FapStream
from mpeg4fa.fba import BitstreamError, BitstreamUnsupported, encode_fba, read_fba, write_fba

from test_fba_codec import END, START, groups, to_bytes, SEG_300_OF_541, _example_bits


def _plane(intra="1", pm="01", rest=None) -> str:
    hdr = intra + pm + ("1" + "00011001" + "0000" + "0" + "0" if intra == "1" else "") + "0"
    if rest is None:
        rest = "00100" + groups(g2="1" + "0" * 15) + "000000" + SEG_300_OF_541
    return hdr + rest


def _wrap(body: str) -> bytes:
    bits = START + body
    return to_bytes(bits + "1" * (-len(bits) % 8) + END)


def test_bap_plane_unsupported_with_offset():
    data = _wrap(_plane(pm="10"))
    with pytest.raises(BitstreamUnsupported, match="BAP planes") as ei:
        read_fba(data)
    assert isinstance(ei.value, UnsupportedError)
    assert ei.value.byte_offset == 4 and ei.value.location() == "<bytes>:@4"
    with pytest.raises(BitstreamUnsupported):
        read_fba(_wrap(_plane(pm="11")))


def test_dct_coding_type_unsupported_with_offset():
    rest = "00100" + groups(g2="1" + "0" * 15) + "0" + "1" + "0000"
    with pytest.raises(BitstreamUnsupported, match="DCT") as ei:
        read_fba(_wrap(_plane(rest=rest)))
    # coding_type is the 19 + 5 + 46 + 1 = 71st bit of the plane: bit 103 of the stream
    assert ei.value.bit_offset == 32 + 19 + 5 + 46 + 1
    assert ei.value.byte_offset == 12


def test_paramset_mask_zero():
    with pytest.raises(BitstreamError, match="fba_paramset_mask is 0") as ei:
        read_fba(_wrap(_plane(pm="00")))
    assert ei.value.byte_offset == 4


def test_bad_start_code():
    data = bytearray(_wrap(_plane()))
    data[3] = 0xB3
    with pytest.raises(BitstreamError, match="bad start code 0x000001B3") as ei:
        read_fba(bytes(data))
    assert ei.value.byte_offset == 0
    with pytest.raises(BitstreamError, match="empty stream"):
        read_fba(b"")


def test_missing_end_code_and_truncation():
    data = to_bytes(_example_bits())
    with pytest.raises(BitstreamError, match="missing end code"):
        read_fba(data[:-4])
    for cut in range(4, len(data) - 4):
        with pytest.raises(BitstreamError) as ei:
            read_fba(data[:cut])
        assert ei.value.byte_offset <= cut


def test_corrupt_arithmetic_data():
    # an inter viseme_select1 difference that leaves 0..14
    s = FapStream.empty(2, fps=25)
    s.mask[:, 0] = True
    s.viseme[:] = [[14, 0, 0, 0], [14, 0, 0, 0]]
    data, _ = encode_fba(s, quant=1, intra_every=10)
    bits = "".join(f"{b:08b}" for b in data)
    hits = 0
    for k in range(32, len(bits) - 32):
        bad = bits[:k] + ("1" if bits[k] == "0" else "0") + bits[k + 1:]
        try:
            read_fba(to_bytes(bad))
        except BitstreamError as e:
            hits += "corrupt" in str(e)
        except Mpeg4faError:
            pass
    assert hits > 0


def test_legacy_start_codes_accept_and_refuse():
    body = _plane()
    legacy = "0" * 23 + "100000001"            # 0x00000101
    bits = legacy + body
    data = to_bytes(bits + "1" * (-len(bits) % 8) + END)
    s = read_fba(data)
    assert s.values[0, 2] == 480.0
    assert any("legacy FBA object start code 0x00000101" in str(w) for w in s.warnings)
    with pytest.raises(BitstreamError, match="refused") as ei:
        read_fba(data, legacy_start_codes="refuse")
    assert ei.value.byte_offset == 0
    # a legacy plane start code 0x103 before the plane
    bits = START + "0" * 23 + "100000011" + body
    data = to_bytes(bits + "1" * (-len(bits) % 8) + END)
    assert read_fba(data).values[0, 2] == 480.0
    with pytest.raises(BitstreamError, match="legacy plane start code"):
        read_fba(data, legacy_start_codes="refuse")


def test_plane_start_code_and_padding_accepted():
    bits = START + "0" * 23 + "110111011" + _plane()   # 0x000001BB
    bits += ("0" + "1" * 7)[:-len(bits) % 8]             # next_start_code() style padding: 0 then 1s
    data = to_bytes(bits + END)
    assert read_fba(data).values[0, 2] == 480.0


def test_options_checked():
    with pytest.raises(Mpeg4faError, match="alphabet_defaults"):
        read_fba(b"", alphabet_defaults="never")
    with pytest.raises(Mpeg4faError, match="legacy_start_codes"):
        read_fba(b"", legacy_start_codes="maybe")
    with pytest.raises(Mpeg4faError, match="quant"):
        encode_fba(FapStream.empty(1), quant=32)


def test_no_partial_output(tmp_path):
    s = FapStream.empty(2, fps=25)
    s.set_fap(3, np.array([0.0, np.nan]))
    out = tmp_path / "bad.fba"
    with pytest.raises(Mpeg4faError):
        write_fba(s, out, reconstructed=tmp_path / "bad.fap")
    assert list(tmp_path.iterdir()) == []


def test_file_errors_name_the_file(tmp_path):
    p = tmp_path / "cut.fba"
    p.write_bytes(to_bytes(_example_bits())[:12])
    with pytest.raises(ParseError) as ei:
        read_fba(p)
    assert ei.value.location().startswith(f"{p}:@")


def test_fuzz_short():
    """Mutations of valid streams: every outcome is a FapStream or an mpeg4fa error."""
    from mpeg4fa.testing.fuzz_fba import mutate_and_read, seeds

    rng = np.random.default_rng(0)
    pool = seeds()
    n = 0
    for _ in range(1500):
        data = pool[int(rng.integers(len(pool)))]
        mutate_and_read(data, rng)
        n += 1
    assert n == 1500
