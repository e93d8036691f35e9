"""The driven path against the continuous shortest path (issue 11's any-angle target).

The oracle is independent of wmr_planner.smoothing: a visibility graph over the convex corners
of the blocked cells (grid points where exactly one of the four cells around is blocked,
outside the map counted as blocked), each moved 1e-7 m away from its cell, plus start and
goal; an edge is kept when the closed segment meets no closed blocked square (separating-axis
test, numpy), so a path may neither touch an obstacle nor squeeze between two cells that only
share a corner; networkx's Dijkstra gives the shortest length. With robot_radius 0 that is the
continuous shortest path the planner's smoothed plan should approach.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import thesis_scenario
from wmr_planner.planning import plan_path
from wmr_planner.smoothing import polyline_length

pytestmark = pytest.mark.unit

OFFSET = 1e-7  # [m]


def segment_meets_boxes(p, q, x0, y0, x1, y1) -> bool:
    """Whether the closed segment p-q meets any closed box (separating axis theorem)."""
    (px, py), (qx, qy) = p, q
    apart = (max(px, qx) < x0) | (min(px, qx) > x1) | (max(py, qy) < y0) | (min(py, qy) > y1)
    nx_, ny_ = py - qy, qx - px  # the segment's normal
    sides = [nx_ * (x - px) + ny_ * (y - py) for x, y in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))]
    apart |= (sides[0] > 0) & (sides[1] > 0) & (sides[2] > 0) & (sides[3] > 0)
    apart |= (sides[0] < 0) & (sides[1] < 0) & (sides[2] < 0) & (sides[3] < 0)
    return bool((~apart).any())


def continuous_shortest_length(grid: PlanningGrid, start, goal) -> float:
    blocked = grid.blocked
    height, width = blocked.shape
    resolution, (ox, oy) = grid.resolution, grid.occupancy.origin
    iy, ix = np.nonzero(blocked)
    x0, y0 = ox + ix * resolution, oy + iy * resolution
    x1, y1 = x0 + resolution, y0 + resolution
    padded = np.ones((height + 2, width + 2), dtype=bool)
    padded[1:-1, 1:-1] = blocked
    points = [tuple(start), tuple(goal)]
    for gy in range(1, height):
        for gx in range(1, width):
            # the cells around grid point (gx, gy): lower left, lower right, upper left, upper right
            around = [padded[gy, gx], padded[gy, gx + 1], padded[gy + 1, gx],
                      padded[gy + 1, gx + 1]]
            if sum(around) == 1:
                k = around.index(True)
                away_x = -1 if k in (1, 3) else 1
                away_y = -1 if k in (2, 3) else 1
                points.append((ox + gx * resolution + away_x * OFFSET,
                               oy + gy * resolution + away_y * OFFSET))
    graph = nx.Graph()
    graph.add_nodes_from(range(len(points)))
    for i, p in enumerate(points):
        for j in range(i + 1, len(points)):
            if not segment_meets_boxes(p, points[j], x0, y0, x1, y1):
                graph.add_edge(i, j, weight=math.dist(p, points[j]))
    return nx.dijkstra_path_length(graph, 0, 1)


def test_oracle_by_hand() -> None:
    """One 2 x 2 m block in a 6 x 5 m map: around its corner, or straight past it."""
    lethal = np.zeros((5, 6), dtype=bool)
    lethal[1:3, 2:4] = True  # the square [2, 4] x [1, 3]
    grid = PlanningGrid.from_lethal(lethal)
    assert continuous_shortest_length(grid, (0.5, 0.5), (5.5, 0.5)) == pytest.approx(5.0)
    around = math.dist((0.5, 2.0), (2.0, 3.0)) + 2.0 + math.dist((4.0, 3.0), (5.5, 2.0))
    assert continuous_shortest_length(grid, (0.5, 2.0), (5.5, 2.0)) == pytest.approx(around)
    # two cells touching at one corner do not let a path through that corner
    pinch = PlanningGrid.from_lethal(np.array([[0, 1], [1, 0]], dtype=bool))
    with pytest.raises(nx.NetworkXNoPath):
        continuous_shortest_length(pinch, (0.5, 0.5), (1.5, 1.5))


@pytest.mark.parametrize('planner', ['astar', 'aco'])
def test_driven_path_within_one_percent_of_the_continuous_shortest(planner: str) -> None:
    """Thesis maps (1..10 circles x map seeds 1..3), robot_radius 0: the smoothed plan is never
    shorter than the continuous optimum (a sanity check of both) and within 1 % on average."""
    ratios = []
    for obstacles in range(1, 11):
        for seed in (1, 2, 3):
            grid = PlanningGrid(thesis_scenario(obstacles, seed).occupancy, robot_radius=0.0)
            optimum = continuous_shortest_length(grid, (1.0, 1.0), (20.0, 20.0))
            plan = plan_path(grid, (1.0, 1.0), (20.0, 20.0), planner=planner, seed=seed)
            assert plan.length == pytest.approx(polyline_length(plan.points))
            ratios.append(plan.length / optimum)
    assert min(ratios) >= 1.0 - 1e-6
    assert np.mean(ratios) <= 1.01
    assert max(ratios) <= 1.03
