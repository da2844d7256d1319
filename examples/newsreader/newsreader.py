"""News reader: a page that reads a text file aloud with prosody, paragraph by paragraph, on ``mpeg4fa
serve``'s live player (the paper's news reader, §VII).

    python examples/newsreader/newsreader.py examples/newsreader/news.txt   # then open the printed URL

Paragraphs are separated by blank lines.  The page asks for one paragraph at a time (``say``), highlights it
while the face reads it (head nods on the accents, brows, blinks: visual prosody), and asks for the next when
the server says the last one ended.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

PAGE = """<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>News reader</title><link rel="icon" href="data:,"><link rel="stylesheet" href="player.css">
<style>#news p { margin: 4px 0; color: #9aa0a6 } #news p.now { color: #e8eaed; font-weight: 600 }</style></head>
<body>
<main id="app">
  <div id="view"><canvas id="face" aria-label="news reader"></canvas></div>
  <div class="live-controls"><button id="read" type="button">Read the news</button></div>
  <div id="news"></div>
  <p id="info"></p>
</main>
<script src="three.bundle.js"></script>
<script src="live-data.js"></script>
<script src="news.js"></script>
<script src="live.js"></script>
<script src="newsreader.js"></script>
</body>
</html>
"""

SCRIPT = """(function () {
  "use strict";
  const live = window.mpeg4faLive, paras = window.NEWS, box = document.getElementById("news");
  const els = paras.map((t) => { const p = document.createElement("p"); p.textContent = t; box.appendChild(p); return p; });
  let k = -1;
  function next() {
    if (k >= 0) els[k].classList.remove("now");
    k += 1;
    live.paragraph = k;
    if (k >= paras.length) { live.finished = true; return; }
    els[k].classList.add("now");
    live.say(paras[k]);
  }
  // the server's end comes when its last message is sent: wait until the page's clock has played it
  live.onend = (m) => setTimeout(next, Math.max(0, m.t - live.state().t) * 1000 + 100);
  document.getElementById("read").addEventListener("click", () => { k = -1; live.finished = false; next(); });
  const q = new URLSearchParams(location.search);
  if (q.get("autoplay") === "1") live.onhello = () => next();
})();
"""


def paragraphs(text: str) -> list[str]:
    """Paragraphs of ``text`` (blank-line separated), each on one line."""
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", text) if p.strip()]


def build(path: Path):
    from mpeg4fa.live import build_server

    paras = paragraphs(Path(path).read_text(encoding="utf-8"))
    data = ("window.NEWS = " + json.dumps(paras) + ";\n").encode()
    return build_server(None, [], page=PAGE, title="News reader",
                        files={"/news.js": data, "/newsreader.js": SCRIPT.encode()}), paras


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Read a text file aloud, paragraph by paragraph, in the browser.")
    ap.add_argument("text", type=Path, nargs="?", default=HERE / "news.txt")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=8767)
    ap.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    args = ap.parse_args(argv)
    try:
        server, paras = build(args.text)
    except OSError as exc:
        print(f"{args.text}: error: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if not paras:
        print(f"{args.text}: error: no paragraphs to read", file=sys.stderr)
        return 2

    def ready(s):
        print(f"news reader ({len(paras)} paragraphs) on {s.url} (Ctrl-C to stop)", file=sys.stderr, flush=True)

    asyncio.run(server.run(args.host, args.port, args.duration, ready))
    return 0


if __name__ == "__main__":
    sys.exit(main())
