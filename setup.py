"""Package list and the optional C kernel for setuptools (metadata lives in pyproject.toml).

The top-level ``models/`` and ``facedefs/`` folders ship inside the wheel as ``mpeg4fa._models`` and
``mpeg4fa._facedefs``.  ``mpeg4fa/animate/_fill.c`` (the batch-decode kernel, loaded with ctypes: no Python
API) is compiled when a C compiler is present; without one the install still succeeds and the decoder uses its
numpy GEMM path (``mpeg4fa.animate.kernel.unavailable_reason()`` says why).  ``mpeg4fa/fba/_arith.c`` (the FBA
bitstream's inter-plane kernel, also ctypes) is optional in the same way.
"""
from pathlib import Path

from setuptools import Extension, find_packages, setup

fill = Extension(
    "mpeg4fa.animate._fill",
    sources=["mpeg4fa/animate/_fill.c"],
    extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

fba = Extension(
    "mpeg4fa.fba._arith",
    sources=["mpeg4fa/fba/_arith.c"],
    extra_compile_args=["-O3"],
    optional=True,
)

# the conformance cases are data folders (conformance/cases/<name>/): listed as packages of their own so that
# setuptools ships their files on purpose (not as undeclared implicit packages, which it warns about)
_cases = sorted(p.name for p in Path(__file__).resolve().parent.joinpath("conformance", "cases").iterdir()
                if p.is_dir() and p.name.isidentifier())
_case_packages = ["mpeg4fa._conformance.cases"] + [f"mpeg4fa._conformance.cases.{c}" for c in _cases]

setup(
    packages=find_packages(include=["mpeg4fa", "mpeg4fa.*"]) + ["mpeg4fa.spec.data", "mpeg4fa._models",
                                                              "mpeg4fa._facedefs", "mpeg4fa._conformance"]
    + _case_packages,
    package_dir={"mpeg4fa._models": "models", "mpeg4fa._facedefs": "facedefs",
                 "mpeg4fa._conformance": "conformance"},
    package_data={pkg: ["*"] for pkg in _case_packages[1:]},
    ext_modules=[fill, fba],
)
