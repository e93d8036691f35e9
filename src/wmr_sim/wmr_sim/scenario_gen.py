"""Seeded dynamic scenarios: a map of static boxes and the three kinds of dynamic obstacle.

For the tests of issue 12 (and anyone who wants more scenarios than ``data/scenarios``):

* :func:`box_map`: a map of random axis-aligned boxes that leaves start and goal free and
  connected; written as a Nav2 map_server YAML + PGM (:meth:`BoxMap.write`);
* :func:`blocker_on_route`: a disc that appears on the planned route ahead of the robot, at
  the latest time at which no robot that left the start at t = 0 and drives no faster than
  ``robot_speed`` (by any path: the distance is measured in a straight line) can be within
  ``warning_distance`` of it, so there is room to stop or replan;
* :func:`walker_across_route`: a disc walking straight across the route at <= 0.5 m/s,
  timed so that it has left the route's corridor before a robot driving the route at
  ``robot_speed`` could get there (``lead`` seconds before);
* :func:`door_on_route`: a disc on the route from the start that vanishes (a door that
  opens) a few seconds after the robot could first reach it.

:func:`generate` combines them on a box map (route planned with ``wmr_planner``, A* by
default) and checks that the map with the blocker and the door in place still joins start
and goal. The same seed gives the same scenario. :func:`thesis_examples` builds the scenarios
shipped in ``data/scenarios`` for the thesis map (5 obstacles, seed 1) and its default route
(1, 1) -> (20, 20).

    python -m wmr_sim.scenario_gen generate --seed 3 OUT_DIR    # map.yaml, map.pgm, scenario.yaml
    python -m wmr_sim.scenario_gen thesis-examples data/scenarios

Exit status: 0 written, 2 bad arguments or no scenario found, 1 the files could not be written.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wmr_planner.errors import PlannerError
from wmr_planner.grid import FREE, OCCUPIED, OccupancyGrid, PlanningGrid
from wmr_planner.planning import plan_path
from wmr_sim.contact import distance_to_cells
from wmr_sim.params import THESIS_ROBOT
from wmr_sim.scenario import DynamicObstacle, Scenario, dump_scenario

__all__ = [
    'WALKER_MAX_SPEED',
    'BoxMap',
    'GeneratedScenario',
    'RouteTimer',
    'blocker_on_route',
    'box_map',
    'door_on_route',
    'generate',
    'thesis_examples',
    'walker_across_route',
]

WALKER_MAX_SPEED = 0.5  # [m/s] a person walking slowly across
ROBOT_RADIUS = 0.3  # [m] the robot's disc (wmr_sim.contact)
PLANNER_RADIUS = 0.4  # [m] the planner's default inflation (wmr_planner.config)


# --- routes --------------------------------------------------------------------------------

class RouteTimer:
    """Arc length along a route polyline, and the earliest time a robot can be anywhere on it.

    Args:
        route: (n, 2) [m] the planned points, start first.
        robot_speed: [m/s] the fastest the robot drives (the thesis robot's wheel limit, 6 m/s,
            by default).
    """

    def __init__(self, route: np.ndarray, robot_speed: float = THESIS_ROBOT.max_wheel_speed):
        route = np.asarray(route, dtype=float).reshape(-1, 2)
        if len(route) < 2:
            raise ValueError('a route needs at least two points')
        if not (math.isfinite(robot_speed) and robot_speed > 0.0):
            raise ValueError(f'robot_speed must be a finite number > 0 m/s, got {robot_speed}')
        self.route = route
        self.robot_speed = float(robot_speed)
        steps = np.hypot(*np.diff(route, axis=0).T)
        self.arc = np.concatenate(([0.0], np.cumsum(steps)))  # [m] at each point

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def point(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """The point [m] at arc length ``s`` [m] and the unit tangent there."""
        s = min(max(float(s), 0.0), self.length)
        k = min(int(np.searchsorted(self.arc, s, side='right')) - 1, len(self.route) - 2)
        while k < len(self.route) - 2 and self.arc[k + 1] == self.arc[k]:
            k += 1
        segment = self.route[k + 1] - self.route[k]
        span = float(np.hypot(*segment))
        tangent = segment / span if span > 0.0 else np.array([1.0, 0.0])
        return self.route[k] + tangent * (s - self.arc[k]), tangent

    def samples(self, spacing: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Points (m, 2) every ``spacing`` [m] along the route and their arc lengths (m,)."""
        arcs = np.linspace(0.0, self.length, max(int(math.ceil(self.length / spacing)), 1) + 1)
        return np.array([self.point(s)[0] for s in arcs]), arcs

    def earliest(self, s: float) -> float:
        """[s] the earliest a robot driving the route can be at arc length ``s``."""
        return max(float(s), 0.0) / self.robot_speed


