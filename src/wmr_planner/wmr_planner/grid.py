"""Occupancy grids with nav_msgs/OccupancyGrid semantics, in numpy (no ROS import).

A map is ``data[iy, ix]`` (row-major as in the message: ``index = iy * width + ix``), row 0 at
the bottom (smallest y), values -1 (unknown) or 0..100 (occupancy probability in percent).
``origin`` is the map-frame position [m] of the lower-left corner of cell (0, 0), so cell
(ix, iy) has its centre at ``origin + (ix + 0.5, iy + 0.5) * resolution``.

The planners search a :class:`PlanningGrid`: the map's lethal cells (value >=
``occupied_threshold``, and unknown cells unless ``allow_unknown``) inflated by
``robot_radius``. A cell is *blocked* when its centre lies closer than ``robot_radius`` to any
lethal cell, each lethal cell taken as the square of side ``resolution`` it covers, which is
how the mission measures clearance. Moves are 8-connected (:data:`MOTIONS`), a diagonal costs
sqrt(2) cells and may not cut the corner of a blocked cell (both orthogonal neighbours must be
free), so reachability is 4-connectivity of the free cells.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import InitVar, dataclass, field
from typing import Any

import numpy as np
from numba import njit

from wmr_common.geometry import RowMajorCells
from wmr_planner.errors import InvalidMap
from wmr_planner.result import CLOCK_EVERY, SLICE, Budget, spend

__all__ = [
    'FREE',
    'OCCUPIED',
    'UNKNOWN',
    'SQRT2',
    'MOTIONS',
    'Cell',
    'OccupancyGrid',
    'PlanningGrid',
    'octile_distance',
    'path_length',
]

FREE = 0
OCCUPIED = 100
UNKNOWN = -1
SQRT2 = math.sqrt(2.0)

Cell = tuple[int, int]

# dx, dy, cost [cells]: the 8-connected motion model, straight moves first.
MOTIONS = np.array([
    (1, 0, 1.0),
    (0, 1, 1.0),
    (-1, 0, 1.0),
    (0, -1, 1.0),
    (1, 1, SQRT2),
    (-1, 1, SQRT2),
    (-1, -1, SQRT2),
    (1, -1, SQRT2),
])


def octile_distance(a: Cell, b: Cell) -> float:
    """Length [cells] of the shortest 8-connected path from a to b on an empty grid."""
    dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


def path_length(cells: np.ndarray) -> float:
    """Length [cells] of a path of 8-connected cells, shape (n, 2) as (ix, iy)."""
    cells = np.asarray(cells)
    if len(cells) < 2:
        return 0.0
    steps = np.abs(np.diff(cells, axis=0))
    diagonal = (steps[:, 0] == 1) & (steps[:, 1] == 1)
    return float(np.count_nonzero(diagonal) * SQRT2 + np.count_nonzero(~diagonal))


# [m] every map corner lies within this of the map frame's origin: products of coordinates
# (segment tests, lengths) stay far from float overflow, and cells stay distinguishable.
MAX_COORDINATE = 1e12
# Adjacent cell borders must differ by this many float64 steps (ulps) at the map's largest
# coordinate, so that every cell's centre maps back to that cell.
_MIN_ULPS_PER_CELL = 1 << 10


def _check_extent(origin: tuple[float, float], resolution: float, width: int,
                  height: int) -> None:
    for axis, low, cells in (('x', origin[0], width), ('y', origin[1], height)):
        high = low + cells * resolution
        if not (abs(low) <= MAX_COORDINATE and abs(high) <= MAX_COORDINATE):
            raise InvalidMap(f'map {axis} extent [{low:g}, {high:g}] m lies beyond the '
                             f'±{MAX_COORDINATE:g} m a map may span')
        if resolution < _MIN_ULPS_PER_CELL * float(np.spacing(max(abs(low), abs(high)))):
            raise InvalidMap(f'map resolution {resolution} m is too fine for coordinates near '
                             f'{max(abs(low), abs(high)):g} m: float64 cannot tell its cells '
                             'apart')


def _cell_index(offset: float, cells: int) -> int:
    """floor(offset) for an offset [cells] into an axis of ``cells`` cells; -1 for anything
    before the axis or not a number, ``cells`` for anything past it (no float overflow)."""
    if not offset >= 0.0:
        return -1
    if offset >= cells:
        return cells
    return math.floor(offset)


@dataclass(frozen=True, eq=False)
class OccupancyGrid(RowMajorCells):
    """A nav_msgs/OccupancyGrid as arrays: ``data`` (height, width) int8, row 0 at the bottom."""

    data: np.ndarray
    resolution: float  # [m/cell]
    origin: tuple[float, float] = (0.0, 0.0)  # [m] lower-left corner of cell (0, 0)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.shape[0] == 0 or data.shape[1] == 0:
            raise InvalidMap(f'map data must be a non-empty 2-D array, got shape {data.shape}')
        if not np.issubdtype(data.dtype, np.integer):
            raise InvalidMap(f'map data must be integers, got {data.dtype}')
        if data.min() < UNKNOWN or data.max() > OCCUPIED:
            raise InvalidMap('map values must be -1 (unknown) or 0..100, '
                             f'got values in [{int(data.min())}, {int(data.max())}]')
        resolution = float(self.resolution)
        if not math.isfinite(resolution) or resolution <= 0.0:
            raise InvalidMap(f'map resolution must be a finite number > 0 m, got {self.resolution}')
        origin = tuple(float(v) for v in self.origin)
        if len(origin) != 2 or not all(math.isfinite(v) for v in origin):
            raise InvalidMap(f'map origin must be two finite numbers [m], got {self.origin}')
        _check_extent(origin, resolution, data.shape[1], data.shape[0])
        data = np.ascontiguousarray(data, dtype=np.int8)
        data.setflags(write=False)
        object.__setattr__(self, 'data', data)
        object.__setattr__(self, 'resolution', resolution)
        object.__setattr__(self, 'origin', origin)

    @classmethod
    def from_row_major(cls, values, width: int, height: int, resolution: float,
                       origin: tuple[float, float] = (0.0, 0.0)) -> OccupancyGrid:
        """Build from the message layout: a flat sequence, ``index = iy * width + ix``."""
        if width <= 0 or height <= 0:
            raise InvalidMap(f'map width and height must be > 0, got {width} x {height}')
        flat = np.asarray(values)
        if flat.ndim != 1 or flat.size != width * height:
            raise InvalidMap(f'map data has {flat.size} values but width x height is '
                             f'{width} x {height} = {width * height}')
        return cls(flat.reshape(height, width), resolution, origin)

    def lethal(self, occupied_threshold: int = 65, allow_unknown: bool = False) -> np.ndarray:
        """Cells a robot may never enter: occupancy >= threshold, and unknown unless allowed."""
        lethal = self.data >= occupied_threshold
        if not allow_unknown:
            lethal |= self.data == UNKNOWN
        return lethal

    def contains_cell(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def world_to_cell(self, x: float, y: float) -> Cell:
        """Cell (ix, iy) holding map-frame point (x, y) [m]; may lie outside the map (a point
        beyond the float range of the map, or not a number, gives a cell outside it)."""
        return (_cell_index((x - self.origin[0]) / self.resolution, self.width),
                _cell_index((y - self.origin[1]) / self.resolution, self.height))

    def cell_to_world(self, cell: Cell) -> tuple[float, float]:
        """Map-frame centre [m] of cell (ix, iy)."""
        return (self.origin[0] + (cell[0] + 0.5) * self.resolution,
                self.origin[1] + (cell[1] + 0.5) * self.resolution)

    def cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Centres [m] of cells (n, 2) as (ix, iy) -> (n, 2) as (x, y)."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        return np.asarray(self.origin) + (cells + 0.5) * self.resolution


# --- inflation: exact, O(cells) whatever the radius -----------------------------------------
#
# A cell is blocked when hypot(g(|dx|), g(|dy|)) < radius_cells - 1e-9 for some lethal cell
# (dx, dy) away, where g(0) = 0 and g(d) = d - 1/2 is the gap [cells] from a cell centre to the
# square of a cell d away along one axis. That distance grows with |dx| and |dy| separately, so
# for one column only its lethal cell nearest in y matters: a first pass finds, per cell, the
# vertical distance v to the nearest lethal cell of its column (two sweeps, up and down); a
# lethal cell at vertical distance v blocks the row interval [ix - w(v), ix + w(v)], w(v) the
# largest dx that still blocks, and a left and a right sweep per row take the union of those
# intervals. Two passes over the map, no loop over the radius: the same result as ORing every
# offset of the disc (the definition, which the tests check by brute force), in O(cells).

_RADIUS_TOLERANCE = 1e-9  # [cells] a centre exactly robot_radius away is free (up to rounding)


@njit(cache=True, nogil=True)
def _axis_gap(d) -> float:
    """[cells] from a cell centre to the square of the cell d cells away along one axis."""
    return d - 0.5 if d >= 1 else 0.0


@njit(cache=True, nogil=True)
def _widest_blocking_offset(vertical_gap: float, limit: float, most: int) -> int:
    """Largest dx in 0..most with hypot(gap(dx), vertical_gap) < limit (-1: none)."""
    if not math.hypot(0.0, vertical_gap) < limit:
        return -1
    room = limit * limit - vertical_gap * vertical_gap
    d = int(min(math.floor(math.sqrt(max(room, 0.0)) + 0.5), float(most)))
    while d > 0 and not math.hypot(_axis_gap(d), vertical_gap) < limit:
        d -= 1
    while d < most and math.hypot(_axis_gap(d + 1), vertical_gap) < limit:
        d += 1
    return d


@njit(cache=True, nogil=True)
def _blocking_widths(widths, limit, width, v, slice_end, work) -> int:
    """w(v) = widths[v] from row distance ``v`` on, until no lethal cell that far can block.
    Returns the next v to do, or -(reach + 1) when done (reach = rows a lethal cell blocks)."""
    while v < widths.size:
        w = _widest_blocking_offset(_axis_gap(v), limit, width)
        if w < 0:
            return -(v + 1)
        widths[v] = w
        v += 1
        if spend(work, 64, slice_end):
            return v
    return -(v + 1)


@njit(cache=True, nogil=True)
def _lethal_rows_upwards(data, threshold, allow_unknown, lethal, below, reach, row,
                         slice_end, work) -> int:
    """Rows from ``row`` up: lethal cells, and ``below`` = rows to the nearest lethal cell at or
    below in the same column (capped at ``reach``). Returns the next row to do."""
    height, width = data.shape
    while row < height:
        for ix in range(width):
            value = data[row, ix]
            is_lethal = value >= threshold or (value == -1 and not allow_unknown)
            lethal[row, ix] = is_lethal
            if is_lethal:
                below[row, ix] = 0
            elif row > 0:
                below[row, ix] = min(below[row - 1, ix] + 1, reach)
            else:
                below[row, ix] = reach
        row += 1
        if spend(work, width, slice_end):
            break
    return row


@njit(cache=True, nogil=True)
def _blocked_rows_downwards(lethal, below, above, widths, blocked, free, row, slice_end,
                            work) -> int:
    """Rows from ``row`` down to 0: the vertical distance to the nearest lethal cell of the
    column (``below`` from the first pass, ``above`` carried from the row above), then the
    union of the row intervals those cells block. Returns the next row to do (-1: done)."""
    height, width = lethal.shape
    reach = widths.size
    while row >= 0:
        for ix in range(width):
            if lethal[row, ix]:
                above[ix] = 0
            elif row < height - 1:
                above[ix] = min(above[ix] + 1, reach)
            else:
                above[ix] = reach
            below[row, ix] = min(below[row, ix], above[ix])  # now the nearest either way
        furthest = -1  # rightmost cell the intervals seen so far reach
        for ix in range(width):
            v = below[row, ix]
            if v < reach:
                furthest = max(furthest, ix + widths[v])
            blocked[row, ix] = lethal[row, ix] or furthest >= ix
        nearest = width  # leftmost cell the intervals to the right reach
        for ix in range(width - 1, -1, -1):
            v = below[row, ix]
            if v < reach:
                nearest = min(nearest, ix - widths[v])
            if nearest <= ix:
                blocked[row, ix] = True
            free[row * width + ix] = 0 if blocked[row, ix] else 1
        row -= 1
        if spend(work, 3 * width, slice_end):
            break
    return row


def lethal_and_blocked(data: np.ndarray, occupied_threshold: int, allow_unknown: bool,
                       radius_cells: float, budget: Budget | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lethal, blocked, free mask) of an occupancy array, blocked = lethal inflated by
    ``radius_cells``; in slices under ``budget`` (PlannerTimedOut when it runs out)."""
    budget = budget or Budget()
    height, width = data.shape
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    widths = np.empty(height, dtype=np.int64)
    v = 0
    while v >= 0:
        v = _blocking_widths(widths, radius_cells - _RADIUS_TOLERANCE, width, v,
                             budget.slice_end(), work)
        budget.check('inflating the map by robot_radius')
    widths = widths[:-v - 1]
    lethal = np.empty((height, width), dtype=np.bool_)
    blocked = np.empty((height, width), dtype=np.bool_)
    free = np.empty(height * width, dtype=np.uint8)
    below = np.empty((height, width), dtype=np.int32)
    above = np.empty(width, dtype=np.int32)
    row = 0
    while row < height:
        row = _lethal_rows_upwards(data, occupied_threshold, allow_unknown, lethal, below,
                                   widths.size, row, budget.slice_end(), work)
        budget.check('inflating the map by robot_radius')
    row = height - 1
    while row >= 0:
        row = _blocked_rows_downwards(lethal, below, above, widths, blocked, free, row,
                                      budget.slice_end(), work)
        budget.check('inflating the map by robot_radius')
    return lethal, blocked, free


