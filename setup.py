"""Package list and the optional C kernel for setuptools (metadata lives in pyproject.toml).

The top-level ``models/`` and ``facedefs/`` folders ship inside the wheel as ``mpeg4fa._models`` and
``mpeg4fa._facedefs``.  ``mpeg4fa/animate/_fill.c`` (the batch-decode kernel, loaded with ctypes: no Python
API) is compiled when a C compiler is present; without one the install still succeeds and the decoder uses its
numpy GEMM path (``mpeg4fa.animate.kernel.unavailable_reason()`` says why).

The web player's three.js (npm ``three``, pinned in ``tools/web/package-lock.json``) is bundled into
``mpeg4fa/web/_vendor/`` with its licence before the package files are copied (``npm ci`` when
``tools/web/node_modules`` does not hold the pinned version, then ``npm run build``; see docs/web.md) when
setup.py runs, unless the bundle is newer than its inputs.  A build without npm (or whose npm fails) still
succeeds with a warning; ``mpeg4fa web`` then says that three.js is missing.
"""
import json
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, find_packages, setup

ROOT = Path(__file__).resolve().parent


def vendor_three() -> None:
    """Bundle the pinned three.js into mpeg4fa/web/_vendor/ unless the bundle is newer than its inputs."""
    web = ROOT / "tools" / "web"
    bundle = ROOT / "mpeg4fa" / "web" / "_vendor" / "three.bundle.js"
    inputs = [web / n for n in ("package-lock.json", "build.mjs", "entry.js")]
    if not web.is_dir():                                   # an sdist: the bundle ships in it
        return
    if bundle.is_file() and all(bundle.stat().st_mtime >= p.stat().st_mtime for p in inputs if p.exists()):
        return
    npm = shutil.which("npm")
    if npm is None:
        print("warning: npm not found: the web player's three.js is not bundled (mpeg4fa web unavailable)",
              file=sys.stderr)
        return
    pinned = json.loads((web / "package-lock.json").read_text())["packages"]["node_modules/three"]["version"]
    have = web / "node_modules" / "three" / "package.json"
    try:
        if not have.is_file() or json.loads(have.read_text()).get("version") != pinned \
                or not (web / "node_modules" / "esbuild").is_dir():
            subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=web, check=True)
        subprocess.run([npm, "run", "build"], cwd=web, check=True)
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"warning: bundling three.js failed ({exc}): mpeg4fa web unavailable", file=sys.stderr)


# before the package list is made: the bundle's folder is a package of its own (data only)
vendor_three()
_vendor = ["mpeg4fa.web._vendor"] if (ROOT / "mpeg4fa" / "web" / "_vendor" / "three.bundle.js").is_file() else []


fill = Extension(
    "mpeg4fa.animate._fill",
    sources=["mpeg4fa/animate/_fill.c"],
    extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

# the FBA bitstream's inter-plane arithmetic-decoding kernel (mpeg4fa/fba/_arith.c, ctypes), optional likewise
fba = Extension(
    "mpeg4fa.fba._arith",
    sources=["mpeg4fa/fba/_arith.c"],
    extra_compile_args=["-O3"],
    optional=True,
)

# The wheel ships the conformance *cases* (conformance/cases/ as mpeg4fa.conformance.cases, the data of the
# runner package mpeg4fa/conformance/), not their generator (conformance/*.py stays in the checkout).  Each case
# folder is listed as a package of its own so that
# setuptools ships its files on purpose (not as undeclared implicit packages, which it warns about).
_cases = sorted(p.name for p in Path(__file__).resolve().parent.joinpath("conformance", "cases").iterdir()
                if p.is_dir() and p.name.isidentifier())
_case_packages = [f"mpeg4fa.conformance.cases.{c}" for c in _cases]
# facedefs/ subfolders (prosody personalities, rig maps, ...) are data packages of mpeg4fa._facedefs
_facedef_packages = sorted(f"mpeg4fa._facedefs.{p.name}" for p in
                           Path(__file__).resolve().parent.joinpath("facedefs").iterdir()
                           if p.is_dir() and p.name.isidentifier())

setup(
    packages=find_packages(include=["mpeg4fa", "mpeg4fa.*"]) + ["mpeg4fa.spec.data", "mpeg4fa._models",
                                                              "mpeg4fa._facedefs", "mpeg4fa.conformance.cases"]
    + _facedef_packages + _case_packages + _vendor,
    package_dir={"mpeg4fa._models": "models", "mpeg4fa._facedefs": "facedefs",
                 "mpeg4fa.conformance.cases": "conformance/cases"},
    # all package data is declared here (a [tool.setuptools.package-data] table in pyproject.toml would replace
    # this whole mapping, which is how the case folders were once left out of the wheel)
    package_data={
        "mpeg4fa": ["py.typed"],
        "mpeg4fa.spec.data": ["*.csv"],
        "mpeg4fa.scene": ["*.csv"],                      # the BIFS node-data-type tables (D18)
        "mpeg4fa._models": ["*.wrl", "*.wrl.gz", "*.bt", "*.json", "*.toml", "*.md"],
        "mpeg4fa._facedefs": ["*.toml", "*.json", "*.md"],
        "mpeg4fa.web": ["*.js", "*.css"],                # the player
        "mpeg4fa.web._vendor": ["*.js", "*.txt", "*.json"],   # three.js bundled at build time, with its licence
        **{pkg: ["*.toml", "*.json", "*.md", "*.csv"] for pkg in _facedef_packages},
        **{pkg: ["*"] for pkg in _case_packages},
    },
    ext_modules=[fill, fba],
)
