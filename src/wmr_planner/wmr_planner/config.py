"""The planner node's parameters as data, and the frozen configuration built from them.

:data:`PLANNER_PARAMETERS` is the one table (``wmr_common.parameters``) the node declares from
(``ParameterBinder``), the docs are generated from (``scripts/parameter_tables.py``) and
``scripts/mission.py`` checks its options against: name, default, unit, description, range or
choices, read-only. Its whole-set check is :func:`build_config`'s: the planners' and the
obstacle layer's own constructors, so a refusal gives their reason. :func:`build_config` turns
a set of values into the :class:`PlannerConfig` the core reads (scripts and tests call it with
only the values they change). No ROS import here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from wmr_common.parameters import ParameterSpec, ParameterTable
from wmr_planner.aco import GRAPH_HEURISTICS, HEURISTICS, AcoParams
from wmr_planner.aco_thesis import ThesisAcoParams
from wmr_planner.astar import AstarParams
from wmr_planner.errors import InvalidMap
from wmr_planner.grid import OccupancyGrid, PlanningGrid
from wmr_planner.maps import THESIS_ROBOT_RADIUS, load_map_yaml, thesis_scenario
from wmr_planner.obstacle_layer import ObstacleLayerParams
from wmr_planner.planning import PLANNERS
from wmr_planner.replanning import DEFAULT_LAYER, ReplanConfig
from wmr_planner.result import Budget

__all__ = ['PLANNER_PARAMETERS', 'PlannerConfig', 'build_config', 'build_grid', 'check_size',
           'default_values', 'planning_grid']

DEFAULT_ROBOT_RADIUS = THESIS_ROBOT_RADIUS  # [m] half the ~0.5 m wheel separation plus a margin


_ACO = AcoParams()
_THESIS = ThesisAcoParams()
_REPLAN = ReplanConfig()
_SEED_HIGH = 2**31 - 1


def _validate(values: Mapping[str, Any]) -> None:
    """The whole-set checks: the planners' and the obstacle layer's own constructors."""
    _config(values)


PLANNER_PARAMETERS = ParameterTable('planner', (
    ParameterSpec('map_yaml', '', 'Nav2 map_server YAML file; "" = the thesis scenario '
                  '(obstacles, scenario_seed)'),
    ParameterSpec('obstacles', 5, 'number of circular obstacles of the thesis scenario', '',
                  0, 30),
    ParameterSpec('scenario_seed', 1, 'random seed of the thesis scenario', '', 0, _SEED_HIGH),
    ParameterSpec('robot_radius', DEFAULT_ROBOT_RADIUS,
                  'obstacles are inflated by this; plans keep this clearance', 'm', 0.0, 10.0),
    ParameterSpec('occupied_threshold', 65, 'map values >= this are obstacles', '', 1, 100),
    ParameterSpec('allow_unknown', False, 'plan through unknown (-1) cells'),
    ParameterSpec('default_planner', 'aco', 'planner used when a request has planner_id ""',
                  choices=tuple(PLANNERS)),
    ParameterSpec('max_planning_time', 5.0, 'budget of one request, all of it (waiting for a '
                  'planning slot, preparing a request map, search, smoothing)', 's (wall)',
                  0.001, 3600.0),
    ParameterSpec('max_cells', 16_000_000, 'maps with more cells are rejected (INVALID_MAP)',
                  '', 1, 100_000_000),
    ParameterSpec('max_map_build_time', 60.0, 'longest the own map may take to load and '
                  'prepare; a map_yaml change that takes longer is refused', 's (wall)', 0.1,
                  3600.0),
    # the planning slots and the executor's threads are made once, at start-up
    ParameterSpec('max_concurrent_plans', 4, 'requests planned at once; more wait for a slot, '
                  'within their own max_planning_time', '', 1, 64, read_only=True),
    ParameterSpec('request_map_cache', 2, 'request maps kept prepared, by content (0: none)',
                  '', 0, 16),
    ParameterSpec('smooth', True, 'post-process plans (line of sight, turning points); false: '
                  'the response path is the grid path'),
    ParameterSpec('shortcut', True, 'when smoothing, shortcut the path by line of sight'),
    ParameterSpec('aco.ants', _ACO.ants, 'ants per colony iteration', '', 1, 1000),
    ParameterSpec('aco.max_iterations', _ACO.max_iterations, 'most colony iterations', '', 1,
                  100_000),
    ParameterSpec('aco.alpha', _ACO.alpha, 'pheromone exponent', '', 0.0, 20.0),
    ParameterSpec('aco.beta', _ACO.beta, 'heuristic exponent', '', 0.0, 20.0),
    # [0, 1] here, 0 < rho < 1 in AcoParams, whose refusal names the ACO parameter
    ParameterSpec('aco.rho', _ACO.rho, 'evaporation rate per iteration, 0 < rho < 1', '',
                  0.0, 1.0),
    ParameterSpec('aco.tau_ratio', _ACO.tau_ratio, 'MMAS tau_max / tau_min', '', 1.0, 1e6),
    ParameterSpec('aco.stall_iterations', _ACO.stall_iterations,
                  'stop after this many iterations without improvement', '', 1, 100_000),
    ParameterSpec('aco.heuristic', _ACO.heuristic, 'distance to the goal, obstacle-unaware',
                  choices=HEURISTICS),
    ParameterSpec('aco.local_search', _ACO.local_search, "shorten every ant's tour"),
    ParameterSpec('aco.max_grid_cells', _ACO.max_grid_cells, 'maps with at most this many '
                  'cells are walked cell by cell; larger ones on their cluster graph', '', 0,
                  100_000_000),
    ParameterSpec('aco.cluster_size', _ACO.cluster_size, 'side of a cluster of the cluster '
                  'graph', 'cells', 2, 1024),
    ParameterSpec('aco.graph_heuristic', _ACO.graph_heuristic, "the ants' distance to the "
                  'goal on the cluster graph', choices=GRAPH_HEURISTICS),
    ParameterSpec('aco.graph_stall_iterations', _ACO.graph_stall_iterations, 'on the cluster '
                  'graph: stop after this many iterations without improvement', '', 1,
                  100_000),
    ParameterSpec('aco.warm_start', False, 'a request to a goal planned before on this map '
                  "starts from that colony's pheromone (plans then depend on earlier requests)"),
    ParameterSpec('aco_thesis.ants', _THESIS.ants, 'ants per iteration (eq. 3.32 m)', '', 1,
                  1000),
    ParameterSpec('aco_thesis.max_iterations', _THESIS.max_iterations, 'colony iterations', '',
                  1, 100_000),
    ParameterSpec('aco_thesis.alpha', _THESIS.alpha, 'scale of the goal-direction term of '
                  'eq. 3.31', '', 0.0, 100.0),
    ParameterSpec('aco_thesis.rho', _THESIS.rho, 'pheromone forgetting parameter of eq. 3.32',
                  '', 0.0, 1.0),
    ParameterSpec('aco_thesis.tau0', _THESIS.tau0, 'initial pheromone per cell', '', 1e-9,
                  1e9),
    ParameterSpec('aco_thesis.max_steps', _THESIS.max_steps, 'steps an ant may take', '', 1,
                  1_000_000),
    ParameterSpec('aco_thesis.include_current_cell', _THESIS.include_current_cell,
                  'the neighbour list contains the current cell (thesis line ~824)'),
    ParameterSpec('astar.max_iterations', 0, 'most A* expansions, 0 = no limit', '', 0,
                  _SEED_HIGH),
    # sensing and replanning (issue 12; wmr_planner.replanning): on from the first scan
    ParameterSpec('replan_period', _REPLAN.period, 'between periodic replans of the route '
                  'being driven, once scans arrive; 0 = replan only when the obstacle layer '
                  'blocks the route', 's (sim)', 0.0, 3600.0),
    ParameterSpec('replan_warm_start', _REPLAN.warm_start, "each replan's ACO colony starts "
                  "from the previous replan's pheromone for the same goal"),
    ParameterSpec('replan_goal_tolerance', _REPLAN.goal_tolerance, 'no replanning with the '
                  'robot this close to the goal', 'm', 0.0, 100.0),
    ParameterSpec('obstacle_layer.inflation_radius', _REPLAN.inflation_radius, 'for planning, '
                  'the cells a scan marked block cell centres closer than this (static cells: '
                  'robot_radius); a mark is an echo off an obstacle that may lie anywhere in '
                  'its cell, so this keeps the robot plus a cell clear', 'm', 0.0, 100.0),
    ParameterSpec('obstacle_layer.obstacle_max_range', DEFAULT_LAYER.obstacle_max_range,
                  'scan returns up to this range mark their cell (Nav2: 2.5; 6 m is 1 s of the '
                  "thesis robot's 6 m/s)", 'm', 0.0, 1000.0),
    ParameterSpec('obstacle_layer.obstacle_min_range', DEFAULT_LAYER.obstacle_min_range,
                  'scan returns from this range on mark', 'm', 0.0, 1000.0),
    ParameterSpec('obstacle_layer.raytrace_max_range', DEFAULT_LAYER.raytrace_max_range,
                  'beams clear the cells they pass up to this range (Nav2: 3.0), but never '
                  "beyond obstacle_max_range less a cell's diagonal: a scan clears only what "
                  'it could mark again', 'm', 0.0, 1000.0),
    ParameterSpec('obstacle_layer.raytrace_min_range', DEFAULT_LAYER.raytrace_min_range,
                  'beams clear from this range on', 'm', 0.0, 1000.0),
    ParameterSpec('obstacle_layer.inf_is_valid', DEFAULT_LAYER.inf_is_valid, '+inf returns '
                  '(no echo within range_max) clear the whole raytrace range (Nav2: false)'),
    ParameterSpec('obstacle_layer.footprint_clearing', DEFAULT_LAYER.footprint_clearing,
                  "clear the cells under the robot's footprint (obstacle_layer.robot_radius)"),
    ParameterSpec('obstacle_layer.robot_radius', DEFAULT_LAYER.robot_radius, "the robot's "
                  'footprint for footprint_clearing', 'm', 0.0, 10.0),
    ParameterSpec('obstacle_layer.static_tolerance', DEFAULT_LAYER.static_tolerance, 'a '
                  "return this close short of a static cell is the map's echo and marks "
                  'nothing', 'm', 0.0, 10.0),
), validate=_validate)


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the node's parameters decide, validated."""

    map_yaml: str
    obstacles: int
    scenario_seed: int
    robot_radius: float
    occupied_threshold: int
    allow_unknown: bool
    default_planner: str
    max_planning_time: float
    max_cells: int
    max_map_build_time: float
    max_concurrent_plans: int
    request_map_cache: int
    smooth: bool
    shortcut: bool
    warm_start: bool
    replan: ReplanConfig
    # one parameter dataclass per planner of planning.PLANNERS, named after it
    aco: AcoParams
    aco_thesis: ThesisAcoParams
    astar: AstarParams

    def params_for(self, planner: str):
        """The parameter dataclass of a planner name (None for an unknown name)."""
        return getattr(self, planner) if planner in PLANNERS else None

    def map_key(self) -> tuple:
        """The fields that decide the map; when they change the map is rebuilt."""
        return (self.map_yaml, self.obstacles, self.scenario_seed, self.robot_radius,
                self.occupied_threshold, self.allow_unknown, self.max_cells)

    def prepare_key(self) -> tuple:
        """The fields that decide what is built for the map once (the cluster graph)."""
        return self.map_key() + (self.aco.max_grid_cells, self.aco.cluster_size)


