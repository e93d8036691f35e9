"""Turn a mission bag into ``summary.json`` and plots: what a run achieved, in numbers.

``write_report(bag_path, out_dir)`` reads a bag with :mod:`wmr_sim.bag` (no rclpy), extracts the
mission's time series and computes:

* ``reach_time`` [s, sim time]: from the first ``/controller/state`` with ``waypoint_count > 0``
  (if the controller never reports waypoints: the first ``/goal_pose``) to the first
  ``/controller/state`` with ``goal_reached``; null if the goal was never reached;
* ``distance_travelled`` [m]: length of the ``/odom`` position polyline;
* ``plan_length`` [m]: length of the last ``/plan`` polyline;
* ``min_clearance`` [m]: minimum over ``/odom`` positions of the Euclidean distance to the
  nearest occupied cell (occupancy >= 50) of the last ``/map``, each cell a square of side
  ``resolution``; 0 inside a cell; null without a map;
* ``tracking_error`` [m]: cross-track error, the distance from each ``/odom`` position to the
  polyline of the last ``/waypoints`` (the path the controller was given to drive; the last
  ``/plan`` when no waypoints were sent): mean, max, rms;
* the controller's own ``distance_error`` [m] and ``heading_error`` [rad] statistics;
* ``recovered``: what was read from a truncated bag (recorder killed), null for a complete one.

With a scenario (a dynamic run, issue 12) the summary also has ``collisions`` (the
``/world/contacts`` the world published, each in ``contacts``), ``replans`` (successful
``/planner/replans``), ``replan_attempts``, ``replan_reasons``, ``replanning_time`` {median,
max} [s], ``stops`` (the controller's collision-monitor stops) and ``min_clearance_dynamic``
[m]: the least distance from an ``/odom`` position to the edge of a scenario obstacle live at
its stamp, beside ``min_clearance`` (the same measure for the static map). Static runs'
summaries are unchanged.

Malformed messages (an ``/odom`` pose that is not finite, a grid whose resolution is not a
positive number) are skipped and named in ``warnings``; a statistic that is still not finite is
written as null, so summary.json is always valid JSON.

Times: the header stamp of each message (sim time); messages stamped 0 use their log time,
mapped to sim time through the recorded ``/clock`` when there is one. Plots are relative to
the first sim time in the bag.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from wmr_common.geometry import yaw_from_quaternion
from wmr_common.stamps import seconds

from .bag import BagError, BagMessage, BagReader
from .mission_data import OCCUPIED_THRESHOLD, MissionData, OccupancyMap

__all__ = [
    'ReportError',
    'read_mission',
    'polyline_length',
    'point_polyline_distances',
    'clearances',
    'error_statistics',
    'summarize',
    'dynamic_summary',
    'dynamic_clearance',
    'write_report',
]

EXPECTED_TYPES = {
    '/odom': 'nav_msgs/msg/Odometry',
    '/plan': 'nav_msgs/msg/Path',
    '/waypoints': 'nav_msgs/msg/Path',
    '/map': 'nav_msgs/msg/OccupancyGrid',
    '/planner/pheromone': 'nav_msgs/msg/OccupancyGrid',
    '/controller/state': 'wmr_msgs/msg/ControllerState',
    '/wheel_cmd': 'wmr_msgs/msg/WheelSpeeds',
    '/wheel_speeds': 'wmr_msgs/msg/WheelSpeeds',
    '/goal_pose': 'geometry_msgs/msg/PoseStamped',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/world/contacts': 'wmr_msgs/msg/Contact',
    '/planner/replans': 'wmr_msgs/msg/ReplanEvent',
}


class ReportError(BagError):
    """The bag cannot be turned into a report (beyond unreadable: e.g. a directory problem)."""


# --- geometry -------------------------------------------------------------------------------------

def polyline_length(points: np.ndarray) -> float:
    """Sum of the segment lengths [m] of an (n, 2) polyline (0 for fewer than 2 points)."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


