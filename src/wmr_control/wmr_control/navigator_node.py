"""Navigator node: serves navigate_to_pose (wmr_msgs/action/NavigateToPose), as Nav2's
bt_navigator serves nav2_msgs' NavigateToPose, with wmr's planner and controller.

A goal is planned through ``plan_path`` (wmr_msgs/srv/PlanPath, from the robot's odometry pose,
seed ``planner_seed``), the law is set on the controller (``controller/set_parameters``) when
the goal names one, and the plan is sent on ``waypoints`` (latched, as the planner sends it);
then ``controller/state`` is watched until the goal is reached. Feedback ``feedback_rate``
times a second. The decisions are ``wmr_control.navigation`` (no rclpy); this node converts
messages, calls the services and keeps the goal handles.

- **Bad goals** are accepted and end ABORTED with an ``error_code`` and a sentence in
  ``error_msg`` (INVALID_GOAL, TF_ERROR, INVALID_LAW; the planner's refusals as
  INVALID_PLANNER, INVALID_GOAL or NO_VALID_PATH with its code and words; PLANNER_UNAVAILABLE):
  the action protocol's rejection carries no reason, so a client could not act on one. A goal
  that fails never disturbs the goal being driven.
- **Preemption**: a new goal is planned while the robot keeps driving the current one; when
  its plan is sent, the current goal ends ABORTED with PREEMPTED (Nav2 aborts it too) and the
  robot turns to the new plan without stopping. Of two goals planned at the same time the one
  accepted later is driven.
- **Cancel** sends an empty plan at once, from the cancel callback: the controller's next
  control step commands zero; the goal ends CANCELED (error_code NONE). A goal still being
  planned when canceled ends CANCELED without moving the robot.
- **Markers** on ``navigator/markers`` (visualization_msgs/MarkerArray, latched): the plan
  (line strip), its waypoints (spheres), in map, and the robot's footprint (a circle of
  ``footprint_radius`` in ``base_frame_id``, frame-locked, so tf moves it).

Runs on a multi-threaded executor: each goal's execution blocks its own thread (it waits for
services and polls its progress) while the subscriptions and the other goals go on.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from wmr_common.geometry import position_problem, quaternion_z_w, yaw_of
from wmr_common.ros_executors import MultiThreadedExecutor
from wmr_common.ros_node import Stopping, run_node, spin_until_stopped
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.stamps import stamp_ns, to_time
from wmr_control.navigation import (
    ControllerFailed,
    GoalProgress,
    InvalidLaw,
    NavigationError,
    PlannerUnavailable,
    Preempted,
    StateView,
    check_goal,
    footprint_points,
    planner_failure,
)
from wmr_control.parameters import NAVIGATOR_PARAMETERS
from wmr_msgs.action import NavigateToPose
from wmr_msgs.msg import ControllerState
from wmr_msgs.srv import PlanPath

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# replans may come in bursts: keep several (still transient local, to match the latched plans)
WAYPOINTS_IN = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
RECENT = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
MAP_FRAME = 'map'
RESEND = 5.0  # [s] wall: a service request unanswered this long is sent again (idempotent),
#               then after twice as long, and so on; earlier requests stay pending
POLL = 0.01  # [s] wall between checks while waiting for a service answer
PLAN_ERRORS = {getattr(PlanPath.Response, name): name for name in dir(PlanPath.Response)
               if name.isupper() and isinstance(getattr(PlanPath.Response, name), int)}


class Canceled(Exception):
    """The client canceled the goal before it was driven."""


@dataclass
class GoalRun:
    """One goal's bookkeeping in the node."""

    handle: ServerGoalHandle
    label: str  # short goal id for the logs and PREEMPTED messages
    order: int = 0  # acceptance order: of two goals with a plan, the newer is driven
    progress: GoalProgress | None = None
    preempted_by: str | None = None
    cancel_requested: bool = False


