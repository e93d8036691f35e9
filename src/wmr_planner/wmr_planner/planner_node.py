"""Planner node: serves /plan_path (wmr_msgs/srv/PlanPath) on an occupancy grid.

A thin adapter around :func:`wmr_planner.planning.plan_path`: it declares the parameters of
:data:`wmr_planner.config.PLANNER_PARAMETERS` (``ParameterBinder``), converts messages, calls
the core and maps every :class:`~wmr_planner.errors.PlannerError` to its PlanPath code.
Publishes (all reliable, transient local, depth 1, frame ``map``): ``/map`` (the un-inflated
grid), ``/plan`` (the latest plan as driven), ``/planner/pheromone`` (the latest ACO pheromone
scaled to 0-100) and, for requests with ``send_waypoints``, ``/waypoints`` (the same plan,
for the controller).

From the first ``scan`` on it also senses and replans (issue 12, ``wmr_planner.replanning_node``):
an obstacle layer over its own map (``planner/obstacle_layer``), and new plans for the route
being driven (``waypoints``) when the layer blocks it or every ``replan_period``, with every
attempt on ``planner/replans``. Without a scan it serves requests exactly as before.

What depends only on a map (inflation, connected regions, the cluster graph) is built when
the map is loaded or changes, timed and logged ("map ready in ..."); maps sent in requests are
prepared under the request's budget and kept by content (``request_map_cache``). Requests run
on a multi-threaded executor; at most ``max_concurrent_plans`` plan at once, the others wait
for a slot within their own ``max_planning_time``, so a burst is answered, late ones with
TIMEOUT and the reason. Every long computation runs in slices that poll the node's stop flag,
so SIGINT and SIGTERM end the node within a slice.
"""

from __future__ import annotations

import array
import hashlib
import math
import sys
import threading
import time
import traceback
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Path
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from wmr_common.ros_executors import MultiThreadedExecutor
from wmr_common.ros_node import SPIN_PERIOD, Stopping, run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_msgs.srv import PlanPath
from wmr_planner.config import (
    PLANNER_PARAMETERS,
    PlannerConfig,
    build_config,
    build_grid,
    check_size,
    planning_grid,
)
from wmr_planner.errors import (
    GoalOutsideMap,
    InvalidMap,
    PlannerError,
    PlannerTimedOut,
    StartOutsideMap,
)
from wmr_planner.grid import OccupancyGrid, PlanningGrid
from wmr_planner.lru import LruCache
from wmr_planner.pheromone import TrailStore
from wmr_planner.planning import plan_path, prepare, warm_up
from wmr_planner.replanning_node import Replanning
from wmr_planner.result import SLICE, Budget

