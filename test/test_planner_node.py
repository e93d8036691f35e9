"""The planner node in a graph: PlanPath answers, error codes, topics, parameters, concurrency.

The planner runs as its own process (``graph`` fixture); this process is a client
(``ros_probe``). Expected lengths come from the same cores run here (A* itself is checked
against networkx and Moving AI in test_astar.py).
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pytest

from wmr_planner import astar
from wmr_planner.grid import OCCUPIED, PlanningGrid
from wmr_planner.maps import load_map_yaml, thesis_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]


def latched_qos():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Inbox:
    """Messages received on one topic, thread-safe."""

    def __init__(self, probe, msg_type, topic: str) -> None:
        self.messages: list = []
        self.lock = threading.Lock()
        probe.node.create_subscription(msg_type, topic, self.callback, latched_qos())

    def callback(self, message) -> None:
        with self.lock:
            self.messages.append(message)

    def count(self) -> int:
        with self.lock:
            return len(self.messages)

    def last(self):
        with self.lock:
            return self.messages[-1]


def request(start=(1.0, 1.0), goal=(20.0, 20.0), planner: str = '', use_start: bool = True,
            send_waypoints: bool = False, seed: int = 0, grid_message=None, frame: str = 'map'):
    from wmr_msgs.srv import PlanPath

    message = PlanPath.Request()
    message.use_start = use_start
    message.start.header.frame_id = frame
    message.goal.header.frame_id = 'map'
    message.start.pose.position.x, message.start.pose.position.y = start
    message.goal.pose.position.x, message.goal.pose.position.y = goal
    message.planner_id = planner
    message.seed = seed
    message.send_waypoints = send_waypoints
    if grid_message is not None:
        message.map = grid_message
    return message


def map_message(lethal: np.ndarray, resolution: float = 1.0, origin=(0.0, 0.0)):
    from nav_msgs.msg import OccupancyGrid

    message = OccupancyGrid()
    message.header.frame_id = 'map'
    message.info.resolution = resolution
    message.info.height, message.info.width = lethal.shape
    message.info.origin.position.x, message.info.origin.position.y = origin
    message.info.origin.orientation.w = 1.0
    message.data = np.where(lethal, OCCUPIED, 0).astype(np.int8).ravel().tolist()
    return message


def positions(path) -> list[tuple[float, float]]:
    return [(p.pose.position.x, p.pose.position.y) for p in path.poses]


def polyline(points) -> float:
    return sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))


def set_parameter(probe, client, name: str, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    call = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return probe.call(client, call).results[0]


def start_planner(graph, probe, **parameters):
    from wmr_msgs.srv import PlanPath

    graph.start('wmr_planner', 'planner', parameters={'use_sim_time': False, **parameters})
    client = probe.node.create_client(PlanPath, 'plan_path')
    assert client.wait_for_service(timeout_sec=60.0), 'planner did not come up'
    return client


def test_plans_errors_topics_and_parameters(graph, ros_probe) -> None:
    from nav_msgs.msg import OccupancyGrid, Path
    from rcl_interfaces.srv import SetParameters

    from wmr_msgs.srv import PlanPath

    codes = PlanPath.Response
    map_inbox = Inbox(ros_probe, OccupancyGrid, 'map')
    plan_inbox = Inbox(ros_probe, Path, 'plan')
    waypoints_inbox = Inbox(ros_probe, Path, 'waypoints')
    pheromone_inbox = Inbox(ros_probe, OccupancyGrid, 'planner/pheromone')
    client = start_planner(graph, ros_probe)
    parameters = ros_probe.node.create_client(SetParameters, 'planner/set_parameters')

    # /map is the un-inflated default scenario (5 obstacles, seed 1), latched
    ros_probe.wait_for(lambda: map_inbox.count() > 0, 30.0, '/map')
    scenario = thesis_scenario(5, 1)
    published = map_inbox.last()
    assert (published.info.width, published.info.height, published.info.resolution) == (20, 20, 1.0)
    assert (published.info.origin.position.x, published.info.origin.position.y) == (0.5, 0.5)
    assert published.header.frame_id == 'map'
    np.testing.assert_array_equal(np.array(published.data).reshape(20, 20), scenario.occupancy.data)

    grid = PlanningGrid(scenario.occupancy, robot_radius=0.4)
    optimal = astar.plan(grid, (0, 0), (19, 19)).length
    answers = {}
    for planner in ('', 'aco', 'aco_thesis', 'astar'):
        response = answers[planner] = ros_probe.call(client, request(planner=planner, seed=3))
        assert response.error_code == codes.NONE, response.error_msg
        points = positions(response.path)
        assert points[0] == (1.0, 1.0) and points[-1] == (20.0, 20.0)
        assert response.path.header.frame_id == 'map'
        assert response.length == pytest.approx(polyline(points), rel=1e-9)
        assert response.raw_length >= optimal - 1e-9 and response.length <= response.raw_length
        assert response.iterations > 0
        if planner == 'astar':
            assert response.raw_length == pytest.approx(optimal, abs=1e-9)
        ros_probe.wait_for(lambda points=points: plan_inbox.count() > 0 and
                           positions(plan_inbox.last()) == points, 30.0, '/plan of this request')
    # '' is the default planner, aco: the same seed gives the same plan
    assert positions(answers[''].path) == positions(answers['aco'].path)
    assert answers[''].raw_length == answers['aco'].raw_length
    ros_probe.wait_for(lambda: pheromone_inbox.count() > 0, 30.0, '/planner/pheromone')
    pheromone = np.array(pheromone_inbox.last().data)
    assert pheromone.min() >= 0 and pheromone.max() == 100
    assert waypoints_inbox.count() == 0  # no request asked for waypoints yet

    sent = ros_probe.call(client, request(planner='astar', send_waypoints=True))
    ros_probe.wait_for(lambda: waypoints_inbox.count() == 1, 30.0, '/waypoints')
    assert positions(waypoints_inbox.last()) == positions(sent.path)

    occupied = tuple(float(v) + 1.0 for v in np.argwhere(scenario.occupancy.data.T == OCCUPIED)[0])
    wall = np.zeros((10, 10), dtype=bool)
    wall[5, :] = True
    short = map_message(np.zeros((4, 4), dtype=bool))
    short.data = short.data[:-1]
    zero_resolution = map_message(np.zeros((4, 4), dtype=bool), resolution=0.0)
    nan_resolution = map_message(np.zeros((4, 4), dtype=bool), resolution=math.nan)
    huge = map_message(np.zeros((1, 1), dtype=bool))
    huge.info.width, huge.info.height, huge.data = 5000, 4000, []
    nan_origin = map_message(np.zeros((4, 4), dtype=bool), origin=(math.nan, 0.0))
    rotated = map_message(np.zeros((4, 4), dtype=bool))
    rotated.info.origin.orientation.z, rotated.info.origin.orientation.w = 0.1, math.sqrt(0.99)
    bad_values = map_message(np.zeros((4, 4), dtype=bool))
    bad_values.data[5] = 101
    no_height = map_message(np.zeros((4, 4), dtype=bool))
    no_height.info.height, no_height.data = 0, []
    cases = [
        (request(planner='bogus'), codes.INVALID_PLANNER, "unknown planner 'bogus'"),
        (request(start=(0.0, 0.0)), codes.START_OUTSIDE_MAP, 'start (0.000, 0.000) m is outside'),
        (request(start=(math.nan, 2.0)), codes.START_OUTSIDE_MAP, 'not a finite position'),
        (request(goal=(25.0, 3.0)), codes.GOAL_OUTSIDE_MAP, 'goal (25.000, 3.000) m is outside'),
        (request(goal=(3.0, math.inf)), codes.GOAL_OUTSIDE_MAP, 'not a finite position'),
        (request(start=occupied), codes.START_OCCUPIED, 'which is an obstacle'),
        (request(goal=occupied), codes.GOAL_OCCUPIED, 'which is an obstacle'),
        (request(start=(0.5, 0.5), goal=(9.5, 9.5), grid_message=map_message(wall)),
         codes.NO_VALID_PATH, 'is not connected'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=short), codes.INVALID_MAP,
         'map data has 15 values but width x height is 4 x 4 = 16'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=zero_resolution),
         codes.INVALID_MAP, 'resolution must be a finite number > 0'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=nan_resolution),
         codes.INVALID_MAP, 'resolution must be a finite number > 0'),
        (request(grid_message=huge), codes.INVALID_MAP, 'exceeds max_cells=16000000'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=nan_origin), codes.INVALID_MAP,
         'map origin must be finite'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=rotated), codes.INVALID_MAP,
         'rotated map origins are not supported'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=bad_values), codes.INVALID_MAP,
         'map values must be -1 (unknown) or 0..100'),
        (request(start=(0.5, 0.5), goal=(3.5, 3.5), grid_message=no_height), codes.INVALID_MAP,
         'map width and height must be > 0'),
        (request(goal=(math.nan, math.nan)), codes.GOAL_OUTSIDE_MAP, 'not a finite position'),
        (request(use_start=False), codes.UNKNOWN, 'no odometry has arrived on /odom'),
        (request(frame='base_link'), codes.START_OUTSIDE_MAP, "frame 'base_link'"),
    ]
    for bad, code, message in cases:
        response = ros_probe.call(client, bad)
        assert (response.error_code, message in response.error_msg) == (code, True), \
            response.error_msg
        assert len(response.path.poses) == 0

    # parameters: bad values are rejected with the reason, good ones take effect
    rejected = set_parameter(ros_probe, parameters, 'aco.rho', 1.0)
    assert not rejected.successful and 'rho must be in (0, 1)' in rejected.reason
    rejected = set_parameter(ros_probe, parameters, 'default_planner', 'dijkstra')
    assert not rejected.successful and rejected.reason == ("default_planner 'dijkstra' is not "
                                                           'one of: aco, aco_thesis, astar')
    rejected = set_parameter(ros_probe, parameters, 'map_yaml', '/nonexistent/map.yaml')
    assert not rejected.successful and 'does not exist' in rejected.reason
    rejected = set_parameter(ros_probe, parameters, 'max_cells', 399)  # the own map has 400
    assert not rejected.successful and 'exceeds max_cells=399' in rejected.reason
    # scattered obstacles: a forced neighbour at almost every cell, so even A* with jump
    # points expands about 16,000 cells (a few ms) before it reaches the far corner
    maze = np.random.default_rng(3).random((300, 300)) < 0.3
    maze[0, 0] = maze[299, 299] = False
    maze_request = request(start=(0.5, 0.5), goal=(299.5, 299.5), planner='astar',
                           grid_message=map_message(maze))
    solved = ros_probe.call(client, maze_request)  # the map is prepared once, then kept
    assert solved.error_code == codes.NONE, solved.error_msg
    assert set_parameter(ros_probe, parameters, 'max_planning_time', 0.001).successful
    timed_out = ros_probe.call(client, maze_request)
    assert timed_out.error_code == codes.TIMEOUT, timed_out.error_msg
    assert 'A* ran out of time' in timed_out.error_msg
    # a map the planner has not seen is prepared within the request's budget too
    big = map_message(np.zeros((1000, 1000), dtype=bool))
    unprepared = ros_probe.call(client, request(start=(0.5, 0.5), goal=(9.5, 9.5),
                                                grid_message=big))
    assert unprepared.error_code == codes.TIMEOUT, unprepared.error_msg
    assert "preparing the request's map (1000 x 1000 cells) did not fit in " \
        'max_planning_time=0.001 s' in unprepared.error_msg
    assert set_parameter(ros_probe, parameters, 'max_planning_time', 5.0).successful

    maps_before = map_inbox.count()
    assert set_parameter(ros_probe, parameters, 'obstacles', 3).successful
    ros_probe.wait_for(lambda: map_inbox.count() > maps_before, 30.0, 'the new /map')
    np.testing.assert_array_equal(np.array(map_inbox.last().data).reshape(20, 20),
                                  thesis_scenario(3, 1).occupancy.data)

    still_serving = ros_probe.call(client, request())
    assert still_serving.error_code == codes.NONE, still_serving.error_msg
    assert graph.dead() == []


def test_twenty_concurrent_clients(graph, ros_probe) -> None:
    from wmr_msgs.srv import PlanPath

    start_planner(graph, ros_probe)
    scenario = thesis_scenario(5, 1)
    grid = PlanningGrid(scenario.occupancy, robot_radius=0.4)
    rng = np.random.default_rng(20)
    free = [tuple(c) for c in np.argwhere(~grid.blocked.T) if grid.connected((0, 0), tuple(c))]
    goals = [free[i] for i in rng.choice(len(free), 20, replace=False)]
    clients = [ros_probe.node.create_client(PlanPath, 'plan_path') for _ in goals]
    for client in clients:
        assert client.wait_for_service(timeout_sec=30.0)
        # One answered request per client first: wait_for_service can report a server whose
        # response writer has not yet matched this client's reader (DDS discovery is
        # asymmetric), and a response sent then is lost. After this, every reply path exists,
        # so the burst below tests the server: all 20 in flight at once, none lost.
        # (the warm-up itself re-sends a request whose response was lost that way).
        for _attempt in range(10):
            future = client.call_async(request(goal=(1.0, 1.0), planner='astar'))
            try:
                ros_probe.wait_for(future.done, 5.0, 'a warm-up response')
                break
            except AssertionError:
                client.remove_pending_request(future)
        assert future.done() and future.result().error_code == PlanPath.Response.NONE
    planners = ['aco', 'astar', 'aco_thesis', '']
    futures = [client.call_async(request(goal=grid.cell_to_world(goal),
                                         planner=planners[k % 4], seed=k))
               for k, (client, goal) in enumerate(zip(clients, goals))]
    ros_probe.wait_for(lambda: all(f.done() for f in futures), 120.0, 'all 20 responses')
    for k, (future, goal) in enumerate(zip(futures, goals)):
        response = future.result()
        assert response.error_code == PlanPath.Response.NONE, response.error_msg
        points = positions(response.path)
        assert points[0] == (1.0, 1.0) and points[-1] == grid.cell_to_world(goal)
        optimal = astar.plan(grid, (0, 0), goal).length
        assert response.raw_length >= optimal - 1e-9
        if planners[k % 4] == 'astar':
            assert response.raw_length == pytest.approx(optimal, abs=1e-9)
        elif planners[k % 4] in ('aco', ''):
            assert response.raw_length <= 1.03 * optimal
    assert graph.dead() == []


def write_map(tmp_path: Path) -> Path:
    """A 40 x 20 map of 0.1 m cells with a wall, written as Nav2 map_server files."""
    rows = np.full((20, 40), 254, dtype=np.uint8)
    rows[0:15, 20] = 0  # a wall from the top, a gap at the bottom
    header = b'P5\n40 20\n255\n'
    (tmp_path / 'wall.pgm').write_bytes(header + rows.tobytes())
    yaml_path = tmp_path / 'wall.yaml'
    yaml_path.write_text('image: wall.pgm\nresolution: 0.1\norigin: [-1.0, -1.0, 0.0]\n'
                         'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n')
    return yaml_path


def test_map_file_and_odometry_start(graph, ros_probe, tmp_path: Path) -> None:
    from nav_msgs.msg import Odometry

    from wmr_msgs.srv import PlanPath

    client = start_planner(graph, ros_probe, map_yaml=str(write_map(tmp_path)),
                           robot_radius=0.05, default_planner='astar')
    odometry = ros_probe.node.create_publisher(Odometry, 'odom', 10)
    message = Odometry()
    message.header.frame_id = 'odom'
    message.pose.pose.position.x, message.pose.pose.position.y = -0.75, 0.75

    def answered():
        odometry.publish(message)
        response = ros_probe.call(client, request(goal=(2.85, 0.75), use_start=False))
        return response if response.error_code == PlanPath.Response.NONE else None

    ros_probe.wait_for(lambda: answered() is not None, 60.0, 'a plan from /odom')
    response = answered()
    points = positions(response.path)
    assert points[0] == (-0.75, 0.75) and points[-1] == (2.85, 0.75)
    # the wall at x in [1.0, 1.1] m spans y from -0.5 m up: the plan passes below it
    assert min(y for _, y in points) < -0.5
    grid = PlanningGrid(load_map_yaml(tmp_path / 'wall.yaml'), robot_radius=0.05)
    expected = astar.plan(grid, grid.world_to_cell(-0.75, 0.75), grid.world_to_cell(2.85, 0.75))
    assert response.raw_length == pytest.approx(expected.length, abs=1e-9)


def test_bad_map_file_keeps_serving_and_bad_parameters_exit(graph, ros_probe) -> None:
    from wmr_msgs.srv import PlanPath

    client = start_planner(graph, ros_probe, map_yaml='/nonexistent/map.yaml')
    own = ros_probe.call(client, request())
    assert own.error_code == PlanPath.Response.INVALID_MAP
    assert 'no map of its own' in own.error_msg and 'does not exist' in own.error_msg
    given = ros_probe.call(client, request(start=(0.5, 0.5), goal=(3.5, 2.5),
                                           grid_message=map_message(np.zeros((4, 4), dtype=bool))))
    assert given.error_code == PlanPath.Response.NONE, given.error_msg
    assert positions(given.path) == [(0.5, 0.5), (3.5, 2.5)]

    bad = graph.start('wmr_planner', 'planner', name='planner_bad_parameters',
                      parameters={'aco.rho': 1.0})
    ros_probe.wait_for(lambda: not bad.alive(), 60.0, 'the planner with bad parameters to exit')
    assert bad.returncode == 2  # as every wmr node: a bad start-up value is exit 2, one line
    assert 'cannot start: invalid ACO parameter: rho must be in (0, 1)' in bad.output()
    assert 'Traceback' not in bad.output()


def test_readme_request_example_prints_what_the_readme_says(graph, ros_probe) -> None:
    import re
    import subprocess
    import sys

    from conftest import REPO_ROOT

    readme = (REPO_ROOT / 'README.md').read_text()
    section = readme[readme.index('## Planning (wmr_planner)'):]
    section = section[:section.index('\n## ', 1)]
    code = re.search(r'```python\n(.*?)```', section, flags=re.DOTALL).group(1)
    claimed = re.search(r'prints `([^`]*)`', section).group(1)
    start_planner(graph, ros_probe)
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, env=graph.env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == claimed
