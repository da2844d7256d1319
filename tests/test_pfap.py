"""PFAP (docs/pfap.md): the bit-exact codec (worked example, round trip, hypothesis, fuzz), the packetiser and
the receiver's recovery over real UDP sockets on 127.0.0.1 with a relay that drops and reorders packets, bit
rates, latency, and the CLI."""

from __future__ import annotations

import random
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _support import optional
from hypothesis import given, settings
from hypothesis import strategies as st

from mpeg4fa.errors import MissingDependencyError
from mpeg4fa.pfap import (PHONEMES, FapDesc, FapEvent, Packet, PfapError, PfapReceiver, PhonemeDesc,
                          PhonemeEvent, RecoveredFap, RtpHeader, Script, Timeline, decode, encode, packetize,
                          script_from_stream, script_from_text, send_packets, to_stream)

CLI = str(Path(sys.executable).with_name("mpeg4fa"))
#: docs/pfap.md §7, derived there field by field
EXAMPLE = "80e00007000003e812345678" "10320f000568fa4f28b9001f00"
EXPR_TEXT = ("Hello :-) I am so glad you called :-D. Oh no, that is sad :-(. But wait :-O, there is more! "
             "Do not be angry >:-( ; everything will be fine ;-). Really :-) I promise :-D. "
             "It was a surprise :-O to all of us, and a little sad :-( too. Smile :-) and wink ;-) again.")
PLAIN_TEXT = ("The weather today is mild with a light wind from the west. In the afternoon clouds will gather over "
              "the hills, and there may be a little rain in the evening. Tomorrow will be drier and warmer.")


def _espeak():
    from mpeg4fa.speech import espeak

    try:
        espeak.load_library()
    except MissingDependencyError:
        optional("espeak", "libespeak-ng is not installed (apt-get install espeak-ng)")


_CACHE: dict = {}


def _text_script(text=EXPR_TEXT, prosody="lite"):
    _espeak()
    key = (text, prosody)
    if key not in _CACHE:
        _CACHE[key] = script_from_text(text, prosody=prosody, seed=0).script
    return _CACHE[key]


# -- codec ---------------------------------------------------------------------------------------------------
def test_worked_example_decodes_to_the_documented_fields_and_back():
    pkt = decode(bytes.fromhex(EXAMPLE))
    h = pkt.header
    assert (h.seq, h.timestamp, h.ssrc, h.payload_type, h.marker) == (7, 1000, 0x12345678, 96, True)
    assert pkt.recovery == 0 and pkt.depth == 0
    assert pkt.descriptors == (PhonemeDesc(25, 60, 0, 0), PhonemeDesc(45, 250, 1, 60), FapDesc(69, 50, 0, 15, 2))
    assert PHONEMES[25] == "h" and PHONEMES[45] == "aɪ"
    assert encode(pkt).hex() == EXAMPLE
    tl = Timeline()
    tl.feed(bytes.fromhex(EXAMPLE))
    ph = tl.phonemes()
    assert [(p.start_ms, p.duration_ms, p.phoneme, p.f0_hz) for p in ph] == [(0, 60, "h", 0.0), (60, 250, "aɪ", 120.0)]
    assert tl.state(59) == {} and tl.state(60) == {69: 50}       # anchored at /aɪ/


def test_phoneme_table_covers_the_english_and_spanish_sets():
    from mpeg4fa.speech import load_phoneme_set

    for lang in ("en", "es"):
        assert set(load_phoneme_set(lang).phonemes) <= set(PHONEMES)
    assert len(PHONEMES) <= 128 and PHONEMES[0] == "_"


_fap = st.integers(3, 74)


@st.composite
def _fap_amp(draw):
    f = draw(_fap)
    a = draw(st.integers(0, 63)) if f >= 69 else draw(st.integers(-2048, 2047))
    return f, a


