"""When to replan, and on what: the obstacle layer over the static map and the route it blocks.

The planner node's replanning core (issue 12; no rclpy). A :class:`Replanner` holds

* the **obstacle layer** (:class:`wmr_planner.obstacle_layer.ObstacleLayer`) over the static
  map's lethal cells, updated from every LaserScan at the robot's pose;
* the **route** being driven (the waypoints the controller was last given) and its goal;
* the **grid to plan on** now: the static map with the layer's cells as lethal, inflated by
  the same inflation as the static cells (``wmr_planner.grid.inflate``) but to
  ``inflation_radius`` instead of the robot radius (:meth:`planning_grid`, rebuilt only when
  the layer changed), and the cells that inflation blocks beyond the static map's own blocked
  cells (what can block a route planned on the static map). A static cell is the obstacle
  itself; a marked cell only holds an echo off an obstacle's near side, which may lie
  anywhere in the cell and move on: a path that keeps the robot radius from the marked
  square can still pass within a few centimetres of the obstacle (a smoothed path runs along
  the corners of free cells), so the layer keeps the robot's disc plus a cell clear
  (``inflation_radius``, 0.9 m by default on 0.5 m cells). Near the robot (within
  ``inflation_radius``) only the robot radius applies, so that the robot can plan away from
  an obstacle that came close;
* the **decision** (:meth:`decide`): replan when what the layer knows blocks the rest of the
  route (``'blocked'``, as Nav2's ``PathExpiringTimer``/``IsPathValid`` condition does) or
  every ``period`` [s] of sim time (``'period'``, Nav2's ``RateController`` around
  ``ComputePathToPose``; 0 = only when blocked). A blocked route is replanned only once per
  change of the layer: a replan that cannot get round the obstacle (no path) does not
  retry on every scan, it waits for the layer to change or the period to pass.

The route check walks the rest of the route from the robot's nearest point on it, sampling
each segment every quarter cell, and reports the distance along it to the first sample in a
newly blocked cell (open cells, as the planner's cell-centre paths see them). Only cells the
layer blocks are checked: a route planned on the static map already keeps clear of it. Round
the robot the check reads the grid a replan from there would plan on (only the robot radius
near it): a route that leads the robot out of the layer's inflation is not blocked by the
very cells it was planned to leave (else every scan that moves a mark replans it again).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wmr_planner.grid import OCCUPIED, OccupancyGrid, PlanningGrid, inflate
from wmr_planner.obstacle_layer import CellBounds, LayerUpdate, ObstacleLayer, ObstacleLayerParams

__all__ = ['BLOCKED', 'DEFAULT_LAYER', 'PERIOD', 'ReplanConfig', 'Replanner', 'RouteBlock',
           'layer_occupancy', 'nearest_on_route']

BLOCKED = 'blocked'
PERIOD = 'period'
SAMPLES_PER_CELL = 4
# Nav2's 2.5 m marking range is 0.42 s of driving at the thesis robot's 6 m/s: the planner
# marks to 6 m (1 s) and clears no farther (a scan clears only what it could mark again:
# ObstacleLayer.clearing_reach); the LiDAR bench shows the cost barely changes.
DEFAULT_LAYER = ObstacleLayerParams(obstacle_max_range=6.0, raytrace_max_range=6.0)


@dataclass(frozen=True)
class ReplanConfig:
    """The planner's replanning parameters (``replan_period``, ``replan_warm_start``,
    ``replan_goal_tolerance``, ``obstacle_layer.*``)."""

    period: float = 1.0  # [s] sim time between periodic replans; 0 = only when blocked
    warm_start: bool = True  # each replan's colony starts from the previous one's pheromone
    goal_tolerance: float = 0.5  # [m] no replanning this close to the goal
    inflation_radius: float = 0.9  # [m] the layer's cells are inflated by this for planning
    layer: ObstacleLayerParams = field(default_factory=lambda: DEFAULT_LAYER)


@dataclass(frozen=True)
class RouteBlock:
    """Where the rest of the route first enters a cell the layer blocks."""

    distance: float  # [m] along the route from the robot's nearest point on it
    point: tuple[float, float]  # [m] that sample
    cell: tuple[int, int]  # (ix, iy)


def layer_occupancy(static: OccupancyGrid, overlay: np.ndarray, robot_radius: float,
                    inflation_radius: float,
                    position: tuple[float, float] | None = None) -> OccupancyGrid:
    """The static map with the layer's cells (``overlay``, the same shape) set to OCCUPIED,
    and around them the cells that inflating them by ``inflation_radius - robot_radius``
    reaches (a planning grid inflates all by ``robot_radius`` on top), except within
    ``inflation_radius`` of ``position``."""
    resolution = static.resolution
    ring = inflate(np.ascontiguousarray(overlay), (inflation_radius - robot_radius) / resolution)
    if position is not None:
        height, width = overlay.shape
        xs = static.origin[0] + (np.arange(width) + 0.5) * resolution
        ys = static.origin[1] + (np.arange(height) + 0.5) * resolution
        near = np.hypot(xs[None, :] - position[0], ys[:, None] - position[1]) < inflation_radius
        ring &= ~near | overlay
    data = np.where(ring, np.int8(OCCUPIED), static.data).astype(np.int8)
    return OccupancyGrid(data, resolution, static.origin)


def nearest_on_route(route: np.ndarray, position: tuple[float, float]) -> tuple[int, np.ndarray]:
    """(segment index k, point) of the point of ``route`` (n, 2) nearest ``position``: the
    point lies on segment k -> k + 1 (k = 0 for a single point)."""
    route = np.asarray(route, dtype=float).reshape(-1, 2)
    p = np.asarray(position, dtype=float)
    if len(route) == 1:
        return 0, route[0].copy()
    a, b = route[:-1], route[1:]
    ab = b - a
    squared = np.einsum('ij,ij->i', ab, ab)
    t = np.clip(np.einsum('ij,ij->i', p - a, ab) / np.where(squared > 0, squared, 1.0), 0, 1)
    nearest = a + t[:, None] * ab
    k = int(np.argmin(np.einsum('ij,ij->i', nearest - p, nearest - p)))
    return k, nearest[k]


class Replanner:
    """The obstacle layer, the route and the replanning decision of one planner.

    Args:
        static: the static map (the planner's own, un-inflated).
        robot_radius: [m] the planner's inflation radius (``robot_radius``).
        occupied_threshold, allow_unknown: as the planner's grid.
        layer: the obstacle layer's parameters (None: its defaults).
        period: [s] sim time between periodic replans; 0 = only when the route is blocked.
        goal_tolerance: [m] no replanning with the robot this close to the route's goal.
        inflation_radius: [m] the layer's cells block cell centres closer than this (at
            least ``robot_radius``: the static cells' inflation).
    """

    def __init__(self, static: OccupancyGrid, robot_radius: float,
                 occupied_threshold: int = 65, allow_unknown: bool = False,
                 layer: ObstacleLayerParams | None = None,
                 period: float = 1.0, goal_tolerance: float = 0.5,
                 inflation_radius: float = 0.9) -> None:
        if not (math.isfinite(period) and period >= 0.0):
            raise ValueError(f'period must be a finite number >= 0 s, got {period}')
        self.static = static
        self.robot_radius = float(robot_radius)
        self.occupied_threshold = occupied_threshold
        self.allow_unknown = allow_unknown
        self.period = float(period)
        self.goal_tolerance = float(goal_tolerance)
        self.inflation_radius = max(float(inflation_radius), float(robot_radius))
        self._static_grid = PlanningGrid(static, robot_radius, occupied_threshold, allow_unknown)
        self.layer = ObstacleLayer(self._static_grid.lethal, static.resolution, static.origin,
                                   layer or ObstacleLayerParams())
        self._grid: PlanningGrid | None = self._static_grid
        self._new_blocked = np.zeros_like(self._static_grid.blocked)
        self.route: np.ndarray | None = None
        self.last_plan_time: float | None = None
        self.changed_since_plan = False
        self.scans = 0

    # ------------------------------------------------------------------ inputs
    def set_route(self, points: np.ndarray | None, now: float | None = None) -> None:
        """The route being driven ((n, 2) [m]; None or empty: none, nothing to replan)."""
        points = None if points is None else np.asarray(points, dtype=float).reshape(-1, 2)
        self.route = points if points is not None and len(points) else None
        if now is not None:
            self.last_plan_time = now

    def planned(self, now: float) -> None:
        """A plan was made now (successful or not): the period and the layer's news restart."""
        self.last_plan_time = now
        self.changed_since_plan = False

    def scan(self, pose: tuple[float, float, float], ranges: np.ndarray, angle_min: float,
             angle_increment: float, range_min: float, range_max: float) -> LayerUpdate:
        """Update the layer with one LaserScan taken at ``pose`` (see ObstacleLayer.update)."""
        update = self.layer.update(pose, ranges, angle_min, angle_increment, range_min,
                                   range_max)
        self.scans += 1
        if update.changed is not None:
            self._grid = None
            self.changed_since_plan = True
        return update

    def clear_layer(self) -> None:
        """Forget every mark (Nav2's ClearCostmap recovery, after a replan found no way):
        the next scan marks again what is there now, and counts as a change."""
        self.layer.reset()
        self._grid = None

    def reset(self) -> None:
        """Forget the layer (e.g. sim time went back)."""
        self.layer.reset()
        self._grid = self._static_grid
        self._new_blocked = np.zeros_like(self._static_grid.blocked)
        self.changed_since_plan = False
        self.last_plan_time = None

    # ------------------------------------------------------------------ grids
    def occupancy(self, position: tuple[float, float] | None = None) -> OccupancyGrid:
        """The static map with the layer's cells, inflated for planning, except near
        ``position`` (:func:`layer_occupancy`)."""
        return layer_occupancy(self.static, self.layer.overlay, self.robot_radius,
                               self.inflation_radius, position)

    def planning_grid(self, position: tuple[float, float] | None = None) -> PlanningGrid:
        """The grid to plan on now: static and layer (see :meth:`occupancy`), inflated by
        ``robot_radius`` (the static map's own grid while the layer is empty). Without
        ``position`` it is cached until the layer changes."""
        if not self.layer.overlay.any():
            return self._static_grid
        if position is not None:
            return PlanningGrid(self.occupancy(position), self.robot_radius,
                                self.occupied_threshold, self.allow_unknown)
        if self._grid is None:
            self._grid = PlanningGrid(self.occupancy(), self.robot_radius,
                                      self.occupied_threshold, self.allow_unknown)
            self._new_blocked = self._grid.blocked & ~self._static_grid.blocked
        return self._grid

    @property
    def newly_blocked(self) -> np.ndarray:
        """(height, width) bool: cells blocked now that the static map's grid leaves free."""
        if self.planning_grid() is self._static_grid:
            self._new_blocked = np.zeros_like(self._static_grid.blocked)
        return self._new_blocked

    @staticmethod
    def free_start(grid: PlanningGrid, position: tuple[float, float],
                   reach: float = 1.5) -> tuple[float, float] | None:
        """Where to plan from: ``position`` when its cell is free on ``grid``, else the centre
        of the nearest free cell within ``reach`` [m] (the robot came closer to an obstacle
        than the planner's radius: it plans its way out), else None."""
        cell = grid.world_to_cell(*position)
        if grid.is_free(cell):
            return position
        cells = int(math.ceil(reach / grid.resolution))
        best, best_distance = None, math.inf
        for iy in range(cell[1] - cells, cell[1] + cells + 1):
            for ix in range(cell[0] - cells, cell[0] + cells + 1):
                if not grid.is_free((ix, iy)):
                    continue
                centre = grid.cell_to_world((ix, iy))
                distance = math.dist(centre, position)
                if distance <= reach and distance < best_distance:
                    best, best_distance = centre, distance
        return best

    def blocked_near(self, position: tuple[float, float]) -> np.ndarray:
        """``newly_blocked``, but within reach of ``position`` the cells that
        ``planning_grid(position)`` blocks beyond the static map's grid, inflated on a
        window round the robot only (the map's share is one copy of ``newly_blocked``)."""
        blocked = self.newly_blocked
        resolution = self.static.resolution
        # the exemption reaches inflation_radius, and the robot radius grows its edge
        reach = self.inflation_radius + self.robot_radius + 2.0 * resolution
        # ...and the cells there depend on the marks up to the ring's width beyond
        margin = int(math.ceil((reach + self.inflation_radius) / resolution)) + 2
        height, width = blocked.shape
        ix, iy = (min(max(c, 0), n - 1) for c, n in
                  zip(self.static.world_to_cell(*position), (width, height)))
        rows, cols = CellBounds(ix, iy, ix, iy).grown(margin, width, height).slices
        ox = self.static.origin[0] + cols.start * resolution
        oy = self.static.origin[1] + rows.start * resolution
        part = OccupancyGrid(np.ascontiguousarray(self.static.data[rows, cols]), resolution,
                             (ox, oy))
        grid = PlanningGrid(layer_occupancy(part, self.layer.overlay[rows, cols],
                                            self.robot_radius, self.inflation_radius, position),
                            self.robot_radius, self.occupied_threshold, self.allow_unknown)
        xs = ox + (np.arange(cols.stop - cols.start) + 0.5) * resolution
        ys = oy + (np.arange(rows.stop - rows.start) + 0.5) * resolution
        inside = np.hypot(xs[None, :] - position[0], ys[:, None] - position[1]) < reach
        blocked = blocked.copy()
        blocked[rows, cols] = np.where(
            inside, grid.blocked & ~self._static_grid.blocked[rows, cols], blocked[rows, cols])
        return blocked

    # ------------------------------------------------------------------ decisions
    def route_block(self, position: tuple[float, float]) -> RouteBlock | None:
        """Where the rest of the route (from the robot's nearest point on it) first enters a
        cell the layer blocks, or None (near the robot: :meth:`blocked_near`)."""
        if self.route is None:
            return None
        if not self.newly_blocked.any():
            return None
        blocked = self.blocked_near(position)
        k, here = nearest_on_route(self.route, position)
        points = np.vstack([here, self.route[k + 1:]])
        resolution = self.static.resolution
        ox, oy = self.static.origin
        height, width = blocked.shape
        travelled = 0.0
        for a, b in zip(points[:-1], points[1:]):
            length = float(np.hypot(*(b - a)))
            steps = max(1, math.ceil(length / resolution * SAMPLES_PER_CELL))
            s = np.linspace(0.0, 1.0, steps + 1)
            samples = a + s[:, None] * (b - a)
            ix = np.floor((samples[:, 0] - ox) / resolution).astype(np.int64)
            iy = np.floor((samples[:, 1] - oy) / resolution).astype(np.int64)
            inside = (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height)
            hits = np.flatnonzero(inside & blocked[np.clip(iy, 0, height - 1),
                                                   np.clip(ix, 0, width - 1)])
            if len(hits):
                j = int(hits[0])
                return RouteBlock(travelled + s[j] * length,
                                  (float(samples[j, 0]), float(samples[j, 1])),
                                  (int(ix[j]), int(iy[j])))
            travelled += length
        return None

    def decide(self, now: float, position: tuple[float, float]) -> str | None:
        """Why to replan now (BLOCKED, PERIOD), or None. Nothing without a route, nor with
        the robot within ``goal_tolerance`` of its goal (it is arriving)."""
        if self.route is None:
            return None
        if math.dist(position, self.route[-1]) <= self.goal_tolerance:
            return None
        if self.changed_since_plan and self.route_block(position) is not None:
            return BLOCKED
        if self.period > 0.0 and (self.last_plan_time is None
                                  or now - self.last_plan_time >= self.period):
            return PERIOD
        return None
