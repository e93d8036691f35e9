"""wmr_common.tf_buffer: the transform tree in time, against references it does not use.

Expected values are worked out by hand in the comments, or computed independently: poses as 4 x 4
homogeneous matrices composed with numpy (H_a_c = H_a_b @ H_b_c, a lookup ``target <- source``
is inv(H_root_target) @ H_root_source) with rotations from scipy.spatial.transform.Rotation,
and interpolated rotations from scipy's Slerp.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from wmr_common.tf_buffer import (
    ConnectivityError,
    ExtrapolationError,
    FrameLookupError,
    InvalidArgumentError,
    PlanarPose,
    Transform,
    TransformBuffer,
    TransformError,
    compose,
    inverse,
    planar_pose,
    slerp,
    transform_planar_pose,
    transform_point,
    transform_points,
    transform_pose,
)

pytestmark = pytest.mark.unit

S = 1_000_000_000  # [ns] one second


def yaw_q(yaw: float) -> tuple[float, ...]:
    return tuple(Rotation.from_euler('z', yaw).as_quat())  # scipy: (x, y, z, w), as ROS


def tf(parent: str, child: str, xyz=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0), stamp=0):
    return Transform(parent, child, tuple(map(float, xyz)), tuple(map(float, q)), stamp)


def matrix(transform: Transform) -> np.ndarray:
    """The homogeneous 4 x 4 matrix of parent <- child, built with scipy (not the module)."""
    h = np.eye(4)
    h[:3, :3] = Rotation.from_quat(transform.rotation).as_matrix()
    h[:3, 3] = transform.translation
    return h


def assert_same_pose(transform: Transform, expected: np.ndarray, atol: float = 1e-9) -> None:
    np.testing.assert_allclose(matrix(transform), expected, atol=atol)


# the robot's tree: map -> odom (static), odom -> base_link (odometry, dynamic),
# base_link -> laser (static: 0.2 m ahead, 0.1 m up, mounted upside down and turned 0.5 rad)
MAP_ODOM = tf('map', 'odom', (1.0, 2.0, 0.0), yaw_q(0.3))
LASER = tf('base_link', 'laser', (0.2, 0.0, 0.1),
           tuple(Rotation.from_euler('zx', [0.5, math.pi]).as_quat()))


def odom_base(stamp: int, x: float, y: float, yaw: float) -> Transform:
    return tf('odom', 'base_link', (x, y, 0.0), yaw_q(yaw), stamp)


@pytest.fixture
def robot() -> TransformBuffer:
    buffer = TransformBuffer()
    buffer.set_transform(MAP_ODOM, is_static=True)
    buffer.set_transform(LASER, is_static=True)
    for k in range(1, 5):  # 1, 2, 3, 4 s: x = k, y = 0.5 k, yaw = 0.2 k
        assert buffer.set_transform(odom_base(k * S, float(k), 0.5 * k, 0.2 * k))
    return buffer


# --- chains, inverses, siblings -------------------------------------------------------------------

def test_a_chain_of_four_frames_is_the_product_of_its_matrices(robot) -> None:
    result = robot.lookup_transform('map', 'laser', 2 * S)
    assert (result.parent_frame, result.child_frame, result.stamp_ns) == ('map', 'laser', 2 * S)
    expected = matrix(MAP_ODOM) @ matrix(odom_base(2 * S, 2.0, 1.0, 0.4)) @ matrix(LASER)
    assert_same_pose(result, expected)
    # by hand, with no rotation anywhere: map -> odom (1, 2), odom -> base (3, 0), base -> laser
    # (0.2, 0, 0.1): the laser's origin is at (4.2, 2, 0.1) in map
    flat = TransformBuffer()
    flat.set_transform(tf('map', 'odom', (1, 2, 0)), is_static=True)
    flat.set_transform(tf('odom', 'base_link', (3, 0, 0), stamp=S))
    flat.set_transform(tf('base_link', 'laser', (0.2, 0, 0.1)), is_static=True)
    assert flat.lookup_transform('map', 'laser', S).translation == pytest.approx((4.2, 2.0, 0.1))


def test_the_inverse_lookup_is_the_inverse_matrix(robot) -> None:
    forward = robot.lookup_transform('map', 'laser', 2 * S)
    backward = robot.lookup_transform('laser', 'map', 2 * S)
    assert (backward.parent_frame, backward.child_frame) == ('laser', 'map')
    assert_same_pose(backward, np.linalg.inv(matrix(forward)))
    assert_same_pose(compose(forward, backward), np.eye(4))
    assert_same_pose(inverse(forward), matrix(backward))


def test_siblings_are_related_through_their_common_parent() -> None:
    buffer = TransformBuffer()
    buffer.set_transform(tf('base_link', 'left_wheel', (0.0, 0.25, 0.0)), is_static=True)
    buffer.set_transform(tf('base_link', 'right_wheel', (0.0, -0.25, 0.0),
                            Rotation.from_euler('x', 0.7).as_quat()), is_static=True)
    # by hand: the right wheel's origin is 0.5 m to the right of the left wheel's
    result = buffer.lookup_transform('left_wheel', 'right_wheel')
    assert result.translation == pytest.approx((0.0, -0.5, 0.0))
    assert_same_pose(result, np.linalg.inv(matrix(tf('b', 'l', (0, 0.25, 0))))
                     @ matrix(tf('b', 'r', (0, -0.25, 0), Rotation.from_euler('x', 0.7).as_quat())))


def test_a_frame_looked_up_in_itself_is_the_identity(robot) -> None:
    result = robot.lookup_transform('base_link', 'base_link', 0)
    assert result.translation == (0.0, 0.0, 0.0) and result.rotation == (0.0, 0.0, 0.0, 1.0)
    assert result.stamp_ns == 4 * S  # time 0: the frame's latest stamp, as tf2


def test_a_leading_slash_is_stripped(robot) -> None:
    robot.set_transform(tf('/base_link', '/camera', (0.0, 0.0, 0.5)), is_static=True)
    assert 'camera' in robot.frames() and '/camera' not in robot.frames()
    assert robot.lookup_transform('/base_link', 'camera').translation == (0.0, 0.0, 0.5)


# --- interpolation --------------------------------------------------------------------------------

def test_interpolation_midway_is_linear_in_translation_and_slerp_in_rotation() -> None:
    buffer = TransformBuffer()
    buffer.set_transform(odom_base(1 * S, 0.0, 0.0, 0.0))
    buffer.set_transform(odom_base(3 * S, 2.0, 4.0, math.pi / 2))
    # midway (2 s): by hand x = 1, y = 2 and the heading half of pi/2 (slerp about one axis
    # turns at a constant rate); at 1.5 s a quarter of the way
    for stamp, fraction in ((2 * S, 0.5), (3 * S // 2, 0.25)):
        result = buffer.lookup_transform('odom', 'base_link', stamp)
        assert result.stamp_ns == stamp
        assert result.translation == pytest.approx((2.0 * fraction, 4.0 * fraction, 0.0))
        assert planar_pose(result).yaw == pytest.approx(fraction * math.pi / 2)


def test_interpolation_at_the_ends_returns_the_stamps_themselves() -> None:
    buffer = TransformBuffer()
    first, last = odom_base(1 * S, 0.0, 0.0, 0.1), odom_base(3 * S, 2.0, 4.0, 1.2)
    buffer.set_transform(first)
    buffer.set_transform(last)
    assert buffer.lookup_transform('odom', 'base_link', 1 * S) == first
    assert buffer.lookup_transform('odom', 'base_link', 3 * S) == last


def test_slerp_of_general_rotations_matches_scipy() -> None:
    rng = np.random.default_rng(22)
    for _ in range(20):
        ends = Rotation.random(2, random_state=rng)
        fraction = float(rng.uniform())
        expected = Slerp([0.0, 1.0], ends)(fraction)
        ours = Rotation.from_quat(slerp(ends[0].as_quat(), ends[1].as_quat(), fraction))
        assert (ours.inv() * expected).magnitude() == pytest.approx(0.0, abs=1e-9)


def test_interpolated_3d_link_matches_scipy_slerp_and_numpy() -> None:
    ends = Rotation.from_euler('xyz', [[0.1, -0.4, 0.3], [1.0, 0.2, -2.5]])
    buffer = TransformBuffer()
    buffer.set_transform(tf('a', 'b', (1, 2, 3), ends[0].as_quat(), 10 * S))
    buffer.set_transform(tf('a', 'b', (-1, 0, 5), ends[1].as_quat(), 20 * S))
    result = buffer.lookup_transform('a', 'b', 13 * S)  # 30 % of the way
    expected = np.eye(4)
    expected[:3, :3] = Slerp([10.0, 20.0], ends)(13.0).as_matrix()
    expected[:3, 3] = 0.7 * np.array([1, 2, 3]) + 0.3 * np.array([-1, 0, 5])
    assert_same_pose(result, expected)


def test_interpolation_takes_the_short_way_round() -> None:
    # yaw 3.0 rad to -3.0 rad: the short way crosses pi (0.28 rad), midway is pi, not 0
    buffer = TransformBuffer()
    buffer.set_transform(odom_base(0, 0.0, 0.0, 3.0))
    buffer.set_transform(odom_base(2 * S, 0.0, 0.0, -3.0))
    assert abs(planar_pose(buffer.lookup_transform('odom', 'base_link', S)).yaw) == \
        pytest.approx(math.pi)


# --- time 0: the latest common time ---------------------------------------------------------------

def test_time_zero_is_the_latest_time_every_link_of_the_chain_has() -> None:
    buffer = TransformBuffer()
    for k in range(1, 6):  # a localiser: map -> odom at 1..5 s, x = 0.1 k
        buffer.set_transform(tf('map', 'odom', (0.1 * k, 0, 0), stamp=k * S))
    for k in range(1, 8):  # odometry: odom -> base_link at 1..7 s, x = k
        buffer.set_transform(tf('odom', 'base_link', (float(k), 0, 0), stamp=k * S))
    buffer.set_transform(tf('odom', 'imu', stamp=6 * S))
    # map -> base_link: min(5, 7) = 5 s, where x = 0.5 + 5
    result = buffer.lookup_transform('map', 'base_link', 0)
    assert result.stamp_ns == 5 * S == buffer.latest_common_time('map', 'base_link')
    assert result.translation == pytest.approx((5.5, 0.0, 0.0))
    # base_link -> imu meet at odom: map -> odom is not on the way, min(7, 6) = 6 s
    assert buffer.lookup_transform('base_link', 'imu', 0).stamp_ns == 6 * S
    assert buffer.lookup_transform('base_link', 'imu', 0).translation == \
        pytest.approx((-6.0, 0.0, 0.0))


def test_static_links_do_not_count_for_the_latest_common_time(robot) -> None:
    # map -> odom and base_link -> laser are static: only odometry's 4 s counts
    assert robot.lookup_transform('map', 'laser', 0).stamp_ns == 4 * S
    static = TransformBuffer()
    static.set_transform(tf('base_link', 'laser', (0.2, 0, 0), stamp=5 * S), is_static=True)
    result = static.lookup_transform('base_link', 'laser', 0)
    assert result.stamp_ns == 0 and result.translation == (0.2, 0.0, 0.0)


# --- static and dynamic together ------------------------------------------------------------------

def test_a_static_link_holds_at_every_time(robot) -> None:
    # map -> odom was given no time at all; it serves 1.5 s and 3.25 s (odometry interpolated)
    for stamp in (3 * S // 2, 13 * S // 4):
        x = stamp / S
        expected = matrix(MAP_ODOM) @ matrix(odom_base(stamp, x, 0.5 * x, 0.2 * x))
        assert_same_pose(robot.lookup_transform('map', 'base_link', stamp), expected)


def test_a_frame_that_changes_kind_or_parent_starts_over(robot) -> None:
    # odometry becomes static (e.g. a robot parked by the user): old stamps are gone
    robot.set_transform(tf('odom', 'base_link', (9.0, 0, 0)), is_static=True)
    assert robot.lookup_transform('odom', 'base_link', 100 * S).translation == (9.0, 0.0, 0.0)
    # and dynamic again, under a new parent
    robot.set_transform(tf('map', 'base_link', (1.0, 0, 0), stamp=50 * S))
    with pytest.raises(ExtrapolationError):
        robot.lookup_transform('map', 'base_link', 4 * S)
    assert robot.lookup_transform('odom', 'base_link', 50 * S).translation == \
        pytest.approx(tuple(np.linalg.inv(matrix(MAP_ODOM))[:3, :3] @ [1.0, 0, 0]
                            + np.linalg.inv(matrix(MAP_ODOM))[:3, 3]))


# --- errors ---------------------------------------------------------------------------------------

def test_extrapolation_into_the_past_and_the_future_names_the_range(robot) -> None:
    # odometry spans 1 .. 4 s
    with pytest.raises(ExtrapolationError, match=r"into the past: 0\.250000000 s is before the "
                       r"data of 'odom' -> 'base_link', which spans \[1\.000000000 s, "
                       r"4\.000000000 s\]") as past:
        robot.lookup_transform('map', 'laser', S // 4)
    assert "cannot transform 'laser' into 'map' at 0.250000000 s" in str(past.value)
    with pytest.raises(ExtrapolationError, match=r"into the future: 4\.500000000 s is after .* "
                       r"spans \[1\.000000000 s, 4\.000000000 s\]"):
        robot.lookup_transform('laser', 'map', 9 * S // 2)
    assert not robot.can_transform('map', 'laser', 9 * S // 2)
    assert robot.can_transform('map', 'laser', 3 * S)


def test_a_link_with_one_stamp_serves_that_stamp_only() -> None:
    buffer = TransformBuffer()
    buffer.set_transform(tf('odom', 'base_link', (1, 0, 0), stamp=2 * S))
    assert buffer.lookup_transform('odom', 'base_link', 2 * S).translation == (1.0, 0.0, 0.0)
    assert buffer.lookup_transform('odom', 'base_link', 0).stamp_ns == 2 * S
    with pytest.raises(ExtrapolationError, match=r'has data at 2\.000000000 s only, not at '
                                                 r'2\.500000000 s'):
        buffer.lookup_transform('odom', 'base_link', 5 * S // 2)


def test_an_unknown_frame_is_a_lookup_error(robot) -> None:
    with pytest.raises(FrameLookupError, match="target_frame 'world' does not exist") as error:
        robot.lookup_transform('world', 'base_link')
    assert isinstance(error.value, LookupError) and isinstance(error.value, TransformError)
    with pytest.raises(FrameLookupError, match="source_frame 'gps' does not exist .*laser"):
        robot.lookup_transform('map', 'gps')
    assert not robot.can_transform('map', 'gps')


def test_disconnected_trees_are_a_connectivity_error(robot) -> None:
    robot.set_transform(tf('world', 'gps', (5, 5, 0)), is_static=True)
    with pytest.raises(ConnectivityError, match="'gps' and 'laser' are not connected: 'gps' is "
                                                "in the tree of 'world', 'laser' in that of 'map'"):
        robot.lookup_transform('gps', 'laser', 0)
    assert not robot.can_transform('gps', 'laser')


def test_the_cache_keeps_cache_time_before_its_newest_stamp() -> None:
    buffer = TransformBuffer(cache_time=2.0)
    for k in range(11):  # 0..10 s: only 8, 9, 10 s stay (10 - 2 = 8)
        assert buffer.set_transform(tf('odom', 'base_link', (float(k), 0, 0), stamp=k * S))
    with pytest.raises(ExtrapolationError, match=r'spans \[8\.000000000 s, 10\.000000000 s\]'):
        buffer.lookup_transform('odom', 'base_link', 15 * S // 2)
    assert buffer.lookup_transform('odom', 'base_link', 17 * S // 2).translation == \
        pytest.approx((8.5, 0.0, 0.0))
    # older than the cache: ignored (tf2's TF_OLD_DATA); within it, inserted in order
    assert not buffer.set_transform(tf('odom', 'base_link', (7.0, 0, 0), stamp=7 * S))
    assert buffer.set_transform(tf('odom', 'base_link', (0.0, 0, 0), stamp=19 * S // 2))
    assert buffer.lookup_transform('odom', 'base_link', 19 * S // 2).translation[0] == 0.0
    # the same stamp again replaces it
    assert buffer.set_transform(tf('odom', 'base_link', (42.0, 0, 0), stamp=10 * S))
    assert buffer.lookup_transform('odom', 'base_link', 10 * S).translation[0] == 42.0
    with pytest.raises(ValueError, match='cache_time must be a finite number > 0 s'):
        TransformBuffer(cache_time=0.0)


def test_the_default_cache_is_ten_seconds() -> None:
    buffer = TransformBuffer()
    for k in range(0, 31):  # 0..30 s
        buffer.set_transform(tf('odom', 'base_link', stamp=k * S))
    assert buffer.can_transform('odom', 'base_link', 20 * S)
    assert not buffer.can_transform('odom', 'base_link', 20 * S - 1)


@pytest.mark.parametrize('bad,match', [
    (tf('odom', 'base_link', (math.nan, 0, 0)), 'translation .* must be three finite numbers'),
    (tf('odom', 'base_link', (0, math.inf, 0)), 'translation .* must be three finite numbers'),
    (tf('odom', 'base_link', q=(0, 0, math.nan, 1)), 'rotation must be four finite numbers'),
    (tf('odom', 'base_link', q=(0, 0, 0, 0)), 'not a unit quaternion: its norm is 0'),
    (tf('odom', 'base_link', q=(0, 0, 0, 2)), 'not a unit quaternion: its norm is 2'),
    (tf('', 'base_link'), 'frame ids must not be empty'),
    (tf('odom', '/'), 'frame ids must not be empty'),
    (tf('odom', '/odom'), "got 'odom' twice"),
    (tf('odom', 'base_link', stamp=-1), 'must be >= 0 ns'),
])
def test_malformed_transforms_are_refused(bad: Transform, match: str) -> None:
    buffer = TransformBuffer()
    with pytest.raises(InvalidArgumentError, match=match) as error:
        buffer.set_transform(bad)
    assert isinstance(error.value, ValueError)
    assert buffer.frames() == []


def test_a_nearly_unit_quaternion_is_normalised_and_a_loop_is_refused() -> None:
    buffer = TransformBuffer()
    # squared norm 1.004 (within tf2's 0.01): stored as the unit quaternion (0, 0, 0, 1)
    buffer.set_transform(tf('odom', 'base_link', q=(0, 0, 0, math.sqrt(1.004))), is_static=True)
    assert buffer.lookup_transform('odom', 'base_link').rotation == (0.0, 0.0, 0.0, 1.0)
    buffer.set_transform(tf('base_link', 'laser'), is_static=True)
    with pytest.raises(InvalidArgumentError, match="'laser' -> 'odom' would close a loop"):
        buffer.set_transform(tf('laser', 'odom'), is_static=True)
    with pytest.raises(InvalidArgumentError, match='time must be >= 0 ns'):
        buffer.lookup_transform('odom', 'laser', -5)
    with pytest.raises(InvalidArgumentError, match='target_frame must not be empty'):
        buffer.lookup_transform('', 'laser')


def test_clear_forgets_everything(robot) -> None:
    robot.clear()
    assert robot.frames() == []
    with pytest.raises(FrameLookupError):
        robot.lookup_transform('map', 'base_link')


# --- applying transforms --------------------------------------------------------------------------

def test_points_2d_and_3d_against_the_homogeneous_matrix(robot) -> None:
    transform = robot.lookup_transform('map', 'laser', 2 * S)
    rng = np.random.default_rng(7)
    points = rng.uniform(-5.0, 5.0, size=(50, 3))
    expected = (matrix(transform) @ np.column_stack((points, np.ones(50))).T).T[:, :3]
    np.testing.assert_allclose(transform_points(transform, points), expected, atol=1e-9)
    # 2-D points are at z = 0 in the source; x, y of the same product
    flat = points.copy()
    flat[:, 2] = 0.0
    expected_2d = (matrix(transform) @ np.column_stack((flat, np.ones(50))).T).T[:, :2]
    np.testing.assert_allclose(transform_points(transform, points[:, :2]), expected_2d, atol=1e-9)
    assert transform_point(transform, points[0]) == pytest.approx(tuple(expected[0]))
    assert transform_points(transform, np.zeros((0, 2))).shape == (0, 2)
    with pytest.raises(ValueError, match=r'\(n, 2\) or \(n, 3\)'):
        transform_points(transform, np.zeros((3, 4)))


def test_a_planar_pose_by_hand() -> None:
    # odom -> base_link: the robot at (1, 0) facing +y (yaw pi/2); a point 2 m ahead of it and
    # facing its left (yaw pi/2 in base_link) is at (1, 2) in odom facing -x (yaw pi)
    robot = tf('odom', 'base_link', (1, 0, 0), yaw_q(math.pi / 2))
    x, y, yaw = transform_planar_pose(robot, (2.0, 0.0, math.pi / 2))
    assert (x, y) == pytest.approx((1.0, 2.0)) and abs(yaw) == pytest.approx(math.pi)
    # headings wrap into (-pi, pi]: 3.0 + 0.5 = 3.5 rad is 3.5 - 2 pi
    assert transform_planar_pose(tf('a', 'b', q=yaw_q(0.5)), (0.0, 0.0, 3.0))[2] == \
        pytest.approx(3.5 - 2 * math.pi)
    assert planar_pose(robot) == pytest.approx(PlanarPose(1.0, 0.0, math.pi / 2, 0))


def test_a_3d_pose_against_scipy() -> None:
    transform = tf('map', 'camera', (0.5, -1.0, 1.5), Rotation.from_euler('xyz', [0.2, -0.3, 1.0])
                   .as_quat())
    orientation = Rotation.from_euler('xyz', [-1.0, 0.4, 2.0])
    position, rotation = transform_pose(transform, (1.0, 2.0, 3.0), orientation.as_quat())
    expected = matrix(transform) @ np.array([1.0, 2.0, 3.0, 1.0])
    assert position == pytest.approx(tuple(expected[:3]))
    turned = Rotation.from_quat(transform.rotation) * orientation
    assert (Rotation.from_quat(rotation).inv() * turned).magnitude() == pytest.approx(0, abs=1e-9)
    with pytest.raises(InvalidArgumentError, match='not a unit quaternion'):
        transform_pose(transform, (0, 0, 0), (0, 0, 0, 0))
