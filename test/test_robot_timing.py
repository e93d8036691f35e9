"""wmr_sim.robot_timing: the robot's pacing and wheel odometry, without rclpy.

Expected poses come from the closed form of an arc (eq. 3.3-3.5, 3.9) written out here, not
from the kinematics module the core uses; the wall clock is passed in, so pacing is checked
on exact numbers.
"""

from __future__ import annotations

import math

import pytest

from wmr_sim.robot_timing import MAX_LAG, Pacer, WheelOdometry

pytestmark = pytest.mark.unit

TICK = 10_000_000  # [ns] clock_period default
SEPARATION, RADIUS, MAX_SPEED = 0.5, 0.1, 6.0  # [m], [m], [m/s] the defaults


def arc(pose, left_travel: float, right_travel: float):
    """Closed form: the ICC circle (or a line) for the wheels' travel [m]."""
    x, y, theta = pose
    rotation = (right_travel - left_travel) / SEPARATION
    distance = 0.5 * (left_travel + right_travel)
    if rotation == 0.0:
        return x + distance * math.cos(theta), y + distance * math.sin(theta), theta
    radius = distance / rotation
    return (x + radius * (math.sin(theta + rotation) - math.sin(theta)),
            y - radius * (math.cos(theta + rotation) - math.cos(theta)), theta + rotation)


@pytest.fixture
def odometry() -> WheelOdometry:
    return WheelOdometry((1.0, -2.0, 0.3), SEPARATION, RADIUS, MAX_SPEED)


def report(odometry: WheelOdometry, stamp: int, left: tuple[float, float],
           right: tuple[float, float]) -> None:
    odometry.report('left', stamp, *left)
    odometry.report('right', stamp, *right)


def test_a_tick_integrates_the_exact_arc_of_the_wheel_increments(odometry) -> None:
    report(odometry, TICK, (0.04, 4.0), (0.06, 6.0))
    assert odometry.reported(TICK)
    assert odometry.advance(TICK) == []
    assert odometry.pose == pytest.approx(arc((1.0, -2.0, 0.3), 0.004, 0.006), abs=1e-12)
    assert odometry.time_ns == TICK
    assert odometry.wheel_speeds() == pytest.approx((0.4, 0.6))


def test_both_wheels_of_the_same_tick_are_needed(odometry) -> None:
    odometry.report('left', TICK, 0.1, 1.0)
    assert not odometry.reported(TICK)
    odometry.report('right', 2 * TICK, 0.1, 1.0)
    assert not odometry.reported(TICK)
    assert odometry.missing(TICK) == ['right (last stamp 0.02)']


def test_a_restarted_motor_is_resynchronised_without_motion(odometry) -> None:
    report(odometry, TICK, (0.05, 5.0), (0.05, 5.0))
    odometry.advance(TICK)
    moved = odometry.pose
    # the right motor restarted far from its old angle: that is no wheel travel
    report(odometry, 2 * TICK, (0.10, 5.0), (-30.0, 5.0))
    (jump,) = odometry.advance(2 * TICK)
    assert jump == ('right', pytest.approx(-30.05))
    assert odometry.pose == pytest.approx(arc(moved, 0.005, 0.0), abs=1e-12)
    report(odometry, 3 * TICK, (0.15, 5.0), (-29.95, 5.0))  # from the new angle on, it counts
    assert odometry.advance(3 * TICK) == []
    assert odometry.pose == pytest.approx(arc(arc(moved, 0.005, 0.0), 0.005, 0.005), abs=1e-12)


def test_the_jump_limit_is_twice_the_speed_limit_over_the_tick(odometry) -> None:
    limit = 2.0 * MAX_SPEED / RADIUS * TICK * 1e-9  # [rad] 1.2 rad in 10 ms
    report(odometry, TICK, (limit, 0.0), (limit + 1e-6, 0.0))
    assert [side for side, _ in odometry.advance(TICK)] == ['right']
    odometry.max_wheel_speed = 2 * MAX_SPEED  # a changed limit applies from the next tick
    report(odometry, 2 * TICK, (3 * limit, 0.0), (limit + 1e-6 + 2 * limit, 0.0))
    assert odometry.advance(2 * TICK) == []


def test_pacing_follows_the_real_time_factor() -> None:
    pacer = Pacer(real_time_factor=4.0)
    pacer.restart(wall=100.0, sim_ns=0)
    assert pacer.deadline(TICK, wall=100.0) == pytest.approx(100.0025)  # 10 ms / 4
    assert pacer.deadline(400 * TICK, wall=100.5) == pytest.approx(101.0)


def test_pacing_restarts_instead_of_bursting_when_behind() -> None:
    pacer = Pacer(real_time_factor=1.0)
    pacer.restart(wall=100.0, sim_ns=0)
    assert pacer.deadline(TICK, wall=100.01 + MAX_LAG - 1e-6) == pytest.approx(100.01)
    late = 100.01 + MAX_LAG + 0.05
    assert pacer.deadline(TICK, wall=late) == late  # due now, and paced from here on
    assert pacer.deadline(2 * TICK, wall=late) == pytest.approx(late + 0.01)


def test_unpaced_is_never_waited_for() -> None:
    pacer = Pacer(real_time_factor=0.0)
    assert pacer.deadline(10**12, wall=5.0) == 0.0
