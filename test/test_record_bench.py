"""bench/record_bench.py runs (as `make bench` and the README run it) and reports sane rows.

Only that it runs and what it prints: speed is measured by the benchmark, never asserted.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.graph


def test_quick_benchmark_prints_throughput_cpu_share_and_round_trip():
    completed = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'record_bench.py'),
                                '--quick'], capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    out = completed.stdout
    row = re.search(r'offered 5000 msg/s: recorded (\d+)/(\d+) messages = (\d+) msg/s, lost '
                    r'(-?\d+).*recorder CPU (\d+)% of a core = ([\d.]+) x the bare subscriber',
                    out)
    assert row, out
    recorded, sent = int(row.group(1)), int(row.group(2))
    assert sent == 10000 and 0 < recorded <= sent and int(row.group(4)) == sent - recorded
    assert re.search(r'recorder CPU share [\d.]+% of one core \([\d.]+ x the bare subscriber',
                     out), out
    trip = re.search(r'(\d+) messages, payloads identical: (\w+); relative timing deviation '
                     r'\(target 5 ms\):\n +replay publish times +median [\d.]+ ms, 90th '
                     r'percentile [\d.]+ ms, max [\d.]+ ms\n +second recording receive times +'
                     r'median [\d.]+ ms, 90th percentile [\d.]+ ms, max [\d.]+ ms', out)
    assert trip and trip.group(2) == 'True' and int(trip.group(1)) == 1800, out
