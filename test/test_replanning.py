"""wmr_planner.replanning: the layer over the static map, the blocked-route check, the decision.

Scans are cast here in closed form (a disc in front of the robot in an empty room: the
ray-circle intersection), not with the world's LiDAR; blocked cells are checked against
the inflation written out here (cell centres within the robot radius of a marked cell).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_planner.grid import OccupancyGrid
from wmr_planner.obstacle_layer import ObstacleLayerParams
from wmr_planner.replanning import BLOCKED, PERIOD, Replanner, nearest_on_route

pytestmark = pytest.mark.unit

RESOLUTION = 0.5
ANGLES = -math.pi + np.arange(360) * 2 * math.pi / 360


def room() -> OccupancyGrid:
    data = np.zeros((20, 40), dtype=np.int8)  # 20 m x 10 m
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return OccupancyGrid(data, RESOLUTION, (0.0, 0.0))


def disc_scan(pose, disc, range_max=10.0):
    """Ranges to one disc only (inf where a beam misses it: the room is beyond range)."""
    x, y, theta = pose
    out = np.full(len(ANGLES), np.inf)
    for k, angle in enumerate(ANGLES):
        dx, dy = math.cos(theta + angle), math.sin(theta + angle)
        fx, fy = x - disc[0], y - disc[1]
        b = fx * dx + fy * dy
        c = fx * fx + fy * fy - disc[2] ** 2
        if b * b - c >= 0 and -b - math.sqrt(b * b - c) >= 0:
            t = -b - math.sqrt(b * b - c)
            if t <= range_max:
                out[k] = t
    return out


def scan(replanner, pose, disc):
    step = 2 * math.pi / 360
    return replanner.scan(pose, disc_scan(pose, disc), -math.pi, step, 0.12, 10.0)


LAYER = ObstacleLayerParams(obstacle_max_range=8.0, raytrace_max_range=9.0)


def to_marks(marked) -> np.ndarray:
    """(20, 40) [m] distance from each cell centre to the nearest marked cell's square."""
    iy, ix = np.mgrid[0:20, 0:40]
    cx, cy = (ix + 0.5) * RESOLUTION, (iy + 0.5) * RESOLUTION
    nearest = np.full(cx.shape, np.inf)
    for my, mx in marked:
        x0, y0 = mx * RESOLUTION, my * RESOLUTION
        dx = np.maximum(np.maximum(x0 - cx, cx - x0 - RESOLUTION), 0.0)
        dy = np.maximum(np.maximum(y0 - cy, cy - y0 - RESOLUTION), 0.0)
        nearest = np.minimum(nearest, np.hypot(dx, dy))
    return nearest
ROUTE = np.array([[2.0, 5.0], [18.0, 5.0]])


def test_nearest_point_on_a_route() -> None:
    route = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    assert nearest_on_route(route, (1.0, 1.0)) == (0, pytest.approx([1.0, 0.0]))
    k, point = nearest_on_route(route, (5.0, 3.0))
    assert k == 1 and point == pytest.approx([4.0, 3.0])


def test_a_disc_seen_on_the_route_blocks_it_and_is_inflated_like_static_cells() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=0.0,
                          inflation_radius=0.6)
    replanner.set_route(ROUTE, now=0.0)
    assert replanner.decide(0.1, (2.0, 5.0)) is None  # nothing seen, no period
    update = scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))
    assert update.changed is not None
    marked = np.argwhere(replanner.layer.overlay)
    # the echoes come off the disc's near side: x in [7.4, 8]
    xs = (marked[:, 1] + 0.5) * RESOLUTION
    assert xs.min() >= 7.0 and xs.max() <= 8.5
    # inflation: every free cell whose centre is closer than 0.6 m to a marked cell is blocked
    static = replanner._static_grid.blocked
    assert (replanner.newly_blocked == ((to_marks(marked) < 0.6 - 1e-9) & ~static)).all()
    block = replanner.route_block((2.0, 5.0))
    assert block is not None and 4.5 <= block.distance <= 5.4  # 6.4..7.4 m minus 2 m
    assert replanner.decide(0.2, (2.0, 5.0)) == BLOCKED
    replanner.planned(0.2)
    # the same layer again: no retry on every scan while nothing changed
    assert replanner.decide(0.3, (2.0, 5.0)) is None


