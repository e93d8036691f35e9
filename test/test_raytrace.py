"""wmr_planner.raytrace: the grid traversal shared by the LiDAR and the obstacle layer.

Independent truth: shapely. The cells a segment passes through are those whose square it
crosses with a non-zero length; the first blocked cell is the nearest point of the segment's
intersection with the blocked squares.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from wmr_planner.raytrace import NO_CELLS, cast_ray, max_cells_on_ray

RESOLUTION = 0.25  # [m]
ORIGIN = (-1.0, 0.5)  # [m]
WIDTH, HEIGHT = 13, 9


def cell_box(ix: int, iy: int, resolution: float = RESOLUTION, origin=ORIGIN):
    x0, y0 = origin[0] + ix * resolution, origin[1] + iy * resolution
    return box(x0, y0, x0 + resolution, y0 + resolution)


def walk(blocked, x, y, angle, length, stop=False, resolution=RESOLUTION, origin=ORIGIN):
    buffer = np.zeros(max_cells_on_ray(length, resolution), dtype=np.int64)
    count, hit, last = cast_ray(blocked, origin[0], origin[1], resolution, x, y,
                                math.cos(angle), math.sin(angle), length, stop, buffer)
    width = blocked.shape[1]
    cells = [(int(i % width), int(i // width)) for i in buffer[:count]]
    return cells, hit, (int(last % width), int(last // width)) if last >= 0 else None


def crossed_cells(segment: LineString, width=WIDTH, height=HEIGHT):
    """{cell: distance from the segment's start to where it enters the cell} for every cell
    the segment crosses with non-zero length."""
    start = Point(segment.coords[0])
    crossed = {}
    for iy in range(height):
        for ix in range(width):
            part = segment.intersection(cell_box(ix, iy))
            if part.length > 1e-12:
                crossed[(ix, iy)] = start.distance(part)
    return crossed


@pytest.mark.unit
def test_visited_cells_are_those_the_segment_crosses_in_order():
    rng = np.random.default_rng(3)
    free = np.zeros((HEIGHT, WIDTH), dtype=bool)
    x_span = (ORIGIN[0] - 0.5, ORIGIN[0] + WIDTH * RESOLUTION + 0.5)  # starts outside too
    y_span = (ORIGIN[1] - 0.5, ORIGIN[1] + HEIGHT * RESOLUTION + 0.5)
    checked = 0
    for _ in range(300):
        x, y = rng.uniform(*x_span), rng.uniform(*y_span)
        angle, length = rng.uniform(-math.pi, math.pi), rng.uniform(0.05, 4.0)
        cells, hit, _last = walk(free, x, y, angle, length)
        segment = LineString([(x, y), (x + length * math.cos(angle),
                                       y + length * math.sin(angle))])
        expected = crossed_cells(segment)
        assert hit == math.inf
        assert set(cells) == set(expected), (x, y, angle, length)
        entries = [expected[c] for c in cells]
        assert entries == sorted(entries)  # in the order the ray enters them
        checked += len(cells)
    assert checked > 1000  # the rays did cross the grid


@pytest.mark.unit
def test_first_blocked_cell_matches_shapely():
    rng = np.random.default_rng(11)
    blocked = rng.random((HEIGHT, WIDTH)) < 0.15
    squares = shapely.union_all([cell_box(ix, iy) for iy, ix in zip(*np.nonzero(blocked))])
    hits = 0
    for _ in range(400):
        x = rng.uniform(ORIGIN[0], ORIGIN[0] + WIDTH * RESOLUTION)
        y = rng.uniform(ORIGIN[1], ORIGIN[1] + HEIGHT * RESOLUTION)
        angle, length = rng.uniform(-math.pi, math.pi), 5.0
        _cells, hit, last = walk(blocked, x, y, angle, length, stop=True)
        segment = LineString([(x, y), (x + length * math.cos(angle),
                                       y + length * math.sin(angle))])
        touched = segment.intersection(squares)
        if touched.is_empty:
            assert hit == math.inf
            continue
        expected = Point(x, y).distance(touched)
        assert hit == pytest.approx(expected, abs=1e-9)
        assert blocked[last[1], last[0]]
        assert cell_box(*last).distance(Point(x + hit * math.cos(angle),
                                              y + hit * math.sin(angle))) < 1e-9
        hits += 1
    assert hits > 200


@pytest.mark.unit
def test_corner_crossing_and_grazing():
    # 1 m cells; the ray from (2, 2) at 45 degrees passes exactly through the grid corners
    blocked = np.zeros((8, 8), dtype=bool)
    blocked[4, 5] = True  # the square [5, 6] x [4, 5]: its top-left corner is (5, 5)
    cases = {
        math.pi / 4: 3.0 * math.sqrt(2.0),  # touches that corner: closed squares hit
        math.pi / 4 - 1e-6: 3.0 * math.sqrt(2.0),  # enters the left face just below it
        math.pi / 4 + 1e-6: math.inf,  # passes just above it
    }
    for angle, expected in cases.items():
        _cells, hit, _last = walk(blocked, 2.0, 2.0, angle, 20.0, True, 1.0, (0.0, 0.0))
        assert hit == pytest.approx(expected, abs=1e-5), angle
    # the diagonal pinch: two cells meeting at the corner (4, 4) leave no gap to pass
    pinch = np.zeros((8, 8), dtype=bool)
    pinch[4, 3] = pinch[3, 4] = True
    _cells, hit, _last = walk(pinch, 2.0, 2.0, math.pi / 4, 20.0, True, 1.0, (0.0, 0.0))
    assert hit == pytest.approx(2.0 * math.sqrt(2.0), abs=1e-9)
    # through the corner the walk goes diagonally: the side cells are not visited
    cells, _hit, _last = walk(np.zeros((8, 8), dtype=bool), 2.0, 2.0, math.pi / 4, 3.5, False,
                              1.0, (0.0, 0.0))
    assert cells == [(2, 2), (3, 3), (4, 4)]


@pytest.mark.unit
def test_a_ray_along_a_grid_line_touches_both_sides():
    blocked = np.zeros((6, 10), dtype=bool)
    blocked[2, 5] = True  # [5, 6] x [2, 3]: its top edge is the line y = 3
    _cells, hit, last = walk(blocked, 0.5, 3.0, 0.0, 20.0, True, 1.0, (0.0, 0.0))
    assert hit == pytest.approx(4.5) and last == (5, 2)
    blocked = np.zeros((10, 6), dtype=bool)
    blocked[5, 2] = True  # [2, 3] x [5, 6]: its right edge is the line x = 3
    _cells, hit, last = walk(blocked, 3.0, 0.5, math.pi / 2, 20.0, True, 1.0, (0.0, 0.0))
    assert hit == pytest.approx(4.5) and last == (2, 5)


@pytest.mark.unit
def test_rays_from_outside_enter_the_grid_and_rays_that_miss_it_see_nothing():
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 2] = True  # [2, 3] x [1, 2]
    _cells, hit, _last = walk(blocked, -3.0, 1.5, 0.0, 10.0, True, 1.0, (0.0, 0.0))
    assert hit == pytest.approx(5.0)  # enters at x = 0, hits the face x = 2
    count, hit, last = cast_ray(blocked, 0.0, 0.0, 1.0, -3.0, 1.5, -1.0, 0.0, 10.0, True,
                                NO_CELLS)
    assert (count, hit, last) == (0, math.inf, -1)  # pointing away
    _cells, hit, _last = walk(blocked, -3.0, 1.5, 0.0, 4.0, True, 1.0, (0.0, 0.0))
    assert hit == math.inf  # too short to reach it


@pytest.mark.unit
def test_the_range_limit_is_inclusive_and_the_last_cell_is_the_one_beyond_an_edge():
    blocked = np.zeros((3, 10), dtype=bool)
    blocked[1, 6] = True  # face at x = 6
    _cells, hit, _last = walk(blocked, 1.0, 1.5, 0.0, 5.0, True, 1.0, (0.0, 0.0))
    assert hit == pytest.approx(5.0)  # exactly at max_range: still a hit
    cells, hit, last = walk(np.zeros((3, 10), dtype=bool), 1.5, 1.5, 0.0, 2.5, False, 1.0,
                            (0.0, 0.0))
    # ends exactly on the edge x = 4: the last cell entered is (4, 1), beyond it
    assert cells == [(1, 1), (2, 1), (3, 1), (4, 1)] and last == (4, 1)
    cells, _hit, last = walk(np.zeros((3, 10), dtype=bool), 8.5, 1.5, math.pi, 2.5, False, 1.0,
                             (0.0, 0.0))
    assert cells == [(8, 1), (7, 1), (6, 1), (5, 1)] and last == (5, 1)


@pytest.mark.unit
def test_the_buffer_bound_holds_for_the_worst_direction():
    free = np.zeros((400, 400), dtype=bool)  # 80 m square: the rays stay inside
    length = 30.0
    for angle in np.linspace(0.0, 2.0 * math.pi, 73):
        buffer = np.zeros(max_cells_on_ray(length, 0.2), dtype=np.int64)
        count, _hit, _last = cast_ray(free, 0.0, 0.0, 0.2, 40.03, 40.07, math.cos(angle),
                                      math.sin(angle), length, False, buffer)
        segment = LineString([(40.03, 40.07), (40.03 + length * math.cos(angle),
                                               40.07 + length * math.sin(angle))])
        # cells crossed: one more than the grid lines crossed
        lines = (abs(math.floor(segment.coords[1][0] / 0.2) - math.floor(40.03 / 0.2))
                 + abs(math.floor(segment.coords[1][1] / 0.2) - math.floor(40.07 / 0.2)))
        assert count == lines + 1 < len(buffer)


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_planner.raytrace\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
