"""Differential-drive kinematics (thesis eq. 3.3-3.9), integrated exactly.

Conventions (REP-103): x forward, y left, theta counter-clockwise from the x axis [rad].
V_L, V_R are the wheel rim speeds [m/s]; L is the wheel separation [m].

* body velocity: V = (V_R + V_L) / 2 (eq. 3.5), omega = (V_R - V_L) / L (eq. 3.3), and its
  inverse V_L = V - omega L / 2, V_R = V + omega L / 2 (a cmd_vel twist to wheel speeds);
* the pose follows eq. 3.6/3.9: dx/dt = V cos(theta), dy/dt = V sin(theta), dtheta/dt = omega.

With constant wheel speeds over a step the robot moves on a straight line (V_L = V_R) or on a
circular arc of radius R about the instantaneous centre of curvature (eq. 3.4). The step is
integrated in closed form, so the pose does not depend on the step size. A step is written in
terms of the distances the wheels roll (``left_travel``, ``right_travel`` [m]), which is also how
odometry integrates encoder increments; the chord formula used,

    dx = d * sinc(dtheta / 2) * cos(theta + dtheta / 2)    (d = (d_R + d_L) / 2)

is the exact arc and has no singularity on a straight line.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    'Pose',
    'body_velocity',
    'integrate_arc',
    'integrate_arcs',
    'pose_derivative',
    'step',
    'turning_radius',
    'wheel_speeds',
]

Pose = tuple[float, float, float]  # (x [m], y [m], theta [rad])


def body_velocity(v_left: float, v_right: float, wheel_separation: float) -> tuple[float, float]:
    """(V [m/s], omega [rad/s]) of the robot from the wheel rim speeds (eq. 3.5, 3.3)."""
    return 0.5 * (v_right + v_left), (v_right - v_left) / wheel_separation


def wheel_speeds(linear: float, angular: float,
                 wheel_separation: float) -> tuple[float, float]:
    """(V_L, V_R) [m/s] wheel rim speeds that give the body velocity (V [m/s], omega [rad/s]).

    The inverse of :func:`body_velocity` (eq. 3.5 and 3.3 solved for the wheels): what a
    diff-drive base does with the ``linear.x`` and ``angular.z`` of a cmd_vel twist.
    """
    half_difference = 0.5 * angular * wheel_separation  # (V_R - V_L) / 2, eq. 3.3
    return linear - half_difference, linear + half_difference


def turning_radius(v_left: float, v_right: float, wheel_separation: float) -> float:
    """Signed radius [m] from the axle midpoint to the ICC, positive to the left (eq. 3.4).

    ``inf`` on a straight line; 0 when turning on the spot. Sign convention as REP-103 (the
    thesis's eq. 3.4 has the opposite sign, see docs/thesis-notes.md).
    """
    if v_right == v_left:
        return math.inf
    return 0.5 * wheel_separation * (v_right + v_left) / (v_right - v_left)


def pose_derivative(pose: Pose, v_left: float, v_right: float,
                    wheel_separation: float) -> tuple[float, float, float]:
    """(dx/dt, dy/dt, dtheta/dt) of eq. 3.9."""
    speed, omega = body_velocity(v_left, v_right, wheel_separation)
    return speed * math.cos(pose[2]), speed * math.sin(pose[2]), omega


def _sinc(x: float) -> float:
    """sin(x) / x, 1 at 0."""
    return math.sin(x) / x if abs(x) > 1e-8 else 1.0 - x * x / 6.0


def integrate_arc(pose: Pose, left_travel: float, right_travel: float,
                  wheel_separation: float) -> Pose:
    """Pose after the wheels roll ``left_travel`` and ``right_travel`` [m] at constant speeds.

    Exact: a straight line if the travels are equal, otherwise the arc about the ICC.
    """
    x, y, theta = pose
    distance = 0.5 * (right_travel + left_travel)  # eq. 3.5 times dt
    rotation = (right_travel - left_travel) / wheel_separation  # eq. 3.3 times dt
    chord = distance * _sinc(0.5 * rotation)
    heading = theta + 0.5 * rotation
    return x + chord * math.cos(heading), y + chord * math.sin(heading), theta + rotation


def step(pose: Pose, v_left: float, v_right: float, dt: float, wheel_separation: float) -> Pose:
    """Pose after ``dt`` [s] at constant wheel rim speeds [m/s] (exact)."""
    return integrate_arc(pose, v_left * dt, v_right * dt, wheel_separation)


def integrate_arcs(pose: Pose, left_travel: np.ndarray, right_travel: np.ndarray,
                   wheel_separation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses after each of a sequence of exact arcs, one per pair of wheel travels [m].

    Equivalent to chaining ``integrate_arc``; returns arrays (x, y, theta) of the same length
    as the travels.
    """
    distance = 0.5 * (right_travel + left_travel)
    half_rotation = (0.5 / wheel_separation) * (right_travel - left_travel)
    theta = pose[2] + 2.0 * np.cumsum(half_rotation)
    heading = theta - half_rotation  # direction of the chord: mid-arc heading
    sinc = np.divide(np.sin(half_rotation), half_rotation, out=np.ones_like(half_rotation),
                     where=half_rotation != 0.0)  # sin(x)/x; exact to rounding even for tiny x
    chord = distance * sinc
    x = pose[0] + np.cumsum(chord * np.cos(heading))
    y = pose[1] + np.cumsum(chord * np.sin(heading))
    return x, y, theta


if __name__ == '__main__':
    # a quarter circle of radius 1 m: wheels at 1 -+ L/2 m/s for pi/2 s, L = 0.5 m
    separation = 0.5
    final = step((0.0, 0.0, 0.0), 0.75, 1.25, math.pi / 2, separation)
    print(f'quarter circle of radius 1 m ends at x={final[0]:.12f} y={final[1]:.12f} '
          f'theta={final[2]:.12f} (expected 1, 1, pi/2)')
