"""bench/lidar_bench.py runs end to end (its timings are not asserted: benchmarks only print)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.slow


def test_quick_benchmark_prints_the_closing_note_and_the_baseline_agrees() -> None:
    done = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'lidar_bench.py'),
                           '--quick'], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert 'map 1296 x 1296 = 1.68 M cells' in done.stdout
    assert 'Closing note: numba DDA median' in done.stdout
    # exactness (not speed): the plain-Python traversal gives the same ranges
    assert 'python DDA agrees exactly: PASS' in done.stdout
