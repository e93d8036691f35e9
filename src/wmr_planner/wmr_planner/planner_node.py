"""Planner node: serves /plan_path (wmr_msgs/srv/PlanPath) on an occupancy grid.

A thin adapter around :func:`wmr_planner.planning.plan_path`: it declares the parameters of
:data:`wmr_planner.config.PARAMETERS`, converts messages, calls the core and maps every
:class:`~wmr_planner.errors.PlannerError` to its PlanPath code. Publishes (all reliable,
transient local, depth 1, frame ``map``): ``/map`` (the un-inflated grid), ``/plan`` (the
latest plan as driven), ``/planner/pheromone`` (the latest ACO pheromone scaled to 0-100) and,
for requests with ``send_waypoints``, ``/waypoints`` (the same plan, for the controller).
Requests run on a multi-threaded executor, so concurrent clients are all answered.
"""

from __future__ import annotations

import array
import math
import sys
import threading
import time
import traceback

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from wmr_msgs.srv import PlanPath
from wmr_planner.config import (
    PARAMETERS,
    PlannerConfig,
    build_config,
    build_grid,
    check_size,
    planning_grid,
)
from wmr_planner.errors import GoalOutsideMap, InvalidMap, PlannerError, StartOutsideMap
from wmr_planner.grid import OccupancyGrid, PlanningGrid
from wmr_planner.planning import plan_path, warm_up
from wmr_planner.result import Budget

MAP_FRAME = 'map'
# In the simulator map and odom coincide; there is no TF tree to transform other frames.
ACCEPTED_FRAMES = ('', 'map', 'odom')

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
# Deep enough that a burst of concurrent requests is queued, not dropped.
SERVICE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


def descriptor(parameter) -> ParameterDescriptor:
    """A ParameterDescriptor with the description and (for numbers) the inclusive range."""
    result = ParameterDescriptor(description=parameter.description)
    if parameter.low is not None:
        if isinstance(parameter.default, float):
            result.floating_point_range = [FloatingPointRange(
                from_value=float(parameter.low), to_value=float(parameter.high), step=0.0)]
        else:
            result.integer_range = [IntegerRange(
                from_value=int(parameter.low), to_value=int(parameter.high), step=0)]
    return result


def yaw_of(orientation) -> float:
    """[rad] yaw of a quaternion about z."""
    return math.atan2(2.0 * (orientation.w * orientation.z + orientation.x * orientation.y),
                      1.0 - 2.0 * (orientation.y ** 2 + orientation.z ** 2))


def grid_from_message(message: OccupancyGridMsg, config: PlannerConfig) -> PlanningGrid:
    """The request's map, checked (size, layout, resolution, unrotated origin) and inflated."""
    info = message.info
    check_size(info.width, info.height, config.max_cells)
    origin = info.origin
    values = (origin.position.x, origin.position.y, origin.orientation.x,
              origin.orientation.y, origin.orientation.z, origin.orientation.w)
    if not all(math.isfinite(v) for v in values):
        raise InvalidMap('map origin must be finite')
    q = origin.orientation
    norm = math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2)
    if norm > 0.0 and (abs(q.x) > 1e-9 or abs(q.y) > 1e-9 or abs(yaw_of(q)) > 1e-9):
        raise InvalidMap('rotated map origins are not supported (origin orientation must be '
                         'the identity)')
    data = np.frombuffer(bytes(message.data), dtype=np.int8)
    occupancy = OccupancyGrid.from_row_major(data, info.width, info.height, info.resolution,
                                             (origin.position.x, origin.position.y))
    return planning_grid(occupancy, config)


def occupancy_message(occupancy: OccupancyGrid, data: np.ndarray, stamp) -> OccupancyGridMsg:
    message = OccupancyGridMsg()
    message.header.frame_id = MAP_FRAME
    message.header.stamp = stamp
    message.info.map_load_time = stamp
    message.info.resolution = float(occupancy.resolution)
    message.info.width, message.info.height = occupancy.width, occupancy.height
    message.info.origin.position.x, message.info.origin.position.y = occupancy.origin
    message.info.origin.orientation.w = 1.0
    message.data = array.array('b', np.ascontiguousarray(data, dtype=np.int8).tobytes())
    return message