def _polyline_distance(point: np.ndarray, polyline: np.ndarray) -> float:
    starts, ends = polyline[:-1], polyline[1:]
    segment = ends - starts
    length_sq = np.maximum(np.sum(segment ** 2, axis=1), 1e-300)
    along = np.clip(np.sum((point - starts) * segment, axis=1) / length_sq, 0.0, 1.0)
    return float(np.min(np.hypot(*(starts + along[:, None] * segment - point).T)))


# --- the three dynamic obstacles -----------------------------------------------------------

def blocker_on_route(timer: RouteTimer, s: float, radius: float, *,
                     warning_distance: float = 4.0) -> DynamicObstacle:
    """A static disc of ``radius`` [m] centred on the route at arc length ``s`` [m] that
    appears at the latest time at which every robot that left the route's start at t = 0 at
    no more than ``timer.robot_speed`` is still at least ``warning_distance`` [m] from its
    edge (0 if the start itself is that close)."""
    centre, _tangent = timer.point(s)
    gap = float(np.hypot(*(centre - timer.route[0]))) - radius - warning_distance
    appear = max(gap, 0.0) / timer.robot_speed
    return DynamicObstacle(radius, appear, math.inf, np.array([[0.0, *centre]]))


def walker_across_route(timer: RouteTimer, s: float, *, radius: float = 0.3,
                        speed: float = WALKER_MAX_SPEED, approach: float = 3.0,
                        depart: float = 3.0, side: int = 1, lead: float = 0.5,
                        route_margin: float = 0.4) -> DynamicObstacle:
    """A disc of ``radius`` [m] walking at ``speed`` [m/s] (<= 0.5) straight across the route
    at arc length ``s`` [m], perpendicular to it, from ``approach`` [m] on one side (``side``
    +1: the left of the route's direction) to ``depart`` [m] on the other, where it stays.

    Timed so that it leaves the route's corridor (``robot radius + radius + route_margin``
    either side of the crossing point) ``lead`` [s] before a robot driving the route at
    ``timer.robot_speed`` could enter that corridor. A walker that would have to start before
    t = 0 starts at t = 0 part-way along its line.
    """
    if not 0.0 < speed <= WALKER_MAX_SPEED:
        raise ValueError(f'a walker walks at 0 < speed <= {WALKER_MAX_SPEED} m/s, got {speed}')
    corridor = ROBOT_RADIUS + radius + route_margin
    if depart <= corridor:
        raise ValueError(f'depart ({depart} m) must lie beyond the corridor ({corridor} m)')
    crossing, tangent = timer.point(s)
    normal = np.array([-tangent[1], tangent[0]]) * (1.0 if side >= 0 else -1.0)
    begin, end = crossing + approach * normal, crossing - depart * normal
    leaves = timer.earliest(s - corridor) - lead  # out of the corridor by then
    t_begin = leaves - (approach + corridor) / speed
    t_end = t_begin + (approach + depart) / speed
    if t_end <= 0.0:
        raise ValueError('the route is too short for a walker to cross ahead of the robot')
    if t_begin < 0.0:  # already walking at t = 0
        begin = begin + (end - begin) * (-t_begin / (t_end - t_begin))
        t_begin = 0.0
    return DynamicObstacle(radius, 0.0, math.inf, np.array([[t_begin, *begin],
                                                             [t_end, *end]]))


