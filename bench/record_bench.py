"""Recording benchmark: sustained zero-loss throughput, CPU share at mission rates, round trip.

    python bench/record_bench.py [--quick]      (after source install/setup.bash)

Every node runs as its own process (wmr_sim.graph.NodeGraph) in a private ROS domain:

1. throughput: a publisher sends nav_msgs/Odometry at 5,000 msg/s for 10 s (then 10,000 and
   20,000 msg/s) to ``record``; the bag must hold every message (zero loss). The baseline, in
   the same run, is a bare raw rclpy subscriber that only counts: the recorder's CPU is printed
   as a ratio to it.
2. mission rates: the topic mix of a mission (clock 200 Hz, joint_states 400 Hz, wheel_cmd and
   controller/state 100 Hz, odom and wheel_speeds 50 Hz) for 10 s: the recorder's CPU share of
   one core, and the ratio to the bare subscriber.
3. round trip: a 2 s recorded run replayed while recording again: how far the relative timing
   of the two bags differs (the 5 ms target).

``--quick`` does 2 s runs at 5,000 msg/s only (what the test runs). Timings on the shared
2-core development machine are pessimistic; re-measure on a quiet one.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from ros_domain import lease_domain

RATE_TARGET = 5000  # [msg/s] sustained, zero loss
MISSION_RATES = {'/clock': 200, '/joint_states': 400, '/wheel_cmd': 100,
                 '/controller/state': 100, '/odom': 50, '/wheel_speeds': 50}  # [Hz]
_TICKS = os.sysconf('SC_CLK_TCK')


# --- helper processes (this file run with a sub-command) -------------------------------------

def _messages(mix: str) -> dict[str, tuple[type, bytes, int]]:
    """topic -> (type, one serialized message, rate [Hz])."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from wmr_msgs.msg import ControllerState, WheelSpeeds

    odometry = Odometry(child_frame_id='base_link')
    odometry.header.frame_id = 'odom'
    if mix.startswith('odom:'):
        return {'/odom': (Odometry, serialize_message(odometry), int(mix.split(':')[1]))}
    samples = {'/clock': (Clock, Clock()), '/odom': (Odometry, odometry),
               '/joint_states': (JointState, JointState(
                   name=['left_wheel_joint'], position=[0.1], velocity=[2.0], effort=[1.0])),
               '/wheel_cmd': (WheelSpeeds, WheelSpeeds(left=0.5, right=0.6)),
               '/wheel_speeds': (WheelSpeeds, WheelSpeeds(left=0.5, right=0.6)),
               '/controller/state': (ControllerState, ControllerState(law='f3mpi'))}
    return {t: (c, serialize_message(m), MISSION_RATES[t]) for t, (c, m) in samples.items()}


def publish_main(mix: str, seconds: float) -> int:
    """Publish the mix for ``seconds`` once every topic has a subscriber; print the counts."""
    import rclpy
    from rclpy.qos import QoSProfile

    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    topics = _messages(mix)
    publishers = {t: node.create_publisher(c, t, QoSProfile(depth=5000))
                  for t, (c, _d, _r) in topics.items()}
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        time.sleep(0.05)
    time.sleep(1.0)
    print('START', flush=True)
    counts = {t: 0 for t in topics}
    start = time.monotonic()
    while True:
        elapsed = time.monotonic() - start
        if elapsed >= seconds:
            break
        for topic, (_c, data, rate) in topics.items():
            due = min(int(elapsed * rate) + 1, round(seconds * rate))
            while counts[topic] < due:
                publishers[topic].publish(data)
                counts[topic] += 1
        time.sleep(0.0005)
    for topic, (_c, data, rate) in topics.items():  # the last slot of the last tick
        while counts[topic] < round(seconds * rate):
            publishers[topic].publish(data)
            counts[topic] += 1
    for publisher in publishers.values():
        publisher.wait_for_all_acked()
    print('DONE ' + json.dumps(counts), flush=True)
    time.sleep(1.0)
    rclpy.try_shutdown()
    return 0


