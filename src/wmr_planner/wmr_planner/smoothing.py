"""Post-processing of a grid path into the waypoints the robot drives.

* :func:`shortcut_path` (line-of-sight shortcutting): from each kept point, jump to a far
  later point in line of sight, found by galloping along the path (1, 2, 4, ... points ahead,
  then bisection): O(log n) sight tests per kept point instead of O(n). A segment is in line of
  sight when it touches no blocked (inflated) cell, not even at a corner, and keeps at least
  ``robot_radius`` from the square of every lethal (un-inflated) cell, the clearance the
  mission report measures.
* :func:`tighten` (any-angle): pulls the polyline taut. For each interior vertex v between
  neighbours a and b, the shortest way from a to b that keeps every obstacle inside the
  triangle a-v-b on the same side (so in the same homotopy) runs along the convex hull of the
  obstacle corners inside that triangle; with ``robot_radius`` > 0 a lethal cell's corners are
  taken ``robot_radius`` out (its square grown by the radius on every side), blocked cells'
  squares as they are. The chain replaces v when it is shorter and every segment is in line of
  sight; passes repeat until nothing shortens (the string-pulling of any-angle planners, with
  Theta*'s line-of-sight test, applied to the planner's route).
* :func:`reduce_to_turning_points`: drop points where the path goes straight on.

All work on map-frame points [m], shape (n, 2), and stop at a deadline keeping what they have
(every intermediate polyline is in line of sight segment by segment).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wmr_planner.grid import PlanningGrid
from wmr_planner.result import CLOCK_EVERY, Budget, spend

__all__ = [
    'line_of_sight',
    'polyline_length',
    'reduce_to_turning_points',
    'segment_box_distance',
    'shortcut_path',
    'smooth',
    'tighten',
]

_EPS = 1e-9


@njit(cache=True, nogil=True)
def _point_segment_distance(px, py, ax, ay, bx, by) -> float:
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / length2, 0.0), 1.0)
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


@njit(cache=True, nogil=True)
def _point_box_distance(px, py, x0, y0, x1, y1) -> float:
    return math.hypot(max(x0 - px, 0.0, px - x1), max(y0 - py, 0.0, py - y1))


@njit(cache=True, nogil=True)
def _segment_hits_box(ax, ay, bx, by, x0, y0, x1, y1) -> bool:
    """Liang-Barsky clipping: does the closed segment meet the closed box?"""
    t0, t1 = 0.0, 1.0
    dx, dy = bx - ax, by - ay
    for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                t0 = max(t0, r)
            else:
                t1 = min(t1, r)
            if t0 > t1:
                return False
    return True


@njit(cache=True, nogil=True)
def segment_box_distance(ax, ay, bx, by, x0, y0, x1, y1) -> float:
    """[m] distance between segment a-b and the box [x0, x1] x [y0, y1] (0 if they meet)."""
    if _segment_hits_box(ax, ay, bx, by, x0, y0, x1, y1):
        return 0.0
    return min(_point_box_distance(ax, ay, x0, y0, x1, y1),
               _point_box_distance(bx, by, x0, y0, x1, y1),
               _point_segment_distance(x0, y0, ax, ay, bx, by),
               _point_segment_distance(x1, y0, ax, ay, bx, by),
               _point_segment_distance(x0, y1, ax, ay, bx, by),
               _point_segment_distance(x1, y1, ax, ay, bx, by))


@njit(cache=True, nogil=True)
def _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by) -> bool:
    """No blocked cell touched and every lethal square at least ``radius`` away."""
    height, width = blocked.shape
    margin = radius + _EPS
    row_lo = max(int(math.floor((min(ay, by) - margin - oy) / resolution)), 0)
    row_hi = min(int(math.floor((max(ay, by) + margin - oy) / resolution)), height - 1)
    for iy in range(row_lo, row_hi + 1):
        y0 = oy + iy * resolution
        y1 = y0 + resolution
        # the part of the segment within ``margin`` of this row, as a parameter interval
        if abs(by - ay) < 1e-15:
            if ay < y0 - margin or ay > y1 + margin:
                continue
            t_lo, t_hi = 0.0, 1.0
        else:
            ta, tb = (y0 - margin - ay) / (by - ay), (y1 + margin - ay) / (by - ay)
            t_lo, t_hi = max(min(ta, tb), 0.0), min(max(ta, tb), 1.0)
            if t_lo > t_hi:
                continue
        xa, xb = ax + t_lo * (bx - ax), ax + t_hi * (bx - ax)
        col_lo = max(int(math.floor((min(xa, xb) - margin - ox) / resolution)), 0)
        col_hi = min(int(math.floor((max(xa, xb) + margin - ox) / resolution)), width - 1)
        for ix in range(col_lo, col_hi + 1):
            if not blocked[iy, ix]:
                continue
            x0 = ox + ix * resolution
            distance = segment_box_distance(ax, ay, bx, by, x0, y0, x0 + resolution, y1)
            if distance <= _EPS:
                return False  # touches a blocked cell
            if lethal[iy, ix] and distance < radius - _EPS:
                return False  # closer than robot_radius to an obstacle
    return True


@njit(cache=True, nogil=True)
def _shortcut(blocked, lethal, ox, oy, resolution, radius, points, keep, deadline, work) -> int:
    """Indices of kept points into keep: from each, a far point in line of sight (galloping,
    then bisection between the last point in sight and the first not). At the deadline the
    rest of the points are kept as they are."""
    n = points.shape[0]
    count = 0
    i = 0
    keep[count] = 0
    count += 1
    while i < n - 1:
        if spend(work, 64, deadline):
            for k in range(i + 1, n):
                keep[count] = k
                count += 1
            return count
        seen = i + 1  # the next grid point is the grid path's own step
        step = 2
        blind = n  # first point found not in sight (n: none found)
        while True:
            probe = min(i + step, n - 1)
            if probe <= seen:
                break
            if _segment_clear(blocked, lethal, ox, oy, resolution, radius, points[i, 0],
                              points[i, 1], points[probe, 0], points[probe, 1]):
                seen = probe
                if probe == n - 1:
                    break
                step *= 2
            else:
                blind = probe
                break
        while blind - seen > 1:
            middle = (seen + blind) // 2
            if _segment_clear(blocked, lethal, ox, oy, resolution, radius, points[i, 0],
                              points[i, 1], points[middle, 0], points[middle, 1]):
                seen = middle
            else:
                blind = middle
        keep[count] = seen
        count += 1
        i = seen
    return count


# --- tightening -------------------------------------------------------------------------------

_CORNER_OFFSET = 1e-6  # [cells] chain corners sit this far off an obstacle's corner


@njit(cache=True, nogil=True)
def _inside_triangle(px, py, ax, ay, bx, by, cx, cy) -> bool:
    """Strictly inside the triangle a-b-c (either orientation)."""
    d1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    d2 = (cx - bx) * (py - by) - (cy - by) * (px - bx)
    d3 = (ax - cx) * (py - cy) - (ay - cy) * (px - cx)
    return (d1 > 0.0 and d2 > 0.0 and d3 > 0.0) or (d1 < 0.0 and d2 < 0.0 and d3 < 0.0)


@njit(cache=True, nogil=True)
def _add_box_corners(x0, y0, x1, y1, ax, ay, vx, vy, bx, by, ex, ey, nx, ny, length, s, t,
                     count) -> int:
    """Append the corners of box [x0, x1] x [y0, y1] (pushed outwards) that lie inside the
    triangle a-v-b, as (s, t): along a->b and towards v. Returns the new count."""
    offset = _CORNER_OFFSET * (x1 - x0)
    for k in range(4):
        px = x1 + offset if k & 1 else x0 - offset
        py = y1 + offset if k & 2 else y0 - offset
        if not _inside_triangle(px, py, ax, ay, vx, vy, bx, by):
            continue
        along = (px - ax) * ex + (py - ay) * ey
        if 0.0 < along < length and count < s.size:
            s[count] = along
            t[count] = (px - ax) * nx + (py - ay) * ny
            count += 1
    return count


@njit(cache=True, nogil=True)
def _taut_chain(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx, by, s, t,
                order, chain) -> int:
    """The convex chain from a to b around the obstacle corners inside the triangle a-v-b
    (see the module docstring); its vertices, a and b excluded, go to ``chain`` (k, 2).
    Returns k (0: none inside, or no room for them)."""
    height, width = blocked.shape
    dx, dy = bx - ax, by - ay
    length = math.hypot(dx, dy)
    if length <= 0.0:
        return 0
    ex, ey = dx / length, dy / length
    nx, ny = -ey, ex
    if (vx - ax) * nx + (vy - ay) * ny < 0.0:
        nx, ny = ey, -ex
    if (vx - ax) * nx + (vy - ay) * ny <= 0.0:
        return 0  # a, v, b in a line
    grow = int(math.ceil(radius / resolution)) + 1
    row_lo = max(int(math.floor((min(ay, vy, by) - oy) / resolution)) - grow, 0)
    row_hi = min(int(math.floor((max(ay, vy, by) - oy) / resolution)) + grow, height - 1)
    col_lo = max(int(math.floor((min(ax, vx, bx) - ox) / resolution)) - grow, 0)
    col_hi = min(int(math.floor((max(ax, vx, bx) - ox) / resolution)) + grow, width - 1)
    count = 0
    for iy in range(row_lo, row_hi + 1):
        # the extreme blocked and lethal cells of the row stand for the row's obstacles: a
        # hull through them contains every box between them
        first_blocked, last_blocked, first_lethal, last_lethal = -1, -1, -1, -1
        for ix in range(col_lo, col_hi + 1):
            if blocked[iy, ix]:
                if first_blocked < 0:
                    first_blocked = ix
                last_blocked = ix
                if lethal[iy, ix] and radius > 0.0:
                    if first_lethal < 0:
                        first_lethal = ix
                    last_lethal = ix
        y0 = oy + iy * resolution
        for ix in (first_blocked, last_blocked):
            if ix >= 0:
                x0 = ox + ix * resolution
                count = _add_box_corners(x0, y0, x0 + resolution, y0 + resolution, ax, ay, vx,
                                         vy, bx, by, ex, ey, nx, ny, length, s, t, count)
        for ix in (first_lethal, last_lethal):
            if ix >= 0:
                x0 = ox + ix * resolution
                count = _add_box_corners(x0 - radius, y0 - radius, x0 + resolution + radius,
                                         y0 + resolution + radius, ax, ay, vx, vy, bx, by, ex,
                                         ey, nx, ny, length, s, t, count)
    if count == 0 or count >= s.size:
        return 0
    # upper hull (towards v) of a = (0, 0), the points and b = (length, 0), by s
    order[:count] = np.argsort(s[:count])
    hull_s = np.empty(count + 2)
    hull_t = np.empty(count + 2)
    hull_s[0], hull_t[0] = 0.0, 0.0
    size = 1
    for k in range(count + 1):
        ps, pt = (s[order[k]], t[order[k]]) if k < count else (length, 0.0)
        while size >= 2 and (hull_s[size - 1] - hull_s[size - 2]) * (pt - hull_t[size - 2]) - \
                (hull_t[size - 1] - hull_t[size - 2]) * (ps - hull_s[size - 2]) >= 0.0:
            size -= 1
        hull_s[size], hull_t[size] = ps, pt
        size += 1
    k = 0
    for j in range(1, size - 1):
        chain[k, 0] = ax + hull_s[j] * ex + hull_t[j] * nx
        chain[k, 1] = ay + hull_s[j] * ey + hull_t[j] * ny
        k += 1
    return k


@njit(cache=True, nogil=True)
def _tighten(blocked, lethal, ox, oy, resolution, radius, points, n, passes, deadline, work):
    """Pull the polyline points[:n] taut in place (``points`` has room to grow). Returns the
    new point count."""
    capacity = points.shape[0]
    s, t = np.empty(4096), np.empty(4096)
    order = np.empty(4096, dtype=np.int64)
    chain = np.empty((4096, 2))
    for _pass in range(passes):
        changed = False
        i = 1
        while i < n - 1:
            if spend(work, 256, deadline):
                return n
            ax, ay = points[i - 1, 0], points[i - 1, 1]
            vx, vy = points[i, 0], points[i, 1]
            bx, by = points[i + 1, 0], points[i + 1, 1]
            if _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by):
                points[i:n - 1] = points[i + 1:n].copy()  # v is not needed
                n -= 1
                changed = True
                continue
            k = _taut_chain(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx,
                            by, s, t, order, chain)
            work[0] += 4 * k + 64
            if k == 0 or n + k - 1 > capacity:
                i += 1
                continue
            old = math.hypot(vx - ax, vy - ay) + math.hypot(bx - vx, by - vy)
            new = math.hypot(chain[0, 0] - ax, chain[0, 1] - ay) + \
                math.hypot(bx - chain[k - 1, 0], by - chain[k - 1, 1])
            for j in range(1, k):
                new += math.hypot(chain[j, 0] - chain[j - 1, 0], chain[j, 1] - chain[j - 1, 1])
            if new >= old - 1e-9 * (1.0 + old):
                i += 1
                continue
            clear = _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay,
                                   chain[0, 0], chain[0, 1]) and \
                _segment_clear(blocked, lethal, ox, oy, resolution, radius, chain[k - 1, 0],
                               chain[k - 1, 1], bx, by)
            for j in range(1, k):
                if not clear:
                    break
                clear = _segment_clear(blocked, lethal, ox, oy, resolution, radius,
                                       chain[j - 1, 0], chain[j - 1, 1], chain[j, 0],
                                       chain[j, 1])
            if not clear:
                i += 1
                continue
            points[i + k:n + k - 1] = points[i + 1:n].copy()
            points[i:i + k] = chain[:k]
            n += k - 1
            i += k
            changed = True
        if not changed:
            break
    return n


def line_of_sight(grid: PlanningGrid, a, b) -> bool:
    """Whether the segment a -> b [m] is drivable (see the module docstring)."""
    ox, oy = grid.occupancy.origin
    return bool(_segment_clear(np.ascontiguousarray(grid.blocked),
                               np.ascontiguousarray(grid.lethal),
                               ox, oy, grid.resolution, grid.robot_radius,
                               float(a[0]), float(a[1]), float(b[0]), float(b[1])))


def shortcut_path(grid: PlanningGrid, points: np.ndarray,
                  budget: Budget | None = None) -> np.ndarray:
    """Keep the start, then repeatedly a far later point in line of sight (galloping)."""
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    keep = np.empty(len(points), dtype=np.int64)
    ox, oy = grid.occupancy.origin
    count = _shortcut(np.ascontiguousarray(grid.blocked), np.ascontiguousarray(grid.lethal),
                      ox, oy, grid.resolution, grid.robot_radius, points, keep,
                      (budget or Budget()).deadline, np.full(1, CLOCK_EVERY, dtype=np.int64))
    return points[keep[:count]].copy()


def tighten(grid: PlanningGrid, points: np.ndarray, budget: Budget | None = None,
            passes: int = 32) -> np.ndarray:
    """Pull a polyline whose segments are in line of sight taut (see the module docstring)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    work = np.empty((4 * len(points) + 256, 2))
    work[:len(points)] = points
    ox, oy = grid.occupancy.origin
    n = _tighten(np.ascontiguousarray(grid.blocked), np.ascontiguousarray(grid.lethal), ox, oy,
                 grid.resolution, grid.robot_radius, work, len(points), passes,
                 (budget or Budget()).deadline, np.full(1, CLOCK_EVERY, dtype=np.int64))
    return work[:n].copy()


