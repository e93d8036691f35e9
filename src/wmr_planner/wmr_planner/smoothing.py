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
  squares as they are. When the straight line a-b meets a small obstacle (one that fits in a
  box of a few metres: a pillar, a rack), the chain round its other side is a candidate too,
  so two grid paths of equal length that pass it on different sides drive alike. The shortest
  candidate in line of sight replaces v; passes repeat until nothing shortens (the string
  pulling of any-angle planners, with Theta*'s line-of-sight test, on the planner's route).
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
def _shortcut(blocked, lethal, ox, oy, resolution, radius, points, keep, i, count, slice_end,
              work):
    """Kept point indices into keep[count:], from point ``i`` on: from each, a far point in
    line of sight (galloping, then bisection between the last point in sight and the first
    not), until the clock passes ``slice_end``. Returns (i, count): resume from there; done
    when i is the last point."""
    n = points.shape[0]
    if count == 0:
        keep[0] = 0
        count = 1
    while i < n - 1:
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
        if spend(work, 64, slice_end):
            break
    return i, count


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
                     source, cell, count) -> int:
    """Append the corners of box [x0, x1] x [y0, y1] (pushed outwards) that lie inside the
    triangle a-v-b, as (s, t): along a->b and towards v, with the flat ``cell`` they come from
    in ``source``. Returns the new count."""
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
            source[count] = cell
            count += 1
    return count


@njit(cache=True, nogil=True)
def _frame(ax, ay, vx, vy, bx, by):
    """(length of a-b, unit e along a->b, unit n across it towards v); length 0 when a-v-b
    is degenerate (a = b, or v on the line)."""
    dx, dy = bx - ax, by - ay
    length = math.hypot(dx, dy)
    if length <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ex, ey = dx / length, dy / length
    nx, ny = -ey, ex
    if (vx - ax) * nx + (vy - ay) * ny < 0.0:
        nx, ny = ey, -ex
    if (vx - ax) * nx + (vy - ay) * ny <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0  # a, v, b in a line
    return length, ex, ey, nx, ny


@njit(cache=True, nogil=True)
def _triangle_points(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx, by, s,
                     t, source) -> int:
    """The obstacle corners inside the triangle a-v-b (see the module docstring) as (s, t) in
    the frame of :func:`_frame`, with their cells in ``source``. Returns their count."""
    height, width = blocked.shape
    length, ex, ey, nx, ny = _frame(ax, ay, vx, vy, bx, by)
    if length == 0.0:
        return 0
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
                                         vy, bx, by, ex, ey, nx, ny, length, s, t, source,
                                         iy * width + ix, count)
        for ix in (first_lethal, last_lethal):
            if ix >= 0:
                x0 = ox + ix * resolution
                count = _add_box_corners(x0 - radius, y0 - radius, x0 + resolution + radius,
                                         y0 + resolution + radius, ax, ay, vx, vy, bx, by, ex,
                                         ey, nx, ny, length, s, t, source, iy * width + ix,
                                         count)
    return count


@njit(cache=True, nogil=True)
def _small_blob(blocked, cell, mark, queue) -> tuple:
    """Mark the blocked cells 8-connected to ``cell`` in ``mark`` (a box of _SMALL_OBSTACLE
    cells centred on it). Returns (box x0, box y0, whether the obstacle fits in the box)."""
    height, width = blocked.shape
    side = mark.shape[0]
    seed_x, seed_y = cell % width, cell // width
    x0, y0 = seed_x - side // 2, seed_y - side // 2
    mark[:, :] = 0
    mark[seed_y - y0, seed_x - x0] = 1
    queue[0, 0], queue[0, 1] = seed_x, seed_y
    head, tail = 0, 1
    while head < tail:
        cx, cy = queue[head, 0], queue[head, 1]
        head += 1
        for my in range(-1, 2):
            for mx in range(-1, 2):
                qx, qy = cx + mx, cy + my
                if not (0 <= qx < width and 0 <= qy < height) or not blocked[qy, qx]:
                    continue
                lx, ly = qx - x0, qy - y0
                if lx <= 0 or ly <= 0 or lx >= side - 1 or ly >= side - 1:
                    return x0, y0, False
                if mark[ly, lx]:
                    continue
                mark[ly, lx] = 1
                queue[tail, 0], queue[tail, 1] = qx, qy
                tail += 1
    return x0, y0, True


