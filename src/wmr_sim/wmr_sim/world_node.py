"""World node: the static map and a scenario's dynamic obstacles, sensed and touched.

A thin adapter over rclpy-free cores (issue 12): ``wmr_planner.maps`` for the static map (the
planner's own sources: ``map_yaml``, or the thesis scenario by ``obstacles``/``scenario_seed``),
``wmr_sim.scenario`` for the obstacles that appear, move and vanish, ``wmr_sim.lidar`` for the
scanner and ``wmr_sim.contact`` for contact detection. It keeps no clock of its own: every
``odom`` message (the robot node's true pose; ``map`` and ``odom`` coincide in the simulator)
is a moment of sim time, at which

1. the robot's disc (``robot_radius``) is checked against the static cells and the live discs;
   each contact that begins is logged (one line: time, place, what was touched) and published
   on ``world/contacts`` (wmr_msgs/Contact, with the running count);
2. once per ``1 / lidar.update_rate`` of sim time (the first odom at or after each scan time)
   a scan from that pose is published on ``scan`` (sensor_msgs/LaserScan, frame
   ``scan_frame``, stamped with the odom's stamp) and the live obstacles on
   ``world/obstacles`` (visualization_msgs/MarkerArray in ``map``: one cylinder per live
   obstacle, id = scenario index; a DELETE once it has vanished).

A scan is therefore taken from the pose at its stamp, exactly: the planner and the controller
see what a scanner on the robot would see then. Bad parameters or a bad scenario file are one
line (``cannot start: <file>: obstacles[i]...: <reason>``) and exit status 2; an odom that is
not finite is logged and skipped.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from wmr_common.errors import StartupError
from wmr_common.geometry import yaw_of
from wmr_common.ros_node import log_matches, run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.stamps import NS, stamp_ns
from wmr_msgs.msg import Contact as ContactMsg
from wmr_planner.errors import PlannerError
from wmr_planner.maps import load_map_yaml, thesis_scenario
from wmr_sim.contact import STATIC, ContactDetector
from wmr_sim.lidar import Lidar
from wmr_sim.parameters import WORLD_PARAMETERS, lidar_params
from wmr_sim.scenario import Scenario, ScenarioError, load_scenario

MAP_FRAME = 'map'
MARKER_HEIGHT = 0.5  # [m] of the obstacles' cylinders (for viewers only)


def static_map(values: dict[str, Any]):
    """(blocked (height, width) bool, resolution [m], origin [m]) of the configured map."""
    try:
        occupancy = load_map_yaml(values['map_yaml']) if values['map_yaml'] else \
            thesis_scenario(values['obstacles'], values['scenario_seed']).occupancy
    except (PlannerError, OSError, ValueError) as error:
        raise StartupError(f"map_yaml {values['map_yaml']!r}: {error}") from None
    blocked = np.asarray(occupancy.data) >= values['occupied_threshold']
    return blocked, occupancy.resolution, occupancy.origin


def load_world_scenario(path: str) -> Scenario:
    """The scenario file (an empty one for ""); a refused file is a StartupError (exit 2)."""
    if not path:
        return Scenario(())
    try:
        return load_scenario(path)
    except ScenarioError as error:
        raise StartupError(str(error)) from None


class WorldNode(Node):
    """The simulated world: publishes scan, world/obstacles and world/contacts from odom."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('world', **kwargs)
        self.parameters = ParameterBinder(self, WORLD_PARAMETERS)
        values = self.parameters.values
        self.values = values
        self.scenario = load_world_scenario(values['scenario'])
        blocked, resolution, origin = static_map(values)
        self.lidar_params = lidar_params(values)
        self.lidar = Lidar(blocked, resolution, origin, self.lidar_params, values['lidar.seed'])
        self.contacts = ContactDetector(blocked, resolution, origin, values['robot_radius'])
        # compile (or load) the ray caster now, not at the first odom, while sim time runs
        self.lidar.true_ranges((origin[0], origin[1], 0.0), np.array([[origin[0], origin[1],
                                                                        1.0]]))
        self.scan_period_ns = max(1, round(NS / self.lidar_params.update_rate))
        self.next_scan_ns: int | None = None
        self.last_odom_ns: int | None = None
        self.shown: set[int] = set()  # obstacle markers currently shown

        qos = QoSProfile(depth=10)
        self.scan_pub = self.create_publisher(LaserScan, 'scan', qos,
                                              event_callbacks=log_matches(self, 'scan'))
        self.markers_pub = self.create_publisher(MarkerArray, 'world/obstacles', qos)
        self.contacts_pub = self.create_publisher(ContactMsg, 'world/contacts',
                                                  QoSProfile(depth=100))
        self.odom_sub = self.create_subscription(Odometry, 'odom', self.odom_callback,
                                                 QoSProfile(depth=10))
        height, width = blocked.shape
        self.get_logger().info(
            f'world: {width} x {height} cells of {resolution:g} m, '
            f'{int(blocked.sum())} occupied; {len(self.scenario)} dynamic obstacle(s)'
            + (f" from {values['scenario']}" if values['scenario'] else '')
            + f'; {self.lidar_params.beams} beams at {self.lidar_params.update_rate:g} Hz, '
            f'range {self.lidar_params.range_max:g} m')

    # ------------------------------------------------------------------ odom
    def odom_callback(self, msg: Odometry) -> None:
        position, orientation = msg.pose.pose.position, msg.pose.pose.orientation
        x, y = position.x, position.y
        theta = yaw_of(orientation)
        if not all(math.isfinite(v) for v in (x, y, theta)):
            self.get_logger().warning('odom pose is not finite; ignored',
                                      throttle_duration_sec=5.0)
            return
        now_ns = stamp_ns(msg.header.stamp)
        if self.last_odom_ns is not None and now_ns < self.last_odom_ns:
            self.get_logger().info('sim time went back; the scan schedule starts again')
            self.next_scan_ns = None
        self.last_odom_ns = now_ns
        t = now_ns / NS
        discs = self.scenario.live_discs(t)
        for contact in self.contacts.update(t, x, y, discs, self.scenario.live_indices(t)):
            self.get_logger().error(contact.describe())
            self.contacts_pub.publish(self.contact_message(msg, contact))
        if self.next_scan_ns is None or now_ns >= self.next_scan_ns:
            self.next_scan_ns = (now_ns // self.scan_period_ns + 1) * self.scan_period_ns
            self.scan_pub.publish(self.scan_message(msg, (x, y, theta), discs))
            self.markers_pub.publish(self.markers(msg, t))

    # ------------------------------------------------------------------ messages
    def scan_message(self, odom: Odometry, pose: tuple[float, float, float],
                     discs: np.ndarray) -> LaserScan:
        params = self.lidar_params
        scan = LaserScan()
        scan.header.stamp = odom.header.stamp
        scan.header.frame_id = self.values['scan_frame']
        scan.angle_min = params.angle_min
        scan.angle_max = params.angle_max
        scan.angle_increment = params.angle_increment
        scan.time_increment = 0.0  # every beam at once: the pose of the stamp
        scan.scan_time = params.scan_time
        scan.range_min, scan.range_max = params.range_min, params.range_max
        scan.ranges = self.lidar.scan(pose, discs).astype(np.float32).tolist()
        return scan

    def markers(self, odom: Odometry, t: float) -> MarkerArray:
        array = MarkerArray()
        live = set(self.scenario.live_indices(t).tolist())
        centres = self.scenario.centres(t) if len(self.scenario) else np.zeros((0, 2))
        for index in sorted(live | self.shown):
            marker = Marker()
            marker.header.stamp = odom.header.stamp
            marker.header.frame_id = MAP_FRAME
            marker.ns = 'world/obstacles'
            marker.id = index
            if index not in live:
                marker.action = Marker.DELETE
            else:
                radius = self.scenario.obstacles[index].radius
                marker.type = Marker.CYLINDER
                marker.action = Marker.ADD
                marker.pose.position.x = float(centres[index, 0])
                marker.pose.position.y = float(centres[index, 1])
                marker.pose.position.z = 0.5 * MARKER_HEIGHT
                marker.pose.orientation.w = 1.0
                marker.scale.x = marker.scale.y = 2.0 * radius
                marker.scale.z = MARKER_HEIGHT
                marker.color.r, marker.color.g, marker.color.b, marker.color.a = \
                    0.9, 0.4, 0.1, 0.8
            array.markers.append(marker)
        self.shown = live
        return array

    def contact_message(self, odom: Odometry, contact) -> ContactMsg:
        msg = ContactMsg()
        msg.header.stamp = odom.header.stamp
        msg.header.frame_id = MAP_FRAME
        msg.position = Point(x=float(contact.x), y=float(contact.y))
        msg.kind = contact.kind
        if contact.kind == STATIC:
            msg.obstacle = -1
            msg.cell_x, msg.cell_y = (int(v) for v in contact.obstacle)
        else:
            msg.obstacle = int(contact.obstacle)
            msg.cell_x = msg.cell_y = -1
        msg.touched = Point(x=float(contact.point[0]), y=float(contact.point[1]))
        msg.clearance = float(contact.clearance)
        msg.count = self.contacts.count
        return msg


def main(args: list[str] | None = None) -> int:
    return run_node(WorldNode, name='world', args=args)


if __name__ == '__main__':
    sys.exit(main())
