"""Package list and the optional C kernel for setuptools (metadata lives in pyproject.toml).

The top-level ``models/`` and ``facedefs/`` folders ship inside the wheel as ``mpeg4fa._models`` and
``mpeg4fa._facedefs``.  ``mpeg4fa/animate/_fill.c`` (the batch-decode kernel, loaded with ctypes: no Python
API) is compiled when a C compiler is present; without one the install still succeeds and the decoder uses its
numpy GEMM path (``mpeg4fa.animate.kernel.unavailable_reason()`` says why).
"""
from pathlib import Path

from setuptools import Extension, find_packages, setup

fill = Extension(
    "mpeg4fa.animate._fill",
    sources=["mpeg4fa/animate/_fill.c"],
    extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

# The wheel ships the conformance *cases* (conformance/cases/ as the package mpeg4fa._conformance), not their
# generator (conformance/*.py stays in the checkout).  Each case folder is listed as a package of its own so that
# setuptools ships its files on purpose (not as undeclared implicit packages, which it warns about).
_cases = sorted(p.name for p in Path(__file__).resolve().parent.joinpath("conformance", "cases").iterdir()
                if p.is_dir() and p.name.isidentifier())
_case_packages = [f"mpeg4fa._conformance.{c}" for c in _cases]
# facedefs/ subfolders (prosody personalities, rig maps, ...) are data packages of mpeg4fa._facedefs
_facedef_packages = sorted(f"mpeg4fa._facedefs.{p.name}" for p in
                           Path(__file__).resolve().parent.joinpath("facedefs").iterdir()
                           if p.is_dir() and p.name.isidentifier())

setup(
    packages=find_packages(include=["mpeg4fa", "mpeg4fa.*"]) + ["mpeg4fa.spec.data", "mpeg4fa._models",
                                                              "mpeg4fa._facedefs", "mpeg4fa._conformance"]
    + _facedef_packages + _case_packages,
    package_dir={"mpeg4fa._models": "models", "mpeg4fa._facedefs": "facedefs",
                 "mpeg4fa._conformance": "conformance/cases"},
    # all package data is declared here (a [tool.setuptools.package-data] table in pyproject.toml would replace
    # this whole mapping, which is how the case folders were once left out of the wheel)
    package_data={
        "mpeg4fa": ["py.typed"],
        "mpeg4fa.spec.data": ["*.csv"],
        "mpeg4fa.scene": ["*.csv"],                      # the BIFS node-data-type tables (D18)
        "mpeg4fa._models": ["*.wrl", "*.wrl.gz", "*.bt", "*.json", "*.toml", "*.md"],
        "mpeg4fa._facedefs": ["*.toml", "*.json", "*.md"],
        **{pkg: ["*.toml", "*.json", "*.md", "*.csv"] for pkg in _facedef_packages},
        **{pkg: ["*"] for pkg in _case_packages},
    },
    ext_modules=[fill],
)
