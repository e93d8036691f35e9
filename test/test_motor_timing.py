"""wmr_sim.motor_timing: the motor's command schedule, lock-step and ticks, without rclpy.

The ticker is driven as the motor node drives it (commands, /clock, the wait timer) and the
state it would publish after each tick is compared with the motor core stepped by hand
(``DcMotor.advance`` over the expected setpoint segments).
"""

from __future__ import annotations

import numpy as np
import pytest

from wmr_sim.motor import DcMotor
from wmr_sim.motor_timing import CommandSchedule, LockStep, MotorEvent, MotorTicker
from wmr_sim.params import THESIS_ROBOT

pytestmark = pytest.mark.unit

TICK = 10_000_000  # [ns] clock_period default
STEP_NS = 1_000_000  # [ns] physics_step default
STEP = 1e-3  # [s]
TIMEOUT_NS = 500_000_000  # [ns] cmd_timeout default


class Wheel:
    """A MotorTicker and the (stamp, angle, speed, voltage) it would publish after each tick."""

    def __init__(self, command_wait: float = 2.0, cmd_timeout_ns: int = TIMEOUT_NS) -> None:
        self.ticker = MotorTicker(DcMotor(THESIS_ROBOT, STEP), STEP_NS, TICK, cmd_timeout_ns,
                                  command_wait)
        self.published: list[tuple[int, float, float, float]] = []
        self.events: list[MotorEvent] = []
        self.wall = 0.0  # [s] the monotonic clock the node would pass

    def _record(self, outcome) -> None:
        self.events += [event for event, _ in outcome.events]
        if outcome.ran:
            ticker = self.ticker
            self.published.append((ticker.time_ns, DcMotor.angle(ticker.state),
                                   DcMotor.angular_speed(ticker.state), ticker.voltage))

    def tick(self, nanoseconds: int) -> None:
        self._record(self.ticker.clock(nanoseconds, self.wall))

    def command(self, right: float, stamp: int) -> None:
        self._record(self.ticker.command(right, stamp, self.wall))

    def wait_timer(self) -> None:
        self._record(self.ticker.check_wait(self.wall))

    def run_ticks(self, ticks: int) -> None:
        for k in range(ticks):
            self.tick(k * TICK)

    @property
    def stamps(self) -> list[int]:
        return [stamp for stamp, *_ in self.published]

    @property
    def position(self) -> float:
        return self.published[-1][1]

    @property
    def setpoint(self) -> float:
        return self.ticker.schedule.setpoint


def expected_states(segments: list[tuple[float, int]]) -> np.ndarray:
    """Core motor states after each physics step for (setpoint [m/s], steps) segments."""
    core = DcMotor(THESIS_ROBOT, STEP)
    state, out = core.initial_state(), []
    for setpoint, steps in segments:
        states = core.advance(state, core.voltage(setpoint), steps)
        out.extend(states)
        state = states[-1]
    return np.array(out)


@pytest.fixture
def wheel() -> Wheel:
    return Wheel()


def test_each_clock_integrates_the_next_tick_and_publishes_its_end(wheel) -> None:
    wheel.command(2.0, stamp=0)  # stamp zero: from the next step integrated
    wheel.run_ticks(3)
    assert wheel.stamps == [TICK, 2 * TICK, 3 * TICK]
    _, angle, omega, voltage = wheel.published[-1]
    reference = expected_states([(2.0, 30)])[-1]
    assert angle == pytest.approx(reference[-1], rel=1e-12)
    assert omega == pytest.approx(reference[-2], rel=1e-12)
    assert voltage == pytest.approx(2.0 / THESIS_ROBOT.wheel_radius / THESIS_ROBOT.motor_gain)


def test_repeated_clock_is_idempotent(wheel) -> None:
    wheel.command(1.0, stamp=0)
    wheel.tick(0)
    wheel.tick(0)
    first, second = wheel.published
    assert first == second


def test_future_stamp_applies_at_the_stamp(wheel) -> None:
    wheel.command(3.0, stamp=25_000_000)  # mid-tick: from the physics step starting at 25 ms
    wheel.run_ticks(5)
    reference = expected_states([(0.0, 25), (3.0, 25)])[-1]
    assert wheel.position == pytest.approx(reference[-1], rel=1e-12)


