"""The record executable, as its own process, recording publishers in other processes.

Zero loss (publisher counts equal bag counts), latched topics published before the recorder
started, topics that appear later, topic selection, clean close on SIGINT and SIGTERM,
recovery after SIGKILL (reader, replay and report say how much), bad parameters, and the
recorded run opened by the independent readers (mcap-ros2-support, rosbags). The publisher
process is test/support/publisher.py: it publishes known counts of several types and prints them.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

from support.bags import check_independent_readers
from support.publisher import TOPICS
from support.ros import published_counts, start_publisher, wait_for_output

pytestmark = pytest.mark.graph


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
