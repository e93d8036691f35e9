"""wmr_control.collision_monitor: zones, actions and hysteresis with points placed by hand.

Defaults: robot_radius 0.3 m, stop_distance 0.3 m, slowdown_distance 1.0 m, zone_margin
0.05 m, speed_horizon 0.2 s, so at forward speed V the stop zone reaches 0.6 + 0.2 |V| m
ahead, the slowdown zone 1.3 + 0.2 |V| m, both 0.35 m to each side.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from wmr_control.collision_monitor import Action, CollisionMonitor, CollisionMonitorParams
from wmr_control.wheels import WheelSpeeds

AHEAD = WheelSpeeds(1.0, 1.0)  # V = 1 m/s straight on


def wall_at(x: float, ys=(-0.15, -0.05, 0.05, 0.15)) -> np.ndarray:
    """Four points across the robot's path at x [m] (base_link)."""
    return np.array([[x, y] for y in ys])


def monitor_with(points, stamp: float = 0.0, **params) -> CollisionMonitor:
    monitor = CollisionMonitor(CollisionMonitorParams(**params))
    monitor.scan_received(points, stamp)
    return monitor


@pytest.mark.unit
def test_a_clear_path_passes_the_command_unchanged():
    step = monitor_with(np.zeros((0, 2))).filter(AHEAD, 0.0)
    assert (step.command, step.action, step.reason) == (AHEAD, Action.NONE, 'clear')


@pytest.mark.unit
def test_points_in_the_stop_zone_stop_the_robot_but_let_it_turn():
    monitor = monitor_with(wall_at(0.5))  # stop zone at V = 1: 0.8 m
    step = monitor.filter(AHEAD, 0.0)
    assert (step.action, step.reason, step.stop_points) == (Action.STOP, 'stop zone', 4)
    assert step.command == (0.0, 0.0)
    # V = 1, W = 0.2: the forward part goes, the turn stays
    step = monitor.filter(WheelSpeeds(0.8, 1.2), 0.0)
    assert step.action is Action.STOP and step.command == pytest.approx((-0.2, 0.2))


@pytest.mark.unit
def test_fewer_than_min_points_do_nothing():
    step = monitor_with(wall_at(0.5, ys=(-0.1, 0.0, 0.1))).filter(AHEAD, 0.0)
    assert (step.action, step.stop_points, step.slowdown_points) == (Action.NONE, 3, 3)
    step = monitor_with(wall_at(0.5, ys=(-0.1, 0.0, 0.1)), min_points=3).filter(AHEAD, 0.0)
    assert step.action is Action.STOP


@pytest.mark.unit
def test_points_in_the_slowdown_zone_scale_both_wheels():
    monitor = monitor_with(wall_at(1.0))  # beyond 0.8 m, within 1.5 m
    step = monitor.filter(WheelSpeeds(1.0, 2.0), 0.0)
    assert (step.action, step.stop_points, step.slowdown_points) == (Action.SLOWDOWN, 0, 4)
    assert step.command == pytest.approx((0.3, 0.6))  # ratio 0.3: the same curvature
    assert monitor_with(wall_at(1.6)).filter(AHEAD, 0.0).action is Action.NONE  # past 1.5 m


@pytest.mark.unit
def test_zone_edges_sideways():
    inside = np.array([[0.5, y] for y in (0.34, 0.345, -0.34, -0.345)])
    outside = inside * [1.0, 1.03]  # |y| >= 0.35 + a little
    assert monitor_with(inside).filter(AHEAD, 0.0).action is Action.STOP
    assert monitor_with(outside).filter(AHEAD, 0.0).action is Action.NONE


@pytest.mark.unit
def test_zones_point_the_way_the_robot_drives():
    behind = wall_at(-0.5)
    assert monitor_with(behind).filter(AHEAD, 0.0).action is Action.NONE
    backing = monitor_with(behind).filter(WheelSpeeds(-1.0, -1.0), 0.0)
    assert backing.action is Action.STOP and backing.command == (0.0, 0.0)


@pytest.mark.unit
def test_zones_grow_with_speed():
    # a wall 0.9 m ahead: stop zone 0.8 m at 1 m/s, 1.0 m at 2 m/s
    assert monitor_with(wall_at(0.9)).filter(AHEAD, 0.0).action is Action.SLOWDOWN
    assert monitor_with(wall_at(0.9)).filter(WheelSpeeds(2.0, 2.0), 0.0).action is Action.STOP
    monitor = CollisionMonitor()
    assert monitor.zone_length(0.3, -2.0) == pytest.approx(1.0)


@pytest.mark.unit
def test_turning_on_the_spot_is_never_stopped():
    monitor = monitor_with(wall_at(0.2))
    step = monitor.filter(WheelSpeeds(-1.0, 1.0), 0.0)
    assert (step.action, step.reason, step.command) == (Action.NONE, 'turning in place',
                                                        (-1.0, 1.0))


