"""The parameters of the wmr_sim nodes as data: motor, robot, record, replay, world (no rclpy).

One :class:`~wmr_common.parameters.ParameterTable` per executable; the nodes declare from them
(``wmr_common.ros_parameters.ParameterBinder``), ``scripts/mission.py`` checks its arguments
against them and ``scripts/parameter_tables.py`` writes the README tables from them. The
robot's physical parameters are declared once, in :data:`ROBOT_SPECS`, with their defaults from
``wmr_sim.params.THESIS_ROBOT``; read-only where a change at run time would make the simulation
inconsistent.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from wmr_common.geometry import MAX_COORDINATE
from wmr_common.parameters import ParameterSpec, ParameterTable, frame_id_error
from wmr_sim.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE
from wmr_sim.cmd_vel import ChannelLimits
from wmr_sim.params import CLOCK_PERIOD, MOTOR_MODELS, PHYSICS_STEP, THESIS_ROBOT, RobotParams

__all__ = ['MOTOR_PARAMETERS', 'RECORD_PARAMETERS', 'REPLAY_PARAMETERS', 'ROBOT_PARAMETERS',
           'ROBOT_SPECS', 'WORLD_PARAMETERS', 'channel_limits', 'lidar_params']


def _robot(name: str, description: str, unit: str, low: float, high: float,
           read_only: bool = True) -> ParameterSpec:
    return ParameterSpec(name, getattr(THESIS_ROBOT, name), description, unit, low, high,
                         read_only=read_only)


# The robot's geometry, driver and motor (wmr_sim.params.RobotParams), shared by motor and robot.
ROBOT_SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in (
    _robot('wheel_separation', 'distance between the two wheels, L of eq. 3.3 (not in the '
           'thesis; calibrated by wmr_control)', 'm', 1e-3, 100.0),
    _robot('wheel_radius', 'nominal wheel radius (not in the thesis; calibrated by '
           'wmr_control)', 'm', 1e-4, 10.0),
    _robot('max_wheel_speed', "wheel rim speed limit of the driver (fig. 3.14); the robot "
           'takes a wheel rolling more than twice this in one tick as a restarted motor',
           'm/s', 1e-3, 1e3, read_only=False),
    _robot('max_voltage', 'armature voltage limit of the driver (.inf: no limit)', 'V', 1e-3,
           math.inf, read_only=False),
    ParameterSpec('motor_model', THESIS_ROBOT.motor_model,
                  'first_order: eq. 3.28 (motor_gain, motor_time_constant); second_order: '
                  'eq. 3.25 (armature_* and rotor parameters)', choices=MOTOR_MODELS,
                  read_only=True),
    _robot('motor_gain', 'K_m of eq. 3.28', 'rad/s per V', 1e-9, 1e9),
    _robot('motor_time_constant', 'tau of eq. 3.28', 's', 1e-7, 1e3),
    _robot('armature_resistance', 'R_a of eq. 3.25 (thesis line 459)', 'ohm', 1e-9, 1e9),
    _robot('armature_inductance', 'L_a of eq. 3.25 (thesis line 459)', 'H', 1e-12, 1e6),
    _robot('rotor_inertia', 'J of eq. 3.25 (thesis line 459)', 'kg m^2', 1e-12, 1e6),
    _robot('viscous_friction', 'c of eq. 3.25 (thesis line 459)', 'N m s/rad', 1e-12, 1e6),
    _robot('torque_constant', 'K_ma of eq. 3.25 (thesis line 459)', 'N m/A', 1e-9, 1e6),
    _robot('back_emf_constant', 'K_b of eq. 3.25 (thesis line 459)', 'V s/rad', 1e-9, 1e6),
    ParameterSpec('physics_step', PHYSICS_STEP, 'integration step of the motor; clock_period '
                  'must be a multiple', 's', 1e-6, 1.0, read_only=True),
    ParameterSpec('clock_period', CLOCK_PERIOD, 'sim-time tick of the graph: /clock advances '
                  'by this much', 's', 1e-4, 10.0, read_only=True),
)}


# diff_drive_controller's limits of its two channels; .inf is "no limit" (it writes NaN, which no
# range admits) and every minimum is the negated maximum (its default for an unset minimum)
_CHANNEL_SPECS = tuple(
    ParameterSpec(f'{channel}.max_{kind}', math.inf, f'with cmd_vel_input: largest |{channel}| '
                  f'{kind}, either direction (.inf: no limit)', unit, 0.0, math.inf,
                  open_low=True, read_only=True)
    for channel, units in (('linear.x', ('m/s', 'm/s^2', 'm/s^3')),
                           ('angular.z', ('rad/s', 'rad/s^2', 'rad/s^3')))
    for kind, unit in zip(('velocity', 'acceleration', 'jerk'), units))


def _robot_params(values: Mapping[str, Any]) -> RobotParams:
    """The robot parameters of a node's values (ValueError with the field name if invalid)."""
    return RobotParams.from_mapping(values)