def count_main(mix: str) -> int:
    """The baseline: raw subscriptions that only count, until SIGINT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile

    rclpy.init()
    node = rclpy.create_node('bench_counter')
    counts = {}
    for topic, (message_type, _d, _r) in _messages(mix).items():
        counts[topic] = 0

        def callback(_data, _info, topic=topic):
            counts[topic] += 1
        node.create_subscription(message_type, topic, callback, QoSProfile(depth=10000),
                                 raw=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print('COUNTED ' + json.dumps(counts), flush=True)
    rclpy.try_shutdown()
    return 0


# --- measuring ---------------------------------------------------------------------------------

def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a process and its threads."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise SystemExit(f'record_bench: timed out waiting for {what}')
        time.sleep(0.01)


def run_case(graph, workdir: Path, mix: str, seconds: float, consumer: str) -> dict:
    """One publisher run into ``consumer`` ('record' or 'count'); counts and consumer CPU."""
    from wmr_sim.bag import BagReader

    label = f'{consumer}-{mix.replace(":", "")}'
    bag = workdir / label
    if consumer == 'record':
        process = graph.start('wmr_sim', 'record', name=f'record_{len(graph.processes)}',
                              parameters={'output': str(bag), 'topics': list(_messages(mix))})
    else:
        process = graph.start_command([sys.executable, __file__, 'count', mix], label=label)
    publisher = graph.start_command([sys.executable, __file__, 'publish', mix, str(seconds)],
                                    label=f'publisher-{label}')
    wait_for(lambda: 'START' in publisher.output(), 120.0, 'the publisher to start')
    cpu_start, wall_start = cpu_seconds(process.pid), time.monotonic()
    wait_for(lambda: 'DONE' in publisher.output(), seconds + 120.0, 'the publisher to finish')
    time.sleep(0.5)  # let the consumer take the last messages
    cpu, wall = cpu_seconds(process.pid) - cpu_start, time.monotonic() - wall_start
    published = json.loads(re.search(r'DONE (\{.*\})', publisher.output()).group(1))
    process.stop(timeout=30.0)
    publisher.stop()
    if consumer == 'record':
        received = {n: t.message_count for n, t in BagReader(bag).topics.items()}
    else:
        received = json.loads(re.search(r'COUNTED (\{.*\})', process.output()).group(1))
    return {'published': published, 'received': received, 'cpu': cpu, 'wall': wall,
            'seconds': seconds,
            'lost': sum(published.values()) - sum(received.get(t, 0) for t in published)}


def round_trip(graph, workdir: Path) -> dict:
    """Record 2 s of the mission mix, replay it while recording again: timing deviation."""
    import numpy as np

    from wmr_sim.bag import BagReader

    first, second = workdir / 'trip_first', workdir / 'trip_second'
    topics = list(MISSION_RATES)
    recorder = graph.start('wmr_sim', 'record', name='record_trip1',
                           parameters={'output': str(first), 'topics': topics})
    publisher = graph.start_command([sys.executable, __file__, 'publish', 'mission', '2'],
                                    label='publisher-trip')
    wait_for(lambda: 'DONE' in publisher.output(), 120.0, 'the round-trip run')
    recorder.stop(timeout=30.0)
    publisher.stop()
    recorder = graph.start('wmr_sim', 'record', name='record_trip2',
                           parameters={'output': str(second), 'topics': topics})
    replay = graph.start('wmr_sim', 'replay', parameters={
        'bag': str(first), 'wait_for_subscribers': True, 'wait_timeout': 60.0, 'delay': 1.0})
    wait_for(lambda: not replay.alive(), 120.0, 'the replay')
    recorder.stop(timeout=30.0)
    original, again = BagReader(first), BagReader(second)
    received, sent, identical = [], [], True
    for topic in original.topics:
        a, b = list(original.messages([topic])), list(again.messages([topic]))
        identical &= [m.data for m in a] == [m.data for m in b]
        received += [y.log_time - x.log_time for x, y in zip(a, b)]
        sent += [y.publish_time - x.log_time for x, y in zip(a, b)]
    result = {'messages': len(received), 'identical': identical}
    # sent: replay's publish times (the second bag's publish time); received: the second
    # recording's receive times, which add the delivery to the recorder
    for name, offsets in (('sent', sent), ('received', received)):
        deviation = np.abs(np.array(offsets) - np.median(offsets)) * 1e-9
        result[name] = {'median': float(np.median(deviation)),
                        'p90': float(np.percentile(deviation, 90)), 'max': float(deviation.max())}
    return result


def main(quick: bool = False) -> int:
    from wmr_sim.graph import NodeGraph

    seconds = 2.0 if quick else 10.0
    rates = (RATE_TARGET,) if quick else (RATE_TARGET, 2 * RATE_TARGET, 4 * RATE_TARGET)

    domain, _lock = lease_domain()
    with tempfile.TemporaryDirectory(prefix='record_bench_') as work, \
            NodeGraph(Path(work) / 'logs', domain_id=domain) as graph:
        workdir = Path(work)
        print(f'record_bench: ROS_DOMAIN_ID={domain}, {os.cpu_count()} cores, '
              f'load average {os.getloadavg()[0]:.1f}')
        print(f'\n1. sustained Odometry throughput into record, {seconds:g} s (target >= 5000 '
              'msg/s for 10 s, zero loss)')
        for rate in rates:
            mix = f'odom:{rate}'
            base = run_case(graph, workdir, mix, seconds, 'count')
            rec = run_case(graph, workdir, mix, seconds, 'record')
            sent = sum(rec['published'].values())
            got = sum(rec['received'].values())
            print(f'  offered {rate} msg/s: recorded {got}/{sent} messages = '
                  f'{got / rec["seconds"]:.0f} msg/s, lost {rec["lost"]}'
                  f'{" (zero loss)" if rec["lost"] == 0 else ""}; recorder CPU '
                  f'{rec["cpu"] / rec["wall"]:.0%} of a core = {rec["cpu"] / base["cpu"]:.2f} x '
                  f'the bare subscriber ({base["cpu"] / base["wall"]:.0%}, lost {base["lost"]})')
        print(f'\n2. mission rates (900 msg/s, 6 topics), {seconds:g} s')
        base = run_case(graph, workdir, 'mission', seconds, 'count')
        rec = run_case(graph, workdir, 'mission', seconds, 'record')
        print(f'  recorder CPU share {rec["cpu"] / rec["wall"]:.1%} of one core '
              f'({rec["cpu"] / base["cpu"]:.2f} x the bare subscriber at '
              f'{base["cpu"] / base["wall"]:.1%}); lost {rec["lost"]} of '
              f'{sum(rec["published"].values())}')
        print('\n3. round trip (record, replay while recording), mission mix, 2 s')
        trip = round_trip(graph, workdir)
        print(f'  {trip["messages"]} messages, payloads identical: {trip["identical"]}; '
              'relative timing deviation (target 5 ms):')
        for name, what in (('sent', 'replay publish times'),
                           ('received', 'second recording receive times')):
            d = trip[name]
            print(f'    {what:31s} median {d["median"] * 1e3:.2f} ms, 90th percentile '
                  f'{d["p90"] * 1e3:.2f} ms, max {d["max"] * 1e3:.2f} ms')
    return 0


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('command', nargs='?', default='bench', choices=['bench', 'publish',
                                                                        'count'])
    parser.add_argument('mix', nargs='?', default='mission')
    parser.add_argument('seconds', nargs='?', type=float, default=10.0)
    parser.add_argument('--quick', action='store_true',
                        help='2 s runs at 5,000 msg/s only (a smoke run, not the measurement)')
    arguments = parser.parse_args()
    if arguments.command == 'publish':
        sys.exit(publish_main(arguments.mix, arguments.seconds))
    if arguments.command == 'count':
        sys.exit(count_main(arguments.mix))
    sys.exit(main(quick=arguments.quick))
