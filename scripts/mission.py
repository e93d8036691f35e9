#!/usr/bin/env python3
"""The wmr mission: plan with ACO, drive the plan with a hybrid law, record, report.

What ``make run`` runs. It starts the node graph as separate processes (``motor`` x2,
``robot``, ``controller``, ``planner``, ``navigator``, ``record``; with ``--dynamic``, the
``world`` too), waits until they are up,
lets sim time run, asks ``plan_path`` for the reference plans of the summary, sends one
NavigateToPose goal to the navigator (which plans, sets the law and drives), follows its
feedback until it succeeds or fails, closes the bag, writes the report, shuts the graph down
and prints a summary.

    python scripts/mission.py [--law f3mpi] [--planner aco] [--obstacles 5] [--seed 1]
                              [--map MAP.yaml] [--start X Y] [--goal X Y]
                              [--real-time-factor 4] [--time-limit 120] [--out DIR]
                              [--namespace /r1] [--cmd-vel] [--no-plots]
                              [--dynamic SCENARIO.yaml]

Output goes to ``runs/<timestamp>/`` (or ``--out``): ``summary.json``, ``bag/``,
``plots/``, ``logs/`` (one log per node). Arguments are checked before anything starts: the
law and planner against their names, the rest against the nodes' own parameter ranges
(``wmr_sim.parameters``, the planner's and navigator's tables); a bad one is one line on
stderr and exit 2. The exit statuses are :data:`EXIT_STATUSES` (also in ``--help``).

``--dynamic SCENARIO.yaml`` (issue 12) adds the ``world`` node with the scenario's obstacles
on the same map (``--map``, or the thesis scenario): it publishes ``scan``, which the planner
turns into its obstacle layer (replanning round what it sees) and the controller into its
collision monitor, and reports every contact. The summary then has ``collisions``,
``replans``, ``replanning_time`` {median, max}, ``stops`` and ``min_clearance_dynamic``
(``wmr_sim.report.dynamic_summary``, from the bag and the scenario); a contact fails the
mission with exit status 5.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter as ParameterSetting
from rosgraph_msgs.msg import Clock

from wmr_common.matching import latest_reports, unmatched
from wmr_common.parameters import ParameterSpec
from wmr_common.stamps import seconds
from wmr_control.laws import LAW_NAMES
from wmr_control.parameters import NAVIGATOR_PARAMETERS
from wmr_msgs.action import NavigateToPose
from wmr_msgs.msg import ControllerState
from wmr_msgs.srv import PlanPath
from wmr_planner.planning import PLANNERS
from wmr_sim.graph import NodeGraph, validate_namespace
from wmr_sim.parameters import ROBOT_PARAMETERS

REPO_ROOT = Path(__file__).resolve().parent.parent

EXIT_OK, EXIT_USAGE, EXIT_LAW, EXIT_PLAN, EXIT_TIMEOUT, EXIT_GRAPH, EXIT_REPORT = (
    0, 2, 3, 4, 5, 6, 7)
EXIT_INTERRUPTED = 130
EXIT_STATUSES = {
    EXIT_OK: 'the goal was reached',
    EXIT_USAGE: 'bad arguments (nothing was started)',
    EXIT_LAW: 'the controller refused the law',
    EXIT_PLAN: "no plan: the planner's code and reason (INVALID_GOAL, INVALID_PLANNER, "
               'NO_VALID_PATH)',
    EXIT_TIMEOUT: 'not reached within --time-limit, or the driven trajectory touched an '
                  'obstacle, or (--dynamic) the world reported a contact',
    EXIT_GRAPH: 'a node died, the graph did not come up, or the navigator failed otherwise',
    EXIT_REPORT: 'the bag could not be read for the report',
    EXIT_INTERRUPTED: 'interrupted (SIGINT, SIGTERM)',
}
# the navigator's result codes (wmr_msgs/action/NavigateToPose) -> the mission's exit status
RESULT_STATUS = {NavigateToPose.Result.INVALID_LAW: EXIT_LAW,
                 NavigateToPose.Result.INVALID_GOAL: EXIT_PLAN,
                 NavigateToPose.Result.INVALID_PLANNER: EXIT_PLAN,
                 NavigateToPose.Result.NO_VALID_PATH: EXIT_PLAN,
                 NavigateToPose.Result.TIMEOUT: EXIT_TIMEOUT}
RESULT_NAMES = {getattr(NavigateToPose.Result, name): name
                for name in dir(NavigateToPose.Result)
                if name.isupper() and isinstance(getattr(NavigateToPose.Result, name), int)}
GOAL_SUCCEEDED = 4  # action_msgs/msg/GoalStatus.STATUS_SUCCEEDED


def publishers_that_matter(cmd_vel: bool, dynamic: bool = False
                           ) -> tuple[tuple[str, str], ...]:
    """(node, relative topic) of the publishers whose first messages the run needs and that
    nothing re-sends once sim time runs: each must have matched every subscription of its
    topic before the robot is unpaused (the motors' joint_states are re-requested by the
    robot's repeated /clock, and the latched waypoints, map and plan reach late subscribers
    anyway). ``clock`` stands for the graph's clock topic."""
    command = (('controller', 'cmd_vel'), ('robot', 'wheel_cmd')) if cmd_vel else \
        (('controller', 'wheel_cmd'),)
    world = (('world', 'scan'),) if dynamic else ()
    return (*command, ('controller', 'controller/state'), ('robot', 'clock'),
            ('robot', 'odom'), *world)


