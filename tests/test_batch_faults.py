"""Faults in ``mpeg4fa batch`` (issue 27): a worker killed in the middle of a batch (a real Dask
LocalCluster with scheduler and worker processes; the local process pool), Ctrl-C (SIGINT to the CLI
process) leaving a manifest that resumes, and an existing cluster reached with ``--scheduler``."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import psutil
import pytest
from distributed import Client, LocalCluster

from batch_corpus import MPEG4FA, checksums, cli, corpus, records
from mpeg4fa.batch import DaskEngine, LocalEngine, run_batch
from mpeg4fa.errors import ValidationError

N = 14


@pytest.fixture(scope="module")
def streams(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("faults")
    corpus(root / "in", N, frames=12)
    return root / "in"


@pytest.fixture(scope="module")
def reference(streams, tmp_path_factory) -> dict[str, str]:
    """Checksums of every item run in one process (the expected bytes)."""
    out = tmp_path_factory.mktemp("ref")
    res = run_batch("decode", [str(streams / "*.fap")], out, {}, engine="serial", report=False)
    assert res.done == N
    return checksums(out / "batch-decode.jsonl")


def _once_each(manifest: Path) -> None:
    recs = records(manifest)
    assert Counter(r["id"] for r in recs) == Counter({f"gen_{k:03d}.fap": 1 for k in range(N)})
    assert {r["state"] for r in recs} == {"done"}


def test_dask_worker_killed_mid_batch(streams, reference, tmp_path):
    """A real LocalCluster (scheduler, 2 worker processes under nannies): one worker is SIGKILLed while it
    runs an item (two items per Dask task); the batch finishes with every item done exactly once and the
    reference bytes."""
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
        killed: list[int] = []

        def kill_one(rec):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            assert busy, "no worker is running an item"
            pid = pids[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        out = tmp_path / "out"
        res = run_batch("decode", [str(streams / "*.fap")], out, {}, engine=DaskEngine(client=client, chunk=2),
                        on_item=kill_one)
        assert killed
        assert (res.done, res.failed, res.left) == (N, 0, 0)
        _once_each(out / "batch-decode.jsonl")
        assert checksums(out / "batch-decode.jsonl") == reference
        # the victim is gone (its nanny may have started a new worker process, which is another pid)
        victim = killed[0]
        assert not psutil.pid_exists(victim) or psutil.Process(victim).status() == psutil.STATUS_ZOMBIE


def test_local_worker_killed_mid_batch(streams, reference, tmp_path):
    """The process pool: a worker process SIGKILLed mid-batch; the pool is restarted and nothing is lost."""
    killed: list[int] = []

    def kill_one(rec):
        if killed:
            return
        kids = psutil.Process().children(recursive=True)
        assert kids
        kids[0].kill()
        killed.append(kids[0].pid)

    out = tmp_path / "out"
    res = run_batch("decode", [str(streams / "*.fap")], out, {}, engine=LocalEngine(2), on_item=kill_one)
    assert killed
    assert (res.done, res.failed, res.left) == (N, 0, 0)
    _once_each(out / "batch-decode.jsonl")
    assert checksums(out / "batch-decode.jsonl") == reference


def test_sigint_leaves_a_manifest_that_resumes(streams, reference, tmp_path):
    out = tmp_path / "out"
    manifest = out / "batch-decode.jsonl"
    proc = subprocess.Popen([MPEG4FA, "batch", "decode", str(streams / "*.fap"), "--out", str(out), "-j", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if manifest.is_file() and len(records(manifest)) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "run the same command to resume" in err
    first = records(manifest)
    assert 2 <= len(first) < N and {r["state"] for r in first} == {"done"}
    assert (out / "report.html").is_file()
    r = cli("batch", "decode", str(streams / "*.fap"), "--out", str(out), "-j", "2")
    assert r.returncode == 0, r.stderr
    assert f"{N} items: {N} done ({len(first)} already), 0 failed" in r.stderr
    _once_each(manifest)
    assert checksums(manifest) == reference


def test_unreachable_scheduler_is_one_error(tmp_path):
    with pytest.raises(ValidationError, match="cannot reach the Dask scheduler") as exc:
        with DaskEngine("tcp://127.0.0.1:1", connect_timeout=1):
            pass
    assert exc.value.location() == "tcp://127.0.0.1:1"


def test_existing_cluster_via_scheduler_option(streams, reference, tmp_path):
    """`dask scheduler` and `dask worker` as their own processes; the CLI connects with --scheduler."""
    dask = str(Path(sys.executable).with_name("dask"))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                       "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "out"
        r = cli("batch", "decode", str(streams / "*.fap"), "--out", str(out), "--scheduler", addr)
        assert r.returncode == 0, r.stderr
        assert f"{N} items: {N} done, 0 failed" in r.stderr and "on dask×1" in r.stderr
        assert checksums(out / "batch-decode.jsonl") == reference
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
