"""wmr_sim.transforms: the odom -> base_link transform of a pose, checked with scipy's rotations.

(``Transform`` is ``wmr_common.tf_buffer``'s, ``yaw_quaternion`` ``wmr_common.geometry``'s.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wmr_common.geometry import yaw_quaternion
from wmr_common.tf_buffer import Transform
from wmr_sim.report import yaw_from_quaternion
from wmr_sim.transforms import identity_transform, pose_transform


@pytest.mark.unit
def test_quarter_turn_by_hand():
    # yaw pi/2: q = (0, 0, sin(pi/4), cos(pi/4)) = (0, 0, 0.7071..., 0.7071...)
    transform = pose_transform((1.0, 2.0, math.pi / 2))
    assert transform == Transform('odom', 'base_link', (1.0, 2.0, 0.0),
                                  (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)))


@pytest.mark.parametrize('pose', [(0.0, 0.0, 0.0), (3.0, -1.5, 0.7), (-2.0, 4.0, -2.9),
                                  (10.0, 10.0, math.pi)])
@pytest.mark.unit
def test_a_point_on_the_robot_lands_where_the_pose_puts_it(pose):
    # REP-105: a point p in base_link is R p + t in odom; 1 m ahead of the robot is
    # (x + cos(theta), y + sin(theta)) by hand; scipy applies the quaternion independently
    transform = pose_transform(pose)
    ahead = Rotation.from_quat(transform.rotation).apply([1.0, 0.0, 0.0]) + \
        np.array(transform.translation)
    x, y, theta = pose
    assert ahead == pytest.approx([x + math.cos(theta), y + math.sin(theta), 0.0], abs=1e-12)
    assert math.isclose(np.linalg.norm(transform.rotation), 1.0)


@pytest.mark.unit
@pytest.mark.parametrize('yaw', np.linspace(-math.pi + 1e-9, math.pi, 9))
def test_yaw_round_trips_through_the_quaternion(yaw):
    assert float(yaw_from_quaternion(*yaw_quaternion(yaw))) == pytest.approx(yaw, abs=1e-12)
    assert Rotation.from_quat(yaw_quaternion(yaw)).as_euler('xyz')[2] == \
        pytest.approx(yaw, abs=1e-12)


@pytest.mark.unit
def test_frames_follow_the_parameters_and_map_to_odom_is_the_identity():
    assert pose_transform((0.0, 0.0, 0.0), 'r1/odom', 'r1/base_link').parent_frame == 'r1/odom'
    identity = identity_transform()
    assert (identity.parent_frame, identity.child_frame) == ('map', 'odom')
    assert Rotation.from_quat(identity.rotation).apply([1.0, 2.0, 3.0]) == \
        pytest.approx([1.0, 2.0, 3.0])


@pytest.mark.unit
def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='pose must be finite'):
        pose_transform((math.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match="got 'odom' twice"):
        pose_transform((0.0, 0.0, 0.0), 'odom', 'odom')
    with pytest.raises(ValueError, match='must not be empty'):
        identity_transform('', 'odom')


@pytest.mark.slow
def test_the_cores_import_without_rclpy():
    import subprocess
    import sys

    code = ("import sys; sys.modules['rclpy'] = None\n"
            "import wmr_sim.transforms, wmr_sim.speed_limiter, wmr_sim.command_timeout\n"
            "import wmr_sim.kinematics\n")
    completed = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