def reduce_to_turning_points(points: np.ndarray) -> np.ndarray:
    """Drop repeated points and points where the direction does not change."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    distinct = [points[0]] if len(points) else []
    for point in points[1:]:
        if np.hypot(*(point - distinct[-1])) > _EPS:
            distinct.append(point)
    if len(distinct) <= 2:
        return np.array(distinct).reshape(-1, 2)
    kept = [distinct[0]]
    for current, following in zip(distinct[1:-1], distinct[2:]):
        incoming, outgoing = current - kept[-1], following - current
        cross = incoming[0] * outgoing[1] - incoming[1] * outgoing[0]
        straight_on = abs(cross) <= _EPS * np.hypot(*incoming) * np.hypot(*outgoing) \
            and incoming @ outgoing > 0.0
        if not straight_on:
            kept.append(current)
    kept.append(distinct[-1])
    return np.array(kept)


def smooth(grid: PlanningGrid, points: np.ndarray, *, shortcut: bool = True,
           budget: Budget | None = None) -> np.ndarray:
    """Line-of-sight shortcutting and tightening (unless ``shortcut`` is false), then reduction
    to turning points. At the budget's deadline, what was done so far is kept."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if shortcut:
        points = shortcut_path(grid, points, budget)
        points = tighten(grid, reduce_to_turning_points(points), budget)
    return reduce_to_turning_points(points)


def polyline_length(points: np.ndarray) -> float:
    """[m] sum of segment lengths."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0
