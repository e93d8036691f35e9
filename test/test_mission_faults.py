"""Fault behaviour of the mission graph, each on the real multi-process graph.

- controller killed mid-run: the motors' command timeout brings the robot to rest;
- planner killed and restarted: the controller keeps its waypoints, new plans are served;
- recorder interrupted mid-run: the bag is complete up to that point.

The mission runner itself stops every node on Ctrl-C, when a node crashes and when it is
killed. Bad requests through the mission (goal in an obstacle, outside the map, unreachable,
NaN, unknown law) are in test_mission.py. Assertions are on sim time and poses, never on wall
time; wall-clock timeouts are generous upper bounds for a loaded 2-core machine.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from conftest import REPO_ROOT
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from wmr_msgs.msg import ControllerState
from wmr_msgs.srv import PlanPath

pytestmark = pytest.mark.graph

MISSION = REPO_ROOT / 'scripts' / 'mission.py'
TIMEOUT = 180.0  # [s] wall
CMD_TIMEOUT = 0.5  # [s] sim, the motors' default cmd_timeout
START, GOAL = (1.0, 1.0), (20.0, 20.0)


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class MissionProbe:
    """Watches /odom, /controller/state and /clock; calls /plan_path."""

    def __init__(self, probe) -> None:
        self.probe = probe
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.lock = threading.Lock()
        self.odom: list[Odometry] = []
        self.states: list[ControllerState] = []
        self.sim_time = 0.0
        node = probe.node
        node.create_subscription(Odometry, '/odom', self._odom, deep)
        node.create_subscription(ControllerState, '/controller/state', self._state, deep)
        node.create_subscription(Clock, '/clock', self._clock, 10)
        self.plan_client = node.create_client(PlanPath, '/plan_path')

    def _odom(self, message: Odometry) -> None:
        with self.lock:
            self.odom.append(message)

    def _state(self, message: ControllerState) -> None:
        with self.lock:
            self.states.append(message)

    def _clock(self, message: Clock) -> None:
        self.sim_time = _seconds(message.clock)

    def speed(self) -> float:
        with self.lock:
            return abs(self.odom[-1].twist.twist.linear.x) if self.odom else 0.0

    def goal_reached(self) -> bool:
        with self.lock:
            return bool(self.states) and self.states[-1].goal_reached

    def plan(self, send_waypoints: bool = True, attempt_timeout: float | None = None
             ) -> PlanPath.Response:
        """Call /plan_path; with ``attempt_timeout``, re-send unanswered requests.

        A request sent while DDS still matches a killed server (until its lease expires) can
        be lost, as service requests are not durable: a client retries, as Nav2's do.
        """
        request = PlanPath.Request(use_start=True, planner_id='aco', seed=1,
                                   send_waypoints=send_waypoints)
        request.start.header.frame_id = request.goal.header.frame_id = 'map'
        request.start.pose.position.x, request.start.pose.position.y = START
        request.goal.pose.position.x, request.goal.pose.position.y = GOAL
        request.start.pose.orientation.w = request.goal.pose.orientation.w = 1.0
        if attempt_timeout is None:
            return self.probe.call(self.plan_client, request, timeout=TIMEOUT)
        deadline = time.monotonic() + TIMEOUT
        while True:
            future = self.plan_client.call_async(request)
            try:
                self.probe.wait_for(future.done, attempt_timeout, 'a PlanPath response')
                return future.result()
            except AssertionError:
                self.plan_client.remove_pending_request(future)
                if time.monotonic() > deadline:
                    raise

    def wait_sim(self, seconds: float) -> None:
        """Wait until `seconds` of sim time have passed."""
        until = self.sim_time + seconds
        self.probe.wait_for(lambda: self.sim_time >= until, TIMEOUT, f'{seconds} s of sim time')


def start_graph(graph, *, recorder_output: Path | None = None) -> dict:
    """motor_left, motor_right, robot, controller, planner (and record) as processes."""
    sim = {'use_sim_time': True}
    processes = {}
    if recorder_output is not None:
        processes['record'] = graph.start('wmr_sim', 'record', name='record',
                                          parameters={'output': str(recorder_output)})
    processes['motor_left'] = graph.start('wmr_sim', 'motor', name='motor_left',
                                          parameters=dict(sim, side='left'))
    processes['motor_right'] = graph.start('wmr_sim', 'motor', name='motor_right',
                                           parameters=dict(sim, side='right'))
    processes['robot'] = graph.start('wmr_sim', 'robot', name='robot', parameters={
        'x': START[0], 'y': START[1], 'theta': math.pi / 4, 'real_time_factor': 3.0})
    processes['controller'] = graph.start('wmr_control', 'controller', name='controller',
                                          parameters=sim)
    processes['planner'] = graph.start('wmr_planner', 'planner', name='planner',
                                       parameters=dict(sim, obstacles=5, scenario_seed=1))
    return processes


def drive_until_moving(mission: MissionProbe) -> None:
    response = mission.plan()
    assert response.error_code == PlanPath.Response.NONE, response.error_msg
    mission.probe.wait_for(lambda: mission.speed() > 1.0, TIMEOUT, 'the robot to drive')


def test_controller_killed_mid_run_robot_comes_to_rest(graph, ros_probe) -> None:
    processes = start_graph(graph)
    mission = MissionProbe(ros_probe)
    ros_probe.wait_for_nodes(list(processes), timeout=TIMEOUT)
    drive_until_moving(mission)

    assert processes['controller'].kill() == -signal.SIGKILL
    killed_at = mission.sim_time
    mission.wait_sim(CMD_TIMEOUT + 1.5)
    with mission.lock:
        after = [o for o in mission.odom if _seconds(o.header.stamp) >= killed_at]
    assert after, 'odometry stopped with the controller'
    rest = [o for o in after if _seconds(o.header.stamp) >= killed_at + CMD_TIMEOUT + 0.5]
    assert len(rest) >= 10, 'the robot node stopped publishing after the controller died'
    for odom in rest:  # at rest: no speed, no turn, the pose no longer changes
        assert abs(odom.twist.twist.linear.x) < 1e-6 and abs(odom.twist.twist.angular.z) < 1e-6
    first, last = rest[0].pose.pose.position, rest[-1].pose.pose.position
    assert math.dist((first.x, first.y), (last.x, last.y)) < 1e-9
    # it was moving when the controller died, and it stopped short of the goal
    assert math.dist((last.x, last.y), GOAL) > 1.0
    for name in ('motor_left', 'motor_right', 'robot', 'planner'):
        assert processes[name].alive(), f'{name} died with the controller'


def test_planner_killed_and_restarted(graph, ros_probe) -> None:
    processes = start_graph(graph)
    mission = MissionProbe(ros_probe)
    ros_probe.wait_for_nodes(list(processes), timeout=TIMEOUT)
    drive_until_moving(mission)

    assert processes['planner'].kill() == -signal.SIGKILL
    # the controller keeps its waypoints: the robot drives on to the goal
    ros_probe.wait_for(mission.goal_reached, TIMEOUT, 'the goal with the planner dead')
    with mission.lock:
        final = mission.odom[-1].pose.pose.position
        waypoint_count = mission.states[-1].waypoint_count
    assert math.dist((final.x, final.y), GOAL) <= 0.15
    assert waypoint_count >= 2

    graph.start('wmr_planner', 'planner', name='planner',
                parameters={'use_sim_time': True, 'obstacles': 5, 'scenario_seed': 1})
    response = mission.plan(send_waypoints=False, attempt_timeout=10.0)
    assert response.error_code == PlanPath.Response.NONE, response.error_msg
    end = response.path.poses[-1].pose.position
    assert (end.x, end.y) == GOAL and response.length >= math.dist(START, GOAL)


def _read_bag(bag: Path) -> tuple[dict, dict[str, int], list[tuple[str, int]]]:
    """metadata.yaml, per-topic counts and (topic, log_time) of every message, decoded."""
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())
    counts: dict[str, int] = {}
    messages = []
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, _decoded in reader.iter_decoded_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                messages.append((channel.topic, message.log_time))
    return metadata, counts, messages


def test_recorder_interrupted_mid_run_leaves_a_complete_bag(graph, ros_probe, tmp_path) -> None:
    bag = tmp_path / 'bag'
    processes = start_graph(graph, recorder_output=bag)
    mission = MissionProbe(ros_probe)
    ros_probe.wait_for_nodes(list(processes), timeout=TIMEOUT)
    drive_until_moving(mission)
    # the recorder finds topics as they appear: wait until it has subscribed to the planner's
    # latched ones (the controller and the recorder on /waypoints; only the recorder on /map)
    node = ros_probe.node
    # (and to /wheel_cmd beside the two motors: a CI run at load 4 stopped it before that)
    ros_probe.wait_for(lambda: node.count_subscribers('/waypoints') >= 2
                       and node.count_subscribers('/map') >= 1
                       and node.count_subscribers('/wheel_cmd') >= 3, TIMEOUT,
                       'the recorder subscribed to /map, /waypoints and /wheel_cmd')
    mission.wait_sim(1.0)

    assert processes['record'].stop(timeout=20.0) == 0  # SIGINT
    stopped_at = mission.sim_time
    metadata, counts, messages = _read_bag(bag)
    info = metadata['rosbag2_bagfile_information']
    recorded = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    # a discovered topic that carried no message is listed with count 0, as rosbag2 does
    assert {k: v for k, v in recorded.items() if v} == counts, \
        'metadata.yaml disagrees with the messages in the file'
    assert info['message_count'] == sum(counts.values()) == len(messages)
    for topic in ('/odom', '/clock', '/wheel_cmd', '/controller/state', '/waypoints', '/map'):
        assert counts.get(topic, 0) >= 1, f'{topic} missing from the bag'
    # the bag holds the run up to the interruption: odometry while the robot was driving
    assert counts['/odom'] >= 50
    # and the graph carries on without the recorder
    ros_probe.wait_for(mission.goal_reached, TIMEOUT, 'the goal after the recorder stopped')
    assert mission.sim_time > stopped_at


# --- the mission runner leaves no process behind --------------------------------------------

def _start_mission(ros_domain: int, out: Path) -> tuple[subprocess.Popen, dict[str, int]]:
    """Start scripts/mission.py driving slowly; return it and its nodes' pids once driving."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    mission = subprocess.Popen(
        [sys.executable, str(MISSION), '--out', str(out), '--real-time-factor', '1',
         '--no-plots'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pids: dict[str, int] = {}
    lines = []
    deadline = time.monotonic() + TIMEOUT
    for line in mission.stdout:
        lines.append(line)
        if 'graph up:' in line:
            pids = {name: int(pid) for name, pid in re.findall(r'(\w+) pid (\d+)', line)}
        if 'driving:' in line or time.monotonic() > deadline:
            break
    assert len(pids) == 7, ''.join(lines)
    return mission, pids


def _running(pid: int) -> bool:
    """True while the process exists and is not a zombie."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ('Z', 'X')


def _wait_gone(pids: dict[str, int], timeout: float = 30.0) -> list[str]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = [name for name, pid in pids.items() if _running(pid)]
        if not left:
            return []
        time.sleep(0.1)
    return left


def test_ctrl_c_stops_the_mission_and_every_node(ros_domain: int, tmp_path: Path) -> None:
    mission, pids = _start_mission(ros_domain, tmp_path / 'run')
    mission.send_signal(signal.SIGINT)
    output = mission.communicate(timeout=TIMEOUT)[0]
    assert mission.returncode == 130, output
    assert 'interrupted (SIGINT)' in output and 'Traceback' not in output
    assert _wait_gone(pids) == []
    # the bag was closed cleanly on the way out
    assert (tmp_path / 'run' / 'bag' / 'metadata.yaml').is_file()


def test_a_crashed_node_ends_the_mission_cleanly(ros_domain: int, tmp_path: Path) -> None:
    mission, pids = _start_mission(ros_domain, tmp_path / 'run')
    os.kill(pids['motor_left'], signal.SIGKILL)
    output = mission.communicate(timeout=TIMEOUT)[0]
    assert mission.returncode == 6, output
    assert 'node motor_left exited with code -9' in output
    assert _wait_gone(pids) == []


def test_killing_the_mission_runner_leaves_no_orphans(ros_domain: int, tmp_path: Path) -> None:
    mission, pids = _start_mission(ros_domain, tmp_path / 'run')
    mission.kill()  # SIGKILL: no clean-up code runs; the kernel signals the children
    mission.wait(timeout=TIMEOUT)
    assert _wait_gone(pids) == []