@st.composite
def packets(draw):
    header = RtpHeader(draw(st.integers(0, 65535)), draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2**32 - 1)),
                       draw(st.integers(96, 127)), draw(st.booleans()))
    descs = []
    for _ in range(draw(st.integers(0, 12))):
        if draw(st.booleans()):
            ph = draw(st.integers(0, len(PHONEMES) - 1))
            descs.append(PhonemeDesc(ph, draw(st.integers(1, 2047 if ph == 0 else 1000)), draw(st.integers(0, 2)),
                                     draw(st.integers(0, 255))))
        else:
            f, a = draw(_fap_amp())
            descs.append(FapDesc(f, a, draw(st.integers(0, 255)), draw(st.integers(0, 63)), draw(st.integers(0, 2))))
    rec = draw(st.integers(0, 2))
    depth, dyn, comp = 0, (), ()
    if rec == 1:
        depth = draw(st.integers(1, 15))
        dyn = tuple(RecoveredFap(draw(st.integers(1, depth)), draw(st.integers(0, 4095)), *draw(_fap_amp()),
                                 draw(st.integers(0, 63)), draw(st.integers(0, 2)))
                    for _ in range(draw(st.integers(0, 8))))
    elif rec == 2:
        chosen = draw(st.lists(_fap_amp(), max_size=10, unique_by=lambda x: x[0]))
        comp = tuple(sorted((f, a) for f, a in chosen if a != 0))
    return Packet(header, tuple(descs), rec, depth, dyn, comp)


@settings(max_examples=300, deadline=None)
@given(packets())
def test_round_trip_is_bit_exact(p):
    data = encode(p)
    q = decode(data)
    assert q == p
    assert encode(q) == data


def _bad(data: bytes) -> str:
    with pytest.raises(PfapError) as exc:
        decode(data)
    return exc.value.reason