def point_polyline_distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance [m] from each of (n, 2) ``points`` to the nearest point of ``polyline``."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    polyline = np.asarray(polyline, dtype=float).reshape(-1, 2)
    if len(polyline) == 1:
        return np.hypot(*(points - polyline[0]).T)
    start, end = polyline[:-1], polyline[1:]
    segment = end - start  # (s, 2)
    length_sq = np.maximum(np.sum(segment ** 2, axis=1), 1e-300)
    result = np.empty(len(points))
    for begin in range(0, len(points), 512):  # bounded memory: 512 x segments at a time
        block = points[begin:begin + 512, None, :]  # (b, 1, 2)
        along = np.clip(np.sum((block - start) * segment, axis=2) / length_sq, 0.0, 1.0)
        nearest = start + along[..., None] * segment
        result[begin:begin + 512] = np.min(np.hypot(*(block - nearest).transpose(2, 0, 1)),
                                           axis=1)
    return result


def clearances(points: np.ndarray, grid: OccupancyMap,
               threshold: int = OCCUPIED_THRESHOLD) -> np.ndarray | None:
    """Distance [m] from each point to the nearest occupied cell (a square; 0 inside one).

    Returns None when the map has no occupied cell.
    """
    rows, cols = np.nonzero(grid.data >= threshold)
    if len(rows) == 0:
        return None
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    # points in the grid frame (cell (0, 0) spans [0, resolution] x [0, resolution])
    cos_yaw, sin_yaw = math.cos(grid.origin_yaw), math.sin(grid.origin_yaw)
    dx, dy = points[:, 0] - grid.origin_x, points[:, 1] - grid.origin_y
    local = np.column_stack((cos_yaw * dx + sin_yaw * dy, -sin_yaw * dx + cos_yaw * dy))
    half = grid.resolution / 2.0
    centers = np.column_stack(((cols + 0.5) * grid.resolution, (rows + 0.5) * grid.resolution))
    result = np.empty(len(points))
    for begin in range(0, len(points), 256):
        offset = np.abs(local[begin:begin + 256, None, :] - centers[None, :, :]) - half
        outside = np.maximum(offset, 0.0)
        result[begin:begin + 256] = np.min(np.hypot(outside[..., 0], outside[..., 1]), axis=1)
    return result


def error_statistics(values: np.ndarray) -> dict[str, float] | None:
    """mean, max, rms and final of ``|values|`` (None for no values)."""
    values = np.abs(np.asarray(values, dtype=float))
    if values.size == 0:
        return None
    return {'mean': float(np.mean(values)), 'max': float(np.max(values)),
            'rms': float(np.sqrt(np.mean(values ** 2))), 'final': float(values[-1])}


# --- reading the bag ------------------------------------------------------------------------------

def _stamp(message: Any) -> float:
    return seconds(message.header.stamp)


class _SimClock:
    """Maps log times to sim time through the recorded /clock (identity without one)."""

    def __init__(self, log_times: list[int], clock_values: list[float]) -> None:
        self.log = np.asarray(log_times, dtype=float) * 1e-9
        self.sim = np.asarray(clock_values, dtype=float)

    def __call__(self, log_time: int) -> float:
        if len(self.log) < 1:
            return log_time * 1e-9
        return float(np.interp(log_time * 1e-9, self.log, self.sim))


def _grid(message: Any) -> OccupancyMap:
    info = message.info
    data = np.asarray(message.data, dtype=np.int16)
    if data.size != info.width * info.height:
        raise ReportError(f'occupancy grid of {info.width} x {info.height} cells has '
                          f'{data.size} values')
    origin = info.origin.position
    if not (math.isfinite(info.resolution) and info.resolution > 0.0):
        raise ReportError(f'resolution {info.resolution} is not a positive cell size [m]')
    if not (math.isfinite(origin.x) and math.isfinite(origin.y)):
        raise ReportError(f'origin ({origin.x}, {origin.y}) is not finite')
    orientation = info.origin.orientation
    return OccupancyMap(data.reshape(info.height, info.width), float(info.resolution),
                        float(info.origin.position.x), float(info.origin.position.y),
                        float(yaw_from_quaternion(orientation.x, orientation.y,
                                                  orientation.z, orientation.w)))


