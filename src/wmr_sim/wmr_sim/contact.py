"""Contact of the robot's disc with the static map's cells and the live dynamic discs.

The world node calls :meth:`ContactDetector.update` at every tick with the robot's true
position; every contact that begins is recorded (time, place, what was touched) and counted.
Geometry, exact:

* a static obstacle is an occupied cell, the closed square of side ``resolution``; the
  distance from the robot's centre to it is ``hypot(max(|dx| - h, 0), max(|dy| - h, 0))``
  (``dx, dy`` from the cell's centre, ``h`` half the side), 0 inside;
* a dynamic obstacle is a disc; the distance from the centre to it is
  ``hypot(dx, dy) - radius``, negative inside;
* the robot is the disc of ``robot_radius`` about its centre (default 0.3 m: the thesis
  robot's 0.5 m wheel separation plus wheels and frame); its *clearance* to an obstacle is
  that distance minus ``robot_radius``, and it is in contact when the clearance is <= 0.

A contact is counted once from its start to its end: with the static map as one object (the
robot sliding along a wall from cell to cell is one contact) and with each dynamic obstacle
as its own (by its index in the scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wmr_common.geometry import checked_grid

__all__ = ['ROBOT_RADIUS', 'Contact', 'ContactDetector', 'CellDistance', 'distance_to_cells',
           'distance_to_discs']

ROBOT_RADIUS = 0.3  # [m]

STATIC = 'static'
DYNAMIC = 'dynamic'


@dataclass(frozen=True)
class CellDistance:
    """The nearest occupied cell to a point.

    Attributes:
        distance: [m] from the point to the cell's square (0 inside; inf: none in reach).
        cell: (ix, iy) of that cell, None if there is none.
        point: [m] the nearest point of its square (the point itself when inside).
    """

    distance: float
    cell: tuple[int, int] | None
    point: tuple[float, float] | None


def distance_to_cells(x: float, y: float, blocked: np.ndarray, resolution: float,
                      origin: tuple[float, float], reach: float) -> CellDistance:
    """Exact distance [m] from (x, y) to the nearest blocked cell within ``reach`` [m].

    Only the cells whose squares could lie within ``reach`` are looked at, so the cost
    depends on ``reach / resolution``, not on the map. Cells outside the map are free.
    """
    height, width = blocked.shape
    gx, gy = (x - origin[0]) / resolution, (y - origin[1]) / resolution
    span = reach / resolution
    # one cell more on each side, so a square exactly ``reach`` away is looked at too
    x0, x1 = max(int(math.floor(gx - span)) - 1, 0), min(int(math.floor(gx + span)), width - 1)
    y0, y1 = max(int(math.floor(gy - span)) - 1, 0), min(int(math.floor(gy + span)), height - 1)
    if x0 > x1 or y0 > y1:
        return CellDistance(math.inf, None, None)
    rows, cols = np.nonzero(blocked[y0:y1 + 1, x0:x1 + 1])
    if len(rows) == 0:
        return CellDistance(math.inf, None, None)
    cols, rows = cols + x0, rows + y0
    # nearest point of each square, in cell units: the point clamped into [ix, ix + 1]
    near_x = np.clip(gx, cols, cols + 1.0)
    near_y = np.clip(gy, rows, rows + 1.0)
    distances = np.hypot(near_x - gx, near_y - gy) * resolution
    best = int(np.argmin(distances))
    if distances[best] > reach:
        return CellDistance(math.inf, None, None)
    return CellDistance(float(distances[best]), (int(cols[best]), int(rows[best])),
                        (origin[0] + float(near_x[best]) * resolution,
                         origin[1] + float(near_y[best]) * resolution))


def distance_to_discs(x: float, y: float, discs: np.ndarray) -> np.ndarray:
    """(m,) [m] from (x, y) to the edge of each disc of ``discs`` (m, 3: x, y, radius);
    negative inside."""
    discs = np.asarray(discs, dtype=float).reshape(-1, 3)
    return np.hypot(discs[:, 0] - x, discs[:, 1] - y) - discs[:, 2]


@dataclass(frozen=True)
class Contact:
    """One contact, recorded when it begins.

    Attributes:
        time: [s] sim time.
        x, y: [m] the robot's centre (map frame).
        kind: 'static' (a map cell) or 'dynamic' (a scenario obstacle).
        obstacle: the cell (ix, iy) for 'static', the scenario index for 'dynamic'.
        point: [m] the touched obstacle's point nearest the robot's centre.
        clearance: [m] <= 0, the robot's clearance then (minus the overlap).
    """

    time: float
    x: float
    y: float
    kind: str
    obstacle: tuple[int, int] | int
    point: tuple[float, float]
    clearance: float

    def describe(self) -> str:
        """One line for the log."""
        what = f'map cell {self.obstacle}' if self.kind == STATIC else \
            f'dynamic obstacle {self.obstacle}'
        return (f'contact at t={self.time:.3f} s: robot at ({self.x:.3f}, {self.y:.3f}) m '
                f'touches {what} at ({self.point[0]:.3f}, {self.point[1]:.3f}) m, '
                f'overlap {-self.clearance:.3f} m')


class ContactDetector:
    """Detects and records the contacts of the robot's disc along its trajectory.

    Args:
        blocked: (height, width) bool, the static map's occupied cells (row 0 at the bottom).
        resolution: [m/cell]; origin: [m] map-frame lower-left corner of cell (0, 0).
        robot_radius: [m] the robot's disc.
        reach: [m] how far from the robot :meth:`clearances` looks for static cells (farther
            ones are reported as ``inf``); at least ``robot_radius``.
    """

    def __init__(self, blocked: np.ndarray, resolution: float,
                 origin: tuple[float, float] = (0.0, 0.0), robot_radius: float = ROBOT_RADIUS,
                 reach: float = 2.0) -> None:
        self.blocked, self.resolution, self.origin = checked_grid(blocked, resolution, origin,
                                                                  'blocked')
        if not (math.isfinite(robot_radius) and robot_radius > 0.0):
            raise ValueError(f'robot_radius must be a finite number > 0 m, got {robot_radius}')
        if not (math.isfinite(reach) and reach >= robot_radius):
            raise ValueError(f'reach must be finite and >= robot_radius, got {reach}')
        self.robot_radius = float(robot_radius)
        self.reach = float(reach)
        self.contacts: list[Contact] = []
        self._touching: set[tuple[str, object]] = set()

    @property
    def count(self) -> int:
        """Contacts begun so far."""
        return len(self.contacts)

    @property
    def in_contact(self) -> bool:
        """Whether the robot touched anything at the last update."""
        return bool(self._touching)

    def clearances(self, x: float, y: float,
                   discs: np.ndarray | None = None) -> tuple[float, np.ndarray]:
        """The robot's clearance [m] to the static map (inf beyond ``reach``) and to each
        disc (m,), at centre (x, y)."""
        static = distance_to_cells(x, y, self.blocked, self.resolution, self.origin,
                                   self.reach).distance
        dynamic = distance_to_discs(x, y, np.zeros((0, 3)) if discs is None else discs)
        return static - self.robot_radius, dynamic - self.robot_radius

    def update(self, time: float, x: float, y: float, discs: np.ndarray | None = None,
               indices: np.ndarray | None = None) -> list[Contact]:
        """Check the robot at (x, y) [m] at sim time ``time`` [s] among the live ``discs``
        (m, 3) whose scenario indices are ``indices`` (default 0..m-1); returns the contacts
        that begin now (also appended to :attr:`contacts`)."""
        if not all(math.isfinite(v) for v in (time, x, y)):
            raise ValueError(f'time and position must be finite, got {time}, {x}, {y}')
        discs = np.zeros((0, 3)) if discs is None else np.asarray(discs, dtype=float)
        discs = discs.reshape(-1, 3)
        indices = np.arange(len(discs)) if indices is None else np.asarray(indices)
        if len(indices) != len(discs):
            raise ValueError(f'{len(indices)} indices for {len(discs)} discs')
        touching: dict[tuple[str, object], Contact] = {}
        nearest = distance_to_cells(x, y, self.blocked, self.resolution, self.origin,
                                    self.robot_radius)
        if nearest.cell is not None and nearest.distance <= self.robot_radius:
            touching[(STATIC, None)] = Contact(time, x, y, STATIC, nearest.cell, nearest.point,
                                               nearest.distance - self.robot_radius)
        gaps = distance_to_discs(x, y, discs) - self.robot_radius
        for k in np.flatnonzero(gaps <= 0.0):
            cx, cy, radius = discs[k]
            away = math.hypot(x - cx, y - cy)
            # the disc's point nearest the robot's centre (its centre itself if they coincide)
            point = (cx + (x - cx) * radius / away, cy + (y - cy) * radius / away) \
                if away > 0.0 else (float(cx), float(cy))
            touching[(DYNAMIC, int(indices[k]))] = Contact(
                time, x, y, DYNAMIC, int(indices[k]), (float(point[0]), float(point[1])),
                float(gaps[k]))
        begun = [contact for key, contact in touching.items() if key not in self._touching]
        self._touching = set(touching)
        self.contacts.extend(begun)
        return begun
