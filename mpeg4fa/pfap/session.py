"""A PFAP session: the timed content (:class:`Script`), the sender's packetiser (:func:`packetize`) and the
receiver's reassembly (:class:`Timeline`: phonemes and FAP events by packet, loss recovery, the expression
state at any time).

Times inside a session are integer milliseconds of media time (the RTP clock, :data:`CLOCK_RATE`).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from . import packet as P
from .packet import FapDesc, Packet, PfapError, PhonemeDesc, RecoveredFap, RtpHeader

#: a complete-recovery correction moves a FAP to the state it announces over this many ms (smooth)
CORRECTION_MS = 200
#: a packet whose timestamp lies further than this (ms) outside the span of those received is dropped as
#: absurd (``bad_timestamp``): a sender's consecutive packets are seconds apart
MAX_JUMP_MS = 60_000


@dataclass(frozen=True)
class PhonemeEvent:
    """A phoneme at ``start_ms`` for ``duration_ms``: IPA ``phoneme`` (a :data:`~.packet.PHONEMES` name),
    ``stress`` 0/1/2, ``f0_hz`` average pitch (0 = unvoiced/unknown)."""

    start_ms: int
    duration_ms: int
    phoneme: str
    stress: int = 0
    f0_hz: float = 0.0

    @property
    def end_ms(self) -> int:
        return self.start_ms + self.duration_ms


@dataclass(frozen=True)
class FapEvent:
    """FAP ``fap`` (3..74) starts at ``start_ms`` to move to ``amplitude`` (FAP units; an expression's
    intensity 0..63; sent in quantisation steps, :func:`~.packet.quant_step`) over ``transition_ms`` along
    ``curve`` (0 step, 1 linear, 2 smooth) and holds it until the next event of the same FAP."""

    start_ms: int
    fap: int
    amplitude: int
    transition_ms: int = 0
    curve: int = P.CURVE_SMOOTH


@dataclass
class Script:
    """What a sender sends: ``phonemes`` (in time order, not overlapping; gaps are pauses), ``faps`` (FAP
    events), ``duration_ms`` of the whole."""

    phonemes: list[PhonemeEvent] = field(default_factory=list)
    faps: list[FapEvent] = field(default_factory=list)
    duration_ms: int = 0


def _contiguous(phonemes: list[PhonemeEvent]) -> list[PhonemeEvent]:
    """Phonemes from 0 with gaps filled by pauses and every piece within the descriptor's limits."""
    out: list[PhonemeEvent] = []
    t = 0
    for ph in sorted(phonemes, key=lambda p: p.start_ms):
        if ph.phoneme not in P.PHONEME_ID:
            raise P.PfapError(f"phoneme {ph.phoneme!r} is not in the PFAP mapping table", "phoneme")
        if ph.start_ms > t:
            out.append(PhonemeEvent(t, ph.start_ms - t, "_"))
        start = max(ph.start_ms, t)
        dur = ph.end_ms - start
        limit = P.MAX_DURATION_MS if ph.phoneme == "_" else P.MAX_PHONEME_MS
        while dur > 0:
            piece = min(dur, limit)
            out.append(PhonemeEvent(start, piece, ph.phoneme, ph.stress, ph.f0_hz))
            start += piece
            dur -= piece
        t = max(t, ph.end_ms)
    return out


def _f0_code(hz: float) -> int:
    return 0 if not hz or hz <= 0 else int(min(255, max(1, round(hz / 2.0))))


