"""Visual prosody: prosodic events + a personality -> head, brow, eyelid and gaze FAPs.

:func:`plan` draws every movement (seeded: the same events, personality and seed give the same plan);
:func:`render` evaluates a plan at frame times; :func:`generate` does both into a
:class:`~mpeg4fa.fap.stream.FapStream` of FAPs 19–26, 31–38 and 48–50.

Head primitives (Cosatto et al. 2003, §V-B), on the pitch accents, with a profile f(u), u ∈ [0, 1] over the
primitive's span and amplitude A (degrees) on its axis (x pitch / y yaw / z roll / xy diagonal):

- ``nod`` ∧: f = (1 − cos 2πu)/2 — an abrupt swing and a similarly abrupt return;
- ``overshoot`` ∼: the same bump over the first ``main`` of the span, then −ratio·(1 − cos)/2 (the return
  overshoots);
- ``swing`` /: a smoothstep swing over the span, no return: a slow drift back over ``drift_s``, or an abrupt
  return (``return_s``) at the next accent or boundary;
- ``initial``: a speech segment after a pause starts with a slight down (FAP 48 > 0) then an up nod.

All profiles are C¹.  Nods span 2–4 phones from ``lead_phones`` before the accented vowel (House, Beskow,
Granström: nods begin slightly before the accented syllable).  Subsystems draw from independent child
generators of one ``numpy.random.SeedSequence`` of (seed, a digest of the events): tuning the blinks does not
change the nods, the same input and seed give the same stream, and two utterances get different draws.
"""

from __future__ import annotations

import bisect
import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..fap.stream import FapStream
from .events import Prosody
from .personality import Personality, load_personality

#: FAP units per degree for the angle FAPs (AU = 1e-5 rad, D1)
AU_PER_DEG = math.pi / 180.0 * 1e5
#: FAPs the layer writes (1-based)
HEAD_FAPS = (48, 49, 50)
BROW_FAPS = (31, 32, 33, 34, 35, 36, 37, 38)
LID_FAPS = (19, 20, 21, 22)
GAZE_FAPS = (23, 24, 25, 26)
LAYER_FAPS = LID_FAPS + GAZE_FAPS + BROW_FAPS + HEAD_FAPS
PRIMITIVES = ("nod", "overshoot", "swing", "none")
AXES = ("x", "y", "z", "xy")


@dataclass
class Movement:
    """One head movement: ``kind`` (nod / overshoot / swing / initial), ``axis`` (x / y / z / xy), span
    [start, end] s, ``amplitude`` degrees (signed: + is down for x, left for y, right for z as FAPs 48–50),
    ``phones`` it spans (0 without phones), the accent's index in the plan (-1 for initial movements),
    and the shape parameters (``ratio``, ``main`` for ∼; ``ret``, ``ret_s`` for /: return start and
    duration; ``down`` for initial)."""

    kind: str
    axis: str
    start: float
    end: float
    amplitude: float
    phones: int = 0
    accent: int = -1
    ratio: float = 0.0
    main: float = 0.6
    ret: float = 0.0
    ret_s: float = 0.0
    down: float = 0.0
    yaw_sign: float = 1.0


@dataclass
class Plan:
    """Everything :func:`render` needs: head ``movements``, one primitive per accent (``primitives``, in
    accent order, "none" included), ``initials`` (segment onsets that got an initial movement, and
    ``onsets``: all segment onsets after a pause), ``blinks`` (start, close s, hold s, open s), ``brows``
    (start, peak, hold end, amplitude ENS), ``saccades`` (time, yaw deg, pitch deg), idle sway phases,
    speech intervals, and the personality."""

    personality: Personality
    duration: float
    movements: list[Movement] = field(default_factory=list)
    primitives: list[str] = field(default_factory=list)
    onsets: list[float] = field(default_factory=list)
    initials: list[float] = field(default_factory=list)
    blinks: list[tuple[float, float, float, float]] = field(default_factory=list)
    brows: list[tuple[float, float, float, float]] = field(default_factory=list)
    saccades: list[tuple[float, float, float]] = field(default_factory=list)
    idle_phase: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    speech: list[tuple[float, float]] = field(default_factory=list)


