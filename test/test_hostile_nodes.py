"""Hostile inputs against real node processes: issue 16's D7-D12 and the attacks that passed.

Each node runs as its own process (controller, motors, robot, record, replay, the mission
runner); this process plays the careless or malicious user through a probe node. Expected
throughout: bad input is refused with a clear reason and the node keeps running; a node that
cannot start says why in one line and exits 2; a failure is a non-zero exit; nothing is left
running (the graph fixture stops every process).

- D7: finite but huge coordinates (1.7e308) in goals, waypoints, odometry, motor commands,
  the robot's initial pose;
- D8: SIGINT while the controller takes large messages (it exited 1 with "Unable to convert
  call argument '0'", about 1 run in 4 of this test's load on the old main);
- D9: a bag whose chunk CRC fails mid-way: what precedes the bad chunk is played, the loss is
  logged, exit 1;
- D10, D11: mission arguments that cannot become the nodes' parameters, or a bad --out: one
  line, exit 2, nothing started;
- D12: at real-time factor 1000 the mission drives from the first tick (the reach time is the
  one of every other factor).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from conftest import REPO_ROOT
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_common.stamps import NS, to_time
from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.bag import BagError, BagReader, BagWriter, QosProfile
from wmr_sim.params import THESIS_ROBOT

from support.ros import wait_for_output

TIMEOUT = 120.0  # [s] wall: generous, for a loaded machine
HUGE = 1.7e308  # [m] finite, and beyond every limit
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
MISSION = REPO_ROOT / 'scripts' / 'mission.py'
FLOOD = Path(__file__).resolve().parent / 'support' / 'flood.py'


def stamped(message, nanoseconds: int):
    message.header.stamp = to_time(nanoseconds)
    return message


def odometry(x: float, y: float, nanoseconds: int) -> Odometry:
    message = stamped(Odometry(), nanoseconds)
    message.header.frame_id = 'odom'
    message.pose.pose.position.x, message.pose.pose.position.y = x, y
    message.pose.pose.orientation.w = 1.0
    return message


def goal(x: float, y: float) -> PoseStamped:
    message = PoseStamped()
    message.header.frame_id = 'map'
    message.pose.position.x, message.pose.position.y = x, y
    message.pose.orientation.w = 1.0
    return message


def path(points, frame: str = 'map') -> PathMsg:
    message = PathMsg()
    message.header.frame_id = frame
    message.poses = [goal(x, y) for x, y in points]
    return message


def no_traceback(process) -> None:
    assert 'Traceback' not in process.output(), process.output()[-3000:]


class FakeRobot:
    """The probe as the controller's robot: /clock and /odom per 10 ms tick, on request."""

    def __init__(self, probe) -> None:
        self.probe = probe
        node = probe.node
        self.clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        self.odom_pub = node.create_publisher(Odometry, '/odom', RELIABLE)
        self.goal_pub = node.create_publisher(PoseStamped, '/goal_pose', RELIABLE)
        self.path_pub = node.create_publisher(PathMsg, '/waypoints', LATCHED)
        self.states: list[ControllerState] = []
        self.commands: list[WheelSpeeds] = []
        self.subscriptions = [
            node.create_subscription(ControllerState, '/controller/state', self.states.append,
                                     QoSProfile(depth=1000)),
            node.create_subscription(WheelSpeeds, '/wheel_cmd', self.commands.append,
                                     QoSProfile(depth=1000))]
        self.sim_ns = 0

    def wait_until_matched(self) -> None:
        def matched() -> bool:
            return (all(publisher.get_subscription_count() >= 1 for publisher in
                        (self.clock_pub, self.odom_pub, self.goal_pub, self.path_pub))
                    and all(sub.get_publisher_count() >= 1 for sub in self.subscriptions))
        self.probe.wait_for(matched, TIMEOUT, 'the probe matched with the controller')

    def advance(self, ticks: int, pose: tuple[float, float] = (0.0, 0.0)) -> None:
        for _ in range(ticks):
            self.sim_ns += 10_000_000
            self.odom_pub.publish(odometry(*pose, self.sim_ns))
            self.clock_pub.publish(Clock(clock=to_time(self.sim_ns)))
            time.sleep(0.005)  # [s] wall: lets the controller see each tick


# --- D7: finite but huge coordinates -------------------------------------------------------------