def default_values() -> dict[str, Any]:
    return PLANNER_PARAMETERS.defaults()


def _section(values: Mapping[str, Any], prefix: str, cls: type):
    fields = {f.name for f in dataclasses.fields(cls)}
    return {key[len(prefix) + 1:]: value for key, value in values.items()
            if key.startswith(prefix + '.') and key[len(prefix) + 1:] in fields}


def build_config(values: Mapping[str, Any]) -> PlannerConfig:
    """Validate a set of parameter values (missing names take their defaults).

    Each value is checked against its :data:`PLANNER_PARAMETERS` spec (an integer is taken for
    a double), then the set as a whole.

    Raises:
        ValueError: the first invalid value, with the reason.
    """
    merged = default_values()
    merged.update(values)
    for spec in PLANNER_PARAMETERS:
        value = merged[spec.name]
        if spec.kind == 'double' and isinstance(value, int) and not isinstance(value, bool):
            merged[spec.name] = float(value)
        reason = spec.check(merged[spec.name])
        if reason is not None:
            raise ValueError(reason)
    return _config(merged)


def _config(merged: Mapping[str, Any]) -> PlannerConfig:
    """The configuration of a complete set of values, each valid alone (ValueError if the
    planners or the obstacle layer refuse the combination)."""
    astar_limit = merged['astar.max_iterations']
    try:
        aco = AcoParams(**_section(merged, 'aco', AcoParams))
        aco_thesis = ThesisAcoParams(**_section(merged, 'aco_thesis', ThesisAcoParams))
    except ValueError as error:
        raise ValueError(f'invalid ACO parameter: {error}') from None
    try:
        layer = ObstacleLayerParams(**_section(merged, 'obstacle_layer', ObstacleLayerParams))
    except ValueError as error:
        raise ValueError(f'invalid obstacle_layer parameter: {error}') from None
    replan = ReplanConfig(merged['replan_period'], merged['replan_warm_start'],
                          merged['replan_goal_tolerance'],
                          merged['obstacle_layer.inflation_radius'], layer)
    return PlannerConfig(
        map_yaml=merged['map_yaml'], obstacles=merged['obstacles'],
        scenario_seed=merged['scenario_seed'], robot_radius=merged['robot_radius'],
        occupied_threshold=merged['occupied_threshold'], allow_unknown=merged['allow_unknown'],
        default_planner=merged['default_planner'],
        max_planning_time=merged['max_planning_time'], max_cells=merged['max_cells'],
        max_map_build_time=merged['max_map_build_time'],
        max_concurrent_plans=merged['max_concurrent_plans'],
        request_map_cache=merged['request_map_cache'], smooth=merged['smooth'],
        shortcut=merged['shortcut'], warm_start=merged['aco.warm_start'], replan=replan, aco=aco,
        aco_thesis=aco_thesis, astar=AstarParams(astar_limit if astar_limit > 0 else None))