def _path_points(message: Any) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y] for p in message.poses],
                    dtype=float).reshape(-1, 2)


def read_mission(bag_path: str | os.PathLike[str], namespace: str = '') -> MissionData:
    """Read the mission topics of a bag into :class:`MissionData`.

    ``namespace`` ('/r1'): read the robot of that namespace, whose topics (its clock too, as
    ``wmr_sim.graph.NodeGraph`` remaps it) are ``<namespace>/odom``, ``<namespace>/clock``...

    Raises:
        BagError: the bag is missing, not a bag, or corrupt (the message names the file).
    """
    reader = BagReader(bag_path)
    data = MissionData(str(bag_path))
    data.message_counts = {name: t.message_count for name, t in reader.topics.items()}
    data.recovered = [r.to_dict() for r in reader.recovered]
    prefix = namespace.rstrip('/')
    usable = {}
    for topic, expected in EXPECTED_TYPES.items():
        summary = reader.topics.get(prefix + topic)
        if summary is None:
            continue
        if summary.type != expected:
            data.warnings.append(f'{prefix + topic} has type {summary.type}, expected '
                                 f'{expected}; ignored')
            continue
        usable[prefix + topic] = summary

    # one pass over the bag (each chunk decompressed once), then decoded topic by topic; the
    # series are kept under their names without the namespace
    recorded: dict[str, list[BagMessage]] = {topic[len(prefix):]: [] for topic in usable}
    for message in reader.messages(list(usable)):
        recorded[message.topic[len(prefix):]].append(message)

    def decoded(topic: str):
        for message in recorded.get(topic, ()):
            try:
                yield message, reader.decode(message)
            except BagError as error:
                data.warnings.append(str(error))

    clock_log, clock_sim = [], []
    for message, clock in decoded('/clock'):
        clock_log.append(message.log_time)
        clock_sim.append(seconds(clock.clock))
    sim_clock = _SimClock(clock_log, clock_sim)

    def when(message: BagMessage, value: Any) -> float:
        stamp = _stamp(value)
        return stamp if stamp > 0.0 else sim_clock(message.log_time)

    odom = [(when(m, v), v.pose.pose) for m, v in decoded('/odom')]
    finite = [(t, p) for t, p in odom if math.isfinite(p.position.x)
              and math.isfinite(p.position.y) and math.isfinite(p.orientation.z)
              and math.isfinite(p.orientation.w)]
    if len(finite) < len(odom):
        data.warnings.append(f'/odom: {len(odom) - len(finite)} messages with a non-finite '
                             'pose ignored')
        odom = finite
    if odom:
        data.odom_t = np.array([t for t, _ in odom])
        data.odom_xy = np.array([[p.position.x, p.position.y] for _, p in odom])
        data.odom_yaw = np.array([float(yaw_from_quaternion(
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
            for _, p in odom])
    for topic, attribute, every in (('/plan', 'plan', 'plans'),
                                    ('/waypoints', 'waypoints', 'waypoint_paths')):
        paths = [(when(m, v), _path_points(v)) for m, v in decoded(topic)]
        if paths:
            setattr(data, attribute, paths[-1][1])
            setattr(data, every, paths)
    for topic, attribute in (('/map', 'occupancy'), ('/planner/pheromone', 'pheromone')):
        grids = []
        for _m, value in decoded(topic):
            try:
                grids.append(_grid(value))
            except ReportError as error:
                data.warnings.append(f'{topic}: {error}; ignored')
        if grids:
            setattr(data, attribute, grids[-1])
    goals = [(when(m, v), v.pose.position) for m, v in decoded('/goal_pose')]
    if goals:
        data.goal_t = goals[0][0]
        data.goal = (float(goals[-1][1].x), float(goals[-1][1].y))
    states = [(when(m, v), v) for m, v in decoded('/controller/state')]
    if states:
        data.state_t = np.array([t for t, _ in states])
        data.distance_error = np.array([s.distance_error for _, s in states])
        data.heading_error = np.array([s.heading_error for _, s in states])
        data.waypoint_count = np.array([s.waypoint_count for _, s in states], dtype=int)
        data.goal_reached = np.array([s.goal_reached for _, s in states], dtype=bool)
        data.law = states[-1][1].law or None
        if hasattr(states[-1][1], 'monitor_stops'):
            data.monitor_stops = int(states[-1][1].monitor_stops)
    data.contacts = [(when(m, v), v.kind, int(v.obstacle)) for m, v in decoded('/world/contacts')]
    data.replan_events = [(when(m, v), v.reason, bool(v.succeeded), float(v.planning_time))
                          for m, v in decoded('/planner/replans')]
    for topic, t_attribute, v_attribute in (('/wheel_cmd', 'command_t', 'command'),
                                            ('/wheel_speeds', 'speed_t', 'speed')):
        series = [(when(m, v), v.left, v.right) for m, v in decoded(topic)]
        if series:
            setattr(data, t_attribute, np.array([s[0] for s in series]))
            setattr(data, v_attribute, np.array([[s[1], s[2]] for s in series]))
    if data.goal is None:
        final_path = data.waypoints if data.waypoints is not None else data.plan
        if final_path is not None and len(final_path):
            data.goal = (float(final_path[-1, 0]), float(final_path[-1, 1]))
    starts = [series[0] for series in (data.odom_t, data.state_t, data.command_t, data.speed_t)
              if len(series)]
    if clock_sim:
        starts.append(clock_sim[0])
    data.t0 = min(starts) if starts else 0.0
    return data


# --- the summary ----------------------------------------------------------------------------------

def _reach_time(data: MissionData) -> float | None:
    if len(data.state_t) == 0:
        return None
    active = np.nonzero(data.waypoint_count > 0)[0]
    if len(active):
        start = float(data.state_t[active[0]])
    elif data.goal_t is not None:
        start = data.goal_t
    else:
        return None
    reached = np.nonzero(data.goal_reached & (data.state_t >= start))[0]
    if len(reached) == 0:
        return None
    return float(data.state_t[reached[0]] - start)


def _json_values(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by None (JSON has neither)."""
    if isinstance(value, dict):
        return {key: _json_values(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_values(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summarize(data: MissionData) -> dict[str, Any]:
    """The summary.json content of a mission (see the module docstring for definitions)."""
    reference = data.waypoints if data.waypoints is not None and len(data.waypoints) \
        else data.plan
    tracking = None
    if reference is not None and len(reference) and len(data.odom_xy):
        cross_track = point_polyline_distances(data.odom_xy, reference)
        stats = error_statistics(cross_track)
        tracking = {k: stats[k] for k in ('mean', 'max', 'rms')} if stats else None
    min_clearance = None
    if data.occupancy is not None and len(data.odom_xy):
        distances = clearances(data.odom_xy, data.occupancy)
        min_clearance = float(np.min(distances)) if distances is not None else None
    final_pose = None
    if len(data.odom_xy):
        final_pose = {'x': float(data.odom_xy[-1, 0]), 'y': float(data.odom_xy[-1, 1]),
                      'yaw': float(data.odom_yaw[-1])}
    final_distance = None
    if final_pose is not None and data.goal is not None:
        final_distance = math.hypot(final_pose['x'] - data.goal[0],
                                    final_pose['y'] - data.goal[1])
    ends = [series[-1] for series in (data.odom_t, data.state_t, data.command_t, data.speed_t)
            if len(series)]
    return _json_values({
        'bag': data.bag,
        'recovered': data.recovered or None,
        'duration': (max(ends) - data.t0) if ends else 0.0,
        'law': data.law,
        'reach_time': _reach_time(data),
        'goal_reached': bool(data.goal_reached.any()) if len(data.goal_reached) else False,
        'goal': {'x': data.goal[0], 'y': data.goal[1]} if data.goal is not None else None,
        'final_pose': final_pose,
        'final_distance_to_goal': final_distance,
        'distance_travelled': polyline_length(data.odom_xy) if len(data.odom_xy) else None,
        'plan_length': polyline_length(data.plan) if data.plan is not None else None,
        'plan_poses': int(len(data.plan)) if data.plan is not None else 0,
        'waypoints': int(len(data.waypoints)) if data.waypoints is not None else 0,
        'waypoints_length': polyline_length(data.waypoints) if data.waypoints is not None
        else None,
        'min_clearance': min_clearance,
        'tracking_error': tracking,
        'distance_error': error_statistics(data.distance_error),
        'heading_error': error_statistics(data.heading_error),
        'message_counts': data.message_counts,
        'warnings': data.warnings,
    })


def dynamic_clearance(data: MissionData) -> float | None:
    """[m] the least distance from a recorded /odom position to the edge of a scenario
    obstacle live at its stamp (negative inside one); None without odom or obstacles."""
    scenario = data.scenario
    if scenario is None or not len(scenario) or not len(data.odom_t):
        return None
    best = math.inf
    for start in range(0, len(data.odom_t), 4096):  # (m, n, 2) in slices: bounded memory
        times = data.odom_t[start:start + 4096]
        centres = scenario.centres(times)
        live = scenario.live(times)
        gaps = np.linalg.norm(centres - data.odom_xy[start:start + 4096, None, :], axis=2) \
            - scenario.radii[None, :]
        if live.any():
            best = min(best, float(np.min(gaps[live])))
    return best if math.isfinite(best) else None


def dynamic_summary(data: MissionData) -> dict[str, Any]:
    """The summary's dynamic-environment entries (issue 12): ``collisions`` (contacts the
    world detected, /world/contacts), ``replans`` (plans the planner's replanning sent),
    ``replan_attempts``, ``replanning_time`` {median, max} [s] of the successful replans,
    ``stops`` (collision-monitor stops, the controller's last state) and
    ``min_clearance_dynamic`` [m] (recorded /odom against the scenario's obstacles)."""
    times = [event[3] for event in data.replan_events if event[2]]
    return {
        'collisions': len(data.contacts),
        'contacts': [{'time': t, 'kind': kind, 'obstacle': obstacle}
                     for t, kind, obstacle in data.contacts],
        'replans': len(times),
        'replan_attempts': len(data.replan_events),
        'replan_reasons': {reason: sum(1 for e in data.replan_events if e[1] == reason)
                           for reason in sorted({e[1] for e in data.replan_events})},
        'replanning_time': {'median': float(np.median(times)), 'max': float(np.max(times))}
        if times else None,
        'stops': data.monitor_stops,
        'min_clearance_dynamic': dynamic_clearance(data),
    }


def write_report(bag_path: str | os.PathLike[str],
                 out_dir: str | os.PathLike[str] | None = None,
                 scenario: str | os.PathLike[str] | None = None, *,
                 namespace: str = '') -> dict[str, Any]:
    """Write ``summary.json`` and the PNG plots of a bag into ``out_dir``; return the summary.

    ``out_dir`` defaults to ``<bag>/../report`` (next to the bag directory of a run);
    ``namespace`` as for :func:`read_mission`. ``scenario``: the run's scenario file (dynamic
    obstacles), whose tracks the trajectory plot draws and whose obstacles the summary's
    dynamic entries are measured against.

    Raises:
        BagError: the bag is missing, not a bag, or corrupt; or ``out_dir`` cannot be written.
        wmr_sim.scenario.ScenarioError: the scenario file is refused.
    """
    from .report_plots import write_plots  # here: matplotlib only for those who plot

    bag_path = Path(bag_path)
    data = read_mission(bag_path, namespace)
    if scenario is not None:
        from .scenario import load_scenario

        data.scenario = load_scenario(scenario)
    out = Path(out_dir) if out_dir is not None else bag_path.resolve().parent / 'report'
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ReportError(f'cannot create the report directory {out}: {error}') from error
    summary = summarize(data)
    if data.scenario is not None:  # a dynamic run: static runs' summaries are unchanged
        summary.update(_json_values(dynamic_summary(data)))
    summary['plots'] = [p.name for p in write_plots(data, out)]
    try:
        (out / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False) + '\n',
                                          encoding='utf-8')
    except OSError as error:
        raise ReportError(f'cannot write {out / "summary.json"}: {error}') from error
    return summary
