"""A costmap obstacle layer over the static map, marked and cleared by laser scans.

The semantics of Nav2's ``nav2_costmap_2d::ObstacleLayer`` for one LaserScan source, on a grid
the size of the static map:

* **clearing** (first, for every beam): the cells a beam passes through are cleared, from
  ``raytrace_min_range`` up to its return, or up to ``raytrace_max_range`` (but see below)
  for a longer beam or a ``+inf`` return (no echo: the beam's whole reach is free; Nav2's
  ``inf_is_valid``);
  the cell holding the beam's end is not cleared (it is what the beam hit);
* **marking** (then, so this scan's marks survive its own clearing): the cell of every finite
  return between ``obstacle_min_range`` and ``obstacle_max_range`` is marked lethal;
* **the static map is never cleared**: the layer's overlay is separate from it and never
  holds a static cell; :meth:`ObstacleLayer.lethal` is their union;
* **footprint clearing** (last, Nav2's ``footprint_clearing_enabled``): cells whose centre lies
  within ``robot_radius`` of the sensor are cleared: the robot stands there.

Returns that are NaN, ``-inf`` (too close, REP-117) or outside [range_min, range_max] are
ignored, as Nav2's scan projection drops them.

Two departures from Nav2, both about the static map, which Nav2's obstacle layer does not
know about (its static layer is combined afterwards):

* a beam is not traced through static cells: a real echo cannot come from behind a wall;
* a return within ``static_tolerance`` [m] short of a static cell along its beam is the
  static map's echo and marks nothing. Nav2 marks the cell of every return, so range noise
  (0.01 m) puts about half the echoes off a wall face into the free cell in front of it: on
  the thesis's 1 m cells that grows every wall seen by a metre.

And one about memory: a beam clears no cell beyond ``obstacle_max_range`` less a cell's
diagonal (:attr:`ObstacleLayer.clearing_reach`), so a scan clears only cells whose every point
it could mark again. A beam that grazes a row of obstacles crosses the free part of the cells
in front of the one it hits; within the marking range the same scan's other echoes mark those
cells again, beyond it nothing does, and Nav2's ``raytrace_max_range`` > ``obstacle_max_range``
erases such a wall from its far end as the robot drives along it (on the thesis map a wall
of discs lost a cell per scan and opened gaps a replan then drove to).

Each update reports the bounding box of the overlay cells it changed, so a planner can
re-inflate only that window (grown by its inflation radius). Cells are walked with
:func:`wmr_planner.raytrace.cast_ray`, the kernel the simulated LiDAR casts with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_common.geometry import checked_grid
from wmr_planner.raytrace import cast_ray, max_cells_on_ray

__all__ = ['CellBounds', 'LayerUpdate', 'ObstacleLayer', 'ObstacleLayerParams']


@dataclass(frozen=True)
class ObstacleLayerParams:
    """Parameters (Nav2's obstacle layer and its scan source, with Nav2's defaults)."""

    obstacle_max_range: float = 2.5  # [m] returns up to here mark
    obstacle_min_range: float = 0.0  # [m] returns from here on mark
    raytrace_max_range: float = 3.0  # [m] beams clear up to here
    raytrace_min_range: float = 0.0  # [m] beams clear from here on
    inf_is_valid: bool = True  # +inf returns clear the beam's reach (Nav2's default: false)
    footprint_clearing: bool = True  # clear the cells under the robot
    robot_radius: float = 0.3  # [m] the footprint cleared
    static_tolerance: float = 0.05  # [m] a return this close to a static cell is the map's

    def __post_init__(self) -> None:
        for name in ('obstacle_max_range', 'obstacle_min_range', 'raytrace_max_range',
                     'raytrace_min_range', 'robot_radius', 'static_tolerance'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be a finite number >= 0 m, got {value!r}')
        if self.obstacle_min_range > self.obstacle_max_range:
            raise ValueError(f'obstacle_min_range ({self.obstacle_min_range}) is above '
                             f'obstacle_max_range ({self.obstacle_max_range})')
        if self.raytrace_min_range > self.raytrace_max_range:
            raise ValueError(f'raytrace_min_range ({self.raytrace_min_range}) is above '
                             f'raytrace_max_range ({self.raytrace_max_range})')


@dataclass(frozen=True)
class CellBounds:
    """An inclusive box of cells: ix_min..ix_max, iy_min..iy_max."""

    ix_min: int
    iy_min: int
    ix_max: int
    iy_max: int

    def grown(self, cells: int, width: int, height: int) -> CellBounds:
        """The box grown by ``cells`` on every side, kept inside a width x height grid."""
        return CellBounds(max(self.ix_min - cells, 0), max(self.iy_min - cells, 0),
                          min(self.ix_max + cells, width - 1), min(self.iy_max + cells,
                                                                   height - 1))

    @property
    def slices(self) -> tuple[slice, slice]:
        """(rows, columns) to index a (height, width) array with."""
        return slice(self.iy_min, self.iy_max + 1), slice(self.ix_min, self.ix_max + 1)


@dataclass(frozen=True, eq=False)
class LayerUpdate:
    """What one scan did: the overlay after it (read-only view) and the box of the cells it
    changed (None: nothing changed)."""

    overlay: np.ndarray
    changed: CellBounds | None


@njit(cache=True, nogil=True)
def _update(static: np.ndarray, overlay: np.ndarray, origin_x: float, origin_y: float,
            resolution: float, x: float, y: float, theta: float, ranges: np.ndarray,
            angles: np.ndarray, range_min: float, range_max: float, obstacle_min: float,
            obstacle_max: float, raytrace_min: float, raytrace_max: float, inf_is_valid: bool,
            static_tolerance: float, footprint_radius: float,
            cells: np.ndarray) -> tuple[int, int, int, int]:
    """Clear, mark and clear the footprint in place; returns the box (ix0, iy0, ix1, iy1) of
    every cell written (ix0 > ix1 when none), a superset of the cells that changed."""
    height, width = static.shape
    no_cells = np.empty(0, dtype=np.int64)
    marks = np.full(ranges.shape[0], -1, dtype=np.int64)
    ix0, iy0, ix1, iy1 = width, height, -1, -1
    for i in range(ranges.shape[0]):
        r = ranges[i]
        finite = math.isfinite(r)
        if finite:
            if r < range_min or r > range_max:
                continue
        elif not (r > 0.0 and inf_is_valid):
            continue  # NaN, -inf, or +inf not taken as free space
        cos_a, sin_a = math.cos(theta + angles[i]), math.sin(theta + angles[i])
        # where the beam meets the static map, looking a little past a finite return
        reach = r + static_tolerance if finite else raytrace_max
        _, wall, _ = cast_ray(static, origin_x, origin_y, resolution, x, y, cos_a, sin_a,
                              reach, True, no_cells)
        explained = finite and wall <= reach
        # the beam ends at its echo, or at the static cell that echoed it (so the free cells
        # in front of that cell are cleared), or where no echo came from
        if explained:
            end = wall
        elif finite:
            end = r
        else:
            end = min(raytrace_max, wall)
        clear_to = min(end, raytrace_max)
        last = -1
        if clear_to > raytrace_min:
            count, _, last = cast_ray(static, origin_x, origin_y, resolution,
                                      x + raytrace_min * cos_a, y + raytrace_min * sin_a,
                                      cos_a, sin_a, clear_to - raytrace_min, False, cells)
            for k in range(count - 1):  # all but the cell holding the end
                index = cells[k]
                cy, cx = index // width, index % width
                if overlay[cy, cx]:
                    overlay[cy, cx] = False
                    ix0, iy0 = min(ix0, cx), min(iy0, cy)
                    ix1, iy1 = max(ix1, cx), max(iy1, cy)
        if not finite or explained or r < obstacle_min or r > obstacle_max:
            continue
        end_x, end_y = x + r * cos_a, y + r * sin_a
        gx, gy = (end_x - origin_x) / resolution, (end_y - origin_y) / resolution
        if not (0.0 <= gx <= width and 0.0 <= gy <= height):
            continue  # the echo lies outside the map
        if not (clear_to == r and r > raytrace_min):
            _, _, last = cast_ray(static, origin_x, origin_y, resolution, x, y, cos_a, sin_a,
                                  r, False, no_cells)
        marks[i] = last
    for i in range(ranges.shape[0]):
        index = marks[i]
        if index < 0:
            continue
        cy, cx = index // width, index % width
        if not static[cy, cx] and not overlay[cy, cx]:
            overlay[cy, cx] = True
            ix0, iy0 = min(ix0, cx), min(iy0, cy)
            ix1, iy1 = max(ix1, cx), max(iy1, cy)
    if footprint_radius > 0.0:
        gx, gy = (x - origin_x) / resolution, (y - origin_y) / resolution
        span = footprint_radius / resolution
        radius_sq = span * span
        for cy in range(max(int(math.floor(gy - span)), 0),
                        min(int(math.floor(gy + span)) + 1, height)):
            for cx in range(max(int(math.floor(gx - span)), 0),
                            min(int(math.floor(gx + span)) + 1, width)):
                if overlay[cy, cx] and (cx + 0.5 - gx) ** 2 + (cy + 0.5 - gy) ** 2 <= radius_sq:
                    overlay[cy, cx] = False
                    ix0, iy0 = min(ix0, cx), min(iy0, cy)
                    ix1, iy1 = max(ix1, cx), max(iy1, cy)
    return ix0, iy0, ix1, iy1


class ObstacleLayer:
    """The obstacles a scanner has seen, as a lethal overlay on the static map's grid.

    Args:
        static: (height, width) bool, the static map's lethal cells (row 0 at the bottom;
            e.g. ``PlanningGrid.lethal``); never cleared.
        resolution: [m/cell]; origin: [m] map-frame lower-left corner of cell (0, 0).
        params: ranges and options (Nav2's defaults).
    """

    def __init__(self, static: np.ndarray, resolution: float,
                 origin: tuple[float, float] = (0.0, 0.0),
                 params: ObstacleLayerParams = ObstacleLayerParams()) -> None:
        self.static, self.resolution, self.origin = checked_grid(static, resolution, origin,
                                                                 'static')
        self.params = params
        self._overlay = np.zeros_like(self.static)
        reach = max(params.raytrace_max_range, params.obstacle_max_range)
        self._cells = np.zeros(max_cells_on_ray(reach + params.static_tolerance, resolution),
                               dtype=np.int64)

    @property
    def clearing_reach(self) -> float:
        """[m] how far a beam clears: ``raytrace_max_range``, but no cell that a return
        beyond ``obstacle_max_range`` could lie in (that range less a cell's diagonal)."""
        params = self.params
        return max(min(params.raytrace_max_range,
                       params.obstacle_max_range - math.sqrt(2.0) * self.resolution), 0.0)

    @property
    def overlay(self) -> np.ndarray:
        """(height, width) bool, read-only view: the cells marked by scans (never static)."""
        view = self._overlay.view()
        view.setflags(write=False)
        return view

    def lethal(self) -> np.ndarray:
        """(height, width) bool: static | overlay, what a planner must avoid now."""
        return self.static | self._overlay

    def reset(self) -> None:
        """Forget every mark (e.g. when the map changes)."""
        self._overlay[:] = False

    def update(self, pose: tuple[float, float, float], ranges: np.ndarray, angle_min: float,
               angle_increment: float, range_min: float, range_max: float) -> LayerUpdate:
        """Apply one LaserScan taken at ``pose`` (x [m], y [m], theta [rad]: the scanner in
        the map frame); the other arguments are the LaserScan fields of the same names.

        Raises:
            ValueError: a pose or scan field is not finite, or range_min > range_max.
        """
        x, y, theta = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (x, y, theta, angle_min, angle_increment,
                                               range_min, range_max)):
            raise ValueError('pose and scan fields must be finite, got pose '
                             f'{pose}, angle_min {angle_min}, angle_increment '
                             f'{angle_increment}, range_min {range_min}, range_max {range_max}')
        if range_min > range_max:
            raise ValueError(f'range_min ({range_min}) is above range_max ({range_max})')
        ranges = np.ascontiguousarray(ranges, dtype=float).reshape(-1)
        angles = angle_min + np.arange(len(ranges)) * angle_increment
        params = self.params
        before = self._overlay.copy()
        ix0, iy0, ix1, iy1 = _update(
            self.static, self._overlay, self.origin[0], self.origin[1], self.resolution, x, y,
            theta, ranges, angles, float(range_min), float(range_max),
            params.obstacle_min_range, params.obstacle_max_range, params.raytrace_min_range,
            self.clearing_reach, params.inf_is_valid, params.static_tolerance,
            params.robot_radius if params.footprint_clearing else 0.0, self._cells)
        changed = None
        if ix0 <= ix1:
            rows, cols = np.nonzero(before[iy0:iy1 + 1, ix0:ix1 + 1]
                                    != self._overlay[iy0:iy1 + 1, ix0:ix1 + 1])
            if len(rows):
                changed = CellBounds(ix0 + int(cols.min()), iy0 + int(rows.min()),
                                     ix0 + int(cols.max()), iy0 + int(rows.max()))
        return LayerUpdate(self.overlay, changed)
