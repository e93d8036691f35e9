"""The report of a dynamic run: every replanned path and the obstacles' tracks (issue 12).

A small bag written here holds two plans (a replan at 3 s); the scenario has an obstacle that
walks while the robot drives, one that appears after the run and a static one. Expected tracks
are the scenario's straight segments written out here.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
from conftest import REPO_ROOT
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from wmr_sim.bag import BagWriter
from wmr_sim.report import dynamic_clearance, dynamic_summary, read_mission, write_report
from wmr_sim.report_plots import trajectory_figure
from wmr_sim.scenario import ScenarioError, load_scenario

from support.bags import EPOCH, LATCHED, path, write_synthetic_mission

pytestmark = pytest.mark.unit

FIRST = [(0.0, 0.0), (10.0, 0.0)]
SECOND = [(4.0, 0.0), (6.0, 2.0), (10.0, 0.0)]
SCENARIO = """obstacles:
  - radius: 0.5
    path: [[1.0, 5.0, -3.0], [5.0, 5.0, 1.0]]
  - radius: 0.4
    appear: 50.0
    path: [[0.0, 2.0, 2.0]]
  - radius: 0.3
    vanish: 2.0
    path: [[0.0, 8.0, -1.0]]
"""


def write_replanned_run(directory):
    writer = BagWriter(directory)
    for topic, kind in (('/clock', 'rosgraph_msgs/msg/Clock'), ('/odom', 'nav_msgs/msg/Odometry'),
                        ('/plan', 'nav_msgs/msg/Path'), ('/waypoints', 'nav_msgs/msg/Path')):
        writer.add_topic(topic, kind, offered_qos_profiles=LATCHED if 'clock' not in topic
                         and 'odom' not in topic else [])
    for k in range(61):  # 6 s at 10 Hz along y = 0
        t = k / 10
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(k * 100_000_000, 10**9)
        writer.write('/clock', serialize_message(clock), EPOCH + round(t * 1e9))
        odom = Odometry()
        odom.header.stamp = clock.clock
        odom.pose.pose.position.x = 1.5 * t
        odom.pose.pose.orientation.w = 1.0
        writer.write('/odom', serialize_message(odom), EPOCH + round(t * 1e9))
        for when, points in ((0.05, FIRST), (3.05, SECOND)):
            if abs(t - when) < 0.051 and t >= when:
                for topic in ('/plan', '/waypoints'):
                    writer.write(topic, serialize_message(path(points)),
                                 EPOCH + round(when * 1e9))
    writer.close()
    return directory


def test_every_plan_is_read_with_its_time(tmp_path) -> None:
    data = read_mission(write_replanned_run(tmp_path / 'bag'))
    assert [t for t, _ in data.waypoint_paths] == pytest.approx([0.05, 3.05], abs=1e-6)
    assert [p.tolist() for _, p in data.plans] == [list(map(list, FIRST)),
                                                   list(map(list, SECOND))]
    assert data.waypoints.tolist() == list(map(list, SECOND))  # the last, as before


def test_the_trajectory_draws_earlier_plans_and_the_obstacles_tracks(tmp_path) -> None:
    data = read_mission(write_replanned_run(tmp_path / 'bag'))
    (tmp_path / 'scenario.yaml').write_text(SCENARIO)
    data.scenario = load_scenario(tmp_path / 'scenario.yaml')
    axes = trajectory_figure(data).axes[0]
    labels = [text.get_text() for text in axes.get_legend().texts]
    assert 'earlier plans (1)' in labels and 'dynamic obstacle' in labels
    earlier = [line for line in axes.lines if line.get_label() == 'earlier plans (1)']
    assert np.column_stack(earlier[0].get_data()).tolist() == list(map(list, FIRST))
    # obstacle 0 walks from (5, -3) at 1 s to (5, 1) at 5 s; the run ends at 6 s: the whole
    # walk; obstacle 2 stands at (8, -1) until 2 s; obstacle 1 appears after the run: absent
    tracks = [np.column_stack(line.get_data()) for line in axes.lines
              if line.get_color() == 'tab:brown']
    assert len(tracks) == 2
    assert tracks[0][[0, -1]].tolist() == [[5.0, -3.0], [5.0, 1.0]]
    assert tracks[1][[0, -1]].tolist() == [[8.0, -1.0], [8.0, -1.0]]
    circles = [(p.center, p.radius, p.get_linestyle()) for p in axes.patches
               if hasattr(p, 'radius')]
    assert len(circles) == 4  # where each appeared (dotted) and where it was last
    assert circles[0][0] == pytest.approx((5.0, -3.0)) and circles[0][1] == 0.5
    assert circles[1][0] == pytest.approx((5.0, 1.0))
    assert all(not math.isclose(c[0][0], 2.0) for c in circles)


def test_a_static_run_draws_what_it_drew_before(tmp_path) -> None:
    data = read_mission(write_synthetic_mission(tmp_path / 'bag'))
    labels = [t.get_text() for t in trajectory_figure(data).axes[0].get_legend().texts]
    assert labels == ['obstacle (/map)', 'plan (/plan)', 'waypoints (driven plan)',
                      'robot (/odom)', 'start', 'goal']


def test_write_report_takes_the_scenario_and_refuses_a_bad_one(tmp_path) -> None:
    bag = write_replanned_run(tmp_path / 'bag')
    (tmp_path / 'scenario.yaml').write_text(SCENARIO)
    summary = write_report(bag, tmp_path / 'report', scenario=tmp_path / 'scenario.yaml')
    assert 'trajectory.png' in summary['plots']
    (tmp_path / 'bad.yaml').write_text('obstacles:\n  - radius: 0\n    path: [[0, 1, 1]]\n')
    with pytest.raises(ScenarioError, match=r'bad\.yaml.*obstacles\[0\]'):
        write_report(bag, tmp_path / 'report', scenario=tmp_path / 'bad.yaml')


def test_the_script_refuses_a_bad_scenario_in_one_line(tmp_path, capsys) -> None:
    spec = importlib.util.spec_from_file_location('report_script',
                                                  REPO_ROOT / 'scripts' / 'report.py')
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    bag = write_replanned_run(tmp_path / 'bag')
    (tmp_path / 'bad.yaml').write_text('obstacles: 3\n')
    assert script.main([str(bag), '--scenario', str(tmp_path / 'bad.yaml')]) == 2
    error = capsys.readouterr().err
    assert error.startswith('report: error: ') and error.count('\n') == 1
    assert 'bad.yaml' in error


def test_the_dynamic_clearance_is_the_independent_checkers(tmp_path) -> None:
    from support.dynamic_truth import clearances

    data = read_mission(write_replanned_run(tmp_path / 'bag'))
    (tmp_path / 'scenario.yaml').write_text(SCENARIO)
    data.scenario = load_scenario(tmp_path / 'scenario.yaml')
    truth = clearances(data.odom_t, data.odom_xy, tmp_path / 'scenario.yaml')
    assert dynamic_clearance(data) == pytest.approx(truth.dynamic_min, abs=1e-12)
    # by hand: the robot at (1.5 t, 0) meets obstacle 0 at (5, t - 4) for t in [1, 5]:
    # nearest at t = 3.4 or so, below 1 m; obstacle 2 (8, -1) until 2 s is farther
    assert 0.0 < truth.dynamic_min < 1.0
    summary = dynamic_summary(data)
    assert summary['collisions'] == 0 and summary['replans'] == 0
    assert summary['replanning_time'] is None and summary['stops'] is None


def test_contacts_and_replans_are_counted_from_the_bag(tmp_path) -> None:
    from wmr_msgs.msg import Contact, ReplanEvent

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/world/contacts', 'wmr_msgs/msg/Contact')
    writer.add_topic('/planner/replans', 'wmr_msgs/msg/ReplanEvent')
    contact = Contact(kind=Contact.DYNAMIC, obstacle=2, count=1)
    contact.header.stamp.sec = 3
    writer.write('/world/contacts', serialize_message(contact), EPOCH + 3 * 10**9)
    for k, (reason, ok, seconds) in enumerate([('blocked', True, 0.02), ('period', True, 0.01),
                                               ('blocked', False, 0.5), ('period', True, 0.04)]):
        event = ReplanEvent(reason=reason, succeeded=ok, planning_time=seconds)
        event.header.stamp.sec = k + 1
        writer.write('/planner/replans', serialize_message(event), EPOCH + (k + 1) * 10**9)
    writer.close()
    summary = dynamic_summary(read_mission(tmp_path / 'bag'))
    assert summary['collisions'] == 1
    assert summary['contacts'] == [{'time': 3.0, 'kind': 'dynamic', 'obstacle': 2}]
    assert (summary['replans'], summary['replan_attempts']) == (3, 4)
    assert summary['replan_reasons'] == {'blocked': 2, 'period': 2}
    assert summary['replanning_time'] == pytest.approx({'median': 0.02, 'max': 0.04})
