"""The planner node's sensing and replanning (issue 12): scan in, obstacle layer and new plans out.

:class:`Replanning` is the thin rclpy side of :class:`wmr_planner.replanning.Replanner`,
owned by the planner node (``PlannerNode.replanning``):

- ``scan`` (sensor_msgs/LaserScan, the world's, frame ``base_link`` at the centre of the
  robot) updates the obstacle layer at the robot's pose *at the scan's stamp*, taken from the
  ``odom`` it keeps by stamp (``map`` and ``odom`` coincide in the simulator, so the odometry
  pose is the map pose; a scan waits briefly for the odometry of its stamp, and is skipped
  without one);
- the layer is published on ``planner/obstacle_layer`` (nav_msgs/OccupancyGrid with the
  static map's geometry: 100 where a scan marked a cell, 0 elsewhere) whenever it changes;
  ``map`` stays the static map;
- ``waypoints`` (from anyone: the navigator, or this node) is the route being driven, its
  last pose the goal; an empty one means nothing is driven and nothing is replanned;
- after each scan, when the route is blocked by the layer (once per change of the layer) or
  ``replan_period`` of sim time has passed, it replans from the robot's pose to the route's
  goal on the static map plus the layer, inflated alike, with the node's default planner,
  the colony warm-started from the previous replan's pheromone (``replan_warm_start``), and
  sends the plan on ``waypoints`` and ``plan`` without its first point (where the robot was
  when planning began: it has driven on since). Every attempt is published on
  ``planner/replans`` (wmr_msgs/ReplanEvent: reason, success, planning time, counts); a
  failed one (e.g. no path while an obstacle closes the only way) keeps the current route
  (the controller's collision monitor holds the robot) and clears the layer, as Nav2's
  ClearCostmap recovery does: the next scans mark again what is there now.

Nothing happens until a scan arrives: without one the planner behaves exactly as before.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry, Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import LaserScan

from wmr_common.geometry import yaw_of
from wmr_common.stamps import NS, stamp_ns, to_time
from wmr_msgs.msg import ReplanEvent
from wmr_planner.errors import PlannerError
from wmr_planner.obstacle_layer import ObstacleLayer
from wmr_planner.planning import plan_path, prepare
from wmr_planner.replanning import BLOCKED, ReplanConfig, Replanner
from wmr_planner.result import Budget

__all__ = ['Replanning']

ODOM_KEPT = 200  # odometry poses kept by stamp (2 s at the mission's 100 Hz)
MAP_FRAME = 'map'
ODOM_WAIT = 0.2  # [s] wall time a scan waits for the odometry of its stamp
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
ROUTES = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def warm_up_layer() -> None:
    """Compile (or load) the obstacle layer's kernel now, not at the first scan."""
    layer = ObstacleLayer(np.zeros((4, 4), dtype=bool), 1.0)
    layer.update((2.0, 2.0, 0.0), np.array([1.0, np.inf]), 0.0, 1.0, 0.1, 10.0)


