"""wmr_planner.grid: OccupancyGrid semantics, inflation, connectivity."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from wmr_planner.errors import InvalidMap, PlannerTimedOut
from wmr_planner.grid import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OccupancyGrid,
    PlanningGrid,
    octile_distance,
    path_length,
)
from wmr_planner.result import Budget

from support.references import networkx_grid

pytestmark = pytest.mark.unit


def test_world_cell_conversions_follow_the_message_layout() -> None:
    grid = OccupancyGrid.from_row_major([0, 100, 0, 0, 0, -1], width=3, height=2,
                                        resolution=0.5, origin=(-1.0, 2.0))
    # index = iy * width + ix: value 100 is (ix 1, iy 0), -1 is (ix 2, iy 1)
    assert grid.data[0, 1] == OCCUPIED and grid.data[1, 2] == UNKNOWN
    assert grid.cell_to_world((1, 0)) == (-0.25, 2.25)
    assert grid.cell_to_world((2, 1)) == (0.25, 2.75)
    assert grid.world_to_cell(-0.25, 2.25) == (1, 0)
    assert grid.world_to_cell(-1.0, 2.0) == (0, 0)  # the corner belongs to cell (0, 0)
    assert grid.world_to_cell(-1.01, 2.0) == (-1, 0)  # left of the map
    assert not grid.contains_cell((-1, 0)) and not grid.contains_cell((3, 0))
    assert grid.contains_cell((2, 1))
    np.testing.assert_allclose(grid.cells_to_world([(0, 0), (2, 1)]), [[-0.75, 2.25], [0.25, 2.75]])


@pytest.mark.parametrize('values,width,height,resolution,match', [
    ([0] * 5, 3, 2, 1.0, r'5 values but width x height is 3 x 2 = 6'),
    ([0] * 6, 3, 2, 0.0, r'resolution must be a finite number > 0'),
    ([0] * 6, 3, 2, -1.0, r'resolution must be a finite number > 0'),
    ([0] * 6, 3, 2, math.nan, r'resolution must be a finite number > 0'),
    ([0] * 6, 0, 2, 1.0, r'width and height must be > 0'),
    ([0, 0, 0, 0, 0, 101], 3, 2, 1.0, r'values must be -1 \(unknown\) or 0..100'),
    ([0, 0, 0, 0, 0, -2], 3, 2, 1.0, r'values must be -1 \(unknown\) or 0..100'),
])
def test_malformed_grids_are_invalid_maps(values, width, height, resolution, match) -> None:
    with pytest.raises(InvalidMap, match=match):
        OccupancyGrid.from_row_major(values, width, height, resolution)


def test_far_points_map_to_cells_outside_without_overflow() -> None:
    """Issue 16 D1: (x - origin) / resolution overflowed to inf and floor(inf) raised
    OverflowError; any float, however large, maps to a cell outside the map."""
    grid = OccupancyGrid(np.zeros((4, 5), dtype=np.int8), 0.01, (-2.0, 3.0))
    for x, y in [(1.7e308, 3.01), (-1.7e308, 3.01), (-1.99, math.inf), (math.nan, 3.01),
                 (-1.99, -1.7e308), (1e300, 1e300)]:
        assert not grid.contains_cell(grid.world_to_cell(x, y)), (x, y)
    assert grid.world_to_cell(-1.995, 3.035) == (0, 3)


@pytest.mark.parametrize('origin,resolution,match', [
    ((-1.7e308, 0.0), 1.0, r'map x extent .* lies beyond the ±1e\+12 m'),
    ((0.0, 9e11), 1e11, r'map y extent \[9e\+11, 1.3e\+12\] m lies beyond'),
    ((0.0, 5e11), 1e-6, r'map resolution 1e-06 m is too fine for coordinates near 5e\+11 m'),
])
def test_maps_beyond_float_precision_are_invalid(origin, resolution, match) -> None:
    with pytest.raises(InvalidMap, match=match):
        OccupancyGrid(np.zeros((4, 4), dtype=np.int8), resolution, origin)


def test_non_finite_origin_is_an_invalid_map() -> None:
    with pytest.raises(InvalidMap, match='origin must be two finite numbers'):
        OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 1.0, (math.nan, 0.0))


def test_lethal_threshold_and_unknown_cells() -> None:
    grid = OccupancyGrid(np.array([[0, 64, 65, 100, -1]], dtype=np.int8), 1.0)
    np.testing.assert_array_equal(grid.lethal(), [[False, False, True, True, True]])
    np.testing.assert_array_equal(grid.lethal(allow_unknown=True),
                                  [[False, False, True, True, False]])
    np.testing.assert_array_equal(grid.lethal(occupied_threshold=50),
                                  [[False, True, True, True, True]])


def _brute_force_inflation(lethal: np.ndarray, radius_cells: float) -> np.ndarray:
    """Distance from each cell centre to each lethal cell's square, straight from the definition."""
    height, width = lethal.shape
    cy, cx = np.mgrid[0:height, 0:width] + 0.5
    blocked = lethal.copy()
    for oy, ox in zip(*np.nonzero(lethal)):
        gap_x = np.maximum(np.maximum(ox - cx, cx - (ox + 1)), 0.0)
        gap_y = np.maximum(np.maximum(oy - cy, cy - (oy + 1)), 0.0)
        blocked |= np.hypot(gap_x, gap_y) < radius_cells
    return blocked


