"""Independent ground truth for dynamic-environment tests: how close recorded robot positions
came to a scenario's obstacles. A helper for test modules (``from support.dynamic_truth import
...``), not a test module itself.

Written apart from the code it checks: it reads the scenario YAML itself (no
``wmr_sim.scenario``), interpolates each obstacle's track with ``numpy.interp`` and measures
distances with shapely (static cells) and a plain formula (discs), never with
``wmr_sim.contact``. A graph test feeds it the ``/odom`` positions from the bag::

    truth = clearances(times, positions, 'scenario.yaml', blocked, resolution, origin)
    assert truth.dynamic_min > robot_radius + truth.sampling_slack

Distances are from the robot's centre to the obstacle's edge (0 inside a cell, negative
inside a disc), at the recorded samples only: between two samples the robot may have come
closer by up to half the distance it moved between them plus what the obstacle moved, which
``sampling_slack`` bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import yaml


@dataclass(frozen=True)
class Nearest:
    """The closest approach to one obstacle (or kind): distance [m], when [s], where [m]."""

    distance: float
    time: float
    x: float
    y: float


@dataclass(frozen=True)
class Clearances:
    """Closest approaches. ``dynamic`` maps each scenario obstacle's index to its Nearest
    (obstacles never live at a recorded time are absent)."""

    static: Nearest | None
    dynamic: dict[int, Nearest] = field(default_factory=dict)
    sampling_slack: float = 0.0  # [m] how much closer the truth can be between samples

    @property
    def static_min(self) -> float:
        return math.inf if self.static is None else self.static.distance

    @property
    def dynamic_min(self) -> float:
        return min((n.distance for n in self.dynamic.values()), default=math.inf)

    def touched(self, robot_radius: float) -> list[str]:
        """What the robot's disc touched at a recorded sample: 'static', 'obstacles[i]'."""
        hits = ['static'] if self.static_min <= robot_radius else []
        return hits + [f'obstacles[{i}]' for i, n in sorted(self.dynamic.items())
                       if n.distance <= robot_radius]


def read_obstacles(path: str | Path) -> list[dict]:
    """Each obstacle as {'radius', 'appear', 'vanish', 'times', 'xs', 'ys'}, defaults filled
    in as the format states them (appear 0, vanish never)."""
    document = yaml.safe_load(Path(path).read_text())
    obstacles = []
    for entry in document.get('obstacles') or []:
        track = np.asarray(entry['path'], dtype=float).reshape(-1, 3)
        obstacles.append({'radius': float(entry['radius']),
                          'appear': float(entry.get('appear', 0.0)),
                          'vanish': float(entry.get('vanish', math.inf)),
                          'times': track[:, 0], 'xs': track[:, 1], 'ys': track[:, 2]})
    return obstacles


def cell_squares(blocked: np.ndarray, resolution: float, origin=(0.0, 0.0)):
    """The union of the occupied cells' squares (row 0 at the bottom)."""
    rows, cols = np.nonzero(np.asarray(blocked, dtype=bool))
    x0 = origin[0] + cols * resolution
    y0 = origin[1] + rows * resolution
    return shapely.union_all(shapely.box(x0, y0, x0 + resolution, y0 + resolution))


def clearances(times, positions, scenario: str | Path | None = None, blocked=None,
               resolution: float = 1.0, origin=(0.0, 0.0)) -> Clearances:
    """Closest approach of the recorded (times (n,) [s], positions (n, 2) [m]) to the static
    map's cells (if ``blocked`` is given) and to each obstacle of the ``scenario`` file."""
    times = np.asarray(times, dtype=float).reshape(-1)
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    assert len(times) == len(positions) > 0
    static = None
    if blocked is not None and np.any(blocked):
        squares = cell_squares(blocked, resolution, origin)
        distances = shapely.distance(shapely.points(positions), squares)
        k = int(np.argmin(distances))
        static = Nearest(float(distances[k]), float(times[k]), *map(float, positions[k]))
    dynamic, slack = {}, 0.0
    steps = np.hypot(*np.diff(positions, axis=0).T) if len(positions) > 1 else np.zeros(1)
    robot_slack = float(np.max(steps, initial=0.0)) / 2.0
    for index, obstacle in enumerate(read_obstacles(scenario) if scenario else []):
        live = (times >= obstacle['appear']) & (times < obstacle['vanish'])
        if not live.any():
            continue
        cx = np.interp(times[live], obstacle['times'], obstacle['xs'])
        cy = np.interp(times[live], obstacle['times'], obstacle['ys'])
        gaps = np.hypot(positions[live, 0] - cx, positions[live, 1] - cy) - obstacle['radius']
        k = int(np.argmin(gaps))
        dynamic[index] = Nearest(float(gaps[k]), float(times[live][k]),
                                 *map(float, positions[live][k]))
        if len(times) > 1:
            legs = np.hypot(np.diff(obstacle['xs']), np.diff(obstacle['ys']))
            spans = np.diff(obstacle['times'])
            fastest = float(np.max(legs / spans)) if len(spans) else 0.0
            slack = max(slack, fastest * float(np.max(np.diff(times))) / 2.0)
    return Clearances(static, dynamic, robot_slack + slack)
