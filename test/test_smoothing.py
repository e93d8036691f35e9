"""wmr_planner.smoothing: line of sight, shortcutting, turning points.

Clearances are checked against a brute-force reference: points sampled densely along each
segment, their distance to every lethal cell square computed with numpy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_planner.grid import PlanningGrid
from wmr_planner.smoothing import (
    line_of_sight,
    polyline_length,
    reduce_to_turning_points,
    segment_box_distance,
    shortcut_path,
    smooth,
)

from support.planning import sampled_clearance

pytestmark = pytest.mark.unit


@pytest.mark.parametrize('segment,box,expected', [
    ((0, 0, 4, 0), (1, 1, 2, 2), 1.0),  # passes below
    ((0, 0, 4, 4), (1, 1, 2, 2), 0.0),  # crosses
    ((0, 3, 3, 0), (0, 0, 1, 1), math.sqrt(2) / 2),  # corner (1, 1) to the line x + y = 3
    ((0, 0, 0.5, 0), (1, -1, 2, 1), 0.5),  # end point to the face
    ((1, 1, 1, 1), (2, 2, 3, 3), math.sqrt(2)),  # a point segment to a corner
    ((0, 2, 4, 2), (1, 1, 2, 2), 0.0),  # touches the top edge
])
def test_segment_box_distance(segment, box, expected) -> None:
    assert segment_box_distance(*map(float, segment), *map(float, box)) == \
        pytest.approx(expected, abs=1e-12)


def single_obstacle_grid(radius: float) -> PlanningGrid:
    lethal = np.zeros((9, 9), dtype=bool)
    lethal[4, 4] = True  # the square [4, 5] x [4, 5]
    return PlanningGrid.from_lethal(lethal, robot_radius=radius)


def test_line_of_sight_keeps_robot_radius_from_lethal_squares() -> None:
    grid = single_obstacle_grid(0.4)
    assert line_of_sight(grid, (0.5, 3.6), (8.5, 3.6))  # 0.4 m below the square
    assert not line_of_sight(grid, (0.5, 3.61), (8.5, 3.61))
    assert not line_of_sight(grid, (0.5, 0.5), (8.5, 8.5))  # through it
    # passing the corner (5, 5) at sqrt(2)/2 * 0.8 = 0.566 m
    assert line_of_sight(grid, (4.5, 6.3), (6.3, 4.5))


def test_line_of_sight_never_touches_a_blocked_cell_even_at_a_corner() -> None:
    lethal = np.array([[0, 1],
                       [1, 0]], dtype=bool)
    grid = PlanningGrid.from_lethal(lethal)
    assert not line_of_sight(grid, (0.5, 0.5), (1.5, 1.5))  # squeezes through the corner
    free = PlanningGrid.from_lethal(np.zeros((2, 2), dtype=bool))
    assert line_of_sight(free, (0.5, 0.5), (1.5, 1.5))


def test_line_of_sight_avoids_inflated_cells() -> None:
    grid = single_obstacle_grid(0.75)  # inflates the 4- and diagonal neighbours of (4, 4)
    assert grid.blocked[3, 3] and not grid.blocked[2, 2]
    # 0.75 m below the square: clear of the obstacle but through the inflated row iy = 3
    assert not line_of_sight(grid, (0.5, 3.25), (8.5, 3.25))
    assert line_of_sight(grid, (0.5, 2.9), (8.5, 2.9))


def test_shortcut_on_an_empty_map_is_one_segment() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((5, 5), dtype=bool))
    points = np.array([(0.5, 0.5), (1.5, 1.5), (2.5, 1.5), (3.5, 2.5), (4.5, 4.5)])
    np.testing.assert_array_equal(shortcut_path(grid, points), [(0.5, 0.5), (4.5, 4.5)])


def test_shortcut_around_a_wall_keeps_the_corner() -> None:
    lethal = np.zeros((6, 6), dtype=bool)
    lethal[0:5, 3] = True  # a wall with a gap at the top
    grid = PlanningGrid.from_lethal(lethal)
    points = [(0.5, 0.5), (1.5, 1.5), (2.5, 2.5), (2.5, 3.5), (2.5, 4.5), (2.5, 5.5),
              (3.5, 5.5), (4.5, 4.5), (5.5, 3.5), (5.5, 2.5), (5.5, 1.5), (5.5, 0.5)]
    smoothed = shortcut_path(grid, points)
    assert len(smoothed) < len(points)
    assert tuple(smoothed[0]) == points[0] and tuple(smoothed[-1]) == points[-1]
    for a, b in zip(smoothed[:-1], smoothed[1:]):
        clearance, hits = sampled_clearance(grid, a, b)
        assert not hits and clearance >= 0.0


def test_turning_points_drop_collinear_and_repeated_points() -> None:
    points = [(0, 0), (1, 1), (1, 1), (2, 2), (3, 2), (4, 2), (4, 3), (4, 3)]
    np.testing.assert_array_equal(reduce_to_turning_points(points),
                                  [(0, 0), (2, 2), (4, 2), (4, 3)])
    # going straight back is a turn, not straight on
    np.testing.assert_array_equal(reduce_to_turning_points([(0, 0), (2, 0), (1, 0)]),
                                  [(0, 0), (2, 0), (1, 0)])


def test_smoothing_on_random_maps_is_clear_and_never_longer() -> None:
    from wmr_planner import astar

    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(40):
        lethal = rng.random((24, 24)) < 0.06
        grid = PlanningGrid.from_lethal(lethal, resolution=0.1, robot_radius=0.12)
        free = np.argwhere(~grid.blocked)
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        if not grid.connected((sx, sy), (gx, gy)):
            continue
        cells = astar.plan(grid, (sx, sy), (gx, gy)).cells
        raw = grid.occupancy.cells_to_world(cells)
        for use_shortcut in (True, False):
            points = smooth(grid, raw, shortcut=use_shortcut)
            assert polyline_length(points) <= polyline_length(raw) + 1e-9
            np.testing.assert_array_equal(points[0], raw[0])
            np.testing.assert_array_equal(points[-1], raw[-1])
            for a, b in zip(points[:-1], points[1:]):
                clearance, hits = sampled_clearance(grid, a, b)
                assert not hits
                assert clearance >= grid.robot_radius - 1e-6
        checked += 1
    assert checked >= 20


def test_polyline_length() -> None:
    assert polyline_length([(0, 0), (3, 4), (3, 5)]) == pytest.approx(6.0)
    assert polyline_length([(1, 1)]) == 0.0
