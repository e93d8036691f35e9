"""The mission's command line: names checked before any process starts, exit statuses in
--help (scripts/mission.py as a subprocess; it starts no node in these cases)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

from wmr_control.laws import LAW_NAMES

pytestmark = pytest.mark.slow

MISSION = REPO_ROOT / 'scripts' / 'mission.py'


@pytest.mark.parametrize('args,words', [
    (['--law', 'f9m'], "argument --law: invalid choice: 'f9m' (choose from 'p', 'pi'"),
    (['--planner', 'dijkstra'], "argument --planner: invalid choice: 'dijkstra' (choose from "
                                "'aco', 'aco_thesis', 'astar')"),
    (['--namespace', 'r1'], "--namespace: namespace 'r1' must start with /"),
    (['--namespace', '/r-1'], "'r-1' is not a name token"),
    (['--time-limit', '2e6'], "--time-limit: the navigator's time_limit must be in [0, 1e6]"),
], ids=['law', 'planner', 'namespace', 'namespace-token', 'time-limit'])
def test_a_typo_is_refused_before_any_process_starts(args, words, tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(MISSION), '--out', str(tmp_path / 'run'), *args],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count('\n') == 1 and words in done.stderr, done.stderr
    assert done.stdout == '' and not (tmp_path / 'run' / 'logs').exists()


def test_help_lists_the_choices_and_the_exit_statuses() -> None:
    done = subprocess.run([sys.executable, str(MISSION), '--help'], capture_output=True,
                          text=True, timeout=120, check=True)
    text = ' '.join(done.stdout.split())
    assert 'one of: ' + ' '.join(LAW_NAMES) in text
    assert 'one of: aco aco_thesis astar' in text
    statuses = dict(re.findall(r'^  (\d+) +(.+)$', done.stdout, flags=re.MULTILINE))
    assert set(statuses) == {'0', '2', '3', '4', '5', '6', '7', '130'}
    assert statuses['0'] == 'the goal was reached' and 'interrupted' in statuses['130']
