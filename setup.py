"""Package list for setuptools (metadata lives in pyproject.toml).

The top-level ``models/`` and ``facedefs/`` folders ship inside the wheel as ``mpeg4fa._models`` and
``mpeg4fa._facedefs``.
"""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["mpeg4fa", "mpeg4fa.*"]) + ["mpeg4fa._models", "mpeg4fa._facedefs", "mpeg4fa._conformance"],
    package_dir={"mpeg4fa._models": "models", "mpeg4fa._facedefs": "facedefs",
                 "mpeg4fa._conformance": "conformance"},
)
