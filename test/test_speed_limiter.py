"""wmr_sim.speed_limiter: velocity, acceleration and jerk limits against hand-derived values."""

from __future__ import annotations

import math

import pytest

from wmr_sim.speed_limiter import SpeedLimiter

pytestmark = pytest.mark.unit


def test_no_limit_passes_every_command_through():
    limiter = SpeedLimiter()
    assert [limiter.step(v, dt=0.1) for v in (5.0, -7.5, 0.0, 1e6)] == [5.0, -7.5, 0.0, 1e6]


def test_velocity_is_clamped_and_the_minimum_defaults_to_minus_the_maximum():
    limiter = SpeedLimiter(max_velocity=1.0)
    assert [limiter.limit(v, 0.0, 0.0, 0.1) for v in (1.5, -2.0, 0.3)] == [1.0, -1.0, 0.3]
    one_sided = SpeedLimiter(max_velocity=1.0, min_velocity=0.0)  # a base that cannot reverse
    assert one_sided.limit(-0.5, 0.0, 0.0, 0.1) == 0.0


def test_acceleration_bounds_the_change_per_step():
    limiter = SpeedLimiter(max_acceleration=2.0, min_acceleration=-1.0)
    # 2 m/s^2 over 0.1 s: at most +0.2 m/s from rest
    assert limiter.limit(1.0, 0.0, 0.0, 0.1) == pytest.approx(0.2)
    # braking at -1 m/s^2 over 0.1 s: from 1.0 m/s at most down to 0.9 m/s
    assert limiter.limit(0.0, 1.0, 1.0, 0.1) == pytest.approx(0.9)
    # within the bounds the command passes unchanged
    assert limiter.limit(0.5, 0.4, 0.3, 0.1) == 0.5


def test_jerk_ramps_the_acceleration_up_by_jerk_times_dt_each_step():
    # jerk 10 m/s^3, dt 0.1 s: the acceleration may rise by 1 m/s^2 per step, so from rest
    # towards 1 m/s it is 1, 2, 3, 4 m/s^2 and the speed 0.1, 0.3, 0.6, 1.0 m/s
    limiter = SpeedLimiter(max_jerk=10.0)
    speeds = [limiter.step(1.0, dt=0.1) for _ in range(4)]
    assert speeds == pytest.approx([0.1, 0.3, 0.6, 1.0])
    accelerations = [(b - a) / 0.1 for a, b in zip([0.0] + speeds, speeds)]
    assert accelerations == pytest.approx([1.0, 2.0, 3.0, 4.0])


def test_the_velocity_limit_is_applied_last_so_it_always_holds():
    # at 1.0 m/s with the limit now 0.5 m/s: braking at -1 m/s^2 would only reach 0.9 m/s in
    # 0.1 s, but the velocity bound comes last (as in diff_drive_controller): 0.5 m/s
    limiter = SpeedLimiter(max_velocity=0.5, max_acceleration=1.0)
    assert limiter.limit(0.5, 1.0, 1.0, 0.1) == 0.5


def test_jerk_and_acceleration_together():
    # from rest, jerk 10 m/s^3 allows 0.1 m/s after 0.1 s (1 m/s^2); an acceleration bound of
    # 0.5 m/s^2 then allows only 0.05 m/s
    limiter = SpeedLimiter(max_acceleration=0.5, max_jerk=10.0)
    assert limiter.limit(1.0, 0.0, 0.0, 0.1) == pytest.approx(0.05)
    # cruising at 2 m/s^2 (0.1 -> 0.3 m/s), jerk lets the acceleration reach 3 m/s^2 (0.6)
    # and an acceleration bound of 2.5 m/s^2 cuts that to 0.3 + 0.25 = 0.55 m/s
    limiter = SpeedLimiter(max_acceleration=2.5, max_jerk=10.0)
    assert limiter.limit(1.0, 0.3, 0.1, 0.1) == pytest.approx(0.55)


def test_step_remembers_its_own_outputs_and_reset_forgets_them():
    limiter = SpeedLimiter(max_acceleration=1.0)
    assert [limiter.step(1.0, dt=0.5) for _ in range(3)] == pytest.approx([0.5, 1.0, 1.0])
    limiter.reset(2.0)
    assert limiter.step(0.0, dt=0.5) == pytest.approx(1.5)


@pytest.mark.parametrize('arguments, match', [
    ({'max_velocity': 1.0, 'min_velocity': 2.0}, r'min_velocity \(2.0\) is above max_velocity'),
    ({'min_acceleration': -1.0}, 'min_acceleration is given without max_acceleration'),
    ({'max_jerk': math.nan}, 'max_jerk must be finite'),
    ({'max_velocity': math.inf}, 'max_velocity must be finite'),
])
def test_bad_limits_are_refused_with_the_reason(arguments, match):
    with pytest.raises(ValueError, match=match):
        SpeedLimiter(**arguments)


def test_bad_commands_and_steps_are_refused():
    limiter = SpeedLimiter(max_acceleration=1.0)
    with pytest.raises(ValueError, match='dt must be a positive number of seconds'):
        limiter.limit(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='velocity command must be finite'):
        limiter.limit(math.nan, 0.0, 0.0, 0.1)
    assert SpeedLimiter(max_velocity=1.0).limit(2.0, 0.0, 0.0, 0.0) == 1.0  # no dt needed
