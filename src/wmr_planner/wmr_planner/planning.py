"""From map-frame poses to a drivable plan: checks, the planner registry, post-processing.

:func:`plan_path` is what the node, the scripts and the benchmarks call. It checks the request
cheaply before any search (planner name, finite poses inside the map, free start and goal
cells, start and goal in one connected region), runs the named planner on the grid, and turns
its cells into points: the exact start, the centres of the cells in between, the exact goal.
Those points are then smoothed (line-of-sight shortcutting, tightening, reduction to turning
points, all on by default) into the plan the robot drives. One budget covers all of it: the
map's regions (built once per grid), the search and the smoothing (which, at the deadline,
keeps what it has: the grid path is a valid plan). :func:`prepare` builds what depends only on
the map (regions, cluster graph) ahead of the first request, and says how long each took.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from wmr_planner import aco, aco_thesis, astar
from wmr_planner.abstraction import cluster_graph
from wmr_planner.errors import (
    GoalOccupied,
    GoalOutsideMap,
    InvalidPlanner,
    NoValidPath,
    StartOccupied,
    StartOutsideMap,
)
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import THESIS_GOAL, THESIS_ROBOT_RADIUS, THESIS_START, thesis_scenario
from wmr_planner.pheromone import Trail
from wmr_planner.result import Budget, PlanResult
from wmr_planner.smoothing import polyline_length, smooth

__all__ = ['PLANNERS', 'Plan', 'PlannerSpec', 'plan_path', 'prepare', 'warm_up']


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner: its ``plan`` function, its parameter dataclass, and whether it
    takes a ``warm_start`` trail."""

    plan: Callable[..., PlanResult]
    params: type
    warm_start: bool = False


# Every planner has the same entry: plan(grid, start_cell, goal_cell, *, params, seed, budget).
PLANNERS: dict[str, PlannerSpec] = {
    'aco': PlannerSpec(aco.plan, aco.AcoParams, warm_start=True),
    'aco_thesis': PlannerSpec(aco_thesis.plan, aco_thesis.ThesisAcoParams),
    'astar': PlannerSpec(astar.plan, astar.AstarParams),
}


@dataclass(frozen=True, eq=False)
class Plan:
    """A plan in the map frame.

    Attributes:
        points: (n, 2) [m] the path the robot drives (smoothed unless smoothing was off).
        length: [m] polyline length of ``points``.
        raw_points: (m, 2) [m] exact start, cell centres, exact goal, before smoothing.
        raw_length: [m] length of the 8-connected grid path (cell centre to cell centre).
        result: the planner's own result (cells, iterations, pheromone...).
    """

    points: np.ndarray
    length: float
    raw_points: np.ndarray
    raw_length: float
    result: PlanResult


def _cell_of(grid: PlanningGrid, pose: tuple[float, float], what: str,
             outside: type) -> tuple[int, int]:
    x, y = (float(v) for v in pose)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise outside(f'{what} ({x}, {y}) is not a finite position')
    cell = grid.world_to_cell(x, y)
    if not grid.contains_cell(cell):
        ox, oy = grid.occupancy.origin
        raise outside(f'{what} ({x:.3f}, {y:.3f}) m is outside the map, which spans '
                      f'x [{ox:.3f}, {ox + grid.width * grid.resolution:.3f}] and '
                      f'y [{oy:.3f}, {oy + grid.height * grid.resolution:.3f}] m')
    return cell


def _check_free(grid: PlanningGrid, cell: tuple[int, int], pose, what: str,
                occupied: type) -> None:
    if grid.blocked[cell[1], cell[0]]:
        why = 'an obstacle' if grid.lethal[cell[1], cell[0]] else \
            f'within robot_radius={grid.robot_radius} m of an obstacle'
        raise occupied(f'{what} ({pose[0]:.3f}, {pose[1]:.3f}) m is in cell {cell}, which is {why}')


