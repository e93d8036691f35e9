"""test/support/dynamic_truth.py, the independent checker for the dynamic graph tests, on
tracks whose closest approaches are worked out by hand."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from support.dynamic_truth import clearances, read_obstacles

pytestmark = pytest.mark.unit


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / 'scenario.yaml'
    path.write_text(textwrap.dedent("""\
        obstacles:
          - radius: 0.5              # static at (5, 2), from t = 2 s on
            appear: 2.0
            path: [[0.0, 5.0, 2.0]]
          - radius: 0.25             # moves from (0, 4) to (10, 4) over 10 s, gone at 8 s
            vanish: 8.0
            path: [[0.0, 0.0, 4.0], [10.0, 10.0, 4.0]]
          - radius: 1.0              # never live while the robot is recorded
            appear: 100.0
            path: [[0.0, 1.0, 1.0]]
        """))
    return path


def test_defaults_are_filled_in(scenario):
    first, second, _third = read_obstacles(scenario)
    assert (first['appear'], first['vanish']) == (2.0, math.inf)
    assert (second['appear'], second['vanish']) == (0.0, 8.0)


def test_closest_approaches_by_hand(scenario):
    # the robot drives along y = 1 from x = 0 to 10 at 1 m/s, sampled every 0.5 s
    times = np.arange(0.0, 10.01, 0.5)
    positions = np.column_stack((times, np.ones_like(times)))
    blocked = np.zeros((6, 12), dtype=bool)
    blocked[3, 7] = True  # the square [7, 8] x [3, 4] (1 m cells, origin (0, 0))
    truth = clearances(times, positions, scenario, blocked, 1.0, (0.0, 0.0))
    # static: from y = 1 to the square's bottom edge y = 3 while 7 <= x <= 8: 2 m, first at t=7
    assert truth.static.distance == pytest.approx(2.0)
    assert truth.static.time == pytest.approx(7.0)
    # obstacle 0: centre (5, 2), radius 0.5; the robot passes (5, 1) at t = 5: 1 - 0.5
    assert truth.dynamic[0].distance == pytest.approx(0.5)
    assert (truth.dynamic[0].time, truth.dynamic[0].x) == (5.0, 5.0)
    # obstacle 1: moves along y = 4 at the robot's speed, straight above it: 3 - 0.25,
    # at every time until it vanishes at 8 s: the first sample is the one reported
    assert truth.dynamic[1].distance == pytest.approx(2.75)
    assert truth.dynamic[1].time == 0.0
    assert 2 not in truth.dynamic  # appears at 100 s
    assert truth.dynamic_min == pytest.approx(0.5)
    # between samples: the robot moves 0.5 m, the fastest obstacle 0.5 m: 0.25 + 0.25
    assert truth.sampling_slack == pytest.approx(0.5)
    assert truth.touched(robot_radius=0.3) == []
    assert truth.touched(robot_radius=0.6) == ['obstacles[0]']


def test_a_disc_that_appears_late_is_measured_only_while_live(scenario):
    # the robot parks at (5, 2.4), inside obstacle 0's disc, but leaves before it appears
    times = np.array([0.0, 1.0, 1.9, 2.5])
    positions = np.array([[5.0, 2.4], [5.0, 2.4], [5.0, 2.4], [5.0, 5.0]])
    truth = clearances(times, positions, scenario)
    assert truth.static is None
    assert truth.dynamic[0].distance == pytest.approx(3.0 - 0.5)  # only t = 2.5 counts
    # inside a disc the distance is negative: at t = 2 the robot would be 0.1 m inside
    inside = clearances([2.0], [[5.0, 2.4]], scenario)
    assert inside.dynamic[0].distance == pytest.approx(-0.1)
    assert inside.touched(0.3) == ['obstacles[0]']
