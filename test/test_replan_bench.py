"""bench/replan_bench.py runs end to end (its timings are not asserted: benchmarks only print).

What is asserted is quality against an independent truth: no colony's grid path is shorter
than A*'s shortest 8-connected path on the same changed map.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.slow


def test_quick_benchmark_prints_warm_and_cold_and_neither_beats_astar() -> None:
    done = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'replan_bench.py'),
                           '--quick'], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert 'Closing note: warm / cold median replanning time' in done.stdout
    sections = [part for part in done.stdout.split('\n\n') if 'astar (baseline)' in part]
    assert len(sections) == 2  # the two small maps
    for section in sections:
        astar = float(re.search(r'astar \(baseline\):.*raw +([\d.]+) m', section).group(1))
        for kind in ('cold', 'warm'):
            raw = float(re.search(rf'{kind} aco .*raw +([\d.]+) m', section).group(1))
            assert raw >= astar - 1e-9, section
