"""Recording a short real run: motors, robot, controller and planner, each its own process.

The real graph publishes every mission topic (latched map, plan, waypoints and pheromone from
the planner; clock, odometry, wheel speeds and joint states from the simulator; commands and
state from the controller). The recorded bag must hold them all, open in the independent
readers, and give a report that agrees with what the planner answered.
"""

from __future__ import annotations

import json
import math
import threading

import pytest

from wmr_msgs.msg import ControllerState
from wmr_msgs.srv import PlanPath

from support.bags import check_independent_readers
from support.ros import wait_for_output

pytestmark = pytest.mark.graph

START, GOAL = (1.0, 1.0), (20.0, 20.0)  # [m] the thesis scenario's corners
MISSION_TOPICS = {'/clock', '/odom', '/wheel_speeds', '/joint_states', '/wheel_cmd',
                  '/controller/state', '/map', '/plan', '/waypoints', '/planner/pheromone'}


def start_mission_graph(graph, bag):
    sim = {'use_sim_time': True}
    graph.start('wmr_sim', 'record', name='record', parameters=dict(sim, output=str(bag)))
    graph.start('wmr_sim', 'motor', name='motor_left', parameters=dict(sim, side='left'))
    graph.start('wmr_sim', 'motor', name='motor_right', parameters=dict(sim, side='right'))
    graph.start('wmr_sim', 'robot', name='robot', parameters={
        'x': START[0], 'y': START[1], 'theta': math.pi / 4, 'real_time_factor': 4.0})
    graph.start('wmr_control', 'controller', name='controller', parameters=sim)
    graph.start('wmr_planner', 'planner', name='planner', parameters=sim)


def plan_request() -> PlanPath.Request:
    request = PlanPath.Request()
    request.use_start = True
    for pose, (x, y) in ((request.start, START), (request.goal, GOAL)):
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.w = 1.0
    request.planner_id = 'aco'
    request.seed = 1
    request.send_waypoints = True
    return request


def test_a_real_run_is_recorded_completely(graph, ros_probe, tmp_path):
    from wmr_sim.bag import BagReader
    from wmr_sim.report import write_report

    bag = tmp_path / 'bag'
    start_mission_graph(graph, bag)
    reached = threading.Event()

    def state_callback(message: ControllerState) -> None:
        if message.goal_reached and message.waypoint_count > 0:
            reached.set()

    ros_probe.node.create_subscription(ControllerState, '/controller/state', state_callback, 10)
    ros_probe.wait_for_nodes(['record', 'motor_left', 'motor_right', 'robot', 'controller',
                              'planner'], timeout=60.0)
    client = ros_probe.node.create_client(PlanPath, '/plan_path')
    response = ros_probe.call(client, plan_request(), timeout=120.0)
    assert response.error_code == PlanPath.Response.NONE, response.error_msg
    ros_probe.wait_for(reached.is_set, 180.0, 'the robot to reach the goal')
    recorder = next(p for p in graph.processes if p.label == 'record')
    wait_for_output(ros_probe, recorder, "subscribed to '/wheel_cmd'")
    assert recorder.stop(timeout=30.0) == 0, recorder.output()

    reader = BagReader(bag)
    assert reader.recovered == []
    counts = {name: topic.message_count for name, topic in reader.topics.items()}
    assert MISSION_TOPICS <= {name for name, count in counts.items() if count > 0}, counts

    check_independent_readers(bag, {t: counts[t] for t in MISSION_TOPICS})

    summary = write_report(bag, tmp_path / 'report')
    assert summary['goal_reached'] and summary['reach_time'] > 0.0
    assert summary['plan_length'] == pytest.approx(response.length, rel=1e-6)  # the planner's
    straight = math.dist(START, GOAL)
    assert straight <= summary['distance_travelled'] <= 1.5 * summary['plan_length']
    assert summary['min_clearance'] is not None and summary['min_clearance'] > 0.0
    assert summary['final_distance_to_goal'] < 0.5
    assert len(summary['plots']) == 5  # with the planner's pheromone map
    assert json.loads((tmp_path / 'report' / 'summary.json').read_text())['plots'] == \
        summary['plots']
