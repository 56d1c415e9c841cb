"""Runs one pytest file of the Python bindings for ctest. Exits 77 (ctest: skipped) when numpy
or pytest is not importable by this interpreter (Debian: python3-numpy, python3-pytest)."""

import importlib.util
import sys

missing = [m for m in ("numpy", "pytest") if importlib.util.find_spec(m) is None]
if missing:
    print(f"skipped: {sys.executable} has no {', '.join(missing)} "
          "(Debian: apt-get install python3-numpy python3-pytest)")
    sys.exit(77)

import pytest  # noqa: E402

sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", "-rs", *sys.argv[1:]]))
