"""wmr_sim.cmd_vel: twists to wheel speeds with diff_drive_controller's timeout and limits.

Expected values are worked out by hand in the comments (eq. 3.3: omega = (V_R - V_L) / L,
eq. 3.5: V = (V_R + V_L) / 2), not taken from the kinematics module the core uses.
"""

from __future__ import annotations

import math

import pytest

from wmr_sim.cmd_vel import ChannelLimits, CmdVelDrive, WheelCommand, limit_wheels

pytestmark = pytest.mark.unit

L = 0.5  # [m] wheel separation
TICK = 0.01  # [s]


def drive(**kwargs) -> CmdVelDrive:
    settings = dict(wheel_separation=L, max_wheel_speed=6.0, cmd_vel_timeout=0.5, period=TICK)
    settings.update(kwargs)
    return CmdVelDrive(**settings)


def test_a_twist_becomes_the_wheel_speeds_of_eq_3_3_and_3_5() -> None:
    # V = 1, omega = 2: V_L = 1 - 2 * 0.25 = 0.5, V_R = 1 + 0.5 = 1.5
    command = drive().received(1.0, 2.0, stamp=3.25, now=3.25)
    assert command == WheelCommand(pytest.approx(0.5), pytest.approx(1.5), 3_250_000_000)
    # turning on the spot: V = 0, omega = -4: V_L = +1, V_R = -1
    command = drive().received(0.0, -4.0, stamp=1.0, now=1.0)
    assert (command.left, command.right) == pytest.approx((1.0, -1.0))


def test_the_wheel_limit_scales_both_wheels_and_keeps_the_turning_radius() -> None:
    # V = 5, omega = 8: V_L = 3, V_R = 7; 7 > 6, so both times 6/7: 18/7 and 6
    command = drive().received(5.0, 8.0, stamp=1.0, now=1.0)
    assert (command.left, command.right) == pytest.approx((18.0 / 7.0, 6.0))
    # the radius R = L/2 (V_R + V_L) / (V_R - V_L) is 0.625 m before and after
    assert L / 2 * (command.right + command.left) / (command.right - command.left) \
        == pytest.approx(0.625)
    assert limit_wheels(-9.0, 3.0, 6.0) == pytest.approx((-6.0, 2.0))
    assert limit_wheels(1.0, -2.0, 6.0) == (1.0, -2.0)


def test_acceleration_is_limited_from_rest_one_period_at_a_time() -> None:
    # 1 m/s^2 at twists 10 ms apart: +0.01 m/s per twist, both wheels alike (omega = 0)
    base = drive(linear=ChannelLimits(max_acceleration=1.0))
    speeds = [base.received(2.0, 0.0, stamp=k * TICK, now=k * TICK).left
              for k in range(1, 6)]
    assert speeds == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05])
    # a twist 0.1 s after the last may add 0.1 m/s
    assert base.received(2.0, 0.0, stamp=0.15, now=0.15).left == pytest.approx(0.15)


def test_velocity_and_angular_limits_apply_before_the_wheels() -> None:
    base = drive(linear=ChannelLimits(max_velocity=0.22), angular=ChannelLimits(max_velocity=2.0))
    # V = 0.22 (limited from 1), omega = -2 (limited from -3): V_L = 0.72, V_R = -0.28
    command = base.received(1.0, -3.0, stamp=1.0, now=1.0)
    assert (command.left, command.right) == pytest.approx((0.72, -0.28))


def test_jerk_is_limited_on_the_change_of_acceleration() -> None:
    # jerk 100 m/s^3 at 10 ms: the per-step speed change may grow by 100 * 0.01^2 = 0.01 m/s
    # per step: changes 0.01, 0.02, 0.03 -> speeds 0.01, 0.03, 0.06
    base = drive(linear=ChannelLimits(max_jerk=100.0))
    speeds = [base.received(5.0, 0.0, stamp=k * TICK, now=k * TICK).left for k in (1, 2, 3)]
    assert speeds == pytest.approx([0.01, 0.03, 0.06])


def test_a_twist_older_than_the_timeout_on_arrival_is_ignored() -> None:
    base = drive()
    assert base.received(1.0, 0.0, stamp=1.0, now=1.5) is not None  # exactly 0.5 s: followed
    assert base.received(2.0, 0.0, stamp=1.0, now=1.5001) is None
    assert not base.expired(1.5)  # the first twist is in force, still fresh


def test_a_stale_twist_brakes_the_base_through_the_limiters() -> None:
    base = drive()
    base.received(1.0, 0.0, stamp=2.0, now=2.0)
    assert base.expired(2.5) is None  # 0.5 s old: still followed
    stop = base.expired(2.51)
    assert stop == WheelCommand(0.0, 0.0, 2_510_000_000)  # no deceleration limit: at once
    assert base.expired(2.52) is None  # at rest: nothing more to send

    limited = drive(linear=ChannelLimits(max_acceleration=10.0))
    for k in range(1, 11):  # reach 1 m/s in ten twists (10 m/s^2 x 10 ms = 0.1 per twist)
        command = limited.received(1.0, 0.0, stamp=k * TICK, now=k * TICK)
    assert command.left == pytest.approx(1.0)
    brake = []
    now = 0.1 + 0.5
    while (command := limited.expired(now := now + TICK)) is not None:
        brake.append(command.left)
    # 1.0 - 0.1 k for k = 1..10 (to rounding; a residual of ~1e-16 takes one more step), the
    # last exactly 0, then nothing more is sent
    assert brake[:10] == pytest.approx([1.0 - 0.1 * k for k in range(1, 11)], abs=1e-12)
    assert len(brake) <= 11 and brake[-1] == 0.0


def test_an_unstamped_twist_counts_from_its_arrival() -> None:
    base = drive()
    command = base.received(1.0, 0.0, stamp=0.0, now=4.0)
    assert command.stamp_ns == 0  # the motors take stamp zero as "now"
    assert base.expired(4.5) is None and base.expired(4.51) is not None


@pytest.mark.parametrize('linear,angular', [(math.nan, 0.0), (0.0, math.inf)])
def test_non_finite_twists_are_refused(linear: float, angular: float) -> None:
    base = drive()
    base.received(1.0, 0.0, stamp=1.0, now=1.0)
    with pytest.raises(ValueError, match='cmd_vel must be finite'):
        base.received(linear, angular, stamp=1.01, now=1.01)
    assert base.expired(1.2) is None  # the command in force is kept


@pytest.mark.parametrize('settings,message', [
    (dict(wheel_separation=0.0), 'wheel_separation must be a positive number'),
    (dict(max_wheel_speed=-1.0), 'max_wheel_speed must be a positive number'),
    (dict(cmd_vel_timeout=0.0), 'cmd_vel_timeout must be a positive number'),
    (dict(period=math.nan), 'period must be a positive number'),
])
def test_bad_settings_are_refused(settings, message) -> None:
    with pytest.raises(ValueError, match=message):
        drive(**settings)