def test_past_stamp_applies_from_the_next_tick() -> None:
    wheel = Wheel(command_wait=0.0)  # no lock-step here
    wheel.run_ticks(2)  # integrated to 20 ms
    wheel.command(3.0, stamp=TICK)  # stamped with the current tick, as the controller does
    wheel.tick(2 * TICK)
    wheel.tick(3 * TICK)
    reference = expected_states([(0.0, 20), (3.0, 20)])[-1]
    assert wheel.position == pytest.approx(reference[-1], rel=1e-12)


def test_command_older_than_the_one_in_force_is_ignored(wheel) -> None:
    wheel.command(3.0, stamp=20_000_000)
    wheel.run_ticks(3)
    wheel.command(-3.0, stamp=10_000_000)  # arrives late and is older
    wheel.tick(3 * TICK)
    assert wheel.setpoint == 3.0


def test_huge_finite_commands_are_saturated_by_the_driver(wheel) -> None:
    """A finite but absurd setpoint (1.7e308 m/s) is limited to max_wheel_speed: the wheel
    turns exactly as at the limit, nothing overflows."""
    wheel.command(1.7e308, stamp=0)
    wheel.run_ticks(3)
    reference = expected_states([(THESIS_ROBOT.max_wheel_speed, 30)])[-1]
    assert wheel.position == pytest.approx(reference[-1], rel=1e-12)
    wheel.command(-1.7e308, stamp=3 * TICK)  # a future command, at the next tick
    for k in range(3, 9):
        wheel.tick(k * TICK)
    assert np.isfinite(wheel.published[-1][1:]).all()
    assert wheel.published[-1][3] == pytest.approx(
        -THESIS_ROBOT.max_wheel_speed / THESIS_ROBOT.wheel_radius / THESIS_ROBOT.motor_gain)


def test_timeout_zeroes_the_setpoint_on_sim_time(wheel) -> None:
    wheel.command(4.0, stamp=100_000_000)
    wheel.run_ticks(62)  # frontier 620 ms; timeout 0.5 s after the 100 ms stamp
    assert wheel.setpoint == 0.0
    assert MotorEvent.TIMED_OUT in wheel.events
    # 100 ms at rest, 4 m/s for the steps starting 100..600 ms (age <= 0.5 s), then zero
    reference = expected_states([(0.0, 100), (4.0, 501), (0.0, 19)])[-1]
    _, angle, omega, _ = wheel.published[-1]
    assert angle == pytest.approx(reference[-1], rel=1e-12)
    assert abs(omega) < 1e-3 * 4.0 / THESIS_ROBOT.wheel_radius


def test_timeout_parameter_is_used() -> None:
    wheel = Wheel(cmd_timeout_ns=50_000_000)
    wheel.command(4.0, stamp=0)
    wheel.run_ticks(10)
    assert wheel.setpoint == 0.0


def test_clock_jumping_back_restarts_at_rest(wheel) -> None:
    wheel.command(4.0, stamp=0)
    wheel.run_ticks(20)
    wheel.tick(0)
    stamp, angle, omega, _ = wheel.published[-1]
    assert stamp == TICK
    assert (angle, omega, wheel.setpoint) == (0.0, 0.0, 0.0)
    assert wheel.events[-1] is MotorEvent.CLOCK_JUMPED_BACK


def test_waits_for_the_controller_answer_it_expects(wheel) -> None:
    wheel.run_ticks(2)  # integrated to 20 ms
    wheel.command(1.0, stamp=TICK)  # the controller answers tick 10 ms
    wheel.tick(2 * TICK)  # governed by the 10 ms answer, which is here: integrates
    wheel.tick(3 * TICK)  # needs the answer to tick 20 ms: waits
    wheel.tick(3 * TICK)  # the robot re-sending the same tick changes nothing
    assert wheel.stamps == [TICK, 2 * TICK, 3 * TICK]
    wheel.command(2.0, stamp=2 * TICK)  # the answer arrives: the tick runs with it
    assert wheel.stamps == [TICK, 2 * TICK, 3 * TICK, 4 * TICK]
    reference = expected_states([(0.0, 20), (1.0, 10), (2.0, 10)])[-1]
    assert wheel.position == pytest.approx(reference[-1], rel=1e-12)


