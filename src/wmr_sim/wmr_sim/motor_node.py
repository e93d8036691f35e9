"""Motor node: one wheel's DC motor (eq. 3.25-3.28) stepped in lock-step with /clock.

Subscribes ``/wheel_cmd`` (wmr_msgs/WheelSpeeds, wheel rim speeds [m/s]; this node uses the
field of its ``side``) and ``/clock``; publishes its wheel's ``sensor_msgs/JointState`` on
``/joint_states``: name ``<side>_wheel_joint``, position = wheel angle [rad], velocity = wheel
angular speed [rad/s], effort = armature voltage [V] applied over the last physics step.

Timing (docs/architecture.md, "Timing"; the protocol is ``wmr_sim.motor_timing``, this node
only forwards its callbacks): on ``/clock`` = t the motor integrates the tick
[t, t + clock_period) exactly, at ``physics_step``, and publishes its state stamped
t + clock_period; the robot node integrates the pose from these states before it advances
the clock. Commands:

* a command stamped s in the future (s later than what the motor has integrated) applies from
  the first physics step starting at or after s: a scripted sequence is reproduced exactly;
* a command stamped s that is not in the future is a controller's answer to the tick s: it
  applies from s + clock_period (or from the next step integrated, if that is later), so a
  controller's command always takes effect exactly one tick after the tick it answers;
* stamp zero means "now": it applies from the next step integrated (at t = 0 that is the
  same as an answer to tick 0, and it counts as one);
* a command older than the one in force is ignored;
* ``cmd_timeout`` [s] (sim time): once the command in force is older than that (by its stamp,
  or by its arrival for stamp zero) the setpoint becomes zero, as diff_drive_controller does;
* a command with a NaN or infinite field is rejected with a throttled warning.

Lock-step with a controller (``command_wait`` > 0): a command that arrives at or after its own
stamp is an *answer* (a controller answering a tick). Once answers come, the motor expects the
next one at the last answer's stamp plus the controller's period (learned from consecutive
answers; one tick until known), and before integrating a tick that this answer must already
govern it waits for it, up to ``command_wait`` seconds of wall time. So a controller answering
every tick sees its command applied exactly one tick later, however loaded the machine is. If
the answer does not come in time the motor warns, integrates without it and stops expecting
until the next answer (a dead controller costs one such wait; cmd_timeout then stops the wheel).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_common.errors import StartupError
from wmr_common.ros_node import run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.stamps import NS, stamp_ns, to_time
from wmr_msgs.msg import WheelSpeeds
from wmr_sim.motor import DcMotor
from wmr_sim.motor_timing import MAX_PENDING, MotorEvent, MotorTicker, TickOutcome
from wmr_sim.parameters import MOTOR_PARAMETERS
from wmr_sim.params import RobotParams

SIDES = ('left', 'right')


def side_from(name: str, parameter: str) -> str:
    """The wheel side from the ``side`` parameter, else from the node name (ValueError if
    neither)."""
    if parameter:
        if parameter not in SIDES:
            raise ValueError(f"parameter side must be 'left' or 'right', got {parameter!r}")
        return parameter
    for side in SIDES:
        if name.endswith(side):
            return side
    raise ValueError(f"node '{name}': set parameter side to 'left' or 'right' "
                     "(or name the node motor_left / motor_right)")


class MotorNode(Node):
    """One wheel: the motor ticker (commands, lock-step, exact motor), stepped by /clock."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('motor', **kwargs)
        self.parameters = ParameterBinder(self, MOTOR_PARAMETERS, self.parameters_changed)
        values = self.parameters.values
        try:
            self.side = side_from(self.get_name(), values['side'])
        except ValueError as error:
            raise StartupError(str(error)) from None
        step_ns = round(values['physics_step'] * NS)
        self.ticker = MotorTicker(
            DcMotor(RobotParams.from_mapping(values), step_ns / NS), step_ns,
            round(values['clock_period'] * NS), round(values['cmd_timeout'] * NS),
            values['command_wait'])
        self.joint = f'{self.side}_wheel_joint'

        # Topic names are relative (``__ns`` moves them); /clock is absolute, like the time
        # source's subscription, and is remapped with it (``-r /clock:=/r1/clock``).
        # wheel_cmd is created before /clock: when both are waiting, the executor takes the
        # commands first, so a command already delivered is never skipped by the tick.
        # Depth 100 (not 10): a scripted sequence may arrive as a burst of future commands.
        self.cmd_sub = self.create_subscription(WheelSpeeds, 'wheel_cmd', self.cmd_callback,
                                                QoSProfile(depth=100,
                                                           reliability=ReliabilityPolicy.RELIABLE))
        self.clock_sub = self.create_subscription(Clock, '/clock', self.clock_callback,
                                                  QoSProfile(depth=10))
        self.joint_pub = self.create_publisher(JointState, 'joint_states', QoSProfile(depth=10))
        self.wait_timer = self.create_timer(0.05, self.wait_timer_callback,
                                            clock=RosClock(clock_type=ClockType.STEADY_TIME))
        ticker = self.ticker
        self.get_logger().info(
            f'{self.side} motor: {self.params.motor_model} model, dc gain '
            f'{self.params.dc_gain:.6g} rad/s per V, physics step {ticker.step_ns / 1e6:g} ms, '
            f'tick {ticker.tick_ns / 1e6:g} ms, cmd_timeout '
            f'{ticker.schedule.cmd_timeout_ns / 1e9:g} s')

    # ------------------------------------------------------------------ parameters
    @property
    def params(self) -> RobotParams:
        """The robot parameters in force (the motor's: one copy)."""
        return self.ticker.motor.params

    def parameters_changed(self, changes: dict[str, Any]) -> None:
        if 'cmd_timeout' in changes:
            self.ticker.schedule.cmd_timeout_ns = round(changes['cmd_timeout'] * NS)
        if 'command_wait' in changes:
            self.ticker.lock_step.command_wait = changes['command_wait']
        # only the driver limits may change at run time (the motor model is read-only), so the
        # motor's discretisation stays valid with the new parameters
        self.ticker.motor.params = RobotParams.from_mapping(changes, self.params)

    # ------------------------------------------------------------------ callbacks
    def cmd_callback(self, msg: WheelSpeeds) -> None:
        if not (math.isfinite(msg.left) and math.isfinite(msg.right)):
            self.get_logger().warning(
                f'rejected /wheel_cmd with a non-finite wheel speed (left={msg.left}, '
                f'right={msg.right}); keeping the command in force', throttle_duration_sec=2.0)
            return
        setpoint = msg.left if self.side == 'left' else msg.right
        stamp = stamp_ns(msg.header.stamp)
        self.handle_outcome(self.ticker.command(setpoint, stamp, time.monotonic()))

    def clock_callback(self, msg: Clock) -> None:
        self.handle_outcome(self.ticker.clock(stamp_ns(msg.clock), time.monotonic()))

    def wait_timer_callback(self) -> None:
        self.handle_outcome(self.ticker.check_wait(time.monotonic()))

    def handle_outcome(self, outcome: TickOutcome) -> None:
        """Log what the ticker reports (one call site per event, so each is throttled alone)
        and publish the state when a tick ran."""
        logger = self.get_logger()
        ticker = self.ticker
        for event, at_ns in outcome.events:
            if event is MotorEvent.COMMAND_DROPPED:
                logger.warning(f'more than {MAX_PENDING} future commands queued; dropping the '
                               'earliest', throttle_duration_sec=5.0)
            elif event is MotorEvent.TIMED_OUT:
                logger.info(f'no command for {ticker.schedule.cmd_timeout_ns / 1e9:g} s (sim '
                            'time): setpoint 0', throttle_duration_sec=5.0)
            elif event is MotorEvent.OFF_GRID:
                logger.warning(f'/clock {at_ns / 1e9:.9f} s is not on the '
                               f'{ticker.step_ns / 1e6:g} ms physics-step grid; skipping the '
                               'remainder', throttle_duration_sec=5.0)
            elif event is MotorEvent.CLOCK_JUMPED_BACK:
                logger.warning(f'/clock jumped back to {at_ns / 1e9:.3f} s; restarting the '
                               'motor at rest')
            elif event is MotorEvent.GAVE_UP_WAITING:
                logger.warning(f'no command answering t = {at_ns / 1e9:.3f} s after '
                               f'{ticker.lock_step.command_wait:g} s (wall); integrating '
                               'without it, no longer waiting', throttle_duration_sec=5.0)
        if outcome.ran:
            self.publish_state()

    def publish_state(self) -> None:
        ticker = self.ticker
        msg = JointState()
        msg.header.stamp = to_time(ticker.time_ns)
        msg.name = [self.joint]
        msg.position = [DcMotor.angle(ticker.state)]
        msg.velocity = [DcMotor.angular_speed(ticker.state)]
        msg.effort = [float(ticker.voltage)]
        self.joint_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    return run_node(MotorNode, name='motor', args=args)


if __name__ == '__main__':
    sys.exit(main())