def _duration(seconds: float) -> Duration:
    nanoseconds = max(0, round(seconds * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


class NavigatorNode(Node):
    """Thin adapter: the action server, two service clients, three inputs, two outputs."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('navigator', **kwargs)
        self.parameters = ParameterBinder(self, NAVIGATOR_PARAMETERS)
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.runs: dict[bytes, GoalRun] = {}
        self.active: GoalRun | None = None  # the goal whose plan the controller was sent
        self.order = 0
        self.last_stamp_ns = 0
        self.pose: tuple[float, float, float] | None = None  # odometry (x, y, theta)
        self.pose_stamp_ns = 0  # the odometry's stamp: the feedback pose is from then
        self.speed = 0.0  # [m/s] odometry forward speed

        services = ReentrantCallbackGroup()
        inputs = MutuallyExclusiveCallbackGroup()
        self.waypoints_pub = self.create_publisher(Path, 'waypoints', LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, 'navigator/markers', LATCHED)
        # only the latest pose and the latest states matter: a navigator slower than the
        # robot's 100 Hz x real-time factor drops old ones instead of falling behind
        self.create_subscription(Odometry, 'odom', self.odom_callback, LATEST,
                                 callback_group=inputs)
        self.create_subscription(ControllerState, 'controller/state', self.state_callback,
                                 RECENT, callback_group=inputs)
        self.create_subscription(Path, 'waypoints', self.waypoints_callback, WAYPOINTS_IN,
                                 callback_group=inputs)
        self.plan_client = self.create_client(PlanPath, 'plan_path', callback_group=services)
        self.law_client = self.create_client(SetParameters, 'controller/set_parameters',
                                             callback_group=services)
        self.server = ActionServer(
            self, NavigateToPose, 'navigate_to_pose', execute_callback=self.execute_callback,
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
            callback_group=services)
        self.get_logger().info(
            f'navigator ready: serving {self.resolve_service_name("navigate_to_pose")}, '
            f'planning with {self.resolve_service_name("plan_path")}')

    # ------------------------------------------------------------------ inputs

    def odom_callback(self, message: Odometry) -> None:
        position = message.pose.pose.position
        theta = yaw_of(message.pose.pose.orientation)
        if position_problem(position.x, position.y) is not None or not math.isfinite(theta):
            return  # the controller warns about unusable odometry; the last good pose stays
        with self.lock:
            self.pose = (position.x, position.y, theta)
            self.pose_stamp_ns = stamp_ns(message.header.stamp)
            speed = message.twist.twist.linear.x
            self.speed = speed if math.isfinite(speed) else 0.0

    def state_callback(self, message: ControllerState) -> None:
        view = StateView(stamp_ns(message.plan_stamp), int(message.waypoint_index),
                         int(message.waypoint_count), bool(message.goal_reached),
                         stamp_ns(message.header.stamp))
        with self.lock:
            if self.active is not None and self.active.progress is not None:
                self.active.progress.state(view, time.monotonic())

    def waypoints_callback(self, message: Path) -> None:
        points = [(pose.pose.position.x, pose.pose.position.y) for pose in message.poses]
        with self.lock:
            if self.active is not None and self.active.progress is not None:
                self.active.progress.waypoints_received(stamp_ns(message.header.stamp), points)

    # ------------------------------------------------------------------ action callbacks

    def goal_callback(self, _request: NavigateToPose.Goal) -> GoalResponse:
        # every goal is accepted while running: a bad one ends ABORTED with its reason
        return GoalResponse.REJECT if self.stopping.is_set() else GoalResponse.ACCEPT

    def cancel_callback(self, handle: ServerGoalHandle) -> CancelResponse:
        with self.lock:
            run = self.runs.get(bytes(handle.goal_id.uuid))
            if run is not None:
                run.cancel_requested = True
                if self.active is run:
                    self._stop_locked('canceled')  # zero commands from the next control step
        return CancelResponse.ACCEPT

    def execute_callback(self, handle: ServerGoalHandle) -> NavigateToPose.Result:
        run = GoalRun(handle, bytes(handle.goal_id.uuid).hex()[:8])
        accepted_ns = self.get_clock().now().nanoseconds
        with self.lock:
            self.runs[bytes(handle.goal_id.uuid)] = run
            self.order += 1
            run.order = self.order
        result = NavigateToPose.Result()
        goal = handle.request
        position = goal.pose.pose.position
        try:
            check_goal(position.x, position.y, goal.pose.header.frame_id, goal.law)
            law = goal.law or "the controller's"
            self.get_logger().info(
                f'goal {run.label}: ({position.x:.3f}, {position.y:.3f}) m, law {law}, '
                f'planner {goal.planner_id or "the default"}')
            start = self._wait_for_odometry(run)
            plan = self._plan(run, start, (position.x, position.y), goal)
            self._interrupted(run)
            if goal.law:
                self._set_law(run, goal.law)
            self._drive(run, plan, accepted_ns, (position.x, position.y))
            return self._follow(run, result)
        except Canceled:
            handle.canceled()
            self.get_logger().info(f'goal {run.label} canceled before it was driven')
        except NavigationError as error:
            with self.lock:
                if self.active is run:
                    self._stop_locked('aborted')
            result.error_code, result.error_msg = error.code, str(error)
            handle.abort()
            self.get_logger().warning(f'goal {run.label} aborted: {error}')
        finally:
            with self.lock:
                self.runs.pop(bytes(handle.goal_id.uuid), None)
                if self.active is run:
                    self.active = None
        return result

    # ------------------------------------------------------------------ steps of a goal

    def _interrupted(self, run: GoalRun) -> None:
        """Raise if the goal was canceled, preempted, or the node stops."""
        if self.stopping.is_set():
            raise NavigationError('the navigator is shutting down')
        if run.cancel_requested or run.handle.is_cancel_requested:
            raise Canceled
        with self.lock:
            if run.preempted_by is not None:
                raise Preempted(f'preempted by goal {run.preempted_by}')

    def _wait_for_odometry(self, run: GoalRun) -> tuple[float, float, float]:
        deadline = time.monotonic() + self.parameters['odom_timeout']
        while True:
            with self.lock:
                if self.pose is not None:
                    return self.pose
            self._interrupted(run)
            if time.monotonic() > deadline:
                raise NavigationError(f'no odometry on {self.resolve_topic_name("odom")} within '
                                      f'odom_timeout ({self.parameters["odom_timeout"]:g} s): '
                                      'no pose to plan from')
            time.sleep(POLL)

    def _call(self, run: GoalRun, client, request, timeout: float, what: str):
        """A service answer; None after ``timeout`` [s].

        A request unanswered for RESEND s is sent again (a response sent before the server's
        writer matched this client is lost), the wait doubling each time, and every request
        sent stays pending: the first answer to any of them is taken. An answer that is only
        late (a planner using its whole max_planning_time answers just after 5 s) is never
        thrown away by the resend it provoked.
        """
        deadline = time.monotonic() + timeout
        while not client.wait_for_service(timeout_sec=0.1):
            self._interrupted(run)
            if time.monotonic() > deadline:
                return None
        pending = []
        wait = RESEND
        try:
            while True:
                pending.append(client.call_async(request))
                resend = time.monotonic() + wait
                while not any(future.done() for future in pending):
                    if self.stopping.is_set() or time.monotonic() > min(deadline, resend):
                        break
                    time.sleep(POLL)
                else:
                    return next(future for future in pending if future.done()).result()
                self._interrupted(run)
                if time.monotonic() > deadline:
                    return None
                self.get_logger().info(f'{what}: no answer in {wait:g} s, sending again '
                                       '(the earlier request stays pending)')
                wait *= 2
        finally:
            for future in pending:
                if not future.done():
                    client.remove_pending_request(future)

    def _plan(self, run: GoalRun, start: tuple[float, float, float],
              goal_xy: tuple[float, float], goal: NavigateToPose.Goal) -> Path:
        request = PlanPath.Request(use_start=True, planner_id=goal.planner_id,
                                   seed=self.parameters['planner_seed'], send_waypoints=False)
        request.start.header.frame_id = request.goal.header.frame_id = MAP_FRAME
        request.start.pose.position.x, request.start.pose.position.y = start[:2]
        request.start.pose.orientation.z, request.start.pose.orientation.w = \
            quaternion_z_w(start[2])
        request.goal.pose = goal.pose.pose
        if not math.isfinite(request.goal.pose.orientation.w) or not any(
                (request.goal.pose.orientation.x, request.goal.pose.orientation.y,
                 request.goal.pose.orientation.z, request.goal.pose.orientation.w)):
            request.goal.pose.orientation.w = 1.0  # an unset orientation: facing x
        timeout = self.parameters['planner_timeout']
        response = self._call(run, self.plan_client, request, timeout, 'plan_path')
        if response is None:
            raise PlannerUnavailable(f'{self.resolve_service_name("plan_path")} did not answer '
                                     f'within planner_timeout ({timeout:g} s)')
        if response.error_code != PlanPath.Response.NONE:
            raise planner_failure(response.error_code,
                                  PLAN_ERRORS.get(response.error_code, 'UNKNOWN'),
                                  response.error_msg)
        self.get_logger().info(f'goal {run.label}: plan of {len(response.path.poses)} '
                               f'waypoints, {response.length:.2f} m')
        return response.path

    def _set_law(self, run: GoalRun, law: str) -> None:
        request = SetParameters.Request(
            parameters=[Parameter('law', value=law).to_parameter_msg()])
        timeout = self.parameters['controller_timeout']
        response = self._call(run, self.law_client, request, timeout, 'setting the law')
        if response is None:
            raise ControllerFailed(f'{self.resolve_service_name("controller/set_parameters")} '
                                   f'did not answer within controller_timeout ({timeout:g} s)')
        outcome = response.results[0]
        if not outcome.successful:
            raise InvalidLaw(f'the controller refused law {law!r}: {outcome.reason}')

    def _next_stamp_ns(self) -> int:
        """A plan stamp no plan of this navigator had: the controller echoes it in its state."""
        self.last_stamp_ns = max(self.get_clock().now().nanoseconds, self.last_stamp_ns + 1)
        return self.last_stamp_ns

    def _drive(self, run: GoalRun, plan: Path, accepted_ns: int,
               goal_xy: tuple[float, float]) -> None:
        """Send the plan to the controller; the current goal, if any, is preempted."""
        with self.lock:
            if run.cancel_requested or run.handle.is_cancel_requested:
                raise Canceled
            if self.active is not None and self.active.order > run.order:
                # two goals planned at once: the newer one, already driving, wins
                raise Preempted(f'preempted by goal {self.active.label}, newer, before it was '
                                'driven')
            previous, self.active = self.active, run
            if previous is not None:
                previous.preempted_by = run.label
            stamp = self._next_stamp_ns()
            plan.header.stamp = to_time(stamp)
            plan.header.frame_id = MAP_FRAME
            points = [(pose.pose.position.x, pose.pose.position.y) for pose in plan.poses]
            run.progress = GoalProgress(goal_xy, accepted_ns, stamp, points, time.monotonic())
            self.waypoints_pub.publish(plan)
            self.markers_pub.publish(self._markers(points, plan.header.stamp))
        self.get_logger().info(f'goal {run.label}: driving' + (
            f' (goal {previous.label} preempted)' if previous is not None else ''))

    def _follow(self, run: GoalRun, result: NavigateToPose.Result) -> NavigateToPose.Result:
        """Feedback until the goal is reached (or canceled, preempted, failed)."""
        handle = run.handle
        values = self.parameters.values
        while True:
            if run.cancel_requested or handle.is_cancel_requested:
                with self.lock:
                    if self.active is run:
                        self._stop_locked('canceled')
                self._wait_for_canceling(handle)
                handle.canceled()
                self.get_logger().info(f'goal {run.label} canceled: robot stopped')
                return result
            self._interrupted(run)
            now_ns = self.get_clock().now().nanoseconds
            with self.lock:
                pose, speed, pose_ns = self.pose, self.speed, self.pose_stamp_ns
                done = run.progress.outcome(
                    pose, now_ns, time.monotonic(), goal_tolerance=values['goal_tolerance'],
                    time_limit=values['time_limit'],
                    controller_timeout=values['controller_timeout'], position_ns=pose_ns)
                feedback = run.progress.feedback(pose, speed, now_ns)
            handle.publish_feedback(self._feedback_message(feedback, pose, pose_ns))
            if done:
                handle.succeed()
                self.get_logger().info(
                    f'goal {run.label} reached after {feedback.navigation_time:.2f} s (sim), '
                    f'{feedback.number_of_replans} replan(s)')
                return result
            time.sleep(1.0 / values['feedback_rate'])

    @staticmethod
    def _wait_for_canceling(handle: ServerGoalHandle) -> None:
        # the cancel callback flags the run before rclpy moves the goal to CANCELING; canceled()
        # is only valid from there
        deadline = time.monotonic() + 1.0
        while not handle.is_cancel_requested and time.monotonic() < deadline:
            time.sleep(POLL)

    # ------------------------------------------------------------------ outputs

    def _stop_locked(self, why: str) -> None:
        """An empty plan: the controller commands zero from its next step (lock held)."""
        stop = Path()
        stop.header.stamp = to_time(self._next_stamp_ns())
        stop.header.frame_id = MAP_FRAME
        self.waypoints_pub.publish(stop)
        self.markers_pub.publish(MarkerArray(markers=[Marker(action=Marker.DELETEALL)]))
        self.get_logger().info(f'goal {self.active.label} {why}: empty plan sent')
        self.active = None

    def _feedback_message(self, feedback, pose, pose_ns: int) -> NavigateToPose.Feedback:
        message = NavigateToPose.Feedback()
        # the odometry's stamp, not the navigator's clock: /clock may reach this node after
        # the odometry of the same tick, and a pose stamped before it was measured misleads
        message.current_pose.header.stamp = to_time(pose_ns)
        message.current_pose.header.frame_id = MAP_FRAME
        if pose is not None:
            message.current_pose.pose.position.x, message.current_pose.pose.position.y = pose[:2]
            orientation = message.current_pose.pose.orientation
            orientation.z, orientation.w = quaternion_z_w(pose[2])
        message.distance_remaining = float(feedback.distance_remaining)
        message.navigation_time = _duration(feedback.navigation_time)
        message.estimated_time_remaining = _duration(feedback.estimated_time_remaining)
        message.number_of_replans = int(feedback.number_of_replans)
        return message

    def _markers(self, points: list[tuple[float, float]], stamp) -> MarkerArray:
        values = self.parameters.values
        plan = Marker(ns='plan', id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
        plan.scale.x = 0.05
        plan.color = _color(0.1, 0.6, 0.2)
        waypoints = Marker(ns='waypoints', id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
        waypoints.scale.x = waypoints.scale.y = waypoints.scale.z = 0.25
        waypoints.color = _color(1.0, 0.55, 0.0)
        for marker in (plan, waypoints):
            marker.header.stamp, marker.header.frame_id = stamp, MAP_FRAME
            marker.pose.orientation.w = 1.0
            marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in points]
        footprint = Marker(ns='footprint', id=0, type=Marker.LINE_STRIP, action=Marker.ADD,
                           frame_locked=True)
        footprint.header.frame_id = values['base_frame_id']  # stamp 0: the latest transform
        footprint.pose.orientation.w = 1.0
        footprint.scale.x = 0.03
        footprint.color = _color(0.2, 0.4, 1.0)
        footprint.points = [Point(x=x, y=y, z=0.0)
                            for x, y in footprint_points(values['footprint_radius'])]
        return MarkerArray(markers=[plan, waypoints, footprint])

    # ------------------------------------------------------------------ running

    def run(self, executor: Executor, stopping: Stopping) -> None:
        """Spin until a signal; then end every goal (aborted, the robot stopped) and let the
        executions return before the executor shuts down."""
        spin_until_stopped(self, executor, stopping)
        self.stopping.set()
        deadline = time.monotonic() + 2.0
        while self.runs and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)


def main(args: list[str] | None = None) -> int:
    return run_node(NavigatorNode, name='navigator', args=args, spin=NavigatorNode.run,
                    executor=lambda: MultiThreadedExecutor(num_threads=6))


if __name__ == '__main__':
    sys.exit(main())
