"""Robot node: integrates the wheel states into /odom (eq. 3.9) and owns /clock.

The robot is the clock master of the simulated graph (docs/architecture.md, "Timing"); its
pacing and the wheel odometry are ``wmr_sim.robot_timing``. Per tick of ``clock_period`` [s] of
sim time:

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

odom: frame ``odom_frame_id``, child ``base_frame_id``, pose in the odom frame, twist in the base
frame (REP-105); covariances are zero (the simulated pose is ground truth). With every odom,
``odom -> base_link`` on tf (same stamp, same pose; ``enable_odom_tf``); ``map -> odom``, the
identity, once on tf_static (tf2's static QoS: reliable, transient local, depth 1).
wheel_speeds: the measured wheel rim speeds [m/s], same stamp as odom.

With ``cmd_vel_input`` the robot is what diff_drive_controller is to a real base: it also takes
cmd_vel (geometry_msgs/TwistStamped) and commands the motors on wheel_cmd
(``wmr_sim.cmd_vel``: timeout, speed limits, wheel limit), each wheel command stamped like its
twist so the motors' lock-step holds; a stale twist brakes the base at the tick it times out.

Topic names are relative (``-r __ns:=/r1`` moves them all); ``/clock`` stays absolute, as
rclpy's time source reads it: remap it (``-r /clock:=/r1/clock``) to give a robot its own.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from tf2_msgs.msg import TFMessage
from wmr_common.ros_node import Stopping, log_matches, run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.ros_tf import TF_QOS, TF_STATIC_QOS, transform_message
from wmr_common.stamps import NS, stamp_ns, to_time
from wmr_msgs.msg import WheelSpeeds
from wmr_sim.cmd_vel import CmdVelDrive, WheelCommand
from wmr_sim.kinematics import Pose, body_velocity
from wmr_sim.parameters import ROBOT_PARAMETERS, channel_limits
from wmr_sim.robot_timing import Pacer, WheelOdometry
from wmr_sim.transforms import identity_transform, pose_transform

JOINTS = {'left_wheel_joint': 'left', 'right_wheel_joint': 'right'}
_RESEND = 0.25  # [s] wall time after which an unanswered /clock is sent again


class RobotNode(Node):
    """Clock master and pose integrator of the simulated robot."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('robot', **kwargs)
        self.parameters = ParameterBinder(self, ROBOT_PARAMETERS, self.parameters_changed)
        values = self.parameters.values
        self.values = values
        self.tick_ns = round(values['clock_period'] * NS)
        self.publish_period_ns = max(1, round(NS / values['publish_rate']))
        self.odometry = WheelOdometry((values['x'], values['y'], values['theta']),
                                      values['wheel_separation'], values['wheel_radius'],
                                      values['max_wheel_speed'])
        self.pacer = Pacer(values['real_time_factor'])
        self.next_publish_ns = 0
        self.restart_pacing()

        self.clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(depth=10),
                                               event_callbacks=log_matches(self, '/clock'))
        self.odom_pub = self.create_publisher(Odometry, 'odom', QoSProfile(depth=10),
                                              event_callbacks=log_matches(self, 'odom'))
        self.wheel_speeds_pub = self.create_publisher(WheelSpeeds, 'wheel_speeds',
                                                      QoSProfile(depth=10))
        self.tf_pub = self.create_publisher(TFMessage, 'tf', TF_QOS)
        self.tf_static_pub = self.create_publisher(TFMessage, 'tf_static', TF_STATIC_QOS)
        self.joint_states_sub = self.create_subscription(
            JointState, 'joint_states', self.joint_states_callback, QoSProfile(depth=10))
        self.drive: CmdVelDrive | None = None
        if values['cmd_vel_input']:
            self.drive = CmdVelDrive(
                values['wheel_separation'], values['max_wheel_speed'],
                values['cmd_vel_timeout'], values['clock_period'],
                channel_limits(values, 'linear.x'), channel_limits(values, 'angular.z'))
            self.wheel_cmd_pub = self.create_publisher(
                WheelSpeeds, 'wheel_cmd', QoSProfile(depth=10),
                event_callbacks=log_matches(self, 'wheel_cmd'))
            self.cmd_vel_sub = self.create_subscription(
                TwistStamped, 'cmd_vel', self.cmd_vel_callback, QoSProfile(depth=10))
        self.publish_static_transforms()
        self.get_logger().info(
            f'robot at ({self.pose[0]:g}, {self.pose[1]:g}, {self.pose[2]:g}); tick '
            f'{self.tick_ns / 1e6:g} ms, real_time_factor {values["real_time_factor"]:g}, '
            f'odom at {NS / self.publish_period_ns:g} Hz'
            + ('; driven by cmd_vel' if self.drive is not None else ''))

    @property
    def pose(self) -> Pose:
        """(x [m], y [m], theta [rad]) at the last tick integrated (``odometry.time_ns``)."""
        return self.odometry.pose

    # ------------------------------------------------------------------ parameters
    def parameters_changed(self, changes: dict[str, Any]) -> None:
        if 'max_wheel_speed' in changes:
            self.odometry.max_wheel_speed = changes['max_wheel_speed']
            if self.drive is not None:
                self.drive.max_wheel_speed = changes['max_wheel_speed']
        if 'real_time_factor' in changes:
            self.pacer.real_time_factor = changes['real_time_factor']
        if 'real_time_factor' in changes or 'paused' in changes:
            self.restart_pacing()
        if 'publish_rate' in changes:
            self.publish_period_ns = max(1, round(NS / changes['publish_rate']))
            self.next_publish_ns = self.odometry.time_ns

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
            self.odometry.report(side, stamp, angle, omega)

    def wheels_reported(self, stamp: int) -> bool:
        return self.odometry.reported(stamp)

    def advance_pose(self, target_ns: int) -> None:
        for side, increment in self.odometry.advance(target_ns):
            self.get_logger().warning(
                f'{side} wheel angle jumped by {increment:.3f} rad in one tick (motor '
                'restarted?); resynchronising', throttle_duration_sec=5.0)

    # ------------------------------------------------------------------ cmd_vel
    def cmd_vel_callback(self, msg: TwistStamped) -> None:
        now = self.odometry.time_ns / NS
        try:
            command = self.drive.received(msg.twist.linear.x, msg.twist.angular.z,
                                          stamp_ns(msg.header.stamp) / NS, now)
        except ValueError as error:
            self.get_logger().warning(f'rejected cmd_vel: {error}; keeping the command in '
                                      'force', throttle_duration_sec=2.0)
            return
        if command is None:
            self.get_logger().warning(
                f'ignoring cmd_vel stamped {seconds_text(msg.header.stamp)} s: older than '
                f'cmd_vel_timeout ({self.values["cmd_vel_timeout"]:g} s) at t = {now:.3f} s',
                throttle_duration_sec=2.0)
            return
        self.publish_wheel_command(command)

    def brake_if_stale(self) -> None:
        """With cmd_vel input: brake (one limited step per tick) once the twist is stale."""
        if self.drive is None:
            return
        command = self.drive.expired(self.odometry.time_ns / NS)
        if command is not None:
            self.get_logger().warning('cmd_vel timed out: braking', throttle_duration_sec=5.0)
            self.publish_wheel_command(command)

    def publish_wheel_command(self, command: WheelCommand) -> None:
        message = WheelSpeeds(left=command.left, right=command.right)
        message.header.stamp = to_time(command.stamp_ns)
        message.header.frame_id = self.values['base_frame_id']
        self.wheel_cmd_pub.publish(message)

    # ------------------------------------------------------------------ outputs
    def publish_static_transforms(self) -> None:
        """map -> odom, the identity, once on tf_static (latched)."""
        if not self.values['map_frame_id']:
            return
        transform = identity_transform(self.values['map_frame_id'],
                                       self.values['odom_frame_id'])
        self.tf_static_pub.publish(TFMessage(transforms=[
            transform_message(transform, to_time(self.odometry.time_ns))]))

    def publish_outputs(self) -> None:
        """odom, tf and wheel_speeds at time_ns if due, then /clock."""
        stamp = to_time(self.odometry.time_ns)
        if self.odometry.time_ns >= self.next_publish_ns:
            period = self.publish_period_ns
            self.next_publish_ns = (self.odometry.time_ns // period + 1) * period
            v_left, v_right = self.odometry.wheel_speeds()
            speed, omega = body_velocity(v_left, v_right, self.values['wheel_separation'])
            transform = pose_transform(self.pose, self.values['odom_frame_id'],
                                       self.values['base_frame_id'])
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = transform.parent_frame
            odom.child_frame_id = transform.child_frame
            position, orientation = odom.pose.pose.position, odom.pose.pose.orientation
            position.x, position.y, position.z = transform.translation
            orientation.x, orientation.y, orientation.z, orientation.w = transform.rotation
            odom.twist.twist.linear.x = speed  # base frame: forward speed, eq. 3.5
            odom.twist.twist.angular.z = omega  # eq. 3.3
            self.odom_pub.publish(odom)
            if self.values['enable_odom_tf']:
                self.tf_pub.publish(TFMessage(transforms=[transform_message(transform, stamp)]))
            wheel_speeds = WheelSpeeds(left=v_left, right=v_right)
            wheel_speeds.header.stamp = stamp
            wheel_speeds.header.frame_id = transform.child_frame
            self.wheel_speeds_pub.publish(wheel_speeds)
        self.clock_pub.publish(Clock(clock=stamp))

    # ------------------------------------------------------------------ pacing
    def restart_pacing(self) -> None:
        self.pacer.restart(time.monotonic(), self.odometry.time_ns)

    def run(self, executor: Executor, stopping: Stopping) -> None:
        """The lock-step loop; returns once ``stopping()`` (SIGINT/SIGTERM)."""
        self.restart_pacing()
        self.publish_outputs()
        sent = waiting_since = time.monotonic()
        report_wall, report_sim = sent, self.odometry.time_ns
        while not stopping():
            target = self.odometry.time_ns + self.tick_ns
            if self.wheels_reported(target) and not self.values['paused']:
                self.advance_pose(target)
                self.brake_if_stale()
                deadline = self.pacer.deadline(self.odometry.time_ns, time.monotonic())
                while not stopping() and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=deadline - time.monotonic())
                self.publish_outputs()
                sent = waiting_since = time.monotonic()
                if sent - report_wall >= 10.0:
                    self.get_logger().info(
                        f'sim time {self.odometry.time_ns / NS:.2f} s; real-time factor '
                        f'{(self.odometry.time_ns - report_sim) / NS / (sent - report_wall):.2f}')
                    report_wall, report_sim = sent, self.odometry.time_ns
                continue
            now = time.monotonic()
            if now - sent > _RESEND:  # unanswered (e.g. at start-up, before discovery): again
                if self.values['paused']:
                    waiting_since = now
                elif now - waiting_since > self.values['motor_wait']:
                    self.get_logger().warning(
                        f'waiting for motor(s) {", ".join(self.odometry.missing(target))} to '
                        f'report t = {target / NS:.3f} s; sim time is held',
                        throttle_duration_sec=10.0)
                self.clock_pub.publish(Clock(clock=to_time(self.odometry.time_ns)))
                sent = now
            executor.spin_once(timeout_sec=0.05)


def seconds_text(stamp) -> str:
    return f'{stamp_ns(stamp) / NS:.3f}'


def main(args: list[str] | None = None) -> int:
    return run_node(RobotNode, name='robot', args=args, spin=RobotNode.run)


if __name__ == '__main__':
    sys.exit(main())
