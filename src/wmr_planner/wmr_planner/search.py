"""Grid search kernels shared by A* and the cluster graph (numba, no ROS import).

* a binary heap of (f, h, cell) entries for open lists;
* :func:`box_search`: Dijkstra or A* over the cells of one rectangle of the map (a cluster of
  :mod:`wmr_planner.abstraction`), 8-connected without corner cutting as everywhere;
* :func:`box_dijkstra`: the same Dijkstra with a bucket queue instead of the heap.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wmr_planner.colony import COST, DX, DY
from wmr_planner.grid import SQRT2

__all__ = ['BUCKETS', 'HEAP_ENTRY', 'box_dijkstra', 'box_search', 'heap_pop', 'heap_push',
           'octile_to']


# The open list: a binary heap of (f, h, cell) entries packed 4 floats apart in one float64
# array (a cell index below 2^53 is exact as a float), so one entry is one cache access.
HEAP_ENTRY = 4


@njit(cache=True, nogil=True)
def _before(heap, k, f, h, index) -> bool:
    """Heap order: the entry at slot k comes before (f, h, index): f, then h, then cell."""
    at = HEAP_ENTRY * k
    if heap[at] != f:
        return heap[at] < f
    if heap[at + 1] != h:
        return heap[at + 1] < h
    return heap[at + 2] < index


@njit(cache=True, nogil=True)
def _move(heap, to, source) -> None:
    a, b = HEAP_ENTRY * to, HEAP_ENTRY * source
    heap[a], heap[a + 1], heap[a + 2] = heap[b], heap[b + 1], heap[b + 2]


@njit(cache=True, nogil=True)
def heap_push(heap, size, f, h, index):
    """Add (f, h, index); returns the heap (grown if full) and the new size."""
    if HEAP_ENTRY * size == heap.size:
        grown = np.empty(2 * heap.size)
        grown[:heap.size] = heap
        heap = grown
    k = size  # the hole moves up while its parent comes after the new entry
    while k > 0:
        up = (k - 1) // 2
        if _before(heap, up, f, h, index):
            break
        _move(heap, k, up)
        k = up
    at = HEAP_ENTRY * k
    heap[at], heap[at + 1], heap[at + 2] = f, h, index
    return heap, size + 1


@njit(cache=True, nogil=True)
def heap_pop(heap, size) -> int:
    """Remove the first entry and return its cell (the caller shrinks the size by one)."""
    first = int(heap[2])
    size -= 1
    last = HEAP_ENTRY * size  # the last entry refills the hole left at the top
    f, h, index = heap[last], heap[last + 1], heap[last + 2]
    k = 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        other = child + 1
        if other < size and _before(heap, other, heap[HEAP_ENTRY * child],
                                    heap[HEAP_ENTRY * child + 1], heap[HEAP_ENTRY * child + 2]):
            child = other
        if not _before(heap, child, f, h, index):
            break
        _move(heap, k, child)
        k = child
    if size > 0:
        at = HEAP_ENTRY * k
        heap[at], heap[at + 1], heap[at + 2] = f, h, index
    return first


@njit(cache=True, nogil=True)
def octile_to(ix, iy, gx, gy) -> float:
    """[cells] octile distance from (ix, iy) to (gx, gy)."""
    dx, dy = abs(ix - gx), abs(iy - gy)
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


@njit(cache=True, nogil=True)
def _box_step(free, width, x0, y0, box_width, box_height, lx, ly, k) -> int:
    """The box-local index of the cell move k (:data:`~wmr_planner.colony.DX`/``DY``) leads to
    from box cell (lx, ly), or -1 when it leaves the box, lands on a blocked cell or cuts a
    corner."""
    dx, dy = DX[k], DY[k]
    nx, ny = lx + dx, ly + dy
    if nx < 0 or nx >= box_width or ny < 0 or ny >= box_height:
        return -1
    if not free[(ny + y0) * width + nx + x0]:
        return -1
    if dx != 0 and dy != 0 and not (free[(ly + y0) * width + nx + x0] and
                                     free[(ny + y0) * width + lx + x0]):
        return -1  # no corner cutting
    return ny * box_width + nx


@njit(cache=True, nogil=True)
def box_search(free, width, x0, y0, box_width, box_height, source, goal, is_target, targets,
               g_cost, parent, closed, heap):
    """Shortest paths from cell ``source`` inside the box [x0, x0 + box_width) x [y0, y0 +
    box_height), moving only between free cells of the box.

    With ``goal`` >= 0 it is A* to that cell (octile heuristic) and stops there; otherwise
    Dijkstra until ``targets`` cells marked in ``is_target`` are settled, or none is left.
    ``g_cost``, ``parent``, ``closed`` and ``is_target`` are scratch of at least box_width *
    box_height entries indexed by the box-local index ``(iy - y0) * box_width + (ix - x0)``;
    afterwards ``g_cost`` [cells] is final for settled cells and ``parent`` (-1 at the source)
    leads back to the source. Returns (the heap, possibly grown, cells expanded)."""
    for k in range(box_width * box_height):
        g_cost[k] = np.inf
        parent[k] = -1
        closed[k] = 0
    gx, gy = (goal % width, goal // width) if goal >= 0 else (0, 0)
    local_goal = (gy - y0) * box_width + gx - x0 if goal >= 0 else -1
    local = (source // width - y0) * box_width + source % width - x0
    g_cost[local] = 0.0
    h = octile_to(source % width, source // width, gx, gy) if goal >= 0 else 0.0
    heap, size = heap_push(heap, 0, h, h, local)
    remaining = targets
    expanded = 0
    while size > 0:
        index = heap_pop(heap, size)
        size -= 1
        if closed[index]:
            continue
        closed[index] = 1
        if index == local_goal:
            break
        if is_target[index]:
            remaining -= 1
            if remaining == 0 and goal < 0:
                break
        expanded += 1
        lx, ly = index % box_width, index // box_width
        g = g_cost[index]
        for k in range(8):
            neighbour = _box_step(free, width, x0, y0, box_width, box_height, lx, ly, k)
            if neighbour < 0 or closed[neighbour]:
                continue
            tentative = g + COST[k]
            if tentative < g_cost[neighbour]:
                g_cost[neighbour] = tentative
                parent[neighbour] = index
                h = octile_to(neighbour % box_width + x0, neighbour // box_width + y0, gx,
                              gy) if goal >= 0 else 0.0
                heap, size = heap_push(heap, size, tentative + h, h, neighbour)
    return heap, expanded


# Buckets of box_dijkstra's ring: a move costs at most sqrt(2) < 2 cells, so the costs in the
# queue span the current bucket and the next two; a ring of four never wraps onto a live one.
BUCKETS = 4


@njit(cache=True, nogil=True)
def box_dijkstra(free, width, x0, y0, box_width, box_height, source, is_target, targets,
                 g_cost, closed, bucket_head, entry_cell, entry_next):
    """:func:`box_search`'s Dijkstra (no goal) with a bucket queue: every move costs at least
    one cell, so with buckets one cell wide (bucket k holds costs in [k, k + 1)) a cell popped
    from the lowest non-empty bucket has its final cost (nothing in that bucket can lower it
    further), and each push and pop is O(1) instead of O(log n) (Dial's algorithm). The
    buckets are a ring of :data:`BUCKETS` (bucket k at ``k % BUCKETS``): a path inside a box
    can wind far longer than the box is wide (a cluster of furniture), and a ring has no end
    to run past.

    ``bucket_head`` needs BUCKETS entries, ``entry_cell``/``entry_next`` 8 per box cell.
    Returns the number of cells expanded."""
    cells = box_width * box_height
    for k in range(cells):
        g_cost[k] = np.inf
        closed[k] = 0
    for k in range(BUCKETS):
        bucket_head[k] = -1
    local = (source // width - y0) * box_width + source % width - x0
    g_cost[local] = 0.0
    entry_cell[0], entry_next[0], bucket_head[0] = local, -1, 0
    entries = 1
    queued = 1
    remaining = targets
    expanded = 0
    bucket = 0
    while queued > 0:
        entry = bucket_head[bucket % BUCKETS]
        if entry < 0:
            bucket += 1
            continue
        bucket_head[bucket % BUCKETS] = entry_next[entry]
        queued -= 1
        index = entry_cell[entry]
        if closed[index]:
            continue
        closed[index] = 1
        if is_target[index]:
            remaining -= 1
            if remaining == 0:
                break
        expanded += 1
        lx, ly = index % box_width, index // box_width
        g = g_cost[index]
        for k in range(8):
            neighbour = _box_step(free, width, x0, y0, box_width, box_height, lx, ly, k)
            if neighbour < 0 or closed[neighbour]:
                continue
            tentative = g + COST[k]
            if tentative < g_cost[neighbour]:
                g_cost[neighbour] = tentative
                slot = int(tentative) % BUCKETS
                entry_cell[entries], entry_next[entries] = neighbour, bucket_head[slot]
                bucket_head[slot] = entries
                entries += 1
                queued += 1
    return expanded


