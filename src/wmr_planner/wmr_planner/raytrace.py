"""Exact traversal of a ray through an occupancy grid (Amanatides & Woo 1987), in numba.

One kernel, :func:`cast_ray`, serves both sides of the dynamic environment: the simulated LiDAR
(``wmr_sim.lidar``, first blocked cell along each beam) and the costmap obstacle layer
(``wmr_planner.obstacle_layer``, every cell a beam passes through is cleared). It lives here,
beside the grid it walks, because both of its users can import it without a cycle: the world
node loads its static map through ``wmr_planner.maps`` anyway, so ``wmr_sim`` already sits above
``wmr_planner``.

Geometry (the layout of ``wmr_planner.grid``): ``blocked[iy, ix]``, row 0 at the bottom; cell
(ix, iy) is the closed square ``origin + [ix, ix + 1] x [iy, iy + 1] * resolution``. The ray
starts at (x0, y0) [m] with unit direction (cos_a, sin_a) and is followed for ``max_range``
[m]. Outside the grid there is nothing (a ray may start outside and enter it). The walk visits
cells in the order the ray enters them, each at the distance where it enters (0 for the cell
holding the start). Where the ray crosses a cell corner (the x and y crossings within
``CORNER_TOLERANCE`` of each other), it goes straight into the diagonal cell; the two cells
beside the corner are touched only at that point, so they count for a hit (closed squares) but
are not visited. Likewise a ray running exactly along a grid line (axis-parallel, starting on
the line, both within ``CORNER_TOLERANCE``; a direction within ``AXIS_SNAP`` of an axis is
taken as the axis) touches the cells on both sides for a hit and visits those on one side.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ['AXIS_SNAP', 'CORNER_TOLERANCE', 'cast_ray', 'max_cells_on_ray', 'NO_CELLS']

# [m] x and y crossings closer than this are one crossing through the corner: a ray passing
# within a nanometre of a cell corner is taken as passing through it.
CORNER_TOLERANCE = 1e-9

# direction components smaller than this are 0: cos(pi / 2) is 6e-17, not 0
AXIS_SNAP = 1e-12

# pass as ``visited`` from Python when the cells are not wanted (inside numba code, pass a
# local ``np.empty(0, np.int64)``: a global array is read-only there)
NO_CELLS = np.zeros(0, dtype=np.int64)


def max_cells_on_ray(max_range: float, resolution: float) -> int:
    """Capacity of a ``visited`` buffer for rays of ``max_range`` [m]: a ray of length L cells
    crosses at most |cos| L + |sin| L + 2 <= sqrt(2) L + 2 cell edges."""
    return int(math.ceil(math.sqrt(2.0) * max_range / resolution)) + 4


@njit(cache=True, nogil=True)
def _slab(start: float, direction: float, size: float) -> tuple[float, float]:
    """The ray parameters [cells] between which ``start + t * direction`` lies in [0, size]."""
    if direction > 0.0:
        return -start / direction, (size - start) / direction
    if direction < 0.0:
        return (size - start) / direction, -start / direction
    if 0.0 <= start <= size:
        return -np.inf, np.inf
    return np.inf, -np.inf


@njit(cache=True, nogil=True)
def cast_ray(blocked: np.ndarray, origin_x: float, origin_y: float, resolution: float,
             x0: float, y0: float, cos_a: float, sin_a: float, max_range: float,
             stop_at_blocked: bool, visited: np.ndarray) -> tuple[int, float, int]:
    """Walk the cells of one ray.

    Args:
        blocked: (height, width) bool; the cells a hit stops at (when ``stop_at_blocked``).
        origin_x, origin_y: [m] lower-left corner of cell (0, 0); resolution: [m/cell].
        x0, y0: [m] start of the ray; cos_a, sin_a: its unit direction.
        max_range: [m] how far to follow it.
        stop_at_blocked: stop at the first blocked cell the ray touches and report its
            distance; if false, walk through everything (clearing).
        visited: int64 buffer for the flat indices ``iy * width + ix`` of the cells visited,
            in order (:func:`max_cells_on_ray` long; ``NO_CELLS`` to record none).

    Returns:
        (count, hit, last): ``visited[:count]`` holds the cells; ``hit`` [m] is the distance
        at which the ray first touches a blocked cell (``inf``: none within ``max_range``, or
        ``stop_at_blocked`` false); ``last`` is the flat index of the last cell entered (the
        blocked one on a hit; the cell beyond an edge the ray ends exactly on), -1 if the
        ray never meets the grid.
    """
    height, width = blocked.shape
    # a direction within 1e-12 of an axis is that axis (it strays < 1e-12 * range from it)
    if abs(cos_a) < AXIS_SNAP:
        cos_a, sin_a = 0.0, 1.0 if sin_a > 0.0 else -1.0
    elif abs(sin_a) < AXIS_SNAP:
        cos_a, sin_a = 1.0 if cos_a > 0.0 else -1.0, 0.0
    gx = (x0 - origin_x) / resolution  # start in cell units
    gy = (y0 - origin_y) / resolution
    t_limit = max_range / resolution
    tx0, tx1 = _slab(gx, cos_a, float(width))
    ty0, ty1 = _slab(gy, sin_a, float(height))
    t_enter = max(tx0, ty0, 0.0)
    t_exit = min(tx1, ty1, t_limit)
    if not t_enter <= t_exit:
        return 0, np.inf, -1
    px, py = gx + t_enter * cos_a, gy + t_enter * sin_a
    ix = min(max(int(math.floor(px)), 0), width - 1)
    iy = min(max(int(math.floor(py)), 0), height - 1)
    step_x = 1 if cos_a > 0.0 else (-1 if cos_a < 0.0 else 0)
    step_y = 1 if sin_a > 0.0 else (-1 if sin_a < 0.0 else 0)
    # the next cell edge in each axis, as an integer grid line; crossings are computed from it
    # each time (no accumulated increments), so long rays stay exact to rounding
    edge_x = ix + 1 if step_x > 0 else ix
    edge_y = iy + 1 if step_y > 0 else iy
    tie = CORNER_TOLERANCE / resolution
    # a ray exactly along a grid line touches the cells on both sides of it
    along_row = -1
    if step_y == 0 and abs(gy - round(gy)) <= tie:
        along_row = int(round(gy))  # on the line y = along_row: rows along_row - 1, along_row
    along_column = -1
    if step_x == 0 and abs(gx - round(gx)) <= tie:
        along_column = int(round(gx))
    capacity = visited.shape[0]
    count = 0
    t = t_enter
    while True:
        index = iy * width + ix
        if count < capacity:
            visited[count] = index
            count += 1
        if stop_at_blocked:
            if blocked[iy, ix]:
                return count, t * resolution, index
            for row in (along_row - 1, along_row):
                if along_row >= 0 and 0 <= row < height and blocked[row, ix]:
                    return count, t * resolution, row * width + ix
            for column in (along_column - 1, along_column):
                if along_column >= 0 and 0 <= column < width and blocked[iy, column]:
                    return count, t * resolution, iy * width + column
        t_x = (edge_x - gx) / cos_a if step_x != 0 else np.inf
        t_y = (edge_y - gy) / sin_a if step_y != 0 else np.inf
        t_next = min(t_x, t_y)
        if t_next > t_exit:
            return count, np.inf, index
        if abs(t_x - t_y) <= tie:
            # through the corner: the side cells are touched at that point only
            if stop_at_blocked:
                side_x, side_y = ix + step_x, iy + step_y
                if 0 <= side_x < width and blocked[iy, side_x]:
                    return count, t_next * resolution, iy * width + side_x
                if 0 <= side_y < height and blocked[side_y, ix]:
                    return count, t_next * resolution, side_y * width + ix
            ix += step_x
            iy += step_y
            edge_x += step_x
            edge_y += step_y
        elif t_x < t_y:
            ix += step_x
            edge_x += step_x
        else:
            iy += step_y
            edge_y += step_y
        t = t_next
        if ix < 0 or ix >= width or iy < 0 or iy >= height:
            return count, np.inf, index
