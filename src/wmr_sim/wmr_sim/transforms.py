"""Poses as tf transforms (REP-105): ``odom -> base_link`` from the robot's planar pose.

A transform is plain data (``wmr_common.tf_buffer.Transform``: frame ids, translation [m],
rotation quaternion); the robot node copies it into a geometry_msgs/TransformStamped for
``/tf`` (``wmr_common.ros_tf.transform_message``). REP-105: the transform from ``odom``
(parent) to ``base_link`` (child) is the robot's pose in ``odom``, so a point p in
``base_link`` is R p + t in ``odom``. In the simulator ``map`` and ``odom`` coincide: ``map ->
odom`` is the identity, published once on ``/tf_static``.
"""

from __future__ import annotations

import math

from wmr_common.geometry import yaw_quaternion
from wmr_common.tf_buffer import Transform, check_frames

__all__ = ['identity_transform', 'pose_transform']

Pose = tuple[float, float, float]  # (x [m], y [m], theta [rad]), as wmr_sim.kinematics


def pose_transform(pose: Pose, parent_frame: str = 'odom',
                   child_frame: str = 'base_link') -> Transform:
    """The transform ``parent_frame -> child_frame`` of the robot at ``pose`` in the parent.

    Defaults are diff_drive_controller's ``odom_frame_id`` and ``base_frame_id``.

    Raises:
        ValueError: the pose is not finite, or the frame ids are empty or equal.
    """
    x, y, theta = pose
    if not all(math.isfinite(value) for value in (x, y, theta)):
        raise ValueError(f'pose must be finite, got {pose}')
    check_frames(parent_frame, child_frame)
    return Transform(parent_frame, child_frame, (float(x), float(y), 0.0),
                     yaw_quaternion(theta))


def identity_transform(parent_frame: str = 'map', child_frame: str = 'odom') -> Transform:
    """``parent -> child`` with the frames coinciding (the simulator's ``map -> odom``)."""
    check_frames(parent_frame, child_frame)
    return Transform(parent_frame, child_frame, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
