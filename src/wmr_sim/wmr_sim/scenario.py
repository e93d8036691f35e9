"""Dynamic-obstacle scenario files: discs that appear, move and vanish, in sim time.

The thesis states its objective as the "control and path planning issues of WMR in dynamic
environment" (abstract; section 1.3, objectives 1 and 2; section 5.1) and credits ACO with
"real-time obstacle avoidance" (end of section 4.2), but its experiments only use static maps
of circles. A scenario file supplies the dynamic part: circular obstacles beside the static map,
each live from ``appear`` until ``vanish`` and moving along a piecewise-linear track. The world
node casts its LiDAR against them and checks the robot's contact with them; the mission's
report draws their tracks.

Format (YAML; lengths [m], times [s] of sim time, positions in the ``map`` frame)::

    obstacles:
      - radius: 1.0          # [m] > 0
        appear: 1.5          # [s] optional, default 0: not there before
        vanish: 30.0         # [s] optional, default never: gone from then on
        path: [[0.0, 12.0, 9.0]]          # [t, x, y]; one point: static
      - radius: 0.5
        path: [[0.0, 8.0, 14.0], [2.0, 8.0, 14.0], [16.0, 15.0, 8.0]]

An obstacle is live for ``appear <= t < vanish``. Its centre is interpolated linearly between
the path points, held at the first point before the first time and at the last point after the
last time. Nothing else is accepted: unknown keys, a radius that is not a number > 0, times
that are negative, not finite or not strictly increasing along a path, ``vanish <= appear``,
an empty path, booleans or strings where numbers belong, a file that is not a mapping, cannot
be read or is larger than ``max_bytes`` are all refused with one :class:`ScenarioError` that
names the file, the entry (``obstacles[i]``) and the reason; the world node maps it to exit
status 2.

    scenario = load_scenario('data/scenarios/blocker.yaml')
    discs = scenario.live_discs(t)        # (m, 3) x, y, radius of the obstacles live at t
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    'MAX_BYTES',
    'MAX_OBSTACLES',
    'MAX_PATH_POINTS',
    'DynamicObstacle',
    'Scenario',
    'ScenarioError',
    'dump_scenario',
    'load_scenario',
    'parse_scenario',
]

MAX_BYTES = 1 << 20  # [bytes] a scenario file larger than this is refused unread
MAX_OBSTACLES = 10_000
# Path points over all obstacles: YAML aliases can make a small file name one long path many
# times, so the work of validating it is bounded here, not by the file size.
MAX_PATH_POINTS = 200_000

_OBSTACLE_KEYS = ('radius', 'appear', 'vanish', 'path')
_TOP_KEYS = ('obstacles',)


class ScenarioError(ValueError):
    """A scenario file or document was refused; the message names the file, entry and reason."""


@dataclass(frozen=True, eq=False)
class DynamicObstacle:
    """One disc of a scenario.

    Attributes:
        radius: [m] > 0.
        appear: [s] sim time it appears at (live from then on).
        vanish: [s] sim time it vanishes at (``inf``: never).
        path: (k, 3) float, rows (t [s], x [m], y [m]), times strictly increasing.
    """

    radius: float
    appear: float
    vanish: float
    path: np.ndarray

    def __post_init__(self) -> None:
        path = np.array(self.path, dtype=float).reshape(-1, 3)
        path.setflags(write=False)
        object.__setattr__(self, 'path', path)

    def is_live(self, t: float) -> bool:
        return self.appear <= t < self.vanish

    def centre(self, t: float) -> tuple[float, float]:
        """[m] centre at sim time ``t`` [s] (held before the first and after the last point)."""
        times = self.path[:, 0]
        return (float(np.interp(t, times, self.path[:, 1])),
                float(np.interp(t, times, self.path[:, 2])))

    @property
    def max_speed(self) -> float:
        """[m/s] the largest speed along the path (0 for a static obstacle)."""
        if len(self.path) < 2:
            return 0.0
        steps = np.diff(self.path, axis=0)
        return float(np.max(np.hypot(steps[:, 1], steps[:, 2]) / steps[:, 0]))


@dataclass(frozen=True, eq=False)
class Scenario:
    """The dynamic obstacles of one scenario file, queried by sim time.

    Queries are vectorised over the obstacles (and over times where they take an array).
    """

    obstacles: tuple[DynamicObstacle, ...]
    source: str = '<scenario>'
    radii: np.ndarray = field(init=False, repr=False)  # (n,) [m]
    appear: np.ndarray = field(init=False, repr=False)  # (n,) [s]
    vanish: np.ndarray = field(init=False, repr=False)  # (n,) [s], inf = never
    # the paths padded to one length: times with +inf, positions with their last point
    _times: np.ndarray = field(init=False, repr=False)  # (n, k)
    _xy: np.ndarray = field(init=False, repr=False)  # (n, k, 2)
    _lengths: np.ndarray = field(init=False, repr=False)  # (n,) path points per obstacle

    def __post_init__(self) -> None:
        obstacles = tuple(self.obstacles)
        object.__setattr__(self, 'obstacles', obstacles)
        count = len(obstacles)
        longest = max((len(o.path) for o in obstacles), default=1)
        times = np.full((count, longest), np.inf)
        xy = np.zeros((count, longest, 2))
        for i, obstacle in enumerate(obstacles):
            k = len(obstacle.path)
            times[i, :k] = obstacle.path[:, 0]
            xy[i, :k] = obstacle.path[:, 1:]
            xy[i, k:] = obstacle.path[-1, 1:]
        arrays = {
            'radii': np.array([o.radius for o in obstacles], dtype=float),
            'appear': np.array([o.appear for o in obstacles], dtype=float),
            'vanish': np.array([o.vanish for o in obstacles], dtype=float),
            '_times': times, '_xy': xy,
            '_lengths': np.array([len(o.path) for o in obstacles], dtype=np.int64),
        }
        for name, array in arrays.items():
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def __len__(self) -> int:
        return len(self.obstacles)

    def live(self, t: float | np.ndarray) -> np.ndarray:
        """Which obstacles are live at ``t`` [s]: (n,) bool, or (m, n) for m times."""
        t = np.asarray(t, dtype=float)[..., None]
        return (self.appear <= t) & (t < self.vanish)

    def centres(self, t: float | np.ndarray) -> np.ndarray:
        """[m] every obstacle's centre at ``t`` [s], live or not: (n, 2), or (m, n, 2) for m
        times. Linear between path points, held before the first and after the last."""
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError(f'times must be finite seconds, got {t}')
        scalar = t.ndim == 0
        t = t.reshape(-1)
        count = len(self.obstacles)
        if count == 0:
            result = np.zeros((len(t), 0, 2))
            return result[0] if scalar else result
        # index of the last path point at or before t (-1: before the first point)
        before = np.sum(self._times[None, :, :] <= t[:, None, None], axis=2) - 1  # (m, n)
        last = self._lengths[None, :] - 1
        lower = np.clip(before, 0, last)
        upper = np.clip(before + 1, 0, last)
        rows = np.arange(count)[None, :]
        t0, t1 = self._times[rows, lower], self._times[rows, upper]
        span = t1 - t0
        moving = (before >= 0) & (before < last) & (span > 0.0)
        fraction = np.where(moving, (t[:, None] - t0) / np.where(moving, span, 1.0), 0.0)
        p0, p1 = self._xy[rows, lower], self._xy[rows, upper]
        result = p0 + fraction[..., None] * (p1 - p0)
        return result[0] if scalar else result

    def live_discs(self, t: float) -> np.ndarray:
        """(m, 3) float: x [m], y [m], radius [m] of the obstacles live at ``t`` [s]."""
        live = self.live(t)
        return np.column_stack((self.centres(t)[live], self.radii[live]))

    def live_indices(self, t: float) -> np.ndarray:
        """Indices (into ``obstacles``) of the obstacles live at ``t`` [s]."""
        return np.flatnonzero(self.live(t))

    def track(self, index: int, end: float | None = None) -> np.ndarray:
        """(k, 3) rows (t [s], x [m], y [m]): the piecewise-linear track of one obstacle while
        it is live, from ``appear`` to ``vanish`` (or to ``end`` [s], default the later of
        its last path time and ``appear``, when it never vanishes), for plotting."""
        obstacle = self.obstacles[index]
        start = obstacle.appear
        stop = obstacle.vanish if math.isfinite(obstacle.vanish) else \
            max(float(obstacle.path[-1, 0]), start)
        if end is not None:
            stop = min(stop, float(end))
        if stop < start:
            return np.zeros((0, 3))
        inside = obstacle.path[(obstacle.path[:, 0] > start) & (obstacle.path[:, 0] < stop), 0]
        times = np.concatenate(([start], inside, [stop] if stop > start else []))
        xy = np.array([obstacle.centre(t) for t in times]).reshape(-1, 2)
        return np.column_stack((times, xy))

    @property
    def max_speed(self) -> float:
        """[m/s] the largest speed of any obstacle (0 when none moves)."""
        return max((o.max_speed for o in self.obstacles), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as the YAML document's structure (omits default appear/vanish)."""
        entries = []
        for obstacle in self.obstacles:
            entry: dict[str, Any] = {'radius': float(obstacle.radius)}
            if obstacle.appear != 0.0:
                entry['appear'] = float(obstacle.appear)
            if math.isfinite(obstacle.vanish):
                entry['vanish'] = float(obstacle.vanish)
            entry['path'] = [[float(v) for v in row] for row in obstacle.path]
            entries.append(entry)
        return {'obstacles': entries}