@njit(cache=True, nogil=True)
def _hull_chain(s, t, count, length, ax, ay, ex, ey, nx, ny, order, chain, vertex) -> int:
    """The upper convex hull (largest t) of a = (0, 0), the ``count`` points (s, t) and
    b = (length, 0), as map points (a + s e + t n) into ``chain`` without a and b, and the
    index of each among the points into ``vertex``. Returns the vertex count."""
    if count == 0 or count >= s.size:
        return 0
    order[:count] = np.argsort(s[:count])
    hull = np.empty(count + 2, dtype=np.int64)  # point indices; -1 = a, -2 = b
    hull[0] = -1
    size = 1
    for k in range(count + 1):
        p = order[k] if k < count else -2
        ps, pt = (s[p], t[p]) if p >= 0 else (length, 0.0)
        while size >= 2:
            q, r = hull[size - 2], hull[size - 1]
            qs, qt = (s[q], t[q]) if q >= 0 else (0.0, 0.0)
            rs, rt = s[r], t[r]  # never a or b: a is first and b last
            if (rs - qs) * (pt - qt) - (rt - qt) * (ps - qs) < 0.0:
                break
            size -= 1
        hull[size] = p
        size += 1
    for j in range(1, size - 1):
        p = hull[j]
        chain[j - 1, 0] = ax + s[p] * ex + t[p] * nx
        chain[j - 1, 1] = ay + s[p] * ey + t[p] * ny
        vertex[j - 1] = p
    return size - 2


@njit(cache=True, nogil=True)
def _taut_chain(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx, by, s, t,
                source, order, chain, vertex) -> int:
    """The convex chain from a to b around the obstacle corners inside the triangle a-v-b
    (see the module docstring); its vertices, a and b excluded, go to ``chain`` (k, 2).
    Returns k (0: none inside, or no room for them)."""
    count = _triangle_points(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx,
                             by, s, t, source)
    length, ex, ey, nx, ny = _frame(ax, ay, vx, vy, bx, by)
    return _hull_chain(s, t, count, length, ax, ay, ex, ey, nx, ny, order, chain, vertex)


# [cells] an obstacle a turn might pass on its other side must fit in a box this wide around
# where the straight line meets it (pillars, racks, furniture; not walls)
_SMALL_OBSTACLE = 96


@njit(cache=True, nogil=True)
def _other_side_chain(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx, vy, bx, by, s,
                      t, order, chain, vertex, mark, queue) -> int:
    """The convex chain from a to b around the other side (away from v) of the small obstacle
    that blocks the straight line a-b: the blocked cells 8-connected to the first one near the
    line, if they fit in a box of _SMALL_OBSTACLE cells and lie between a and b along it.
    Returns its vertex count k (0: no such obstacle)."""
    height, width = blocked.shape
    dx, dy = bx - ax, by - ay
    length = math.hypot(dx, dy)
    if length <= 0.0:
        return 0
    ex, ey = dx / length, dy / length
    nx, ny = -ey, ex
    if (vx - ax) * nx + (vy - ay) * ny > 0.0:
        nx, ny = ey, -ex  # n points away from v
    # the first blocked cell within the clearance band of the line a-b, away from a and b
    # (the obstacles a and b turn around are not the one in between)
    reach = int(math.ceil(radius / resolution)) + 1
    margin = (reach + 2) * resolution
    seed_x, seed_y = -1, -1
    samples = int(length / (0.5 * resolution)) + 2
    for k in range(samples + 1):
        if not margin <= length * k / samples <= length - margin:
            continue
        px = ax + dx * k / samples
        py = ay + dy * k / samples
        cx = int(math.floor((px - ox) / resolution))
        cy = int(math.floor((py - oy) / resolution))
        for jy in range(max(cy - reach, 0), min(cy + reach, height - 1) + 1):
            for jx in range(max(cx - reach, 0), min(cx + reach, width - 1) + 1):
                if blocked[jy, jx] and seed_x < 0:
                    seed_x, seed_y = jx, jy
        if seed_x >= 0:
            break
    if seed_x < 0:
        return 0
    box_x, box_y, fits = _small_blob(blocked, seed_y * width + seed_x, mark, queue)
    if not fits:
        return 0  # too big to go round
    count = 0
    for ly in range(mark.shape[0]):
        for lx in range(mark.shape[1]):
            if not mark[ly, lx]:
                continue
            cx, cy = box_x + lx, box_y + ly
            for box in range(2):  # the blocked square, and the lethal one grown by the radius
                grow = 0.0 if box == 0 else radius
                if box == 1 and not (lethal[cy, cx] and radius > 0.0):
                    continue
                for corner in range(4):
                    px = ox + (cx + (corner & 1)) * resolution + \
                        (1 if corner & 1 else -1) * (grow + _CORNER_OFFSET * resolution)
                    py = oy + (cy + (corner >> 1)) * resolution + \
                        (1 if corner >> 1 else -1) * (grow + _CORNER_OFFSET * resolution)
                    along = (px - ax) * ex + (py - ay) * ey
                    away = (px - ax) * nx + (py - ay) * ny
                    if away <= 0.0:
                        continue  # on v's side of the line: the chain passes the other way
                    if not 0.0 < along < length:
                        return 0  # the obstacle reaches past a or b along the line
                    if count >= s.size:
                        return 0
                    s[count], t[count] = along, away
                    count += 1
    return _hull_chain(s, t, count, length, ax, ay, ex, ey, nx, ny, order, chain, vertex)