def door_on_route(timer: RouteTimer, s: float, radius: float, *,
                  opens_after: float = 2.0) -> DynamicObstacle:
    """A disc of ``radius`` [m] on the route at arc length ``s`` [m] from t = 0 that vanishes
    (opens) ``opens_after`` [s] after a robot driving the route could first reach it."""
    centre, _tangent = timer.point(s)
    vanish = timer.earliest(s - radius - ROBOT_RADIUS) + opens_after
    return DynamicObstacle(radius, 0.0, max(vanish, 1e-3), np.array([[0.0, *centre]]))


# --- maps of boxes -------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class BoxMap:
    """A static map of boxes: ``blocked[iy, ix]`` (row 0 at the bottom), with its boxes.

    Attributes:
        blocked: (height, width) bool.
        resolution: [m/cell]; origin: [m] lower-left corner of cell (0, 0).
        boxes: (x0, y0, x1, y1) [m] of each box, snapped to cells.
    """

    blocked: np.ndarray
    resolution: float
    origin: tuple[float, float]
    boxes: tuple[tuple[float, float, float, float], ...]

    def occupancy(self) -> OccupancyGrid:
        return OccupancyGrid(np.where(self.blocked, OCCUPIED, FREE).astype(np.int8),
                             self.resolution, self.origin)

    def write(self, directory: Path, stem: str = 'map') -> Path:
        """Write ``stem.pgm`` and ``stem.yaml`` (Nav2 map_server, trinary) into ``directory``;
        returns the YAML's path."""
        from PIL import Image

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        image = np.where(self.blocked[::-1], 0, 254).astype(np.uint8)  # image row 0: the top
        Image.fromarray(image, mode='L').save(directory / f'{stem}.pgm')
        yaml_path = directory / f'{stem}.yaml'
        yaml_path.write_text(
            f'image: {stem}.pgm\nmode: trinary\nresolution: {self.resolution}\n'
            f'origin: [{self.origin[0]}, {self.origin[1]}, 0.0]\nnegate: 0\n'
            'occupied_thresh: 0.65\nfree_thresh: 0.25\n')
        return yaml_path


def box_map(rng: np.random.Generator, *, size: tuple[float, float] = (20.0, 20.0),
            resolution: float = 0.25, origin: tuple[float, float] = (0.0, 0.0),
            boxes: int = 8, box_size: tuple[float, float] = (0.5, 2.5),
            keep_free: tuple[tuple[float, float], ...] = (), free_radius: float = 1.5,
            robot_radius: float = PLANNER_RADIUS, max_attempts: int = 200) -> BoxMap:
    """Random boxes (sides uniform in ``box_size`` [m]) on a map of ``size`` [m]; no box comes
    within ``free_radius`` [m] of a ``keep_free`` point, and all those points stay joined on
    the grid inflated by ``robot_radius``. Drawn again from ``rng`` until they do."""
    width, height = (int(round(v / resolution)) for v in size)
    for _attempt in range(max_attempts):
        blocked = np.zeros((height, width), dtype=bool)
        placed = []
        while len(placed) < boxes:
            w, h = rng.uniform(*box_size, size=2)
            x0 = rng.uniform(origin[0], origin[0] + size[0] - w)
            y0 = rng.uniform(origin[1], origin[1] + size[1] - h)
            ix0, iy0 = int(round((x0 - origin[0]) / resolution)), \
                int(round((y0 - origin[1]) / resolution))
            ix1 = max(ix0 + 1, int(round((x0 + w - origin[0]) / resolution)))
            iy1 = max(iy0 + 1, int(round((y0 + h - origin[1]) / resolution)))
            candidate = (origin[0] + ix0 * resolution, origin[1] + iy0 * resolution,
                         origin[0] + ix1 * resolution, origin[1] + iy1 * resolution)
            near = [math.hypot(max(candidate[0] - px, 0.0, px - candidate[2]),
                               max(candidate[1] - py, 0.0, py - candidate[3]))
                    for px, py in keep_free]
            if near and min(near) < free_radius:
                continue
            blocked[iy0:iy1, ix0:ix1] = True
            placed.append(candidate)
        result = BoxMap(blocked, resolution, origin, tuple(placed))
        if _joined(result.blocked, resolution, origin, keep_free, robot_radius):
            return result
    raise RuntimeError(f'no joined map of {boxes} boxes after {max_attempts} draws')


