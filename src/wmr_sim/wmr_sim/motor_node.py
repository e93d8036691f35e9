"""Motor node: one wheel's DC motor (eq. 3.25-3.28) stepped in lock-step with /clock.

Subscribes ``/wheel_cmd`` (wmr_msgs/WheelSpeeds, wheel rim speeds [m/s]; this node uses the
field of its ``side``) and ``/clock``; publishes its wheel's ``sensor_msgs/JointState`` on
``/joint_states``: name ``<side>_wheel_joint``, position = wheel angle [rad], velocity = wheel
angular speed [rad/s], effort = armature voltage [V] applied over the last physics step.

Timing (docs/architecture.md, "Timing"): on ``/clock`` = t the motor integrates the tick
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

import heapq
import math
import sys
import time
from typing import Any

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_msgs.msg import WheelSpeeds
from wmr_sim._ros_params import ROBOT_SPECS, ParameterSpec, declare_parameters, validate
from wmr_sim.motor import DcMotor
from wmr_sim.params import RobotParams
from wmr_sim.stamps import NS, stamp_ns, to_time

SIDES = ('left', 'right')
_MAX_PENDING = 1000  # future-stamped commands kept at most

MOTOR_SPECS: dict[str, ParameterSpec] = {
    'side': ParameterSpec(
        '', "which wheel: 'left' or 'right' (empty: from the node name, motor_left/motor_right)",
        read_only=True),
    'command_wait': ParameterSpec(
        2.0, 'wall time to wait for an expected controller answer before integrating a tick '
        'without it [s]; 0 disables the lock-step with the controller', 0.0, 60.0),
    'cmd_timeout': ParameterSpec(
        0.5, 'setpoint becomes zero when the command in force is older than this [s, sim time]',
        1e-3, 1e6),
    **{name: ROBOT_SPECS[name] for name in (
        'wheel_radius', 'max_wheel_speed', 'max_voltage', 'motor_model', 'motor_gain',
        'motor_time_constant', 'armature_resistance', 'armature_inductance', 'rotor_inertia',
        'viscous_friction', 'torque_constant', 'back_emf_constant', 'physics_step',
        'clock_period')},
}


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
    """One wheel: command queue, driver and exact motor, stepped by /clock."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('motor', **kwargs)
        self.add_on_set_parameters_callback(self.parameters_callback)
        values = declare_parameters(self, MOTOR_SPECS)
        self.add_post_set_parameters_callback(self.parameters_applied_callback)
        self.side = side_from(self.get_name(), values['side'])
        params = RobotParams.from_mapping(values)
        self.cmd_timeout_ns = round(values['cmd_timeout'] * NS)
        self.step_ns = round(values['physics_step'] * NS)
        self.tick_ns = round(values['clock_period'] * NS)
        if self.tick_ns % self.step_ns:
            raise ValueError(f"clock_period ({values['clock_period']} s) must be a multiple of "
                             f"physics_step ({values['physics_step']} s)")
        self.motor = DcMotor(params, self.step_ns / NS)
        self.joint = f'{self.side}_wheel_joint'

        self.state = self.motor.initial_state()
        self.time_ns: int | None = None  # integration frontier: state is at this sim time
        self.voltage = 0.0  # [V] over the last physics step
        self.setpoint = 0.0  # [m/s] in force
        self.setpoint_stamp_ns: int | None = None  # its age reference (None: no command yet)
        # heap of (apply_ns, seq, setpoint, age_ns)
        self.pending: list[tuple[int, int, float, int]] = []
        self.sequence = 0
        # lock-step with a controller: stamps of its answers, the tick waiting for one
        self.command_wait = values['command_wait']  # [s] wall
        self.last_answer_ns: int | None = None
        self.answer_period_ns: int | None = None
        self.expecting = False
        self.deferred_ns: int | None = None  # /clock time whose tick waits for an answer
        self.deferred_since = 0.0  # [s] monotonic

        # /wheel_cmd is created before /clock: when both are waiting, the executor takes the
        # commands first, so a command already delivered is never skipped by the tick.
        # Depth 100 (not 10): a scripted sequence may arrive as a burst of future commands.
        self.cmd_sub = self.create_subscription(WheelSpeeds, '/wheel_cmd', self.cmd_callback,
                                                QoSProfile(depth=100,
                                                           reliability=ReliabilityPolicy.RELIABLE))
        self.clock_sub = self.create_subscription(Clock, '/clock', self.clock_callback,
                                                  QoSProfile(depth=10))
        self.joint_pub = self.create_publisher(JointState, '/joint_states', QoSProfile(depth=10))
        self.wait_timer = self.create_timer(0.05, self.wait_timer_callback,
                                            clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'{self.side} motor: {self.params.motor_model} model, dc gain '
            f'{self.params.dc_gain:.6g} rad/s per V, physics step {self.step_ns / 1e6:g} ms, '
            f'tick {self.tick_ns / 1e6:g} ms, cmd_timeout {self.cmd_timeout_ns / 1e9:g} s')

    # ------------------------------------------------------------------ parameters
    @property
    def params(self) -> RobotParams:
        """The robot parameters in force (the motor's: one copy)."""
        return self.motor.params

    def parameters_callback(self, parameters: list[Parameter]) -> SetParametersResult:
        return validate(self, MOTOR_SPECS, parameters)

    def parameters_applied_callback(self, parameters: list[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name == 'cmd_timeout':
                self.cmd_timeout_ns = round(parameter.value * NS)
            elif parameter.name == 'command_wait':
                self.command_wait = parameter.value
        # only the driver limits may change at run time (the motor model is read-only), so the
        # motor's discretisation stays valid with the new parameters
        self.motor.params = RobotParams.from_mapping(
            {parameter.name: parameter.value for parameter in parameters}, self.params)

    # ------------------------------------------------------------------ commands
    def cmd_callback(self, msg: WheelSpeeds) -> None:
        if not (math.isfinite(msg.left) and math.isfinite(msg.right)):
            self.get_logger().warning(
                f'rejected /wheel_cmd with a non-finite wheel speed (left={msg.left}, '
                f'right={msg.right}); keeping the command in force', throttle_duration_sec=2.0)
            return
        setpoint = msg.left if self.side == 'left' else msg.right
        stamp = stamp_ns(msg.header.stamp)
        frontier = self.time_ns if self.time_ns is not None else 0
        answer = 0 < stamp <= frontier  # answers a tick, not scheduled for the future
        if stamp == 0:
            apply_at, age_reference = frontier, frontier
        elif answer:
            apply_at, age_reference = max(stamp + self.tick_ns, frontier), stamp
        else:
            apply_at, age_reference = stamp, stamp
        if len(self.pending) >= _MAX_PENDING:
            heapq.heappop(self.pending)
            self.get_logger().warning(f'more than {_MAX_PENDING} future commands queued; '
                                      'dropping the earliest', throttle_duration_sec=5.0)
        heapq.heappush(self.pending, (apply_at, self.sequence, setpoint, age_reference))
        self.sequence += 1
        if answer or (stamp == 0 and frontier == self.tick_ns):
            self.note_answer(stamp)  # at t = 0 a zero stamp is the answer to tick 0
        if self.deferred_ns is not None and not self.must_wait(self.deferred_ns):
            self.run_tick(self.deferred_ns)

    def note_answer(self, stamp: int) -> None:
        if self.last_answer_ns is not None:
            if stamp <= self.last_answer_ns:
                return
            gap = stamp - self.last_answer_ns
            self.answer_period_ns = gap if gap <= NS else None
        self.last_answer_ns = stamp
        self.expecting = True

    def must_wait(self, now_ns: int) -> bool:
        """Whether the tick starting at ``now_ns`` needs an answer that has not arrived."""
        if self.command_wait <= 0.0 or not self.expecting or self.last_answer_ns is None:
            return False
        expected = self.last_answer_ns + (self.answer_period_ns or self.tick_ns)
        return expected <= now_ns - self.tick_ns  # it would apply at or before now_ns

    def wait_timer_callback(self) -> None:
        if self.deferred_ns is None or time.monotonic() - self.deferred_since < self.command_wait:
            return
        self.get_logger().warning(
            f'no command answering t = {(self.deferred_ns - self.tick_ns) / 1e9:.3f} s after '
            f'{self.command_wait:g} s (wall); integrating without it, no longer waiting',
            throttle_duration_sec=5.0)
        self.expecting = False
        self.run_tick(self.deferred_ns)

    def apply_due_commands(self, now_ns: int) -> None:
        """Make the latest command due at ``now_ns`` the one in force."""
        while self.pending and self.pending[0][0] <= now_ns:
            _, _, setpoint, age_reference = heapq.heappop(self.pending)
            if self.setpoint_stamp_ns is not None and age_reference < self.setpoint_stamp_ns:
                continue  # older than the command in force
            self.setpoint, self.setpoint_stamp_ns = setpoint, age_reference

    def timeout_at(self) -> int | None:
        """First sim time [ns] at which the command in force is too old, None if none is."""
        if self.setpoint_stamp_ns is None or self.setpoint == 0.0:
            return None
        return self.setpoint_stamp_ns + self.cmd_timeout_ns + 1

    # ------------------------------------------------------------------ integration
    def clock_callback(self, msg: Clock) -> None:
        now = stamp_ns(msg.clock)
        if self.time_ns is None or now + self.tick_ns < self.time_ns:
            if self.time_ns is not None:
                self.get_logger().warning(
                    f'/clock jumped back to {now / 1e9:.3f} s; restarting the motor at rest')
                self.pending.clear()
                self.setpoint, self.setpoint_stamp_ns = 0.0, None
            self.time_ns, self.state = now, self.motor.initial_state()
            self.deferred_ns = None
        if self.deferred_ns is not None:
            return  # still waiting for the controller (the robot re-sent the same tick)
        if now + self.tick_ns > self.time_ns and self.must_wait(now):
            self.deferred_ns, self.deferred_since = now, time.monotonic()
            return
        self.run_tick(now)

    def run_tick(self, now_ns: int) -> None:
        """Integrate the tick [now, now + clock_period) (if not yet done) and publish."""
        self.deferred_ns = None
        target = now_ns + self.tick_ns
        if target > self.time_ns:
            self.integrate_to(target)
        self.publish_state()

    def integrate_to(self, target_ns: int) -> None:
        """Advance the motor from ``time_ns`` to ``target_ns`` in whole physics steps."""
        while self.time_ns < target_ns:
            self.apply_due_commands(self.time_ns)
            timeout = self.timeout_at()
            if timeout is not None and timeout <= self.time_ns:
                self.get_logger().info(
                    f'no command for {self.cmd_timeout_ns / 1e9:g} s (sim time): setpoint 0',
                    throttle_duration_sec=5.0)
                self.setpoint = 0.0
                timeout = None
            until = target_ns
            if self.pending:
                until = min(until, max(self.pending[0][0], self.time_ns + 1))
            if timeout is not None:
                until = min(until, timeout)
            steps = max(1, -(-(until - self.time_ns) // self.step_ns))  # ceil
            steps = min(steps, (target_ns - self.time_ns) // self.step_ns)
            if steps == 0:  # /clock off the physics-step grid: drop the fraction of a step
                self.get_logger().warning(
                    f'/clock {target_ns / 1e9:.9f} s is not on the {self.step_ns / 1e6:g} ms '
                    'physics-step grid; skipping the remainder', throttle_duration_sec=5.0)
                self.time_ns = target_ns
                break
            self.voltage = self.motor.voltage(self.setpoint)
            self.state = self.motor.advance(self.state, self.voltage, steps)[-1]
            self.time_ns += steps * self.step_ns

    def publish_state(self) -> None:
        msg = JointState()
        msg.header.stamp = to_time(self.time_ns)
        msg.name = [self.joint]
        msg.position = [DcMotor.angle(self.state)]
        msg.velocity = [DcMotor.angular_speed(self.state)]
        msg.effort = [float(self.voltage)]
        self.joint_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    try:
        node = MotorNode()
    except (ParameterException, ValueError) as error:
        rclpy.logging.get_logger('motor').error(f'cannot start: {error}')
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
        # rclpy can fail a take while SIGINT shuts the context down: a clean exit all the same
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
