"""PFAP bit rates and latency (docs/pfap.md §9) against the issue's goals (#26).

- bit rate (RTP header + payload bits per media second) of a text with many expressions — the paper's
  "less than 800 b/s for text with many facial expressions" — with and without the visual-prosody FAPs, and
  of plain speech; also with UDP/IPv4 headers (28 bytes a packet) for reference;
- end-to-end latency on loopback: text -> espeak-ng -> packets -> UDP -> receiver -> first FAP frame (the
  receiver's 0.1 s jitter buffer included), median of a few runs;
- the expression state after 10 % and 30 % loss with reordering (a relay in this process).

Run: ``.venv/bin/python -P benchmarks/pfap.py`` (under 30 s).
"""

from __future__ import annotations

import random
import socket
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_model, load_average  # noqa: E402
from _record import record  # noqa: E402

from mpeg4fa.pfap import PfapReceiver, Timeline, encode, packetize, script_from_text, send_packets  # noqa: E402

GOAL_BPS = 800.0
GOAL_LATENCY_S = 1.0
EXPR_TEXT = ("Hello :-) I am so glad you called :-D. Oh no, that is sad :-(. But wait :-O, there is more! "
             "Do not be angry >:-( ; everything will be fine ;-). Really :-) I promise :-D. "
             "It was a surprise :-O to all of us, and a little sad :-( too. Smile :-) and wink ;-) again.")
PLAIN_TEXT = ("The weather today is mild with a light wind from the west. In the afternoon clouds will gather over "
              "the hills, and there may be a little rain in the evening. Tomorrow will be drier and warmer.")


def rates() -> list[tuple[str, float, float, int]]:
    out = []
    for name, text, prosody in (("many expressions (phonemes + FAPs 69-74)", EXPR_TEXT, "none"),
                                ("many expressions + visual prosody (lite)", EXPR_TEXT, "lite"),
                                ("many expressions + visual prosody (full)", EXPR_TEXT, "full"),
                                ("plain speech", PLAIN_TEXT, "none"),
                                ("plain speech + visual prosody (lite)", PLAIN_TEXT, "lite")):
        sc = script_from_text(text, prosody=prosody, seed=0).script
        pk = packetize(sc, ssrc=1, seq0=0, ts0=0)
        rtp = sum(len(encode(p)) for p in pk)
        secs = sc.duration_ms / 1000.0
        out.append((name, 8 * rtp / secs, 8 * (rtp + 28 * len(pk)) / secs, len(pk)))
    return out


def latency(runs: int = 3) -> list[float]:
    got = []
    for _ in range(runs):
        with PfapReceiver(port=0, delay=0.1) as rx:
            t0 = time.perf_counter()

            def sender():
                src = script_from_text("Hello :-) nice to see you.", prosody="lite")
                send_packets(packetize(src.script), rx.address, lead=0.3)

            th = threading.Thread(target=sender, daemon=True)
            th.start()
            for _t, _frame in rx.frames(duration=10):
                got.append(time.perf_counter() - t0)
                break
            th.join()
    return got


def loss_run(loss: float, seed: int) -> tuple[int, int, int, bool]:
    """(packets, lost, recovered, expression state equal at every complete packet received)."""
    sc = script_from_text(EXPR_TEXT, prosody="lite", seed=0).script
    pk = packetize(sc, window_ms=500, ssrc=3, seq0=0, ts0=0)
    ref = Timeline()
    for p in pk:
        ref.feed(encode(p))
    rng = random.Random(seed)
    kept = [p for p in pk if rng.random() >= loss]
    for i in range(len(kept) - 1):
        if rng.random() < 0.2:
            kept[i], kept[i + 1] = kept[i + 1], kept[i]
    with PfapReceiver(port=0) as rx:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for p in kept:
            s.sendto(encode(p), rx.address)
        s.close()
        rx.collect(idle=0.3, duration=5)
        tl = rx.timeline
        off = (tl.origin_ts - ref.origin_ts) & 0xFFFFFFFF

        def expr(d):
            return {f: v for f, v in d.items() if f >= 69}

        ok = all(expr(tl.state(t)) == expr(ref.state(t + off)) for t, _, _ in tl.barriers)
        return len(pk), len(pk) - len(kept), tl.stats["recovered_packets"], ok


def main() -> None:
    print(f"CPU: {cpu_model()}  (load {load_average()})")
    print("bit rate (RTP header + PFAP payload; in brackets with UDP/IPv4 headers), window 1 s, dynamic depth 1, "
          "complete every 4th packet:")
    for name, bps, wire, n in rates():
        print(f"  {name:44s} {bps:6.0f} bit/s  ({wire:5.0f} on the wire, {n} packets)  goal < {GOAL_BPS:.0f}: "
              f"{'ok' if bps < GOAL_BPS else 'over'} (ratio {bps / GOAL_BPS:.2f})")
        record("pfap", f"bit rate, {name}", bps, "bit/s", goal=f"< {GOAL_BPS:.0f}",
               detail=f"{wire:.0f} with UDP/IPv4 headers, {n} packets", group="rate",
               summary=name.startswith("many expressions ("))
    lat = latency()
    med = statistics.median(lat)
    print(f"latency text -> first FAP frame (espeak-ng + UDP + 0.1 s jitter buffer): median {med * 1000:.0f} ms of "
          f"{len(lat)} (goal < {GOAL_LATENCY_S * 1000:.0f} ms: {'ok' if med < GOAL_LATENCY_S else 'over'}, "
          f"ratio {med / GOAL_LATENCY_S:.2f})")
    record("pfap", "latency text -> first FAP frame (espeak-ng, UDP loopback, 0.1 s jitter buffer)", med * 1000,
           "ms", goal=f"< {GOAL_LATENCY_S * 1000:.0f}", detail=f"median of {len(lat)}", group="latency",
           summary=True)
    for loss, seed in ((0.10, 1), (0.30, 2)):
        n, lost, rec, ok = loss_run(loss, seed)
        print(f"loss {loss:.0%} + reordering: {lost}/{n} packets lost, {rec} recovered from dynamic recovery, "
              f"expression state equal at every complete-recovery packet: {'yes' if ok else 'NO'}")
        record("pfap", f"loss {loss:.0%} + reordering: expression state mismatches at complete-recovery packets",
               0 if ok else 1, "", goal="== 0", detail=f"{lost}/{n} packets lost, {rec} recovered by dynamic "
               f"recovery", group="loss", fmt=".0f")


if __name__ == "__main__":
    main()
