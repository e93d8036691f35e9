"""The controller's and navigator's parameters as data, and the core objects built from them.

No rclpy here. :data:`CONTROLLER_PARAMETERS` and :data:`NAVIGATOR_PARAMETERS` are the tables the
nodes declare from (``ParameterBinder``), the docs are generated from
(``scripts/parameter_tables.py``) and scripts check against. The
defaults are the cores' own (``FollowerConfig()``, ``PidGains``), so a node, the batch
simulator and the scripts start from the same tuning; :func:`follower_config` and
:func:`pid_gains` turn a complete set of values into those cores' configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from wmr_common.parameters import ParameterSpec, ParameterTable, frame_id_error
from wmr_control.collision_monitor import CollisionMonitorParams
from wmr_control.laws import LAW_NAMES
from wmr_control.pid import PidGains
from wmr_control.waypoints import FollowerConfig
from wmr_sim.contact import ROBOT_RADIUS
from wmr_sim.params import THESIS_ROBOT

__all__ = ['COMMAND_OUTPUTS', 'CONTROLLER_PARAMETERS', 'NAVIGATOR_PARAMETERS',
           'collision_monitor_params', 'follower_config', 'pid_gains']

# what the controller publishes: the motors' wheel speeds, or a body twist for a diff-drive base
COMMAND_OUTPUTS = ('wheel_cmd', 'cmd_vel')

_FOLLOWER = FollowerConfig()  # the core's defaults are the node's defaults
_ANGLE = (1e-3, math.pi)  # [rad] range of the governor thresholds


def follower_config(values: Mapping[str, Any]) -> FollowerConfig:
    """The follower tuning of a complete set of values (ValueError if inconsistent)."""
    return FollowerConfig(
        goal_tolerance=values['goal_tolerance'], switching_radius=values['switching_radius'],
        lookahead=values['lookahead'],
        corner_slowdown_heading=values['corner_slowdown_heading'],
        corner_stop_heading=values['corner_stop_heading'],
        goal_slowdown_heading=values['goal_slowdown_heading'],
        goal_stop_heading=values['goal_stop_heading'],
        max_wheel_speed=values['max_wheel_speed'],
        heading_universe=values['fuzzy.heading_universe'],
        distance_universe=values['fuzzy.distance_universe'],
        min_distance_universe=values['fuzzy.min_distance_universe'])


def pid_gains(values: Mapping[str, Any]) -> PidGains | None:
    """The PID gains of a set of values; None: the thesis's gains (``pid.use_thesis_gains``)."""
    if values['pid.use_thesis_gains']:
        return None
    return PidGains(kp=values['pid.kp'], ki=values['pid.ki'], kd=values['pid.kd'],
                    derivative_filter=values['pid.derivative_filter'])


_MONITOR = CollisionMonitorParams()
_MONITOR_FIELDS = ('robot_radius', 'stop_distance', 'slowdown_distance', 'zone_margin',
                   'speed_horizon', 'slowdown_ratio', 'min_points', 'release_time',
                   'scan_timeout', 'turn_in_place_speed')


def collision_monitor_params(values: Mapping[str, Any]) -> CollisionMonitorParams:
    """The collision monitor's zones and timing of a complete set of values (ValueError if
    inconsistent, e.g. a slowdown zone shorter than the stop zone)."""
    return CollisionMonitorParams(**{name: values[f'collision_monitor.{name}']
                                     for name in _MONITOR_FIELDS})


def _check(values: Mapping[str, Any]) -> None:
    error = frame_id_error('base_frame_id', values['base_frame_id'])
    if error:
        raise ValueError(error)
    follower_config(values)
    pid_gains(values)
    collision_monitor_params(values)