def _check_motor(values: Mapping[str, Any]) -> None:
    _robot_params(values)
    step, tick = round(values['physics_step'] * 1e9), round(values['clock_period'] * 1e9)
    if tick % step:
        raise ValueError(f"clock_period ({values['clock_period']} s) must be a multiple of "
                         f"physics_step ({values['physics_step']} s)")


def _check_robot(values: Mapping[str, Any]) -> None:
    _robot_params(values)
    for name in ('odom_frame_id', 'base_frame_id'):
        error = frame_id_error(name, values[name])
        if error:
            raise ValueError(error)
    if values['map_frame_id'] and frame_id_error('map_frame_id', values['map_frame_id']):
        raise ValueError(f"map_frame_id must be a frame id or empty, got "
                         f"{values['map_frame_id']!r}")
    frames = [values['odom_frame_id'], values['base_frame_id']] + (
        [values['map_frame_id']] if values['map_frame_id'] else [])
    if len(set(frames)) < len(frames):
        raise ValueError(f'map_frame_id, odom_frame_id and base_frame_id must differ, got '
                         f'{frames}')


def channel_limits(values: Mapping[str, Any], channel: str) -> ChannelLimits:
    """The limits of cmd_vel channel ``channel`` ('linear.x' or 'angular.z') in ``values``."""
    return ChannelLimits(*(values[f'{channel}.max_{kind}']
                           for kind in ('velocity', 'acceleration', 'jerk')))


MOTOR_PARAMETERS = ParameterTable('motor', (
    ParameterSpec('side', '', "which wheel: 'left' or 'right'; empty: from the node name "
                  '(motor_left, motor_right)', read_only=True),
    ParameterSpec('cmd_timeout', 0.5, 'the setpoint becomes zero when the command in force is '
                  'older than this', 's (sim)', 1e-3, 1e6),
    ParameterSpec('command_wait', 2.0, 'how long to wait for a controller answer the motor '
                  'expects before integrating a tick without it; 0: no lock-step',
                  's (wall)', 0.0, 60.0),
    *(ROBOT_SPECS[name] for name in (
        'wheel_radius', 'max_wheel_speed', 'max_voltage', 'motor_model', 'motor_gain',
        'motor_time_constant', 'armature_resistance', 'armature_inductance', 'rotor_inertia',
        'viscous_friction', 'torque_constant', 'back_emf_constant', 'physics_step',
        'clock_period')),
), validate=_check_motor)

