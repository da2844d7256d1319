"""A local HTTP server for a player folder: 127.0.0.1 only, GET/HEAD, byte ranges (an audio element seeks
with ``Range`` requests; Python's ``SimpleHTTPRequestHandler`` ignores them, so scrubbing would restart the
sound), no directory listings, no caching (a rewritten page is seen on reload)."""

from __future__ import annotations

import http.server
import os
import re
import threading
from functools import partial
from pathlib import Path

from ..errors import ExportError, ValidationError

_RANGE = re.compile(r"bytes=(\d*)-(\d*)$")


class _Handler(http.server.SimpleHTTPRequestHandler):
    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map, ".js": "text/javascript",
                      ".glb": "model/gltf-binary", ".wav": "audio/wav", ".css": "text/css"}

    def log_message(self, format: str, *args: object) -> None:  # the library stays quiet
        pass

    def end_headers(self) -> None:
        self.send_header("Cache-Control", "no-store")
        self.send_header("Accept-Ranges", "bytes")
        super().end_headers()

    def list_directory(self, path):
        self.send_error(404, "no listing")
        return None

    def send_head(self):
        path = self.translate_path(self.path)
        if os.path.isdir(path):
            path = os.path.join(path, "index.html")
        header = self.headers.get("Range")
        if not header or not os.path.isfile(path):
            return super().send_head()
        m = _RANGE.match(header.strip())
        size = os.path.getsize(path)
        if not m or (not m.group(1) and not m.group(2)):
            return super().send_head()
        if m.group(1):
            start = int(m.group(1))
            end = min(int(m.group(2)), size - 1) if m.group(2) else size - 1
        else:
            start, end = max(0, size - int(m.group(2))), size - 1
        if start >= size or end < start:
            self.send_response(416)
            self.send_header("Content-Range", f"bytes */{size}")
            self.end_headers()
            return None
        f = open(path, "rb")
        f.seek(start)
        self.send_response(206)
        self.send_header("Content-Type", self.guess_type(path))
        self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(end - start + 1))
        self.end_headers()
        self._remaining = end - start + 1
        return f

    def copyfile(self, source, outputfile) -> None:
        remaining = getattr(self, "_remaining", None)
        if remaining is None:
            return super().copyfile(source, outputfile)
        while remaining > 0:
            chunk = source.read(min(65536, remaining))
            if not chunk:
                break
            outputfile.write(chunk)
            remaining -= len(chunk)
        self._remaining = None


class SiteServer:
    """A running server: ``url`` (``http://127.0.0.1:PORT/``), ``port``, ``close()``; a context manager."""

    def __init__(self, folder: Path, port: int = 0) -> None:
        handler = partial(_Handler, directory=str(folder))
        try:
            self._httpd = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
        except OSError as exc:
            raise ExportError(f"127.0.0.1:{port}: cannot listen: {exc.strerror or exc}") from None
        self._httpd.daemon_threads = True
        self.port = int(self._httpd.server_address[1])
        self.url = f"http://127.0.0.1:{self.port}/"
        self._thread: threading.Thread | None = None

    def start(self) -> SiteServer:
        """Serve in a background thread."""
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="mpeg4fa-web", daemon=True)
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve in this thread until interrupted."""
        self._httpd.serve_forever()

    def close(self) -> None:
        self._httpd.shutdown() if self._thread else None
        self._httpd.server_close()

    def __enter__(self) -> SiteServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(folder: str | os.PathLike, port: int = 0) -> SiteServer:
    """A server for ``folder`` on 127.0.0.1 (``port`` 0: a free port), not yet started (``.start()`` for a
    background thread, ``.serve_forever()`` to block)."""
    p = Path(folder)
    if not (p / "index.html").is_file():
        raise ValidationError(f"no index.html (write the page first: mpeg4fa web STREAM -o {p})", source=str(p))
    if not 0 <= port <= 65535:
        raise ExportError(f"port {port} must be in 0..65535")
    return SiteServer(p, port)