@pytest.mark.unit
def test_an_action_holds_until_its_zone_has_been_clear_for_release_time():
    monitor = monitor_with(wall_at(0.5))
    assert monitor.filter(AHEAD, 0.0).action is Action.STOP
    monitor.scan_received(np.zeros((0, 2)), 0.1)  # the obstacle has gone
    for now in (0.1, 0.3, 0.49):
        step = monitor.filter(AHEAD, now)
        assert (step.action, step.reason) == (Action.STOP, 'held'), now
    assert monitor.filter(AHEAD, 0.5).action is Action.NONE  # clear for 0.5 s since t = 0
    # an obstacle flickering in and out of the zone every scan holds one stop, no chatter
    actions = []
    for k in range(20):
        now = 1.0 + 0.1 * k
        monitor.scan_received(wall_at(0.5) if k % 2 == 0 else np.zeros((0, 2)), now)
        actions.append(monitor.filter(AHEAD, now + 0.05).action)
    assert set(actions) == {Action.STOP}
    assert monitor.stops == 2  # the first one, and this one


@pytest.mark.unit
def test_a_slowdown_holds_and_then_releases():
    monitor = monitor_with(wall_at(1.0))
    assert monitor.filter(AHEAD, 0.0).action is Action.SLOWDOWN
    monitor.scan_received(np.zeros((0, 2)), 0.2)
    assert monitor.filter(AHEAD, 0.4).action is Action.SLOWDOWN
    assert monitor.filter(AHEAD, 0.6).action is Action.NONE


@pytest.mark.unit
def test_backing_away_is_allowed_while_the_stop_ahead_holds():
    monitor = monitor_with(wall_at(0.5))
    assert monitor.filter(AHEAD, 0.0).action is Action.STOP
    step = monitor.filter(WheelSpeeds(-0.5, -0.5), 0.1)
    assert step.action is Action.NONE and step.command == (-0.5, -0.5)
    assert monitor.filter(AHEAD, 0.2).action is Action.STOP  # ahead is still held


@pytest.mark.unit
def test_release_drops_the_held_action_for_a_new_plan():
    monitor = monitor_with(wall_at(0.5))
    monitor.filter(AHEAD, 0.0)
    monitor.scan_received(np.zeros((0, 2)), 0.1)
    monitor.release()
    assert monitor.filter(AHEAD, 0.15).action is Action.NONE
    monitor.scan_received(wall_at(0.5), 0.2)  # still there: stops again at once
    monitor.release()
    assert monitor.filter(AHEAD, 0.25).action is Action.STOP


@pytest.mark.unit
def test_no_scan_or_a_stale_scan_stops_the_robot_without_counting_a_stop():
    monitor = CollisionMonitor()
    step = monitor.filter(AHEAD, 0.0)
    assert (step.action, step.reason, step.command) == (Action.STOP, 'no scan', (0.0, 0.0))
    monitor.scan_received(np.zeros((0, 2)), 2.0)
    assert monitor.filter(AHEAD, 3.0).action is Action.NONE  # 1.0 s old: still fresh
    assert monitor.filter(AHEAD, 3.01).reason == 'no scan'
    assert monitor.stops == 0


@pytest.mark.unit
def test_stops_are_counted_once_each_and_turning_in_between_does_not_end_one():
    monitor = monitor_with(wall_at(0.5))
    monitor.filter(AHEAD, 0.0)
    monitor.filter(WheelSpeeds(-1.0, 1.0), 0.05)  # the law turns on the spot
    monitor.filter(AHEAD, 0.1)
    assert monitor.stops == 1
    monitor.scan_received(np.zeros((0, 2)), 0.2)
    assert monitor.filter(AHEAD, 0.7).action is Action.NONE
    monitor.scan_received(wall_at(0.4), 0.8)
    assert monitor.filter(AHEAD, 0.8).action is Action.STOP
    assert monitor.stops == 2


@pytest.mark.parametrize('kwargs,match', [
    ({'robot_radius': 0.0}, 'robot_radius must be > 0'),
    ({'stop_distance': -0.1}, 'stop_distance must be a finite number >= 0'),
    ({'stop_distance': 2.0}, 'slowdown_distance .* is shorter than stop_distance'),
    ({'slowdown_ratio': 0.0}, r'slowdown_ratio must be in \(0, 1\]'),
    ({'slowdown_ratio': 1.5}, r'slowdown_ratio must be in \(0, 1\]'),
    ({'min_points': 0}, 'min_points must be an integer >= 1'),
    ({'scan_timeout': 0.0}, 'scan_timeout must be > 0'),
    ({'release_time': math.nan}, 'release_time must be a finite number >= 0'),
])
@pytest.mark.unit
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CollisionMonitorParams(**kwargs)


@pytest.mark.unit
def test_bad_input_is_refused():
    monitor = CollisionMonitor()
    with pytest.raises(ValueError, match='command and time must be finite'):
        monitor.filter(WheelSpeeds(math.nan, 0.0), 0.0)
    with pytest.raises(ValueError, match='stamp must be finite'):
        monitor.scan_received(np.zeros((0, 2)), math.inf)


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_control.collision_monitor\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
