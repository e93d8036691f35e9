"""The world node as a process: scan geometry, contacts, a refused scenario (issue 12).

The probe stands in for the robot node: it publishes ``odom`` at chosen poses and sim times.
Expected ranges come from an independent caster written here (the slab method against every
occupied cell's square and the closed-form ray-circle intersection, vectorised in numpy), not
from the DDA traversal of ``wmr_planner.raytrace`` the node uses.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
import yaml
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from wmr_msgs.msg import Contact
from wmr_sim.scenario_gen import BoxMap

from support.ros import wait_for_output

pytestmark = pytest.mark.graph

RESOLUTION = 0.5  # [m]
ORIGIN = (-1.0, -2.0)  # [m]


def room() -> BoxMap:
    """A 10 m x 8 m room (walls one cell thick) with a 1 m x 1.5 m box in it."""
    blocked = np.zeros((16, 20), dtype=bool)
    blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = True
    blocked[9:12, 12:14] = True
    return BoxMap(blocked, RESOLUTION, ORIGIN, ())


def slab_ranges(blocked, resolution, origin, pose, angles, discs) -> np.ndarray:
    """Distance along each beam to the nearest closed cell square or disc (inf: none)."""
    x, y, theta = pose
    iy, ix = np.nonzero(blocked)
    x0 = origin[0] + ix * resolution
    y0 = origin[1] + iy * resolution
    out = np.full(len(angles), np.inf)
    for k, angle in enumerate(angles):
        dx, dy = math.cos(theta + angle), math.sin(theta + angle)
        with np.errstate(divide='ignore', invalid='ignore'):
            tx = np.sort(np.stack([(x0 - x) / dx, (x0 + resolution - x) / dx]), axis=0) \
                if dx != 0.0 else np.where((x0 <= x) & (x <= x0 + resolution),
                                           [[-np.inf], [np.inf]], [[np.inf], [-np.inf]])
            ty = np.sort(np.stack([(y0 - y) / dy, (y0 + resolution - y) / dy]), axis=0) \
                if dy != 0.0 else np.where((y0 <= y) & (y <= y0 + resolution),
                                           [[-np.inf], [np.inf]], [[np.inf], [-np.inf]])
        near = np.maximum(tx[0], ty[0])
        far = np.minimum(tx[1], ty[1])
        hit = (near <= far) & (far >= 0.0)
        best = np.min(np.maximum(near[hit], 0.0)) if hit.any() else np.inf
        for cx, cy, r in discs:
            fx, fy = x - cx, y - cy
            b = fx * dx + fy * dy
            c = fx * fx + fy * fy - r * r
            disc = b * b - c
            if disc >= 0.0:
                t = -b - math.sqrt(disc)
                if t >= 0.0:
                    best = min(best, t)
        out[k] = best
    return out


def odom(x: float, y: float, theta: float, t: float) -> Odometry:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(theta / 2), \
        math.cos(theta / 2)
    return msg


class Inbox:
    """Keeps what arrives on one topic of the probe."""

    def __init__(self, probe, kind, topic: str) -> None:
        self.messages: list = []
        self.lock = threading.Lock()
        probe.node.create_subscription(kind, topic, self.add, QoSProfile(depth=100))

    def add(self, msg) -> None:
        with self.lock:
            self.messages.append(msg)


def write_scenario(path, obstacles) -> str:
    path.write_text(yaml.safe_dump({'obstacles': obstacles}))
    return str(path)


def start_world(graph, tmp_path, scenario: str, **parameters):
    map_yaml = room().write(tmp_path / 'map')
    return graph.start('wmr_sim', 'world', parameters={
        'map_yaml': str(map_yaml), 'scenario': scenario, **parameters})


def test_scan_has_the_exact_ranges_of_an_independent_caster(graph, ros_probe, tmp_path) -> None:
    # a disc that appears at 1 s: the first scan (t = 0.5) misses it, the one at t = 1.2 sees it
    disc = (6.0, 1.5, 0.6)
    scenario = write_scenario(tmp_path / 'scenario.yaml', [
        {'radius': disc[2], 'appear': 1.0, 'path': [[0.0, disc[0], disc[1]]]}])
    world = start_world(graph, tmp_path, scenario, **{
        'lidar.noise_std': 0.0, 'lidar.range_max': 6.0, 'lidar.beams': 180,
        'lidar.angle_increment': 2 * math.pi / 180})
    scans = Inbox(ros_probe, LaserScan, 'scan')
    markers = Inbox(ros_probe, MarkerArray, 'world/obstacles')
    publisher = ros_probe.node.create_publisher(Odometry, 'odom', QoSProfile(depth=10))
    wait_for_output(ros_probe, world, 'world: 20 x 16 cells')
    ros_probe.wait_for(lambda: publisher.get_subscription_count() > 0, 20.0, 'world on odom')
    ros_probe.wait_for(lambda: ros_probe.node.count_publishers('scan') > 0, 20.0, 'scan')

    poses = [((2.2, 1.3, 0.4), 0.5), ((2.2, 1.3, 0.4), 0.52), ((1.0, 3.7, -2.5), 1.2)]
    for pose, t in poses:
        publisher.publish(odom(*pose, t))
        ros_probe.wait_for(lambda t=t: len(scans.messages) >= 1 + (t > 1.0), 20.0, 'a scan')
    # the odom at 0.52 s is within the same 0.1 s scan period: no scan for it
    assert len(scans.messages) == 2
    angles = -math.pi + np.arange(180) * 2 * math.pi / 180
    for scan, (pose, t), discs in zip(scans.messages, (poses[0], poses[2]), ([], [disc])):
        assert scan.header.frame_id == 'base_link'
        assert scan.header.stamp.sec + scan.header.stamp.nanosec * 1e-9 == pytest.approx(t)
        assert (scan.angle_min, scan.range_min, scan.range_max) == \
            pytest.approx((-math.pi, 0.12, 6.0))
        assert scan.angle_increment == pytest.approx(2 * math.pi / 180)
        assert scan.angle_max == pytest.approx(-math.pi + 179 * 2 * math.pi / 180)
        assert scan.scan_time == pytest.approx(0.1)
        truth = slab_ranges(room().blocked, RESOLUTION, ORIGIN, pose, angles, discs)
        truth[truth > 6.0] = np.inf
        ranges = np.array(scan.ranges)
        assert np.array_equal(np.isinf(ranges), np.isinf(truth))
        assert np.isinf(truth).any() and np.isfinite(truth).any()  # both kinds of beam
        finite = np.isfinite(truth)
        assert ranges[finite] == pytest.approx(truth[finite], abs=1e-5)  # float32 on the wire
    # the disc shortened some beams of the second scan
    without = slab_ranges(room().blocked, RESOLUTION, ORIGIN, poses[2][0], angles, [])
    assert (np.array(scans.messages[1].ranges) < np.minimum(without, 6.0) - 0.1).sum() >= 5
    # markers: none before the disc appeared, one cylinder of its diameter after
    ros_probe.wait_for(lambda: len(markers.messages) >= 2, 20.0, 'markers')
    assert markers.messages[0].markers == []
    (marker,) = markers.messages[1].markers
    assert (marker.id, marker.type, marker.header.frame_id) == (0, marker.CYLINDER, 'map')
    assert (marker.pose.position.x, marker.pose.position.y, marker.scale.x) == \
        pytest.approx((disc[0], disc[1], 2 * disc[2]))


def test_noise_has_the_configured_spread(graph, ros_probe, tmp_path) -> None:
    world = start_world(graph, tmp_path, '', **{'lidar.noise_std': 0.05, 'lidar.seed': 3})
    scans = Inbox(ros_probe, LaserScan, 'scan')
    publisher = ros_probe.node.create_publisher(Odometry, 'odom', QoSProfile(depth=10))
    wait_for_output(ros_probe, world, 'world: 20 x 16 cells')
    ros_probe.wait_for(lambda: publisher.get_subscription_count() > 0, 20.0, 'world on odom')
    pose = (2.2, 1.3, 0.4)
    for k in range(5):
        publisher.publish(odom(*pose, 0.1 * k))
        ros_probe.wait_for(lambda k=k: len(scans.messages) > k, 20.0, f'scan {k}')
    truth = slab_ranges(room().blocked, RESOLUTION, ORIGIN, pose,
                        -math.pi + np.arange(360) * 2 * math.pi / 360, [])
    errors = np.concatenate([np.array(s.ranges) - truth for s in scans.messages])
    # 1800 deviates of N(0, 0.05): mean within 5 sigma / sqrt(n), std within 10 %
    assert abs(errors.mean()) < 5 * 0.05 / math.sqrt(errors.size)
    assert errors.std() == pytest.approx(0.05, rel=0.1)


def test_driving_into_a_disc_and_a_wall_reports_each_contact_once(graph, ros_probe,
                                                                  tmp_path) -> None:
    scenario = write_scenario(tmp_path / 'scenario.yaml', [
        {'radius': 0.5, 'path': [[0.0, 5.0, 1.0]]}])
    world = start_world(graph, tmp_path, scenario)
    contacts = Inbox(ros_probe, Contact, 'world/contacts')
    publisher = ros_probe.node.create_publisher(Odometry, 'odom', QoSProfile(depth=10))
    wait_for_output(ros_probe, world, 'world: 20 x 16 cells')
    ros_probe.wait_for(lambda: publisher.get_subscription_count() > 0, 20.0, 'world on odom')
    # along y = 1 towards the disc (edge at x = 4.5): contact from x = 4.25 (robot radius 0.3;
    # positions off the exact touching distance, where rounding would decide)
    xs = np.round(2.05 + 0.1 * np.arange(26), 10)
    for k, x in enumerate(xs):
        publisher.publish(odom(float(x), 1.0, 0.0, 0.02 * k))
    ros_probe.wait_for(lambda: len(contacts.messages) >= 1, 20.0, 'a contact')
    # then back out, and into the right wall (its face at x = 8.5) along y = 3.2
    t0 = 0.02 * len(xs)
    for k, x in enumerate(np.round(7.05 + 0.1 * np.arange(14), 10)):
        publisher.publish(odom(float(x), 3.2, 0.0, t0 + 0.02 * k))
    ros_probe.wait_for(lambda: len(contacts.messages) >= 2, 20.0, 'a second contact')
    dynamic, static = contacts.messages[:2]
    assert (dynamic.kind, dynamic.obstacle, dynamic.count) == (Contact.DYNAMIC, 0, 1)
    assert dynamic.position.x == pytest.approx(4.25)
    assert dynamic.touched.x == pytest.approx(4.5) and dynamic.touched.y == pytest.approx(1.0)
    assert dynamic.clearance == pytest.approx(-0.05)
    assert (static.kind, static.obstacle, static.count) == (Contact.STATIC, -1, 2)
    assert static.position.x == pytest.approx(8.25)
    assert (static.cell_x, static.cell_y) == (19, 10)  # x in [8.5, 9], y in [3, 3.5]
    assert (static.touched.x, static.touched.y) == pytest.approx((8.5, 3.2))
    assert static.clearance == pytest.approx(-0.05)
    assert 'contact at t=' in world.output() and 'dynamic obstacle 0' in world.output()
    assert len(contacts.messages) == 2  # each contact once, however long it lasts


@pytest.mark.parametrize('obstacles, entry, reason', [
    ([{'radius': -1.0, 'path': [[0.0, 1.0, 1.0]]}], 'obstacles[0]', 'radius'),
    ([{'radius': 0.5, 'path': [[0.0, 1.0, 1.0]]},
      {'radius': 0.5, 'path': [[1.0, 1.0, 1.0], [1.0, 2.0, 2.0]]}], 'obstacles[1].path[1]',
     'increasing'),
    ([{'radius': 0.5, 'speed': 2.0, 'path': [[0.0, 1.0, 1.0]]}], 'obstacles[0]', 'speed'),
])
def test_a_bad_scenario_exits_2_naming_the_file_the_entry_and_the_reason(
        graph, ros_probe, tmp_path, obstacles, entry, reason) -> None:
    scenario = write_scenario(tmp_path / 'bad.yaml', obstacles)
    world = start_world(graph, tmp_path, scenario)
    ros_probe.wait_for(lambda: not world.alive(), 30.0, 'the world to exit')
    output = world.output()
    assert world.returncode == 2, output
    assert 'cannot start' in output and scenario in output
    assert entry in output and reason in output
    assert 'Traceback' not in output