# --- parsing ----------------------------------------------------------------------------------

def _fail(source: str, where: str, reason: str) -> ScenarioError:
    place = f': {where}' if where else ''
    return ScenarioError(f"scenario '{source}'{place}: {reason}")


def _number(value: Any, source: str, where: str, what: str) -> float:
    """A finite int/float (bool and strings refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, where, f'{what} must be a number, got {value!r}')
    try:
        number = float(value)
    except OverflowError:  # an integer too large for a float
        number = math.inf
    if not math.isfinite(number):
        raise _fail(source, where, f'{what} must be finite, got {value!r}')
    return number


def _parse_path(value: Any, source: str, where: str, budget: list[int]) -> np.ndarray:
    if not isinstance(value, list):
        raise _fail(source, where, f'path must be a list of [t, x, y] points, got {value!r}')
    if not value:
        raise _fail(source, where, 'path is empty: give at least one [t, x, y] point')
    budget[0] -= len(value)
    if budget[0] < 0:
        raise _fail(source, where, f'more than {MAX_PATH_POINTS} path points in the file')
    rows = []
    for j, point in enumerate(value):
        at = f'{where}.path[{j}]'
        if not isinstance(point, list) or len(point) != 3:
            raise _fail(source, at, f'a path point must be [t, x, y], got {point!r}')
        t, x, y = (_number(v, source, at, name) for v, name in zip(point, ('t', 'x', 'y')))
        if t < 0.0:
            raise _fail(source, at, f't must be >= 0 s (sim time), got {t}')
        if rows and t <= rows[-1][0]:
            raise _fail(source, at, f'times must be strictly increasing, got t={t} after '
                                    f't={rows[-1][0]}')
        rows.append((t, x, y))
    return np.array(rows, dtype=float)


def _parse_obstacle(entry: Any, source: str, where: str, budget: list[int]) -> DynamicObstacle:
    if not isinstance(entry, dict):
        raise _fail(source, where, f'an obstacle must be a mapping of {", ".join(_OBSTACLE_KEYS)}'
                                   f', got {entry!r}')
    unknown = [str(key) for key in entry if key not in _OBSTACLE_KEYS]
    if unknown:
        raise _fail(source, where, f"unknown key(s) {', '.join(map(repr, unknown))}; an obstacle "
                                   f"has {', '.join(_OBSTACLE_KEYS)}")
    for key in ('radius', 'path'):
        if key not in entry:
            raise _fail(source, where, f"'{key}' is missing")
    radius = _number(entry['radius'], source, where, 'radius')
    if radius <= 0.0:
        raise _fail(source, where, f'radius must be > 0 m, got {radius}')
    appear = _number(entry.get('appear', 0.0), source, where, 'appear')
    if appear < 0.0:
        raise _fail(source, where, f'appear must be >= 0 s (sim time), got {appear}')
    vanish = math.inf
    if 'vanish' in entry:
        if isinstance(entry['vanish'], float) and math.isinf(entry['vanish']):
            raise _fail(source, where, 'vanish must be finite; leave it out for never')
        vanish = _number(entry['vanish'], source, where, 'vanish')
        if vanish <= appear:
            raise _fail(source, where, f'vanish ({vanish} s) must be after appear ({appear} s)')
    path = _parse_path(entry['path'], source, where, budget)
    return DynamicObstacle(radius, appear, vanish, path)


def parse_scenario(document: Any, source: str = '<string>') -> Scenario:
    """A :class:`Scenario` from a parsed YAML document (``source`` names it in errors).

    Raises:
        ScenarioError: the document breaks the format (see the module docstring).
    """
    if document is None:
        raise _fail(source, '', "the file is empty; expected a mapping with an 'obstacles' list")
    if not isinstance(document, dict):
        raise _fail(source, '', f"must be a mapping with an 'obstacles' list, "
                                f'got {type(document).__name__}')
    unknown = [str(key) for key in document if key not in _TOP_KEYS]
    if unknown:
        raise _fail(source, '', f"unknown key(s) {', '.join(map(repr, unknown))}; "
                                "a scenario has only 'obstacles'")
    if 'obstacles' not in document:
        raise _fail(source, '', "'obstacles' is missing")
    entries = document['obstacles']
    if entries is None:
        entries = []
    if not isinstance(entries, list):
        raise _fail(source, 'obstacles', f'must be a list, got {type(entries).__name__}')
    if len(entries) > MAX_OBSTACLES:
        raise _fail(source, 'obstacles', f'{len(entries)} obstacles; at most {MAX_OBSTACLES}')
    budget = [MAX_PATH_POINTS]
    obstacles = tuple(_parse_obstacle(entry, source, f'obstacles[{i}]', budget)
                      for i, entry in enumerate(entries))
    return Scenario(obstacles, source)


def load_scenario(path: str | os.PathLike[str], max_bytes: int = MAX_BYTES) -> Scenario:
    """Read and validate a scenario file.

    Raises:
        ScenarioError: the file does not exist, cannot be read, is larger than ``max_bytes``,
            is not YAML, or breaks the format.
    """
    path = Path(path)
    source = str(path)
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise _fail(source, '', f'the file is {size} bytes; at most {max_bytes} are read')
        with path.open('rb') as stream:
            raw = stream.read(max_bytes + 1)
    except FileNotFoundError:
        raise _fail(source, '', 'the file does not exist') from None
    except IsADirectoryError:
        raise _fail(source, '', 'is a directory, not a file') from None
    except OSError as error:
        raise _fail(source, '', f'cannot be read: {error.strerror or error}') from None
    if len(raw) > max_bytes:  # grew between stat and read, or a special file
        raise _fail(source, '', f'more than {max_bytes} bytes; at most {max_bytes} are read')
    try:
        document = yaml.safe_load(raw.decode('utf-8'))
    except UnicodeDecodeError:
        raise _fail(source, '', 'is not UTF-8 text') from None
    except RecursionError:
        raise _fail(source, '', 'is nested too deeply to be a scenario') from None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        line = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(error, 'problem', None) or str(error)
        raise _fail(source, '', f'is not valid YAML{line}: {problem}') from None
    return parse_scenario(document, source)


class _FlowList(list):
    """A list dumped in flow style ([t, x, y]) so paths stay one point per line."""


def _flow_list(dumper: yaml.SafeDumper, data: _FlowList) -> yaml.Node:
    return dumper.represent_sequence('tag:yaml.org,2002:seq', data, flow_style=True)


class _ScenarioDumper(yaml.SafeDumper):
    pass


_ScenarioDumper.add_representer(_FlowList, _flow_list)


def dump_scenario(scenario: Scenario, header: str = '') -> str:
    """YAML text of ``scenario`` that :func:`parse_scenario` reads back to the same values;
    ``header`` (lines without the ``#``) is written as a comment on top."""
    document = scenario.to_dict()
    for entry in document['obstacles']:
        entry['path'] = [_FlowList(row) for row in entry['path']]
    text = yaml.dump(document, Dumper=_ScenarioDumper, sort_keys=False, default_flow_style=False)
    comment = ''.join(f'# {line}'.rstrip() + '\n' for line in header.splitlines())
    return comment + text