@pytest.mark.graph
def test_d7_the_controller_refuses_huge_positions_and_keeps_running(graph, ros_probe) -> None:
    robot = FakeRobot(ros_probe)
    controller = graph.start('wmr_control', 'controller', name='controller',
                             parameters={'use_sim_time': True})
    robot.wait_until_matched()
    robot.advance(20)
    # goals and plans with a coordinate beyond 1e6 m (or not finite), and such odometry
    for x, y in ((HUGE, HUGE), (-HUGE, 2.0), (3.0, -1.0000001e6), (math.nan, 1.0),
                 (1.0, math.inf)):
        robot.goal_pub.publish(goal(x, y))
    robot.path_pub.publish(path([(0.0, 0.0), (HUGE, HUGE)]))
    robot.odom_pub.publish(odometry(HUGE, 0.0, robot.sim_ns + 5_000_000))
    robot.advance(20)
    warnings = ['ignoring goal (1.7e+308, 1.7e+308): 1.7e+308 m is beyond the 1e+06 m limit',
                'ignoring goal (-1.7e+308, 2.0)', 'ignoring goal (3.0, -1000000.1)',
                'ignoring goal (nan, 1.0): nan is not finite', 'ignoring goal (1.0, inf)',
                'ignoring waypoints with unusable points at [1] (1.7e+308 m is beyond',
                'ignoring odometry with an unusable pose: 1.7e+308 m is beyond']
    ros_probe.wait_for(lambda: all(w in controller.output() for w in warnings), TIMEOUT,
                       'a warning for every unusable position')
    assert controller.alive()
    # still the controller it was: a sane goal is driven at once
    count = len(robot.states)
    robot.goal_pub.publish(goal(5.0, 0.0))
    ros_probe.wait_for(lambda: robot.goal_pub.get_subscription_count() >= 1, TIMEOUT, 'goal')
    deadline = time.monotonic() + TIMEOUT
    while not any(s.waypoint_count == 1 for s in robot.states[count:]):
        assert time.monotonic() < deadline, 'the controller never took the sane goal'
        robot.advance(5)
    robot.advance(20)
    assert any(c.left > 0.0 and c.right > 0.0 for c in robot.commands)
    assert all(math.isfinite(c.left) and math.isfinite(c.right) for c in robot.commands)
    assert controller.alive()
    no_traceback(controller)