class MissionError(Exception):
    """A mission failure with the exit status and the reason to print."""

    def __init__(self, status: int, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


class Interrupted(Exception):
    """SIGINT/SIGTERM reached the mission runner."""


class _Parser(argparse.ArgumentParser):
    """argparse, but an error is one line (no usage block): ``mission.py: error: ...``."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message} (see --help)\n')


def planner_spec(name: str) -> ParameterSpec:
    """The planner node's parameter ``name`` (its table: wmr_planner.config)."""
    from wmr_planner.config import PLANNER_PARAMETERS

    return PLANNER_PARAMETERS[name]


def check_against(option: str, node: str, spec: ParameterSpec, value: Any) -> str | None:
    """Why ``option`` cannot become ``node``'s parameter ``spec.name`` = value, or None."""
    reason = spec.check(value)
    return None if reason is None else f"{option}: the {node}'s {reason}"


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the option help, the epilog (exit statuses) as written."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    planners = tuple(PLANNERS)
    parser = _Parser(
        description='Plan with ACO, drive with a hybrid law, record and report.',
        formatter_class=_HelpFormatter,
        epilog='exit status:\n' + '\n'.join(f'  {code:<4}{meaning}'
                                             for code, meaning in EXIT_STATUSES.items()))
    parser.add_argument('--law', default='f3mpi', choices=LAW_NAMES, metavar='LAW',
                        help=f"control law, one of: {' '.join(LAW_NAMES)}")
    parser.add_argument('--planner', default='aco', choices=planners, metavar='PLANNER',
                        help=f"planner_id, one of: {' '.join(planners)}")
    parser.add_argument('--obstacles', type=int, default=5,
                        help='circular obstacles in the thesis scenario (ignored with --map)')
    parser.add_argument('--seed', type=int, default=1,
                        help='scenario seed (obstacle placement) and planner seed')
    parser.add_argument('--map', metavar='MAP.yaml', help='a Nav2 map_server YAML instead of '
                        'the thesis scenario')
    parser.add_argument('--start', nargs=2, type=float, metavar=('X', 'Y'), default=(1.0, 1.0),
                        help='initial robot position [m]')
    parser.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'), default=(20.0, 20.0),
                        help='goal position [m]')
    parser.add_argument('--real-time-factor', type=float, default=4.0,
                        help='sim seconds per wall second')
    parser.add_argument('--time-limit', type=float, default=120.0,
                        help='sim seconds allowed for driving before the mission fails')
    parser.add_argument('--out', metavar='DIR', help='output directory (default runs/<timestamp>)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='run the robot in this namespace (e.g. /r1; its topics /r1/odom, '
                             '... and its own clock /r1/clock), so that several can share a '
                             'ROS domain; default %(default)r: the root namespace')
    parser.add_argument('--cmd-vel', action='store_true',
                        help='drive through cmd_vel (geometry_msgs/TwistStamped), as a real '
                             'base is driven: the controller publishes it, the simulated '
                             'robot turns it into wheel commands')
    parser.add_argument('--no-plots', action='store_true',
                        help='write summary.json but skip the PNG plots')
    parser.add_argument('--dynamic', metavar='SCENARIO.yaml',
                        help='a scenario of dynamic obstacles (data/scenarios/README.md): the '
                             'world node senses them for the planner and the controller')
    args = parser.parse_args(argv)
    # Each option that becomes a node parameter is checked against that parameter's own spec,
    # so the graph never starts with a value a node would refuse (and die on).
    problems = [
        check_against('--obstacles', 'planner', planner_spec('obstacles'), args.obstacles),
        check_against('--seed', 'planner', planner_spec('scenario_seed'), args.seed),
        check_against('--start X', 'robot', ROBOT_PARAMETERS['x'], args.start[0]),
        check_against('--start Y', 'robot', ROBOT_PARAMETERS['y'], args.start[1]),
        check_against('--real-time-factor', 'robot', ROBOT_PARAMETERS['real_time_factor'],
                      args.real_time_factor),
    ]
    for problem in problems:
        if problem is not None:
            parser.error(problem)
    if not args.real_time_factor > 0:
        parser.error('--real-time-factor must be a positive number')
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        parser.error('--time-limit must be a positive number')
    problem = check_against('--time-limit', 'navigator', NAVIGATOR_PARAMETERS['time_limit'],
                            args.time_limit)
    if problem is not None:
        parser.error(problem)
    try:
        args.namespace = validate_namespace(args.namespace)
    except ValueError as error:
        parser.error(f'--namespace: {error}')
    if args.map is not None and not Path(args.map).is_file():
        parser.error(f'--map {args.map}: no such file')
    if args.dynamic is not None:
        from wmr_sim.scenario import ScenarioError, load_scenario

        try:
            load_scenario(args.dynamic)  # refused here, before anything starts
        except ScenarioError as error:
            parser.error(f'--dynamic: {error}')
        args.dynamic = str(Path(args.dynamic).resolve())
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            parser.error(f'--out {args.out}: it exists and is not a directory')
        if (out / 'bag').exists():
            parser.error(f'--out {args.out}: it already holds a run (bag/); choose a new '
                         'directory')
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            parser.error(f'--out {args.out}: cannot create it ({error.strerror or error})')
    # NaN/inf goals are deliberately passed through: the planner rejects them with its error code.
    return args


@dataclass
class Progress:
    """Prints one line per event, prefixed with the wall time since the mission began."""

    began: float = field(default_factory=time.monotonic)

    def __call__(self, text: str) -> None:
        print(f'[{time.monotonic() - self.began:6.1f} s] {text}', flush=True)


def output_directory(args: argparse.Namespace) -> Path:
    """``--out`` (created, or refused, by parse_args), else a new ``runs/<timestamp>``.

    Raises:
        OSError: ``runs/`` cannot be written.
    """
    if args.out:
        return Path(args.out)
    stamp = dt.datetime.now().strftime('%Y%m%d-%H%M%S')
    out = REPO_ROOT / 'runs' / stamp
    suffix = 1
    while out.exists():
        out = REPO_ROOT / 'runs' / f'{stamp}-{suffix}'
        suffix += 1
    out.mkdir(parents=True)
    return out


def node_specs(args: argparse.Namespace, out: Path) -> list[dict[str, Any]]:
    """The graph: (package, executable, node name, parameters) of every process."""
    sim = {'use_sim_time': True}
    # the planner is chosen per request (planner_id), so an unknown name comes back from the
    # service as INVALID_PLANNER instead of stopping the node at start-up
    planner = dict(sim)
    if args.map:
        planner['map_yaml'] = str(Path(args.map).resolve())
    else:
        planner.update(obstacles=args.obstacles, scenario_seed=args.seed)
    x, y = args.start
    goal_bearing = math.atan2(args.goal[1] - y, args.goal[0] - x)
    record = {'output': str(out / 'bag')}
    if args.namespace:  # this robot only: other robots may share the domain
        record['exclude'] = f'^(?!{args.namespace}/)'
    return [
        # like `ros2 bag record` without --use-sim-time: log times are receive (wall) times;
        # the report maps them to sim time through the recorded clock
        dict(package='wmr_sim', executable='record', name='record', parameters=record),
        dict(package='wmr_sim', executable='motor', name='motor_left',
             parameters=dict(sim, side='left')),
        dict(package='wmr_sim', executable='motor', name='motor_right',
             parameters=dict(sim, side='right')),
        dict(package='wmr_sim', executable='robot', name='robot',
             parameters={'x': x, 'y': y,
                         'theta': goal_bearing if math.isfinite(goal_bearing) else 0.0,
                         'real_time_factor': args.real_time_factor,
                         # the pose at every 10 ms tick for the 100 Hz controller, as in
                         # the batch simulator; sim time held until every node is matched
                         'publish_rate': 100.0, 'paused': True,
                         'cmd_vel_input': args.cmd_vel}),
        dict(package='wmr_control', executable='controller', name='controller',
             parameters=dict(sim, command_output='cmd_vel' if args.cmd_vel else 'wheel_cmd')),
        dict(package='wmr_planner', executable='planner', name='planner', parameters=planner),
        dict(package='wmr_control', executable='navigator', name='navigator',
             parameters=dict(sim, planner_seed=args.seed, time_limit=args.time_limit)),
        *([dict(package='wmr_sim', executable='world', name='world',
                parameters={**planner, 'scenario': args.dynamic, 'lidar.seed': args.seed})]
          if args.dynamic else []),
    ]


def expected_subscribers(cmd_vel: bool, dynamic: bool = False) -> dict[str, int]:
    """The fewest subscriptions (relative topic -> count) the run needs before sim time runs;
    ``clock`` is the graph's clock topic."""
    expected = {'clock': 6, 'odom': 4, 'wheel_cmd': 3, 'joint_states': 2, 'waypoints': 3,
                'controller/state': 3}
    if cmd_vel:
        expected['cmd_vel'] = 2  # the robot and the recorder
    if dynamic:
        expected['clock'] += 1  # the world
        expected['odom'] += 1
        expected['scan'] = 3  # the planner, the controller and the recorder
    return expected


ERROR_NAMES = {getattr(PlanPath.Response, name): name for name in dir(PlanPath.Response)
               if name.isupper() and isinstance(getattr(PlanPath.Response, name), int)}


@dataclass
class Plan:
    waypoint_count: int
    length: float
    raw_length: float
    planning_time: float


class MissionMonitor(Node):
    """The mission runner's own node: calls the services, sends the goal, watches the run."""

    def __init__(self, progress: Progress, graph: NodeGraph) -> None:
        super().__init__('mission', namespace=graph.namespace or '/')
        self.progress = progress
        self.graph = graph
        self.sim_time: float | None = None
        self.state: ControllerState | None = None
        self.feedback: NavigateToPose.Feedback | None = None
        self.watching = False  # a goal was sent: note when its plan is driven and reached
        self.driving_since: float | None = None  # [s] sim time of the first state with a plan
        self.reached_at: float | None = None  # [s] stamp of the first state with goal_reached
        self.create_subscription(Clock, graph.clock_topic, self.clock_callback, 10)
        self.create_subscription(ControllerState, 'controller/state', self.state_callback, 10)
        self.plan_client = self.create_client(PlanPath, 'plan_path')
        self.robot_client = self.create_client(SetParameters, 'robot/set_parameters')
        self.navigator = ActionClient(self, NavigateToPose, 'navigate_to_pose')

    def topic(self, name: str) -> str:
        return self.graph.clock_topic if name == 'clock' else self.graph.topic(name)

    def clock_callback(self, message: Clock) -> None:
        self.sim_time = seconds(message.clock)

    def state_callback(self, message: ControllerState) -> None:
        self.state = message
        if not self.watching:
            return
        if self.driving_since is None and message.waypoint_count > 0:
            self.driving_since = seconds(message.header.stamp)
            self.progress(f'driving: {message.waypoint_count} waypoints, law {message.law}')
        elif (self.driving_since is not None and self.reached_at is None
              and message.goal_reached):
            self.reached_at = seconds(message.header.stamp)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            rclpy.spin_once(self, timeout_sec=max(0.0, min(0.05, deadline - time.monotonic())))

    def wait_for(self, future, timeout: float, what: str) -> Any:
        """The result of an rclpy future, spinning; MissionError (exit 6) after ``timeout``."""
        deadline = time.monotonic() + timeout
        while not future.done():
            self.check_alive()
            if time.monotonic() > deadline:
                raise MissionError(EXIT_GRAPH, f'{what}: no answer in {timeout:g} s')
            rclpy.spin_once(self, timeout_sec=0.05)
        return future.result()

    def check_alive(self) -> None:
        for process in self.graph.dead():
            tail = process.output().strip().splitlines()[-3:]
            raise MissionError(EXIT_GRAPH, f'node {process.label} exited with code '
                                           f'{process.returncode} (log {process.log_path}): '
                                           + ' | '.join(tail))

    def wait_for_graph(self, timeout: float) -> None:
        """Wait until every node is visible, the services and the action are served and the
        clock runs."""
        began = time.monotonic()
        names = [process.label for process in self.graph.processes]
        namespace = self.graph.namespace or '/'
        while True:
            self.check_alive()
            visible = {name for name, ns in self.get_node_names_and_namespaces()
                       if ns == namespace}
            missing = [name for name in names if name not in visible]
            ready = (not missing and self.plan_client.service_is_ready()
                     and self.robot_client.service_is_ready()
                     and self.navigator.server_is_ready() and self.sim_time is not None)
            if ready:
                pids = ', '.join(f'{p.label} pid {p.pid}' for p in self.graph.processes)
                self.progress(f'graph up: {len(names)} nodes as separate processes ({pids})')
                return
            if time.monotonic() - began > timeout:
                what = (f'nodes {missing} not visible' if missing else
                        'the clock is not running' if self.sim_time is None else
                        'services or the navigator not ready')
                raise MissionError(EXIT_GRAPH, f'graph did not come up in {timeout:g} s: {what}'
                                   ' (a node compiling numba kernels the cache lacks? make '
                                   'build, or python scripts/compile_kernels.py, compiles them)')
            self.spin_for(0.1)

    def call(self, client, request, timeout: float, what: str, attempt: float = 20.0):
        """Call a service; re-send a request left unanswered for ``attempt`` seconds.

        A new client can see a server before the server's response writer has matched the
        client (DDS discovery is asymmetric), and a response sent then is lost. Every request
        the mission sends is idempotent, so it is simply sent again.
        """
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            resend = time.monotonic() + attempt
            while not future.done():
                now = time.monotonic()
                if now > deadline:
                    client.remove_pending_request(future)
                    raise MissionError(EXIT_GRAPH, f'{what}: no response in {timeout:g} s')
                if now > resend:
                    client.remove_pending_request(future)
                    self.progress(f'{what}: no response in {attempt:g} s, sending again')
                    break
                rclpy.spin_once(self, timeout_sec=0.05)
            else:
                return future.result()

    def set_parameter(self, client, node: str, parameter: Parameter) -> SetParametersResult:
        """Set one parameter as `ros2 param set` would; return the node's verdict."""
        request = SetParameters.Request(parameters=[parameter])
        return self.call(client, request, 30.0, f'setting {node} {parameter.name}').results[0]

    def wait_for_subscribers(self, expected: dict[str, int], timeout: float) -> None:
        """Wait until each topic has at least the expected number of subscribers.

        The robot holds sim time until then, so no node misses the first messages of the run
        to discovery (volatile topics are not re-sent) and the recording starts at t = 0.
        """
        expected = {self.topic(name): count for name, count in expected.items()}
        deadline = time.monotonic() + timeout
        while True:
            have = {topic: self.count_subscribers(topic) for topic in expected}
            short = {topic: (have[topic], count) for topic, count in expected.items()
                     if have[topic] < count}
            if not short:
                return
            if time.monotonic() > deadline:
                raise MissionError(EXIT_GRAPH, 'subscriptions not matched in time: ' + ', '.join(
                    f'{topic} {have}/{want}' for topic, (have, want) in short.items()))
            self.spin_for(0.05)

    def wait_for_matches(self, publishers: tuple[tuple[str, str], ...], timeout: float) -> None:
        """Wait until each publisher that matters has matched every subscription of its topic.

        The graph can list a subscription before the publisher's writer has matched it (DDS
        discovery is asymmetric; at real-time factor 1000 the robot once drove 0.63 s late
        because the controller's /wheel_cmd had not matched the motors yet). Only the
        publisher knows: the nodes log a match report on every change
        (``wmr_common.matching``), read here from their logs.
        """
        processes = {process.label: process for process in self.graph.processes}
        publishers = tuple((node, self.topic(name)) for node, name in publishers)
        deadline = time.monotonic() + timeout
        while True:
            self.check_alive()
            expected = {(node, topic): self.count_subscribers(topic)
                        for node, topic in publishers}
            reported = {(node, topic): count
                        for node in {node for node, _topic in publishers}
                        for topic, count in latest_reports(processes[node].output()).items()}
            short = unmatched(expected, reported)
            if not short:
                return
            if time.monotonic() > deadline:
                raise MissionError(EXIT_GRAPH, 'publishers not matched in time: ' + ', '.join(
                    f'{node} {topic} {have}/{want}'
                    for (node, topic), (have, want) in short.items()))
            self.spin_for(0.05)

    def unpause(self) -> None:
        """Let sim time run: the robot starts paused so that nothing moves before every node
        is matched."""
        result = self.set_parameter(self.robot_client, 'robot',
                                    ParameterSetting('paused', value=False).to_parameter_msg())
        if not result.successful:
            raise MissionError(EXIT_GRAPH, f'the robot refused to unpause: {result.reason}')

    def plan(self, args: argparse.Namespace, planner_id: str) -> Plan:
        """Ask plan_path for a plan from the robot's start to the goal (not sent to the
        controller: the summary's reference and statistics)."""
        request = PlanPath.Request()
        request.use_start = True
        request.start.header.frame_id = 'map'
        request.start.pose.position.x, request.start.pose.position.y = args.start
        request.start.pose.orientation.w = 1.0
        request.goal = PoseStamped()
        request.goal.header.frame_id = 'map'
        request.goal.pose.position.x, request.goal.pose.position.y = args.goal
        request.goal.pose.orientation.w = 1.0
        request.planner_id = planner_id
        request.seed = args.seed
        request.send_waypoints = False
        response = self.call(self.plan_client, request, 120.0, 'planning')
        if response.error_code != PlanPath.Response.NONE:
            name = ERROR_NAMES.get(response.error_code, 'UNKNOWN')
            raise MissionError(EXIT_PLAN, f'no plan from {request.planner_id}: {name} '
                                          f'({response.error_code}): {response.error_msg}')
        return Plan(len(response.path.poses), response.length, response.raw_length,
                    seconds(response.planning_time))

    def send_goal(self, args: argparse.Namespace):
        """Send the NavigateToPose goal; return its handle (accepted)."""
        goal = NavigateToPose.Goal(law=args.law, planner_id=args.planner)
        goal.pose.header.frame_id = 'map'
        goal.pose.pose.position.x, goal.pose.pose.position.y = args.goal
        goal.pose.pose.orientation.w = 1.0
        handle = self.wait_for(self.navigator.send_goal_async(goal, self.feedback_callback),
                               60.0, 'sending the goal to the navigator')
        if not handle.accepted:
            raise MissionError(EXIT_GRAPH, 'the navigator rejected the goal')
        return handle

    def feedback_callback(self, message) -> None:
        self.feedback = message.feedback

    def drive(self, handle, when_driving=None) -> tuple[float | None, NavigateToPose.Result]:
        """Follow the goal until the navigator ends it; return (sim reach time, the result).

        ``when_driving()`` is called once the controller drives the navigator's plan. A failed
        goal raises MissionError with the navigator's code and reason.
        """
        result_future = handle.get_result_async()
        last_report = last_clock_change = time.monotonic()
        last_clock = self.sim_time
        while not result_future.done():
            self.spin_for(0.05)
            self.check_alive()
            now = time.monotonic()
            if self.sim_time != last_clock:
                last_clock, last_clock_change = self.sim_time, now
            elif now - last_clock_change > 30.0:
                raise MissionError(EXIT_GRAPH, 'the sim clock stopped for 30 s (wall)')
            if self.driving_since is None or self.state is None:
                continue
            if when_driving is not None:
                when_driving, callback = None, when_driving
                callback()
            if now - last_report > 2.0:
                last_report = now
                self.report_progress(self.state)
        answer = result_future.result()
        result = answer.result
        if answer.status != GOAL_SUCCEEDED:
            name = RESULT_NAMES.get(result.error_code, str(result.error_code))
            raise MissionError(RESULT_STATUS.get(result.error_code, EXIT_GRAPH),
                               f'the navigator: {name} ({result.error_code}): '
                               f'{result.error_msg or "no reason given"}')
        reach = (None if self.reached_at is None or self.driving_since is None
                 else self.reached_at - self.driving_since)
        self.progress(f'goal reached at t={self.sim_time:.2f} s (sim)'
                      + ('' if reach is None else f', {reach:.2f} s after the plan arrived')
                      + (f', {self.feedback.number_of_replans} replan(s)'
                         if self.feedback is not None else ''))
        return reach, result

    def report_progress(self, state: ControllerState) -> None:
        feedback = self.feedback
        to_go = '' if feedback is None else (
            f'  {feedback.distance_remaining:5.2f} m to go'
            + (f' (~{seconds(feedback.estimated_time_remaining):.1f} s)'
               if seconds(feedback.estimated_time_remaining) > 0 else ''))
        self.progress(f't={self.sim_time:6.2f} s (sim)  waypoint '
                      f'{state.waypoint_index + 1}/{state.waypoint_count}{to_go}  heading '
                      f'error {state.heading_error:+.2f} rad  wheels '
                      f'{state.left_command:4.2f}/{state.right_command:4.2f} m/s')


def start_graph(monitor: MissionMonitor, args: argparse.Namespace, out: Path) -> None:
    """Start every node; return once all are up, matched and sim time runs."""
    graph = monitor.graph
    where = f'namespace {graph.namespace}, clock {graph.clock_topic}, ' if graph.namespace else ''
    monitor.progress(f'starting the graph in ROS_DOMAIN_ID={graph.domain_id}; {where}output in '
                     f'{out}')
    for spec in node_specs(args, out):
        graph.start(**spec)
    monitor.wait_for_graph(timeout=60.0)
    dynamic = args.dynamic is not None
    monitor.wait_for_subscribers(expected_subscribers(args.cmd_vel, dynamic), timeout=30.0)
    monitor.wait_for_matches(publishers_that_matter(args.cmd_vel, dynamic), timeout=30.0)
    # the navigator plans from the robot's odometry: sim time runs from here, the robot at
    # rest at its start (the controller commands zero without a plan)
    monitor.unpause()


def reference_plans(monitor: MissionMonitor, args: argparse.Namespace,
                    summary: dict[str, Any]) -> None:
    """The summary's plans, asked of the planner directly (nothing is sent to the
    controller): the 8-connected optimum (A*) and the plan the navigator made (the same
    request and seed: the same plan), for its grid length and planning time. Asked in this
    order, the last plan on the planner's plan topic (the report's) is the one driven."""
    reference = monitor.plan(args, 'astar')
    summary['optimal_length'] = reference.raw_length
    plan = monitor.plan(args, args.planner)
    summary.update(plan_length=plan.length, raw_length=plan.raw_length,
                   planning_time=plan.planning_time)
    monitor.progress(f'plan ({args.planner}): {plan.waypoint_count} waypoints, '
                     f'{plan.length:.2f} m as driven, {plan.raw_length:.2f} m on the grid '
                     f'(8-connected optimum {reference.raw_length:.2f} m), planned in '
                     f'{plan.planning_time * 1000:.1f} ms')


def navigate(monitor: MissionMonitor, args: argparse.Namespace,
             summary: dict[str, Any]) -> None:
    """One NavigateToPose goal, followed to its end; the reference plans are asked for once
    the robot drives (a goal the navigator refuses fails with its reason first)."""
    monitor.watching = True
    handle = monitor.send_goal(args)
    action = monitor.graph.topic('navigate_to_pose')
    monitor.progress(f'goal sent to {action}: ({args.goal[0]:g}, {args.goal[1]:g}) m, law '
                     f'{args.law}, planner {args.planner}')
    reach, _result = monitor.drive(handle, lambda: reference_plans(monitor, args, summary))
    summary['reached'] = True
    summary['reach_time'] = reach
    if monitor.feedback is not None:
        summary['number_of_replans'] = int(monitor.feedback.number_of_replans)
    monitor.spin_for(0.5)  # the robot comes to rest; its last odometry is the final pose


def stop_graph(graph: NodeGraph, progress: Progress) -> None:
    """The recorder first (its bag closed and indexed), then every other node."""
    recorder = next((p for p in graph.processes if p.label == 'record'), None)
    if recorder is not None:
        recorder.stop(timeout=10.0)  # SIGINT: the bag is closed and indexed
    codes = graph.stop_all()
    crashed = {label: code for label, code in codes.items()
               if code not in (0, -signal.SIGINT, 130)}
    if crashed:
        progress('node exit codes: ' + ', '.join(f'{k}={v}' for k, v in crashed.items()))


def add_report(summary: dict[str, Any], args: argparse.Namespace, out: Path, status: int,
               progress: Progress) -> int:
    """Read the bag into the report and the summary; return the (possibly new) status."""
    bag = out / 'bag'
    if not ((bag / 'metadata.yaml').exists() or any(bag.glob('*.mcap'))):
        return status
    from wmr_sim.bag import BagError
    from wmr_sim.report import dynamic_summary, read_mission, summarize, write_report
    from wmr_sim.scenario import load_scenario

    try:
        if args.no_plots:
            data = read_mission(bag, args.namespace)
            report = summarize(data)
            if args.dynamic:
                data.scenario = load_scenario(args.dynamic)
                report.update(dynamic_summary(data))
        else:
            report = write_report(bag, out / 'plots', scenario=args.dynamic,
                                  namespace=args.namespace)
    except BagError as error:
        progress(f'report failed: {error}')
        if status == EXIT_OK:
            summary['error'] = f'report failed: {error}'
            return EXIT_REPORT
        return status
    if report.get('reach_time') is not None:
        summary['reach_time'] = report['reach_time']
    summary['min_clearance'] = report.get('min_clearance')
    summary['distance_travelled'] = report.get('distance_travelled')
    final = report.get('final_pose')
    if final is not None:
        summary['final_position'] = [round(final['x'], 4), round(final['y'], 4)]
        summary['final_distance'] = round(math.dist((final['x'], final['y']), args.goal), 4)
    summary['plots'] = None if args.no_plots else str(out / 'plots')
    if args.dynamic:
        for key in ('collisions', 'contacts', 'replans', 'replan_attempts', 'replan_reasons',
                    'replanning_time', 'stops', 'min_clearance_dynamic'):
            summary[key] = report.get(key)
        if summary['collisions']:
            first = summary['contacts'][0]
            summary['error'] = (f"contact: the world reported {summary['collisions']} "
                                f"contact(s), the first at t={first['time']:.2f} s with "
                                + ('the map' if first['kind'] == 'static' else
                                   f"dynamic obstacle {first['obstacle']}"))
            return EXIT_TIMEOUT if status == EXIT_OK else status
    # null: no obstacle cell in the recorded map, nothing to collide with
    clearance = summary['min_clearance']
    if summary['reached'] and clearance is not None and clearance <= 0.0:
        summary['error'] = f'collision: min clearance {clearance} m'
        return EXIT_TIMEOUT if status == EXIT_OK else status
    return status


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    progress = Progress()
    try:
        out = output_directory(args)
    except OSError as error:
        print(f'mission.py: error: cannot create the output directory: {error}', file=sys.stderr)
        return EXIT_USAGE

    def interrupt(signum: int, _frame: object) -> None:
        raise Interrupted(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)

    domain_id = int(os.environ.get('ROS_DOMAIN_ID', '0'))
    summary: dict[str, Any] = {
        'reached': False, 'reach_time': None, 'plan_length': None, 'optimal_length': None,
        'raw_length': None, 'planning_time': None, 'min_clearance': None,
        'bag': str(out / 'bag'), 'plots': None, 'error': None,
        'law': args.law, 'planner': args.planner,
        'obstacles': None if args.map else args.obstacles, 'seed': args.seed,
        'map': args.map, 'start': list(args.start), 'goal': list(args.goal),
        'real_time_factor': args.real_time_factor, 'namespace': args.namespace,
        'cmd_vel': args.cmd_vel, 'number_of_replans': None,
        **({'dynamic': args.dynamic} if args.dynamic else {}),
    }
    status = EXIT_OK
    graph = NodeGraph(out / 'logs', domain_id=domain_id, namespace=args.namespace)
    rclpy.init(domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    monitor = None
    try:
        monitor = MissionMonitor(progress, graph)
        start_graph(monitor, args, out)
        navigate(monitor, args, summary)
    except MissionError as failure:
        status = failure.status
        summary['error'] = failure.reason
        progress(f'mission failed: {failure.reason}')
    except Interrupted as signame:
        status = EXIT_INTERRUPTED
        summary['error'] = f'interrupted by {signame}'
        progress(f'interrupted ({signame}): shutting the graph down')
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        stop_graph(graph, progress)
        ros_down = shut_down_ros(monitor, progress)

    status = add_report(summary, args, out, status, progress)
    summary['wall_time'] = round(time.monotonic() - progress.began, 2)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print_summary(summary, out)
    if not ros_down:
        os._exit(status)  # rclpy's exit handlers would wait for the shutdown that hangs
    return status


def shut_down_ros(monitor: MissionMonitor | None, progress: Progress,
                  timeout: float = 15.0) -> bool:
    """Destroy the monitor node and shut rclpy down within ``timeout`` [s]; whether it did.

    A clean-clone CI run once hung here for ten minutes after every node had exited and the
    bag was closed; the report and the summary must not wait for that."""
    def shut_down() -> None:
        if monitor is not None:
            monitor.destroy_node()
        rclpy.try_shutdown()

    worker = threading.Thread(target=shut_down, name='rclpy-shutdown', daemon=True)
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        progress(f'rclpy did not shut down within {timeout:g} s; reporting regardless')
        return False
    return True


def _fmt(value: Any, unit: str, digits: int = 2) -> str:
    return 'n/a' if value is None else f'{value:.{digits}f} {unit}'


def print_summary(summary: dict[str, Any], out: Path) -> None:
    verdict = 'REACHED' if summary['reached'] and not summary['error'] else 'FAILED'
    plan, optimal = summary['plan_length'], summary['optimal_length']
    planning_ms = None if summary['planning_time'] is None else summary['planning_time'] * 1000
    lines = [
        '',
        f"== wmr mission: {verdict} ==",
        f"  law {summary['law']}, planner {summary['planner']}, "
        + (f"map {summary['map']}" if summary['map'] else
           f"thesis scenario with {summary['obstacles']} obstacles, seed {summary['seed']}")
        + f", start {tuple(summary['start'])} goal {tuple(summary['goal'])}",
        f"  plan length     {_fmt(plan, 'm')} as driven, {_fmt(summary['raw_length'], 'm')} "
        f"on the grid; 8-connected optimum {_fmt(optimal, 'm')}",
        f"  planning time   {_fmt(planning_ms, 'ms', 1)}",
        f"  reach time      {_fmt(summary['reach_time'], 's (sim)')}, final position "
        f"{summary.get('final_position')}, {_fmt(summary.get('final_distance'), 'm')} "
        'from the goal',
        f"  min clearance   {_fmt(summary['min_clearance'], 'm')} (driven trajectory vs. the map)",
        *([f"  dynamic         {summary.get('collisions')} contact(s), min clearance "
           f"{_fmt(summary.get('min_clearance_dynamic'), 'm')} to the scenario's obstacles, "
           f"{summary.get('replans')} replan(s)"
           + ('' if not summary.get('replanning_time') else
              f" (median {summary['replanning_time']['median'] * 1000:.1f} ms, max "
              f"{summary['replanning_time']['max'] * 1000:.1f} ms)")
           + f", {summary.get('stops')} monitor stop(s)"] if summary.get('dynamic') else []),
        f"  wall time       {summary['wall_time']:.1f} s at real-time factor "
        f"{summary['real_time_factor']:g}",
        f"  bag             {summary['bag']}",
        f"  plots           {summary['plots'] or 'n/a'}",
        f"  summary         {out / 'summary.json'}",
    ]
    if summary['error']:
        lines.append(f"  error           {summary['error']}")
    print('\n'.join(lines), flush=True)


if __name__ == '__main__':
    sys.exit(main())
