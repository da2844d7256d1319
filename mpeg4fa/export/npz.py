"""NPZ writer: the decoder's own layout (a contract; see docs/decoder.md).

Members (all plain ``.npy``, no pickles; ``numpy.load(path)`` reads them):

=================  ==================  ===============================================================
``frame``          (T,) int64          frame numbers (D6)
``time``           (T,) float64        seconds
``mesh_names``     (M,) str            mesh instance names (DEF name or ``mesh<k>``), document order
``points_000``     (T, N, 3) float32   mesh 0's points per frame, Face frame (D9); then ``points_001`` ...
``faces_000``      (F, 3) int32        mesh 0's triangles; then ``faces_001`` ...
``fps``            () float64          frame rate
``feature_points`` (84, 3) float64     neutral Face-frame feature points, NaN rows where missing (only if
                                       the model has any)
=================  ==================  ===============================================================

Streaming: ``write`` also takes an iterable of Animation chunks (``mpeg4fa.animate.decode_iter``); the
points are streamed into the zip (ZIP64) with ``.npy`` headers for the final shape, so memory does not grow
with the stream's length.  Meshes after the first are spooled through temporary files beside the output.  The
next chunk is produced (decoded) in a thread while the current one is written (issue 20: writing overlaps
decoding; at most two chunks beyond the one being written are alive).
"""

from __future__ import annotations

import os
import queue
import tempfile
import threading
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from .._io import atomic_path
from ..errors import ExportError


def _header(f: BinaryIO, shape: tuple[int, ...], dtype: np.dtype) -> None:
    np.lib.format.write_array_header_2_0(f, {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)),
                                            "fortran_order": False, "shape": tuple(int(s) for s in shape)})