def inflate(lethal: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre is closer than ``radius_cells`` to the square of a lethal cell."""
    data = np.where(np.asarray(lethal, dtype=bool), OCCUPIED, FREE).astype(np.int8)
    return lethal_and_blocked(data, OCCUPIED, True, radius_cells)[1]


# --- connected regions: runs of free cells joined by union-find, O(cells) ------------------

@njit(cache=True, nogil=True)
def _root(parent, label) -> int:
    root = label
    while parent[root] != root:
        root = parent[root]
    while parent[label] != root:  # path compression
        parent[label], label = root, parent[label]
    return root


@njit(cache=True, nogil=True)
def _label_runs(blocked, labels, parent, count, row, slice_end, work):
    """Provisional labels for rows from ``row``: one per run of free cells, joined with every
    run it touches in the row below (4-connectivity). Returns (next row, count, parent)."""
    height, width = blocked.shape
    while row < height:
        ix = 0
        while ix < width:
            if blocked[row, ix]:
                labels[row, ix] = -1
                ix += 1
                continue
            if count == parent.size:
                grown = np.empty(2 * parent.size, dtype=parent.dtype)
                grown[:count] = parent[:count]
                parent = grown
            label = count
            parent[label] = label
            count += 1
            joined = -1
            while ix < width and not blocked[row, ix]:
                labels[row, ix] = label
                touching = labels[row - 1, ix] if row > 0 else -1
                if touching >= 0 and touching != joined:
                    a, b = _root(parent, label), _root(parent, touching)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
                    joined = touching
                ix += 1
        row += 1
        if spend(work, width, slice_end):
            break
    return row, count, parent


@njit(cache=True, nogil=True)
def _final_labels(labels, parent, compact, next_label, row, slice_end, work):
    """Rows from ``row``: each free cell's region label, numbered in the order regions first
    appear in row-major order. Returns (next row, next unused label)."""
    height, width = labels.shape
    while row < height:
        for ix in range(width):
            label = labels[row, ix]
            if label < 0:
                continue
            root = _root(parent, label)
            if compact[root] < 0:
                compact[root] = next_label
                next_label += 1
            labels[row, ix] = compact[root]
        row += 1
        if spend(work, width, slice_end):
            break
    return row, next_label


def label_regions(blocked: np.ndarray, budget: Budget | None = None) -> np.ndarray:
    """(height, width) int32: the 4-connected region of every free cell (0, 1, ... in the order
    regions first appear row by row), -1 for blocked cells; in slices under ``budget``."""
    budget = budget or Budget()
    height, width = blocked.shape
    labels = np.empty((height, width), dtype=np.int32)
    parent = np.empty(max(16, height), dtype=np.int32)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    row, count = 0, 0
    while row < height:
        row, count, parent = _label_runs(blocked, labels, parent, count, row,
                                         budget.slice_end(), work)
        budget.check('labelling the connected regions of the map')
    compact = np.full(max(count, 1), -1, dtype=np.int32)
    row, next_label = 0, 0
    while row < height:
        row, next_label = _final_labels(labels, parent, compact, next_label, row,
                                        budget.slice_end(), work)
        budget.check('labelling the connected regions of the map')
    return labels


@dataclass(frozen=True, eq=False)
class PlanningGrid:
    """The grid the planners search: a map, its lethal cells, and those inflated by the robot.

    Building one inflates the map (O(cells) whatever ``robot_radius``), in slices under
    ``budget`` when one is given (PlannerTimedOut when it runs out). What else depends only on
    the map (the connected regions, the cluster graph of :mod:`wmr_planner.abstraction`) is
    built once, by :meth:`prepare` or on first use, and kept with the grid (:meth:`derived`).

    Attributes:
        occupancy: the un-inflated map.
        robot_radius: [m] clearance every planned cell centre keeps from lethal cells.
        occupied_threshold: map values >= this are lethal (Nav2's default 65).
        allow_unknown: if false, unknown (-1) cells are lethal.
        lethal: (height, width) bool, the map's obstacles.
        blocked: (height, width) bool, ``lethal`` inflated by ``robot_radius``.
        free_mask: (height * width,) uint8, 1 where a cell is free (not blocked), row-major
            (flat index ``iy * width + ix``), the form the planners' kernels search.
    """

    occupancy: OccupancyGrid
    robot_radius: float = 0.0  # [m]
    occupied_threshold: int = 65
    allow_unknown: bool = False
    budget: InitVar[Budget | None] = None
    lethal: np.ndarray = field(init=False, repr=False)
    blocked: np.ndarray = field(init=False, repr=False)
    free_mask: np.ndarray = field(init=False, repr=False)

    def __post_init__(self, budget: Budget | None) -> None:
        if not math.isfinite(self.robot_radius) or self.robot_radius < 0.0:
            raise InvalidMap('robot_radius must be a finite number >= 0 m, '
                             f'got {self.robot_radius}')
        if not 1 <= self.occupied_threshold <= 100:
            raise InvalidMap(f'occupied_threshold must be in 1..100, got {self.occupied_threshold}')
        lethal, blocked, free = lethal_and_blocked(
            self.occupancy.data, self.occupied_threshold, self.allow_unknown,
            self.robot_radius / self.occupancy.resolution, budget)
        for array in (lethal, blocked, free):
            array.setflags(write=False)
        object.__setattr__(self, 'lethal', lethal)
        object.__setattr__(self, 'blocked', blocked)
        object.__setattr__(self, 'free_mask', free)
        object.__setattr__(self, '_derived', {})
        object.__setattr__(self, '_derived_lock', threading.Lock())
        object.__setattr__(self, '_building', {})

    @classmethod
    def from_lethal(cls, lethal: np.ndarray, resolution: float = 1.0,
                    origin: tuple[float, float] = (0.0, 0.0),
                    robot_radius: float = 0.0) -> PlanningGrid:
        """A grid from a boolean obstacle array ``lethal[iy, ix]`` (tests, benchmarks)."""
        data = np.where(np.asarray(lethal, dtype=bool), OCCUPIED, FREE).astype(np.int8)
        return cls(OccupancyGrid(data, resolution, origin), robot_radius)

    @property
    def width(self) -> int:
        return self.occupancy.width

    @property
    def height(self) -> int:
        return self.occupancy.height

    @property
    def resolution(self) -> float:
        return self.occupancy.resolution

    @property
    def cells(self) -> int:
        return self.width * self.height

    def contains_cell(self, cell: Cell) -> bool:
        return self.occupancy.contains_cell(cell)

    def is_free(self, cell: Cell) -> bool:
        """Inside the map and not blocked."""
        return self.contains_cell(cell) and not self.blocked[cell[1], cell[0]]

    def world_to_cell(self, x: float, y: float) -> Cell:
        return self.occupancy.world_to_cell(x, y)

    def cell_to_world(self, cell: Cell) -> tuple[float, float]:
        return self.occupancy.cell_to_world(cell)

    def flat_to_cells(self, indices: np.ndarray) -> np.ndarray:
        """(n, 2) cells (ix, iy) of row-major flat indices ``iy * width + ix``."""
        return np.stack([indices % self.width, indices // self.width], axis=1)

    def derived(self, key, build: Callable[[], Any], budget: Budget | None = None):
        """What ``build()`` returns, built once per grid and ``key`` and then kept.

        Concurrent callers of one key wait for the first one's build (polling ``budget``,
        PlannerTimedOut when it runs out); a build that raises is not kept."""
        budget = budget or Budget()
        while True:
            with self._derived_lock:
                if key in self._derived:
                    return self._derived[key]
                pending = self._building.get(key)
                if pending is None:
                    pending = self._building[key] = threading.Event()
                    mine = True
                else:
                    mine = False
            if mine:
                try:
                    value = build()
                    with self._derived_lock:
                        self._derived[key] = value
                    return value
                finally:
                    with self._derived_lock:
                        del self._building[key]
                    pending.set()
            while not pending.wait(SLICE):
                budget.check('waiting for another request to prepare the map')

    def prepare(self, budget: Budget | None = None) -> None:
        """Build the connected regions now (in slices under ``budget``) if not yet built."""
        self.derived('components', lambda: _read_only(label_regions(self.blocked, budget)),
                     budget)

    @property
    def components(self) -> np.ndarray:
        """(height, width) int32 label of each free cell's connected region, -1 if blocked."""
        return self.derived('components', lambda: _read_only(label_regions(self.blocked)))

    def connected(self, a: Cell, b: Cell) -> bool:
        """Whether an 8-connected path without corner cutting joins free cells a and b."""
        label = self.components[a[1], a[0]]
        return bool(label >= 0 and label == self.components[b[1], b[0]])


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