def test_gives_up_waiting_after_command_wait(wheel) -> None:
    wheel.run_ticks(2)
    wheel.command(1.0, stamp=TICK)
    wheel.tick(2 * TICK)
    wheel.tick(3 * TICK)  # waits for the answer to 20 ms
    wheel.wall += 1.9
    wheel.wait_timer()  # not yet: command_wait (2 s wall) has not passed
    assert wheel.stamps[-1] == 3 * TICK
    wheel.wall += 0.1
    wheel.wait_timer()
    assert wheel.stamps[-1] == 4 * TICK
    assert wheel.events[-1] is MotorEvent.GAVE_UP_WAITING
    wheel.tick(4 * TICK)  # no longer expecting: runs at once
    assert wheel.stamps[-1] == 5 * TICK


def test_learns_a_slower_controller_period(wheel) -> None:
    """A 50 Hz controller (every other 10 ms tick) never makes the motor wait in between."""
    wheel.tick(0)
    for k in range(1, 12):
        if k % 2 == 1:  # answers tick k-1 (even ticks) after it was integrated
            wheel.command(1.0, stamp=(k - 1) * TICK)
        wheel.tick(k * TICK)
    assert wheel.stamps[-1] == 12 * TICK
    assert wheel.ticker.lock_step.answer_period_ns == 2 * TICK


def test_future_commands_never_make_it_wait(wheel) -> None:
    for k in range(5):
        wheel.command(1.0 + k, stamp=(k + 1) * 50_000_000)
    wheel.run_ticks(40)
    assert wheel.stamps == [(k + 1) * TICK for k in range(40)]


def test_an_answer_processed_early_still_applies_one_tick_later() -> None:
    """Order-independence: the answer to tick 20 ms reaches the motor before that tick's /clock."""
    wheel = Wheel(command_wait=0.0)
    wheel.run_ticks(2)  # integrated to 20 ms, /clock 20 ms not processed yet
    wheel.command(3.0, stamp=2 * TICK)
    wheel.tick(2 * TICK)
    wheel.tick(3 * TICK)
    reference = expected_states([(0.0, 30), (3.0, 10)])[-1]
    assert wheel.position == pytest.approx(reference[-1], rel=1e-12)


def test_a_zero_stamp_at_t0_is_the_answer_to_tick_0(wheel) -> None:
    wheel.tick(0)  # integrated [0, 10 ms)
    wheel.command(1.0, stamp=0)  # the controller's answer to /clock 0 (stamp 0 = t 0)
    wheel.tick(TICK)  # governed by it: runs
    wheel.tick(2 * TICK)  # needs the answer to 10 ms: waits
    assert wheel.stamps == [TICK, 2 * TICK]
    wheel.command(1.0, stamp=TICK)
    assert wheel.stamps == [TICK, 2 * TICK, 3 * TICK]


def test_a_clock_off_the_physics_grid_skips_the_fraction() -> None:
    ticker = MotorTicker(DcMotor(THESIS_ROBOT, STEP), STEP_NS, TICK, TIMEOUT_NS, 0.0)
    ticker.clock(0, 0.0)
    outcome = ticker.clock(TICK + 500_000, 0.0)  # half a physics step off the frontier's grid
    assert outcome.ran and ticker.time_ns == 2 * TICK + 500_000
    assert [event for event, _ in outcome.events] == [MotorEvent.OFF_GRID]


def test_a_burst_beyond_the_queue_drops_the_earliest_command() -> None:
    schedule = CommandSchedule(TICK, TIMEOUT_NS, max_pending=3)
    dropped = [schedule.add(float(k), (k + 1) * TICK, 0)[1] for k in range(4)]
    assert dropped == [False, False, False, True]
    assert [setpoint for _, _, setpoint, _ in sorted(schedule.pending)] == [1.0, 2.0, 3.0]


def test_lock_step_waits_only_for_an_expected_answer() -> None:
    lock_step = LockStep(TICK, command_wait=2.0)
    assert not lock_step.must_wait(5 * TICK)  # no controller seen yet
    lock_step.note_answer(TICK)
    assert not lock_step.must_wait(2 * TICK)  # the 10 ms answer governs [20, 30) ms
    assert lock_step.must_wait(3 * TICK)  # [30, 40) ms needs the answer to 20 ms
    lock_step.defer(3 * TICK, wall=10.0)
    assert not lock_step.expired(11.9) and lock_step.expired(12.0)
    lock_step.give_up()
    assert not lock_step.must_wait(3 * TICK)


def test_the_tick_must_be_a_multiple_of_the_physics_step() -> None:
    with pytest.raises(ValueError, match='multiple of the physics step'):
        MotorTicker(DcMotor(THESIS_ROBOT, 3e-3), 3_000_000, TICK, TIMEOUT_NS, 2.0)
