"""The planner senses and replans (issue 12), as processes: world, planner and a probe.

The probe stands in for the robot and the navigator: it publishes ``odom`` (the robot
standing at the start) and the route on ``waypoints``; the world scans a disc standing on
the route. Checked against independent geometry (shapely): the planner's obstacle layer
marks the disc, its replan leaves the disc the planner's clearance, every attempt is on
``planner/replans``; without scans nothing is replanned.
"""

from __future__ import annotations

import math
import re
import threading
import time

import numpy as np
import pytest
import shapely
import yaml
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from wmr_msgs.msg import ReplanEvent
from wmr_sim.scenario_gen import BoxMap

from support.ros import wait_for_output

pytestmark = pytest.mark.graph

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
DISC = (8.0, 5.0, 0.6)  # [m] x, y, radius: on the route
START, GOAL = (2.0, 5.0), (18.0, 5.0)
PLANNER_RADIUS = 0.4  # [m] the planner's default robot_radius


def room(tmp_path):
    blocked = np.zeros((20, 40), dtype=bool)  # 20 m x 10 m of 0.5 m cells
    blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = True
    return BoxMap(blocked, 0.5, (0.0, 0.0), ()).write(tmp_path / 'map')


class Inbox:
    def __init__(self, probe, kind, topic, qos) -> None:
        self.messages = []
        self.lock = threading.Lock()
        probe.node.create_subscription(kind, topic, self.add, qos)

    def add(self, message) -> None:
        with self.lock:
            self.messages.append(message)


def odom(t: float) -> Odometry:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    msg.pose.pose.position.x, msg.pose.pose.position.y = START
    msg.pose.pose.orientation.w = 1.0
    return msg


def route(t: float) -> Path:
    msg = Path()
    msg.header.frame_id = 'map'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    for x, y in (START, GOAL):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def start(graph, tmp_path, scan: bool, period: float, disc=DISC):
    map_yaml = str(room(tmp_path))
    planner = graph.start('wmr_planner', 'planner', parameters={
        'map_yaml': map_yaml, 'replan_period': period})
    world = None
    if scan:
        scenario = tmp_path / 'scenario.yaml'
        scenario.write_text(yaml.safe_dump({'obstacles': [
            {'radius': disc[2], 'path': [[0.0, disc[0], disc[1]]]}]}))
        world = graph.start('wmr_sim', 'world', parameters={
            'map_yaml': map_yaml, 'scenario': str(scenario), 'lidar.noise_std': 0.0})
    return planner, world


def drive(probe, seconds: float, t0: float = 0.0) -> float:
    publisher = probe.node.create_publisher(Odometry, 'odom', QoSProfile(depth=10))
    t = t0
    while t < t0 + seconds:
        publisher.publish(odom(t))
        time.sleep(0.01)
        t += 0.02
    return t


