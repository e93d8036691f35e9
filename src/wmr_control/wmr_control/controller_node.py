"""Controller node: drives the robot to a goal or along a plan with one of the 15 laws.

Subscribes ``/odom`` (nav_msgs/Odometry), ``/goal_pose`` (geometry_msgs/PoseStamped,
frame ``odom`` or ``map``) and ``/waypoints`` (nav_msgs/Path, transient local, so a
controller started after the planner still gets the plan). Publishes
``/wheel_cmd`` (wmr_msgs/WheelSpeeds) and ``/controller/state``
(wmr_msgs/ControllerState) every control step, on sim time.

The node only converts messages and parameters; the control is
``wmr_control.waypoints.WaypointFollower`` (the same core the batch simulator and the
reproduction script use).

Timing: a control step is due at every multiple t of ``1 / control_rate`` of sim time
and uses the odometry of that instant when the robot publishes one for it. The robot
publishes ``/odom`` stamped t just before ``/clock`` = t, but this node may see the
clock first, or see the next clock before the odometry; so a due step whose odometry is
expected (the robot's odometry period has elapsed since the last one received) waits
for it, and steps run, in order, from both the timer and the odometry callback. Each
command is stamped with its instant t, and the motors apply it from the next tick
(docs/architecture.md, "Timing"): the graph then computes exactly what the batch
simulator does with ``command_latency`` of one tick.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time

from wmr_control.laws import LAW_NAMES, make_law
from wmr_control.pid import PidGains
from wmr_control.waypoints import FollowerConfig, FollowerStep, WaypointFollower
from wmr_msgs.msg import ControllerState, WheelSpeeds

ACCEPTED_FRAMES = ('odom', 'map')  # coincide in the simulator (docs/architecture.md)
CATCH_UP = 1_000_000_000  # [ns] further behind sim time than this, skip ahead instead

_FOLLOWER = FollowerConfig()  # the core's defaults are the node's defaults
_ANGLE = (1e-3, math.pi)  # [rad] range of the governor thresholds

# name -> (default, description, (low, high) or None)
PARAMETERS: dict[str, tuple[Any, str, tuple[float, float] | None]] = {
    'law': ('f3mpi', 'control law, one of: ' + ' '.join(LAW_NAMES), None),
    'control_rate': (100.0, 'control steps per second of sim time [Hz]', (1.0, 1000.0)),
    'odom_timeout': (0.5, 'odometry older than this stops the wheel commands [s]',
                     (0.01, 60.0)),
    'goal_tolerance': (_FOLLOWER.goal_tolerance,
                       'the last waypoint is reached inside this radius [m]', (1e-3, 10.0)),
    'switching_radius': (_FOLLOWER.switching_radius,
                         'an intermediate waypoint is done inside this radius [m]', (1e-3, 10.0)),
    'lookahead': (_FOLLOWER.lookahead,
                  'path following: the heading error points at a carrot this far ahead on '
                  'the current segment [m]', (1e-3, 100.0)),
    'corner_slowdown_heading': (_FOLLOWER.corner_slowdown_heading,
                                'path following: full forward speed up to this heading '
                                'error [rad]', _ANGLE),
    'corner_stop_heading': (_FOLLOWER.corner_stop_heading,
                            'path following: turn in place beyond this heading error [rad]',
                            _ANGLE),
    'goal_slowdown_heading': (_FOLLOWER.goal_slowdown_heading,
                              'go to goal: full forward speed up to this heading error [rad]',
                              _ANGLE),
    'goal_stop_heading': (_FOLLOWER.goal_stop_heading,
                          'go to goal: turn in place beyond this heading error [rad]', _ANGLE),
    'max_wheel_speed': (_FOLLOWER.max_wheel_speed,
                        'wheel speed limit and top of the fuzzy output universe (fig. 3.14) '
                        '[m/s]', (1e-3, 100.0)),
    'fuzzy.heading_universe': (_FOLLOWER.heading_universe,
                               'fuzzy heading error universe is +-this (thesis: 1) [rad]', _ANGLE),
    'fuzzy.distance_universe': (_FOLLOWER.distance_universe,
                                "fuzzy distance universe top [m]; 0 = each leg's initial "
                                'distance to its waypoint (thesis: the initial distance to '
                                'the goal)', (0.0, 1e4)),
    'fuzzy.min_distance_universe': (_FOLLOWER.min_distance_universe,
                                    'floor of the automatic distance universe [m]', (1e-3, 1e4)),
    'pid.use_thesis_gains': (True, 'true: the gains of tables 4.1-4.5 for the thesis target '
                                   'nearest in distance; false: pid.kp, pid.ki, pid.kd', None),
    'pid.kp': (1.0, 'proportional gain (used when pid.use_thesis_gains is false) [1/s]',
               (0.0, 1e4)),
    'pid.ki': (0.0, 'integral gain (used when pid.use_thesis_gains is false) [1/s^2]',
               (0.0, 1e4)),
    'pid.kd': (0.0, 'derivative gain (used when pid.use_thesis_gains is false) [-]',
               (0.0, 1e4)),
    'pid.derivative_filter': (PidGains(kp=0.0).derivative_filter,
                              'time constant of the derivative low-pass (used when '
                              'pid.use_thesis_gains is false; the thesis gains keep this '
                              'default) [s]', (0.0, 10.0)),
}


def _descriptor(name: str) -> ParameterDescriptor:
    default, description, bounds = PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, description=description)
    if bounds is not None:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
    if name == 'law':
        descriptor.additional_constraints = 'one of: ' + ', '.join(LAW_NAMES)
    return descriptor


def yaw_of(quaternion) -> float:
    """Heading [rad] of a geometry_msgs/Quaternion (rotation about z, REP-103)."""
    q = quaternion
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def warm_up() -> None:
    """Compile (or load from numba's cache) the fuzzy kernels before the first control step."""
    make_law('f3m', distance=1.0).compute(0.5, 0.1, 0.01)


def _finite(*values: float) -> bool:
    return all(math.isfinite(value) for value in values)


class ControllerNode(Node):
    """Thin adapter around ``WaypointFollower``."""

    def __init__(self) -> None:
        super().__init__('controller')
        for name, (default, _description, _bounds) in PARAMETERS.items():
            self.declare_parameter(name, default, _descriptor(name))
        initial = self.parameters_callback([self.get_parameter(name) for name in PARAMETERS])
        if not initial.successful:
            raise ValueError(initial.reason)
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.add_post_set_parameters_callback(self.parameters_applied_callback)

        self.follower = WaypointFollower(self._param('law'), self._follower_config(),
                                         gains=self._gains())
        warm_up()
        self._pose: tuple[float, float, float] | None = None
        self._pose_stamp_ns: int | None = None  # sim time of the odometry [ns]
        self._odom_period_ns: int | None = None  # spacing of the last two odometry stamps
        self._pending_plan: list[tuple[float, float]] | None = None
        self._next_step_ns: int | None = None  # sim time of the next control step
        self._cache_step_parameters()

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.wheel_publisher = self.create_publisher(
            WheelSpeeds, '/wheel_cmd', reliable,
            event_callbacks=PublisherEventCallbacks(matched=self.wheel_cmd_matched_callback))
        self.state_publisher = self.create_publisher(ControllerState, '/controller/state',
                                                     reliable)
        self.create_subscription(Odometry, '/odom', self.odom_callback, reliable)
        self.create_subscription(PoseStamped, '/goal_pose', self.goal_callback, reliable)
        self.create_subscription(Path, '/waypoints', self.waypoints_callback, latched)
        self.timer = self.create_timer(1.0 / self._param('control_rate'), self.timer_callback)
        self.get_logger().info(f'controller ready: law {self.follower.law_name}, '
                               f'{self._param("control_rate"):g} Hz')

    # ------------------------------------------------------------------ parameters

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _cache_step_parameters(self) -> None:
        """The parameters every control step reads, kept on the node (refreshed on change)."""
        self._period_ns = round(1e9 / self._param('control_rate'))  # [ns] control period
        self._odom_timeout = self._param('odom_timeout')  # [s]

    def _follower_config(self, values: dict[str, Any] | None = None) -> FollowerConfig:
        get = (lambda name: values[name]) if values is not None else self._param
        return FollowerConfig(
            goal_tolerance=get('goal_tolerance'), switching_radius=get('switching_radius'),
            lookahead=get('lookahead'),
            corner_slowdown_heading=get('corner_slowdown_heading'),
            corner_stop_heading=get('corner_stop_heading'),
            goal_slowdown_heading=get('goal_slowdown_heading'),
            goal_stop_heading=get('goal_stop_heading'),
            max_wheel_speed=get('max_wheel_speed'),
            heading_universe=get('fuzzy.heading_universe'),
            distance_universe=get('fuzzy.distance_universe'),
            min_distance_universe=get('fuzzy.min_distance_universe'))

    def _gains(self, values: dict[str, Any] | None = None) -> PidGains | None:
        get = (lambda name: values[name]) if values is not None else self._param
        if get('pid.use_thesis_gains'):
            return None
        return PidGains(kp=get('pid.kp'), ki=get('pid.ki'), kd=get('pid.kd'),
                        derivative_filter=get('pid.derivative_filter'))

    def parameters_callback(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate a parameter change as a whole; reject it with a reason."""
        values = {name: self._param(name) for name in PARAMETERS}
        for parameter in parameters:
            if parameter.name not in PARAMETERS:
                continue
            default = PARAMETERS[parameter.name][0]
            value = parameter.value
            if isinstance(default, float) and isinstance(value, int) \
                    and not isinstance(value, bool):
                value = float(value)
            if type(value) is not type(default):
                return SetParametersResult(
                    successful=False,
                    reason=f'{parameter.name} must be a {type(default).__name__}, '
                           f'got {value!r}')
            values[parameter.name] = value
        law = values['law']
        if law not in LAW_NAMES:
            return SetParametersResult(
                successful=False,
                reason=f'unknown law {law!r}; valid laws are: {", ".join(LAW_NAMES)}')
        for name, (_default, _description, bounds) in PARAMETERS.items():
            value = values[name]
            if bounds is not None and not (math.isfinite(value)
                                           and bounds[0] <= value <= bounds[1]):
                return SetParametersResult(
                    successful=False,
                    reason=f'{name} must be in [{bounds[0]:g}, {bounds[1]:g}], got {value!r}')
        try:
            self._follower_config(values)
            self._gains(values)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def parameters_applied_callback(self, parameters: list[Parameter]) -> None:
        names = {parameter.name for parameter in parameters}
        if 'control_rate' in names:
            self.timer.cancel()
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / self._param('control_rate'),
                                           self.timer_callback)
            self._next_step_ns = None
        self._cache_step_parameters()
        config, law, gains = self._follower_config(), self._param('law'), self._gains()
        law_changed = law != self.follower.law_name or gains != self.follower.gains
        if config != self.follower.config or law_changed:
            self.follower.config = config
            self.follower.set_law(law, gains)  # one fresh law for the new config and gains
        if law_changed:
            self.get_logger().info(f'law set to {law}'
                                   + ('' if gains is None else f' with gains {gains}'))

    def wheel_cmd_matched_callback(self, status) -> None:
        self.get_logger().info(f'/wheel_cmd: {status.current_count} subscription(s) matched')

    # ------------------------------------------------------------------ inputs

    def odom_callback(self, message: Odometry) -> None:
        position = message.pose.pose.position
        theta = yaw_of(message.pose.pose.orientation)
        if not _finite(position.x, position.y, theta):
            self.get_logger().warning('ignoring odometry with non-finite pose',
                                      throttle_duration_sec=2.0)
            return
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        if stamp == 0:  # unstamped: take it as now
            stamp = self.get_clock().now().nanoseconds
        if self._pose_stamp_ns is not None and stamp > self._pose_stamp_ns:
            self._odom_period_ns = stamp - self._pose_stamp_ns
        self._pose = (position.x, position.y, theta)
        self._pose_stamp_ns = stamp
        if self._pending_plan is not None:
            plan, self._pending_plan = self._pending_plan, None
            self._set_plan(plan)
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
        if not _finite(*point):
            self.get_logger().warning(f'ignoring non-finite goal {point}; '
                                      'the current plan continues')
            return
        self.get_logger().info(f'new goal ({point[0]:.3f}, {point[1]:.3f}) m')
        self._set_plan([point])

    def waypoints_callback(self, message: Path) -> None:
        if not self._plan_frame_ok(message.header.frame_id, 'waypoints'):
            return
        plan = [(pose.pose.position.x, pose.pose.position.y) for pose in message.poses]
        bad = [k for k, point in enumerate(plan) if not _finite(*point)]
        if bad:
            self.get_logger().warning(f'ignoring waypoints with non-finite points at '
                                      f'{bad[:5]}; the current plan continues')
            return
        if plan:
            self.get_logger().info(f'new plan: {len(plan)} waypoints to '
                                   f'({plan[-1][0]:.3f}, {plan[-1][1]:.3f}) m')
        else:
            self.get_logger().info('empty plan: stopping')
        self._set_plan(plan)

    def _set_plan(self, plan: list[tuple[float, float]]) -> None:
        if self._pose is None and plan:
            self._pending_plan = plan  # set once the first odometry gives the start
            return
        self.follower.set_plan(plan, self._pose or (0.0, 0.0, 0.0))

    # ------------------------------------------------------------------ control

    def timer_callback(self) -> None:
        self._run_due_steps()

    def _run_due_steps(self) -> None:
        """Run every control step that is due and whose odometry is here, in order."""
        if self._pose is None or self._pose_stamp_ns is None:
            return  # no odometry: nothing to the wheels (the motors' cmd_timeout stops them)
        now = self.get_clock().now().nanoseconds
        period = self._period_ns
        if self._next_step_ns is None or now - self._next_step_ns > CATCH_UP \
                or self._next_step_ns - now > period:
            self._next_step_ns = now - now % period  # start, resume, or sim time jumped back
        # behind sim time (busy, or before the motors lock-step with us): answer every
        # missed instant in order, so the motors see one answer per period and wait for us
        while self._next_step_ns <= now:
            due = self._next_step_ns
            age = (due - self._pose_stamp_ns) * 1e-9
            if age > self._odom_timeout:
                self.get_logger().warning(
                    f'odometry is {age:.2f} s old: not commanding the wheels',
                    throttle_duration_sec=2.0)
                self._next_step_ns = now + period - now % period
                return
            if self._odom_period_ns is not None \
                    and due - self._pose_stamp_ns >= self._odom_period_ns:
                return  # odometry for this instant is on its way: its callback runs the step
            self._control_step(due, period * 1e-9)
            self._next_step_ns = due + period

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
        command = WheelSpeeds()
        command.header.stamp = stamp
        command.header.frame_id = 'base_link'
        command.left, command.right = float(step.command.left), float(step.command.right)
        self.wheel_publisher.publish(command)
        state = ControllerState()
        state.header.stamp = stamp
        state.header.frame_id = 'base_link'
        state.law = self.follower.law_name
        state.distance_error = float(step.distance_error)
        state.heading_error = float(step.heading_error)
        state.left_command, state.right_command = command.left, command.right
        state.waypoint_index = int(step.waypoint_index)
        state.waypoint_count = int(step.waypoint_count)
        state.goal_reached = bool(step.goal_reached)
        self.state_publisher.publish(state)


def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = ControllerNode()
    except (ParameterException, ValueError) as error:
        rclpy.logging.get_logger('controller').error(f'cannot start: {error}')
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
