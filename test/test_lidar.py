"""wmr_sim.lidar: the simulated LaserScan against an independent ray caster.

Independent truth: shapely for the cells (each beam a LineString of length range_max; its
first contact with the union of the blocked cell squares), a projection formula for the discs
(not the quadratic the scanner solves), and closed forms worked out by hand in the comments.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely
from scipy import stats
from shapely.geometry import LineString, Point, box

from wmr_sim.lidar import Lidar, LidarParams, cast_scan

EXACT = LidarParams(noise_std=0.0)


def circle_hit(x, y, angle, cx, cy, radius):
    """Distance along a ray to a circle, by projection: the foot of the perpendicular from
    the centre lies ``along`` ahead, ``across`` to the side; the ray enters the circle
    sqrt(radius^2 - across^2) before the foot."""
    dx, dy = cx - x, cy - y
    along = dx * math.cos(angle) + dy * math.sin(angle)
    across = -dx * math.sin(angle) + dy * math.cos(angle)
    if dx * dx + dy * dy <= radius * radius:
        return 0.0
    if along <= 0.0 or abs(across) > radius:
        return math.inf
    return along - math.sqrt(radius * radius - across * across)


def shapely_scan(blocked, resolution, origin, pose, angles, range_max, discs=()):
    """Ranges: shapely for the cells (nearest point of the beam segment's intersection with
    the union of the squares), the projection formula for the discs."""
    squares = shapely.union_all([
        box(origin[0] + ix * resolution, origin[1] + iy * resolution,
            origin[0] + (ix + 1) * resolution, origin[1] + (iy + 1) * resolution)
        for iy, ix in zip(*np.nonzero(blocked))])
    x, y, theta = pose
    ranges = []
    for angle in angles:
        end = (x + range_max * math.cos(theta + angle), y + range_max * math.sin(theta + angle))
        touched = LineString([(x, y), end]).intersection(squares)
        nearest = math.inf if touched.is_empty else Point(x, y).distance(touched)
        for cx, cy, radius in discs:
            nearest = min(nearest, circle_hit(x, y, theta + angle, cx, cy, radius))
        ranges.append(nearest if nearest <= range_max else math.inf)
    return np.array(ranges)


def crafted_map():
    """A 16 x 12 map of 0.5 m cells, origin (-2, -1): an outer wall with a gap, an L-shaped
    block, a diagonal pinch and a single cell."""
    blocked = np.zeros((12, 16), dtype=bool)
    blocked[0, :] = blocked[-1, :] = True
    blocked[:, 0] = True
    blocked[:, -1] = True
    blocked[5:7, -1] = False  # a gap in the right wall: beams leave the map there
    blocked[3:8, 4] = True
    blocked[7, 4:8] = True  # the L
    blocked[3, 10] = blocked[4, 11] = True  # two cells meeting at a corner
    blocked[9, 12] = True
    return blocked, 0.5, (-2.0, -1.0)


@pytest.mark.parametrize('pose', [(0.4, 0.3, 0.0), (1.1, 1.6, 2.0), (3.75, 0.7, -1.2),
                                  (-1.2, 3.7, 0.7), (2.05, 1.4, math.pi), (3.03, 2.01, 0.0)])
@pytest.mark.unit
def test_ranges_match_shapely_on_a_crafted_map(pose):
    # (poses off the grid's vertices: a beam through a vertex exactly is a tie that shapely's
    # rounding decides either way; test_raytrace checks those cases by hand)
    blocked, resolution, origin = crafted_map()
    lidar = Lidar(blocked, resolution, origin, EXACT)
    expected = shapely_scan(blocked, resolution, origin, pose, EXACT.angles, EXACT.range_max)
    ranges = lidar.scan(pose)
    assert np.all(expected > EXACT.range_min)  # every pose is in free space
    assert np.array_equal(np.isinf(ranges), np.isinf(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ranges[finite], expected[finite], atol=1e-9)
    if pose == (3.03, 2.01, 0.0):
        assert np.isinf(ranges).sum() > 5  # beams leaving through the gap see nothing


@pytest.mark.unit
def test_ranges_with_discs_match_shapely():
    blocked, resolution, origin = crafted_map()
    discs = np.array([[1.5, 3.0, 0.4], [2.5, 0.5, 0.25], [0.2, 1.5, 0.3]])
    rng = np.random.default_rng(5)
    lidar = Lidar(blocked, resolution, origin, EXACT)
    for _ in range(6):
        pose = (rng.uniform(-1.3, 3.3), rng.uniform(-0.3, 0.0), rng.uniform(-math.pi, math.pi))
        expected = shapely_scan(blocked, resolution, origin, pose, EXACT.angles,
                                EXACT.range_max, discs)
        ranges = lidar.scan(pose, discs)
        np.testing.assert_allclose(ranges, expected, atol=1e-9)


@pytest.mark.unit
def test_exact_ranges_at_known_poses():
    # 1 m cells, 20 x 10 map; a wall filling column 15 (x in [15, 16], y in [0, 10])
    blocked = np.zeros((10, 20), dtype=bool)
    blocked[:, 15] = True
    params = LidarParams(noise_std=0.0, range_max=20.0)
    lidar = Lidar(blocked, 1.0, (0.0, 0.0), params)
    ranges = lidar.scan((2.5, 4.5, 0.0))
    assert params.angles[180] == pytest.approx(0.0, abs=1e-12)  # beam 180 looks ahead
    assert ranges[180] == pytest.approx(12.5)
    # +20 degrees: meets x = 15 at y = 4.5 + 12.5 tan(20 deg) = 9.05 < 10, after 12.5 / cos
    assert ranges[200] == pytest.approx(12.5 / math.cos(math.radians(20.0)))
    # +30 degrees: would meet x = 15 at y = 11.7, above the map: nothing there
    assert ranges[210] == math.inf
    assert ranges[0] == math.inf  # behind: the map's left edge is not a wall
    # turned to face +y (theta = pi / 2): the wall is now on the right, beam 90 (-90 degrees)
    ranges = lidar.scan((2.5, 4.5, math.pi / 2))
    assert ranges[90] == pytest.approx(12.5)


@pytest.mark.unit
def test_beams_grazing_a_corner():
    # 1 m cells; the square [5, 6] x [4, 5] has its top-left corner at (5, 5). From (2, 2)
    # facing 45 degrees, beam 180 passes through that corner exactly (touching: a hit at
    # 3 sqrt 2), a beam a microradian lower enters its left face just below the corner, a
    # microradian higher passes above it and sees nothing
    blocked = np.zeros((8, 8), dtype=bool)
    blocked[4, 5] = True
    lidar = Lidar(blocked, 1.0, (0.0, 0.0), EXACT)
    for offset, expected in ((0.0, 3.0 * math.sqrt(2.0)), (-1e-6, 3.0 * math.sqrt(2.0)),
                             (1e-6, math.inf)):
        ranges = lidar.scan((2.0, 2.0, math.pi / 4 + offset))
        assert ranges[180] == pytest.approx(expected, abs=1e-5), offset


@pytest.mark.unit
def test_max_range_returns_are_inf_and_range_max_itself_is_a_measurement():
    blocked = np.zeros((10, 20), dtype=bool)
    blocked[:, 15] = True
    lidar = Lidar(blocked, 1.0, (0.0, 0.0), LidarParams(noise_std=0.0))  # range_max 10 m
    assert lidar.scan((2.5, 4.5, 0.0))[180] == math.inf  # 12.5 m away
    assert lidar.scan((5.0, 4.5, 0.0))[180] == pytest.approx(10.0)  # exactly range_max
    noisy = Lidar(blocked, 1.0, (0.0, 0.0), LidarParams(), seed=2)
    values = np.array([noisy.scan((5.0, 4.5, 0.0))[180] for _ in range(200)])
    assert np.all(np.isfinite(values)) and values.max() <= 10.0  # noise keeps it a measurement


@pytest.mark.unit
def test_a_robot_in_empty_space_sees_nothing_and_one_inside_an_obstacle_sees_minus_inf():
    empty = Lidar(np.zeros((30, 30), dtype=bool), 0.5, (0.0, 0.0))
    assert np.all(empty.scan((7.3, 7.1, 0.4)) == math.inf)
    assert np.all(empty.scan((-50.0, 3.0, 0.0)) == math.inf)  # far outside the map too
    inside = empty.scan((7.3, 7.1, 0.4), np.array([[7.0, 7.0, 1.0]]))
    assert np.all(inside == -math.inf)  # REP-117: closer than range_min
    # 0.05 m from a wall face, under range_min = 0.12 m
    wall = np.zeros((10, 10), dtype=bool)
    wall[:, 5] = True
    ranges = Lidar(wall, 1.0, (0.0, 0.0), EXACT).scan((4.95, 5.5, 0.0))
    assert ranges[180] == -math.inf
    assert ranges[0] == math.inf


@pytest.mark.unit
def test_disc_ranges_in_closed_form():
    lidar = Lidar(np.zeros((4, 4), dtype=bool), 1.0, (100.0, 100.0), EXACT)  # map far away
    disc = np.array([[5.0, 0.0, 1.0]])
    ranges = lidar.scan((0.0, 0.0, 0.0), disc)
    assert ranges[180] == pytest.approx(4.0)  # straight at it: 5 - 1
    # a beam at angle a meets the circle after 5 cos a - sqrt(1 - 25 sin^2 a)
    for beam in (181, 185, 191):
        a = EXACT.angles[beam]
        assert ranges[beam] == pytest.approx(5 * math.cos(a) - math.sqrt(1 - 25 * math.sin(a) ** 2))
    # beyond the tangent (sin a = 1/5, a = 11.54 deg) there is nothing
    assert ranges[192] == math.inf and ranges[168] == math.inf
    assert ranges[90] == math.inf and ranges[0] == math.inf  # sideways and behind
    # a disc beyond range_max is not seen: 10.5 m to its edge
    far = lidar.scan((0.0, 0.0, 0.0), np.array([[11.0, 0.0, 0.5]]))
    assert np.all(far == math.inf)
    # the nearer of a disc and a wall
    wall = np.zeros((4, 20), dtype=bool)
    wall[:, 12] = True  # face at x = 12
    ranges = Lidar(wall, 1.0, (0.0, -2.0), EXACT).scan((0.0, 0.0, 0.0), [[14.0, 0.0, 1.0],
                                                                         [7.0, 0.0, 0.5]])
    assert ranges[180] == pytest.approx(6.5)


@pytest.mark.unit
def test_noise_statistics_and_seed_reproducibility():
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[:, 30] = True  # face at x = 7.5 m (0.25 m cells)
    params = LidarParams()
    truth = Lidar(blocked, 0.25, (0.0, 0.0), LidarParams(noise_std=0.0)).scan((2.5, 5.0, 0.0))
    seen = np.isfinite(truth)
    lidar = Lidar(blocked, 0.25, (0.0, 0.0), params, seed=42)
    residuals = np.array([lidar.scan((2.5, 5.0, 0.0))[seen] - truth[seen] for _ in range(400)])
    samples = residuals.size
    assert samples > 20000
    # mean 0 within 5 standard errors; standard deviation 0.01 m within 5 of its errors
    assert abs(residuals.mean()) < 5 * params.noise_std / math.sqrt(samples)
    assert abs(residuals.std() - params.noise_std) < 5 * params.noise_std / math.sqrt(2 * samples)
    # Gaussian: Kolmogorov-Smirnov against N(0, 0.01)
    assert stats.kstest(residuals.ravel(), 'norm', args=(0.0, params.noise_std)).pvalue > 1e-3
    # independent from beam to beam and from scan to scan
    assert abs(np.corrcoef(residuals[:-1].ravel(), residuals[1:].ravel())[0, 1]) < 0.03
    assert abs(np.corrcoef(residuals[:, :-1].ravel(), residuals[:, 1:].ravel())[0, 1]) < 0.03
    # the same seed gives the same scans; another seed others
    first = Lidar(blocked, 0.25, (0.0, 0.0), params, seed=7)
    second = Lidar(blocked, 0.25, (0.0, 0.0), params, seed=7)
    other = Lidar(blocked, 0.25, (0.0, 0.0), params, seed=8)
    for _ in range(3):
        a, b, c = (s.scan((2.5, 5.0, 0.3)) for s in (first, second, other))
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a[np.isfinite(a)], c[np.isfinite(c)])


@pytest.mark.unit
def test_laserscan_fields():
    params = LidarParams()
    assert (params.beams, params.range_min, params.range_max, params.noise_std) == \
        (360, 0.12, 10.0, 0.01)
    assert params.angle_min == -math.pi
    assert params.angle_max == pytest.approx(math.pi - 2 * math.pi / 360)
    assert params.scan_time == pytest.approx(0.1)
    assert len(params.angles) == 360


@pytest.mark.parametrize('kwargs,match', [
    ({'beams': 0}, 'beams must be an integer >= 1'),
    ({'beams': 2.5}, 'beams must be an integer >= 1'),
    ({'range_min': 5.0, 'range_max': 4.0}, 'need 0 <= range_min < range_max'),
    ({'range_max': math.inf}, 'range_max must be a finite number'),
    ({'noise_std': -0.1}, 'noise_std must be >= 0'),
    ({'angle_increment': 0.0}, 'angle_increment must be > 0'),
    ({'beams': 720}, 'cover more than 2 pi'),
    ({'update_rate': 0.0}, 'update_rate must be > 0'),
])
@pytest.mark.unit
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LidarParams(**kwargs)


@pytest.mark.unit
def test_bad_grids_and_poses_are_refused():
    with pytest.raises(ValueError, match='non-empty 2-D grid'):
        Lidar(np.zeros((0, 3), dtype=bool), 1.0)
    with pytest.raises(ValueError, match='resolution must be a finite number > 0'):
        Lidar(np.zeros((3, 3), dtype=bool), 0.0)
    with pytest.raises(ValueError, match='pose must be finite'):
        cast_scan(np.zeros((3, 3), dtype=bool), 1.0, (0.0, 0.0), (math.nan, 0.0, 0.0),
                  np.zeros(1), 10.0)


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_sim.lidar\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
