"""wmr_sim.motor_node: messages in, JointState out, driven in-process (no other process).

The timing protocol itself is tested on its core (test_motor_timing.py); here the node's
callbacks are fed messages directly and its JointState output is compared with the motor core
stepped by hand: the node converts messages, rejects non-finite commands and forwards the rest.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from wmr_common.stamps import stamp_ns, to_time
from wmr_msgs.msg import WheelSpeeds
from wmr_sim.motor import DcMotor
from wmr_sim.motor_node import MotorNode, side_from
from wmr_sim.params import THESIS_ROBOT

from support.ros import CapturedPublisher

pytestmark = pytest.mark.unit

TICK = 10_000_000  # [ns] clock_period default
STEP = 1e-3  # [s] physics_step default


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
    node.clock_callback(Clock(clock=to_time(nanoseconds)))


def command(node: MotorNode, right: float, stamp: int, left: float = 0.0) -> None:
    msg = WheelSpeeds(left=left, right=right)
    msg.header.stamp = to_time(stamp)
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


def published_stamps(node: MotorNode) -> list[int]:
    return [stamp_ns(m.header.stamp) for m in node.joint_pub.messages]


def test_each_clock_publishes_the_joint_state_at_the_end_of_its_tick(motor) -> None:
    command(motor, 2.0, stamp=0)  # stamp zero: from the next step integrated
    run_ticks(motor, 3)
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK]
    last = motor.joint_pub.messages[-1]
    assert last.name == ['right_wheel_joint']
    reference = expected_states([(2.0, 30)])[-1]
    assert last.position[0] == pytest.approx(reference[-1], rel=1e-12)
    assert last.velocity[0] == pytest.approx(reference[-2], rel=1e-12)
    voltage = 2.0 / THESIS_ROBOT.wheel_radius / THESIS_ROBOT.motor_gain
    assert last.effort[0] == pytest.approx(voltage)


def test_the_node_uses_the_field_of_its_side(motor) -> None:
    command(motor, 1.0, stamp=0, left=-5.0)
    run_ticks(motor, 2)
    reference = expected_states([(1.0, 20)])[-1]
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_non_finite_commands_never_reach_the_motor(motor) -> None:
    command(motor, 2.0, stamp=0)
    tick(motor, 0)
    for bad in (float('nan'), math.inf):
        command(motor, bad, stamp=TICK)
        command(motor, 1.0, stamp=TICK, left=bad)  # the other wheel's field bad: whole message
    run_ticks(motor, 4)
    assert motor.ticker.schedule.setpoint == 2.0
    reference = expected_states([(2.0, 40)])[-1]  # tick 0 twice: frontier 40 ms
    assert motor.joint_pub.messages[-1].position[0] == pytest.approx(reference[-1], rel=1e-12)


def test_an_answer_releases_the_tick_that_waits_for_it(motor) -> None:
    run_ticks(motor, 2)  # integrated to 20 ms
    command(motor, 1.0, stamp=TICK)  # the controller answers tick 10 ms
    tick(motor, 2 * TICK)
    tick(motor, 3 * TICK)  # needs the answer to tick 20 ms: waits, publishes nothing
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK]
    command(motor, 2.0, stamp=2 * TICK)  # from the command callback: the tick runs
    assert published_stamps(motor) == [TICK, 2 * TICK, 3 * TICK, 4 * TICK]


def test_the_wait_timer_gives_up_after_command_wait(motor) -> None:
    motor.set_parameters([Parameter('command_wait', value=0.001)])
    run_ticks(motor, 2)
    command(motor, 1.0, stamp=TICK)
    tick(motor, 2 * TICK)
    tick(motor, 3 * TICK)  # waits
    assert published_stamps(motor)[-1] == 3 * TICK
    time.sleep(0.01)  # [s] wall: command_wait has passed
    motor.wait_timer_callback()
    assert published_stamps(motor)[-1] == 4 * TICK


def test_parameter_changes_reach_the_ticker(motor) -> None:
    results = motor.set_parameters([Parameter('cmd_timeout', value=0.05),
                                    Parameter('max_wheel_speed', value=3.0)])
    assert all(result.successful for result in results)
    assert motor.ticker.schedule.cmd_timeout_ns == 50_000_000
    assert motor.params.max_wheel_speed == 3.0
    command(motor, 4.0, stamp=0)
    run_ticks(motor, 10)
    assert motor.ticker.schedule.setpoint == 0.0  # timed out after 50 ms


@pytest.mark.parametrize('name,parameter,side', [('motor_left', '', 'left'),
                                                 ('motor_right', '', 'right'),
                                                 ('wheel', 'left', 'left')])
def test_side_from_parameter_or_node_name(name: str, parameter: str, side: str) -> None:
    assert side_from(name, parameter) == side


def test_side_unknown_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="side to 'left' or 'right'"):
        side_from('motor', '')
