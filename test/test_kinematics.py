"""wmr_sim.kinematics: eq. 3.3-3.9 against closed-form lines and arcs, and scipy's ODE solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_sim.kinematics import (
    body_velocity,
    integrate_arc,
    integrate_arcs,
    pose_derivative,
    step,
    turning_radius,
    wheel_speeds,
)

pytestmark = pytest.mark.unit

SEPARATION = 0.43  # [m] deliberately not the default: nothing here depends on it
STEP_SIZES = [1e-4, 1e-3, 1e-2, 0.1]  # [s]


def exact_pose(pose, v_left, v_right, t, separation=SEPARATION):
    """Closed form for constant wheel speeds: a line, or the circle about the ICC (eq. 3.4)."""
    x0, y0, theta0 = pose
    speed = 0.5 * (v_left + v_right)
    omega = (v_right - v_left) / separation
    if omega == 0.0:
        return x0 + speed * t * math.cos(theta0), y0 + speed * t * math.sin(theta0), theta0
    radius = speed / omega
    theta = theta0 + omega * t
    return (x0 + radius * (math.sin(theta) - math.sin(theta0)),
            y0 - radius * (math.cos(theta) - math.cos(theta0)), theta)


def chained(pose, v_left, v_right, duration, dt):
    for _ in range(round(duration / dt)):
        pose = step(pose, v_left, v_right, dt, SEPARATION)
    return pose


def test_body_velocity_is_eq_3_5_and_3_3() -> None:
    speed, omega = body_velocity(1.0, 3.0, 0.5)
    assert speed == 2.0  # (V_R + V_L) / 2
    assert omega == 4.0  # (V_R - V_L) / L, counter-clockwise positive


def test_turning_radius_sign_and_limits() -> None:
    assert turning_radius(1.0, 1.0, 0.5) == math.inf
    assert turning_radius(-1.0, 1.0, 0.5) == 0.0  # on the spot
    assert turning_radius(1.0, 3.0, 0.5) == pytest.approx(0.5)  # left turn: ICC on the left
    assert turning_radius(3.0, 1.0, 0.5) == pytest.approx(-0.5)


@pytest.mark.parametrize('dt', STEP_SIZES)
def test_equal_wheel_speeds_give_a_straight_line(dt: float) -> None:
    start = (1.0, -2.0, 0.7)
    final = chained(start, 1.3, 1.3, 2.0, dt)
    expected = (1.0 + 2.6 * math.cos(0.7), -2.0 + 2.6 * math.sin(0.7), 0.7)
    assert final == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize('dt', STEP_SIZES)
@pytest.mark.parametrize('v_left,v_right', [(0.5, 1.5), (2.0, -0.3), (-1.0, 1.0), (6.0, 5.9)])
def test_unequal_wheel_speeds_give_the_exact_arc(dt: float, v_left: float, v_right: float) -> None:
    start = (0.2, 0.1, -1.2)
    final = chained(start, v_left, v_right, 2.0, dt)
    assert final == pytest.approx(exact_pose(start, v_left, v_right, 2.0), abs=1e-9)


def test_quarter_circle_by_hand() -> None:
    # L = 0.5 m, wheels at 0.75 and 1.25 m/s: V = 1 m/s, omega = 1 rad/s, radius 1 m
    final = step((0.0, 0.0, 0.0), 0.75, 1.25, math.pi / 2, 0.5)
    assert final == pytest.approx((1.0, 1.0, math.pi / 2), abs=1e-12)


def test_integrate_arcs_equals_chained_arcs() -> None:
    rng = np.random.default_rng(7)
    left, right = rng.uniform(-0.05, 0.05, 200), rng.uniform(-0.05, 0.05, 200)
    right[50:60] = left[50:60]  # straight pieces too
    x, y, theta = integrate_arcs((0.3, -0.4, 2.0), left, right, SEPARATION)
    pose = (0.3, -0.4, 2.0)
    for index in range(200):
        pose = integrate_arc(pose, left[index], right[index], SEPARATION)
        assert (x[index], y[index], theta[index]) == pytest.approx(pose, abs=1e-12)


def test_matches_scipy_for_time_varying_wheel_speeds() -> None:
    """Eq. 3.9 integrated by scipy vs. fine exact arcs from the wheels' travel."""
    def speeds(t: float) -> tuple[float, float]:
        return 1.0 + 0.5 * math.sin(3.0 * t), 1.2 + 0.8 * math.cos(2.0 * t)

    reference = solve_ivp(lambda t, z: pose_derivative(tuple(z), *speeds(t), SEPARATION),
                          (0.0, 3.0), [0.0, 0.0, 0.0], method='DOP853', rtol=1e-12, atol=1e-12)
    dt = 1e-4
    times = np.arange(0.0, 3.0 + dt / 2, dt)
    # exact wheel travel over each step (integrals of the speed functions)
    left_distance = times + 0.5 / 3.0 * (1.0 - np.cos(3.0 * times))
    right_distance = 1.2 * times + 0.4 * np.sin(2.0 * times)
    x, y, theta = integrate_arcs((0.0, 0.0, 0.0), np.diff(left_distance),
                                 np.diff(right_distance), SEPARATION)
    assert (x[-1], y[-1], theta[-1]) == pytest.approx(tuple(reference.y[:, -1]), abs=1e-7)


# --- cmd_vel: body velocity <-> wheel speeds ------------------------------------------------

def test_wheel_speeds_by_hand():
    # V = 1 m/s, omega = 0.5 rad/s, L = 0.5 m: the wheels differ by omega L = 0.25 m/s about V
    assert wheel_speeds(1.0, 0.5, 0.5) == (0.875, 1.125)
    assert wheel_speeds(0.0, 2.0, 0.5) == (-0.5, 0.5)  # turning on the spot
    assert wheel_speeds(0.4, 0.0, 0.5) == (0.4, 0.4)


@pytest.mark.parametrize('linear, angular', [(1.0, 0.5), (-0.3, 1.7), (0.0, -2.0), (2.5, 0.0)])
def test_wheel_speeds_invert_body_velocity(linear, angular):
    v_left, v_right = wheel_speeds(linear, angular, SEPARATION)
    assert body_velocity(v_left, v_right, SEPARATION) == pytest.approx((linear, angular))


def test_a_twist_drives_the_circle_of_radius_v_over_omega():
    # 1 m/s at 0.5 rad/s is a circle of radius 2 m: a quarter of it (pi s) from the origin
    # heading +x ends at (2, 2) heading +y (eq. 3.4)
    v_left, v_right = wheel_speeds(1.0, 0.5, SEPARATION)
    x, y, theta = step((0.0, 0.0, 0.0), v_left, v_right, math.pi, SEPARATION)
    assert (x, y, theta) == pytest.approx((2.0, 2.0, math.pi / 2), abs=1e-12)