def packetize(script: Script, window_ms: int = 1000, depth: int = 1, complete_every: int = 4,
              payload_type: int = P.DEFAULT_PAYLOAD_TYPE, ssrc: int | None = None, seq0: int | None = None,
              ts0: int | None = None, rng: random.Random | None = None, recover: str = "expressions") -> list[Packet]:
    """The packets of ``script``: one per ``window_ms`` of phonemes (a packet holds the phonemes that start in
    its window and the FAP events that start between its timestamp and the next packet's), FAP events
    quantised to the descriptor's grid (delay 10 ms, transition 20 ms, at most 1260 ms); every
    ``complete_every``-th packet (0: never) carries complete recovery, the others dynamic recovery of the
    previous ``depth`` packets (0: none); with complete recovery on, a last packet at the end of the content
    carries the final state.  Dynamic recovery: with ``recover="expressions"`` only the descriptors of FAPs 69..74 (the
    state that lasts; gestures return to neutral by themselves), with ``"all"`` every one.  SSRC, first sequence number and first timestamp are random
    (RFC 3550 §5.1) unless given."""
    rng = rng or random.Random()
    ssrc = rng.getrandbits(32) if ssrc is None else ssrc
    seq0 = rng.getrandbits(16) if seq0 is None else seq0
    ts0 = rng.getrandbits(32) if ts0 is None else ts0
    if not 1 <= window_ms <= P.MAX_DELAY * P.DELAY_UNIT_MS:
        raise ValueError(f"window_ms must be 1..{P.MAX_DELAY * P.DELAY_UNIT_MS}")
    if recover not in ("expressions", "all"):
        raise ValueError(f"recover must be 'expressions' or 'all', not {recover!r}")
    if not 0 <= depth <= P.MAX_DEPTH:
        raise ValueError(f"depth must be 0..{P.MAX_DEPTH}")
    phs = _contiguous(script.phonemes)
    ph_end = phs[-1].end_ms if phs else 0
    starts: list[int] = []
    for ph in phs:
        if not starts or ph.start_ms // window_ms != starts[-1] // window_ms:
            starts.append(ph.start_ms)
    for ev in script.faps:
        if ev.start_ms >= ph_end:
            starts.append(max(ph_end, ev.start_ms // window_ms * window_ms))
    starts = sorted(set(starts)) or [0]
    events = sorted(script.faps, key=lambda e: e.start_ms)
    packets: list[Packet] = []
    sent: list[list[tuple[int, FapEvent]]] = []   # per packet: (quantised start, event)
    pi = ei = 0
    if complete_every:          # the session ends with the complete state, at the content's end
        starts.append(max(starts[-1] + 1, script.duration_ms, ph_end))
    for k, ts in enumerate(starts):
        nxt = starts[k + 1] if k + 1 < len(starts) else None
        mine: list[PhonemeEvent] = []
        while pi < len(phs) and (nxt is None or phs[pi].start_ms < nxt):
            mine.append(phs[pi])
            pi += 1
        evs: list[FapEvent] = []
        while ei < len(events) and (nxt is None or events[ei].start_ms < nxt):
            evs.append(events[ei])
            ei += 1
        descs: list[PhonemeDesc | FapDesc] = []
        quantised: list[tuple[int, FapEvent]] = []
        j = 0
        for i, ph in enumerate(mine):
            descs.append(PhonemeDesc(P.PHONEME_ID[ph.phoneme], ph.duration_ms, ph.stress, _f0_code(ph.f0_hz)))
            following = mine[i + 1].start_ms if i + 1 < len(mine) else None
            while j < len(evs) and (following is None or evs[j].start_ms < following):
                descs.append(_fap_desc(evs[j], ph.start_ms, quantised))
                j += 1
        while j < len(evs):       # a packet without phonemes: anchored at its timestamp
            descs.append(_fap_desc(evs[j], ts, quantised))
            j += 1
        rec, d = P.RECOVERY_NONE, 0
        dyn: tuple[RecoveredFap, ...] = ()
        comp: tuple[tuple[int, int], ...] = ()
        if k > 0 and complete_every and (k % complete_every == 0 or k == len(starts) - 1):
            rec = P.RECOVERY_COMPLETE
            comp = tuple(sorted((f, a // P.quant_step(f)) for f, a in _targets(e for q in sent for _, e in q).items()
                                if a != 0))
        elif k > 0 and depth:
            rec, d = P.RECOVERY_DYNAMIC, min(depth, k)
            entries = []
            for age in range(1, d + 1):
                for start, e in sent[k - age]:
                    if recover != "all" and e.fap not in P.EXPRESSION_FAPS:
                        continue
                    ago = ts - start
                    if 0 <= ago <= P.MAX_AGO_MS:
                        entries.append(RecoveredFap(age, ago, e.fap, e.amplitude // P.quant_step(e.fap),
                                                    e.transition_ms // P.TRANSITION_UNIT_MS, e.curve))
            dyn = tuple(entries[:P.MAX_DYNAMIC])
        header = RtpHeader((seq0 + k) & 0xFFFF, (ts0 + ts) & 0xFFFFFFFF, ssrc, payload_type, marker=k == 0)
        packets.append(Packet(header, tuple(descs), rec, d, dyn, comp))
        sent.append(quantised)
    return packets


def _fap_desc(ev: FapEvent, anchor: int, out: list[tuple[int, FapEvent]]) -> FapDesc:
    delay = min(P.MAX_DELAY, max(0, (ev.start_ms - anchor) // P.DELAY_UNIT_MS))   # floor: stays in its packet
    trans = min(P.MAX_TRANSITION, max(0, round(ev.transition_ms / P.TRANSITION_UNIT_MS)))
    lo, hi = (0, P.EXPR_MAX) if ev.fap in P.EXPRESSION_FAPS else (P.AMP_MIN, P.AMP_MAX)
    step = P.quant_step(ev.fap)
    code = int(min(hi, max(lo, round(ev.amplitude / step))))
    amp = code * step
    start = anchor + delay * P.DELAY_UNIT_MS
    out.append((start, FapEvent(start, ev.fap, amp, trans * P.TRANSITION_UNIT_MS, ev.curve)))
    return FapDesc(ev.fap, code, delay, trans, ev.curve)


def _targets(events) -> dict[int, int]:
    """FAP -> target amplitude after ``events`` (iterable of FapEvent, applied in time order, stable)."""
    out: dict[int, int] = {}
    for e in sorted(events, key=lambda e: e.start_ms):
        out[e.fap] = e.amplitude
    return out


def _signed32(x: int) -> int:
    x &= 0xFFFFFFFF
    return x - (1 << 32) if x >= (1 << 31) else x


class Timeline:
    """The receiver's reassembly of one PFAP source (the first SSRC it hears).

    :meth:`feed` takes a datagram (bad ones are counted in :attr:`stats` under ``bad_<reason>`` and dropped);
    media time 0 is the timestamp of the first packet received (:attr:`origin_ts`).  Lost FAP descriptors come
    back from later packets' dynamic recovery; complete recovery sets every FAP to the state it announces
    (a correction at its timestamp when the state differs).  Phonemes of lost packets are missing (a pause).
    """

    def __init__(self, payload_type: int | None = None, source: str = "<udp>") -> None:
        self.payload_type = payload_type
        self.source = source
        self.ssrc: int | None = None
        self.origin_ts: int | None = None
        self._hi: int | None = None          # highest extended sequence number
        self._span: tuple[int, int] | None = None   # media times of the packets received
        self.received: set[int] = set()
        self.recovered: set[int] = set()
        self.phonemes_by_seq: dict[int, list[PhonemeEvent]] = {}
        self.events_by_seq: dict[int, list[FapEvent]] = {}
        self.barriers: list[tuple[int, int, dict[int, int]]] = []   # (time ms, seq, state)
        self.stats: dict[str, int] = {"packets": 0, "bytes": 0, "bad": 0, "duplicates": 0, "foreign": 0,
                                      "recovered_packets": 0, "complete": 0}
        self.version = 0                     # bumped whenever the content changes
        self._cache: dict[str, tuple] = {}
        self.first_seq: int | None = None
        self.last_arrival: float | None = None

    # -- input ---------------------------------------------------------------------------------------------
    def feed(self, data: bytes, arrival: float | None = None) -> Packet | None:
        """Decode and add one datagram; None when it was bad, foreign or a duplicate (counted)."""
        try:
            pkt = P.decode(data, self.source, self.payload_type)
        except PfapError as exc:
            self.stats["bad"] += 1
            key = "bad_" + exc.reason
            self.stats[key] = self.stats.get(key, 0) + 1
            return None
        if self.add(pkt):
            self.stats["bytes"] += len(data)
            self.last_arrival = arrival
            return pkt
        return None

    def _extend(self, seq: int) -> int:
        if self._hi is None:
            self._hi = seq
            return seq
        d = (seq - (self._hi & 0xFFFF)) & 0xFFFF
        if d >= 0x8000:
            d -= 0x10000
        ext = self._hi + d
        self._hi = max(self._hi, ext)
        return ext

    def add(self, pkt: Packet) -> bool:
        h = pkt.header
        if self.ssrc is None:
            self.ssrc = h.ssrc
            self.origin_ts = h.timestamp
        elif h.ssrc != self.ssrc:
            self.stats["foreign"] += 1
            return False
        ts = self.media_ms(h.timestamp)
        if self._span is not None and not self._span[0] - MAX_JUMP_MS <= ts <= self._span[1] + MAX_JUMP_MS:
            self.stats["bad"] += 1
            self.stats["bad_timestamp"] = self.stats.get("bad_timestamp", 0) + 1
            return False
        seq = self._extend(h.seq)
        if seq in self.received:
            self.stats["duplicates"] += 1
            return False
        if self.first_seq is None or seq < self.first_seq:
            self.first_seq = seq
        self.received.add(seq)
        self.stats["packets"] += 1
        self._span = (min(ts, self._span[0]), max(ts, self._span[1])) if self._span else (ts, ts)
        phs: list[PhonemeEvent] = []
        evs: list[FapEvent] = []
        t = anchor = ts
        for d in pkt.descriptors:
            if isinstance(d, PhonemeDesc):
                phs.append(PhonemeEvent(t, d.duration_ms, P.PHONEMES[d.phoneme], d.stress, 2.0 * d.f0))
                anchor = t
                t += d.duration_ms
            else:
                evs.append(FapEvent(anchor + d.delay * P.DELAY_UNIT_MS, d.fap, d.amplitude * P.quant_step(d.fap),
                                    d.transition * P.TRANSITION_UNIT_MS, d.curve))
        self.phonemes_by_seq[seq] = phs
        self.events_by_seq[seq] = evs        # the original replaces what recovery brought
        self.recovered.discard(seq)
        if pkt.recovery == P.RECOVERY_DYNAMIC:
            lost: dict[int, list[FapEvent]] = {}
            for e in pkt.dynamic:
                s = seq - e.age
                if s in self.received or s in self.recovered:
                    continue
                lost.setdefault(s, []).append(FapEvent(ts - e.ago_ms, e.fap, e.amplitude * P.quant_step(e.fap),
                                                       e.transition * P.TRANSITION_UNIT_MS, e.curve))
            for s, found in lost.items():
                self.events_by_seq[s] = found
                self.recovered.add(s)
                self.stats["recovered_packets"] += 1
        elif pkt.recovery == P.RECOVERY_COMPLETE:
            self.barriers.append((ts, seq, {f: a * P.quant_step(f) for f, a in pkt.complete}))
            self.barriers.sort(key=lambda b: (b[0], b[1]))
            self.stats["complete"] += 1
        self.version += 1
        return True

    def media_ms(self, timestamp: int) -> int:
        """Media time (ms since :attr:`origin_ts`) of an RTP timestamp (wrap-around handled)."""
        assert self.origin_ts is not None
        return _signed32(timestamp - self.origin_ts)

    # -- content -------------------------------------------------------------------------------------------
    @property
    def lost(self) -> int:
        """Sequence numbers missing between the first and the highest received."""
        if self._hi is None or self.first_seq is None:
            return 0
        return self._hi - self.first_seq + 1 - len(self.received)

    def phonemes(self) -> list[PhonemeEvent]:
        """Every phoneme received, in time order (cached until the content changes)."""
        key = ("phonemes", self.version)
        if self._cache.get("phonemes", (None,))[0] != key:
            self._cache["phonemes"] = (key, sorted((p for s in sorted(self.phonemes_by_seq)
                                                    for p in self.phonemes_by_seq[s]), key=lambda p: p.start_ms))
        return self._cache["phonemes"][1]

    def timeline_items(self) -> list[tuple[int, int, int, object]]:
        """Every FAP event and complete-recovery barrier as (time ms, 0 barrier / 1 event, order, item), in
        that order (cached until the content changes)."""
        key = ("items", self.version)
        if self._cache.get("items", (None,))[0] == key:
            return self._cache["items"][1]
        items: list[tuple[int, int, int, object]] = [(t, 0, s, st) for t, s, st in self.barriers]
        for s in sorted(self.events_by_seq):
            for i, e in enumerate(self.events_by_seq[s]):
                items.append((e.start_ms, 1, s * 1024 + i, e))
        items.sort(key=lambda x: (x[0], x[1], x[2]))
        self._cache["items"] = (key, items)
        return items

    def faps(self) -> list[int]:
        """FAP numbers that events or recovery set."""
        out = {e.fap for evs in self.events_by_seq.values() for e in evs}
        for _, _, st in self.barriers:
            out |= set(st)
        return sorted(out)

    def state(self, t_ms: float) -> dict[int, int]:
        """FAP -> target amplitude at media time ``t_ms`` (only the non-zero ones)."""
        cur: dict[int, int] = {}
        for t, kind, _, item in self.timeline_items():
            if t > t_ms:
                break
            if kind == 0:
                cur = dict(item)          # type: ignore[call-overload]  # kind 0: a complete state
            else:
                cur[item.fap] = item.amplitude   # type: ignore[attr-defined]
        return {f: a for f, a in cur.items() if a != 0}

    def end_ms(self) -> int:
        """The end of the content: last phoneme end or last event's transition end."""
        ends = [p.end_ms for evs in self.phonemes_by_seq.values() for p in evs]
        ends += [e.start_ms + e.transition_ms for evs in self.events_by_seq.values() for e in evs]
        ends += [t + CORRECTION_MS for t, _, _ in self.barriers]
        return max(ends, default=0)

    def segments(self, fap: int) -> list[tuple[int, int, int, int]]:
        """The FAP's motion as (start ms, target, transition ms, curve), after recovery corrections."""
        out: list[tuple[int, int, int, int]] = []
        target = 0
        for t, kind, _, item in self.timeline_items():
            if kind == 0:
                want = item.get(fap, 0)           # type: ignore[attr-defined]
                if want != target:
                    out.append((t, want, CORRECTION_MS, P.CURVE_SMOOTH))
                    target = want
            elif item.fap == fap:                 # type: ignore[attr-defined]
                out.append((t, item.amplitude, item.transition_ms, item.curve))   # type: ignore[attr-defined]
                target = item.amplitude           # type: ignore[attr-defined]
        return out
