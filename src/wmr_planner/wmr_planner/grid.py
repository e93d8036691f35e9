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
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from wmr_planner.errors import InvalidMap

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


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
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

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    def lethal(self, occupied_threshold: int = 65, allow_unknown: bool = False) -> np.ndarray:
        """Cells a robot may never enter: occupancy >= threshold, and unknown unless allowed."""
        lethal = self.data >= occupied_threshold
        if not allow_unknown:
            lethal |= self.data == UNKNOWN
        return lethal

    def contains_cell(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def world_to_cell(self, x: float, y: float) -> Cell:
        """Cell (ix, iy) holding map-frame point (x, y) [m]; may lie outside the map."""
        return (math.floor((x - self.origin[0]) / self.resolution),
                math.floor((y - self.origin[1]) / self.resolution))

    def cell_to_world(self, cell: Cell) -> tuple[float, float]:
        """Map-frame centre [m] of cell (ix, iy)."""
        return (self.origin[0] + (cell[0] + 0.5) * self.resolution,
                self.origin[1] + (cell[1] + 0.5) * self.resolution)

    def cells_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Centres [m] of cells (n, 2) as (ix, iy) -> (n, 2) as (x, y)."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        return np.asarray(self.origin) + (cells + 0.5) * self.resolution


def inflate(lethal: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre is closer than ``radius_cells`` to the square of a lethal cell.

    The distance from a cell centre to the square of the cell ``(dx, dy)`` away is
    ``hypot(max(|dx| - 0.5, 0), max(|dy| - 0.5, 0))`` [cells]; every offset below the radius is
    ORed in, so the result is exact, not a disc approximation.
    """
    blocked = lethal.copy()
    if radius_cells <= 0.5 + 1e-9 or not lethal.any():
        return blocked  # the nearest square of another cell is 0.5 cells from any centre
    height, width = lethal.shape
    reach = int(math.ceil(radius_cells + 0.5))
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            gap = math.hypot(max(abs(dx) - 0.5, 0.0), max(abs(dy) - 0.5, 0.0))
            if (dx == 0 and dy == 0) or gap >= radius_cells - 1e-9:
                continue  # a centre exactly robot_radius away is free (up to rounding)
            # blocked[y, x] |= lethal[y + dy, x + dx] wherever both are inside the map
            ys = slice(max(0, -dy), min(height, height - dy))
            yl = slice(max(0, dy), min(height, height + dy))
            xs = slice(max(0, -dx), min(width, width - dx))
            xl = slice(max(0, dx), min(width, width + dx))
            blocked[ys, xs] |= lethal[yl, xl]
    return blocked


@njit(cache=True, nogil=True)
def _label_components(blocked: np.ndarray) -> np.ndarray:
    """4-connected component labels of the free cells (blocked cells get -1)."""
    height, width = blocked.shape
    labels = np.full((height, width), -1, dtype=np.int32)
    queue = np.empty(height * width, dtype=np.int64)
    label = 0
    for iy0 in range(height):
        for ix0 in range(width):
            if blocked[iy0, ix0] or labels[iy0, ix0] >= 0:
                continue
            labels[iy0, ix0] = label
            head, tail = 0, 1
            queue[0] = iy0 * width + ix0
            while head < tail:
                index = queue[head]
                head += 1
                iy, ix = index // width, index % width
                for k in range(4):
                    nx = ix + (1 if k == 0 else -1 if k == 1 else 0)
                    ny = iy + (1 if k == 2 else -1 if k == 3 else 0)
                    if 0 <= nx < width and 0 <= ny < height and not blocked[ny, nx] \
                            and labels[ny, nx] < 0:
                        labels[ny, nx] = label
                        queue[tail] = ny * width + nx
                        tail += 1
            label += 1
    return labels


@dataclass(frozen=True, eq=False)
class PlanningGrid:
    """The grid the planners search: a map, its lethal cells, and those inflated by the robot.

    Attributes:
        occupancy: the un-inflated map.
        robot_radius: [m] clearance every planned cell centre keeps from lethal cells.
        occupied_threshold: map values >= this are lethal (Nav2's default 65).
        allow_unknown: if false, unknown (-1) cells are lethal.
        lethal: (height, width) bool, the map's obstacles.
        blocked: (height, width) bool, ``lethal`` inflated by ``robot_radius``.
    """

    occupancy: OccupancyGrid
    robot_radius: float = 0.0  # [m]
    occupied_threshold: int = 65
    allow_unknown: bool = False
    lethal: np.ndarray = field(init=False, repr=False)
    blocked: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not math.isfinite(self.robot_radius) or self.robot_radius < 0.0:
            raise InvalidMap('robot_radius must be a finite number >= 0 m, '
                             f'got {self.robot_radius}')
        if not 1 <= self.occupied_threshold <= 100:
            raise InvalidMap(f'occupied_threshold must be in 1..100, got {self.occupied_threshold}')
        lethal = self.occupancy.lethal(self.occupied_threshold, self.allow_unknown)
        blocked = inflate(lethal, self.robot_radius / self.occupancy.resolution)
        for array in (lethal, blocked):
            array.setflags(write=False)
        object.__setattr__(self, 'lethal', lethal)
        object.__setattr__(self, 'blocked', blocked)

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

    def contains_cell(self, cell: Cell) -> bool:
        return self.occupancy.contains_cell(cell)

    def is_free(self, cell: Cell) -> bool:
        """Inside the map and not blocked."""
        return self.contains_cell(cell) and not self.blocked[cell[1], cell[0]]

    def world_to_cell(self, x: float, y: float) -> Cell:
        return self.occupancy.world_to_cell(x, y)

    def cell_to_world(self, cell: Cell) -> tuple[float, float]:
        return self.occupancy.cell_to_world(cell)

    @cached_property
    def free_mask(self) -> np.ndarray:
        """(height * width,) uint8, read-only: 1 where a cell is free (not blocked), row-major
        (flat index ``iy * width + ix``), the form the planners' kernels search."""
        free = np.ascontiguousarray((~self.blocked).ravel(), dtype=np.uint8)
        free.setflags(write=False)
        return free

    def flat_to_cells(self, indices: np.ndarray) -> np.ndarray:
        """(n, 2) cells (ix, iy) of row-major flat indices ``iy * width + ix``."""
        return np.stack([indices % self.width, indices // self.width], axis=1)

    @cached_property
    def components(self) -> np.ndarray:
        """(height, width) int32 label of each free cell's connected region, -1 if blocked."""
        labels = _label_components(np.ascontiguousarray(self.blocked))
        labels.setflags(write=False)
        return labels

    def connected(self, a: Cell, b: Cell) -> bool:
        """Whether an 8-connected path without corner cutting joins free cells a and b."""
        label = self.components[a[1], a[0]]
        return bool(label >= 0 and label == self.components[b[1], b[0]])