def test_inflation_of_one_obstacle_by_hand() -> None:
    lethal = np.zeros((5, 5), dtype=bool)
    lethal[2, 2] = True
    # 4-neighbours' centres are 0.5 cells from the square, diagonal ones sqrt(0.5) = 0.707
    for radius, expected_count in [(0.5, 1), (0.6, 5), (0.75, 9), (1.5, 9), (1.51, 13)]:
        grid = PlanningGrid.from_lethal(lethal, resolution=0.1, robot_radius=radius * 0.1)
        assert grid.blocked.sum() == expected_count, radius
        np.testing.assert_array_equal(grid.lethal, lethal)


@pytest.mark.parametrize('radius_cells', [0.3, 0.8, 1.2, 2.6, 4.0])
def test_inflation_matches_the_definition_on_random_maps(radius_cells: float) -> None:
    rng = np.random.default_rng(int(radius_cells * 10))
    lethal = rng.random((17, 23)) < 0.08
    grid = PlanningGrid.from_lethal(lethal, resolution=0.05, robot_radius=radius_cells * 0.05)
    np.testing.assert_array_equal(grid.blocked, _brute_force_inflation(lethal, radius_cells))


@pytest.mark.parametrize('shape,radius_cells', [((6, 40), 8.0), ((1, 30), 3.7), ((25, 1), 2.2),
                                                ((9, 11), 40.0), ((13, 17), 6.5)])
def test_inflation_radius_larger_than_the_map(shape, radius_cells: float) -> None:
    """Issue 16 D3: a radius of more cells than the map has rows or columns (a 40 x 6 map of
    0.05 m with robot_radius 0.4 m crashed the old per-offset inflation)."""
    rng = np.random.default_rng(int(radius_cells * 10) + shape[0])
    lethal = rng.random(shape) < 0.03
    lethal.flat[int(rng.integers(0, lethal.size))] = True
    grid = PlanningGrid.from_lethal(lethal, resolution=0.05, robot_radius=radius_cells * 0.05)
    np.testing.assert_array_equal(grid.blocked, _brute_force_inflation(lethal, radius_cells))
    np.testing.assert_array_equal(grid.free_mask, (~grid.blocked).ravel())


def test_inflation_at_the_exact_boundary_radius() -> None:
    """A centre exactly robot_radius from a lethal square is free: the semantics of the mission's
    clearance (distance >= robot_radius), with the same 1e-9 cell tolerance as before."""
    lethal = np.zeros((9, 9), dtype=bool)
    lethal[4, 4] = True
    for radius, count in [(1.5, 9), (1.5 + 2e-9, 13), (math.hypot(1.5, 0.5), 13),
                          (math.hypot(1.5, 0.5) + 2e-9, 21), (2.5, 25), (2.5 + 2e-9, 29)]:
        assert PlanningGrid.from_lethal(lethal, robot_radius=radius).blocked.sum() == count, radius