def test_the_layer_keeps_inflation_radius_clear_except_near_the_robot() -> None:
    replanner = Replanner(room(), robot_radius=0.4, layer=LAYER, period=0.0,
                          inflation_radius=1.0)
    scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))
    marked = np.argwhere(replanner.layer.overlay)
    distance = to_marks(marked)
    blocked = replanner.planning_grid().blocked
    static = replanner._static_grid.blocked
    # an inflation by 0.6 m, then by the robot's 0.4 m: at least the 1 m minus the half
    # diagonal of a cell at which the first one decides, at most 1 m plus that
    assert blocked[(distance < 1.0 - 0.5 * math.sqrt(2) * RESOLUTION) & ~static].all()
    assert not blocked[(distance >= 1.0 + 0.5 * math.sqrt(2) * RESOLUTION) & ~static].any()
    assert blocked[distance < 0.4 - 1e-9].all()
    # a robot standing 0.7 m from the marks: only its radius applies around it, so its own
    # cell is free to plan from; the marks themselves still block
    robot = (6.3, 5.25)
    near = replanner.planning_grid(robot)
    cell = (int(robot[0] / RESOLUTION), int(robot[1] / RESOLUTION))
    assert blocked[cell[1], cell[0]] and not near.blocked[cell[1], cell[0]]
    assert near.blocked[distance < 0.4 - 1e-9].all()


def test_the_route_past_the_robot_does_not_count() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=0.0)
    replanner.set_route(ROUTE, now=0.0)
    scan(replanner, (12.0, 5.0, 0.0), (10.0, 5.0, 0.6))  # seen behind a robot at 12 m
    assert replanner.route_block((12.0, 5.0)) is None
    assert replanner.route_block((3.0, 5.0)) is not None


def test_a_vanished_obstacle_is_cleared_and_unblocks() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=0.0)
    replanner.set_route(ROUTE, now=0.0)
    scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))
    assert replanner.route_block((2.0, 5.0)) is not None
    # gone: every beam returns nothing within range and clears its reach
    step = 2 * math.pi / 360
    update = replanner.scan((2.0, 5.0, 0.0), np.full(360, np.inf), -math.pi, step, 0.12, 10.0)
    assert update.changed is not None and not replanner.layer.overlay.any()
    assert replanner.planning_grid() is replanner._static_grid
    assert replanner.route_block((2.0, 5.0)) is None


def test_the_period_replans_without_a_block_and_nothing_without_a_route() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=1.0)
    assert replanner.decide(5.0, (2.0, 5.0)) is None  # no route
    replanner.set_route(ROUTE, now=0.0)
    assert replanner.decide(0.99, (2.0, 5.0)) is None
    assert replanner.decide(1.0, (2.0, 5.0)) == PERIOD
    replanner.planned(1.0)
    assert replanner.decide(1.5, (2.0, 5.0)) is None
    assert replanner.decide(9.0, (17.6, 5.0)) is None  # arriving: within 0.5 m of the goal
    replanner.set_route(None)
    assert replanner.decide(9.0, (2.0, 5.0)) is None
    with pytest.raises(ValueError, match='period'):
        Replanner(room(), 0.6, period=-1.0)


def test_clearing_the_layer_forgets_every_mark_until_the_next_scan() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=0.0)
    replanner.set_route(ROUTE, now=0.0)
    scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))
    assert replanner.route_block((2.0, 5.0)) is not None
    replanner.planned(0.1)
    replanner.clear_layer()
    assert not replanner.layer.overlay.any()
    assert replanner.planning_grid() is replanner._static_grid
    assert replanner.route_block((2.0, 5.0)) is None
    update = scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))  # still there: marked again
    assert update.changed is not None
    assert replanner.decide(0.2, (2.0, 5.0)) == BLOCKED


