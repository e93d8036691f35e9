"""wmr_sim.contact: clearances and contact records, against distances worked out by hand
(and shapely's point-polygon distance on a random map)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from wmr_sim.contact import ContactDetector, distance_to_cells, distance_to_discs

# 1 m cells, origin (0, 0); one occupied cell, the square [5, 6] x [5, 6]
ONE_CELL = np.zeros((10, 10), dtype=bool)
ONE_CELL[5, 5] = True


@pytest.mark.parametrize('point,distance,nearest', [
    ((3.5, 5.5), 1.5, (5.0, 5.5)),  # facing its left side
    ((5.5, 8.0), 2.0, (5.5, 6.0)),  # above it
    ((7.0, 7.0), math.sqrt(2.0), (6.0, 6.0)),  # diagonally off its top-right corner
    ((4.0, 3.0), math.hypot(1.0, 2.0), (5.0, 5.0)),  # off its bottom-left corner
    ((5.3, 5.9), 0.0, (5.3, 5.9)),  # inside
    ((6.0, 5.2), 0.0, (6.0, 5.2)),  # on its edge
])
@pytest.mark.unit
def test_point_to_square_distances(point, distance, nearest):
    found = distance_to_cells(*point, ONE_CELL, 1.0, (0.0, 0.0), reach=5.0)
    assert found.distance == pytest.approx(distance)
    assert found.cell == (5, 5)
    assert found.point == pytest.approx(nearest)


@pytest.mark.unit
def test_cells_beyond_reach_and_outside_the_map_are_not_found():
    assert distance_to_cells(0.5, 5.5, ONE_CELL, 1.0, (0.0, 0.0), reach=4.4).distance == math.inf
    assert distance_to_cells(0.5, 5.5, ONE_CELL, 1.0, (0.0, 0.0), reach=4.5).distance == \
        pytest.approx(4.5)  # exactly at reach counts
    assert distance_to_cells(-30.0, 5.5, ONE_CELL, 1.0, (0.0, 0.0), reach=2.0).cell is None


@pytest.mark.unit
def test_resolution_and_origin_scale_the_distances():
    # the same cell at 0.25 m resolution with origin (-1, 2): [0.25, 0.5] x [3.25, 3.5]
    found = distance_to_cells(0.25 - 0.1, 3.5 + 0.2, ONE_CELL, 0.25, (-1.0, 2.0), reach=1.0)
    assert found.distance == pytest.approx(math.hypot(0.1, 0.2))
    assert found.point == pytest.approx((0.25, 3.5))


@pytest.mark.unit
def test_distances_match_shapely_on_a_random_map():
    rng = np.random.default_rng(4)
    blocked = rng.random((30, 40)) < 0.05
    resolution, origin = 0.2, (-3.0, 1.0)
    squares = shapely.union_all([box(origin[0] + ix * resolution, origin[1] + iy * resolution,
                                     origin[0] + (ix + 1) * resolution,
                                     origin[1] + (iy + 1) * resolution)
                                 for iy, ix in zip(*np.nonzero(blocked))])
    for _ in range(300):
        x, y = rng.uniform(-4.0, 6.0), rng.uniform(0.0, 8.0)
        expected = Point(x, y).distance(squares)
        found = distance_to_cells(x, y, blocked, resolution, origin, reach=20.0)
        assert found.distance == pytest.approx(expected, abs=1e-12)


@pytest.mark.unit
def test_disc_distances():
    discs = np.array([[10.0, 10.0, 1.0], [0.0, 0.0, 0.5]])
    # 1.5 from the first centre (0.5 outside it); 5 from the second (4.5 outside)
    np.testing.assert_allclose(distance_to_discs(10.0, 11.5, discs),
                               [0.5, math.hypot(10.0, 11.5) - 0.5])
    np.testing.assert_allclose(distance_to_discs(3.0, 4.0, discs[1:]), [4.5])
    np.testing.assert_allclose(distance_to_discs(0.1, 0.0, discs[1:]), [-0.4])  # inside


@pytest.mark.unit
def test_clearances_subtract_the_robot_radius():
    detector = ContactDetector(ONE_CELL, 1.0, robot_radius=0.3, reach=3.0)
    static, dynamic = detector.clearances(3.5, 5.5, np.array([[3.5, 8.0, 1.0]]))
    assert static == pytest.approx(1.5 - 0.3)
    np.testing.assert_allclose(dynamic, [2.5 - 1.0 - 0.3])
    static, dynamic = detector.clearances(0.5, 0.5)
    assert static == math.inf and dynamic.shape == (0,)  # nothing within reach


@pytest.mark.unit
def test_the_robot_disc_touches_a_corner_only_within_its_radius():
    detector = ContactDetector(ONE_CELL, 1.0, robot_radius=0.3)
    # off the top-right corner (6, 6) by (0.25, 0.25): 0.354 m > 0.3 m, though the robot's
    # bounding box overlaps the cell
    assert detector.update(0.0, 6.25, 6.25) == []
    # by (0.2, 0.2): 0.283 m < 0.3 m: contact
    begun = detector.update(0.1, 6.2, 6.2)
    assert len(begun) == 1
    contact = begun[0]
    assert (contact.time, contact.x, contact.y, contact.kind, contact.obstacle) == \
        (0.1, 6.2, 6.2, 'static', (5, 5))
    assert contact.point == pytest.approx((6.0, 6.0))
    assert contact.clearance == pytest.approx(math.hypot(0.2, 0.2) - 0.3)
    assert 'touches map cell (5, 5) at (6.000, 6.000) m' in contact.describe()


@pytest.mark.unit
def test_a_contact_is_counted_once_from_its_start_to_its_end():
    empty = np.zeros((4, 4), dtype=bool)
    detector = ContactDetector(empty, 1.0, origin=(100.0, 100.0), robot_radius=0.3)
    disc = np.array([[10.0, 10.0, 1.0]])
    # the robot (radius 0.3 m) touches the disc (edge at x = 9) while x >= 8.7: every x of
    # this track, wobbling in and out of deeper overlap, is one contact
    for step, x in enumerate([8.7, 9.2, 9.35, 8.9, 9.7, 9.4, 8.75, 9.6, 9.0]):
        detector.update(0.1 * step, x, 10.0, disc, indices=[7])
    assert (detector.count, detector.in_contact) == (1, True)
    detector.update(1.0, 8.0, 10.0, disc, indices=[7])
    assert (detector.count, detector.in_contact) == (1, False)
    far = ContactDetector(empty, 1.0, origin=(100.0, 100.0))
    for step, x in enumerate([8.0, 8.8, 8.5, 8.9, 8.6, 8.75]):
        far.update(0.1 * step, x, 10.0, disc, indices=[7])
    # in contact at 8.8, out at 8.5, in at 8.9, out at 8.6, in at 8.75: three contacts
    assert far.count == 3
    assert [c.obstacle for c in far.contacts] == [7, 7, 7]
    assert [c.x for c in far.contacts] == [8.8, 8.9, 8.75]
    first = far.contacts[0]
    assert first.kind == 'dynamic' and first.point == pytest.approx((9.0, 10.0))
    assert first.clearance == pytest.approx(1.2 - 1.0 - 0.3)


@pytest.mark.unit
def test_touching_two_things_at_once_records_both():
    detector = ContactDetector(ONE_CELL, 1.0, robot_radius=0.3)
    begun = detector.update(2.0, 4.8, 5.5, np.array([[4.0, 5.5, 0.6]]), indices=[3])
    assert sorted(c.kind for c in begun) == ['dynamic', 'static']
    assert detector.count == 2


@pytest.mark.unit
def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='robot_radius must be a finite number > 0'):
        ContactDetector(ONE_CELL, 1.0, robot_radius=0.0)
    with pytest.raises(ValueError, match='reach must be finite and >= robot_radius'):
        ContactDetector(ONE_CELL, 1.0, robot_radius=0.5, reach=0.4)
    detector = ContactDetector(ONE_CELL, 1.0)
    with pytest.raises(ValueError, match='time and position must be finite'):
        detector.update(0.0, math.nan, 1.0)
    with pytest.raises(ValueError, match='2 indices for 1 discs'):
        detector.update(0.0, 1.0, 1.0, np.array([[0.0, 0.0, 1.0]]), indices=[1, 2])


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_sim.contact\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