def _smooth(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def speech_intervals(p: Prosody) -> list[tuple[float, float]]:
    """(start, end) of the speech segments: from the first to the last speech phone (or word / accent when
    there are no phones), minus the pause events."""
    if p.phones:
        sp = [(s, e) for i, (_, s, e, _) in enumerate(p.phones) if not p.is_pause_phone(i)]
        if not sp:
            return []
        lo, hi = sp[0][0], sp[-1][1]
    else:
        pts = p.words + [e.time for e in p.events if e.type != "pause"]
        if not pts:
            return []
        lo, hi = min(pts), max(pts + [e.end for e in p.events if e.type == "boundary"])
        hi = max(hi, lo + 0.2)
    out, cur = [], lo
    for e in p.of_type("pause"):
        if e.end <= cur or e.time >= hi:
            continue
        if e.time > cur:
            out.append((cur, e.time))
        cur = max(cur, e.end)
    if hi > cur:
        out.append((cur, hi))
    return out


def _span(p: Prosody, phone: int, k: int, lead: int) -> tuple[int, int] | None:
    """Phones [a, b] of a nod of ``k`` phones on accented vowel ``phone``: from ``lead`` phones before it,
    inside its speech segment (no pause phones), at least 2 phones where the segment has them."""
    n = len(p.phones)

    def speech(i: int) -> bool:
        return 0 <= i < n and not p.is_pause_phone(i)

    a = phone
    while a > phone - lead and speech(a - 1):
        a -= 1
    b = a
    while b - a + 1 < k and speech(b + 1):
        b += 1
    while b - a + 1 < k and speech(a - 1):      # a segment end: reach back instead
        a -= 1
    return (a, b) if b - a + 1 >= min(2, k) else None


def content_key(p: Prosody) -> int:
    """A 32-bit digest of what an utterance says — event types and kinds, phone labels and stress, the number
    of words; times only (at 0.1 s) where there are no phones — that seeds the plan with the seed.  TTS timing
    jitter (espeak-ng's events move by a millisecond between runs) does not change it."""
    parts = [f"{e.type[0]}{e.kind[:2]}" for e in p.events] + [f"{lab}{st}" for lab, _, _, st in p.phones]
    parts.append(str(len(p.words)))
    if not p.phones:
        parts += [f"{e.time:.1f}" for e in p.events]
    return zlib.crc32(";".join(parts).encode("utf-8"))


def plan(prosody: Prosody, personality: Personality | str | None = None, seed: int | None = None) -> Plan:
    """Draw the movements of ``prosody`` for ``personality`` (default: the shipped Table 2 speaker) with
    ``seed`` (default: the personality's ``seed``)."""
    pers = personality if isinstance(personality, Personality) else load_personality(personality)
    # the seed and the content: the same input gives the same plan, two utterances different draws
    ss = np.random.SeedSequence([int(pers.seed if seed is None else seed) & 0xFFFFFFFFFFFFFFFF,
                                 content_key(prosody)])
    r_head, r_init, r_brow, r_blink, r_gaze, r_idle = (np.random.default_rng(s) for s in ss.spawn(6))
    out = Plan(pers, float(prosody.duration), speech=speech_intervals(prosody))
    _plan_head(prosody, pers, r_head, out)
    _plan_initial(prosody, pers, r_init, out)
    _plan_brows(prosody, pers, r_brow, out)
    _plan_blinks(prosody, pers, r_blink, out)
    _plan_gaze(prosody, pers, r_gaze, out)
    out.idle_phase = r_idle.uniform(0, 2 * math.pi, (3, 3))
    return out


def _plan_head(p: Prosody, pers: Personality, rng: np.random.Generator, out: Plan) -> None:
    A, AX, AM = pers["accent"], pers["axis"], pers["amplitude"]
    probs = np.array([A["nod"], A["overshoot"], A["swing"], 0.0])
    probs[3] = max(0.0, 1.0 - probs[:3].sum())
    probs /= probs.sum()
    axp = np.array([AX[a] for a in AXES])
    axp /= axp.sum()
    spans = np.array(A["span_phones"])
    sw = np.array(A["span_weights"], float)
    sw /= sw.sum()
    marks = sorted([e.time for e in p.events if e.type in ("accent", "boundary")])
    prev = None
    counts = np.zeros(4)
    for k, e in enumerate(p.of_type("accent")):
        # keep the last primitive with probability `repeat`, else draw afresh with the shares leaning towards
        # the primitives still short of their probability so far (self-correcting: the long-run shares are
        # `probs` within a few points even over a few dozen accents)
        if prev is not None and rng.random() < A["repeat"]:
            kind = prev
        else:
            n = len(out.primitives)
            w = np.maximum(probs * (n + 1) - counts, 0.0) + 0.25 * probs
            kind = PRIMITIVES[int(rng.choice(4, p=w / w.sum()))]
        out.primitives.append(kind)
        counts[PRIMITIVES.index(kind)] += 1
        axis = AXES[int(rng.choice(4, p=axp))]
        nph = int(rng.choice(spans, p=sw))
        amp_x = AM["x"].sample(rng)
        amp_y = AM["y"].sample(rng)
        amp_z = AM["z"].sample(rng)
        down = rng.random() < AM["down"]
        side = 1.0 if rng.random() < 0.5 else -1.0
        ratio = pers["overshoot"]["ratio"].sample(rng)
        drift = pers["swing"]["drift_s"].sample(rng)
        abrupt = rng.random() < pers["swing"]["abrupt_return"]
        prev = kind
        if kind == "none":
            continue
        if p.phones and 0 <= e.phone < len(p.phones):
            span = _span(p, e.phone, nph, int(A["lead_phones"]))
            if span is None:
                counts[PRIMITIVES.index(kind)] -= 1
                counts[3] += 1
                out.primitives[-1] = prev = "none"
                continue
            t0, t1, count = p.phones[span[0]][1], p.phones[span[1]][2], span[1] - span[0] + 1
        else:
            t0 = max(0.0, e.time - A["lead_phones"] * A["phone_s"])
            t1, count = t0 + nph * A["phone_s"], 0
        scale = AM["strength_floor"] + (1 - AM["strength_floor"]) * e.strength
        if axis == "x":
            amp = amp_x * (1 if down else -1)
        elif axis == "y":
            amp = amp_y * side
        elif axis == "z":
            amp = amp_z * side
        else:   # diagonal: x and y together, the amplitude split over both axes
            amp = math.hypot(amp_x, amp_y) / math.sqrt(2) * (1 if down else -1)
        mv = Movement(kind, axis, t0, t1, amp * scale, count, k, ratio=ratio, main=pers["overshoot"]["main"],
                      yaw_sign=side)
        if kind == "swing":
            j = bisect.bisect_right(marks, t1 + 0.05)
            if abrupt and j < len(marks):
                mv.ret, mv.ret_s = marks[j], pers["swing"]["return_s"]
            else:
                mv.ret, mv.ret_s = t1, drift
        out.movements.append(mv)


def _plan_initial(p: Prosody, pers: Personality, rng: np.random.Generator, out: Plan) -> None:
    ini = pers["initial"]
    for s, _ in out.speech:
        out.onsets.append(s)
        take = rng.random() < ini["probability"]
        d, u = ini["down"].sample(rng), ini["up"].sample(rng)
        if not take:
            continue
        t0 = max(0.0, s - ini["lead_s"])
        out.initials.append(s)
        out.movements.append(Movement("initial", "x", t0, t0 + ini["down_s"] + ini["up_s"], -u, 0,
                                      down=d, main=ini["down_s"] / (ini["down_s"] + ini["up_s"])))


def _plan_brows(p: Prosody, pers: Personality, rng: np.random.Generator, out: Plan) -> None:
    B = pers["brows"]
    for e in p.of_type("accent"):
        take = rng.random() < B["accent"]
        a = B["accent_raise"].sample(rng)
        if take:
            out.brows.append((e.time - B["rise_s"] / 2, e.time + B["rise_s"] / 2, max(e.end, e.time + 0.05), a))
    for e in p.of_type("question_end"):
        a = B["question_raise"].sample(rng)
        out.brows.append((e.time - B["rise_s"] / 2, e.time + B["rise_s"] / 2, max(e.end, e.time + 0.1), a))


def _in(t: float, iv: list[tuple[float, float]]) -> bool:
    return any(s <= t < e for s, e in iv)


def _plan_blinks(p: Prosody, pers: Personality, rng: np.random.Generator, out: Plan) -> None:
    """A renewal process in rescaled time (gamma intervals, shape 4), at the conversation rate in speech and
    the rest rate in silence; blinks in speech snap to a word start with probability ``word_start``."""
    K = pers["blink"]
    dur = out.duration
    if dur <= 0:
        return
    step = 0.01
    grid = np.arange(0.0, dur, step)
    rate = np.full(grid.size, K["rest_per_min"] / 60.0)
    for s, e in out.speech:
        rate[(grid >= s) & (grid < e)] = K["conversation_per_min"] / 60.0
    hazard = np.concatenate([[0.0], np.cumsum(rate * step)])
    words = np.array(p.words, float)
    acc = float(rng.gamma(4.0, 0.25)) * rng.random()  # the first blink: a stationary (random) phase
    last = -math.inf
    while True:
        i = int(np.searchsorted(hazard, acc))
        if i >= grid.size:
            break
        t = float(grid[i])
        snap = rng.random() < K["word_start"]
        close, hold, opn = K["close_s"].sample(rng), K["hold_s"].sample(rng), K["open_s"].sample(rng)
        acc += float(rng.gamma(4.0, 0.25))
        if snap and words.size and _in(t, out.speech):
            near = words[(np.abs(words - t) <= K["snap_s"]) & (words >= last + K["min_gap_s"])]
            if near.size:
                t = float(near[np.argmin(np.abs(near - t))]) - close / 2  # closed as the word begins
        t = max(t, last + K["min_gap_s"], 0.0)
        if t + close >= dur:
            break
        out.blinks.append((t, close, hold, opn))
        last = t
        acc = max(acc, float(np.interp(t, grid, hazard[:-1])) + 1e-6)


def _plan_gaze(p: Prosody, pers: Personality, rng: np.random.Generator, out: Plan) -> None:
    G = pers["gaze"]
    t = 0.0
    accents = [e.time for e in p.of_type("accent")]
    while True:
        rate = (G["speech_per_min"] if _in(t, out.speech) else G["idle_per_min"]) / 60.0
        t += float(rng.exponential(1.0 / rate)) if rate > 0 else math.inf
        if t >= out.duration:
            break
        out.saccades.append((t, G["yaw"].sample(rng), G["pitch"].sample(rng)))
    for a in accents:
        if rng.random() < G["return_on_accent"]:
            out.saccades.append((a, 0.0, 0.0))
    out.saccades.sort()


def _profile(m: Movement, t: np.ndarray) -> np.ndarray:
    """(T,) the movement's profile (× amplitude) at times ``t``."""
    y = np.zeros(t.size)
    D = max(m.end - m.start, 1e-6)
    u = (t - m.start) / D
    if m.kind == "nod":
        inside = (u >= 0) & (u <= 1)
        y[inside] = 0.5 * (1 - np.cos(2 * np.pi * u[inside]))
        return y * m.amplitude
    if m.kind in ("overshoot", "initial"):
        mm = min(max(m.main, 0.05), 0.95)
        first = (u >= 0) & (u < mm)
        second = (u >= mm) & (u <= 1)
        w = 0.5 * (1 - np.cos(2 * np.pi * u[first] / mm))
        v = 0.5 * (1 - np.cos(2 * np.pi * (u[second] - mm) / (1 - mm)))
        if m.kind == "overshoot":
            y[first], y[second] = w * m.amplitude, -m.ratio * v * m.amplitude
        else:   # initial: slight down (+down degrees) then the up nod (amplitude < 0)
            y[first], y[second] = w * m.down, v * m.amplitude
        return y
    # swing: rise, hold, return
    rise = _smooth(u)
    back = 1 - _smooth((t - m.ret) / max(m.ret_s, 1e-6))
    return np.minimum(rise, back) * m.amplitude


def soft_limit(x: np.ndarray, lim: float) -> np.ndarray:
    """x unchanged up to 0.7·lim in magnitude, then saturating smoothly (tanh, C¹) towards ±lim."""
    k = 0.7 * lim
    a = np.abs(x)
    over = a > k
    y = x.copy()
    if lim > 0 and over.any():
        y[over] = np.sign(x[over]) * (k + (lim - k) * np.tanh((a[over] - k) / (lim - k)))
    elif lim <= 0:
        y[:] = 0.0
    return y


def render(pl: Plan, times: np.ndarray) -> np.ndarray:
    """(T, 68) float64 FAP values of the plan at ``times`` (s); columns of :data:`LAYER_FAPS` are set."""
    pers = pl.personality
    t = np.asarray(times, np.float64)
    out = np.zeros((t.size, 68))
    head = np.zeros((t.size, 3))   # degrees about x, y, z
    for m in pl.movements:
        lo_t = m.start
        hi_t = m.end if m.kind != "swing" else max(m.end, m.ret + m.ret_s)
        i0, i1 = np.searchsorted(t, [lo_t, hi_t + 1e-9])
        if i1 <= i0:
            continue
        f = _profile(m, t[i0:i1])
        if m.axis == "x":
            head[i0:i1, 0] += f
        elif m.axis == "y":
            head[i0:i1, 1] += f
        elif m.axis == "z":
            head[i0:i1, 2] += f
        else:
            head[i0:i1, 0] += f
            head[i0:i1, 1] += np.abs(f) * m.yaw_sign
    # idle sway: full in silence, speech_scale in speech (C¹ transitions over 0.3 s)
    idle = pers["idle"]
    sp = np.zeros(t.size)
    for s, e in pl.speech:
        i0, i1 = np.searchsorted(t, [s - 0.3, e + 0.3])
        tt = t[i0:i1]
        sp[i0:i1] = np.maximum(sp[i0:i1], np.minimum(_smooth((tt - s + 0.3) / 0.3), _smooth((e + 0.3 - tt) / 0.3)))
    scale = idle["head"] * (1 - sp * (1 - idle["speech_scale"]))
    per = np.array(idle["periods_s"])
    for ax, w in ((0, 1.0), (1, 0.8), (2, 0.4)):
        s = np.sin(2 * np.pi * t[:, None] / per[None, :] + pl.idle_phase[ax][None, :]).sum(axis=1) / 3
        head[:, ax] += w * scale * s
    head = soft_limit(head, pers["limits"]["head"]) * AU_PER_DEG
    out[:, 47:50] = np.clip(head, -316200, 316200)
    # brows: envelopes combined by maximum
    B = pers["brows"]
    brow = np.zeros(t.size)
    for s, pk, hold, a in pl.brows:
        i0, i1 = np.searchsorted(t, [s, hold + B["fall_s"]])
        tt = t[i0:i1]
        env = np.minimum(_smooth((tt - s) / max(pk - s, 1e-6)), 1 - _smooth((tt - hold) / max(B["fall_s"], 1e-6)))
        brow[i0:i1] = np.maximum(brow[i0:i1], a * env)
    for faps, share in (((31, 32), B["inner"]), ((33, 34), B["middle"]), ((35, 36), B["outer"]),
                        ((37, 38), B["squeeze"])):
        for fap in faps:
            out[:, fap - 1] = share * brow
    # blinks: fast close, hold, slower open
    K = pers["blink"]
    lid = np.zeros(t.size)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    for s, c, h, o in pl.blinks:
        h = max(h, dt)       # closed on at least one frame: at 25 fps a 30 ms hold could fall between frames
        i0, i1 = np.searchsorted(t, [s, s + c + h + o])
        tt = t[i0:i1]
        lid[i0:i1] = np.maximum(lid[i0:i1], np.minimum(_smooth((tt - s) / max(c, 1e-6)), 1 - _smooth((tt - s - c - h) / max(o, 1e-6))))
    out[:, 18] = out[:, 19] = K["close_top"] * lid
    out[:, 20] = out[:, 21] = K["close_bottom"] * lid
    # gaze: hold each fixation, move over move_s
    G = pers["gaze"]
    yaw, pitch = np.zeros(t.size), np.zeros(t.size)
    cy = cp = 0.0
    mv = max(G["move_s"], 1e-6)
    for ts, y, pt in pl.saccades:
        i0, i1 = np.searchsorted(t, [ts, ts + mv])
        ramp = _smooth((t[i0:i1] - ts) / mv)
        yaw[i0:i1] += (y - cy) * ramp
        pitch[i0:i1] += (pt - cp) * ramp
        yaw[i1:] += y - cy
        pitch[i1:] += pt - cp
        cy, cp = y, pt
    out[:, 22] = out[:, 23] = yaw * AU_PER_DEG
    out[:, 24] = out[:, 25] = pitch * AU_PER_DEG
    return out


def layer_mask() -> np.ndarray:
    """(68,) bool: the FAPs the prosody layer writes."""
    m = np.zeros(68, bool)
    m[[f - 1 for f in LAYER_FAPS]] = True
    return m


def generate(prosody: Prosody, personality: Personality | str | None = None, fps: float = 25.0,
             seed: int | None = None, n_frames: int | None = None) -> tuple[FapStream, Plan]:
    """(FapStream of the layer alone, its Plan): frames 0..⌈duration·fps⌉−1 (D6) unless ``n_frames``."""
    pl = plan(prosody, personality, seed)
    n = int(n_frames if n_frames is not None else max(1, math.ceil(prosody.duration * fps - 1e-9)))
    st = FapStream.empty(n, fps=fps, name="mpeg4fa-prosody")
    vals = render(pl, st.times)
    mask = layer_mask()
    st.mask[:, mask] = True
    st.values[:, mask] = vals[:, mask].astype(np.float32)
    return st, pl
