"""scripts/reproduce_thesis.py planner: tables 4.7-4.11 beside the thesis, JSON and figures."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

from wmr_planner.thesis_tables import TABLE_4_7, TABLE_4_10

pytestmark = pytest.mark.slow

SCRIPT = REPO_ROOT / 'scripts' / 'reproduce_thesis.py'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def reproduce(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), 'planner', *args], capture_output=True,
                          text=True, timeout=600, env={**os.environ, 'MPLBACKEND': 'Agg'})


@pytest.fixture(scope='module')
def reproduction(tmp_path_factory) -> tuple[subprocess.CompletedProcess, dict, Path]:
    out = tmp_path_factory.mktemp('reproduce_planner')
    done = reproduce('--json', str(out / 'runs.json'), '--plots', str(out / 'plots'))
    assert done.returncode == 0, done.stderr
    return done, json.loads((out / 'runs.json').read_text()), out / 'plots'


def test_json_has_every_run_of_tables_4_7_and_4_10(reproduction) -> None:
    _, document, _ = reproduction
    runs = document['runs']
    keys = {'planner', 'obstacles', 'run', 'length', 'optimal_length', 'planning_time',
            'iterations'}
    assert all(set(r) >= keys for r in runs)
    for planner in ('aco_thesis', 'aco', 'astar'):
        mine = {(r['obstacles'], r['run']) for r in runs if r['planner'] == planner}
        expected = {(n, k) for n in range(1, 11) for k in range(1, 6)} | \
            {(n, k) for n in (1, 5, 10) for k in range(1, 11)}
        assert mine == expected


def is_octile_length(length: float) -> bool:
    """Whether length = a + b sqrt(2) for integers a, b >= 0."""
    return any(abs(rest - round(rest)) < 1e-6 and round(rest) >= 0
               for rest in (length - b * math.sqrt(2) for b in range(int(length) + 1)))


def test_lengths_against_the_optimum(reproduction) -> None:
    _, document, _ = reproduction
    runs = document['runs']
    for r in runs:
        assert r['length'] >= r['optimal_length'] - 1e-9
        if r['planner'] == 'astar':
            assert r['length'] == pytest.approx(r['optimal_length'], abs=1e-12)
        # 8-connected tours on 1 m cells, as every length of tables 4.7 and 4.10
        assert is_octile_length(r['length']), r

    def mean_ratio(planner: str) -> float:
        ratios = [r['length'] / r['optimal_length'] for r in runs if r['planner'] == planner]
        return sum(ratios) / len(ratios)
    assert mean_ratio('aco') <= 1.005
    # the thesis's algorithm wanders far above the optimum, as its tables do (40-59 m)
    assert mean_ratio('aco_thesis') > 1.2


def test_tables_print_the_thesis_values_beside_ours(reproduction) -> None:
    done, document, _ = reproduction
    for title in ('Table 4.7', 'Table 4.9', 'Table 4.10', 'Table 4.11'):
        assert title in done.stdout
    for value in (*TABLE_4_7[1], *TABLE_4_10[5]):
        assert f'{value:7.3f}' in done.stdout
    assert document['thesis']['table_4_7']['3'][0] == 40.6274


def test_figures_are_written(reproduction) -> None:
    _, _, plots = reproduction
    names = sorted(p.name for p in plots.glob('*.png'))
    assert len(names) == 24
    assert 'fig_4_21_best_tour_01_obstacles.png' in names
    assert 'fig_4_40_pheromone_10_obstacles.png' in names
    assert 'fig_4_41_length_5_runs.png' in names
    for name in names:
        assert (plots / name).read_bytes()[:8] == PNG_MAGIC


def test_bad_arguments_give_a_message_not_a_traceback(tmp_path: Path) -> None:
    done = reproduce('--scenario-seed', '-3')
    assert done.returncode == 2 and '--scenario-seed must be >= 0' in done.stderr
    assert 'Traceback' not in done.stderr
    done = reproduce('--robot-radius', 'nan')
    assert done.returncode == 2 and '--robot-radius must be in [0, 0.5]' in done.stderr
    blocker = tmp_path / 'file'
    blocker.write_text('')
    done = reproduce('--plots', str(blocker / 'plots'))
    assert done.returncode == 1 and 'cannot create --plots' in done.stderr
    assert 'Traceback' not in done.stderr