@njit(cache=True, nogil=True)
def _chain_length(ax, ay, bx, by, chain, k) -> float:
    length = math.hypot(chain[0, 0] - ax, chain[0, 1] - ay) + \
        math.hypot(bx - chain[k - 1, 0], by - chain[k - 1, 1])
    for j in range(1, k):
        length += math.hypot(chain[j, 0] - chain[j - 1, 0], chain[j, 1] - chain[j - 1, 1])
    return length


@njit(cache=True, nogil=True)
def _chain_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by, chain,
                 k) -> bool:
    if not _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, chain[0, 0],
                          chain[0, 1]):
        return False
    if not _segment_clear(blocked, lethal, ox, oy, resolution, radius, chain[k - 1, 0],
                          chain[k - 1, 1], bx, by):
        return False
    for j in range(1, k):
        if not _segment_clear(blocked, lethal, ox, oy, resolution, radius, chain[j - 1, 0],
                              chain[j - 1, 1], chain[j, 0], chain[j, 1]):
            return False
    return True


@njit(cache=True, nogil=True)
def _keep_if_shorter(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by, trial, k_trial,
                     chain, k, shortest):
    """The candidate chain a -> trial[:k_trial] -> b replaces ``chain[:k]`` when it is shorter
    than ``shortest`` and in line of sight. Returns the (k, shortest) in force."""
    trial_length = _chain_length(ax, ay, bx, by, trial, k_trial)
    if trial_length < shortest and _chain_clear(blocked, lethal, ox, oy, resolution, radius, ax,
                                                ay, bx, by, trial, k_trial):
        chain[:k_trial] = trial[:k_trial]
        return k_trial, trial_length
    return k, shortest


@njit(cache=True, nogil=True)
def _tighten(blocked, lethal, ox, oy, resolution, radius, points, n, state, slice_end, work):
    """Pull the polyline points[:n] taut in place (``points`` has room to grow), resuming at
    ``state`` = (passes left, vertex, whether the pass changed anything) until the clock passes
    ``slice_end``; ``state`` is updated. Returns the new point count; done when state[0] is 0."""
    capacity = points.shape[0]
    s, t, s2, t2 = np.empty(4096), np.empty(4096), np.empty(4096), np.empty(4096)
    source = np.empty(4096, dtype=np.int64)
    order = np.empty(4096, dtype=np.int64)
    vertex = np.empty(4096, dtype=np.int64)
    chain, trial = np.empty((4096, 2)), np.empty((4096, 2))
    mark = np.zeros((_SMALL_OBSTACLE, _SMALL_OBSTACLE), dtype=np.uint8)
    queue = np.empty((_SMALL_OBSTACLE * _SMALL_OBSTACLE, 2), dtype=np.int64)
    while state[0] > 0:
        i, changed = state[1], state[2]
        while i < n - 1:
            if spend(work, 256, slice_end):
                state[1], state[2] = i, changed
                return n
            ax, ay = points[i - 1, 0], points[i - 1, 1]
            vx, vy = points[i, 0], points[i, 1]
            bx, by = points[i + 1, 0], points[i + 1, 1]
            if _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by):
                points[i:n - 1] = points[i + 1:n].copy()  # v is not needed
                n -= 1
                changed = 1
                continue
            old = math.hypot(vx - ax, vy - ay) + math.hypot(bx - vx, by - vy)
            shortest = old - 1e-9 * (1.0 + old)  # a replacement must beat this
            k = 0
            # 1. the chain on v's side, round every obstacle inside the triangle a-v-b
            count = _triangle_points(blocked, lethal, ox, oy, resolution, radius, ax, ay, vx,
                                     vy, bx, by, s, t, source)
            length, ex, ey, nx, ny = _frame(ax, ay, vx, vy, bx, by)
            k_same = _hull_chain(s, t, count, length, ax, ay, ex, ey, nx, ny, order, trial,
                                 vertex)
            work[0] += 16 * count + 256
            if 0 < k_same and n + k_same - 1 <= capacity:
                k, shortest = _keep_if_shorter(blocked, lethal, ox, oy, resolution, radius, ax,
                                               ay, bx, by, trial, k_same, chain, k, shortest)
            # 2. the small obstacle the straight line a-b meets, passed on the side away from v
            # (two grid paths of one length may pass a pillar on either side; the shorter
            # drive is taken, whichever the planner took)
            k_other = _other_side_chain(blocked, lethal, ox, oy, resolution, radius, ax, ay,
                                        vx, vy, bx, by, s2, t2, order, trial, vertex, mark,
                                        queue)
            if 0 < k_other and n + k_other - 1 <= capacity:
                k, shortest = _keep_if_shorter(blocked, lethal, ox, oy, resolution, radius, ax,
                                               ay, bx, by, trial, k_other, chain, k, shortest)
            if k == 0:
                i += 1
                continue
            points[i + k:n + k - 1] = points[i + 1:n].copy()
            points[i:i + k] = chain[:k]
            n += k - 1
            i += k
            changed = 1
        state[0] = state[0] - 1 if changed else 0
        state[1], state[2] = 1, 0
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
    """Keep the start, then repeatedly a far later point in line of sight (galloping). In
    slices under ``budget``: when it runs out the remaining points are kept as they are."""
    budget = budget or Budget()
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    keep = np.empty(len(points), dtype=np.int64)
    ox, oy = grid.occupancy.origin
    blocked, lethal = np.ascontiguousarray(grid.blocked), np.ascontiguousarray(grid.lethal)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    i, count = 0, 0
    if budget.exhausted():
        return points.copy()
    while i < len(points) - 1:
        if count and budget.exhausted():
            return np.vstack([points[keep[:count]], points[i + 1:]])
        i, count = _shortcut(blocked, lethal, ox, oy, grid.resolution, grid.robot_radius,
                             points, keep, i, count, budget.slice_end(), work)
    return points[keep[:count]].copy()


