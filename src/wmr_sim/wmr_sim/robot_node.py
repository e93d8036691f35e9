"""Robot node: integrates the wheel states into /odom (eq. 3.9) and owns /clock.

The robot is the clock master of the simulated graph (docs/architecture.md, "Timing"). Per
tick of ``clock_period`` [s] of sim time:

1. with the pose at t known, wait until the wall clock allows t (``real_time_factor``);
2. publish ``/odom`` and ``/wheel_speeds`` stamped t (at ``publish_rate``), then ``/clock`` = t;
3. each motor integrates [t, t + clock_period) and publishes its ``/joint_states`` stamped
   t + clock_period;
4. once both wheels reported, integrate the exact arc from the wheel angle increments
   (as diff_drive_controller's odometry does from encoders), and repeat with t + clock_period.

With ``paused`` true the robot holds sim time (and re-sends /clock so late joiners see it);
starting paused and unpausing once every node is discovered loses no message to discovery.
If a motor does not report within ``motor_wait`` [s] of wall time the robot warns (throttled),
re-sends ``/clock`` and keeps waiting: sim time stops rather than running without a wheel.

/odom: frame ``odom``, child ``base_link``, pose in ``odom``, twist in ``base_link`` (REP-105);
covariances are zero (the simulated pose is ground truth). /wheel_speeds: the measured wheel rim
speeds [m/s], same stamp as /odom.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_msgs.msg import WheelSpeeds
from wmr_sim._ros_params import ROBOT_SPECS, ParameterSpec, declare_parameters, validate
from wmr_sim.kinematics import body_velocity, integrate_arc
from wmr_sim.stamps import NS, stamp_ns, to_time

JOINTS = {'left_wheel_joint': 'left', 'right_wheel_joint': 'right'}
_RESEND = 0.25  # [s] wall time after which an unanswered /clock is sent again
_MAX_LAG = 0.2  # [s] wall time behind schedule after which pacing restarts instead of catching up

ROBOT_NODE_SPECS: dict[str, ParameterSpec] = {
    **{name: ROBOT_SPECS[name] for name in (
        'wheel_separation', 'wheel_radius', 'max_wheel_speed', 'clock_period')},
    'real_time_factor': ParameterSpec(
        1.0, 'sim time per wall time: 1 is real time, > 1 faster; 0 runs as fast as the graph '
        'can (lock-step keeps the result the same)', 0.0, 1e4),
    'publish_rate': ParameterSpec(
        50.0, '/odom and /wheel_speeds rate [Hz of sim time], at most one per tick', 1e-3, 1e6),
    'x': ParameterSpec(0.0, 'initial x of base_link in odom (= map) [m]', -1e6, 1e6,
                       read_only=True),
    'y': ParameterSpec(0.0, 'initial y of base_link in odom (= map) [m]', -1e6, 1e6,
                       read_only=True),
    'theta': ParameterSpec(0.0, 'initial heading, counter-clockwise from x [rad]', -1e3, 1e3,
                           read_only=True),
    'paused': ParameterSpec(
        False, 'hold sim time (e.g. start paused, unpause once every node is discovered)'),
    'motor_wait': ParameterSpec(
        5.0, 'wall time to wait for both motors before warning (sim time is held) [s]',
        0.01, 3600.0),
}


class RobotNode(Node):
    """Clock master and pose integrator of the simulated robot."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('robot', **kwargs)
        self.add_on_set_parameters_callback(self.parameters_callback)
        values = declare_parameters(self, ROBOT_NODE_SPECS)
        self.add_post_set_parameters_callback(self.parameters_applied_callback)
        self.values = values
        self.tick_ns = round(values['clock_period'] * NS)
        self.publish_period_ns = max(1, round(NS / values['publish_rate']))

        self.time_ns = 0
        self.pose = (values['x'], values['y'], values['theta'])  # (x [m], y [m], theta [rad])
        self.angles = {'left': 0.0, 'right': 0.0}  # wheel angles [rad] at time_ns
        self.omegas = {'left': 0.0, 'right': 0.0}  # wheel angular speeds [rad/s] at time_ns
        self.reports: dict[str, tuple[int, float, float]] = {}  # side -> (stamp, angle, omega)
        self.next_publish_ns = 0
        self.restart_pacing()

        self.clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        self.odom_pub = self.create_publisher(Odometry, '/odom', QoSProfile(depth=10))
        self.wheel_speeds_pub = self.create_publisher(WheelSpeeds, '/wheel_speeds',
                                                      QoSProfile(depth=10))
        self.joint_states_sub = self.create_subscription(
            JointState, '/joint_states', self.joint_states_callback, QoSProfile(depth=10))
        self.get_logger().info(
            f'robot at ({self.pose[0]:g}, {self.pose[1]:g}, {self.pose[2]:g}); tick '
            f'{self.tick_ns / 1e6:g} ms, real_time_factor {values["real_time_factor"]:g}, '
            f'/odom at {NS / self.publish_period_ns:g} Hz')

    # ------------------------------------------------------------------ parameters
    def parameters_callback(self, parameters: list[Parameter]) -> SetParametersResult:
        return validate(self, ROBOT_NODE_SPECS, parameters)

    def parameters_applied_callback(self, parameters: list[Parameter]) -> None:
        for parameter in parameters:
            self.values[parameter.name] = parameter.value
            if parameter.name in ('real_time_factor', 'paused'):
                self.restart_pacing()
            elif parameter.name == 'publish_rate':
                self.publish_period_ns = max(1, round(NS / parameter.value))
                self.next_publish_ns = self.time_ns

    # ------------------------------------------------------------------ wheels
    def joint_states_callback(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        for index, name in enumerate(msg.name):
            side = JOINTS.get(name)
            if side is None:
                continue
            if index >= len(msg.position) or index >= len(msg.velocity):
                self.get_logger().warning(f'/joint_states for {name} lacks position or velocity',
                                          throttle_duration_sec=5.0)
                continue
            angle, omega = msg.position[index], msg.velocity[index]
            if not (math.isfinite(angle) and math.isfinite(omega)):
                self.get_logger().warning(f'/joint_states for {name} is not finite; ignored',
                                          throttle_duration_sec=5.0)
                continue
            self.reports[side] = (stamp, angle, omega)

    def wheels_reported(self, stamp: int) -> bool:
        return all(self.reports.get(side, (None,))[0] == stamp for side in ('left', 'right'))

    def wheel_travel(self, side: str, dt: float) -> float:
        """Distance [m] the wheel rolled since the last tick, from its angle increment."""
        _, angle, omega = self.reports[side]
        radius = self.values['wheel_radius']
        increment = angle - self.angles[side]
        limit = 2.0 * self.values['max_wheel_speed'] / radius * dt + 1e-9
        if abs(increment) > limit:  # a motor restarted: take up its new angle, no motion
            self.get_logger().warning(
                f'{side} wheel angle jumped by {increment:.3f} rad in one tick (motor '
                'restarted?); resynchronising', throttle_duration_sec=5.0)
            increment = 0.0
        self.angles[side], self.omegas[side] = angle, omega
        return radius * increment

    def advance_pose(self, target_ns: int) -> None:
        dt = (target_ns - self.time_ns) / NS
        left, right = self.wheel_travel('left', dt), self.wheel_travel('right', dt)
        self.pose = integrate_arc(self.pose, left, right, self.values['wheel_separation'])
        self.time_ns = target_ns

    # ------------------------------------------------------------------ outputs
    def publish_outputs(self) -> None:
        """/odom and /wheel_speeds at time_ns if due, then /clock."""
        stamp = to_time(self.time_ns)
        if self.time_ns >= self.next_publish_ns:
            period = self.publish_period_ns
            self.next_publish_ns = (self.time_ns // period + 1) * period
            radius = self.values['wheel_radius']
            v_left, v_right = radius * self.omegas['left'], radius * self.omegas['right']
            speed, omega = body_velocity(v_left, v_right, self.values['wheel_separation'])
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = 'odom'
            odom.child_frame_id = 'base_link'
            odom.pose.pose.position.x, odom.pose.pose.position.y = self.pose[0], self.pose[1]
            odom.pose.pose.orientation.z = math.sin(0.5 * self.pose[2])
            odom.pose.pose.orientation.w = math.cos(0.5 * self.pose[2])
            odom.twist.twist.linear.x = speed  # base_link frame: forward speed, eq. 3.5
            odom.twist.twist.angular.z = omega  # eq. 3.3
            self.odom_pub.publish(odom)
            wheel_speeds = WheelSpeeds(left=v_left, right=v_right)
            wheel_speeds.header.stamp = stamp
            wheel_speeds.header.frame_id = 'base_link'
            self.wheel_speeds_pub.publish(wheel_speeds)
        self.clock_pub.publish(Clock(clock=stamp))

    # ------------------------------------------------------------------ pacing
    def restart_pacing(self) -> None:
        self.wall_origin = time.monotonic()
        self.sim_origin_ns = self.time_ns

    def deadline(self) -> float:
        """Wall time (monotonic) at which sim time may reach ``time_ns``."""
        factor = self.values['real_time_factor']
        if factor <= 0.0:
            return 0.0
        due = self.wall_origin + (self.time_ns - self.sim_origin_ns) / NS / factor
        if time.monotonic() - due > _MAX_LAG:  # cannot keep up: do not burst to catch up
            self.restart_pacing()
            return self.wall_origin
        return due

    def run(self, executor: SingleThreadedExecutor) -> None:
        """The lock-step loop; returns when the context shuts down."""
        self.restart_pacing()
        self.publish_outputs()
        sent = waiting_since = time.monotonic()
        report_wall, report_sim = sent, self.time_ns
        while self.context.ok():
            target = self.time_ns + self.tick_ns
            if self.wheels_reported(target) and not self.values['paused']:
                self.advance_pose(target)
                deadline = self.deadline()
                while self.context.ok() and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=deadline - time.monotonic())
                self.publish_outputs()
                sent = waiting_since = time.monotonic()
                if sent - report_wall >= 10.0:
                    self.get_logger().info(
                        f'sim time {self.time_ns / NS:.2f} s; real-time factor '
                        f'{(self.time_ns - report_sim) / NS / (sent - report_wall):.2f}')
                    report_wall, report_sim = sent, self.time_ns
                continue
            now = time.monotonic()
            if now - sent > _RESEND:  # unanswered (e.g. at start-up, before discovery): again
                if self.values['paused']:
                    waiting_since = now
                elif now - waiting_since > self.values['motor_wait']:
                    missing = [f'{side} (last stamp '
                               f'{self.reports[side][0] / NS if side in self.reports else "none"})'
                               for side in ('left', 'right')
                               if self.reports.get(side, (None,))[0] != target]
                    self.get_logger().warning(
                        f'waiting for motor(s) {", ".join(missing)} to report t = '
                        f'{target / NS:.3f} s; sim time is held', throttle_duration_sec=10.0)
                self.clock_pub.publish(Clock(clock=to_time(self.time_ns)))
                sent = now
            executor.spin_once(timeout_sec=0.05)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    try:
        node = RobotNode()
    except (ParameterException, ValueError) as error:
        rclpy.logging.get_logger('robot').error(f'cannot start: {error}')
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.run(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
        # rclpy can fail a take while SIGINT shuts the context down: a clean exit all the same
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