def test_a_robot_too_close_to_a_wall_plans_from_the_nearest_free_cell() -> None:
    replanner = Replanner(room(), robot_radius=0.6, layer=LAYER, period=0.0)
    grid = replanner.planning_grid()
    assert replanner.free_start(grid, (5.0, 5.0)) == (5.0, 5.0)  # free: itself
    # 0.3 m from the bottom wall (cells of row 0 end at y = 0.5): inside the 0.6 m inflation
    start = replanner.free_start(grid, (5.1, 0.8))
    cell = grid.world_to_cell(*start)
    assert grid.is_free(cell) and not grid.is_free(grid.world_to_cell(5.1, 0.8))
    # the nearest free centre: row 2 (centres 0.75 m from the wall's top), the same column
    assert start == pytest.approx((5.25, 1.25))
    assert replanner.free_start(grid, (5.1, 0.8), reach=0.2) is None


def test_a_route_out_of_the_margin_round_the_robot_is_not_blocked_by_it() -> None:
    """A replan from within the layer's margin plans on the grid with only the robot radius
    near the robot; the route check reads that grid there, so the route it made is not
    blocked at once (which replanned on every scan that moved a mark: 207 replans in 120 s
    on the door scenario), while a route into the marks still is."""
    from wmr_planner.planning import plan_path

    replanner = Replanner(room(), robot_radius=0.4, layer=LAYER, period=0.0,
                          inflation_radius=1.0)
    scan(replanner, (2.0, 5.0, 0.0), (8.0, 5.0, 0.6))
    robot = (6.3, 5.25)  # 0.7 m from the marks: inside the 1 m margin
    cell = replanner.planning_grid().world_to_cell(*robot)
    assert replanner.newly_blocked[cell[1], cell[0]]
    replanner.changed_since_plan = True
    replanner.set_route(np.array([robot, (2.0, 5.25)]), now=0.0)
    assert replanner.route_block(robot) is None
    assert replanner.decide(0.1, robot) is None
    # seen from farther back, the margin holds again: the same route is blocked where it
    # runs within 1 m of the marks
    block = replanner.route_block((4.0, 5.25))
    assert block is None  # the rest of the route from (4, 5.25) leads away from them
    replanner.set_route(np.array([(2.0, 5.25), robot]))
    block = replanner.route_block((2.0, 5.25))
    # the marks begin at x = 7 m; the margin blocks cells whose centre is within 1 m of
    # them, give or take half a cell's diagonal: the route enters one 4 m on, a cell early
    first = 7.0 - 1.0 - 0.5 * math.sqrt(2) * RESOLUTION - RESOLUTION
    assert block is not None and first - 2.0 <= block.distance <= 7.0 - 1.0 + 0.5 - 2.0
    # into the marks from the robot: blocked by the robot radius alone, within a cell
    replanner.set_route(np.array([robot, (12.0, 5.25)]))
    block = replanner.route_block(robot)
    assert block is not None and block.distance < RESOLUTION
    # a plan from the robot on the grid a replan uses is never blocked where it starts
    for goal in [(2.0, 8.0), (2.0, 2.0), (12.0, 8.5), (18.0, 2.0)]:
        plan = plan_path(replanner.planning_grid(robot), robot, goal, planner='astar')
        replanner.set_route(plan.points)
        assert replanner.route_block(robot) is None, goal


def test_the_check_near_the_robot_is_the_replan_grid_on_a_window() -> None:
    """blocked_near equals planning_grid(position) (minus the static map's grid) within its
    reach, and the margin's grid beyond: random maps, marks, radii and resolutions."""
    rng = np.random.default_rng(3)
    for _ in range(40):
        resolution = float(rng.choice([0.05, 0.25, 0.5, 1.0]))
        data = np.where(rng.random((30, 36)) < 0.03, 100, 0).astype(np.int8)
        origin = (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        robot_radius = float(rng.uniform(0.0, 0.5))
        margin = robot_radius + float(rng.uniform(0.0, 1.0))
        replanner = Replanner(OccupancyGrid(data, resolution, origin), robot_radius,
                              inflation_radius=margin)
        marks = (rng.random(data.shape) < 0.05) & ~replanner._static_grid.lethal
        replanner.layer._overlay[:] = marks
        replanner._grid = None
        position = (origin[0] + rng.uniform(0, 36 * resolution),
                    origin[1] + rng.uniform(0, 30 * resolution))
        near = replanner.blocked_near(position)
        whole = replanner.planning_grid(position).blocked & ~replanner._static_grid.blocked
        assert (near == whole).all(), (resolution, robot_radius, margin)
