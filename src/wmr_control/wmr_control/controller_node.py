"""Controller node: drives the robot to a goal or along a plan with one of the 15 laws.

Subscribes ``odom`` (nav_msgs/Odometry), ``goal_pose`` (geometry_msgs/PoseStamped,
frame ``odom`` or ``map``) and ``waypoints`` (nav_msgs/Path, transient local, so a
controller started after the planner still gets the plan). Publishes, every control step
on sim time, the command (``command_output``: ``wheel_cmd``, wmr_msgs/WheelSpeeds for the
motors, or ``cmd_vel``, geometry_msgs/TwistStamped for a diff-drive base: v = (V_R + V_L) / 2,
omega = (V_R - V_L) / L, eq. 3.3, 3.5) and ``controller/state`` (wmr_msgs/ControllerState,
with the stamp of the plan it follows). Names are relative: ``-r __ns:=/r1`` moves them all.

The node only converts messages and parameters; the control is
``wmr_control.waypoints.WaypointFollower`` (the same core the batch simulator and the
reproduction script use).

Timing: a control step is due at every multiple t of ``1 / control_rate`` of sim time
and uses the odometry of that instant when the robot publishes one for it
(``wmr_control.step_scheduler`` decides which steps are due, from the timer and the
odometry callback). Each command is stamped with its instant t, and the motors apply it
from the next tick (docs/architecture.md, "Timing"): the graph then computes exactly what
the batch simulator does with ``command_latency`` of one tick.

Inputs that carry a position (goal, waypoints, odometry) are refused with a warning when a
coordinate is not finite or beyond ``wmr_common.geometry.MAX_COORDINATE``; the node keeps
its plan and keeps running.

Collision monitor (issue 12): once a ``scan`` (sensor_msgs/LaserScan, frame ``base_link``)
has arrived, every wheel command of the law passes through
``wmr_control.collision_monitor.CollisionMonitor`` (``collision_monitor.*``): slowed down by
what the laser sees in the slowdown zone ahead, stopped (turning allowed) by what is in the
stop zone, stopped when the latest scan is older than ``scan_timeout``; a new plan releases
what it holds. ``controller/state`` carries its action, reason and stop count. Without a scan
(a static run) commands pass exactly as before.
"""

from __future__ import annotations

import math
import sys
from collections import OrderedDict
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import LaserScan

from wmr_common.geometry import position_problem, scan_points, yaw_of
from wmr_common.ros_node import log_matches, run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.stamps import stamp_ns
from wmr_control.collision_monitor import Action, CollisionMonitor
from wmr_control.laws import make_law
from wmr_control.parameters import (
    CONTROLLER_PARAMETERS,
    collision_monitor_params,
    follower_config,
    pid_gains,
)
from wmr_control.step_scheduler import StepScheduler
from wmr_control.waypoints import FollowerStep, WaypointFollower
from wmr_control.wheels import WheelSpeeds as WheelCommand
from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.kinematics import body_velocity

ACCEPTED_FRAMES = ('odom', 'map')  # coincide in the simulator (docs/architecture.md)


def warm_up() -> None:
    """Compile (or load from numba's cache) the fuzzy kernels before the first control step."""
    make_law('f3m', distance=1.0).compute(0.5, 0.1, 0.01)


