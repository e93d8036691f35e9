"""bench/planner_bench.py runs end to end (its timings are not asserted: benchmarks only print)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.slow


def test_quick_benchmark_prints_the_closing_note() -> None:
    done = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'planner_bench.py'),
                           '--quick'], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert 'Closing note: default aco raw length / A* optimum' in done.stdout
    for suite in ('thesis scenarios', '100 x 100, 30 circles', 'Moving AI random-32-32-20'):
        assert suite in done.stdout
    # quality (not speed) targets must hold even on a loaded machine
    for target in ('thesis mean <= 1.005 PASS', 'thesis worst <= 1.03 PASS',
                   'circles mean <= 1.02 PASS', 'movingai mean <= 1.02 PASS'):
        assert target in done.stdout
