"""The publisher process the recording tests start (``python test/support/publisher.py ...``).

It publishes ``--count`` messages of several types on TOPICS at ``--rate``, after a latched
/map, waits until every message is acknowledged and prints ``PUBLISHED {json counts}``: the
truth a recording is compared with (:func:`support.ros.published_counts`).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time

PUBLISHED = re.compile(r'^PUBLISHED (\{.*\})$', re.MULTILINE)
TOPICS = ['/clock', '/chatter', '/odom', '/wheel_speeds', '/controller/state']
NOT_ROSOUT = '^/(rosout|parameter_events)$'


# --- the publisher process ------------------------------------------------------------------------

def publish_main(argv: list[str]) -> int:
    """Publish ``--count`` messages on each of TOPICS at ``--rate``, after a latched /map."""
    import rclpy
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from wmr_msgs.msg import ControllerState, WheelSpeeds

    parser = argparse.ArgumentParser()
    parser.add_argument('--count', type=int, default=100)
    parser.add_argument('--rate', type=float, default=100.0)  # [Hz] per topic
    parser.add_argument('--no-wait', nargs='*', default=[])  # topics nobody records
    parser.add_argument('--late', type=int, default=0)  # messages on /late, created afterwards
    parser.add_argument('--forever', action='store_true')  # /odom until killed
    args = parser.parse_args(argv)

    rclpy.init()
    node = rclpy.create_node('test_publisher')
    latched = node.create_publisher(
        OccupancyGrid, '/map', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    grid = OccupancyGrid()
    grid.info.width = grid.info.height = 4
    grid.info.resolution = 0.5
    grid.data = [0] * 15 + [100]
    latched.publish(grid)
    print('LATCHED published', flush=True)
    types = {'/clock': Clock, '/chatter': String, '/odom': Odometry,
             '/wheel_speeds': WheelSpeeds, '/controller/state': ControllerState}
    publishers = {t: node.create_publisher(types[t], t, QoSProfile(depth=1000)) for t in TOPICS}

    def wait_for_subscribers(names: list[str]) -> None:
        deadline = time.monotonic() + 90.0
        while any(publishers[n].get_subscription_count() == 0 for n in names):
            if time.monotonic() > deadline:
                raise SystemExit(f'no subscriber on {names} after 90 s')
            time.sleep(0.05)

    def message(topic: str, i: int):
        if topic == '/clock':
            value = Clock()
            value.clock.sec, value.clock.nanosec = divmod(i * 10_000_000, 10**9)
        elif topic == '/chatter':
            value = String(data=f'message {i}')
        elif topic == '/odom':
            value = Odometry(child_frame_id='base_link')
            value.header.frame_id = 'odom'
            value.header.stamp.sec = i
            value.pose.pose.position.x = 0.01 * i
        elif topic == '/wheel_speeds':
            value = WheelSpeeds(left=0.001 * i, right=-0.001 * i)
            value.header.stamp.sec = i
        else:
            value = ControllerState(law='f3mpi', distance_error=0.01 * i, waypoint_count=3,
                                    waypoint_index=i % 3, goal_reached=False)
            value.header.stamp.sec = i
        return value

    wait_for_subscribers([t for t in TOPICS if t not in args.no_wait])
    time.sleep(0.3)
    counts = {t: 0 for t in TOPICS}
    start = time.monotonic()
    i = 0
    while args.forever or i < args.count:
        target = start + i / args.rate
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        for topic in (['/odom'] if args.forever else TOPICS):
            publishers[topic].publish(message(topic, i))
            counts[topic] += 1
        if args.forever and i % 100 == 0:
            print(f'PROGRESS {i}', flush=True)
        i += 1
    if args.late:
        late = node.create_publisher(String, '/late', QoSProfile(depth=1000))
        publishers['/late'] = late
        wait_for_subscribers(['/late'])
        time.sleep(0.3)
        for k in range(args.late):
            late.publish(String(data=f'late {k}'))
        counts['/late'] = args.late
    for publisher in publishers.values():
        publisher.wait_for_all_acked()
    print('PUBLISHED ' + json.dumps(counts), flush=True)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(publish_main(sys.argv[1:]))