def test_inflation_is_independent_of_the_radius_in_cells() -> None:
    """Issue 16 D4: 900 cells of radius around one obstacle on 1000 x 1000 cells (robot_radius
    0.9 m at 1 mm) is two passes over the map, not a loop over the 900^2 offsets; every cell
    whose centre is within 900 cells of the obstacle's square is blocked."""
    data = np.zeros((1000, 1000), dtype=np.int8)
    data[500, 500] = OCCUPIED
    grid = PlanningGrid(OccupancyGrid(data, 0.001), robot_radius=0.9)
    iy, ix = np.mgrid[0:1000, 0:1000]
    gap = np.hypot(np.maximum(np.abs(ix - 500) - 0.5, 0), np.maximum(np.abs(iy - 500) - 0.5, 0))
    np.testing.assert_array_equal(grid.blocked, gap < 900 - 1e-9)


def test_map_preparation_runs_under_the_budget() -> None:
    """Inflation and region labelling stop with TIMEOUT when the budget is spent or the stop
    callable says so; nothing half-built is kept."""
    data = np.zeros((600, 700), dtype=np.int8)
    data[::20, ::15] = OCCUPIED
    occupancy = OccupancyGrid(data, 0.05)
    with pytest.raises(PlannerTimedOut, match='inflating the map by robot_radius ran out of time'):
        PlanningGrid(occupancy, robot_radius=0.3, budget=Budget(time_limit=0.0))
    with pytest.raises(PlannerTimedOut, match='inflating the map by robot_radius was stopped'):
        PlanningGrid(occupancy, robot_radius=0.3, budget=Budget(should_stop=lambda: True))
    grid = PlanningGrid(occupancy, robot_radius=0.3)
    with pytest.raises(PlannerTimedOut, match='labelling the connected regions'):
        grid.prepare(Budget(should_stop=lambda: True))
    grid.prepare(Budget(time_limit=60.0))
    assert grid.components.max() >= 0


def test_region_labels_are_numbered_in_row_major_order() -> None:
    """Region k is the k-th region met scanning rows from the bottom (as a BFS from each unseen
    free cell in that order numbers them); 8-neighbours across a blocked corner are separate."""
    lethal = np.array([[0, 1, 0, 1],
                       [1, 0, 1, 0],
                       [0, 0, 1, 0]], dtype=bool)
    labels = PlanningGrid.from_lethal(lethal).components
    np.testing.assert_array_equal(labels, [[0, -1, 1, -1],
                                           [-1, 2, -1, 3],
                                           [2, 2, -1, 3]])


def test_planning_grid_rejects_bad_settings() -> None:
    occupancy = OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 1.0)
    with pytest.raises(InvalidMap, match='robot_radius must be a finite number >= 0'):
        PlanningGrid(occupancy, robot_radius=-0.1)
    with pytest.raises(InvalidMap, match='robot_radius must be a finite number >= 0'):
        PlanningGrid(occupancy, robot_radius=math.nan)
    with pytest.raises(InvalidMap, match='occupied_threshold must be in 1..100'):
        PlanningGrid(occupancy, occupied_threshold=0)


def test_connectivity_matches_networkx() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        lethal = rng.random((12, 15)) < rng.uniform(0.2, 0.45)
        grid = PlanningGrid.from_lethal(lethal)
        graph = networkx_grid(grid.blocked)
        nodes = list(graph.nodes)
        for _pair in range(10):
            a, b = (nodes[i] for i in rng.integers(0, len(nodes), 2))
            assert grid.connected(a, b) == nx.has_path(graph, a, b)


def test_diagonal_gap_between_two_obstacles_does_not_connect() -> None:
    lethal = np.array([[0, 1],
                       [1, 0]], dtype=bool)
    grid = PlanningGrid.from_lethal(lethal)
    assert not grid.connected((0, 0), (1, 1))


def test_octile_distance_and_path_length() -> None:
    assert octile_distance((0, 0), (3, 1)) == pytest.approx(2 + math.sqrt(2))
    assert octile_distance((5, 5), (5, 5)) == 0.0
    cells = np.array([(0, 0), (1, 1), (2, 1), (2, 2), (1, 3)])
    assert path_length(cells) == pytest.approx(2 + 2 * math.sqrt(2))
    assert path_length(cells[:1]) == 0.0


def test_from_lethal_values() -> None:
    grid = PlanningGrid.from_lethal(np.array([[True, False]]))
    np.testing.assert_array_equal(grid.occupancy.data, [[OCCUPIED, FREE]])
    assert grid.is_free((1, 0)) and not grid.is_free((0, 0)) and not grid.is_free((2, 0))
