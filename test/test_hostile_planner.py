"""The planner under a careless or malicious client (issue 16: D1-D6 and the attacks that
already passed), against real planner processes.

Each case sends what the hostile probe sent and checks the planner answers with the right
PlanPath code and reason, keeps serving, and stops on a signal. Times are liveness bounds (an
answer at all, far above the budget), never speed assertions.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from wmr_planner.grid import OCCUPIED

pytestmark = [pytest.mark.graph, pytest.mark.timeout(600)]

ANSWER_WITHIN = 60.0  # [s] liveness bound for one answer (the budget is 5 s)


def plan_request(start=(1.0, 1.0), goal=(20.0, 20.0), planner: str = '', grid_message=None,
                 seed: int = 0):
    from wmr_msgs.srv import PlanPath

    message = PlanPath.Request(use_start=True, planner_id=planner, seed=seed)
    message.start.header.frame_id = message.goal.header.frame_id = 'map'
    message.start.pose.position.x, message.start.pose.position.y = start
    message.goal.pose.position.x, message.goal.pose.position.y = goal
    if grid_message is not None:
        message.map = grid_message
    return message


def grid_message(lethal: np.ndarray, resolution: float = 1.0, origin=(0.0, 0.0)):
    from nav_msgs.msg import OccupancyGrid

    message = OccupancyGrid()
    message.header.frame_id = 'map'
    message.info.resolution = resolution
    message.info.height, message.info.width = lethal.shape
    message.info.origin.position.x, message.info.origin.position.y = origin
    message.info.origin.orientation.w = 1.0
    message.data = np.where(lethal, OCCUPIED, 0).astype(np.int8).tobytes()
    return message


def write_map(directory: Path, name: str, lethal: np.ndarray, resolution: float) -> Path:
    """A Nav2 map_server YAML + PGM of a boolean obstacle array (row 0 at the bottom)."""
    pixels = np.where(lethal[::-1], 0, 254).astype(np.uint8)
    height, width = lethal.shape
    (directory / f'{name}.pgm').write_bytes(f'P5\n{width} {height}\n255\n'.encode() +
                                            pixels.tobytes())
    path = directory / f'{name}.yaml'
    path.write_text(f'image: {name}.pgm\nresolution: {resolution!r}\norigin: [0.0, 0.0, 0.0]\n'
                    'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n')
    return path


def start_planner(graph, probe, name: str = 'planner', **parameters):
    from wmr_msgs.srv import PlanPath

    service = 'plan_path' if name == 'planner' else f'{name}/plan_path'
    process = graph.start('wmr_planner', 'planner', name=name,
                          parameters={'use_sim_time': False, **parameters},
                          remappings={'plan_path': service})
    client = probe.node.create_client(PlanPath, service)
    assert client.wait_for_service(timeout_sec=60.0), 'planner did not come up'
    return process, client


def set_parameter(probe, name: str, value, node: str = 'planner'):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = probe.node.create_client(SetParameters, f'{node}/set_parameters')
    call = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return probe.call(client, call, timeout=ANSWER_WITHIN).results[0]


def call(probe, client, message):
    return probe.call(client, message, timeout=ANSWER_WITHIN)


def test_d4_huge_inflation_radius_is_bounded_work(graph, ros_probe) -> None:
    """D4: 1000 x 1000 cells, one obstacle, robot_radius / resolution = 900 cells took the
    planner offline (80 s at 100 % CPU, four such requests starved valid ones). Inflation is
    O(cells) now: each is answered within its budget, and a valid request sent meanwhile too."""
    from wmr_msgs.srv import PlanPath

    _process, client = start_planner(graph, ros_probe)
    lethal = np.zeros((1000, 1000), dtype=bool)
    lethal[500, 500] = True
    resolution = 0.4 / 900.0  # robot_radius 0.4 m = 900 cells
    # the start cell's centre is 706 cells from the obstacle: within the radius
    hostile = plan_request(start=(0.5 * resolution, 0.5 * resolution),
                           goal=(999.5 * resolution, 0.5 * resolution),
                           grid_message=grid_message(lethal, resolution))
    clients = [ros_probe.node.create_client(PlanPath, 'plan_path') for _ in range(4)]
    for extra in clients:
        assert extra.wait_for_service(timeout_sec=30.0)
    began = time.monotonic()
    futures = [extra.call_async(hostile) for extra in clients]
    valid = call(ros_probe, client, plan_request())
    ros_probe.wait_for(lambda: all(f.done() for f in futures), ANSWER_WITHIN, 'four answers')
    for future in futures:
        response = future.result()
        assert response.error_code == PlanPath.Response.START_OCCUPIED, response.error_msg
        assert 'within robot_radius=0.4 m of an obstacle' in response.error_msg
    assert valid.error_code == PlanPath.Response.NONE, valid.error_msg
    assert time.monotonic() - began < ANSWER_WITHIN
    assert graph.dead() == []


def test_d4_d3_d6_map_files_that_used_to_hang_crash_or_exhaust_memory(graph, ros_probe,
                                                                       tmp_path: Path) -> None:
    """D4: map_yaml with resolution 1e-9 hung SetParameters and every later parameter call.
    D3: a 40 x 6 map at 0.05 m with robot_radius 0.4 m (more cells of radius than the map has
    rows) crashed inflation: exit 1 at start-up, the numpy message as the refusal's reason.
    D6: map_yaml /dev/zero read until memory ran out. Now the first two are ordinary maps
    (everything within the radius is blocked), /dev/zero is refused unread, at start-up the node
    runs without a map, and parameter calls keep working."""
    from wmr_msgs.srv import PlanPath

    codes = PlanPath.Response
    one_obstacle = np.zeros((6, 40), dtype=bool)
    one_obstacle[3, 20] = True
    small = write_map(tmp_path, 'small', one_obstacle, 0.05)
    fine = write_map(tmp_path, 'fine', np.eye(50, dtype=bool), 1e-9)
    process, client = start_planner(graph, ros_probe, map_yaml=str(small), robot_radius=0.4)
    assert process.alive()
    # the obstacle's 8 cells of radius span the map's 6 rows: no way past it
    own = call(ros_probe, client, plan_request(start=(0.025, 0.025), goal=(1.975, 0.275)))
    assert own.error_code == codes.NO_VALID_PATH, own.error_msg
    beside = call(ros_probe, client, plan_request(start=(0.025, 0.025), goal=(0.3, 0.275)))
    assert beside.error_code == codes.NONE, beside.error_msg

    result = set_parameter(ros_probe, 'map_yaml', str(fine))
    assert result.successful, result.reason
    own = call(ros_probe, client, plan_request(start=(1e-8, 4e-8), goal=(4e-8, 1e-8)))
    assert own.error_code == codes.START_OCCUPIED, own.error_msg
    result = set_parameter(ros_probe, 'map_yaml', '/dev/zero')
    assert not result.successful
    assert "map YAML '/dev/zero' is not a regular file" in result.reason
    zero_image = tmp_path / 'zero.yaml'
    zero_image.write_text('image: /dev/zero\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n'
                          'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n')
    result = set_parameter(ros_probe, 'map_yaml', str(zero_image))
    assert not result.successful and 'is not a regular file' in result.reason
    assert set_parameter(ros_probe, 'robot_radius', 0.1).successful  # still answering

    zero, zero_client = start_planner(graph, ros_probe, name='planner_zero',
                                      map_yaml='/dev/zero')
    response = call(ros_probe, zero_client, plan_request())
    assert response.error_code == codes.INVALID_MAP
    assert 'no map of its own' in response.error_msg and 'not a regular file' in response.error_msg
    assert zero.alive() and graph.dead() == []


def test_d1_d2_float_extremes(graph, ros_probe) -> None:
    """D1: origin.x = -1.7e308 with start.x = 1.7e308 gave UNKNOWN "OverflowError". D2: goal
    orientation z = w = 1e308 came back as (0, 0, 0, 0). Every coordinate path is overflow
    free: a map beyond float precision is INVALID_MAP, a start beyond any map START_OUTSIDE_MAP,
    and the goal's orientation is normalised (or the identity when it cannot be)."""
    from wmr_msgs.srv import PlanPath

    codes = PlanPath.Response
    _process, client = start_planner(graph, ros_probe)
    free = np.zeros((10, 10), dtype=bool)
    far_origin = call(ros_probe, client, plan_request(
        start=(1.7e308, 0.5), goal=(0.5, 0.5),
        grid_message=grid_message(free, 0.05, origin=(-1.7e308, 0.0))))
    assert far_origin.error_code == codes.INVALID_MAP, far_origin.error_msg
    assert 'lies beyond the ±1e+12 m a map may span' in far_origin.error_msg
    for start in [(1.7e308, 0.1), (-1.7e308, 0.1), (0.1, 1.7e308), (1e300, -1e300)]:
        response = call(ros_probe, client, plan_request(start=start, goal=(0.3, 0.3),
                                                        grid_message=grid_message(free, 0.05)))
        assert response.error_code == codes.START_OUTSIDE_MAP, (start, response.error_msg)
    goal_far = call(ros_probe, client, plan_request(start=(0.1, 0.1), goal=(0.3, -1.7e308),
                                                    grid_message=grid_message(free, 0.05)))
    assert goal_far.error_code == codes.GOAL_OUTSIDE_MAP, goal_far.error_msg
    for orientation, expected in [((0.0, 0.0, 1e308, 1e308), (0, 0, math.sqrt(0.5),
                                                               math.sqrt(0.5))),
                                  ((1e-320, 0.0, 0.0, 0.0), (1, 0, 0, 0)),
                                  ((0.0, 0.0, math.inf, 1.0), (0, 0, 0, 1)),
                                  ((0.0, 0.0, 0.0, 0.0), (0, 0, 0, 1))]:
        message = plan_request(planner='astar')
        q = message.goal.pose.orientation
        q.x, q.y, q.z, q.w = orientation
        response = call(ros_probe, client, message)
        assert response.error_code == codes.NONE, response.error_msg
        last = response.path.poses[-1].pose.orientation
        np.testing.assert_allclose((last.x, last.y, last.z, last.w), expected, atol=1e-12)
    assert graph.dead() == []