def _joined(blocked: np.ndarray, resolution: float, origin: tuple[float, float],
            points, robot_radius: float) -> bool:
    grid = PlanningGrid.from_lethal(blocked, resolution, origin, robot_radius)
    cells = [grid.world_to_cell(*p) for p in points]
    return all(grid.is_free(c) for c in cells) and \
        all(grid.connected(cells[0], c) for c in cells[1:])


def _with_discs(blocked: np.ndarray, resolution: float, origin: tuple[float, float],
                discs) -> np.ndarray:
    """``blocked`` with every cell whose square a disc (x, y, radius) overlaps."""
    height, width = blocked.shape
    xs = origin[0] + np.arange(width) * resolution
    ys = origin[1] + np.arange(height) * resolution
    out = blocked.copy()
    for cx, cy, radius in discs:
        dx = np.maximum(np.maximum(xs - cx, 0.0), cx - (xs + resolution))  # (width,)
        dy = np.maximum(np.maximum(ys - cy, 0.0), cy - (ys + resolution))  # (height,)
        out |= np.hypot(dx[None, :], dy[:, None]) < radius
    return out


# --- whole scenarios -----------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class GeneratedScenario:
    """A box map, start and goal, the route planned on it, and the dynamic obstacles.

    ``roles`` names each obstacle of ``scenario``: 'door', 'blocker' or 'walker'.
    """

    seed: int
    map: BoxMap
    start: tuple[float, float]
    goal: tuple[float, float]
    route: np.ndarray
    scenario: Scenario
    roles: tuple[str, ...]

    def write(self, directory: Path) -> dict[str, Path]:
        """``map.yaml``, ``map.pgm`` and ``scenario.yaml`` in ``directory``."""
        directory = Path(directory)
        map_yaml = self.map.write(directory, 'map')
        header = (f'wmr_sim.scenario_gen seed {self.seed}: start {self.start}, goal '
                  f'{self.goal}, map {map_yaml.name}\nobstacles: ' + ', '.join(self.roles))
        scenario_yaml = directory / 'scenario.yaml'
        scenario_yaml.write_text(dump_scenario(self.scenario, header))
        return {'map': map_yaml, 'scenario': scenario_yaml}