def build_grid(config: PlannerConfig, budget: Budget | None = None) -> PlanningGrid:
    """The node's own map: the YAML map, or the thesis scenario; inflated by robot_radius.

    Raises:
        InvalidMap: unreadable map file, or more cells than ``max_cells``.
        PlannerTimedOut: ``budget`` ran out while inflating.
    """
    if config.map_yaml:
        occupancy = load_map_yaml(config.map_yaml, config.max_cells)
    else:
        occupancy = thesis_scenario(config.obstacles, config.scenario_seed).occupancy
    return planning_grid(occupancy, config, budget)


def planning_grid(occupancy: OccupancyGrid, config: PlannerConfig,
                  budget: Budget | None = None) -> PlanningGrid:
    """Inflate a map with the configured robot (under ``budget``); maps over ``max_cells`` are
    InvalidMap."""
    check_size(occupancy.width, occupancy.height, config.max_cells)
    return PlanningGrid(occupancy, config.robot_radius, config.occupied_threshold,
                        config.allow_unknown, budget)


def check_size(width: int, height: int, max_cells: int) -> None:
    """Raise InvalidMap when a width x height map has more than ``max_cells`` cells."""
    if width * height > max_cells:
        raise InvalidMap(f'map of {width} x {height} = {width * height} cells exceeds '
                         f'max_cells={max_cells}')
