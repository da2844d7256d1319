"""Package list and the optional C kernel for setuptools (metadata lives in pyproject.toml).

The top-level ``models/`` and ``facedefs/`` folders ship inside the wheel as ``mpeg4fa._models`` and
``mpeg4fa._facedefs``.  ``mpeg4fa/animate/_fill.c`` (the batch-decode kernel, loaded with ctypes: no Python
API) is compiled when a C compiler is present; without one the install still succeeds and the decoder uses its
numpy GEMM path (``mpeg4fa.animate.kernel.unavailable_reason()`` says why).
"""
from setuptools import Extension, find_packages, setup

fill = Extension(
    "mpeg4fa.animate._fill",
    sources=["mpeg4fa/animate/_fill.c"],
    extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math"],
    optional=True,
)

setup(
    packages=find_packages(include=["mpeg4fa", "mpeg4fa.*"]) + ["mpeg4fa._models", "mpeg4fa._facedefs", "mpeg4fa._conformance"],
    package_dir={"mpeg4fa._models": "models", "mpeg4fa._facedefs": "facedefs",
                 "mpeg4fa._conformance": "conformance"},
    ext_modules=[fill],
)
