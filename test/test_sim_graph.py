"""The simulated robot as a graph: motor_left, motor_right and robot as three processes.

Truth is the batch simulator (wmr_sim.batch), which shares the motor and kinematics cores with
the nodes. Sim time is lock-stepped, so the results do not depend on how loaded the machine is;
the wall-clock timeouts below are only generous upper bounds.
"""

from __future__ import annotations

import bisect
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from conftest import REPO_ROOT
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_msgs.msg import WheelSpeeds
from wmr_sim.batch import simulate
from wmr_sim.kinematics import integrate_arcs
from wmr_sim.params import CLOCK_PERIOD, THESIS_ROBOT

pytestmark = pytest.mark.graph

PARAMS_FILE = Path(get_package_share_directory('wmr_sim')) / 'config' / 'thesis_robot.yaml'
TICK_NS = round(CLOCK_PERIOD * 1e9)
STARTUP_TIMEOUT = 120.0  # [s] wall; discovery on a loaded 2-core machine can take a while


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def nanoseconds(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def at(t: float) -> Time:
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def heading(odom: Odometry) -> float:
    q = odom.pose.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


class Recorder:
    """The probe's view of the graph: every /clock, /odom, /wheel_speeds, /joint_states."""

    def __init__(self, probe) -> None:
        self.clock: list[Clock] = []
        self.odom: list[Odometry] = []
        self.wheel_speeds: list[WheelSpeeds] = []
        self.joint_states: list[JointState] = []
        qos = QoSProfile(depth=5000)  # a starved probe must not lose samples
        self.probe = probe
        node = probe.node
        self.subscriptions = [  # (subscription, publishers it must be matched with)
            (node.create_subscription(Clock, '/clock', self.clock.append, qos), 1),
            (node.create_subscription(Odometry, '/odom', self.odom.append, qos), 1),
            (node.create_subscription(WheelSpeeds, '/wheel_speeds', self.wheel_speeds.append,
                                      qos), 1),
            (node.create_subscription(JointState, '/joint_states', self.joint_states.append,
                                      qos), 2)]
        self.cmd_pub = node.create_publisher(WheelSpeeds, '/wheel_cmd', QoSProfile(depth=100))

    def latest_odom_time(self) -> float:
        return seconds(self.odom[-1].header.stamp) if self.odom else -1.0

    def wait_until_matched(self) -> None:
        """Every probe endpoint matched with the motors and the (paused) robot."""
        def matched() -> bool:
            return (self.cmd_pub.get_subscription_count() >= 2
                    and all(sub.get_publisher_count() >= count
                            for sub, count in self.subscriptions))
        self.probe.wait_for(matched, STARTUP_TIMEOUT, 'the probe matched with motors and robot')

    def delivered(self) -> None:
        """Every command published so far is in both motors' queues."""
        assert self.cmd_pub.wait_for_all_acked(timeout=Duration(seconds=STARTUP_TIMEOUT))

    def unpause(self) -> None:
        client = self.probe.node.create_client(SetParameters, '/robot/set_parameters')
        request = SetParameters.Request(
            parameters=[Parameter('paused', value=False).to_parameter_msg()])
        response = self.probe.call(client, request, timeout=STARTUP_TIMEOUT)
        assert response.results[0].successful, response.results[0].reason


def start_motors(graph, **parameters) -> None:
    for side in ('left', 'right'):
        graph.start('wmr_sim', 'motor', name=f'motor_{side}', params_file=PARAMS_FILE,
                    parameters={'side': side, 'use_sim_time': True, **parameters})


def start_graph(graph, recorder: Recorder, real_time_factor: float, **motor_parameters) -> None:
    """Motors and a paused robot; returns once the probe is matched with all of them."""
    start_motors(graph, **motor_parameters)
    graph.start('wmr_sim', 'robot', name='robot', params_file=PARAMS_FILE,
                parameters={'real_time_factor': real_time_factor, 'paused': True})
    recorder.wait_until_matched()


def publish(recorder: Recorder, t: float | None, left: float, right: float) -> None:
    msg = WheelSpeeds(left=left, right=right)
    if t is not None:
        msg.header.stamp = at(t)
    recorder.cmd_pub.publish(msg)


def assert_equals_per_tick_batch(odom: Odometry, batch) -> None:
    """The robot integrates one exact arc per tick from the wheel angles: so /odom equals the
    batch run's wheel angles chained per tick through the same kinematics function."""
    per_tick = slice(0, None, TICK_NS // 1_000_000)
    x, y, theta = integrate_arcs((0.0, 0.0, 0.0),
                                 THESIS_ROBOT.wheel_radius * np.diff(batch.angle_left[per_tick]),
                                 THESIS_ROBOT.wheel_radius * np.diff(batch.angle_right[per_tick]),
                                 THESIS_ROBOT.wheel_separation)
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == pytest.approx(
        (x[-1], y[-1]), abs=1e-9)
    assert math.remainder(heading(odom) - theta[-1], 2.0 * math.pi) == pytest.approx(0.0, abs=1e-9)


# Scripted open-loop sequence: (stamp [s], (left, right) [m/s]); ends at rest.
SCHEDULE = [(0.1 + 0.25 * k, (float(a), float(b)))
            for k, (a, b) in enumerate(np.random.default_rng(3).uniform(-6.0, 6.0, (38, 2)))]
SCHEDULE.append((9.6, (0.0, 0.0)))


def scheduled(t: float, pose, wheel_speeds) -> tuple[float, float]:
    command = (0.0, 0.0)
    for stamp, value in SCHEDULE:
        if t >= stamp - 1e-9:
            command = value
    return command


def test_open_loop_graph_equals_the_batch_simulator(graph, ros_probe) -> None:
    recorder = Recorder(ros_probe)
    start_graph(graph, recorder, real_time_factor=4.0)
    for stamp, (left, right) in SCHEDULE:  # all stamped in the future: applied at the stamp
        publish(recorder, stamp, left, right)
    recorder.delivered()
    recorder.unpause()
    ros_probe.wait_for(lambda: recorder.latest_odom_time() >= 10.0 and recorder.clock
                       and seconds(recorder.clock[-1].clock) >= 10.0, STARTUP_TIMEOUT,
                       '/odom and /clock at 10 s of sim time')

    odom = next(o for o in recorder.odom if seconds(o.header.stamp) >= 10.0)
    t_end = seconds(odom.header.stamp)
    batch = simulate(scheduled, t_end)
    assert batch.t[-1] == pytest.approx(t_end)

    # the requirement: within 1 cm and 0.01 rad of the batch simulator
    position_error = math.hypot(odom.pose.pose.position.x - batch.x[-1],
                                odom.pose.pose.position.y - batch.y[-1])
    heading_error = math.remainder(heading(odom) - batch.theta[-1], 2.0 * math.pi)
    assert position_error < 0.01 and abs(heading_error) < 0.01
    # and far better: the robot integrates one exact arc per 10 ms tick from the wheel angles,
    # so it equals the batch run's wheel angles chained per tick through the same function
    assert_equals_per_tick_batch(odom, batch)
    # what per-tick arcs cost against 1 ms arcs for this harsh schedule (39 full-range steps):
    # 1.16 mm, deterministic (docs/architecture.md, "Timing")
    assert position_error < 2e-3

    # every wheel state equals the batch simulator's at the same sim time
    checked = 0
    for state in recorder.joint_states:
        index = round(seconds(state.header.stamp) / 1e-3)
        if index < len(batch.t):
            expected = batch.angle_left if state.name == ['left_wheel_joint'] else batch.angle_right
            assert state.position[0] == pytest.approx(expected[index], abs=1e-9)
            checked += 1
    assert checked > 100

    # /clock: monotonic, in whole ticks, from 0
    stamps = [nanoseconds(c.clock) for c in recorder.clock]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    assert all(s % TICK_NS == 0 for s in stamps)
    assert stamps[-1] >= 10 * 1_000_000_000

    # /odom frames (REP-105), twist in base_link from the measured wheel speeds (eq. 3.3, 3.5)
    speeds = {nanoseconds(w.header.stamp): w for w in recorder.wheel_speeds}
    for message in recorder.odom:
        assert message.header.frame_id == 'odom' and message.child_frame_id == 'base_link'
        wheels = speeds.get(nanoseconds(message.header.stamp))
        if wheels is None:
            continue
        assert message.twist.twist.linear.x == pytest.approx(0.5 * (wheels.left + wheels.right))
        assert message.twist.twist.angular.z == pytest.approx(
            (wheels.right - wheels.left) / THESIS_ROBOT.wheel_separation)
        assert message.twist.twist.linear.y == 0.0
    assert set(speeds) & {nanoseconds(o.header.stamp) for o in recorder.odom}
    names = {tuple(s.name) for s in recorder.joint_states}
    assert names == {('left_wheel_joint',), ('right_wheel_joint',)}


def test_timeout_stops_the_robot_and_bad_commands_are_rejected(graph, ros_probe) -> None:
    recorder = Recorder(ros_probe)
    start_graph(graph, recorder, real_time_factor=4.0)
    publish(recorder, 0.2, 1.0, 1.0)  # then silence: cmd_timeout (0.5 s) ends it at 0.7 s
    publish(recorder, 0.4, float('nan'), 2.0)  # rejected: would otherwise take over at 0.4 s
    publish(recorder, 0.4, 2.0, math.inf)
    recorder.delivered()
    recorder.unpause()
    ros_probe.wait_for(lambda: recorder.latest_odom_time() >= 1.5, STARTUP_TIMEOUT,
                       '/odom at 1.5 s of sim time')

    moving = [w for w in recorder.wheel_speeds if 0.3 <= seconds(w.header.stamp) <= 0.7]
    stopped = [w for w in recorder.wheel_speeds if seconds(w.header.stamp) >= 0.75]
    assert moving and stopped
    for w in moving:
        assert (w.left, w.right) == pytest.approx((1.0, 1.0), abs=1e-6)
    for w in stopped:
        assert abs(w.left) < 1e-6 and abs(w.right) < 1e-6

    # the batch simulator with the timeout written out: the physics steps starting in
    # [0.2, 0.7] s at 1 m/s (a command is too old once older than cmd_timeout), then zero
    def expected(t, pose, wheel_speeds):
        return (1.0, 1.0) if 0.2 - 1e-9 <= t <= 0.7 + 1e-9 else (0.0, 0.0)

    odom = next(o for o in recorder.odom if seconds(o.header.stamp) >= 1.5)
    batch = simulate(expected, seconds(odom.header.stamp), control_period=1e-3)
    assert odom.pose.pose.position.x == pytest.approx(batch.x[-1], abs=1e-9)
    assert odom.pose.pose.position.y == pytest.approx(0.0, abs=1e-12)
    assert all(process.alive() for process in graph.processes)
    for process in graph.processes[:2]:
        assert 'rejected /wheel_cmd with a non-finite wheel speed' in process.output()


def test_controller_commands_apply_one_tick_later(graph, ros_probe) -> None:
    """A controller answering each /clock tick with a command stamped with that tick."""
    recorder = Recorder(ros_probe)
    sent: dict[int, tuple[float, float]] = {}  # stamp [ns] -> command

    def law(t: float) -> tuple[float, float]:
        return 1.0 + 0.8 * math.sin(1.3 * t), 1.0 + 0.8 * math.cos(0.7 * t)

    discovered = []

    def clock_callback(msg: Clock) -> None:
        stamp = nanoseconds(msg.clock)
        if discovered and stamp not in sent:
            sent[stamp] = law(stamp * 1e-9)
            publish(recorder, stamp * 1e-9, *sent[stamp])

    ros_probe.node.create_subscription(Clock, '/clock', clock_callback, QoSProfile(depth=100))
    # command_wait: however long this test process is starved, the motors wait for it
    start_graph(graph, recorder, real_time_factor=2.0, command_wait=60.0)
    # answer only once both motors integrated the paused t = 0 (a command stamped 0 reaching a
    # motor before its first /clock would read as "now"); and that first answer must be
    # delivered before unpausing: the motors cannot know to wait for it (from then on they do)
    ros_probe.wait_for(lambda: {tuple(s.name) for s in recorder.joint_states} == {
        ('left_wheel_joint',), ('right_wheel_joint',)}, STARTUP_TIMEOUT, 'both motors at t = 0')
    discovered.append(True)
    ros_probe.wait_for(lambda: 0 in sent, STARTUP_TIMEOUT, 'the answer to /clock 0')
    recorder.delivered()
    recorder.unpause()
    ros_probe.wait_for(lambda: recorder.latest_odom_time() >= 6.0, STARTUP_TIMEOUT,
                       '/odom at 6 s of sim time')
    odom = next(o for o in recorder.odom if seconds(o.header.stamp) >= 6.0)
    stamps = sorted(sent)

    def replay(t: float, pose, wheel_speeds) -> tuple[float, float]:
        """The latest command the probe sent at or before t (the motors hold it)."""
        index = bisect.bisect_right(stamps, round(t * 1e9)) - 1
        return sent[stamps[index]] if index >= 0 else (0.0, 0.0)

    batch = simulate(replay, seconds(odom.header.stamp), command_latency=CLOCK_PERIOD)
    error = math.hypot(odom.pose.pose.position.x - batch.x[-1],
                       odom.pose.pose.position.y - batch.y[-1])
    assert error < 0.01
    assert abs(math.remainder(heading(odom) - batch.theta[-1], 2.0 * math.pi)) < 0.01
    # lock-step (the motors wait for each answer): exact, however late the probe answered
    assert_equals_per_tick_batch(odom, batch)


def test_readme_commands_start_the_simulated_robot(graph, ros_probe) -> None:
    text = (REPO_ROOT / 'README.md').read_text()
    start = text.index('## Simulation (wmr_sim)')
    block = re.search(r'```bash\n(.*?)```', text[start:], flags=re.DOTALL).group(1)
    commands = [line for line in block.splitlines() if line.startswith('install/')]
    assert len(commands) == 3
    recorder = Recorder(ros_probe)
    for index, line in enumerate(commands):
        graph.start_command(shlex.split(line), label=f'readme-{index}', cwd=REPO_ROOT)
    # (started as written, unpaused: the probe may discover one motor later than the robot)
    ros_probe.wait_for(lambda: recorder.latest_odom_time() >= 1.0 and {
        tuple(s.name) for s in recorder.joint_states} == {('left_wheel_joint',),
                                                          ('right_wheel_joint',)},
        STARTUP_TIMEOUT, '/odom at 1 s of sim time and both wheels from the README commands')
    assert recorder.odom[-1].header.frame_id == 'odom'


def test_a_silent_controller_costs_one_wait_then_the_timeout_stops_the_robot(graph,
                                                                             ros_probe) -> None:
    """The fault case: a controller answering every tick dies (here: falls silent at 1 s)."""
    recorder = Recorder(ros_probe)
    answered: list[int] = []

    def clock_callback(msg: Clock) -> None:
        stamp = nanoseconds(msg.clock)
        if recorder.joint_states and stamp < 1_000_000_000 and stamp not in answered:
            answered.append(stamp)
            publish(recorder, stamp * 1e-9, 1.0, 1.0)

    ros_probe.node.create_subscription(Clock, '/clock', clock_callback, QoSProfile(depth=100))
    start_graph(graph, recorder, real_time_factor=4.0, command_wait=0.5)
    recorder.unpause()
    ros_probe.wait_for(lambda: recorder.latest_odom_time() >= 2.5, STARTUP_TIMEOUT,
                       'sim time going on after the controller fell silent')
    first, last = min(answered) * 1e-9, max(answered) * 1e-9  # last: in force from then on
    moving = [w for w in recorder.wheel_speeds if first + 0.1 <= seconds(w.header.stamp) <= last]
    stopped = [w for w in recorder.wheel_speeds if seconds(w.header.stamp) >= last + 0.55]
    assert moving and stopped
    assert all(w.left == pytest.approx(1.0, abs=1e-6) for w in moving)
    assert all(abs(w.left) < 1e-6 and abs(w.right) < 1e-6 for w in stopped)
    for process in graph.processes[:2]:
        assert 'integrating without it, no longer waiting' in process.output()