def path_message(points: np.ndarray, goal_orientation, stamp) -> Path:
    """Poses along the points, each facing its next point; the last takes the goal's heading."""
    path = Path()
    path.header.frame_id = MAP_FRAME
    path.header.stamp = stamp
    for k, (x, y) in enumerate(points):
        pose = PoseStamped()
        pose.header = path.header
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        if k + 1 < len(points):
            yaw = math.atan2(points[k + 1][1] - y, points[k + 1][0] - x)
            pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        else:
            pose.pose.orientation = goal_orientation
        path.poses.append(pose)
    return path


def unit_quaternion(q: Quaternion) -> Quaternion:
    """The quaternion normalised, or the identity if it is zero or not finite."""
    values = (q.x, q.y, q.z, q.w)
    norm = math.sqrt(sum(v * v for v in values)) if all(math.isfinite(v) for v in values) else 0.0
    if norm < 1e-9:
        return Quaternion(w=1.0)
    return Quaternion(x=q.x / norm, y=q.y / norm, z=q.z / norm, w=q.w / norm)


class PlannerNode(Node):
    """Serves PlanPath with the ACO, thesis ACO and A* planners on its own or a given map."""

    def __init__(self) -> None:
        super().__init__('planner')
        for parameter in PARAMETERS:
            self.declare_parameter(parameter.name, parameter.default, descriptor(parameter))
        self.lock = threading.Lock()
        self.config = build_config(self.parameter_values())
        self.grid: PlanningGrid | None = None
        self.map_error = ''
        self.odometry: tuple[float, float] | None = None
        # validated by parameters_callback, applied by parameters_applied_callback: the new
        # configuration and, when its map changed, the map it built (None: map unchanged)
        self.pending: tuple[PlannerConfig, PlanningGrid | None] | None = None
        self.map_publisher = self.create_publisher(OccupancyGridMsg, 'map', LATCHED)
        self.plan_publisher = self.create_publisher(Path, 'plan', LATCHED)
        self.waypoints_publisher = self.create_publisher(Path, 'waypoints', LATCHED)
        self.pheromone_publisher = self.create_publisher(OccupancyGridMsg, 'planner/pheromone',
                                                         LATCHED)
        self.load_map(self.config)
        warm_up()  # load the numba kernels now, not in the first request
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.add_post_set_parameters_callback(self.parameters_applied_callback)
        self.odom_subscription = self.create_subscription(
            Odometry, 'odom', self.odom_callback, 10,
            callback_group=MutuallyExclusiveCallbackGroup())
        self.plan_service = self.create_service(
            PlanPath, 'plan_path', self.plan_path_callback, qos_profile=SERVICE_QOS,
            callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f'planner ready: default planner {self.config.default_planner}, '
                               f'{self.map_description()}, serving /plan_path')

    # --- parameters -------------------------------------------------------------------

    def parameter_values(self, changes=()) -> dict:
        values = {p.name: self.get_parameter(p.name).value for p in PARAMETERS}
        values.update({change.name: change.value for change in changes})
        return values

    def parameters_callback(self, changes) -> SetParametersResult:
        try:
            config = build_config(self.parameter_values(changes))
            # a new map is built now, so one that cannot be loaded is rejected before accepting
            grid = build_grid(config) if config.map_key() != self.config.map_key() else None
        except (ValueError, PlannerError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.pending = (config, grid)
        return SetParametersResult(successful=True)

    def parameters_applied_callback(self, _changes) -> None:
        pending, self.pending = self.pending, None
        if pending is None:
            return
        config, grid = pending
        self.config = config
        if grid is not None:
            self.load_map(config, grid)

    def load_map(self, config: PlannerConfig, grid: PlanningGrid | None = None) -> None:
        """Install the own map: ``grid`` if already built, else built from ``config``; on
        failure keep serving, answering own-map requests INVALID_MAP."""
        if grid is None:
            try:
                grid = build_grid(config)
            except PlannerError as error:
                with self.lock:
                    self.grid, self.map_error = None, str(error)
                self.get_logger().error(f'no map: {error}')
                return
        with self.lock:
            self.grid, self.map_error = grid, ''
        self.map_publisher.publish(occupancy_message(grid.occupancy, grid.occupancy.data,
                                                     self.get_clock().now().to_msg()))
        self.get_logger().info(f'map: {self.map_description()}')

    def map_description(self) -> str:
        grid, config = self.grid, self.config
        if grid is None:
            return f'no map ({self.map_error})'
        source = config.map_yaml or (f'thesis scenario with {config.obstacles} obstacles, '
                                     f'seed {config.scenario_seed}')
        return (f'{source}: {grid.width} x {grid.height} cells of {grid.resolution} m, '
                f'robot_radius {config.robot_radius} m')

    # --- callbacks ------------------------------------------------------------------------

    def odom_callback(self, message: Odometry) -> None:
        position = message.pose.pose.position
        self.odometry = (position.x, position.y)

    def plan_path_callback(self, request: PlanPath.Request,
                           response: PlanPath.Response) -> PlanPath.Response:
        began = time.perf_counter()
        config = self.config
        planner = request.planner_id or config.default_planner
        try:
            grid = self.request_grid(request, config)
            start = self.request_start(request)
            goal = pose_position(request.goal, 'goal', GoalOutsideMap)
            plan = plan_path(grid, start, goal, planner=planner,
                             params=config.params_for(planner), seed=request.seed,
                             budget=Budget(config.max_planning_time),
                             smooth_path=config.smooth, shortcut=config.shortcut)
        except PlannerError as error:
            response.error_code, response.error_msg = error.code, str(error)
            self.get_logger().warning(f'PlanPath ({planner}) failed [{error.code}]: {error}')
            return fill_time(response, began)
        except Exception as error:  # noqa: BLE001 - a bug must not take the service down
            response.error_code = PlanPath.Response.UNKNOWN
            response.error_msg = f'internal planner error: {type(error).__name__}: {error}'
            self.get_logger().error(f'PlanPath failed unexpectedly:\n{traceback.format_exc()}')
            return fill_time(response, began)
        stamp = self.get_clock().now().to_msg()
        response.path = path_message(plan.points, unit_quaternion(request.goal.pose.orientation),
                                     stamp)
        response.length = plan.length
        response.raw_length = plan.raw_length
        response.iterations = int(plan.result.iterations)
        response.error_code = PlanPath.Response.NONE
        self.plan_publisher.publish(response.path)
        if request.send_waypoints:
            self.waypoints_publisher.publish(response.path)
        if plan.result.pheromone is not None:
            self.publish_pheromone(grid, plan.result.pheromone, stamp)
        fill_time(response, began)
        self.get_logger().info(
            f'PlanPath ({planner}, seed {request.seed}): {len(plan.points)} waypoints, '
            f'{plan.length:.3f} m driven, {plan.raw_length:.3f} m on the grid, '
            f'{plan.result.iterations} iterations ({plan.result.stop_reason}), '
            f'{plan.result.planning_time * 1e3:.1f} ms')
        return response

    def request_grid(self, request: PlanPath.Request, config: PlannerConfig) -> PlanningGrid:
        if request.map.info.width == 0:
            with self.lock:
                grid, error = self.grid, self.map_error
            if grid is None:
                raise InvalidMap(f'the planner has no map of its own ({error}); send one in '
                                 'the request')
            return grid
        return grid_from_message(request.map, config)

    def request_start(self, request: PlanPath.Request) -> tuple[float, float]:
        if request.use_start:
            return pose_position(request.start, 'start', StartOutsideMap)
        odometry = self.odometry
        if odometry is None:
            raise PlannerError('use_start is false but no odometry has arrived on /odom yet; '
                               'send the start with use_start true or wait for the robot')
        return odometry

    def publish_pheromone(self, grid: PlanningGrid, pheromone: np.ndarray, stamp) -> None:
        peak = float(pheromone.max())
        scaled = np.rint(100.0 * pheromone / peak) if peak > 0.0 else np.zeros_like(pheromone)
        self.pheromone_publisher.publish(occupancy_message(grid.occupancy, scaled, stamp))


def pose_position(pose: PoseStamped, what: str, error: type) -> tuple[float, float]:
    frame = pose.header.frame_id
    if frame not in ACCEPTED_FRAMES:
        raise error(f"{what} is in frame '{frame}', which cannot be transformed here "
                    "(no TF): give it in 'map' (or 'odom', identical in the simulator)")
    return pose.pose.position.x, pose.pose.position.y


def fill_time(response: PlanPath.Response, began: float) -> PlanPath.Response:
    elapsed = time.perf_counter() - began
    response.planning_time.sec = int(elapsed)
    response.planning_time.nanosec = int((elapsed - int(elapsed)) * 1e9)
    return response


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:  # bad start-up parameters
        rclpy.logging.get_logger('planner').fatal(f'invalid parameters: {error}')
        return 1
    except RuntimeError:
        if rclpy.ok():
            raise
        # the executor can fail to build its wait set while SIGINT shuts the context down
        # (rclpy's RCLError is a RuntimeError): a clean exit all the same
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
