"""Bag decoding speed: wmr_sim.bag's reader and decoder, with rclpy's deserializer as baseline.

    python bench/bag_bench.py [--bag BAG] [--quick]      (after source install/setup.bash)

For every topic of the bag it decodes each recorded payload with ``BagReader.decode`` (the
schema stored in the bag, no installed types needed) and, as the baseline in the same run, with
``rclpy.serialization.deserialize_message`` into the installed message class (the C type
support, what a node pays). It prints messages per second of both and their ratio, per topic and
for the whole bag, and how fast the bag is opened and every payload read: complete (through its
summary and chunk index) and, as after a SIGKILLed recorder, cut in half (the
recovery scan from the start, same-run ratio to the complete read).

Without ``--bag`` it writes a bag with the mission's topics and rates (10 s of sim time, the
thesis map) and decodes that; ``--bag runs/<stamp>/bag`` measures a real mission bag (the
README quotes one). ``--quick`` uses short timing budgets (what the test runs).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

# rates [Hz] of the mission's recorded topics (runs/<stamp>/bag of `make run`)
MISSION_RATES = {'/clock': 32, '/joint_states': 64, '/odom': 29, '/wheel_speeds': 29,
                 '/wheel_cmd': 29, '/controller/state': 29}


def _best_rate(function, count: int, budget: float) -> float:
    """Items per second of ``function()`` (which handles ``count`` items): the best of repeats."""
    best = 0.0
    started, rounds = time.perf_counter(), 0
    while time.perf_counter() - started < budget or rounds < 3:
        begin = time.perf_counter()
        function()
        best = max(best, count / max(time.perf_counter() - begin, 1e-9))
        rounds += 1
    return best


def write_mission_like_bag(directory: Path, seconds: float = 10.0) -> Path:
    """A bag with the mission's topics, types and rates; the map is the thesis's 20 x 20 m."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry
    from nav_msgs.msg import Path as PathMessage
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from wmr_msgs.msg import ControllerState, WheelSpeeds
    from wmr_sim.bag import BagWriter

    def odometry(t: float) -> Odometry:
        message = Odometry(child_frame_id='base_link')
        message.header.frame_id = 'odom'
        message.pose.pose.position.x = t
        message.pose.covariance = [0.01 * i for i in range(36)]
        return message

    samples = {
        '/clock': (Clock, lambda t: Clock()),
        '/joint_states': (JointState, lambda t: JointState(
            name=['left_wheel_joint', 'right_wheel_joint'], position=[t, t],
            velocity=[1.0, 1.1], effort=[])),
        '/odom': (Odometry, odometry),
        '/wheel_speeds': (WheelSpeeds, lambda t: WheelSpeeds(left=t, right=t)),
        '/wheel_cmd': (WheelSpeeds, lambda t: WheelSpeeds(left=t, right=t)),
        '/controller/state': (ControllerState, lambda t: ControllerState(
            law='f3mpi', distance_error=t, waypoint_count=4)),
    }
    grid = OccupancyGrid()
    grid.header.frame_id = 'map'
    grid.info.width = grid.info.height = 200
    grid.info.resolution = 0.1
    grid.data = [100 if (i // 200 - 100) ** 2 + (i % 200 - 100) ** 2 < 400 else 0
                 for i in range(200 * 200)]
    plan = PathMessage()
    plan.header.frame_id = 'map'
    plan.poses = [PoseStamped() for _ in range(30)]
    bag = directory / 'mission'
    with BagWriter(bag) as writer:
        writer.add_topic('/map', 'nav_msgs/msg/OccupancyGrid')
        writer.write('/map', serialize_message(grid), 1)
        writer.add_topic('/plan', 'nav_msgs/msg/Path')
        writer.write('/plan', serialize_message(plan), 2)
        events = []
        for topic, (message_type, _make) in samples.items():
            writer.add_topic(topic, f'{message_type.__module__.split(".")[0]}/msg/'
                             f'{message_type.__name__}')
            period = 1.0 / MISSION_RATES[topic]
            events += [(round(k * period * 1e9) + 10, topic)
                       for k in range(int(seconds * MISSION_RATES[topic]))]
        for log_time, topic in sorted(events):
            writer.write(topic, serialize_message(samples[topic][1](log_time * 1e-9)), log_time)
    return bag


def main(bag_path: Path | None, quick: bool) -> int:
    from rclpy.serialization import deserialize_message

    from wmr_sim.bag import BagError, BagReader
    from wmr_sim.bag_ros import import_message_type

    budget = 0.2 if quick else 2.0
    with tempfile.TemporaryDirectory(prefix='bag_bench_') as work:
        if bag_path is None:
            bag_path = write_mission_like_bag(Path(work))
            what = 'a bag of the mission topic mix (10 s, written by this benchmark)'
        else:
            what = str(bag_path)
        try:
            reader = BagReader(bag_path)
            messages = list(reader.messages())
        except BagError as error:
            print(f'bag_bench: {error}', file=sys.stderr)
            return 2
        read_rate = _best_rate(lambda: list(BagReader(bag_path).messages()), len(messages),
                               budget)
        storage = bag_path if bag_path.is_file() else sorted(bag_path.glob('*.mcap'))[0]
        cut = Path(work) / 'cut.mcap'
        cut.write_bytes(storage.read_bytes()[:storage.stat().st_size // 2])
        recovered = BagReader(cut)
        kept = len(list(recovered.messages()))
        scan_rate = _best_rate(lambda: list(BagReader(cut).messages()), kept, budget)
        print(f'bag_bench: {what}: {len(messages)} messages on {len(reader.topics)} topics')
        print(f'open + read every payload: {read_rate:,.0f} msg/s')
        print(f'cut in half, recovered {kept} messages: {scan_rate:,.0f} msg/s '
              f'({scan_rate / read_rate:.2f} x the complete read)')
        print(f'{"topic":28s} {"messages":>8s} {"wmr msg/s":>12s} {"rclpy msg/s":>12s} '
              f'{"ratio":>6s}')
        total_wmr = total_rclpy = 0.0
        for topic in sorted(reader.topics):
            recorded = [m for m in messages if m.topic == topic]
            if not recorded:
                continue
            message_type = import_message_type(reader.topics[topic].type)
            for message in recorded:  # decoders built (and checked) outside the timing
                reader.decode(message)
            ours = _best_rate(lambda recorded=recorded: [reader.decode(m) for m in recorded],
                              len(recorded), budget)
            theirs = _best_rate(lambda recorded=recorded, cls=message_type: [
                deserialize_message(m.data, cls) for m in recorded], len(recorded), budget)
            total_wmr += len(recorded) / ours
            total_rclpy += len(recorded) / theirs
            print(f'{topic:28s} {len(recorded):8d} {ours:12,.0f} {theirs:12,.0f} '
                  f'{ours / theirs:6.2f}')
        print(f'{"all topics":28s} {len(messages):8d} {len(messages) / total_wmr:12,.0f} '
              f'{len(messages) / total_rclpy:12,.0f} {total_rclpy / total_wmr:6.2f}')
        print(f'decoding the whole bag: wmr {total_wmr * 1e3:.1f} ms, rclpy baseline '
              f'{total_rclpy * 1e3:.1f} ms')
    return 0


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--bag', type=Path, help='bag directory or .mcap to decode '
                        '(default: a mission-like bag written by the benchmark)')
    parser.add_argument('--quick', action='store_true', help='short timing budgets')
    arguments = parser.parse_args()
    sys.exit(main(arguments.bag, arguments.quick))
