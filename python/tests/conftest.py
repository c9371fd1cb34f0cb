# Shared by the pytest tests of the seqloc package (run by ctest: python_tests, and so by
# scripts/test.sh). ctest sets PYTHONPATH to the build's python/ folder and names the CLI,
# the source tree and ../shared.
import os
import subprocess

import numpy as np
import pytest

SOURCE = os.environ.get("SEQLOC_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.environ.get("SEQLOC_SHARED_DIR", os.path.join(SOURCE, "..", "shared"))
CONFIG = os.path.join(SOURCE, "configs", "default.yaml")
BINARY = os.environ.get("SEQLOC_BINARY", os.path.join(SOURCE, "build", "apps", "seqloc"))


@pytest.fixture
def cli():
    """Runs the seqloc command line; returns its stdout (fails the test on a non-zero exit)."""
    def run(*args):
        p = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True)
        assert p.returncode == 0, f"seqloc {' '.join(map(str, args))}: {p.stderr}"
        return p.stdout
    return run


def route(frames, seed):
    """`frames` random 256-bit codes as uint8 rows (32 bytes each)."""
    return np.random.default_rng(seed).integers(0, 256, size=(frames, 32), dtype=np.uint8)


def noisy(codes, flips, seed):
    """Each code with `flips` random bits flipped (the same route driven in the rain)."""
    rng = np.random.default_rng(seed)
    bits = np.unpackbits(codes, axis=1, bitorder="little")
    for r in range(len(bits)):
        bits[r, rng.integers(0, 256, size=flips)] ^= 1
    return np.packbits(bits, axis=1, bitorder="little")
