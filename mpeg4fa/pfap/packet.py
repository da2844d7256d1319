"""PFAP packets: the RTP header (RFC 3550) and the PFAP payload, bit-exact (docs/pfap.md).

Fields are packed MSB first, with no alignment between them, after the 12-byte RTP header; the last byte is
padded with zero bits.  :func:`encode` writes a :class:`Packet`, :func:`decode` reads one and raises
:class:`PfapError` (a :class:`~mpeg4fa.errors.ParseError` positioned at the byte offset) for anything that is
not a well-formed PFAP packet: too short, RTP version other than 2, an unknown recovery type or descriptor,
a phoneme id outside the mapping table, an absurd duration, bytes after the padding.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from ..errors import ParseError

#: the phoneme mapping table: PFAP phoneme id -> IPA name (the names of ``facedefs/phonemes.toml`` in file
#: order, then the Spanish additions of ``phonemes_es.toml``).  Ids 59..127 are unassigned.  Frozen: an id
#: never changes meaning (docs/pfap.md §4).
PHONEMES: tuple[str, ...] = (
    "_", "p", "b", "m", "f", "v", "θ", "ð", "t", "d", "ɾ", "n", "l", "əl", "s", "z", "ʃ", "ʒ", "tʃ", "dʒ",
    "k", "ɡ", "ŋ", "x", "ç", "h", "ʔ", "ɹ", "j", "w", "i", "ɪ", "e", "ɛ", "æ", "ɑ", "ɒ", "ʌ", "ə", "ɚ",
    "ɔ", "o", "ʊ", "u", "eɪ", "aɪ", "aʊ", "ɔɪ", "oʊ", "ɪə", "ɛə", "ʊə", "a", "β", "ɣ", "ʝ", "ʎ", "ɲ", "r")
PHONEME_ID = {name: i for i, name in enumerate(PHONEMES)}
PAUSE_ID = 0

RTP_VERSION = 2
DEFAULT_PAYLOAD_TYPE = 96
#: RTP timestamp clock: 1000 Hz, one tick per millisecond
CLOCK_RATE = 1000
HEADER_BYTES = 12
#: the largest datagram a receiver accepts (an Ethernet MTU less the IPv4 and UDP headers)
MAX_PACKET_BYTES = 1472

RECOVERY_NONE, RECOVERY_DYNAMIC, RECOVERY_COMPLETE = 0, 1, 2
RECOVERY_NAMES = ("none", "dynamic", "complete")
NEXT_END, NEXT_PHONEME, NEXT_FAP = 0, 1, 2
CURVE_STEP, CURVE_LINEAR, CURVE_SMOOTH = 0, 1, 2
CURVE_NAMES = ("step", "linear", "smooth")

#: FAP numbers a FAP descriptor may carry: low-level 3..68, and 69..74 the six expressions from joy
FIRST_FAP, LAST_LOWLEVEL, LAST_FAP = 3, 68, 74
EXPRESSION_FAPS = range(69, 75)
#: amplitude range of a low-level FAP (12-bit two's complement) and of an expression (6 bits)
AMP_MIN, AMP_MAX, EXPR_MAX = -2048, 2047, 63
MAX_DURATION_MS = 2047          # 11 bits
#: a non-pause phoneme longer than this is refused as absurd (a pause may last up to MAX_DURATION_MS)
MAX_PHONEME_MS = 1000
DELAY_UNIT_MS, MAX_DELAY = 10, 255           # 8 bits
TRANSITION_UNIT_MS, MAX_TRANSITION = 20, 63  # 6 bits
MAX_AGO_MS = 4095                            # 12 bits
MAX_DEPTH = 15                               # 4 bits
MAX_DYNAMIC, MAX_COMPLETE = 63, 72           # count fields: 6 and 7 bits


def quant_step(fap: int) -> int:
    """The unit of a FAP descriptor's amplitude: the FAP's quantisation step (``spec/faps.csv`` quant_step, the
    FBA bitstream's with fap_quant 1; 1 for the expressions 69..74).  amplitude code × step = FAP units."""
    return _steps()[fap] if fap <= LAST_LOWLEVEL else 1


@functools.lru_cache(maxsize=1)
def _steps() -> dict[int, int]:
    from .. import spec

    return {f.id: int(f.quant_step) for f in spec.faps() if f.id > 2}


class PfapError(ParseError):
    """A malformed PFAP packet (``source:@BYTE: error: ...``); ``reason`` is a short key for the receiver's
    counters: truncated, version, payload_type, descriptor, recovery, phoneme, duration, stress, fap,
    amplitude, curve, order, depth, trailing, oversize."""

    def __init__(self, msg: str, reason: str, bit_offset: int = 0, source: str = "<packet>") -> None:
        super().__init__(msg, source=source, byte_offset=max(0, bit_offset) // 8)
        self.reason = reason

    def location(self) -> str:
        return f"{self.source}:@{self.byte_offset}"


@dataclass(frozen=True)
class RtpHeader:
    """RFC 3550 fixed header (no CSRC list, no extension, no padding): payload type 96..127 (dynamic),
    sequence number 0..65535, timestamp 0..2³²−1 in ms (CLOCK_RATE), SSRC 0..2³²−1, marker (the first
    packet of an utterance)."""

    seq: int
    timestamp: int
    ssrc: int
    payload_type: int = DEFAULT_PAYLOAD_TYPE
    marker: bool = False


@dataclass(frozen=True)
class PhonemeDesc:
    """A phoneme descriptor: ``phoneme`` id in :data:`PHONEMES` (7 bits), ``duration_ms`` 1..2047 (11 bits;
    a non-pause phoneme at most MAX_PHONEME_MS), ``stress`` 0 none / 1 primary / 2 secondary (2 bits),
    ``f0`` average in units of 2 Hz, 0 = unvoiced or unknown (8 bits: 2..510 Hz)."""

    phoneme: int
    duration_ms: int
    stress: int = 0
    f0: int = 0


@dataclass(frozen=True)
class FapDesc:
    """A FAP descriptor: ``fap`` 3..74 (7 bits; 69..74 = the expressions joy, sadness, anger, fear, disgust,
    surprise), ``amplitude`` the target value (12-bit signed, in the FAP's quantisation steps
    (:func:`quant_step`) for 3..68; 0..63 intensity for 69..74), ``delay`` ×10 ms after its anchor (8 bits), ``transition`` ×20 ms to reach the target (6 bits),
    ``curve`` 0 step / 1 linear / 2 smooth (2 bits)."""

    fap: int
    amplitude: int
    delay: int = 0
    transition: int = 0
    curve: int = CURVE_SMOOTH


@dataclass(frozen=True)
class RecoveredFap:
    """A dynamic-recovery entry: a FAP descriptor of the packet ``age`` (1..depth) sequence numbers back,
    starting ``ago_ms`` (0..4095) before this packet's timestamp."""

    age: int
    ago_ms: int
    fap: int
    amplitude: int
    transition: int = 0
    curve: int = CURVE_SMOOTH


@dataclass(frozen=True)
class Packet:
    """One PFAP packet.  ``descriptors``: PhonemeDesc / FapDesc in stream order (a FapDesc anchors at the
    start of the PhonemeDesc before it, or at the timestamp); ``recovery`` 0/1/2; ``depth`` n of dynamic
    recovery; ``dynamic``: RecoveredFap entries; ``complete``: ((fap, amplitude), ...) in increasing FAP order,
    every amplitude non-zero."""

    header: RtpHeader
    descriptors: tuple[PhonemeDesc | FapDesc, ...] = ()
    recovery: int = RECOVERY_NONE
    depth: int = 0
    dynamic: tuple[RecoveredFap, ...] = ()
    complete: tuple[tuple[int, int], ...] = field(default_factory=tuple)

    @property
    def phonemes(self) -> list[PhonemeDesc]:
        return [d for d in self.descriptors if isinstance(d, PhonemeDesc)]

    @property
    def faps(self) -> list[FapDesc]:
        return [d for d in self.descriptors if isinstance(d, FapDesc)]


class _Writer:
    def __init__(self) -> None:
        self.acc = 0
        self.n = 0

    def put(self, value: int, bits: int) -> None:
        if not 0 <= value < (1 << bits):
            raise ValueError(f"{value} does not fit in {bits} bits")
        self.acc = (self.acc << bits) | value
        self.n += bits

    def bytes(self) -> bytes:
        pad = (-self.n) % 8
        return (self.acc << pad).to_bytes((self.n + pad) // 8, "big")


class _Reader:
    def __init__(self, data: bytes, source: str) -> None:
        self.value = int.from_bytes(data, "big")
        self.nbits = len(data) * 8
        self.pos = 0
        self.source = source

    def get(self, bits: int, what: str) -> int:
        if self.pos + bits > self.nbits:
            raise PfapError(f"packet truncated in {what} (bit {self.pos}, {self.nbits} bits)", "truncated",
                            self.pos, self.source)
        self.pos += bits
        return (self.value >> (self.nbits - self.pos)) & ((1 << bits) - 1)

    def fail(self, msg: str, reason: str, width: int) -> PfapError:
        return PfapError(msg, reason, self.pos - width, self.source)


def _amp_bits(fap: int) -> int:
    return 6 if fap in EXPRESSION_FAPS else 12


def _check_fap(fap: int, amplitude: int) -> None:
    if not FIRST_FAP <= fap <= LAST_FAP:
        raise ValueError(f"FAP {fap} is not 3..74")
    lo, hi = (0, EXPR_MAX) if fap in EXPRESSION_FAPS else (AMP_MIN, AMP_MAX)
    if not lo <= amplitude <= hi:
        raise ValueError(f"FAP {fap} amplitude {amplitude} is outside {lo}..{hi}")


def _put_amp(w: _Writer, fap: int, amplitude: int) -> None:
    _check_fap(fap, amplitude)
    bits = _amp_bits(fap)
    w.put(amplitude & ((1 << bits) - 1), bits)


def _get_fap(r: _Reader, what: str) -> tuple[int, int]:
    fap = r.get(7, what + " FAP number")
    if not FIRST_FAP <= fap <= LAST_FAP:
        raise r.fail(f"unknown FAP {fap} in {what} (3..74)", "fap", 7)
    bits = _amp_bits(fap)
    a = r.get(bits, what + " amplitude")
    if bits == 12 and a >= 2048:
        a -= 4096
    return fap, a


def encode(p: Packet) -> bytes:
    """The bytes of ``p`` (ValueError for a field out of its range)."""
    h = p.header
    if not 96 <= h.payload_type <= 127:
        raise ValueError(f"payload type {h.payload_type} is not dynamic (96..127)")
    w = _Writer()
    w.put(RTP_VERSION, 2)
    w.put(0, 1)   # P
    w.put(0, 1)   # X
    w.put(0, 4)   # CC
    w.put(int(h.marker), 1)
    w.put(h.payload_type, 7)
    w.put(h.seq, 16)
    w.put(h.timestamp, 32)
    w.put(h.ssrc, 32)
    if p.recovery not in (RECOVERY_NONE, RECOVERY_DYNAMIC, RECOVERY_COMPLETE):
        raise ValueError(f"recovery type {p.recovery}")
    if p.recovery == RECOVERY_DYNAMIC and not 1 <= p.depth <= MAX_DEPTH:
        raise ValueError(f"dynamic recovery depth {p.depth} is not 1..{MAX_DEPTH}")
    if p.recovery != RECOVERY_DYNAMIC and p.depth:
        raise ValueError("depth is only for dynamic recovery")

    def kind(d) -> int:
        return NEXT_PHONEME if isinstance(d, PhonemeDesc) else NEXT_FAP

    descs = p.descriptors
    w.put(p.recovery, 2)
    w.put(kind(descs[0]) if descs else NEXT_END, 2)
    w.put(p.depth, 4)
    for i, d in enumerate(descs):
        nxt = kind(descs[i + 1]) if i + 1 < len(descs) else NEXT_END
        if isinstance(d, PhonemeDesc):
            if not 0 <= d.phoneme < len(PHONEMES):
                raise ValueError(f"phoneme id {d.phoneme} is not in the mapping table")
            limit = MAX_DURATION_MS if d.phoneme == PAUSE_ID else MAX_PHONEME_MS
            if not 1 <= d.duration_ms <= limit:
                raise ValueError(f"phoneme duration {d.duration_ms} ms is outside 1..{limit}")
            if d.stress not in (0, 1, 2):
                raise ValueError(f"stress {d.stress}")
            w.put(d.phoneme, 7)
            w.put(d.duration_ms, 11)
            w.put(d.stress, 2)
            w.put(d.f0, 8)
        elif isinstance(d, FapDesc):
            if d.curve not in (0, 1, 2):
                raise ValueError(f"curve {d.curve}")
            w.put(d.fap, 7)
            _put_amp(w, d.fap, d.amplitude)
            w.put(d.delay, 8)
            w.put(d.transition, 6)
            w.put(d.curve, 2)
        else:
            raise TypeError(f"not a descriptor: {d!r}")
        w.put(nxt, 2)
    if p.recovery == RECOVERY_DYNAMIC:
        if len(p.dynamic) > MAX_DYNAMIC:
            raise ValueError(f"{len(p.dynamic)} dynamic recovery entries (at most {MAX_DYNAMIC})")
        w.put(len(p.dynamic), 6)
        for e in p.dynamic:
            if not 1 <= e.age <= p.depth:
                raise ValueError(f"recovery age {e.age} is not 1..{p.depth}")
            if e.curve not in (0, 1, 2):
                raise ValueError(f"curve {e.curve}")
            w.put(e.age, 4)
            w.put(e.ago_ms, 12)
            w.put(e.fap, 7)
            _put_amp(w, e.fap, e.amplitude)
            w.put(e.transition, 6)
            w.put(e.curve, 2)
    elif p.recovery == RECOVERY_COMPLETE:
        if len(p.complete) > MAX_COMPLETE:
            raise ValueError("too many complete recovery entries")
        w.put(len(p.complete), 7)
        last = 0
        for fap, amp in p.complete:
            if fap <= last or amp == 0:
                raise ValueError("complete recovery: FAPs in increasing order with non-zero amplitudes")
            last = fap
            w.put(fap, 7)
            _put_amp(w, fap, amp)
    return w.bytes()


def decode(data: bytes, source: str = "<packet>", payload_type: int | None = None) -> Packet:
    """The :class:`Packet` in ``data``; :class:`PfapError` for anything malformed.  ``payload_type``: the
    negotiated dynamic type to accept (None: any of 96..127)."""
    if len(data) > MAX_PACKET_BYTES:
        raise PfapError(f"packet of {len(data)} bytes is over {MAX_PACKET_BYTES}", "oversize", 0, source)
    if len(data) < HEADER_BYTES + 1:
        raise PfapError(f"packet of {len(data)} bytes is shorter than the RTP header and packet descriptor "
                        f"({HEADER_BYTES + 1})", "truncated", len(data) * 8, source)
    r = _Reader(bytes(data), source)
    v = r.get(2, "RTP version")
    if v != RTP_VERSION:
        raise r.fail(f"RTP version {v} (PFAP packets are version 2)", "version", 2)
    if r.get(1, "padding bit"):
        raise r.fail("RTP padding is not used by PFAP", "version", 1)
    if r.get(1, "extension bit"):
        raise r.fail("RTP header extensions are not used by PFAP", "version", 1)
    if r.get(4, "CSRC count"):
        raise r.fail("CSRC lists are not used by PFAP", "version", 4)
    marker = bool(r.get(1, "marker"))
    pt = r.get(7, "payload type")
    if (payload_type is not None and pt != payload_type) or not 96 <= pt <= 127:
        raise r.fail(f"payload type {pt} is not the PFAP type {payload_type or '96..127'}", "payload_type", 7)
    header = RtpHeader(r.get(16, "sequence number"), r.get(32, "timestamp"), r.get(32, "SSRC"), pt, marker)
    rec = r.get(2, "recovery type")
    if rec == 3:
        raise r.fail("unknown recovery type 3", "recovery", 2)
    nxt = r.get(2, "descriptor type")
    depth = r.get(4, "recovery depth")
    if rec == RECOVERY_DYNAMIC and depth == 0:
        raise r.fail("dynamic recovery with depth 0", "depth", 4)
    if rec != RECOVERY_DYNAMIC and depth:
        raise r.fail(f"recovery depth {depth} without dynamic recovery", "depth", 4)
    descs: list[PhonemeDesc | FapDesc] = []
    while nxt != NEXT_END:
        if nxt == 3:
            raise r.fail("unknown descriptor type 3", "descriptor", 2)
        if nxt == NEXT_PHONEME:
            ph = r.get(7, "phoneme id")
            if ph >= len(PHONEMES):
                raise r.fail(f"phoneme id {ph} is not in the mapping table (0..{len(PHONEMES) - 1})", "phoneme", 7)
            dur = r.get(11, "duration")
            limit = MAX_DURATION_MS if ph == PAUSE_ID else MAX_PHONEME_MS
            if not 1 <= dur <= limit:
                raise r.fail(f"absurd duration {dur} ms of phoneme {PHONEMES[ph]!r} (1..{limit})", "duration", 11)
            stress = r.get(2, "stress")
            if stress == 3:
                raise r.fail("stress 3 is not defined", "stress", 2)
            descs.append(PhonemeDesc(ph, dur, stress, r.get(8, "f0")))
        else:
            fap, amp = _get_fap(r, "FAP descriptor")
            delay, trans = r.get(8, "delay"), r.get(6, "transition")
            curve = r.get(2, "time curve")
            if curve == 3:
                raise r.fail("time curve 3 is not defined", "curve", 2)
            descs.append(FapDesc(fap, amp, delay, trans, curve))
        nxt = r.get(2, "next descriptor")
    dynamic: list[RecoveredFap] = []
    complete: list[tuple[int, int]] = []
    if rec == RECOVERY_DYNAMIC:
        for _ in range(r.get(6, "dynamic recovery count")):
            age = r.get(4, "recovery age")
            if not 1 <= age <= depth:
                raise r.fail(f"recovery age {age} is not 1..{depth}", "depth", 4)
            ago = r.get(12, "recovery time")
            fap, amp = _get_fap(r, "dynamic recovery")
            trans = r.get(6, "transition")
            curve = r.get(2, "time curve")
            if curve == 3:
                raise r.fail("time curve 3 is not defined", "curve", 2)
            dynamic.append(RecoveredFap(age, ago, fap, amp, trans, curve))
    elif rec == RECOVERY_COMPLETE:
        last = 0
        for _ in range(r.get(7, "complete recovery count")):
            fap, amp = _get_fap(r, "complete recovery")
            if fap <= last:
                raise r.fail(f"complete recovery FAP {fap} after FAP {last} (increasing order)", "order", 7)
            if amp == 0:
                raise r.fail(f"complete recovery FAP {fap} with amplitude 0", "amplitude", _amp_bits(fap))
            last = fap
            complete.append((fap, amp))
    pad = (-r.pos) % 8
    if r.get(pad, "padding") if pad else 0:
        raise r.fail("non-zero padding bits", "trailing", pad)
    if r.pos != r.nbits:
        raise PfapError(f"{(r.nbits - r.pos) // 8} bytes after the end of the payload", "trailing", r.pos, source)
    return Packet(header, tuple(descs), rec, depth, tuple(dynamic), tuple(complete))