def _open(zf: zipfile.ZipFile, name: str):
    """A member opened for writing with a fixed time stamp (1980-01-01), so that the same animation gives the
    same bytes whenever it is written (batch outputs are compared by checksum)."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zf.compression
    info.external_attr = 0o644 << 16
    return zf.open(info, "w", force_zip64=True)


def _member(zf: zipfile.ZipFile, name: str, arr: np.ndarray) -> None:
    with _open(zf, name + ".npy") as f:
        np.lib.format.write_array(f, arr if arr.flags.c_contiguous else arr.copy(order="C"), allow_pickle=False)


class _ReadAhead:
    """Iterate ``items`` one item ahead in a worker thread: the next chunk decodes while the caller writes this
    one (the decoder's kernel and file writes release the GIL).  An exception of the producer is raised by the
    ``next`` that reaches it; :meth:`close` stops the producer early (the writer failed)."""

    _END = object()

    def __init__(self, items: Iterable[Any]) -> None:
        self._q: queue.Queue = queue.Queue(maxsize=1)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._produce, args=(iter(items),), name="mpeg4fa-npz-ahead",
                                        daemon=True)
        self._thread.start()

    def _put(self, item: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _produce(self, it) -> None:
        try:
            for item in it:
                if not self._put((True, item)):
                    return
            self._put((True, self._END))
        except BaseException as exc:          # handed to the consumer, raised there
            self._put((False, exc))

    def __iter__(self) -> _ReadAhead:
        return self

    def __next__(self) -> Any:
        ok, item = self._q.get()
        if not ok:
            raise item
        if item is self._END:
            raise StopIteration
        return item

    def close(self) -> None:
        self._stop.set()
        while True:                          # unblock a producer waiting to put
            try:
                self._q.get_nowait()
            except queue.Empty:
                break
        self._thread.join(timeout=60)


def write(animation: Any, path: str | Path, *, compress: bool = False, **options: Any) -> list[Path]:
    """Write an Animation (or an iterable of Animation chunks) to ``path`` (.npz); returns ``[path]``.

    ``compress``: deflate the members (smaller, slower).  Other exporter options (e.g. ``bake``) do not apply
    to NPZ and are refused.
    """
    from ..animate.animation import Animation

    options.pop("format", None)
    options.pop("progress", None)  # the CLI shows progress while decoding
    unknown = {k for k, v in options.items() if v not in (None, False)}
    if unknown:
        raise ExportError(f"{path}: the npz format takes no option(s) {', '.join(sorted(unknown))}")
    path = Path(path)
    ahead = None
    if isinstance(animation, Animation):
        it: Any = iter([animation])
        total: int | None = animation.n_frames
    else:
        it = ahead = _ReadAhead(animation)
        total = None
    try:
        return _write(it, path, compress, total)
    finally:
        if ahead is not None:
            ahead.close()


def _write(it: Any, path: Path, compress: bool, total: int | None) -> list[Path]:
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    try:
        first = next(it)
    except StopIteration:
        raise ExportError(f"{path}: nothing to write (no animation chunks)") from None
    if total is None:
        total = first.meta.get("n_frames_total")
    n_meshes = len(first.meshes)
    frames: list[np.ndarray] = []
    times: list[np.ndarray] = []
    written = 0
    with atomic_path(path) as tmp, tempfile.TemporaryDirectory(prefix=".npz-", dir=path.parent or ".") as spool:
        spool_files = [open(os.path.join(spool, f"m{k}.bin"), "w+b") for k in range(n_meshes)]
        try:
            with zipfile.ZipFile(tmp, "w", compression=method, allowZip64=True) as zf:
                direct = None
                if total is not None and n_meshes:
                    direct = _open(zf, "points_000.npy")
                    m0 = first.meshes[0]
                    _header(direct, (total,) + m0.points.shape[1:], np.dtype(np.float32))
                try:
                    written = _stream_points(path, it, first, n_meshes, direct, spool_files, frames, times)
                finally:
                    if direct is not None:
                        direct.close()             # (an error above must not leave the member open)
                if total is not None and written != total:
                    raise ExportError(f"{path}: expected {total} frames, got {written}")
                for k, m in enumerate(first.meshes):
                    if k == 0 and direct is not None:
                        continue
                    f = spool_files[k]
                    f.seek(0)
                    with _open(zf, f"points_{k:03d}.npy") as out:
                        _header(out, (written,) + m.points.shape[1:], np.dtype(np.float32))
                        while True:
                            buf = f.read(1 << 24)
                            if not buf:
                                break
                            out.write(buf)
                for k, m in enumerate(first.meshes):
                    _member(zf, f"faces_{k:03d}", np.asarray(m.faces, np.int32).reshape(-1, 3))
                _member(zf, "frame", np.concatenate(frames) if frames else np.zeros(0, np.int64))
                _member(zf, "time", np.concatenate(times) if times else np.zeros(0))
                names = [m.name for m in first.meshes]
                _member(zf, "mesh_names", np.array(names, dtype=f"<U{max([1] + [len(n) for n in names])}"))
                _member(zf, "fps", np.array(float(first.fps)))
                if first.feature_points is not None:
                    _member(zf, "feature_points", np.asarray(first.feature_points, np.float64))
        finally:
            for f in spool_files:
                f.close()
    return [path]


def read(path: str | Path) -> dict[str, np.ndarray]:
    """Load an NPZ written by :func:`write` into a dict of arrays (for tests and tools)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _stream_points(path: Path, it: Any, first: Any, n_meshes: int, direct: Any, spool_files: list,
                   frames: list, times: list) -> int:
    """Write every chunk's points (mesh 0 into the open member ``direct`` when there is one, the others into
    their spool files), collecting frame numbers and times; returns the frames written."""
    written = 0
    chunk = first
    while chunk is not None:
        if len(chunk.meshes) != n_meshes:
            raise ExportError(f"{path}: animation chunks disagree on the number of meshes")
        frames.append(np.asarray(chunk.frame_numbers, np.int64))
        times.append(np.asarray(chunk.times, np.float64))
        written += chunk.n_frames
        for k, m in enumerate(chunk.meshes):
            data = np.ascontiguousarray(m.points, dtype=np.float32)
            if data.shape[1:] != first.meshes[k].points.shape[1:]:
                raise ExportError(f"{path}: mesh {k} changes its point count between chunks")
            if k == 0 and direct is not None:
                direct.write(data.data.cast("B"))
            else:
                spool_files[k].write(data.data.cast("B"))
        chunk = next(it, None)
    return written