MAP_FRAME = 'map'
# In the simulator map and odom coincide; there is no TF tree to transform other frames.
ACCEPTED_FRAMES = ('', 'map', 'odom')

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
# Requests the middleware holds before the node takes them (and responses it holds for their
# clients): a burst of up to this many concurrent requests is queued, not dropped. KEEP_LAST
# drops the oldest beyond it (KEEP_ALL would block the clients, or the node on a response).
SERVICE_DEPTH = 1000
SERVICE_QOS = QoSProfile(depth=SERVICE_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# Executor threads beyond the planning slots: requests waiting for a slot hold one each (the
# rest wait in the middleware), and parameter and odometry callbacks need some free.
SPARE_THREADS = 12


def unit_quaternion(q: Quaternion) -> Quaternion:
    """The quaternion normalised, or the identity if it is zero or not finite.

    Components are scaled by the largest first, so even 1e308 ones normalise (their squares
    would overflow to inf, and dividing by an infinite norm gave (0, 0, 0, 0))."""
    values = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return Quaternion(w=1.0)
    scale = max(abs(v) for v in values)
    if scale == 0.0:
        return Quaternion(w=1.0)
    x, y, z, w = (v / scale for v in values)
    norm = math.sqrt(x * x + y * y + z * z + w * w)  # in [1, 2]: no overflow
    return Quaternion(x=x / norm, y=y / norm, z=z / norm, w=w / norm)


def request_map_key(message: OccupancyGridMsg, data: bytes, config: PlannerConfig) -> bytes:
    """What decides a request map's planning grid: its cells, geometry and the robot."""
    info = message.info
    digest = hashlib.blake2b(data, digest_size=20)
    digest.update(repr((info.width, info.height, info.resolution, info.origin.position.x,
                        info.origin.position.y, config.robot_radius, config.occupied_threshold,
                        config.allow_unknown)).encode())
    return digest.digest()


def occupancy_from_message(message: OccupancyGridMsg, data: bytes,
                           config: PlannerConfig) -> OccupancyGrid:
    """The request's map, checked (size, layout, resolution, unrotated origin)."""
    info = message.info
    check_size(info.width, info.height, config.max_cells)
    origin = info.origin
    values = (origin.position.x, origin.position.y, origin.orientation.x,
              origin.orientation.y, origin.orientation.z, origin.orientation.w)
    if not all(math.isfinite(v) for v in values):
        raise InvalidMap('map origin must be finite')
    q = unit_quaternion(origin.orientation)
    if abs(q.x) > 1e-9 or abs(q.y) > 1e-9 or abs(q.z) > 1e-9:
        raise InvalidMap('rotated map origins are not supported (origin orientation must be '
                         'the identity)')
    return OccupancyGrid.from_row_major(np.frombuffer(data, dtype=np.int8), info.width,
                                        info.height, info.resolution,
                                        (origin.position.x, origin.position.y))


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


class PreparedMap:
    """A planning grid with what was built for it once, and how long that took."""

    def __init__(self, grid: PlanningGrid, timings: dict[str, float]) -> None:
        self.grid = grid
        self.timings = timings
        self.trails = TrailStore()  # the latest colony trail per goal (aco.warm_start)

    def ready_text(self) -> str:
        parts = ', '.join(f'{name} {seconds:.3f} s' for name, seconds in self.timings.items())
        return f'map ready in {sum(self.timings.values()):.3f} s ({parts})'


class PlannerNode(Node):
    """Serves PlanPath with the ACO, thesis ACO and A* planners on its own or a given map."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('planner', **kwargs)
        self.lock = threading.Lock()
        # set at shutdown: every long computation polls it (with the context) between slices
        self.stopping = threading.Event()
        # validated by admit_parameters, applied by parameters_changed: the new configuration
        # and, when its map changed, the map it built (None: map unchanged)
        self.pending: tuple[PlannerConfig, PreparedMap | None] | None = None
        self.own_map: PreparedMap | None = None
        # a bad start-up value raises StartupError: one line, exit 2 (run_node)
        self.parameters = ParameterBinder(self, PLANNER_PARAMETERS, self.parameters_changed,
                                          admit=self.admit_parameters)
        self.config = build_config(self.parameters.values)
        self.map_error = ''
        # request maps prepared before, by content: request_map_cache of them, least recently
        # used out
        self.request_maps: LruCache[bytes, PreparedMap] = LruCache(
            self.config.request_map_cache)
        self.slots = threading.BoundedSemaphore(self.config.max_concurrent_plans)
        self.map_publisher = self.create_publisher(OccupancyGridMsg, 'map', LATCHED)
        self.plan_publisher = self.create_publisher(Path, 'plan', LATCHED)
        self.waypoints_publisher = self.create_publisher(Path, 'waypoints', LATCHED)
        self.pheromone_publisher = self.create_publisher(OccupancyGridMsg, 'planner/pheromone',
                                                         LATCHED)
        warm_up()  # load the numba kernels now, not in the first request
        self.load_map(self.config)
        self.replanning = Replanning(self, self.config.replan, path_message, occupancy_message)
        self.plan_service = self.create_service(
            PlanPath, 'plan_path', self.plan_path_callback, qos_profile=SERVICE_QOS,
            callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f'planner ready: default planner {self.config.default_planner}, '
                               f'{self.map_description()}, serving /plan_path')

    def should_stop(self) -> bool:
        return self.stopping.is_set() or not self.context.ok()

    # --- parameters -------------------------------------------------------------------

    def admit_parameters(self, values: dict, _changes: dict) -> str | None:
        """Build the configuration of a change that passed the table's checks and, when its
        map changed, the new map now, so a map that cannot be loaded (or prepared within
        ``max_map_build_time``) refuses the change with the reason and the old one is kept."""
        try:
            config = build_config(values)
            prepared = None
            if config.map_key() != self.config.map_key():
                prepared = self.build_map(config)
            elif config.prepare_key() != self.config.prepare_key() and self.own_map is not None:
                prepared = self.prepare_map(self.own_map.grid, config, {})
        except (ValueError, PlannerError) as error:
            return str(error)
        self.pending = (config, prepared)
        return None

    def parameters_changed(self, _changes: dict) -> None:
        pending, self.pending = self.pending, None
        if pending is None:
            return
        config, prepared = pending
        map_changed = config.map_key() != self.config.map_key()
        self.config = config
        self.replanning.configure(config.replan)
        self.request_maps.resize(config.request_map_cache)
        if map_changed:
            self.request_maps.clear()
        if prepared is not None:
            self.install_map(prepared, publish=map_changed)

    def build_map(self, config: PlannerConfig) -> PreparedMap:
        """Load, inflate and prepare the own map, within ``max_map_build_time``.

        Raises:
            PlannerError: the map cannot be loaded (INVALID_MAP) or prepared in time."""
        budget = Budget(config.max_map_build_time, self.should_stop)
        began = time.perf_counter()
        try:
            grid = build_grid(config, budget)
        except PlannerTimedOut as error:
            raise PlannerTimedOut(f'the map could not be built within max_map_build_time='
                                  f'{config.max_map_build_time} s: {error}') from None
        return self.prepare_map(grid, config, {'load and inflation':
                                               time.perf_counter() - began}, budget)

    def prepare_map(self, grid: PlanningGrid, config: PlannerConfig, timings: dict,
                    budget: Budget | None = None) -> PreparedMap:
        budget = budget or Budget(config.max_map_build_time, self.should_stop)
        try:
            timings.update(prepare(grid, config.aco, budget))
        except PlannerTimedOut as error:
            raise PlannerTimedOut(f'the map could not be prepared within max_map_build_time='
                                  f'{config.max_map_build_time} s: {error}') from None
        return PreparedMap(grid, timings)

    def load_map(self, config: PlannerConfig) -> None:
        """Install the own map built from ``config``; on failure keep serving, answering
        own-map requests INVALID_MAP."""
        try:
            prepared = self.build_map(config)
        except PlannerError as error:
            with self.lock:
                self.own_map, self.map_error = None, str(error)
            self.get_logger().error(f'no map: {error}')
            return
        self.install_map(prepared)

    def install_map(self, prepared: PreparedMap, publish: bool = True) -> None:
        with self.lock:
            old, self.own_map, self.map_error = self.own_map, prepared, ''
        grid = prepared.grid
        if old is not None and (old.grid.width, old.grid.height) == (grid.width, grid.height):
            prepared.trails = old.trails  # trails name cells: they carry over to the new map
        if publish:
            self.map_publisher.publish(occupancy_message(grid.occupancy, grid.occupancy.data,
                                                         self.get_clock().now().to_msg()))
        self.get_logger().info(f'map: {self.map_description()}; {prepared.ready_text()}')

    def map_description(self) -> str:
        prepared, config = self.own_map, self.config
        if prepared is None:
            return f'no map ({self.map_error})'
        grid = prepared.grid
        source = config.map_yaml or (f'thesis scenario with {config.obstacles} obstacles, '
                                     f'seed {config.scenario_seed}')
        return (f'{source}: {grid.width} x {grid.height} cells of {grid.resolution} m, '
                f'robot_radius {config.robot_radius} m')

    # --- callbacks ------------------------------------------------------------------------

    def plan_path_callback(self, request: PlanPath.Request,
                           response: PlanPath.Response) -> PlanPath.Response:
        began = time.perf_counter()
        config = self.config
        planner = request.planner_id or config.default_planner
        budget = Budget(config.max_planning_time, self.should_stop)
        try:
            self.wait_for_slot(budget, config)
            try:
                plan, prepared = self.plan(request, config, planner, budget)
            finally:
                self.slots.release()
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
            self.publish_pheromone(prepared.grid, plan.result.pheromone,
                                   plan.result.pheromone_cell_size, stamp)
        fill_time(response, began)
        self.get_logger().info(
            f'PlanPath ({planner}, seed {request.seed}): {len(plan.points)} waypoints, '
            f'{plan.length:.3f} m driven, {plan.raw_length:.3f} m on the grid, '
            f'{plan.result.iterations} iterations ({plan.result.stop_reason}), '
            f'{(time.perf_counter() - began) * 1e3:.1f} ms')
        return response

    def wait_for_slot(self, budget: Budget, config: PlannerConfig) -> None:
        """Take one of the ``max_concurrent_plans`` planning slots, waiting within the budget.

        Raises:
            PlannerTimedOut: the budget ran out (or the node is stopping) first."""
        while not self.slots.acquire(timeout=SLICE):
            reason = budget.exhausted()
            if reason:
                raise PlannerTimedOut(
                    f'the request {"ran out of time" if reason == "time_limit" else "was stopped"}'
                    f' after {budget.elapsed():.3f} s waiting for one of the '
                    f'{config.max_concurrent_plans} planning slots (max_concurrent_plans): the '
                    'planner is busy with other requests')

    def plan(self, request: PlanPath.Request, config: PlannerConfig, planner: str,
             budget: Budget):
        prepared = self.request_map(request, config, budget)
        start = self.request_start(request)
        goal = pose_position(request.goal, 'goal', GoalOutsideMap)
        warm = None
        goal_cell = None
        if config.warm_start and planner == 'aco':
            cell = prepared.grid.world_to_cell(*goal)
            if prepared.grid.contains_cell(cell):
                goal_cell = cell[1] * prepared.grid.width + cell[0]
                warm = prepared.trails.get(goal_cell)
        plan = plan_path(prepared.grid, start, goal, planner=planner,
                         params=config.params_for(planner), seed=request.seed, budget=budget,
                         smooth_path=config.smooth, shortcut=config.shortcut, warm_start=warm)
        if goal_cell is not None and plan.result.trail is not None:
            prepared.trails.put(plan.result.trail)
        return plan, prepared

    def request_map(self, request: PlanPath.Request, config: PlannerConfig,
                    budget: Budget) -> PreparedMap:
        """The own map, or the request's (prepared under the budget, or from the cache)."""
        if request.map.info.width == 0:
            with self.lock:
                prepared, error = self.own_map, self.map_error
            if prepared is None:
                raise InvalidMap(f'the planner has no map of its own ({error}); send one in '
                                 'the request')
            return prepared
        message = request.map
        check_size(message.info.width, message.info.height, config.max_cells)
        data = bytes(message.data)
        key = request_map_key(message, data, config)
        prepared = self.request_maps.get(key)
        if prepared is not None:
            return prepared
        began = time.perf_counter()
        doing = "preparing the request's map"
        try:
            grid = planning_grid(occupancy_from_message(message, data, config), config, budget)
            timings = {'inflation': time.perf_counter() - began}
            timings.update(prepare(grid, config.aco, budget))
        except PlannerTimedOut as error:
            raise PlannerTimedOut(f'{doing} ({message.info.width} x {message.info.height} '
                                  f'cells) did not fit in max_planning_time='
                                  f'{config.max_planning_time} s: {error}') from None
        prepared = PreparedMap(grid, timings)
        self.request_maps.put(key, prepared)
        self.get_logger().info(f'request map {grid.width} x {grid.height}: '
                               f'{prepared.ready_text()}')
        return prepared

    def request_start(self, request: PlanPath.Request) -> tuple[float, float]:
        if request.use_start:
            return pose_position(request.start, 'start', StartOutsideMap)
        odometry = self.replanning.position()
        if odometry is None:
            raise PlannerError('use_start is false but no odometry has arrived on /odom yet; '
                               'send the start with use_start true or wait for the robot')
        return odometry

    def publish_pheromone(self, grid: PlanningGrid, pheromone: np.ndarray, cell_size: int,
                          stamp) -> None:
        """round(100 tau / max tau) as a grid over the map: per cell, or per cluster (a
        coarser grid with the map's origin) for the colony on the cluster graph."""
        peak = float(pheromone.max())
        scaled = np.rint(100.0 * pheromone / peak) if peak > 0.0 else np.zeros_like(pheromone)
        occupancy = grid.occupancy
        if cell_size > 1:
            occupancy = OccupancyGrid(scaled.astype(np.int8), grid.resolution * cell_size,
                                      grid.occupancy.origin)
        self.pheromone_publisher.publish(occupancy_message(occupancy, scaled, stamp))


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


def _spin(node: PlannerNode, executor: Executor, stopping: Stopping) -> None:
    """Serve until a signal; then running plans stop at their next slice before the executor
    and the node go (``run_node`` shuts them down in that order)."""
    while not stopping():
        executor.spin_once(timeout_sec=SPIN_PERIOD)
    node.stopping.set()


def main(args=None) -> int:
    built: list[PlannerNode] = []

    def make_node() -> PlannerNode:
        built.append(PlannerNode())
        return built[0]

    def make_executor() -> MultiThreadedExecutor:
        # a thread per planning slot, and spares for odometry, parameters and queued requests
        return MultiThreadedExecutor(
            num_threads=built[0].config.max_concurrent_plans + SPARE_THREADS)

    # a bad start-up value (the binder's StartupError) is one line, exit 2
    return run_node(make_node, name='planner', args=args, spin=_spin, executor=make_executor)


if __name__ == '__main__':
    sys.exit(main())