def test_a_disc_on_the_route_is_layered_and_replanned_round(graph, ros_probe, tmp_path):
    planner, world = start(graph, tmp_path, scan=True, period=0.0)
    layers = Inbox(ros_probe, OccupancyGrid, 'planner/obstacle_layer', LATCHED)
    events = Inbox(ros_probe, ReplanEvent, 'planner/replans', QoSProfile(depth=100))
    routes = Inbox(ros_probe, Path, 'waypoints', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    wait_for_output(ros_probe, planner, 'planner ready', timeout=120.0)
    wait_for_output(ros_probe, world, 'world: 40 x 20 cells')
    waypoints = ros_probe.node.create_publisher(Path, 'waypoints', LATCHED)
    ros_probe.wait_for(lambda: waypoints.get_subscription_count() >= 2, 20.0, 'planner route')
    waypoints.publish(route(0.0))
    t, deadline = 0.0, time.monotonic() + 60.0
    while not any(e.succeeded for e in events.messages) and time.monotonic() < deadline:
        t = drive(ros_probe, 0.1, t)  # the robot stands; sim time runs, the world scans
    assert any(e.succeeded for e in events.messages), 'no replan in 60 s'
    drive(ros_probe, 0.3, t)
    time.sleep(0.5)
    event = next(e for e in events.messages if e.succeeded)
    assert (event.reason, event.replans, event.attempts) == (ReplanEvent.BLOCKED, 1, 1)
    # the disc's edge is 5.4 m ahead of the robot, in a cell from x = 7 m; the cells whose
    # centre is within inflation_radius (0.9 m) of it block from at most a cell before that
    edge = DISC[0] - DISC[2] - START[0]
    assert 7.0 - 0.9 - 0.5 - START[0] <= event.blocked_distance < edge
    assert event.planning_time > 0.0 and event.length > math.dist(START, GOAL)
    # the layer: the marked cells are the disc's (each within a cell diagonal of its circle)
    ros_probe.wait_for(lambda: layers.messages, 20.0, 'the obstacle layer')
    def replanned() -> list[Path]:
        # the planner's route of the event's stamp; a replan decided at the first odometry
        # (t = 0) has the stamp of the route this test sent, which is not the replan
        return [r for r in routes.messages
                if (r.header.stamp.sec, r.header.stamp.nanosec)
                == (event.header.stamp.sec, event.header.stamp.nanosec)
                and [(p.pose.position.x, p.pose.position.y) for p in r.poses] != [START, GOAL]]

    ros_probe.wait_for(replanned, 20.0, 'the replanned route')
    layer = layers.messages[-1]
    data = np.array(layer.data, dtype=np.int16).reshape(layer.info.height, layer.info.width)
    iy, ix = np.nonzero(data == 100)
    assert len(ix) >= 3 and set(np.unique(data)) <= {0, 100}
    centres = np.column_stack(((ix + 0.5) * 0.5, (iy + 0.5) * 0.5))
    gaps = np.hypot(centres[:, 0] - DISC[0], centres[:, 1] - DISC[1]) - DISC[2]
    assert np.all(np.abs(gaps) <= 0.5 * math.sqrt(2) / 2 + 1e-9)
    # the new route keeps the planner's clearance from the disc (independent: shapely)
    new = replanned()[0]
    line = shapely.LineString([(p.pose.position.x, p.pose.position.y) for p in new.poses])
    assert line.distance(shapely.Point(DISC[:2])) >= DISC[2] + PLANNER_RADIUS - 0.05
    # without its first point (the robot's position): it ends at the goal
    assert line.coords[-1] == pytest.approx(GOAL)
    assert shapely.LineString([START, line.coords[0]]).distance(
        shapely.Point(DISC[:2])) >= DISC[2] + PLANNER_RADIUS - 0.05
    # the same layer, no period: no further attempt
    assert len(events.messages) == 1


def test_without_scans_nothing_is_replanned(graph, ros_probe, tmp_path):
    planner, _ = start(graph, tmp_path, scan=False, period=0.5)
    events = Inbox(ros_probe, ReplanEvent, 'planner/replans', QoSProfile(depth=100))
    wait_for_output(ros_probe, planner, 'planner ready', timeout=120.0)
    waypoints = ros_probe.node.create_publisher(Path, 'waypoints', LATCHED)
    ros_probe.wait_for(lambda: waypoints.get_subscription_count() >= 1, 20.0, 'planner route')
    waypoints.publish(route(0.0))
    drive(ros_probe, 2.0)
    time.sleep(1.0)
    assert events.messages == []  # a static run: no scan, no replanning
    assert re.search(r'replan \d', planner.output()) is None


def test_with_scans_the_period_replans_a_clear_route(graph, ros_probe, tmp_path):
    planner, world = start(graph, tmp_path, scan=True, period=0.5, disc=(10.0, 8.0, 0.5))
    events = Inbox(ros_probe, ReplanEvent, 'planner/replans', QoSProfile(depth=100))
    wait_for_output(ros_probe, planner, 'planner ready', timeout=120.0)
    waypoints = ros_probe.node.create_publisher(Path, 'waypoints', LATCHED)
    ros_probe.wait_for(lambda: waypoints.get_subscription_count() >= 1, 20.0, 'planner route')
    waypoints.publish(route(0.0))
    t, deadline = 0.0, time.monotonic() + 60.0
    while len(events.messages) < 3 and time.monotonic() < deadline:
        t = drive(ros_probe, 0.1, t)
    assert len(events.messages) >= 3
    assert {e.reason for e in events.messages} == {ReplanEvent.PERIOD}
    assert all(e.succeeded and e.blocked_distance == -1.0 for e in events.messages)
    stamps = [e.header.stamp.sec + e.header.stamp.nanosec * 1e-9 for e in events.messages]
    assert all(later - earlier >= 0.5 - 1e-9 for earlier, later in zip(stamps, stamps[1:]))
    assert [e.replans for e in events.messages] == list(range(1, len(events.messages) + 1))
    assert all(e.warm_start for e in events.messages[1:])  # from the previous replan's trail