ROBOT_PARAMETERS = ParameterTable('robot', (
    *(ROBOT_SPECS[name] for name in (
        'wheel_separation', 'wheel_radius', 'max_wheel_speed', 'clock_period')),
    ParameterSpec('real_time_factor', 1.0, 'sim time per wall time: 1 is real time, > 1 '
                  'faster; 0 runs as fast as the graph can (lock-step keeps the result the '
                  'same)', '', 0.0, 1e4),
    ParameterSpec('publish_rate', 50.0, '/odom and /wheel_speeds rate, at most one per tick',
                  'Hz (sim)', 1e-3, 1e6),
    ParameterSpec('x', 0.0, 'initial x of base_link in odom (= map)', 'm', -MAX_COORDINATE,
                  MAX_COORDINATE, read_only=True),
    ParameterSpec('y', 0.0, 'initial y of base_link in odom (= map)', 'm', -MAX_COORDINATE,
                  MAX_COORDINATE, read_only=True),
    ParameterSpec('theta', 0.0, 'initial heading, counter-clockwise from x', 'rad', -1e3, 1e3,
                  read_only=True),
    ParameterSpec('paused', False, 'hold sim time (start paused, unpause once every node is '
                  'matched)'),
    ParameterSpec('motor_wait', 5.0, 'wall time to wait for both motors before warning (sim '
                  'time is held)', 's (wall)', 0.01, 3600.0),
    # frames and TF, named as diff_drive_controller names them
    ParameterSpec('odom_frame_id', 'odom', 'frame of /odom and parent of the odometry '
                  'transform', read_only=True),
    ParameterSpec('base_frame_id', 'base_link', "the robot's base frame, child of "
                  'odom_frame_id', read_only=True),
    ParameterSpec('enable_odom_tf', True, 'publish odom_frame_id -> base_frame_id on tf with '
                  'every /odom (same stamp, same pose)'),
    ParameterSpec('map_frame_id', 'map', 'publish map_frame_id -> odom_frame_id, the identity '
                  '(map and odom coincide in the simulator), once on tf_static; empty: do not',
                  read_only=True),
    # cmd_vel in, as diff_drive_controller takes it
    ParameterSpec('cmd_vel_input', False, 'take cmd_vel (geometry_msgs/TwistStamped) and '
                  'command the motors on wheel_cmd, as diff_drive_controller does; false: the '
                  'motors take wheel_cmd from the controller', read_only=True),
    ParameterSpec('cmd_vel_timeout', 0.5, 'a twist older than this is ignored, and the base '
                  'brakes once the twist in force is older', 's (sim)', 1e-3, 1e6,
                  read_only=True),
    *_CHANNEL_SPECS,
), validate=_check_robot)


def _is_topic_name(name: str) -> bool:
    return bool(name) and (name.startswith('/') or re.match(r'^[A-Za-z_~]', name) is not None)


def _check_record(values: Mapping[str, Any]) -> None:
    try:
        re.compile(values['exclude'])
    except re.error as error:
        raise ValueError(f"exclude {values['exclude']!r} is not a valid regular expression: "
                         f'{error}') from None
    for topic in values['topics']:
        if not _is_topic_name(topic):
            raise ValueError(f'topics entry {topic!r} is not a topic name')


RECORD_PARAMETERS = ParameterTable('record', (
    ParameterSpec('output', '', 'bag directory to create; like rosbag2, it must not exist; '
                  'empty: runs/<timestamp>/bag', read_only=True),
    ParameterSpec('topics', (), 'topics to record; empty: every topic of the graph'),
    ParameterSpec('exclude', '', 'regular expression (search); matching topics are not '
                  'recorded'),
    ParameterSpec('include_hidden', False, 'also record hidden topics (a name token starting '
                  'with _)'),
    ParameterSpec('compression', 'zstd', 'chunk compression', choices=tuple(COMPRESSIONS),
                  read_only=True),
    ParameterSpec('chunk_size', DEFAULT_CHUNK_SIZE, 'uncompressed chunk size; a SIGKILL loses '
                  'at most the last chunk', 'bytes', 1024, 64 * 1024 * 1024, read_only=True),
    ParameterSpec('queue_depth', 10000, 'history depth of each subscription (keep_last); large '
                  'so bursts are not dropped', 'messages', 1, 100000, read_only=True),
    ParameterSpec('discovery_period', 0.1, 'how often the graph is searched for new topics',
                  's', 0.01, 10.0, read_only=True),
), validate=_check_record)


def _check_replay(values: Mapping[str, Any]) -> None:
    if not values['bag']:
        raise ValueError('bag must name a bag directory or a .mcap file')


REPLAY_PARAMETERS = ParameterTable('replay', (
    ParameterSpec('bag', '', 'bag directory or .mcap file to play (required)', read_only=True),
    ParameterSpec('rate', 1.0, 'playback speed: the recorded timing divided by rate', '',
                  0.01, 100.0, read_only=True),
    ParameterSpec('loop', False, 'start again at the end', read_only=True),
    ParameterSpec('topics', (), 'topics to play; empty: all', read_only=True),
    ParameterSpec('start_offset', 0.0, "skip this much of the bag's beginning; latched topics' "
                  'last message before it is played first; past the end: an error', 's', 0.0,
                  1e6, read_only=True),
    ParameterSpec('publish_clock', True, 'publish /clock from the log time when the bag has '
                  'none', read_only=True),
    ParameterSpec('wait_for_subscribers', False, 'before playing, wait until every topic has a '
                  'subscriber (or wait_timeout)', read_only=True),
    ParameterSpec('wait_timeout', 10.0, 'longest wait for subscribers', 's', 0.0, 600.0,
                  read_only=True),
    ParameterSpec('delay', 0.0, 'pause before playing (after any wait for subscribers)', 's',
                  0.0, 600.0, read_only=True),
), validate=_check_replay)