@pytest.mark.graph
def test_d7_a_motor_saturates_huge_commands_and_refuses_non_finite_ones(graph,
                                                                        ros_probe) -> None:
    node = ros_probe.node
    clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    cmd_pub = node.create_publisher(WheelSpeeds, '/wheel_cmd', RELIABLE)
    states: list[JointState] = []
    sub = node.create_subscription(JointState, '/joint_states', states.append,
                                   QoSProfile(depth=1000))
    motor = graph.start('wmr_sim', 'motor', name='motor_left',
                        parameters={'use_sim_time': True, 'command_wait': 0.0})
    ros_probe.wait_for(lambda: cmd_pub.get_subscription_count() >= 1
                       and clock_pub.get_subscription_count() >= 1
                       and sub.get_publisher_count() >= 1, TIMEOUT, 'the motor matched')
    limit = THESIS_ROBOT.max_wheel_speed / THESIS_ROBOT.wheel_radius  # [rad/s]
    commands = [(HUGE, 0.0), (-HUGE, HUGE), (math.nan, 1.0), (1.0, math.inf), (HUGE, -HUGE)]
    for k in range(60):
        if k % 10 == 0 and k // 10 < len(commands):
            left, right = commands[k // 10]
            cmd_pub.publish(stamped(WheelSpeeds(left=left, right=right), (k + 1) * 10_000_000))
        clock_pub.publish(Clock(clock=to_time(k * 10_000_000)))
        time.sleep(0.01)
    ros_probe.wait_for(lambda: len(states) >= 50, TIMEOUT, 'the motor integrating ticks')
    speeds = [s.velocity[0] for s in states]
    assert all(math.isfinite(v) and abs(v) <= limit * (1 + 1e-9) for v in speeds)
    assert max(speeds) == pytest.approx(limit, rel=1e-3)  # +1.7e308 m/s: the limit
    assert min(speeds) < -0.9 * limit  # -1.7e308 m/s: minus the limit
    assert 'rejected /wheel_cmd with a non-finite wheel speed' in motor.output()
    assert motor.alive()
    no_traceback(motor)


@pytest.mark.graph
@pytest.mark.parametrize('name,value', [('x', HUGE), ('y', -HUGE), ('theta', 1e300),
                                        ('x', 1.0000001e6)])
def test_d7_the_robot_refuses_a_huge_initial_pose(graph, ros_probe, name, value) -> None:
    robot = graph.start('wmr_sim', 'robot', name='robot', parameters={name: value})
    ros_probe.wait_for(lambda: not robot.alive(), TIMEOUT, 'the robot exiting')
    assert robot.returncode == 2
    lines = [line for line in robot.output().splitlines() if 'cannot start' in line]
    assert len(lines) == 1 and f'cannot start: {name} must be in [' in lines[0], robot.output()
    no_traceback(robot)


@pytest.mark.graph
def test_d7_the_robot_takes_huge_wheel_angles_as_a_restart(graph, ros_probe) -> None:
    node = ros_probe.node
    joints = node.create_publisher(JointState, '/joint_states', QoSProfile(depth=10))
    odom: list[Odometry] = []
    sub = node.create_subscription(Odometry, '/odom', odom.append, QoSProfile(depth=1000))
    clocks: list[Clock] = []
    node.create_subscription(Clock, '/clock', clocks.append, QoSProfile(depth=1000))
    robot = graph.start('wmr_sim', 'robot', name='robot',
                        parameters={'real_time_factor': 0.0, 'publish_rate': 100.0})
    ros_probe.wait_for(lambda: joints.get_subscription_count() >= 1
                       and sub.get_publisher_count() >= 1 and clocks, TIMEOUT, 'the robot')
    for k in range(1, 6):  # both wheels report each tick; the right one at an absurd angle
        for name, angle in (('left_wheel_joint', 0.01 * k), ('right_wheel_joint', HUGE)):
            joints.publish(stamped(JointState(name=[name], position=[angle], velocity=[1.0]),
                                   k * 10_000_000))
        ros_probe.wait_for(lambda k=k: any(o.header.stamp.nanosec == k * 10_000_000
                                           for o in odom), TIMEOUT, f'/odom at tick {k}')
    assert all(math.isfinite(o.pose.pose.position.x) and math.isfinite(o.pose.pose.position.y)
               for o in odom)
    assert 'right wheel angle jumped' in robot.output() and robot.alive()
    no_traceback(robot)


# --- D8: shutdown while taking ------------------------------------------------------------------

@pytest.mark.graph
def test_d8_sigint_while_the_controller_takes_large_messages_exits_0(graph, ros_probe) -> None:
    """Five SIGINTs at varying moments while a 5000-pose /waypoints in a foreign frame (cheap
    to refuse, costly to convert) arrives every 10 ms (support/flood.py); every exit must be 0.
    On the old main some runs ended with exit 1 and "Unable to convert call argument '0'" (1 to
    3 in 12 runs, by load): Python's KeyboardInterrupt raised inside rclpy's take. The burst
    test below hits the same mechanism every time."""
    flood = graph.start_command([sys.executable, str(FLOOD), '5000'], label='flood')
    wait_for_output(ros_probe, flood, 'FLOODING', timeout=TIMEOUT)
    codes = []
    for run in range(5):
        controller = graph.start('wmr_control', 'controller', name='controller',
                                 label=f'controller-{run}', parameters={'use_sim_time': True})
        wait_for_output(ros_probe, controller, "ignoring waypoints in frame 'elsewhere'",
                        timeout=TIMEOUT)
        time.sleep(0.5 + 0.037 * (run % 11))
        controller.send_signal(signal.SIGINT)
        ros_probe.wait_for(lambda c=controller: not c.alive(), TIMEOUT, 'the exit')
        codes.append(controller.returncode)
        no_traceback(controller)
    assert codes == [0] * 5


@pytest.mark.graph
def test_d8_ctrl_c_pressed_again_and_again_exits_0(graph, ros_probe, tmp_path) -> None:
    """Twenty SIGINTs 2 ms apart to every node while it runs: the first stops it, the others
    change nothing (on the old main each ended in a KeyboardInterrupt traceback, killed by
    SIGINT, because the later signals hit Python's own handler during the shutdown)."""
    bag = tmp_path / 'source'
    _write_counted_bag(bag, messages=400)
    started = [
        graph.start('wmr_sim', 'motor', name='motor_left', parameters={'use_sim_time': True}),
        graph.start('wmr_sim', 'robot', name='robot'),
        graph.start('wmr_control', 'controller', name='controller',
                    parameters={'use_sim_time': True}),
        graph.start('wmr_sim', 'record', name='record',
                    parameters={'output': str(tmp_path / 'bag')}),
        graph.start('wmr_sim', 'replay', name='replay', parameters={'bag': str(bag),
                                                                    'loop': True})]
    ros_probe.wait_for_nodes([p.label for p in started], timeout=TIMEOUT)
    wait_for_output(ros_probe, started[2], 'controller ready', timeout=TIMEOUT)
    time.sleep(1.0)
    for _ in range(20):
        for process in started:
            process.send_signal(signal.SIGINT)
        time.sleep(0.002)
    for process in started:
        ros_probe.wait_for(lambda p=process: not p.alive(), TIMEOUT, f'{process.label}')
        assert process.returncode == 0, (process.label, process.output()[-2000:])
        no_traceback(process)
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()  # the recorder closed its bag


@pytest.mark.graph
@pytest.mark.parametrize('number', [signal.SIGINT, signal.SIGTERM])
def test_signals_at_start_up_and_while_running_exit_0(graph, ros_probe, tmp_path,
                                                      number) -> None:
    """Ctrl-C (or SIGTERM) as soon as each node is in the graph (it may still be building:
    the controller loads its kernels, the recorder discovers), and again after 4 s of work:
    exit 0, no traceback, the recorder's bag closed."""
    bag = tmp_path / 'source'
    _write_counted_bag(bag, messages=400)
    specs = [('wmr_sim', 'motor', 'motor_left', {'use_sim_time': True}),
             ('wmr_sim', 'robot', 'robot', {}),
             ('wmr_control', 'controller', 'controller', {'use_sim_time': True}),
             ('wmr_control', 'navigator', 'navigator', {'use_sim_time': True}),
             ('wmr_sim', 'record', 'record', {'output': 'OUT'}),
             ('wmr_sim', 'replay', 'replay', {'bag': str(bag), 'loop': True}),
             ('wmr_sim', 'world', 'world', {'use_sim_time': True})]
    for round_, running in enumerate((0.0, 4.0)):  # [s] of work before the signal
        started = []
        for package, executable, name, parameters in specs:
            parameters = {key: str(tmp_path / f'bag-{round_}') if value == 'OUT' else value
                          for key, value in parameters.items()}
            started.append(graph.start(package, executable, name=name,
                                       label=f'{name}-{round_}', parameters=parameters))
        ros_probe.wait_for_nodes([name for _p, _e, name, _q in specs], timeout=TIMEOUT)
        time.sleep(running)
        for process in started:
            process.send_signal(number)
        for process in started:
            ros_probe.wait_for(lambda p=process: not p.alive(), TIMEOUT, f'{process.label}')
            assert process.returncode == 0, (process.label, process.output()[-2000:])
            no_traceback(process)
        assert (tmp_path / f'bag-{round_}' / 'metadata.yaml').is_file()  # closed cleanly


# --- parameter abuse ----------------------------------------------------------------------------

@pytest.mark.graph
@pytest.mark.parametrize('package,executable,parameters,changes', [
    ('wmr_sim', 'motor', {'side': 'left'}, [
        ('cmd_timeout', math.nan, 'cmd_timeout'), ('cmd_timeout', 1e6 * (1 + 1e-7), 'exactly'),
        ('cmd_timeout', 'soon', 'Wrong parameter type'), ('wheel_radius', 0.2, 'read-only'),
        ('max_voltage', -1.0, 'max_voltage')]),
    ('wmr_sim', 'robot', {}, [
        ('real_time_factor', -1.0, 'real_time_factor'), ('publish_rate', 1e6 * (1 + 1e-7),
                                                         'exactly'),
        ('paused', 1, 'Wrong parameter type'), ('x', 1.0, 'read-only')]),
    ('wmr_control', 'controller', {'use_sim_time': True}, [
        ('law', 'f9m', "law 'f9m' is not one of"), ('control_rate', 1000.0000001, 'exactly'),
        ('corner_stop_heading', 0.05, 'must exceed'), ('pid.kp', math.inf, 'pid.kp')]),
    ('wmr_sim', 'record', {'output': 'BAG'}, [
        ('exclude', '(', 'not a valid regular expression'), ('topics', ['', '/a'], 'topics'),
        ('chunk_size', 2048, 'read-only')]),
], ids=['motor', 'robot', 'controller', 'record'])
def test_parameter_abuse_is_refused_and_the_node_keeps_running(graph, ros_probe, tmp_path,
                                                               package, executable,
                                                               parameters, changes) -> None:
    parameters = {name: str(tmp_path / 'bag') if value == 'BAG' else value
                  for name, value in parameters.items()}
    process = graph.start(package, executable, name=executable, parameters=parameters)
    client = ros_probe.node.create_client(SetParameters, f'/{executable}/set_parameters')
    for name, value, reason in changes:
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        (result,) = ros_probe.call(client, request, timeout=TIMEOUT, resend_after=10.0).results
        expected = f'{name} must be in' if reason == 'exactly' else reason  # rclpy let it by
        assert not result.successful and expected in result.reason, (name, value, result)
    assert process.alive()
    no_traceback(process)


# --- D9: a bag corrupt mid-way ------------------------------------------------------------------

def _write_counted_bag(directory: Path, messages: int = 60) -> list[bytes]:
    """/odom at 100 Hz in 2 kB chunks (many chunks); returns the payloads in order."""
    writer = BagWriter(directory, chunk_size=2048)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry', offered_qos_profiles=[QosProfile()])
    payloads = []
    for k in range(messages):
        payloads.append(serialize_message(odometry(0.01 * k, 0.0, k * 10_000_000)))
        writer.write('/odom', payloads[-1], 5 * NS + k * 10_000_000)
    writer.close()
    return payloads


@pytest.mark.graph
def test_d9_replay_plays_up_to_a_corrupt_chunk_then_exits_1(graph, ros_probe, tmp_path) -> None:
    bag = tmp_path / 'bag'
    payloads = _write_counted_bag(bag)
    storage = next(bag.glob('*.mcap'))
    with open(storage, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    bad = chunks[3]
    data = bytearray(storage.read_bytes())
    data[bad.chunk_start_offset + 80] ^= 0xFF  # inside the chunk's records: its CRC fails
    storage.write_bytes(bytes(data))
    intact = 0
    with pytest.raises(BagError, match='crc validation failed'):  # our reader stops there too
        for message in BagReader(bag).messages():
            assert message.data == payloads[intact]
            intact += 1
    assert 0 < intact < len(payloads)

    received: list[bytes] = []
    ros_probe.node.create_subscription(Odometry, '/odom', lambda data: received.append(data),
                                       QoSProfile(depth=1000), raw=True)
    replay = graph.start('wmr_sim', 'replay', parameters={
        'bag': str(bag), 'wait_for_subscribers': True, 'wait_timeout': 60.0})
    ros_probe.wait_for(lambda: not replay.alive(), TIMEOUT, 'replay to exit')
    assert replay.returncode == 1, replay.output()
    assert (f'played {intact} messages of {len(payloads)}, {len(payloads) - intact} not played'
            in replay.output())
    assert 'crc validation failed' in replay.output()
    ros_probe.wait_for(lambda: len(received) >= intact, 30.0, 'the intact messages')
    assert received == payloads[:intact]  # byte for byte, in order
    no_traceback(replay)


@pytest.mark.graph
@pytest.mark.parametrize('executable,parameters,message', [
    ('replay', {'bag': '/dev/zero'}, 'no such bag directory or .mcap file'),
    ('replay', {'bag': 'EMPTY_DIR'}, 'not a bag directory'),
    ('replay', {'bag': 'BAG', 'rate': 100.00001}, 'rate must be in [0.01, 100]'),
    ('record', {'output': '/proc/no/such/bag'}, 'cannot start: '),
    ('record', {'discovery_period': 10.000001}, 'discovery_period must be in [0.01, 10] s'),
    ('controller', {'odom_timeout': 60.000001}, 'odom_timeout must be in [0.01, 60] s (sim)'),
    ('navigator', {'planner_timeout': 0.09}, 'planner_timeout must be in [0.1, 3600] s (wall)'),
    ('world', {'lidar.range_max': 1000.001}, 'lidar.range_max must be in [0.001, 1000] m'),
    ('world', {'map_yaml': '/dev/zero'}, "map_yaml '/dev/zero'"),
    ('world', {'scenario': 'EMPTY_DIR'}, 'is a directory'),
], ids=['dev-zero', 'empty-dir', 'rate', 'output', 'discovery', 'odom-timeout',
        'planner-timeout', 'world-range', 'world-map', 'world-scenario'])
def test_bad_start_up_inputs_are_one_line_and_exit_2(graph, ros_probe, tmp_path, executable,
                                                     parameters, message) -> None:
    (tmp_path / 'empty').mkdir()
    _write_counted_bag(tmp_path / 'bag', messages=5)
    parameters = {name: {'EMPTY_DIR': str(tmp_path / 'empty'), 'BAG': str(tmp_path / 'bag')}
                  .get(value, value) if isinstance(value, str) else value
                  for name, value in parameters.items()}
    package = 'wmr_control' if executable in ('controller', 'navigator') else 'wmr_sim'
    process = graph.start(package, executable, parameters=parameters)
    ros_probe.wait_for(lambda: not process.alive(), TIMEOUT, f'{executable} to exit')
    assert process.returncode == 2, process.output()
    lines = [line for line in process.output().splitlines() if 'cannot start' in line]
    assert len(lines) == 1 and message in lines[0], process.output()
    no_traceback(process)


# --- D10, D11, D12: the mission -----------------------------------------------------------------

def _mission(domain: int, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    return subprocess.run([sys.executable, str(MISSION), *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize('arguments,message', [
    (['--seed', '3000000000'], "--seed: the planner's scenario_seed must be in [0, 2147483647]"),
    (['--seed', '-1'], "--seed: the planner's scenario_seed must be in"),
    (['--obstacles', '31'], "--obstacles: the planner's obstacles must be in [0, 30], got 31"),
    (['--start', '2e6', '2e6'], "--start X: the robot's x must be in [-1e6, 1e6] m"),
    (['--start', '1', '1.7e308'], "--start Y: the robot's y must be in [-1e6, 1e6] m"),
    (['--real-time-factor', '2e4'], "the robot's real_time_factor must be in [0, 10000]"),
    (['--time-limit', 'inf'], '--time-limit must be a positive number'),
    (['--out', 'FILE'], 'it exists and is not a directory'),
    (['--out', '/proc/no/such/run'], 'cannot create it'),
    (['--law'], 'expected one argument'),
], ids=['seed-large', 'seed-negative', 'obstacles', 'start-x', 'start-y', 'real-time-factor',
        'time-limit', 'out-file', 'out-uncreatable', 'missing-value'])
def test_d10_d11_the_mission_refuses_bad_arguments_before_starting_anything(
        ros_domain, tmp_path, arguments, message) -> None:
    existing = tmp_path / 'a-file'
    existing.write_text('not a directory\n')
    arguments = [str(existing) if a == 'FILE' else a for a in arguments]
    if '--out' not in arguments:
        arguments += ['--out', str(tmp_path / 'run')]
    done = _mission(ros_domain, *arguments, timeout=120.0)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count('\n') == 1 and message in done.stderr, done.stderr
    assert 'Traceback' not in done.stdout + done.stderr
    assert not (tmp_path / 'run' / 'logs').exists()  # no node was started


@pytest.mark.graph
def test_d12_at_real_time_factor_1000_the_robot_drives_from_the_first_tick(
        ros_domain, tmp_path) -> None:
    """The default mission's reach time is 5.69 s of sim time at every factor (the README's
    run; graph runs differ by about 0.01 s); D12's robot stood still for 0.63 s (6.33 s)."""
    done = _mission(ros_domain, '--real-time-factor', '1000', '--no-plots', '--out',
                    str(tmp_path / 'run'))
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['reached'] and summary['reach_time'] == pytest.approx(5.69, abs=0.05)
    logs = {path.name.split('-', 1)[1]: path.read_text()
            for path in (tmp_path / 'run' / 'logs').glob('*.log')}
    # the controller's /wheel_cmd writer had matched both motors and the recorder
    assert '/wheel_cmd: 3 subscription(s) matched' in logs['controller.log']
    # and its first commands moved the wheels: the measured rim speeds are up within 50 ms of
    # sim time after the plan arrived (the motors' lag is 1.25 ms; D12's wheels stood 0.63 s)
    reader = BagReader(tmp_path / 'run' / 'bag')
    states = [reader.decode(m) for m in reader.messages(['/controller/state'])]
    start = _ns(next(s for s in states if s.waypoint_count > 0).header.stamp)
    speeds = [reader.decode(m) for m in reader.messages(['/wheel_speeds'])]
    moving = [w for w in speeds if w.left > 0.5 and w.right > 0.5]
    assert moving and _ns(moving[0].header.stamp) - start <= 50_000_000


def _ns(stamp: Time) -> int:
    return stamp.sec * NS + stamp.nanosec
