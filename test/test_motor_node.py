"""wmr_sim.motor_node: command timing, timeout and rejection, driven in-process by /clock messages.

The node's callbacks are fed messages directly (no other process), and its JointState output
is compared with the motor core stepped by hand.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from conftest import CapturedPublisher
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from wmr_msgs.msg import WheelSpeeds
from wmr_sim.motor import DcMotor
from wmr_sim.motor_node import MotorNode, side_from
from wmr_sim.params import THESIS_ROBOT

TICK = 10_000_000  # [ns] clock_period default
STEP = 1e-3  # [s] physics_step default


def at(nanoseconds: int) -> Time:
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)



@pytest.fixture
def motor(ros_domain: int):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = MotorNode(context=context, parameter_overrides=[Parameter('side', value='right')])
    node.joint_pub = CapturedPublisher()
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def tick(node: MotorNode, nanoseconds: int) -> None:
    node.clock_callback(Clock(clock=at(nanoseconds)))


def command(node: MotorNode, right: float, stamp: int, left: float = 0.0) -> None:
    msg = WheelSpeeds(left=left, right=right)
    msg.header.stamp = at(stamp)
    node.cmd_callback(msg)


def expected_states(segments: list[tuple[float, int]]) -> np.ndarray:
    """Core motor states after each physics step for (setpoint [m/s], steps) segments."""
    core = DcMotor(THESIS_ROBOT, STEP)
    state, out = core.initial_state(), []
    for setpoint, steps in segments:
        states = core.advance(state, core.voltage(setpoint), steps)
        out.extend(states)
        state = states[-1]
    return np.array(out)


def run_ticks(node: MotorNode, ticks: int) -> None:
    for k in range(ticks):
        tick(node, k * TICK)


def test_each_clock_integrates_the_next_tick_and_publishes_its_end(motor) -> None:
    command(motor, 2.0, stamp=0)  # stamp zero: from the next step integrated
    run_ticks(motor, 3)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in motor.joint_pub.messages]
    assert stamps == [TICK, 2 * TICK, 3 * TICK]
    last = motor.joint_pub.messages[-1]
    assert last.name == ['right_wheel_joint']
    reference = expected_states([(2.0, 30)])[-1]
    assert last.position[0] == pytest.approx(reference[-1], rel=1e-12)
    assert last.velocity[0] == pytest.approx(reference[-2], rel=1e-12)
    voltage = 2.0 / THESIS_ROBOT.wheel_radius / THESIS_ROBOT.motor_gain
    assert last.effort[0] == pytest.approx(voltage)


def test_repeated_clock_is_idempotent(motor) -> None:
    command(motor, 1.0, stamp=0)
    tick(motor, 0)
    tick(motor, 0)
    first, second = motor.joint_pub.messages
    assert (first.position, first.header.stamp) == (second.position, second.header.stamp)


def test_future_stamp_applies_at_the_stamp(motor) -> None:
    command(motor, 3.0, stamp=25_000_000)  # mid-tick: from the physics step starting at 25 ms
    run_ticks(motor, 5)
    reference = expected_states([(0.0, 25), (3.0, 25)])[-1]
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_past_stamp_applies_from_the_next_tick(motor) -> None:
    motor.set_parameters([Parameter('command_wait', value=0.0)])  # no lock-step here
    run_ticks(motor, 2)  # integrated to 20 ms
    command(motor, 3.0, stamp=TICK)  # stamped with the current tick, as the controller does
    tick(motor, 2 * TICK)
    tick(motor, 3 * TICK)
    reference = expected_states([(0.0, 20), (3.0, 20)])[-1]
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_command_older_than_the_one_in_force_is_ignored(motor) -> None:
    command(motor, 3.0, stamp=20_000_000)
    run_ticks(motor, 3)
    command(motor, -3.0, stamp=10_000_000)  # arrives late and is older
    tick(motor, 3 * TICK)
    assert motor.setpoint == 3.0


def test_non_finite_commands_never_reach_the_motor(motor) -> None:
    command(motor, 2.0, stamp=0)
    tick(motor, 0)
    for bad in (float('nan'), math.inf):
        command(motor, bad, stamp=TICK)
        command(motor, 1.0, stamp=TICK, left=bad)  # the other wheel's field bad: whole message
    run_ticks(motor, 4)
    assert motor.setpoint == 2.0
    reference = expected_states([(2.0, 40)])[-1]  # tick 0 twice: frontier 40 ms
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_timeout_zeroes_the_setpoint_on_sim_time(motor) -> None:
    command(motor, 4.0, stamp=100_000_000)
    run_ticks(motor, 62)  # frontier 620 ms; timeout 0.5 s after the 100 ms stamp
    assert motor.setpoint == 0.0
    # 100 ms at rest, 4 m/s for the steps starting 100..600 ms (age <= 0.5 s), then zero
    reference = expected_states([(0.0, 100), (4.0, 501), (0.0, 19)])[-1]
    last = motor.joint_pub.messages[-1]
    assert last.position[0] == pytest.approx(reference[-1], rel=1e-12)
    assert abs(last.velocity[0]) < 1e-3 * 4.0 / THESIS_ROBOT.wheel_radius


def test_timeout_parameter_is_used(motor) -> None:
    motor.set_parameters([Parameter('cmd_timeout', value=0.05)])
    command(motor, 4.0, stamp=0)
    run_ticks(motor, 10)
    assert motor.setpoint == 0.0


def test_clock_jumping_back_restarts_at_rest(motor) -> None:
    command(motor, 4.0, stamp=0)
    run_ticks(motor, 20)
    tick(motor, 0)
    last = motor.joint_pub.messages[-1]
    assert last.header.stamp == at(TICK)
    assert (last.position[0], last.velocity[0], motor.setpoint) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('name,parameter,side', [('motor_left', '', 'left'),
                                                 ('motor_right', '', 'right'),
                                                 ('wheel', 'left', 'left')])
def test_side_from_parameter_or_node_name(name: str, parameter: str, side: str) -> None:
    assert side_from(name, parameter) == side


def test_side_unknown_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="side to 'left' or 'right'"):
        side_from('motor', '')


def published_stamps(node: MotorNode) -> list[int]:
    return [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in node.joint_pub.messages]


def test_waits_for_the_controller_answer_it_expects(motor) -> None:
    run_ticks(motor, 2)  # integrated to 20 ms
    command(motor, 1.0, stamp=TICK)  # the controller answers tick 10 ms
    tick(motor, 2 * TICK)  # governed by the 10 ms answer, which is here: integrates
    tick(motor, 3 * TICK)  # needs the answer to tick 20 ms: waits
    tick(motor, 3 * TICK)  # the robot re-sending the same tick changes nothing
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK]
    command(motor, 2.0, stamp=2 * TICK)  # the answer arrives: the tick runs with it
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK, 4 * TICK]
    reference = expected_states([(0.0, 20), (1.0, 10), (2.0, 10)])[-1]
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_gives_up_waiting_after_command_wait(motor) -> None:
    run_ticks(motor, 2)
    command(motor, 1.0, stamp=TICK)
    tick(motor, 2 * TICK)
    tick(motor, 3 * TICK)  # waits for the answer to 20 ms
    motor.wait_timer_callback()  # not yet: command_wait (0.5 s wall) has not passed
    assert published_stamps(motor)[-1] == 3 * TICK
    motor.deferred_since = time.monotonic() - 100.0
    motor.wait_timer_callback()
    assert published_stamps(motor)[-1] == 4 * TICK
    tick(motor, 4 * TICK)  # no longer expecting: runs at once
    assert published_stamps(motor)[-1] == 5 * TICK


def test_learns_a_slower_controller_period(motor) -> None:
    """A 50 Hz controller (every other 10 ms tick) never makes the motor wait in between."""
    tick(motor, 0)
    for k in range(1, 12):
        if k % 2 == 1:  # answers tick k-1 (even ticks) after it was integrated
            command(motor, 1.0, stamp=(k - 1) * TICK)
        tick(motor, k * TICK)
    assert published_stamps(motor)[-1] == 12 * TICK
    assert motor.answer_period_ns == 2 * TICK


def test_future_commands_never_make_it_wait(motor) -> None:
    for k in range(5):
        command(motor, 1.0 + k, stamp=(k + 1) * 50_000_000)
    run_ticks(motor, 40)
    assert published_stamps(motor) == [(k + 1) * TICK for k in range(40)]


def test_an_answer_processed_early_still_applies_one_tick_later(motor) -> None:
    """Order-independence: the answer to tick 20 ms reaches the motor before that tick's /clock."""
    motor.set_parameters([Parameter('command_wait', value=0.0)])
    run_ticks(motor, 2)  # integrated to 20 ms, /clock 20 ms not processed yet
    command(motor, 3.0, stamp=2 * TICK)
    tick(motor, 2 * TICK)
    tick(motor, 3 * TICK)
    reference = expected_states([(0.0, 30), (3.0, 10)])[-1]
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_a_zero_stamp_at_t0_is_the_answer_to_tick_0(motor) -> None:
    tick(motor, 0)  # integrated [0, 10 ms)
    command(motor, 1.0, stamp=0)  # the controller's answer to /clock 0 (stamp 0 = t 0)
    tick(motor, TICK)  # governed by it: runs
    tick(motor, 2 * TICK)  # needs the answer to 10 ms: waits
    assert published_stamps(motor) == [TICK, 2 * TICK]
    command(motor, 1.0, stamp=TICK)
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK]