class Replanning:
    """Scan, odometry and route in; obstacle layer, replans and their events out."""

    def __init__(self, node: Any, config: ReplanConfig, path_message: Callable[..., Path],
                 occupancy_message: Callable[..., OccupancyGridMsg]) -> None:
        """``node``: the planner node (its own map, configuration, plan and waypoints
        publishers, stop flag); ``path_message(points, goal_orientation, stamp)`` and
        ``occupancy_message(occupancy, data, stamp)``: its message builders."""
        self.node = node
        self.path_message = path_message
        self.occupancy_message = occupancy_message
        self.config = config
        self.lock = threading.Lock()
        self.replanner: Replanner | None = None
        self.grid_key: Any = None
        self.poses: OrderedDict[int, tuple[float, float, float]] = OrderedDict()
        self.latest: tuple[float, float, float] | None = None
        self.goal_orientation = None
        self.sent: set[int] = set()  # stamps of the routes this node sent (not news to it)
        self.trail = None
        self.attempts = 0
        self.replans = 0
        warm_up_layer()
        group = MutuallyExclusiveCallbackGroup()  # scans and routes in order, one at a time
        self.layer_publisher = node.create_publisher(OccupancyGridMsg, 'planner/obstacle_layer',
                                                     LATCHED)
        self.events_publisher = node.create_publisher(ReplanEvent, 'planner/replans',
                                                      QoSProfile(depth=100))
        # the node's one odometry subscription (the start of plans without use_start, too): every
        # message wakes the executor, which costs a Python wait-set rebuild
        node.create_subscription(Odometry, 'odom', self.odom_callback, QoSProfile(depth=50),
                                 callback_group=MutuallyExclusiveCallbackGroup())
        node.create_subscription(LaserScan, 'scan', self.scan_callback, QoSProfile(depth=5),
                                 callback_group=group)
        node.create_subscription(Path, 'waypoints', self.route_callback, ROUTES,
                                 callback_group=group)

    def configure(self, config: ReplanConfig) -> None:
        """New replanning parameters: the period and tolerance at once; new layer parameters
        start a new (empty) layer."""
        with self.lock:
            if (config.layer, config.inflation_radius) != (self.config.layer,
                                                           self.config.inflation_radius):
                self.replanner = None
            elif self.replanner is not None:
                self.replanner.period = config.period
                self.replanner.goal_tolerance = config.goal_tolerance
            self.config = config

    # ------------------------------------------------------------------ inputs
    def odom_callback(self, message: Odometry) -> None:
        pose = message.pose.pose
        values = (pose.position.x, pose.position.y, yaw_of(pose.orientation))
        if not all(math.isfinite(v) for v in values):
            return
        with self.lock:
            self.latest = values
            self.poses[stamp_ns(message.header.stamp)] = values
            while len(self.poses) > ODOM_KEPT:
                self.poses.popitem(last=False)

    def position(self) -> tuple[float, float] | None:
        """(x, y) [m] of the latest finite odometry (by arrival); None before any."""
        with self.lock:
            return None if self.latest is None else self.latest[:2]

    def pose_at(self, stamp: int) -> tuple[float, float, float] | None:
        """The odometry pose at ``stamp`` [ns]; None when there is none.

        The world casts each scan from the odometry of its stamp, but the scan can arrive
        before that odometry does (two publishers): it is waited for up to ODOM_WAIT of wall
        time (the odometry callback runs on another executor thread). Placing a scan at the
        odometry one tick older puts the echoes 6 cm off at 6 m/s, which marks the free cells
        in front of every wall the scan sees."""
        deadline = time.monotonic() + ODOM_WAIT
        while True:
            with self.lock:
                pose = self.poses.get(stamp)
                newest = next(reversed(self.poses), None)
            if pose is not None:
                return pose
            if (newest is not None and newest > stamp) or time.monotonic() > deadline:
                return None  # it will not come (dropped, or from another clock)
            time.sleep(0.001)

    def latest_pose(self) -> tuple[int, tuple[float, float, float]] | None:
        """(stamp [ns], pose) of the newest odometry, or None."""
        with self.lock:
            if not self.poses:
                return None
            stamp = next(reversed(self.poses))
            return stamp, self.poses[stamp]

    def route_callback(self, message: Path) -> None:
        stamp = stamp_ns(message.header.stamp)
        if stamp in self.sent:
            return  # our own replan, already in force
        points = np.array([[p.pose.position.x, p.pose.position.y] for p in message.poses],
                          dtype=float).reshape(-1, 2)
        replanner = self.layer_for_map()
        self.goal_orientation = message.poses[-1].pose.orientation if message.poses else None
        self.trail = None  # a new goal: its own colony
        if replanner is not None:
            replanner.set_route(points if len(points) else None, stamp / NS)

    def layer_for_map(self) -> Replanner | None:
        """The replanner of the node's own map (a new one when the map changed)."""
        prepared = self.node.own_map
        if prepared is None:
            return None
        config = self.node.config
        key = (id(prepared), config.robot_radius, config.occupied_threshold,
               config.allow_unknown)
        if self.replanner is None or key != self.grid_key:
            grid = prepared.grid
            self.replanner = Replanner(grid.occupancy, config.robot_radius,
                                       config.occupied_threshold, config.allow_unknown,
                                       self.config.layer, self.config.period,
                                       self.config.goal_tolerance,
                                       self.config.inflation_radius)
            self.grid_key = key
        return self.replanner

    def scan_callback(self, message: LaserScan) -> None:
        replanner = self.layer_for_map()
        if replanner is None:
            return
        stamp = stamp_ns(message.header.stamp)
        pose = self.pose_at(stamp)
        if pose is None:
            self.node.get_logger().warning('scan without odometry of its stamp; skipped',
                                           throttle_duration_sec=5.0)
            return
        try:
            update = replanner.scan(pose, np.asarray(message.ranges, dtype=float),
                                    message.angle_min, message.angle_increment,
                                    message.range_min, message.range_max)
        except ValueError as error:
            self.node.get_logger().warning(f'scan refused: {error}', throttle_duration_sec=5.0)
            return
        if update.changed is not None or replanner.scans == 1:
            self.publish_layer(replanner, message.header.stamp)
        # the robot drove on while the scan was cast and delivered: decide and plan from
        # the newest odometry (0.06 m per 10 ms tick at 6 m/s)
        now, here = self.latest_pose() or (stamp, pose)
        reason = replanner.decide(now / NS, here[:2])
        if reason is not None:
            self.replan(replanner, reason, here, now)

    # ------------------------------------------------------------------ outputs
    def publish_layer(self, replanner: Replanner, stamp) -> None:
        data = np.where(replanner.layer.overlay, 100, 0).astype(np.int8)
        self.layer_publisher.publish(self.occupancy_message(replanner.static, data, stamp))

    def replan(self, replanner: Replanner, reason: str, pose, stamp: int) -> None:
        node, config = self.node, self.node.config
        block = replanner.route_block(pose[:2]) if reason == BLOCKED else None
        goal = tuple(replanner.route[-1])
        planner = config.default_planner
        warm = self.trail if self.config.warm_start and planner == 'aco' else None
        self.attempts += 1
        event = ReplanEvent(reason=reason, attempts=self.attempts, warm_start=warm is not None,
                            blocked_distance=block.distance if block is not None else -1.0)
        event.header.stamp = to_time(stamp)
        event.header.frame_id = MAP_FRAME
        began = time.perf_counter()
        try:
            grid = replanner.planning_grid(pose[:2])
            budget = Budget(config.max_planning_time, node.should_stop)
            prepare(grid, config.aco, budget, jump_points=planner == 'astar')
            start = replanner.free_start(grid, pose[:2]) or pose[:2]
            plan = plan_path(grid, start, goal, planner=planner,
                             params=config.params_for(planner), seed=self.attempts,
                             budget=budget, smooth_path=config.smooth,
                             shortcut=config.shortcut, warm_start=warm)
        except PlannerError as error:
            replanner.planned(stamp / NS)
            event.planning_time = time.perf_counter() - began
            event.error = str(error)
            event.replans = self.replans
            self.events_publisher.publish(event)
            # Nav2's ClearCostmap recovery: marks the scans can no longer clear (an obstacle
            # gone from where no beam now passes, e.g. a door seen from along its wall) may be
            # what blocks every way; the next scans mark again what is there now
            replanner.clear_layer()
            node.get_logger().warning(f'replan ({reason}) failed, keeping the route and '
                                      f'clearing the obstacle layer: {error}',
                                      throttle_duration_sec=2.0)
            return
        event.planning_time = time.perf_counter() - began
        if plan.result.trail is not None:
            self.trail = plan.result.trail
        self.replans += 1
        event.succeeded = True
        event.length = plan.length
        event.replans = self.replans
        orientation = self.goal_orientation or Quaternion(w=1.0)
        # without its first point, the robot's position when planning began: the robot drove
        # on meanwhile (at 6 m/s, 0.6 m per 0.1 s of sim time; a 25 ms plan is 0.1 s at the
        # mission's real-time factor 4) and a controller given that point would turn back
        moved = tuple(start) != tuple(pose[:2])  # then the first point leads out: keep it
        points = plan.points[1:] if len(plan.points) > 1 and not moved else plan.points
        path = self.path_message(points, orientation, to_time(stamp))
        self.sent.add(stamp)
        replanner.set_route(points)
        replanner.planned(stamp / NS)
        node.plan_publisher.publish(path)
        node.waypoints_publisher.publish(path)
        self.events_publisher.publish(event)
        node.get_logger().info(
            f'replan {self.replans} ({reason}'
            + (f', blocked {block.distance:.2f} m ahead' if block is not None else '')
            + f'): {len(plan.points)} waypoints, {plan.length:.2f} m, '
            f'{event.planning_time * 1e3:.1f} ms' + (' (warm start)' if warm else ''))
