"""What the CLI's Python tests share: the cycles-filter to run, the fixture renders, the
scratch folder. Each test script takes them as its arguments:

    test_X.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR
"""
import os
import subprocess
import sys

EXE, FIX, OUT = sys.argv[1], sys.argv[2], sys.argv[3]


def run(*args, timeout=600):
    """cycles-filter with these arguments; its exit status and output, as text."""
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout)


def fx(name):
    """A fixture render."""
    return os.path.join(FIX, name)


def out(name):
    """A path in the scratch folder."""
    return os.path.join(OUT, name)


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()
