"""The record executable, as its own process, recording publishers in other processes.

Zero loss (publisher counts equal bag counts), latched topics published before the recorder
started, topics that appear later, topic selection, clean close on SIGINT and SIGTERM,
recovery after SIGKILL (reader, replay and report say how much), bad parameters, and the
recorded run opened by the independent readers (mcap-ros2-support, rosbags).

Run as a script (``python test/test_record.py publish ...``) this file is the publisher process
the tests start: it publishes known counts of several types and prints them.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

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


if __name__ == '__main__' and len(sys.argv) > 1 and sys.argv[1] == 'publish':
    sys.exit(publish_main(sys.argv[2:]))


# --- helpers for the tests ------------------------------------------------------------------------

from conftest import REPO_ROOT  # noqa: E402

PUBLISHER = Path(__file__).resolve()


def start_publisher(graph, *args: str, label: str = 'publisher'):
    return graph.start_command([sys.executable, str(PUBLISHER), 'publish', *args], label=label)


def wait_for_output(probe, process, text: str, timeout: float = 60.0) -> None:
    probe.wait_for(lambda: text in process.output() or not process.alive(), timeout,
                   f"'{text}' from {process.label}")
    assert text in process.output(), process.output()


def published_counts(probe, process, timeout: float = 120.0) -> dict[str, int]:
    probe.wait_for(lambda: not process.alive(), timeout, f'{process.label} to finish')
    assert process.returncode == 0, process.output()
    match = PUBLISHED.search(process.output())
    assert match, process.output()
    return json.loads(match.group(1))


def bag_counts(bag) -> dict[str, int]:
    from wmr_sim.bag import BagReader

    return {name: topic.message_count for name, topic in BagReader(bag).topics.items()}


def wait_for_subscribed(probe, recorder, topics, timeout: float = 60.0) -> None:
    for topic in topics:
        wait_for_output(probe, recorder, f"subscribed to '{topic}'", timeout)


# --- tests ----------------------------------------------------------------------------------------

def test_every_published_message_is_recorded_and_independent_readers_read_them(
        graph, ros_probe, tmp_path):
    publisher = start_publisher(graph, '--count', '300', '--rate', '150')
    wait_for_output(ros_probe, publisher, 'LATCHED published')
    bag = tmp_path / 'run' / 'bag'
    recorder = graph.start('wmr_sim', 'record', parameters={'output': str(bag)})
    published = published_counts(ros_probe, publisher)
    assert recorder.stop(timeout=20) == 0, recorder.output()  # SIGINT
    from wmr_sim.bag import BagReader

    assert BagReader(bag).recovered == []  # closed cleanly: footer, summary, metadata.yaml
    recorded = bag_counts(bag)
    for topic, count in published.items():
        assert recorded.get(topic) == count, (topic, recorded)
    assert recorded['/map'] == 1  # latched before the recorder started
    assert '/rosout' in recorded  # every topic of the graph
    check_independent_readers(bag, published)


def check_independent_readers(bag: Path, published: dict[str, int]) -> None:
    import yaml
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from test_bag_interop import jazzy_typestore_with_wmr_msgs

    (mcap_file,) = bag.glob('*.mcap')
    decoded: dict[str, int] = {}
    with open(mcap_file, 'rb') as stream:
        for _s, channel, _m, message in make_reader(
                stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == '/controller/state':
                assert message.law == 'f3mpi'
    for path in (bag, mcap_file):
        read: dict[str, int] = {}
        with AnyReader([path], default_typestore=jazzy_typestore_with_wmr_msgs()) as reader:
            for connection, _t, raw in reader.messages():
                if connection.topic in published or connection.topic == '/map':
                    reader.deserialize(raw, connection.msgtype)
                read[connection.topic] = read.get(connection.topic, 0) + 1
        assert read == decoded
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count'] if t['message_count']} == decoded
    for topic, count in published.items():
        assert decoded[topic] == count


def test_selection_late_topics_sigterm_and_fixed_parameters(graph, ros_probe, tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    bag = tmp_path / 'bag'
    recorder = graph.start('wmr_sim', 'record', parameters={
        'output': str(bag), 'exclude': '^/(odom|rosout|parameter_events)$'})
    wait_for_output(ros_probe, recorder, 'recording to')
    publisher = start_publisher(graph, '--count', '50', '--rate', '100', '--late', '40',
                                '--no-wait', '/odom')
    # parameters that shape the file are read-only: they cannot change while recording
    client = AsyncParameterClient(ros_probe.node, 'record')
    assert client.wait_for_services(timeout_sec=30.0)
    future = client.set_parameters([Parameter('compression', value='none')])
    ros_probe.wait_for(future.done, 30.0, 'set_parameters response')
    (outcome,) = future.result().results
    assert not outcome.successful and 'read-only' in outcome.reason
    published = published_counts(ros_probe, publisher)
    recorder.send_signal(15)  # SIGTERM
    ros_probe.wait_for(lambda: not recorder.alive(), 30.0, 'recorder to exit on SIGTERM')
    assert recorder.returncode == 0, recorder.output()
    from wmr_sim.bag import BagReader

    reader = BagReader(bag)
    assert reader.recovered == [] and (bag / 'metadata.yaml').exists()  # closed cleanly
    recorded = {n: t.message_count for n, t in reader.topics.items()}
    assert '/odom' not in recorded and '/rosout' not in recorded
    assert recorded['/late'] == published['/late'] == 40  # appeared after recording began
    for topic in ('/clock', '/chatter', '/wheel_speeds', '/controller/state'):
        assert recorded[topic] == published[topic]


def test_sigkill_leaves_complete_chunks_that_reader_replay_and_report_recover(
        graph, ros_probe, tmp_path):
    from wmr_sim.bag import BagReader

    bag = tmp_path / 'bag'
    recorder = graph.start('wmr_sim', 'record', parameters={
        'output': str(bag), 'chunk_size': 4096, 'topics': ['/odom']})
    publisher = start_publisher(graph, '--rate', '200', '--forever',
                                '--no-wait', *[t for t in TOPICS if t != '/odom'])
    wait_for_output(ros_probe, publisher, 'PROGRESS 400', timeout=90.0)
    assert recorder.kill() == -9
    publisher.stop()
    reader = BagReader(bag)
    (recovery,) = reader.recovered
    assert not (bag / 'metadata.yaml').exists()
    assert recovery.complete_chunks >= 10 and recovery.messages == reader.message_count
    stamps = [reader.decode(m).header.stamp.sec for m in reader.messages()]
    assert stamps == list(range(stamps[0], stamps[0] + len(stamps)))  # a gap-free prefix
    # replay plays what was recovered and says how much
    replay = graph.start('wmr_sim', 'replay', parameters={'bag': str(bag), 'rate': 20.0})
    ros_probe.wait_for(lambda: not replay.alive(), 60.0, 'replay to finish')
    assert replay.returncode == 0, replay.output()
    assert f'recovered {recovery.messages} messages from {recovery.complete_chunks} ' \
           'complete chunks' in replay.output()
    assert f'played {recovery.messages} messages' in replay.output()
    # the report, too
    completed = subprocess.run(
        [sys.executable, str(REPO_ROOT / 'scripts' / 'report.py'), str(bag),
         '--out', str(tmp_path / 'report')], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    assert f'recovered {recovery.messages} messages' in completed.stderr
    summary = json.loads((tmp_path / 'report' / 'summary.json').read_text())
    assert summary['recovered'][0]['messages'] == recovery.messages
    assert summary['message_counts'] == {'/odom': recovery.messages}


def test_default_output_is_runs_timestamp_bag_in_the_working_directory(graph, ros_probe,
                                                                       tmp_path):
    recorder = graph.start('wmr_sim', 'record', cwd=tmp_path)
    wait_for_output(ros_probe, recorder, 'recording to')
    assert recorder.stop(timeout=20) == 0, recorder.output()
    (bag,) = (tmp_path / 'runs').glob('*/bag')
    assert re.fullmatch(r'\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d', bag.parent.name)
    assert (bag / 'bag_0.mcap').exists() and (bag / 'metadata.yaml').exists()


@pytest.mark.parametrize('parameters, message', [
    ({'exclude': '('}, "exclude '(' is not a valid regular expression"),
    ({'compression': 'lz5'}, "compression 'lz5' is not one of"),
    ({'chunk_size': 10}, 'chunk_size'),
    ({'output': 'EXISTING'}, "already exists"),
])
def test_bad_parameters_stop_the_recorder_with_a_clear_message(graph, ros_probe, tmp_path,
                                                               parameters, message):
    if parameters.get('output') == 'EXISTING':
        parameters = {'output': str(tmp_path)}
    recorder = graph.start('wmr_sim', 'record', parameters=parameters)
    ros_probe.wait_for(lambda: not recorder.alive(), 60.0, 'recorder to exit')
    assert recorder.returncode == 2
    assert 'cannot start: ' in recorder.output() and message in recorder.output()
    assert 'Traceback' not in recorder.output()
