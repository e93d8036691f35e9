"""wmr_planner.obstacle_layer: Nav2 obstacle-layer marking and clearing from laser scans.

Independent truth: the marked cells are computed here from the scan's end points with
``floor`` and the cleared cells with shapely (the cells each beam segment crosses with a
non-zero length), never with the layer's own traversal.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from wmr_planner.obstacle_layer import CellBounds, ObstacleLayer, ObstacleLayerParams
from wmr_sim.lidar import Lidar, LidarParams

SCANNER = LidarParams(noise_std=0.0)
RESOLUTION = 0.25  # [m]
ORIGIN = (-1.0, -1.0)  # [m]


def walled_map() -> np.ndarray:
    """40 x 40 cells of 0.25 m (10 m square from (-1, -1)) with a wall round the edge."""
    static = np.zeros((40, 40), dtype=bool)
    static[0, :] = static[-1, :] = static[:, 0] = static[:, -1] = True
    return static


def apply(layer: ObstacleLayer, lidar: Lidar, pose, discs=None, params=SCANNER):
    ranges = lidar.scan(pose, discs)
    return ranges, layer.update(pose, ranges, params.angle_min, params.angle_increment,
                                params.range_min, params.range_max)


def cell_of(x: float, y: float) -> tuple[int, int]:
    return (math.floor((x - ORIGIN[0]) / RESOLUTION), math.floor((y - ORIGIN[1]) / RESOLUTION))


def end_points(pose, ranges, params=SCANNER):
    x, y, theta = pose
    angles = theta + params.angles
    return x + ranges * np.cos(angles), y + ranges * np.sin(angles)


def crossed(segment: LineString, shape) -> set[tuple[int, int]]:
    """The cells whose square ``segment`` crosses with a non-zero length (shapely)."""
    height, width = shape
    iy, ix = np.mgrid[0:height, 0:width]
    x0, y0 = ORIGIN[0] + ix.ravel() * RESOLUTION, ORIGIN[1] + iy.ravel() * RESOLUTION
    squares = shapely.box(x0, y0, x0 + RESOLUTION, y0 + RESOLUTION)
    inside = shapely.length(shapely.intersection(segment, squares)) > 1e-12
    return {(int(a), int(b)) for a, b in zip(ix.ravel()[inside], iy.ravel()[inside])}


def overlay_cells(overlay: np.ndarray) -> set[tuple[int, int]]:
    return {(int(ix), int(iy)) for iy, ix in zip(*np.nonzero(overlay))}


LONG = ObstacleLayerParams(obstacle_max_range=20.0, raytrace_max_range=20.0,
                           footprint_clearing=False)


@pytest.mark.unit
def test_marks_are_the_cells_of_the_echoes_off_obstacles():
    static = walled_map()
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, LONG)
    lidar = Lidar(static, RESOLUTION, ORIGIN, SCANNER)
    pose = (2.1, 3.05, 0.3)
    discs = np.array([[5.0, 3.0, 0.6], [1.0, 6.0, 0.35], [2.0, 0.5, 0.3]])
    ranges, update = apply(layer, lidar, pose, discs)
    xs, ys = end_points(pose, ranges)
    # echoes off a disc (not off the wall, which is static): every finite return whose end
    # point lies on a disc's circle
    on_disc = np.zeros(len(ranges), dtype=bool)
    for cx, cy, radius in discs:
        on_disc |= np.abs(np.hypot(xs - cx, ys - cy) - radius) < 1e-9
    assert on_disc.sum() > 40
    expected = {cell_of(x, y) for x, y in zip(xs[on_disc], ys[on_disc])}
    assert overlay_cells(update.overlay) == expected
    assert not (update.overlay & static).any()
    cols = [c[0] for c in expected]
    rows = [c[1] for c in expected]
    assert update.changed == CellBounds(min(cols), min(rows), max(cols), max(rows))
    # the same scan again changes nothing
    _ranges, again = apply(layer, lidar, pose, discs)
    assert again.changed is None


@pytest.mark.unit
def test_an_obstacle_seen_then_gone_is_cleared_where_the_beams_cross():
    static = walled_map()
    params = ObstacleLayerParams(obstacle_max_range=20.0, raytrace_max_range=3.0,
                                 footprint_clearing=False)
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, params)
    lidar = Lidar(static, RESOLUTION, ORIGIN, SCANNER)
    rng = np.random.default_rng(8)
    discs = np.column_stack((rng.uniform(0.0, 8.0, 25), rng.uniform(0.0, 8.0, 25),
                             rng.uniform(0.1, 0.3, 25)))
    discs = discs[np.hypot(discs[:, 0] - 4.0, discs[:, 1] - 4.0) > 1.0]
    _ranges, first = apply(layer, lidar, (4.0, 4.0, 0.0), discs)
    marked = overlay_cells(first.overlay)
    assert len(marked) > 30
    # the obstacles have gone; each scan clears the cells its beams cross up to 3 m
    # (raytrace_max_range), except the cell holding a beam's end
    remaining = marked
    for pose in [(2.5, 5.5, 0.0), (6.0, 2.5, 1.0), (2.0, 2.0, -2.0), (6.0, 6.0, 0.5)]:
        ranges, update = apply(layer, lidar, pose)
        assert np.all(np.isfinite(ranges))  # every wall is within range_max from here
        cleared = set()
        for r, angle in zip(ranges, pose[2] + SCANNER.angles):
            length = min(r, 3.0)
            end = (pose[0] + length * math.cos(angle), pose[1] + length * math.sin(angle))
            cleared |= crossed(LineString([pose[:2], end]), static.shape) - {cell_of(*end)}
        expected = remaining - cleared
        assert overlay_cells(update.overlay) == expected, pose
        if expected != remaining:
            gone = remaining - expected
            cols, rows = [c[0] for c in gone], [c[1] for c in gone]
            assert update.changed == CellBounds(min(cols), min(rows), max(cols), max(rows))
        else:
            assert update.changed is None
        assert len(expected) < len(remaining)  # every one of these scans cleared some
        if remaining is marked:
            assert expected  # the first left some out of its reach
        remaining = expected
    assert not remaining and not layer.overlay.any()  # seen from all round: all cleared


@pytest.mark.unit
def test_static_cells_are_never_cleared_or_marked():
    static = walled_map()
    static[20:23, 25] = True  # a post inside
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, LONG)
    pose = (3.0, 4.0, 0.0)
    # a scan that saw nothing at all (+inf everywhere) clears every beam's whole reach ...
    blind = np.full(SCANNER.beams, np.inf)
    update = layer.update(pose, blind, SCANNER.angle_min, SCANNER.angle_increment,
                          SCANNER.range_min, SCANNER.range_max)
    # ... and one with echoes inside static cells marks none of them
    lidar = Lidar(static, RESOLUTION, ORIGIN, LidarParams(), seed=3)  # 0.01 m noise
    for _ in range(20):
        update = apply(layer, lidar, pose)[1]
    assert np.array_equal(layer.lethal(), static)
    assert not update.overlay.any()


@pytest.mark.unit
def test_noise_off_a_wall_marks_the_free_cells_in_front_only_without_tolerance():
    static = walled_map()
    noisy = LidarParams(noise_std=0.01)
    for tolerance, grows in ((0.0, True), (0.05, False)):
        params = ObstacleLayerParams(obstacle_max_range=20.0, raytrace_max_range=20.0,
                                     static_tolerance=tolerance)
        layer = ObstacleLayer(static, RESOLUTION, ORIGIN, params)
        lidar = Lidar(static, RESOLUTION, ORIGIN, noisy, seed=5)
        apply(layer, lidar, (4.0, 4.0, 0.0), params=noisy)
        marked = overlay_cells(layer.overlay)
        assert bool(marked) is grows, tolerance
        # what noise marks is the ring of free cells along the wall
        assert all(c[0] in (1, 38) or c[1] in (1, 38) for c in marked)


@pytest.mark.unit
def test_range_limits():
    static = walled_map()
    disc = np.array([[0.0, 0.0, 0.3]])
    params = ObstacleLayerParams(footprint_clearing=False)  # Nav2's 2.5 m and 3 m
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, params)
    lidar = Lidar(static, RESOLUTION, ORIGIN, SCANNER)
    apply(layer, lidar, (2.9, 0.0, math.pi), disc)  # 2.6 m to the disc: beyond 2.5 m
    assert not layer.overlay.any()
    apply(layer, lidar, (2.7, 0.0, math.pi), disc)  # 2.4 m: marks
    marked = overlay_cells(layer.overlay)
    # the cells of the disc's face towards the scanner, between x = 0 and x = 0.3
    assert marked and all(cell_of(0.0, 0.0)[0] <= c[0] <= cell_of(0.3, 0.0)[0] for c in marked)
    # the disc is gone; a scan from 3.5 m away clears only up to 3 m: the marks stay
    apply(layer, lidar, (3.55, 0.0, math.pi))
    assert overlay_cells(layer.overlay) == marked
    apply(layer, lidar, (2.0, 0.0, math.pi))  # within 3 m now: cleared
    assert not layer.overlay.any()


@pytest.mark.unit
def test_returns_that_are_not_measurements_are_ignored():
    static = walled_map()
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, ObstacleLayerParams(inf_is_valid=False))
    lidar = Lidar(static, RESOLUTION, ORIGIN, SCANNER)
    apply(layer, lidar, (3.0, 3.0, 0.0), np.array([[4.5, 3.0, 0.3]]))
    marked = overlay_cells(layer.overlay)
    assert marked
    for value in (np.nan, -np.inf, np.inf, 0.05, 11.0):  # inf: not valid here
        ranges = np.full(SCANNER.beams, value)
        update = layer.update((3.0, 3.0, 0.0), ranges, SCANNER.angle_min,
                              SCANNER.angle_increment, SCANNER.range_min, SCANNER.range_max)
        assert overlay_cells(update.overlay) == marked and update.changed is None, value


@pytest.mark.unit
def test_the_footprint_is_cleared():
    static = walled_map()
    layer = ObstacleLayer(static, RESOLUTION, ORIGIN, ObstacleLayerParams(robot_radius=0.3))
    lidar = Lidar(static, RESOLUTION, ORIGIN, SCANNER)
    apply(layer, lidar, (3.0, 3.0, 0.0), np.array([[4.0, 3.0, 0.4]]))
    marked = overlay_cells(layer.overlay)
    assert cell_of(3.6, 3.0) in marked  # the disc's near face, x = 3.6
    # the robot now stands where it saw the disc (which has gone): the cells whose centre
    # is within 0.3 m of it are cleared, though no beam crosses them
    blind = np.full(SCANNER.beams, -np.inf)  # a scan with no usable return
    layer.update((3.7, 3.0, 0.0), blind, SCANNER.angle_min, SCANNER.angle_increment,
                 SCANNER.range_min, SCANNER.range_max)
    for cell in marked:
        centre = (ORIGIN[0] + (cell[0] + 0.5) * RESOLUTION,
                  ORIGIN[1] + (cell[1] + 0.5) * RESOLUTION)
        assert (cell in overlay_cells(layer.overlay)) == (math.dist(centre, (3.7, 3.0)) > 0.3)


@pytest.mark.unit
def test_bounds_grow_inside_the_grid():
    bounds = CellBounds(2, 3, 5, 4)
    assert bounds.grown(3, width=7, height=6) == CellBounds(0, 0, 6, 5)
    grid = np.arange(42).reshape(6, 7)
    assert grid[bounds.slices].shape == (2, 4)


@pytest.mark.unit
def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='obstacle_max_range must be a finite number >= 0'):
        ObstacleLayerParams(obstacle_max_range=-1.0)
    with pytest.raises(ValueError, match='raytrace_min_range .* is above raytrace_max_range'):
        ObstacleLayerParams(raytrace_min_range=4.0)
    layer = ObstacleLayer(walled_map(), RESOLUTION, ORIGIN)
    with pytest.raises(ValueError, match='pose and scan fields must be finite'):
        layer.update((math.nan, 0.0, 0.0), np.zeros(3), 0.0, 0.1, 0.1, 10.0)
    with pytest.raises(ValueError, match='static must be a non-empty 2-D grid'):
        ObstacleLayer(np.zeros(5, dtype=bool), 1.0)


@pytest.mark.unit
def test_one_traversal_kernel_serves_the_lidar_and_the_layer():
    from wmr_planner import obstacle_layer, raytrace
    from wmr_sim import lidar

    assert lidar.cast_ray is raytrace.cast_ray is obstacle_layer.cast_ray


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_planner.obstacle_layer\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.unit
@pytest.mark.parametrize('resolution', [1.0, 0.5])
def test_a_wall_seen_along_its_length_is_not_erased_from_its_far_end(resolution):
    """A robot drives along a wall of discs (the door scenario's, on the thesis map's 1 m
    cells and on 0.5 m cells) scanning as it goes: beams that graze the wall cross the free
    part of cells that hold discs. Nothing moves, so the wall must keep blocking: every
    column of cells that ever held an echo within the marking range keeps a mark, but for a
    lone 0.5 m column (narrower than the 0.6 m robot) between marked ones on 0.5 m cells,
    where a beam through the notch between two discs clears the cell of a flank it barely
    sees. Clearing to 8 m against marking to 6 m (Nav2's semantics) erased whole stretches
    left behind beyond 6 m, and a replan drove to the gap."""
    cells = int(round(24 / resolution)), int(round(10 / resolution))
    static = np.zeros((cells[1], cells[0]), dtype=bool)
    static[0, :] = static[-1, :] = static[:, 0] = static[:, -1] = True
    origin = (0.0, 0.0)
    params = ObstacleLayerParams(obstacle_max_range=6.0, raytrace_max_range=8.0,
                                 footprint_clearing=False)
    layer = ObstacleLayer(static, resolution, origin, params)
    lidar = Lidar(static, resolution, origin, SCANNER)
    discs = np.array([[x, 5.5, 0.6] for x in np.arange(1.5, 23.0, 1.0)])
    echoed = set()
    for x in np.arange(2.0, 20.0, 0.1):
        pose = (float(x), 3.0, 0.0)  # 1.9 m below the wall's face
        ranges = lidar.scan(pose, discs)
        layer.update(pose, ranges, SCANNER.angle_min, SCANNER.angle_increment,
                     SCANNER.range_min, SCANNER.range_max)
        xs, ys = end_points(pose, np.where(np.isfinite(ranges), ranges, 0.0))
        on_disc = np.zeros(len(ranges), dtype=bool)
        for cx, cy, radius in discs:
            on_disc |= np.abs(np.hypot(xs - cx, ys - cy) - radius) < 1e-9
        seen = on_disc & np.isfinite(ranges) & (ranges <= 6.0)
        echoed |= {math.floor(a / resolution) for a in xs[seen]}
    assert len(echoed) >= 18 / resolution
    lost = echoed - {ix for ix, _ in overlay_cells(layer.overlay)}
    assert not any(ix + 1 in lost for ix in lost), sorted(lost)
    assert not lost or resolution < 0.6, sorted(lost)
    assert layer.clearing_reach == pytest.approx(6.0 - math.sqrt(2) * resolution)