def generate(seed: int, *, size: tuple[float, float] = (40.0, 40.0), resolution: float = 0.5,
             boxes: int = 16, box_size: tuple[float, float] = (1.0, 4.0),
             start: tuple[float, float] = (1.5, 1.5),
             goal: tuple[float, float] | None = None,
             robot_speed: float = THESIS_ROBOT.max_wheel_speed, planner: str = 'astar',
             planner_radius: float = PLANNER_RADIUS,
             kinds: tuple[str, ...] = ('door', 'blocker', 'walker'),
             max_attempts: int = 100) -> GeneratedScenario:
    """One seeded scenario: a box map, its route from ``start`` to ``goal`` (default: the
    opposite corner, 1.5 m in), and one obstacle of each of ``kinds`` placed along the route
    (door in its first third, blocker in the middle, walker in the last third).

    The map is 40 m square by default (80 x 80 cells of 0.5 m): a robot at 6 m/s covers a
    20 m map's route in 4 s, too soon for a walker at 0.5 m/s to cross the route's 2 m corridor
    ahead of it; on 40 m the walker starts about 2 m off the route and crosses all of it.

    Raises:
        RuntimeError: no scenario satisfied the checks within ``max_attempts`` draws.
    """
    goal = goal if goal is not None else (size[0] - 1.5, size[1] - 1.5)
    rng = np.random.default_rng(seed)
    for _attempt in range(max_attempts):
        static = box_map(rng, size=size, resolution=resolution, boxes=boxes, box_size=box_size,
                         keep_free=(start, goal), robot_radius=planner_radius)
        grid = PlanningGrid(static.occupancy(), planner_radius)
        try:
            route = plan_path(grid, start, goal, planner=planner, seed=seed).points
        except PlannerError:
            continue
        timer = RouteTimer(route, robot_speed)
        obstacles, roles = [], []
        for kind in kinds:
            if kind == 'door':
                obstacles.append(door_on_route(timer, rng.uniform(0.2, 0.33) * timer.length,
                                               rng.uniform(0.4, 0.7),
                                               opens_after=rng.uniform(0.0, 4.0)))
            elif kind == 'blocker':
                obstacles.append(blocker_on_route(timer, rng.uniform(0.45, 0.6) * timer.length,
                                                  rng.uniform(0.4, 0.8)))
            elif kind == 'walker':
                try:
                    obstacles.append(walker_across_route(
                        timer, rng.uniform(0.7, 0.85) * timer.length,
                        speed=rng.uniform(0.4, WALKER_MAX_SPEED), approach=2.0,
                        side=int(rng.choice([-1, 1]))))
                except ValueError:
                    obstacles = []
                    break
            else:
                raise ValueError(f"unknown obstacle kind '{kind}'; use door, blocker, walker")
            roles.append(kind)
        if len(obstacles) != len(kinds) or not _placed_well(static, obstacles, start, goal,
                                                            planner_radius):
            continue
        return GeneratedScenario(seed, static, start, goal, route,
                                 Scenario(tuple(obstacles), f'seed {seed}'), tuple(roles))
    raise RuntimeError(f'seed {seed}: no scenario passed the checks in {max_attempts} draws')


def _placed_well(static: BoxMap, obstacles, start, goal, planner_radius: float) -> bool:
    """Discs clear of the boxes, of each other, of start and goal; a walker's line clear of
    the boxes and the other discs; start and goal still joined with every disc in place."""
    discs = []  # where each obstacle ever is: (x, y, radius), walkers sampled along their line
    for index, obstacle in enumerate(obstacles):
        if len(obstacle.path) == 1:
            points = obstacle.path[:, 1:]
        else:
            points = np.array([obstacle.centre(t) for t in
                               np.linspace(obstacle.path[0, 0], obstacle.path[-1, 0], 50)])
        for x, y in points:
            box_gap = distance_to_cells(x, y, static.blocked, static.resolution, static.origin,
                                        obstacle.radius + 0.5).distance
            if box_gap < obstacle.radius + 0.1:
                return False
            for px, py in (start, goal):
                if math.hypot(x - px, y - py) < obstacle.radius + ROBOT_RADIUS + 1.0:
                    return False
            discs.append((index, x, y, obstacle.radius))
    for i, xa, ya, ra in discs:
        for j, xb, yb, rb in discs:
            if i < j and math.hypot(xa - xb, ya - yb) < ra + rb + 2 * ROBOT_RADIUS + 0.2:
                return False
    fixed = [(o.path[0, 1], o.path[0, 2], o.radius) for o in obstacles if len(o.path) == 1]
    blocked = _with_discs(static.blocked, static.resolution, static.origin, fixed)
    return _joined(blocked, static.resolution, static.origin, (start, goal), planner_radius)


# --- the shipped examples on the thesis map ------------------------------------------------

