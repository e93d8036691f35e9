"""wmr_common.geometry and wmr_common.stamps: yaw, quaternions, the coordinate limit, scan
points, stamps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion

from wmr_common.geometry import (
    MAX_COORDINATE,
    RowMajorCells,
    checked_grid,
    position_problem,
    quaternion_z_w,
    scan_points,
    yaw_from_quaternion,
    yaw_of,
    yaw_quaternion,
)
from wmr_common.stamps import NS, seconds, stamp_ns, to_time

pytestmark = pytest.mark.unit


@pytest.mark.parametrize('yaw', [0.0, 0.3, -1.2, math.pi / 2, 3.0, -3.0])
def test_yaw_of_a_rotation_about_z(yaw: float) -> None:
    z, w = quaternion_z_w(yaw)
    assert (z, w) == pytest.approx((math.sin(yaw / 2), math.cos(yaw / 2)))
    assert yaw_of(Quaternion(z=z, w=w)) == pytest.approx(yaw)
    assert float(yaw_from_quaternion(0.0, 0.0, z, w)) == pytest.approx(yaw)
    assert yaw_quaternion(yaw) == (0.0, 0.0, z, w)


def test_yaw_of_a_tilted_quaternion_is_its_heading() -> None:
    """q = q_yaw * q_roll (R = Rz(1.1) Rx(0.4), worked out by hand): the heading is 1.1 rad."""
    roll, yaw = 0.4, 1.1
    x, y = math.sin(roll / 2) * math.cos(yaw / 2), math.sin(roll / 2) * math.sin(yaw / 2)
    z, w = math.cos(roll / 2) * math.sin(yaw / 2), math.cos(roll / 2) * math.cos(yaw / 2)
    assert yaw_of(Quaternion(x=x, y=y, z=z, w=w)) == pytest.approx(yaw)


def test_yaw_from_quaternion_takes_arrays() -> None:
    yaws = np.array([0.0, 0.5, -2.0])
    result = yaw_from_quaternion(np.zeros(3), np.zeros(3), np.sin(yaws / 2), np.cos(yaws / 2))
    assert result == pytest.approx(yaws)


@pytest.mark.parametrize('coordinates,problem', [
    ((0.0, 0.0), None), ((MAX_COORDINATE, -MAX_COORDINATE), None),
    ((1.7e308, 1.7e308), '1.7e+308 m is beyond the 1e+06 m limit'),
    ((0.0, -1.0000001e6), '-1e+06 m is beyond the 1e+06 m limit'),
    ((math.nan, 0.0), 'nan is not finite'), ((0.0, -math.inf), '-inf is not finite'),
])
def test_positions_beyond_the_limit_or_not_finite_are_named(coordinates, problem) -> None:
    assert position_problem(*coordinates) == problem


def test_stamps_round_trip_exactly() -> None:
    for nanoseconds in (0, 1, NS - 1, NS, 123 * NS + 456_789, 2**62):
        stamp = to_time(nanoseconds)
        assert isinstance(stamp, Time) and stamp_ns(stamp) == nanoseconds
    assert seconds(Time(sec=2, nanosec=500_000_000)) == 2.5


def test_checked_grid_is_a_read_only_bool_grid_with_float_geometry() -> None:
    cells, resolution, origin = checked_grid([[0, 1, 0], [2, 0, 0]], 1, (-1, 2), 'blocked')
    assert cells.dtype == np.bool_ and cells.flags.c_contiguous and not cells.flags.writeable
    np.testing.assert_array_equal(cells, [[False, True, False], [True, False, False]])
    assert (resolution, origin) == (1.0, (-1.0, 2.0))
    assert type(resolution) is float and all(type(v) is float for v in origin)


@pytest.mark.parametrize('cells,resolution,origin,match', [
    (np.zeros(4), 1.0, (0.0, 0.0), r'static must be a non-empty 2-D grid, got shape \(4,\)'),
    (np.zeros((0, 3)), 1.0, (0.0, 0.0), 'static must be a non-empty 2-D grid'),
    (np.zeros((2, 2)), 0.0, (0.0, 0.0), 'resolution must be a finite number > 0 m, got 0.0'),
    (np.zeros((2, 2)), math.nan, (0.0, 0.0), 'resolution must be a finite number > 0 m'),
    (np.zeros((2, 2)), 0.5, (0.0, math.inf), 'origin must be two finite numbers'),
    (np.zeros((2, 2)), 0.5, (0.0,), 'origin must be two finite numbers'),
])
def test_checked_grid_refuses_what_no_map_is(cells, resolution, origin, match) -> None:
    with pytest.raises(ValueError, match=match):
        checked_grid(cells, resolution, origin, 'static')


def test_row_major_cells_are_as_wide_as_a_row_and_as_high_as_a_column() -> None:
    class Map(RowMajorCells):
        def __init__(self, data: np.ndarray) -> None:
            self.data = data

    flat = np.arange(6)  # the message layout: index = iy * width + ix, width 3, height 2
    grid = Map(flat.reshape(2, 3))
    assert (grid.width, grid.height) == (3, 2)
    assert grid.data[1, 2] == flat[1 * grid.width + 2]


def test_scan_points_keeps_only_measurements():
    ranges = [1.0, np.inf, -np.inf, np.nan, 0.05, 11.0, 2.0, 10.0]
    points = scan_points(ranges, angle_min=0.0, angle_increment=math.pi / 2, range_min=0.12,
                         range_max=10.0)
    # beam 0 at 0 rad, beam 6 at 3 pi (= pi), beam 7 at 7 pi / 2 (= -pi / 2)
    np.testing.assert_allclose(points, [[1.0, 0.0], [-2.0, 0.0], [0.0, -10.0]], atol=1e-12)
