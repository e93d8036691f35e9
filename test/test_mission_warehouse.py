"""The mission on a real map (issue 11): the README's warehouse command, run as written.

Nav2's warehouse (1006 x 1674 cells at 3 cm, data/maps) with the thesis robot and its default
robot_radius 0.4 m: a trip from the north-west aisle to the south-east one, across the shelf
rows. The expected plan comes from independent truth: scipy's Dijkstra on the planner's own
inflated grid (8-connected, weights 1 and sqrt(2), no corner cutting; a sparse graph built here,
networkx would need minutes for 1.2M free cells) gives the optimum the grid path must match, and
the straight line between start and goal, which crosses shelves, is far shorter.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO_ROOT
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from wmr_planner.config import DEFAULT_ROBOT_RADIUS
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import load_map_yaml

from support.missions import assert_reached
from support.readme import readme_commands

pytestmark = pytest.mark.slow  # about 25 s of mission: the whole graph on a 1.7M-cell map


def warehouse_command() -> list[str]:
    (command,) = [c for c in readme_commands()
                  if c.startswith('python scripts/mission.py --map data/maps/warehouse.yaml')]
    return shlex.split(command)


def option(args: list[str], name: str) -> tuple[float, float]:
    at = args.index(name)
    return float(args[at + 1]), float(args[at + 2])


def test_warehouse_mission_as_written(ros_domain: int, tmp_path: Path) -> None:
    args = warehouse_command()
    start, goal = option(args, '--start'), option(args, '--goal')
    out = tmp_path / 'run'
    done = subprocess.run([sys.executable, *args[1:], '--out', str(out)], cwd=REPO_ROOT,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)),
                          capture_output=True, text=True, timeout=300)
    summary_path = out / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
    assert_reached(done.returncode, done.stdout + done.stderr, summary)

    # a long trip across the shelves: the 8-connected optimum on the planner's own grid is
    # what the grid path matches, and far longer than the straight line
    grid = PlanningGrid(load_map_yaml(REPO_ROOT / 'data/maps/warehouse.yaml'),
                        DEFAULT_ROBOT_RADIUS)
    optimum = dijkstra_length(grid.blocked, grid.world_to_cell(*start),
                              grid.world_to_cell(*goal)) * grid.resolution
    assert summary['optimal_length'] == pytest.approx(optimum, rel=1e-9)
    assert optimum - 1e-9 <= summary['raw_length'] <= 1.03 * optimum
    assert summary['plan_length'] <= summary['raw_length']
    assert summary['plan_length'] > 1.4 * math.dist(start, goal)


def dijkstra_length(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """[cells] shortest 8-connected path, no corner cutting, by scipy.sparse.csgraph."""
    height, width = blocked.shape
    free = ~blocked
    index = np.arange(blocked.size).reshape(blocked.shape)
    tails, heads, weights = [], [], []
    for dx, dy in [(1, 0), (0, 1), (1, 1), (-1, 1)]:
        ys, xs = np.mgrid[0:height, 0:width]
        nx_, ny = xs + dx, ys + dy
        ok = (nx_ >= 0) & (nx_ < width) & (ny < height)
        ok[ok] &= free[ys[ok], xs[ok]] & free[ny[ok], nx_[ok]]
        if dx and dy:  # no corner cutting: both orthogonal neighbours free
            ok[ok] &= free[ys[ok], nx_[ok]] & free[ny[ok], xs[ok]]
        tails.append(index[ys[ok], xs[ok]])
        heads.append(index[ny[ok], nx_[ok]])
        weights.append(np.full(ok.sum(), math.hypot(dx, dy)))
    matrix = csr_matrix((np.concatenate(weights), (np.concatenate(tails),
                                                   np.concatenate(heads))),
                        shape=(blocked.size, blocked.size))
    source, target = start[1] * width + start[0], goal[1] * width + goal[0]
    return float(dijkstra(matrix, directed=False, indices=source)[target])