def thesis_examples(robot_speed: float = THESIS_ROBOT.max_wheel_speed) -> dict[str, tuple]:
    """{name: (Scenario, header)} for ``data/scenarios``, on the thesis map (5 obstacles,
    seed 1) and the route the default mission plans, (1, 1) -> (20, 20): ``blocker`` (a disc
    of 1 m appearing on the route's first leg), ``walker`` (crossing the first leg at
    0.5 m/s ahead of the robot), ``door`` (a wall of discs across the whole map whose door,
    the disc on the route, vanishes at t = 5 s: the robot has to wait for it)."""
    from wmr_planner.maps import thesis_scenario

    thesis = thesis_scenario(5, 1)
    grid = PlanningGrid(thesis.occupancy, PLANNER_RADIUS)
    route = plan_path(grid, thesis.start, thesis.goal, planner='aco', seed=1).points
    timer = RouteTimer(route, robot_speed)
    examples = {}
    blocker = blocker_on_route(timer, 10.0, 1.0)
    examples['blocker'] = (Scenario((blocker,), 'blocker'), (
        'A blocker that appears on the default route (thesis map, 5 obstacles, seed 1;\n'
        f'route (1, 1) -> (20, 20)): a 1 m disc 10 m along the first leg, appearing at\n'
        f't = {blocker.appear:.3f} s, when a robot driving at {robot_speed} m/s from the start '
        'is still >= 4 m away.\nWritten by wmr_sim.scenario_gen thesis-examples.'))
    walker = walker_across_route(timer, 20.0, speed=0.5, approach=2.0, depart=3.0, side=1,
                                 lead=0.5)
    examples['walker'] = (Scenario((walker,), 'walker'), (
        'A walker (0.3 m disc, 0.5 m/s) crossing the default route 20 m from the start, from\n'
        'its left to its right, out of the route\'s way before a robot at '
        f'{robot_speed} m/s could get there.\nWritten by wmr_sim.scenario_gen thesis-examples.'))
    # the door: a wall of 0.6 m discs along y = 5.5 across the whole map; the default route's
    # first leg crosses it near x = 8, where the door, a 1.2 m disc, closes a 1.8 m gap. It is
    # the only way through: the robot must wait for it
    wall = [DynamicObstacle(0.6, 0.0, math.inf, np.array([[0.0, x, 5.5]]))
            for x in (*np.arange(0.5, 7.0, 1.0), *np.arange(9.5, 21.0, 1.0))]
    door = DynamicObstacle(1.2, 0.0, 5.0, np.array([[0.0, 8.0, 5.5]]))
    examples['door'] = (Scenario((door, *wall), 'door'), (
        'A door that opens: a wall of 0.6 m discs along y = 5.5 across the whole map (thesis\n'
        'map, 5 obstacles, seed 1), across the default route; the door (obstacles[0], a 1.2 m\n'
        'disc where the route crosses, 8.3 m from the start) vanishes at t = 5 s and leaves a\n'
        '1.8 m gap, the only way through: the robot has to wait for it.\n'
        'Written by wmr_sim.scenario_gen thesis-examples.'))
    return examples


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m wmr_sim.scenario_gen',
        description='Write seeded dynamic scenarios, or the thesis-map examples.')
    commands = parser.add_subparsers(dest='command', required=True)
    one = commands.add_parser('generate', help='a box map and its scenario')
    one.add_argument('--seed', type=int, default=0)
    one.add_argument('directory', type=Path)
    examples = commands.add_parser('thesis-examples', help='blocker/walker/door on the thesis map')
    examples.add_argument('directory', type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == 'generate':
            paths = generate(args.seed).write(args.directory)
            written = [paths['map'], paths['map'].with_suffix('.pgm'), paths['scenario']]
        else:
            args.directory.mkdir(parents=True, exist_ok=True)
            written = []
            for name, (scenario, header) in thesis_examples().items():
                path = args.directory / f'{name}.yaml'
                path.write_text(dump_scenario(scenario, header))
                written.append(path)
    except RuntimeError as error:
        print(f'scenario_gen: {error}', file=sys.stderr)
        return 2
    except OSError as error:
        print(f'scenario_gen: cannot write to {args.directory}: {error.strerror or error}',
              file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
