"""bench/bag_bench.py runs (as `make bench` runs it) and reports a row per topic.

Only that it runs and what it prints: speed is measured by the benchmark, never asserted.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.slow

ROW = re.compile(r'^(/\S+)\s+(\d+)\s+([\d,]+)\s+([\d,]+)\s+([\d.]+)$', flags=re.MULTILINE)


def test_quick_benchmark_decodes_every_topic_of_its_mission_like_bag():
    completed = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'bag_bench.py'),
                                '--quick'], capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    rows = {m.group(1): m.groups() for m in ROW.finditer(completed.stdout)}
    assert set(rows) == {'/clock', '/joint_states', '/odom', '/wheel_speeds', '/wheel_cmd',
                         '/controller/state', '/map', '/plan'}, completed.stdout
    # 10 s at the mission's rates, plus one map and one plan
    assert int(rows['/joint_states'][1]) == 640 and int(rows['/map'][1]) == 1
    assert all(float(r[2].replace(',', '')) > 0 and float(r[3].replace(',', '')) > 0
               for r in rows.values())
    total = re.search(r'^all topics\s+(\d+)\s', completed.stdout, flags=re.MULTILINE)
    assert total and int(total.group(1)) == sum(int(r[1]) for r in rows.values())


def test_a_path_that_is_not_a_bag_is_one_line_and_exit_code_2(tmp_path):
    completed = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'bag_bench.py'),
                                '--bag', str(tmp_path / 'none')], capture_output=True,
                               text=True, timeout=120)
    assert completed.returncode == 2
    assert completed.stderr.strip().count('\n') == 0 and 'no such bag' in completed.stderr