def tighten(grid: PlanningGrid, points: np.ndarray, budget: Budget | None = None,
            passes: int = 32) -> np.ndarray:
    """Pull a polyline whose segments are in line of sight taut (see the module docstring),
    at most ``passes`` passes, in slices under ``budget`` (stopping keeps the polyline as far
    as it got)."""
    budget = budget or Budget()
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    buffer = np.empty((4 * len(points) + 256, 2))
    buffer[:len(points)] = points
    ox, oy = grid.occupancy.origin
    blocked, lethal = np.ascontiguousarray(grid.blocked), np.ascontiguousarray(grid.lethal)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    state = np.array([passes, 1, 0], dtype=np.int64)
    n = len(points)
    while state[0] > 0 and not budget.exhausted():
        n = _tighten(blocked, lethal, ox, oy, grid.resolution, grid.robot_radius, buffer, n,
                     state, budget.slice_end(), work)
    return buffer[:n].copy()


def reduce_to_turning_points(points: np.ndarray) -> np.ndarray:
    """Drop repeated points and points where the direction does not change."""
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    return points[_turning_points(points, _EPS)]


@njit(cache=True, nogil=True)
def _turning_points(points, eps):
    """Indices of the points :func:`reduce_to_turning_points` keeps: a point closer than
    ``eps`` to the last distinct one is a repeat; a distinct point is dropped when the
    direction from the last kept point to it and from it to the next distinct point is the
    same (cross product within ``eps`` of the lengths' product, dot product positive). A
    compiled loop: the raw path of a large map has thousands of points, and this runs twice
    per request, after the search, inside the budget."""
    n = points.shape[0]
    distinct = np.empty(n, dtype=np.int64)
    count = 0
    for k in range(n):
        if count == 0 or math.hypot(points[k, 0] - points[distinct[count - 1], 0],
                                    points[k, 1] - points[distinct[count - 1], 1]) > eps:
            distinct[count] = k
            count += 1
    if count <= 2:
        return distinct[:count].copy()
    kept = np.empty(count, dtype=np.int64)
    kept[0] = distinct[0]
    size = 1
    for j in range(1, count - 1):
        current, following, last = distinct[j], distinct[j + 1], kept[size - 1]
        in_x, in_y = points[current, 0] - points[last, 0], points[current, 1] - points[last, 1]
        out_x = points[following, 0] - points[current, 0]
        out_y = points[following, 1] - points[current, 1]
        cross = in_x * out_y - in_y * out_x
        straight_on = (abs(cross) <= eps * math.hypot(in_x, in_y) * math.hypot(out_x, out_y)
                       and in_x * out_x + in_y * out_y > 0.0)
        if not straight_on:
            kept[size] = current
            size += 1
    kept[size] = distinct[count - 1]
    return kept[:size + 1].copy()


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