class ControllerNode(Node):
    """Thin adapter around ``WaypointFollower`` and ``StepScheduler``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('controller', **kwargs)
        self.parameters = ParameterBinder(self, CONTROLLER_PARAMETERS, self.parameters_changed)
        values = self.parameters.values
        self.follower = WaypointFollower(values['law'], follower_config(values),
                                         gains=pid_gains(values))
        warm_up()
        self._pose: tuple[float, float, float] | None = None
        self._pending_plan: tuple[list[tuple[float, float]], Any] | None = None
        self._plan_stamp = Time().to_msg()  # header stamp of the plan last taken
        self.scheduler = StepScheduler(self._period_ns(), values['odom_timeout'])
        self.monitor = CollisionMonitor(collision_monitor_params(values))
        self._scan_seen = False  # the monitor filters from the first scan on
        # the latest scan's points in odom (= map) and its stamp [s]: re-expressed in the
        # robot's frame at every control step (Nav2's base_shift_correction), so a late scan
        # is not read as if the robot had not moved or turned since
        self._scan_world: tuple[np.ndarray, float] | None = None
        self._odom_poses: OrderedDict[int, tuple[float, float, float]] = OrderedDict()

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.cmd_vel = values['command_output'] == 'cmd_vel'
        command_type, command_topic = ((TwistStamped, 'cmd_vel') if self.cmd_vel
                                       else (WheelSpeeds, 'wheel_cmd'))
        self.command_publisher = self.create_publisher(
            command_type, command_topic, reliable,
            event_callbacks=log_matches(self, command_topic))
        self.state_publisher = self.create_publisher(
            ControllerState, 'controller/state', reliable,
            event_callbacks=log_matches(self, 'controller/state'))
        self.create_subscription(Odometry, 'odom', self.odom_callback, reliable)
        self.create_subscription(PoseStamped, 'goal_pose', self.goal_callback, reliable)
        self.create_subscription(Path, 'waypoints', self.waypoints_callback, latched)
        self.create_subscription(LaserScan, 'scan', self.scan_callback,
                                 QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
        self.timer = self.create_timer(1.0 / values['control_rate'], self.timer_callback)
        self.get_logger().info(f'controller ready: law {self.follower.law_name}, '
                               f'{values["control_rate"]:g} Hz, commands on '
                               f'{self.command_publisher.topic_name}')

    # ------------------------------------------------------------------ parameters

    def _period_ns(self) -> int:
        return round(1e9 / self.parameters['control_rate'])  # [ns] control period

    def parameters_changed(self, changes: dict[str, Any]) -> None:
        values = self.parameters.values
        if 'control_rate' in changes:
            self.timer.cancel()
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / values['control_rate'], self.timer_callback)
            self.scheduler.set_period(self._period_ns())
        self.scheduler.odom_timeout = values['odom_timeout']
        config, law, gains = follower_config(values), values['law'], pid_gains(values)
        law_changed = law != self.follower.law_name or gains != self.follower.gains
        if config != self.follower.config or law_changed:
            self.follower.config = config
            self.follower.set_law(law, gains)  # one fresh law for the new config and gains
        if law_changed:
            self.get_logger().info(f'law set to {law}'
                                   + ('' if gains is None else f' with gains {gains}'))
        monitor = collision_monitor_params(values)
        if monitor != self.monitor.params:
            self.monitor.params = monitor

    # ------------------------------------------------------------------ inputs

    def odom_callback(self, message: Odometry) -> None:
        position = message.pose.pose.position
        theta = yaw_of(message.pose.pose.orientation)
        problem = position_problem(position.x, position.y) or (
            None if math.isfinite(theta) else f'heading {theta} is not finite')
        if problem is not None:
            self.get_logger().warning(f'ignoring odometry with an unusable pose: {problem}',
                                      throttle_duration_sec=2.0)
            return
        stamp = stamp_ns(message.header.stamp)
        if stamp == 0:  # unstamped: take it as now
            stamp = self.get_clock().now().nanoseconds
        self.scheduler.odometry(stamp)
        self._pose = (position.x, position.y, theta)
        self._odom_poses[stamp] = self._pose
        while len(self._odom_poses) > 200:
            self._odom_poses.popitem(last=False)
        if self._pending_plan is not None:
            (plan, stamp), self._pending_plan = self._pending_plan, None
            self._set_plan(plan, stamp)
        self._run_due_steps()

    def _plan_frame_ok(self, frame_id: str, what: str) -> bool:
        if frame_id and frame_id not in ACCEPTED_FRAMES:
            self.get_logger().warning(f'ignoring {what} in frame {frame_id!r}: '
                                      f'expected one of {", ".join(ACCEPTED_FRAMES)}')
            return False
        return True

    def goal_callback(self, message: PoseStamped) -> None:
        point = (message.pose.position.x, message.pose.position.y)
        if not self._plan_frame_ok(message.header.frame_id, 'goal'):
            return
        problem = position_problem(*point)
        if problem is not None:
            self.get_logger().warning(f'ignoring goal {point}: {problem}; '
                                      'the current plan continues')
            return
        self.get_logger().info(f'new goal ({point[0]:.3f}, {point[1]:.3f}) m')
        self._set_plan([point], message.header.stamp)

    def waypoints_callback(self, message: Path) -> None:
        if not self._plan_frame_ok(message.header.frame_id, 'waypoints'):
            return
        plan = [(pose.pose.position.x, pose.pose.position.y) for pose in message.poses]
        bad = [(k, problem) for k, point in enumerate(plan)
               if (problem := position_problem(*point)) is not None]
        if bad:
            self.get_logger().warning(
                f'ignoring waypoints with unusable points at {[k for k, _ in bad[:5]]} '
                f'({bad[0][1]}); the current plan continues')
            return
        if plan:
            self.get_logger().info(f'new plan: {len(plan)} waypoints to '
                                   f'({plan[-1][0]:.3f}, {plan[-1][1]:.3f}) m')
        else:
            self.get_logger().info('empty plan: stopping')
        self._set_plan(plan, message.header.stamp)

    def scan_callback(self, message: LaserScan) -> None:
        base_frame = self.parameters['base_frame_id']
        if message.header.frame_id not in ('', base_frame):
            self.get_logger().warning(f'ignoring a scan in frame {message.header.frame_id!r}: '
                                      f'the collision monitor takes scans in {base_frame!r} '
                                      '(base_frame_id)',
                                      throttle_duration_sec=5.0)
            return
        stamp = stamp_ns(message.header.stamp)
        if stamp == 0:
            stamp = self.get_clock().now().nanoseconds
        pose = self._odom_poses.get(stamp, self._pose)  # the scan's own pose if known
        if pose is None:
            return  # no odometry yet: nowhere to put the points
        try:
            points = scan_points(message.ranges, message.angle_min, message.angle_increment,
                                 message.range_min, message.range_max)
            self.monitor.scan_received(points, stamp * 1e-9)
        except ValueError as error:
            self.get_logger().warning(f'ignoring a scan: {error}', throttle_duration_sec=5.0)
            return
        x, y, theta = pose
        c, s = math.cos(theta), math.sin(theta)
        self._scan_world = (np.column_stack((x + c * points[:, 0] - s * points[:, 1],
                                             y + s * points[:, 0] + c * points[:, 1])),
                            stamp * 1e-9)
        self._scan_seen = True

    def _scan_in_base(self) -> None:
        """Hand the monitor the latest scan as seen from the robot's pose now."""
        if self._scan_world is None or self._pose is None:
            return
        world, stamp = self._scan_world
        x, y, theta = self._pose
        c, s = math.cos(theta), math.sin(theta)
        dx, dy = world[:, 0] - x, world[:, 1] - y
        self.monitor.scan_received(np.column_stack((c * dx + s * dy, -s * dx + c * dy)), stamp)

    def _set_plan(self, plan: list[tuple[float, float]], stamp: Any) -> None:
        if self._pose is None and plan:
            self._pending_plan = (plan, stamp)  # set once the first odometry gives the start
            return
        self.monitor.release()  # a new plan is judged afresh (it may lead away)
        self._plan_stamp = stamp
        try:
            self.follower.set_plan(plan, self._pose or (0.0, 0.0, 0.0))
        except ValueError as error:  # the checks above should make this unreachable
            self.get_logger().error(f'plan refused: {error}; stopping')
            self.follower.clear()

    # ------------------------------------------------------------------ control

    def timer_callback(self) -> None:
        self._run_due_steps()

    def _run_due_steps(self) -> None:
        """Run every control step that is due and whose odometry is here, in order."""
        if self._pose is None:
            return  # no odometry: nothing to the wheels (the motors' cmd_timeout stops them)
        due = self.scheduler.due(self.get_clock().now().nanoseconds)
        dt = self.scheduler.period_ns * 1e-9
        for instant in due.instants:
            self._control_step(instant, dt)
        if due.stale_age is not None:
            self.get_logger().warning(
                f'odometry is {due.stale_age:.2f} s old: not commanding the wheels',
                throttle_duration_sec=2.0)

    def _control_step(self, instant: int, dt: float) -> None:
        try:
            step = self.follower.step(self._pose, dt)
        except ValueError as error:
            self.get_logger().error(f'control step failed: {error}; stopping')
            self.follower.clear()
            step = self.follower.step(self._pose, dt)
        self._publish(step, Time(nanoseconds=instant, clock_type=self.get_clock().clock_type))

    def _publish(self, step: FollowerStep, now: Time) -> None:
        stamp = now.to_msg()
        left, right = float(step.command.left), float(step.command.right)
        action, reason = Action.NONE, 'off'
        if self._scan_seen and self.parameters['collision_monitor.enabled']:
            self._scan_in_base()
            filtered = self.monitor.filter(WheelCommand(left, right), now.nanoseconds * 1e-9)
            left, right = float(filtered.command[0]), float(filtered.command[1])
            action, reason = filtered.action, filtered.reason
        if self.cmd_vel:
            command = TwistStamped()
            linear, angular = body_velocity(left, right, self.parameters['wheel_separation'])
            command.twist.linear.x, command.twist.angular.z = float(linear), float(angular)
        else:
            command = WheelSpeeds(left=left, right=right)
        command.header.stamp = stamp
        command.header.frame_id = self.parameters['base_frame_id']
        self.command_publisher.publish(command)
        state = ControllerState()
        state.header.stamp = stamp
        state.header.frame_id = self.parameters['base_frame_id']
        state.law = self.follower.law_name
        state.distance_error = float(step.distance_error)
        state.heading_error = float(step.heading_error)
        state.left_command, state.right_command = left, right
        state.waypoint_index = int(step.waypoint_index)
        state.waypoint_count = int(step.waypoint_count)
        state.goal_reached = bool(step.goal_reached)
        state.plan_stamp = self._plan_stamp
        state.monitor_action = int(action)
        state.monitor_reason = reason
        state.monitor_stops = int(self.monitor.stops)
        self.state_publisher.publish(state)


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, name='controller', args=args)


if __name__ == '__main__':
    sys.exit(main())