def _check_world(values: Mapping[str, Any]) -> None:
    from wmr_sim.lidar import LidarParams  # numba: only when a world is configured

    lidar_params(values, LidarParams)
    error = frame_id_error('scan_frame', values['scan_frame'])
    if error:
        raise ValueError(error)


def lidar_params(values: Mapping[str, Any], kind: type | None = None):
    """The ``wmr_sim.lidar.LidarParams`` of a world node's values (ValueError if invalid)."""
    if kind is None:
        from wmr_sim.lidar import LidarParams as kind
    return kind(**{name: values[f'lidar.{name}'] for name in _LIDAR_FIELDS})


_LIDAR_FIELDS = ('beams', 'angle_min', 'angle_increment', 'range_min', 'range_max', 'noise_std',
                 'update_rate')

# The world: static map (the planner's sources), the scenario's dynamic obstacles, the LiDAR
# (defaults of wmr_sim.lidar.LidarParams, Nav2/TurtleBot-like) and contact detection.
WORLD_PARAMETERS = ParameterTable('world', (
    ParameterSpec('map_yaml', '', 'Nav2 map_server YAML file of the static map; "" = the thesis '
                  'scenario (obstacles, scenario_seed), as the planner', read_only=True),
    ParameterSpec('obstacles', 5, 'number of circular obstacles of the thesis scenario', '',
                  0, 30, read_only=True),
    ParameterSpec('scenario_seed', 1, 'random seed of the thesis scenario', '', 0, 2**31 - 1,
                  read_only=True),
    ParameterSpec('occupied_threshold', 65, 'map values >= this are walls (the planner\'s '
                  'threshold); unknown cells are free space to the world', '', 1, 100,
                  read_only=True),
    ParameterSpec('scenario', '', 'scenario file of dynamic obstacles (data/scenarios/README.md); '
                  '"" = none', read_only=True),
    ParameterSpec('robot_radius', 0.3, "the robot's disc for contact detection (the thesis "
                  'robot: 0.5 m wheel separation)', 'm', 1e-3, 10.0, read_only=True),
    ParameterSpec('scan_frame', 'base_link', "frame_id of scan: the robot's base frame (the "
                  "scanner sits at its centre; the controller's base_frame_id)", read_only=True),
    ParameterSpec('lidar.beams', 360, 'beams per scan', '', 1, 100000, read_only=True),
    ParameterSpec('lidar.angle_min', -math.pi, "beam 0's angle in base_link (beam 180 of the "
                  'defaults looks ahead)', 'rad', -2.0 * math.pi, 2.0 * math.pi,
                  read_only=True),
    ParameterSpec('lidar.angle_increment', 2.0 * math.pi / 360, 'angle between beams; beams x '
                  'this is at most 2 pi', 'rad', 0.0, 2.0 * math.pi, open_low=True,
                  read_only=True),
    ParameterSpec('lidar.range_min', 0.12, 'closer hits are reported as -inf (REP-117)', 'm',
                  0.0, 1e3, read_only=True),
    ParameterSpec('lidar.range_max', 10.0, 'no hit within this is reported as +inf (REP-117)',
                  'm', 1e-3, 1e3, read_only=True),
    ParameterSpec('lidar.noise_std', 0.01, 'standard deviation of the Gaussian range noise; 0 = '
                  'none', 'm', 0.0, 10.0, read_only=True),
    ParameterSpec('lidar.update_rate', 10.0, 'scans per second of sim time (from the /odom '
                  'pose at or after each scan time)', 'Hz (sim)', 1e-3, 1e3, read_only=True),
    ParameterSpec('lidar.seed', 0, 'seed of the range noise (same seed, same scans)', '', 0,
                  2**31 - 1, read_only=True),
), validate=_check_world)