def test_bad_packets_are_refused_with_a_reason():
    good = bytes.fromhex(EXAMPLE)
    assert _bad(good[:5]) == "truncated"
    assert _bad(good[:-2]) == "truncated"
    assert _bad(bytes([0x40]) + good[1:]) == "version"                 # version 1
    assert _bad(good[:12] + bytes([0x30]) + good[13:]) == "descriptor"  # N = 3
    assert _bad(good[:12] + bytes([0xD0]) + good[13:]) == "recovery"    # R = 3
    assert _bad(good + b"\x00") == "trailing"
    hdr = RtpHeader(1, 0, 1)
    body = bytearray(encode(Packet(hdr, (PhonemeDesc(30, 100),))))
    # absurd durations: 0 ms, and 1500 ms for a vowel (duration = bits 7..17 after the packet descriptor)
    for dur in (0, 1500):
        bits = int.from_bytes(body[12:], "big")
        n = (len(body) - 12) * 8
        bits &= ~(((1 << 11) - 1) << (n - 8 - 7 - 11))
        bits |= dur << (n - 8 - 7 - 11)
        assert _bad(bytes(body[:12]) + bits.to_bytes(n // 8, "big")) == "duration"
    assert _bad(encode(Packet(hdr, (PhonemeDesc(30, 100),)))[:12] + bytes([0x10, 0xF6])) == "phoneme"  # id 123


def test_fuzz_never_crashes_the_receiver():
    rng = random.Random(26)
    p = packetize(_synthetic_script(), window_ms=500, ssrc=5, seq0=0, ts0=0)
    seeds = [encode(x) for x in p]
    tl = Timeline()
    n = 0
    for i in range(3000):
        d = bytearray(rng.choice(seeds))
        op = rng.randrange(4)
        if op == 0:
            d = d[:rng.randrange(len(d))]
        elif op == 1:
            for _ in range(rng.randint(1, 4)):
                d[rng.randrange(len(d))] ^= 1 << rng.randrange(8)
        elif op == 2:
            d = bytearray(rng.randbytes(rng.randrange(40)))
        else:
            d[12 + rng.randrange(len(d) - 12)] = rng.randrange(256)
        tl.feed(bytes(d))
        n += 1
    s = tl.stats
    assert s["bad"] > 100 and s["packets"] + s["bad"] + s["duplicates"] + s["foreign"] == n
    assert sum(v for k, v in s.items() if k.startswith("bad_")) == s["bad"]
    to_stream(tl)            # whatever got through still renders


# -- session ---------------------------------------------------------------------------------------------------
def _synthetic_script() -> Script:
    """Phonemes and expressions made in code (no espeak): 8 s, expressions changing every ~0.7 s."""
    rng = random.Random(3)
    phs, t = [], 0
    names = [p for p in PHONEMES if p != "_"]
    while t < 8000:
        d = rng.randint(40, 200)
        phs.append(PhonemeEvent(t, d, rng.choice(names), rng.randint(0, 2), rng.choice([0, 110.0, 130.0])))
        t += d
    evs = []
    for k in range(11):
        evs.append(FapEvent(300 + 700 * k, 69 + k % 6, rng.randint(20, 63), 300))
        evs.append(FapEvent(600 + 700 * k, 69 + (k + 3) % 6, 0, 400))
        evs.append(FapEvent(350 + 700 * k, 48, 170 * rng.randint(-60, 60), 200, 1))   # steps of 170 AU
    return Script(phs, evs, t)


def test_packetize_then_lossless_reception_reproduces_the_script():
    sc = _synthetic_script()
    pk = packetize(sc, window_ms=500, depth=2, complete_every=3, ssrc=9, seq0=65533, ts0=2**32 - 700)
    tl = Timeline()
    for p in pk:
        tl.feed(encode(p))
    got = tl.phonemes()
    want = [p for p in sc.phonemes]
    assert [(p.start_ms, p.duration_ms, p.phoneme, p.stress) for p in got] == \
           [(p.start_ms, p.duration_ms, p.phoneme, p.stress) for p in want]
    assert tl.lost == 0 and tl.stats["complete"] == len(pk[3::3]) + (len(pk) % 3 != 1)
    for t in range(0, 8500, 50):      # the state: every event's target from its (10 ms floored) start on
        exp = {}
        for e in sorted(sc.faps, key=lambda e: e.start_ms):
            if e.start_ms <= t - 10 or (e.start_ms <= t and e.start_ms % 10 == 0):
                exp[e.fap] = e.amplitude
        assert tl.state(t) == {f: a for f, a in exp.items() if a}, t


# -- UDP with loss and reordering --------------------------------------------------------------------------------
class Relay:
    """A UDP relay on 127.0.0.1 that drops a fraction of the datagrams and swaps some neighbours (seeded)."""

    def __init__(self, target, loss, reorder, seed):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.target, self.loss, self.reorder = target, loss, reorder
        self.rng = random.Random(seed)
        self.dropped = self.swapped = self.passed = 0
        self.running = True
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    @property
    def address(self):
        return self.sock.getsockname()

    def run(self):
        held = None
        while self.running:
            try:
                data, _ = self.sock.recvfrom(4096)
            except socket.timeout:
                if held is not None:
                    self.sock.sendto(held, self.target)
                    held = None
                continue
            if self.rng.random() < self.loss:
                self.dropped += 1
                continue
            if held is None and self.rng.random() < self.reorder:
                held = data                      # goes out after the next one
                self.swapped += 1
                continue
            self.sock.sendto(data, self.target)
            self.passed += 1
            if held is not None:
                self.sock.sendto(held, self.target)
                held = None

    def close(self):
        self.running = False
        self.thread.join()
        self.sock.close()


def _lossy_run(packets, loss, seed):
    rx = PfapReceiver(port=0)
    relay = Relay(rx.address, loss, 0.3, seed)
    try:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for p in packets:                          # paced fast: 2 ms apart
            out.sendto(encode(p), relay.address)
            time.sleep(0.002)
        out.close()
        rx.collect(idle=0.4, duration=10)
    finally:
        relay.close()
        rx.close()
    return rx, relay


def _abs(tl, t_ms):
    return (tl.origin_ts + t_ms) & 0xFFFFFFFF


@pytest.mark.parametrize("loss,seed", [(0.10, 1), (0.30, 2)])
def test_expression_state_recovers_within_one_interval_and_phonemes_never_drift(loss, seed):
    sc = _synthetic_script()
    pk = packetize(sc, window_ms=500, depth=1, complete_every=4, ssrc=77, seq0=40000, ts0=123456)
    ref = Timeline()
    for p in pk:
        ref.feed(encode(p))
    rx, relay = _lossy_run(pk, loss, seed)
    tl = rx.timeline
    assert relay.dropped > 0 and relay.swapped > 0
    assert tl.stats["packets"] + relay.dropped == len(pk)
    assert 0 < tl.lost <= relay.dropped or tl.lost == relay.dropped == 0
    # no phoneme drifts: every received phoneme sits at its sender time, in absolute RTP time
    want = {(_abs(ref, p.start_ms), p.duration_ms, p.phoneme) for p in ref.phonemes()}
    got = [(_abs(tl, p.start_ms), p.duration_ms, p.phoneme) for p in tl.phonemes()]
    assert got and all(g in want for g in got)
    # the expression state equals the sender's at every complete-recovery packet received ...
    assert tl.barriers
    for t, _, _ in tl.barriers:
        a = _abs(tl, t)
        assert tl.state(t) == ref.state((a - ref.origin_ts) & 0xFFFFFFFF)
    # ... and the expression state (FAPs 69..74) is the sender's again within one recovery interval: a
    # mismatch at packet k is gone at the next complete-recovery packet (k' = next multiple of 4) if it came
    def expr(state):
        return {f: v for f, v in state.items() if f >= 69}

    interval = 4
    ts_ref = [(p.header.timestamp - ref.origin_ts) & 0xFFFFFFFF for p in pk]
    got_seqs = {(s - 40000) for s in tl.received}
    first_seq = tl.first_seq - 40000

    def rx_time(k):
        return (ts_ref[k] + ref.origin_ts - tl.origin_ts + 2**31) % 2**32 - 2**31

    mismatches = 0
    for k in range(first_seq, len(pk)):
        if expr(tl.state(rx_time(k))) == expr(ref.state(ts_ref[k])):
            continue
        mismatches += 1
        since = k // interval * interval                   # the last complete-recovery packet at or before k
        assert any(j not in got_seqs for j in range(max(since - 1, 0), k + 1)), k   # caused by a loss since
        k2 = (k // interval + 1) * interval
        if k2 < len(pk) and k2 in got_seqs:
            assert expr(tl.state(rx_time(k2))) == expr(ref.state(ts_ref[k2])), (k, k2)
    assert mismatches < len(pk) - first_seq
    # the state at the end is the sender's when the closing complete-recovery packet came
    if len(pk) - 1 in got_seqs:
        assert tl.state(10**7) == ref.state(10**7)


def test_bit_rates_against_the_goal():
    _espeak()
    rates = {}
    for name, text, prosody in (("expressions", EXPR_TEXT, "none"), ("expressions+prosody", EXPR_TEXT, "lite"),
                                ("plain", PLAIN_TEXT, "none")):
        sc = _text_script(text, prosody)
        pk = packetize(sc, ssrc=1, seq0=0, ts0=0)
        rates[name] = 8 * sum(len(encode(p)) for p in pk) / (sc.duration_ms / 1000)
    assert rates["expressions"] < 800, rates          # the paper's figure
    assert rates["plain"] < 800, rates
    assert rates["expressions+prosody"] < 1000, rates
    sc = _text_script(EXPR_TEXT, "none")
    assert sum(1 for e in sc.faps if e.fap >= 69) >= 16                # many expressions indeed


def test_text_to_first_fap_frame_latency_over_udp():
    _espeak()
    rx = PfapReceiver(port=0, delay=0.1)
    try:
        t0 = time.perf_counter()
        result = {}

        def sender():
            src = script_from_text("Hello :-) nice to see you.", prosody="lite")
            send_packets(packetize(src.script), rx.address, lead=0.3)
            result["done"] = True

        th = threading.Thread(target=sender, daemon=True)
        th.start()
        first = None
        frames = 0
        for t, frame in rx.frames(idle=0.5, duration=15):
            if first is None:
                first = time.perf_counter() - t0
            frames += 1
        th.join()
        assert first is not None and first < 2.0, first
        assert frames >= 25 and rx.stats["packets"] >= 1
        assert rx.phoneme_events() and any(p.stress == 1 for p in rx.phoneme_events())
        assert any(p.f0_hz > 60 for p in rx.phoneme_events())
    finally:
        rx.close()


def test_stream_source_round_trip():
    from mpeg4fa.speech import lipsync, parse_timings
    from mpeg4fa.speech.lipsync import apply_expressions, ExpressionMark

    tim = parse_timings("_ 0 0.1\nh 0.1 0.2\na: 0.2 0.5\nl 0.5 0.6\noU 0.6 0.9\n_ 0.9 1.2\n", "x.txt")
    s = lipsync(tim, fps=25).rounded()
    apply_expressions(s, [ExpressionMark(0.3, 1, 50)])
    sc, notes = script_from_stream(s, tolerance=0.5)
    assert not notes
    tl = Timeline()
    for p in packetize(sc, window_ms=200, ssrc=1, seq0=0, ts0=0):
        tl.feed(encode(p))
    back = to_stream(tl, fps=25)
    n = min(back.n_frames, s.n_frames)
    m = s.mask[:n, 2:]
    err = np.abs(back.values[:n, 2:][m] - s.values[:n, 2:][m])
    assert err.max() <= 25, err.max()        # keyframes at 40 ms, 20 ms transition grid
    assert back.mask[:n, 1].any() and (back.expression[:n, 0] == 1).any()


# -- CLI --------------------------------------------------------------------------------------------------------
def _free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def test_cli_send_and_recv(tmp_path):
    _espeak()
    port = _free_port()
    out = tmp_path / "out.fap"
    rx = subprocess.Popen([CLI, "pfap", "recv", "--port", str(port), "-o", str(out), "--idle", "1", "--json"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert rx.stderr.readline().startswith("listening on 127.0.0.1:")
    r = subprocess.run([CLI, "pfap", "send", "Hi there :-)", "--to", f"127.0.0.1:{port}", "--no-realtime"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("sent ")
    so, se = rx.communicate(timeout=60)
    assert rx.returncode == 0, se
    assert '"packets"' in so and out.is_file()
    from mpeg4fa.fap import read_fap

    s = read_fap(out)
    assert s.n_frames > 10 and s.mask[:, 2].any() and s.mask[:, 1].any()


def test_cli_errors_are_one_line_exit_2(tmp_path):
    r = subprocess.run([CLI, "pfap", "send", "hello", "--to", "nowhere"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "error" in r.stderr
    out = tmp_path / "none.fap"
    r = subprocess.run([CLI, "pfap", "recv", "--port", str(_free_port()), "-o", str(out), "--duration", "0.3", "-q"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith(f"{out}: error: nothing written"), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()
    bad = tmp_path / "bad.fap"
    bad.write_text("not a fap file\n")
    r = subprocess.run([CLI, "pfap", "send", str(bad), "--to", "127.0.0.1:9"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith(f"{bad}:1:") and ": error: " in r.stderr.splitlines()[0]
    r = subprocess.run([CLI, "pfap", "recv", "--port", "0", "--serve", "nowhere", "--duration", "1"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "serve" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


@settings(max_examples=40, deadline=None)
@given(st.lists(st.booleans(), min_size=17, max_size=17), st.randoms(use_true_random=False))
def test_any_loss_pattern_keeps_phoneme_times_and_repairs_at_complete_packets(keep, rnd):
    sc = _synthetic_script()
    pk = packetize(sc, window_ms=500, depth=1, complete_every=4, ssrc=2, seq0=65530, ts0=2**32 - 3000)
    ref = Timeline()
    for p in pk:
        ref.feed(encode(p))
    got = [p for p, k in zip(pk, keep + [True] * len(pk)) if k]
    rnd.shuffle(got)                   # any order
    tl = Timeline()
    for p in got:
        tl.feed(encode(p))
    if not got:
        return
    off = (tl.origin_ts - ref.origin_ts) & 0xFFFFFFFF
    want = {(p.start_ms, p.phoneme) for p in ref.phonemes()}
    assert all(((p.start_ms + off) & 0xFFFFFFFF, p.phoneme) in want for p in tl.phonemes())
    for t, _, _ in tl.barriers:
        assert tl.state(t) == ref.state((t + off) & 0xFFFFFFFF)


def test_async_frames_from_a_sender():
    import asyncio

    sc = _synthetic_script()
    pk = packetize(Script(sc.phonemes[:20], [e for e in sc.faps if e.start_ms < 1500], 1500), window_ms=500)

    async def main():
        with PfapReceiver(port=0, delay=0.05) as rx:
            th = threading.Thread(target=send_packets, args=(pk, rx.address), kwargs={"lead": 0.3}, daemon=True)
            th.start()
            out = [(t, f) async for t, f in rx.aframes(idle=0.3, duration=10)]
            th.join()
            return out, rx.stats

    frames, stats = asyncio.run(main())
    assert stats["packets"] == len(pk) and stats["bad"] == 0
    ts = [t for t, _ in frames]
    assert ts == sorted(ts) and len(ts) >= 25
    assert np.allclose(np.diff(ts), 1 / 25)
    assert any(f.mask[1] for _, f in frames) and any(f.faps().get(48) for _, f in frames)
    assert frames[0][1].to_json()["t"] == 0


def test_cli_recv_stops_cleanly_on_ctrl_c(tmp_path):
    import signal

    port = _free_port()
    out = tmp_path / "int.fap"
    rx = subprocess.Popen([CLI, "pfap", "recv", "--port", str(port), "-o", str(out)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert rx.stderr.readline().startswith("listening on 127.0.0.1:")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    pk = packetize(_synthetic_script(), window_ms=500)
    for p in pk:
        s.sendto(encode(p), ("127.0.0.1", port))
    s.close()
    time.sleep(0.5)
    rx.send_signal(signal.SIGINT)
    so, se = rx.communicate(timeout=60)
    assert rx.returncode == 0, se
    assert f"received {len(pk)} packets" in so and out.is_file()


def test_recv_serve_hook_hands_the_receiver_to_mpeg4fa_serve(monkeypatch, tmp_path, capsys):
    """The contract with mpeg4fa.live: ``serve_receiver(rx, host, port, duration=, count=, idle=)``."""
    from mpeg4fa.cli import main

    calls = {}

    def serve_receiver(rx, host, port, duration=None, count=None, idle=None):
        calls.update(host=host, port=port, duration=duration)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.sendto(bytes.fromhex(EXAMPLE), rx.address)
        s.close()
        frames = list(rx.frames(idle=0.2, duration=5))
        calls["frames"] = len(frames)

    import mpeg4fa.live

    monkeypatch.setattr(mpeg4fa.live, "serve_receiver", serve_receiver)   # the contract; end to end: test_live
    out = tmp_path / "served.fap"
    rc = main(["pfap", "recv", "--port", str(_free_port()), "--serve", "127.0.0.1:8765", "-o", str(out),
               "--duration", "3", "-q"])
    assert rc == 0 and out.is_file()
    assert calls["host"] == "127.0.0.1" and calls["port"] == 8765 and calls["frames"] >= 7


def test_cli_send_stream_file(tmp_path):
    from mpeg4fa.fap import write_fap
    from mpeg4fa.speech import lipsync, parse_timings

    s = lipsync(parse_timings("_ 0 0.1\nm 0.1 0.2\na: 0.2 0.6\n_ 0.6 0.8\n", "x.txt"), fps=25).rounded()
    path = tmp_path / "in.fap"
    write_fap(s, path)
    with PfapReceiver(port=0) as rx:
        r = subprocess.run([CLI, "pfap", "send", str(path), "--to", f"127.0.0.1:{rx.address[1]}", "--no-realtime",
                            "--json"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        rx.collect(idle=0.3, duration=5)
        assert '"input": "stream"' in r.stdout and rx.stats["packets"] >= 1 and rx.stats["bad"] == 0
        back = rx.to_stream()
    m = s.mask[:, 2]
    n = min(back.n_frames, s.n_frames)
    assert np.abs(back.values[:n, 2] - s.values[:n, 2]).max() <= 6 and m.any()   # FAP 3 in steps of 4