CONTROLLER_PARAMETERS = ParameterTable('controller', (
    ParameterSpec('law', 'f3mpi', 'control law', choices=LAW_NAMES),
    ParameterSpec('control_rate', 100.0, 'control steps per second of sim time', 'Hz (sim)',
                  1.0, 1000.0),
    ParameterSpec('odom_timeout', 0.5, 'odometry older than this stops the wheel commands',
                  's (sim)', 0.01, 60.0),
    ParameterSpec('goal_tolerance', _FOLLOWER.goal_tolerance,
                  'the last waypoint is reached inside this radius', 'm', 1e-3, 10.0),
    ParameterSpec('switching_radius', _FOLLOWER.switching_radius,
                  'an intermediate waypoint is done inside this radius (or once passed)', 'm',
                  1e-3, 10.0),
    ParameterSpec('lookahead', _FOLLOWER.lookahead,
                  'path following: the heading error points at a carrot this far ahead on the '
                  'current segment', 'm', 1e-3, 100.0),
    ParameterSpec('corner_slowdown_heading', _FOLLOWER.corner_slowdown_heading,
                  'path following: full forward speed up to this heading error', 'rad',
                  *_ANGLE),
    ParameterSpec('corner_stop_heading', _FOLLOWER.corner_stop_heading,
                  'path following: turn in place beyond this heading error', 'rad', *_ANGLE),
    ParameterSpec('goal_slowdown_heading', _FOLLOWER.goal_slowdown_heading,
                  'go to goal: the law alone up to this heading error', 'rad', *_ANGLE),
    ParameterSpec('goal_stop_heading', _FOLLOWER.goal_stop_heading,
                  'go to goal: turn in place beyond this heading error', 'rad', *_ANGLE),
    ParameterSpec('max_wheel_speed', _FOLLOWER.max_wheel_speed,
                  'wheel speed limit and top of the fuzzy output universe (fig. 3.14)', 'm/s',
                  1e-3, 100.0),
    ParameterSpec('fuzzy.heading_universe', _FOLLOWER.heading_universe,
                  'the fuzzy heading error universe is +-this (thesis: 1)', 'rad', *_ANGLE),
    ParameterSpec('fuzzy.distance_universe', _FOLLOWER.distance_universe,
                  "fuzzy distance universe top; 0 = each leg's initial distance to its "
                  'waypoint (thesis: the initial distance to the goal)', 'm', 0.0, 1e4),
    ParameterSpec('fuzzy.min_distance_universe', _FOLLOWER.min_distance_universe,
                  'floor of the automatic distance universe', 'm', 1e-3, 1e4),
    ParameterSpec('pid.use_thesis_gains', True,
                  'true: the gains of tables 4.1-4.5 for the thesis target nearest in '
                  'distance; false: pid.kp, pid.ki, pid.kd'),
    ParameterSpec('pid.kp', 1.0, 'proportional gain (with pid.use_thesis_gains false)', '1/s',
                  0.0, 1e4),
    ParameterSpec('pid.ki', 0.0, 'integral gain (with pid.use_thesis_gains false)', '1/s^2',
                  0.0, 1e4),
    ParameterSpec('pid.kd', 0.0, 'derivative gain (with pid.use_thesis_gains false)', '', 0.0,
                  1e4),
    ParameterSpec('pid.derivative_filter', PidGains(kp=0.0).derivative_filter,
                  'time constant of the derivative low-pass (with pid.use_thesis_gains false; '
                  'the thesis gains keep this default)', 's', 0.0, 10.0),
    ParameterSpec('command_output', 'wheel_cmd', 'wheel_cmd: wmr_msgs/WheelSpeeds for the '
                  'motors; cmd_vel: geometry_msgs/TwistStamped for a diff-drive base (v = (V_R '
                  '+ V_L) / 2, omega = (V_R - V_L) / wheel_separation)', choices=COMMAND_OUTPUTS,
                  read_only=True),
    ParameterSpec('base_frame_id', 'base_link', "the robot's base frame: frame_id of the wheel "
                  'commands and the state, and the only frame scans are taken in (the '
                  "robot's base_frame_id and the world's scan_frame)", read_only=True),
    ParameterSpec('wheel_separation', THESIS_ROBOT.wheel_separation, 'distance between the '
                  "wheels, L of eq. 3.3: turns the law's wheel speeds into cmd_vel's angular.z",
                  'm', 1e-3, 100.0, read_only=True),
    # the collision monitor (issue 12; wmr_control.collision_monitor), on from the first scan
    ParameterSpec('collision_monitor.enabled', True, 'filter every wheel command through the '
                  'collision monitor once a scan has arrived (no scan ever: commands pass as '
                  'without it)'),
    ParameterSpec('collision_monitor.robot_radius', _MONITOR.robot_radius, "the robot's disc: "
                  'the zones start at its centre and are this plus zone_margin wide each side',
                  'm', 1e-3, 10.0),
    ParameterSpec('collision_monitor.stop_distance', _MONITOR.stop_distance, 'stop zone '
                  "length beyond the footprint's front (plus |V| speed_horizon)", 'm', 0.0,
                  100.0),
    ParameterSpec('collision_monitor.slowdown_distance', _MONITOR.slowdown_distance,
                  "slowdown zone length beyond the footprint's front (plus |V| speed_horizon); "
                  'at least stop_distance', 'm', 0.0, 100.0),
    ParameterSpec('collision_monitor.zone_margin', _MONITOR.zone_margin, 'zones are this much '
                  'wider than the robot on each side', 'm', 0.0, 10.0),
    ParameterSpec('collision_monitor.speed_horizon', _MONITOR.speed_horizon, 'zones grow by the '
                  'commanded |V| times this (the ground covered before the robot stops)', 's',
                  0.0, 10.0),
    ParameterSpec('collision_monitor.slowdown_ratio', _MONITOR.slowdown_ratio, 'both wheels '
                  'are scaled by this in the slowdown zone', '', 0.0, 1.0, open_low=True),
    ParameterSpec('collision_monitor.min_points', _MONITOR.min_points, 'scan points in a zone '
                  "that trigger its action (Nav2's default)", '', 1, 100000),
    ParameterSpec('collision_monitor.release_time', _MONITOR.release_time, 'a zone must stay '
                  'clear this long to end its action (a new plan ends it at once)', 's (sim)',
                  0.0, 60.0),
    ParameterSpec('collision_monitor.scan_timeout', _MONITOR.scan_timeout, 'a scan older than '
                  'this (once one has arrived) stops the robot', 's (sim)', 1e-3, 60.0),
    ParameterSpec('collision_monitor.turn_in_place_speed', _MONITOR.turn_in_place_speed,
                  'a command with |V| below this is a turn on the spot and passes', 'm/s', 0.0,
                  10.0),
), validate=_check)


