"""Planar pose and map helpers shared by the nodes, the cores and the report (no rclpy here).

Headings follow REP-103: counter-clockwise from x about z, in radians. ``MAX_COORDINATE`` is the
largest position magnitude any wmr node accepts: a finite but huge coordinate (1.7e308) makes
distances overflow to infinity, so every input that carries a position (goals, waypoints,
odometry, the robot's initial pose, the mission's start) is checked against it.
:func:`checked_grid` is the one check of a static map handed to a core that keeps it (the
world's lidar and contact detector, the planner's obstacle layer); :class:`RowMajorCells` the
one statement of the cell layout every map type shares. :func:`scan_points` turns a
LaserScan's ranges into points in the scan's frame (the collision monitor's, and tf's
``wmr_common.ros_tf.scan_points_in``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ['MAX_COORDINATE', 'RowMajorCells', 'checked_grid', 'position_problem',
           'quaternion_z_w', 'scan_points', 'yaw_from_quaternion', 'yaw_of', 'yaw_quaternion']

MAX_COORDINATE = 1e6  # [m] |x|, |y| beyond this are refused: 1000 km is no wheeled-robot map


def yaw_from_quaternion(x: Any, y: Any, z: Any, w: Any) -> Any:
    """Heading [rad] (rotation about z) of a unit quaternion, in (-pi, pi]; numpy arrays too."""
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_of(quaternion: Any) -> float:
    """Heading [rad] of a geometry_msgs/Quaternion (anything with x, y, z, w)."""
    q = quaternion
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_z_w(yaw: float) -> tuple[float, float]:
    """(z, w) of the unit quaternion of a rotation by ``yaw`` [rad] about z (x = y = 0)."""
    return math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation by ``yaw`` [rad] about z (REP-103)."""
    z, w = quaternion_z_w(yaw)
    return 0.0, 0.0, z, w


def position_problem(*coordinates: float) -> str | None:
    """Why a position [m] cannot be used (not finite, or beyond MAX_COORDINATE), else None."""
    for value in coordinates:
        if not math.isfinite(value):
            return f'{value} is not finite'
        if abs(value) > MAX_COORDINATE:
            return f'{value:g} m is beyond the {MAX_COORDINATE:g} m limit'
    return None


def scan_points(ranges: np.ndarray, angle_min: float, angle_increment: float,
                range_min: float, range_max: float) -> np.ndarray:
    """(n, 2) [m] points in the scan's frame of the returns in [range_min, range_max] (the
    real measurements of REP-117; inf, -inf and NaN are dropped)."""
    ranges = np.asarray(ranges, dtype=float).reshape(-1)
    angles = angle_min + np.arange(len(ranges)) * angle_increment
    valid = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)
    return np.column_stack((ranges[valid] * np.cos(angles[valid]),
                            ranges[valid] * np.sin(angles[valid])))


def checked_grid(cells: Any, resolution: float, origin: tuple[float, float], name: str
                 ) -> tuple[np.ndarray, float, tuple[float, float]]:
    """A static map's cells, resolution and origin, checked: (read-only contiguous bool
    (height, width) copy or view, resolution [m/cell] as a float, origin [m] as two floats).

    Raises:
        ValueError: the cells (``name`` in the message) are not a non-empty 2-D grid, the
            resolution is not a finite number > 0, or the origin is not two finite numbers.
    """
    cells = np.ascontiguousarray(cells, dtype=np.bool_)
    if cells.ndim != 2 or 0 in cells.shape:
        raise ValueError(f'{name} must be a non-empty 2-D grid, got shape {cells.shape}')
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f'resolution must be a finite number > 0 m, got {resolution}')
    if len(origin) != 2 or not all(math.isfinite(float(v)) for v in origin):
        raise ValueError(f'origin must be two finite numbers [m], got {origin}')
    cells.setflags(write=False)
    return cells, float(resolution), (float(origin[0]), float(origin[1]))


class RowMajorCells:
    """A map whose ``data`` is ``data[iy, ix]``, (height, width), row 0 at the bottom: the
    nav_msgs/OccupancyGrid layout (``index = iy * width + ix``). A mixin for the map types (the
    planner's grid, the report's map): its width and height are the array's."""

    data: np.ndarray

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])