def test_d5_a_burst_of_200_concurrent_requests_is_answered(graph, ros_probe) -> None:
    """D5: 200 concurrent requests lost ~90 silently (the service queue was 100 deep and taken
    only as the 4 executor threads freed up). The queue holds 1000 and every request is
    answered. The clients keep 1000 responses: a service's responses reach every client of it
    (rmw_fastrtps), so under a burst a client with rclpy's default depth of 10 can have its own
    pushed out by the others' (on main, with these clients, ~85 requests were never answered)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from wmr_msgs.srv import PlanPath

    start_planner(graph, ros_probe)
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
    clients = [ros_probe.node.create_client(PlanPath, 'plan_path', qos_profile=deep)
               for _ in range(200)]
    for client in clients:
        assert client.wait_for_service(timeout_sec=60.0)
        # one answered request per client first: a client whose response reader the server
        # has not matched yet loses its answer (DDS discovery is asymmetric), which is not the
        # planner's doing; after this every reply path exists
        for _attempt in range(20):
            future = client.call_async(plan_request(goal=(1.0, 1.0), planner='astar'))
            try:
                ros_probe.wait_for(future.done, 5.0, 'a warm-up response')
                break
            except AssertionError:
                client.remove_pending_request(future)
        assert future.done()
    planners = ['astar', 'aco', '']
    goals = [(float(2 + k % 17), float(20 - k % 13)) for k in range(200)]
    futures = [client.call_async(plan_request(goal=goal, planner=planners[k % 3], seed=k))
               for k, (client, goal) in enumerate(zip(clients, goals))]
    ros_probe.wait_for(lambda: all(f.done() for f in futures), 300.0, 'all 200 answers')
    codes = [f.result().error_code for f in futures]
    # every request answered, with a plan or (occupied goal cells of this map) the code
    assert all(code in (PlanPath.Response.NONE, PlanPath.Response.GOAL_OCCUPIED)
               for code in codes), codes
    assert codes.count(PlanPath.Response.NONE) > 150
    assert graph.dead() == []


def test_attacks_that_already_passed(graph, ros_probe) -> None:
    """Oversized and malformed maps, NaN everywhere, parameter abuse while plans run."""
    from wmr_msgs.srv import PlanPath

    codes = PlanPath.Response
    _process, client = start_planner(graph, ros_probe)
    free = np.zeros((8, 8), dtype=bool)
    oversized = grid_message(free)
    oversized.info.width, oversized.info.height, oversized.data = 100_000, 100_000, b''
    short = grid_message(free)
    short.data = bytes(short.data)[:-1]
    nan_resolution = grid_message(free, math.nan)
    nan_origin = grid_message(free, origin=(0.0, math.nan))
    cases = [
        (plan_request(grid_message=oversized), codes.INVALID_MAP, 'exceeds max_cells'),
        (plan_request(start=(0.5, 0.5), goal=(6.5, 6.5), grid_message=short), codes.INVALID_MAP,
         'map data has 63 values'),
        (plan_request(grid_message=nan_resolution), codes.INVALID_MAP, 'resolution'),
        (plan_request(grid_message=nan_origin), codes.INVALID_MAP, 'origin must be finite'),
        (plan_request(start=(math.nan, math.nan)), codes.START_OUTSIDE_MAP, 'not a finite'),
        (plan_request(goal=(math.inf, -math.inf)), codes.GOAL_OUTSIDE_MAP, 'not a finite'),
    ]
    for message, code, reason in cases:
        response = call(ros_probe, client, message)
        assert (response.error_code, reason in response.error_msg) == (code, True), \
            response.error_msg
    # parameter abuse while plans run: every plan is answered, bad values refused with a reason
    answers = []

    def plans() -> None:
        for k in range(20):
            answers.append(call(ros_probe, client, plan_request(planner=['aco', 'astar'][k % 2],
                                                                seed=k)))

    worker = threading.Thread(target=plans)
    worker.start()
    for value in (0.0, 0.3, 0.45, 0.4):
        assert set_parameter(ros_probe, 'robot_radius', value).successful
    for name, value, reason in [('robot_radius', math.nan, 'out of range'),
                                ('max_planning_time', -1.0, 'out of range'),
                                ('aco.ants', 10**9, 'out of range'),
                                ('aco.rho', 1.0, 'rho must be in (0, 1)'),
                                ('default_planner', 'rrt', "default_planner 'rrt' is not one "
                                 'of: aco, aco_thesis, astar'),
                                ('max_concurrent_plans', 2,
                                 'read-only parameter: max_concurrent_plans'),
                                ('map_yaml', '/nonexistent.yaml', 'does not exist'),
                                ('obstacles', 31, 'out of range')]:
        result = set_parameter(ros_probe, name, value)
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert set_parameter(ros_probe, 'obstacles', 7).successful
    worker.join(timeout=ANSWER_WITHIN * 20)
    assert len(answers) == 20
    assert all(a.error_code in (codes.NONE, codes.START_OCCUPIED, codes.GOAL_OCCUPIED,
                                codes.NO_VALID_PATH) for a in answers), \
        [a.error_msg for a in answers]
    assert graph.dead() == []


@pytest.mark.parametrize('signal_name', ['SIGINT', 'SIGTERM'])
def test_signals_stop_the_planner_during_a_long_plan(graph, ros_probe, signal_name) -> None:
    """Ctrl-C (and SIGTERM) in the middle of a plan that would run for an hour: the planner
    stops within seconds with exit 0, nothing left running."""
    import signal

    process, client = start_planner(graph, ros_probe, max_planning_time=3600.0,
                                    **{'aco_thesis.max_iterations': 100_000,
                                       'aco_thesis.max_steps': 1_000_000})
    lethal = np.zeros((600, 600), dtype=bool)
    lethal[300, 1:] = True
    future = client.call_async(plan_request(start=(599.5, 0.5), goal=(599.5, 599.5),
                                            planner='aco_thesis',
                                            grid_message=grid_message(lethal)))
    # the node logs the request's map once it is prepared, then the colony runs
    ros_probe.wait_for(lambda: 'request map 600 x 600' in process.output(), ANSWER_WITHIN,
                       'the plan to start')
    time.sleep(1.0)
    assert not future.done()
    process.send_signal(getattr(signal, signal_name))
    ros_probe.wait_for(lambda: not process.alive(), ANSWER_WITHIN, 'the planner to exit')
    assert process.returncode == 0, process.output()[-2000:]
    assert 'Traceback' not in process.output()