def plan_path(grid: PlanningGrid, start: tuple[float, float], goal: tuple[float, float], *,
              planner: str = 'aco', params: Any | None = None, seed: int = 0,
              budget: Budget | None = None, smooth_path: bool = True,
              shortcut: bool = True, warm_start: Trail | None = None) -> Plan:
    """Plan from ``start`` to ``goal`` (map-frame positions [m]) with the named planner.

    Args:
        planner: a key of :data:`PLANNERS`.
        params: that planner's parameter dataclass (None = its defaults).
        seed: random seed of stochastic planners; the same seed gives the same plan.
        budget: time limit and stop callable for the whole request (None = unlimited).
        smooth_path: post-process the points (False: ``points`` are the raw points).
        shortcut: when smoothing, shortcut and tighten by line of sight before the
            turning-point reduction.
        warm_start: a trail of an earlier colony (planners that take one; else ignored).

    Raises:
        PlannerError: one subclass per failure (see :mod:`wmr_planner.errors`).
    """
    budget = budget or Budget()
    spec = PLANNERS.get(planner)
    if spec is None:
        raise InvalidPlanner(f"unknown planner '{planner}'; available: {', '.join(PLANNERS)}")
    if params is not None and not isinstance(params, spec.params):
        raise InvalidPlanner(f"planner '{planner}' takes {spec.params.__name__}, "
                             f'got {type(params).__name__}')
    start_cell = _cell_of(grid, start, 'start', StartOutsideMap)
    goal_cell = _cell_of(grid, goal, 'goal', GoalOutsideMap)
    _check_free(grid, start_cell, start, 'start', StartOccupied)
    _check_free(grid, goal_cell, goal, 'goal', GoalOccupied)
    grid.prepare(budget)
    if not grid.connected(start_cell, goal_cell):
        raise NoValidPath(f'no path exists: goal cell {goal_cell} is not connected to start '
                          f'cell {start_cell} (obstacles inflated by robot_radius='
                          f'{grid.robot_radius} m)')
    extra = {'warm_start': warm_start} if spec.warm_start else {}
    result = spec.plan(grid, start_cell, goal_cell, params=params, seed=seed, budget=budget,
                       **extra)
    centres = grid.occupancy.cells_to_world(result.cells)
    raw = np.vstack([np.asarray(start, dtype=float), centres, np.asarray(goal, dtype=float)])
    raw = _drop_repeats(raw)
    points = smooth(grid, raw, shortcut=shortcut, budget=budget) if smooth_path else raw
    return Plan(points, polyline_length(points), raw, result.length, result)


def prepare(grid: PlanningGrid, aco_params: aco.AcoParams | None = None,
            budget: Budget | None = None, *, jump_points: bool = True) -> dict[str, float]:
    """Build what requests on ``grid`` need and depends only on the map: its connected regions,
    A*'s jump distances (unless ``jump_points`` is false: a map only ``aco`` will plan on;
    ``astar`` builds them at its first request) and, when ``aco`` plans on its cluster graph
    there, that graph. Returns [s] per part."""
    aco_params = aco_params or aco.AcoParams()
    timings = {}
    began = time.perf_counter()
    grid.prepare(budget)
    timings['regions'] = time.perf_counter() - began
    if jump_points:
        began = time.perf_counter()
        astar.jump_distances(grid, budget)
        timings['jump points'] = time.perf_counter() - began
    if grid.cells > aco_params.max_grid_cells:
        began = time.perf_counter()
        cluster_graph(grid, aco_params.cluster_size, budget)
        timings['cluster graph'] = time.perf_counter() - began
    return timings


def _drop_repeats(points: np.ndarray) -> np.ndarray:
    """Drop points equal to their predecessor (the exact start/goal at a cell centre)."""
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(points, axis=0)) > 1e-12, axis=1)
    kept = points[keep]
    return kept if len(kept) >= 2 else np.vstack([points[0], points[-1]])


def warm_up() -> None:
    """Load (or compile) the numba kernels and their clock reads now, not in the first plan.

    Plans once with every planner, under a time limit (the kernels' deadline path), on a tiny
    grid, and once with ``aco`` on the cluster graph of a small one; the node, the benchmarks
    and the thesis experiment call it before timing."""
    lethal = np.zeros((12, 12), dtype=bool)
    lethal[4:8, 5] = True
    grid = PlanningGrid.from_lethal(lethal)
    for planner in PLANNERS:
        plan_path(grid, (0.5, 0.5), (11.5, 6.5), planner=planner,
                  budget=Budget(time_limit=60.0))
    plan_path(grid, (0.5, 0.5), (11.5, 6.5), planner='aco',
              params=aco.AcoParams(max_grid_cells=0, cluster_size=4),
              budget=Budget(time_limit=60.0))
    # the thesis map with its robot: the smoothing's tightening around obstacle corners
    # (not reached on the tiny grid), which took the first request 8 s to compile
    thesis = PlanningGrid(thesis_scenario().occupancy, THESIS_ROBOT_RADIUS)
    for planner in PLANNERS:
        plan_path(thesis, THESIS_START, THESIS_GOAL, planner=planner,
                  budget=Budget(time_limit=60.0))
