#!/usr/bin/env python3
"""Source-checkout shim: ``python cli.py ARGS`` behaves exactly like ``mpeg4fa ARGS``."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from mpeg4fa.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
