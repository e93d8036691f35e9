"""bench/fuzzy_bench.py runs (as `make bench` and the README run it) and reports sane rows.

No timing is asserted here (speed is measured only by the benchmark itself); the test
checks that every row is there, that the rates are positive numbers and that the
benchmark's own cross-check against scikit-fuzzy agrees.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.slow

ROW = re.compile(r'^(F[357]M)\s+(\d+)\s+([\d,]+)\s+([\d,]+)\s+([\d,.]+)\s+([\d,]+)\s+([\d,]+)'
                 r'\s+([\d.e+-]+)$')


def test_fuzzy_bench_quick_run() -> None:
    result = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'fuzzy_bench.py'),
                             '--quick'], cwd=REPO_ROOT, capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = {m.group(1): m.groups() for m in map(ROW.match, result.stdout.splitlines()) if m}
    assert set(rows) == {'F3M', 'F5M', 'F7M'}
    assert [int(rows[name][1]) for name in ('F3M', 'F5M', 'F7M')] == [9, 25, 49]
    for name, row in rows.items():
        single, batch, skfuzzy = (float(v.replace(',', '')) for v in row[2:5])
        assert single > 0 and batch > 0 and skfuzzy > 0, name
        assert float(row[7]) < 1e-3, f'{name}: engine and skfuzzy disagree in the benchmark'
    assert re.search(r'table 4.6 reproduction, 45 runs: [\d.]+ s', result.stdout)