NAVIGATOR_PARAMETERS = ParameterTable('navigator', (
    ParameterSpec('planner_seed', 1, 'seed of every plan_path request (same seed, same plan)',
                  '', 0, 2 ** 32 - 1),
    ParameterSpec('planner_timeout', 30.0, 'longest wait for a plan_path answer; then '
                  'PLANNER_UNAVAILABLE', 's (wall)', 0.1, 3600.0),
    ParameterSpec('controller_timeout', 5.0, 'longest silence of controller/state while '
                  'driving, and longest wait for the controller to take a plan; then '
                  'CONTROLLER_FAILED', 's (wall)', 0.1, 3600.0),
    ParameterSpec('odom_timeout', 10.0, 'longest wait for a first odom to plan from; then '
                  'UNKNOWN', 's (wall)', 0.1, 3600.0),
    ParameterSpec('time_limit', 0.0, 'a goal not reached within this much sim time since it '
                  'was accepted ends as TIMEOUT; 0: no limit', 's (sim)', 0.0, 1e6),
    ParameterSpec('goal_tolerance', 0.15, "succeeded: the controller reached its plan's end "
                  "and the robot is this close to the goal (at least the controller's "
                  'goal_tolerance)', 'm', 1e-3, 10.0),
    ParameterSpec('feedback_rate', 10.0, 'feedback (and progress checks) per second',
                  'Hz (wall)', 0.1, 100.0),
    ParameterSpec('base_frame_id', 'base_link', 'frame of the footprint marker (it moves with '
                  'the robot through tf)', read_only=True),
    ParameterSpec('footprint_radius', ROBOT_RADIUS, "radius of the robot's disc drawn as its "
                  'footprint (wmr_sim.contact)', 'm', 1e-3, 100.0),
))
