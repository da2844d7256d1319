"""Help desk: a page with a text box; a typed question gets a streamed talking answer from a small rule-based
answer table (answers.toml) — the paper's interactive help desk (§VII), on ``mpeg4fa serve``'s live player.

    python examples/helpdesk/helpdesk.py            # then open the printed http://127.0.0.1:PORT/

The page sends ``{"type": "ask", "text": question}`` over the WebSocket; the server picks the answer
(:class:`Answers`) and streams it like typed text: espeak-ng speech in audio chunks, FAP frames with visual
prosody, the face locked to the sound.
"""

from __future__ import annotations

import argparse
import asyncio
import re
import sys
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent

PAGE = """<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>Help desk</title><link rel="icon" href="data:,"><link rel="stylesheet" href="player.css"></head>
<body>
<main id="app">
  <h1 style="margin: 0; font-size: 20px">Help desk</h1>
  <div id="view"><canvas id="face" aria-label="help desk agent"></canvas></div>
  <form id="askform" class="live-controls">
    <input id="question" type="text" aria-label="your question" placeholder="Ask about opening hours, delivery, returns, payment">
    <button id="ask" type="submit">Ask</button>
  </form>
  <p id="answer" aria-live="polite"></p>
  <p id="info"></p>
</main>
<script src="three.bundle.js"></script>
<script src="live-data.js"></script>
<script src="live.js"></script>
<script src="helpdesk.js"></script>
</body>
</html>
"""

SCRIPT = """(function () {
  "use strict";
  const live = window.mpeg4faLive, answer = document.getElementById("answer");
  document.getElementById("askform").addEventListener("submit", (e) => {
    e.preventDefault();
    const q = document.getElementById("question").value.trim();
    if (q) { answer.textContent = ""; live.ask(q); }
  });
  live.onmessage = (m) => { if (m.type === "sentence") answer.textContent += (answer.textContent ? " " : "") + m.text; };
})();
"""


class Answers:
    """The rule table: ``rules`` [(keywords, answer)], ``fallback``.  A rule matches when each keyword starts
    a word of the question (case-insensitive)."""

    def __init__(self, path: Path = HERE / "answers.toml") -> None:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        self.fallback = str(data.get("fallback", "Sorry, I do not know."))
        self.rules = [([k.lower() for k in r["keywords"]], str(r["answer"])) for r in data.get("rule", [])]

    def __call__(self, question: str) -> str:
        words = re.findall(r"\w+", question.lower())
        for keys, answer in self.rules:
            if all(any(w.startswith(k) for w in words) for k in keys):
                return answer
        return self.fallback


def build(answers: Path = HERE / "answers.toml"):
    from mpeg4fa.live import build_server

    return build_server(None, [], responder=Answers(answers), page=PAGE, title="Help desk",
                        files={"/helpdesk.js": SCRIPT.encode()})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="A talking help desk in the browser.")
    ap.add_argument("--answers", type=Path, default=HERE / "answers.toml")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=8766)
    ap.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    args = ap.parse_args(argv)
    server = build(args.answers)

    def ready(s):
        print(f"help desk on {s.url} (Ctrl-C to stop)", file=sys.stderr, flush=True)

    asyncio.run(server.run(args.host, args.port, args.duration, ready))
    return 0


if __name__ == "__main__":
    sys.exit(main())
