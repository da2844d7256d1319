"""Make the batch report shown in docs/batch.md: a small corpus (the real streams of ../shared/realdata,
streams lip-synced from its eSpeak NG timings, generated streams and one broken file) run through
``mpeg4fa batch`` convert, validate, quality and render into one folder, then a screenshot of its
report.html with headless Chromium.

Usage: ``python tools/batch_report_demo.py OUT_DIR [--png docs/img/batch_report.png]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "realdata"
sys.path.insert(0, str(ROOT / "tests"))

from batch_corpus import make_stream  # noqa: E402

MPEG4FA = str(Path(sys.executable).with_name("mpeg4fa"))
CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--hide-scrollbars", "--virtual-time-budget=2000"]


def sh(*args: str) -> None:
    print("$ mpeg4fa", " ".join(args[:4]), "...", flush=True)
    r = subprocess.run([MPEG4FA, *args], env=dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow"))
    if r.returncode not in (0, 1):
        sys.exit(r.returncode)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--png", type=Path, default=None, help="screenshot of report.html (headless Chromium)")
    args = ap.parse_args()
    src = args.out / "corpus"
    shutil.rmtree(args.out, ignore_errors=True)
    (src / "speech").mkdir(parents=True)
    for p in sorted(REAL.glob("*/*.fap")):
        (src / p.parent.name).mkdir(exist_ok=True)
        shutil.copy(p, src / p.parent.name / p.name)
    for p in sorted((REAL / "speech").glob("*.json")):
        shutil.copy(p, src / "speech" / p.name)
        sh("lipsync", str(src / "speech" / p.name), "-o", str(src / "speech" / (p.stem + ".fap")))
    for k in range(3):
        make_stream(src / "generated" / f"gen_{k}.fap", k, frames=40)
    (src / "generated" / "broken.fap").write_text(
        "2.1 broken 25 2\n" + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n0 100\n"
        + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n1 12x\n")
    report = args.out / "batch"
    every = str(src / "**" / "*.fap")
    sh("batch", "convert", every, "--out", str(report), "-q")
    sh("batch", "validate", every, "--out", str(report), "--no-motion", "-q")
    sh("batch", "quality", str(src / "speech" / "*.fap"), "--out", str(report), "--base", str(src), "-q")
    sh("batch", "render", str(src / "speech" / "*.fap"), str(src / "xface" / "joy.fap"), "--out", str(report),
       "--base", str(src), "--size", "128", "-q")
    print(f"report: {report / 'report.html'}")
    if args.png:
        chromium = shutil.which("chromium") or "/usr/bin/chromium"
        args.png.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([chromium, *CHROMIUM_FLAGS, f"--screenshot={args.png.resolve()}", "--window-size=1720,900",
                        (report / "report.html").resolve().as_uri()], check=True, capture_output=True)
        print(f"screenshot: {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
