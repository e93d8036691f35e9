"""A simulated 2-D LiDAR: ray casting against a static occupancy grid and live discs.

What the world node publishes as ``/scan`` (sensor_msgs/LaserScan) from the robot's true pose.
Each beam is cast from the pose with :func:`wmr_planner.raytrace.cast_ray` (exact grid
traversal, the cells being closed squares of side ``resolution``) and intersected in closed
form with every live disc; its range is the nearer hit.

Conventions:

* beam ``i`` points at ``angle_min + i * angle_increment`` [rad] in the robot frame
  (``base_link``, REP-103: x forward, counter-clockwise positive); the defaults are 360 beams
  over 2 pi starting behind the robot (``angle_min = -pi``), so beam 180 looks straight ahead;
* REP-117 for what is not a measurement: no hit within ``range_max`` is ``+inf``; a hit closer
  than ``range_min`` (the sensor inside or touching an obstacle) is ``-inf``; every other beam
  is a real number in [``range_min``, ``range_max``];
* Gaussian range noise of standard deviation ``noise_std`` [m] from the scanner's own seeded
  generator is added to those real ranges, which are then kept inside [range_min, range_max]
  (a measurement never turns into a non-measurement by noise). One normal deviate is drawn
  per beam per scan, hit or not, so a seed names the whole sequence of scans.

Defaults are Nav2/TurtleBot-like (a 360-beam scanner, 0.12 m minimum range) with the 10 m
maximum range and 10 Hz of issue 12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_common.geometry import checked_grid
from wmr_planner.raytrace import cast_ray

__all__ = ['LidarParams', 'Lidar', 'cast_scan']


@dataclass(frozen=True)
class LidarParams:
    """A 2-D scanner (sensor_msgs/LaserScan fields of the same names)."""

    beams: int = 360
    angle_min: float = -math.pi  # [rad] angle of beam 0 in base_link
    angle_increment: float = 2.0 * math.pi / 360  # [rad] between beams
    range_min: float = 0.12  # [m] closer hits are -inf (REP-117)
    range_max: float = 10.0  # [m] farther (or no) hits are +inf (REP-117)
    noise_std: float = 0.01  # [m] standard deviation of the Gaussian range noise; 0 = none
    update_rate: float = 10.0  # [Hz] scans per second of sim time (LaserScan.scan_time = 1/rate)

    def __post_init__(self) -> None:
        if isinstance(self.beams, bool) or not isinstance(self.beams, int) or self.beams < 1:
            raise ValueError(f'beams must be an integer >= 1, got {self.beams!r}')
        for name in ('angle_min', 'angle_increment', 'range_min', 'range_max', 'noise_std',
                     'update_rate'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        if self.angle_increment <= 0.0:
            raise ValueError(f'angle_increment must be > 0 rad, got {self.angle_increment}')
        if self.beams * self.angle_increment > 2.0 * math.pi + 1e-9:
            raise ValueError(f'{self.beams} beams of {self.angle_increment} rad cover more than '
                             '2 pi')
        if not 0.0 <= self.range_min < self.range_max:
            raise ValueError('need 0 <= range_min < range_max, got '
                             f'{self.range_min} and {self.range_max}')
        if self.noise_std < 0.0:
            raise ValueError(f'noise_std must be >= 0 m, got {self.noise_std}')
        if self.update_rate <= 0.0:
            raise ValueError(f'update_rate must be > 0 Hz, got {self.update_rate}')

    @property
    def angle_max(self) -> float:
        """[rad] angle of the last beam (LaserScan.angle_max)."""
        return self.angle_min + (self.beams - 1) * self.angle_increment

    @property
    def scan_time(self) -> float:
        """[s] between scans (LaserScan.scan_time)."""
        return 1.0 / self.update_rate

    @property
    def angles(self) -> np.ndarray:
        """(beams,) [rad] each beam's angle in base_link."""
        return self.angle_min + np.arange(self.beams) * self.angle_increment


@njit(cache=True, nogil=True)
def _disc_hit(x: float, y: float, cos_a: float, sin_a: float, discs: np.ndarray) -> float:
    """[m] distance along the ray to the nearest disc (0 from inside one; inf: none)."""
    nearest = np.inf
    for k in range(discs.shape[0]):
        rx, ry = x - discs[k, 0], y - discs[k, 1]
        radius = discs[k, 2]
        gap = rx * rx + ry * ry - radius * radius  # > 0 outside the disc
        if gap <= 0.0:
            return 0.0
        half_b = rx * cos_a + ry * sin_a
        if half_b >= 0.0:
            continue  # the centre is behind (or beside) the start: no hit ahead from outside
        discriminant = half_b * half_b - gap
        if discriminant < 0.0:
            continue
        # the nearer root, written to avoid cancellation: gap / (-b + sqrt(b^2 - c))
        hit = gap / (-half_b + math.sqrt(discriminant))
        nearest = min(nearest, hit)
    return nearest


@njit(cache=True, nogil=True)
def _cast_scan(blocked: np.ndarray, origin_x: float, origin_y: float, resolution: float,
               x: float, y: float, theta: float, angles: np.ndarray, range_max: float,
               discs: np.ndarray) -> np.ndarray:
    ranges = np.empty(angles.shape[0])
    no_cells = np.empty(0, dtype=np.int64)  # (a global array would be read-only in numba)
    for i in range(angles.shape[0]):
        cos_a, sin_a = math.cos(theta + angles[i]), math.sin(theta + angles[i])
        _, grid_hit, _ = cast_ray(blocked, origin_x, origin_y, resolution, x, y, cos_a, sin_a,
                                  range_max, True, no_cells)
        hit = min(grid_hit, _disc_hit(x, y, cos_a, sin_a, discs))
        ranges[i] = hit if hit <= range_max else np.inf  # the grid walk stops at range_max
    return ranges


def cast_scan(blocked: np.ndarray, resolution: float, origin: tuple[float, float],
              pose: tuple[float, float, float], angles: np.ndarray, range_max: float,
              discs: np.ndarray | None = None) -> np.ndarray:
    """Exact distance [m] along each beam to the first blocked cell or disc, ``inf`` beyond
    ``range_max`` (no noise, no range_min).

    Args:
        blocked: (height, width) bool, row 0 at the bottom (nav_msgs/OccupancyGrid layout).
        resolution: [m/cell]; origin: [m] lower-left corner of cell (0, 0).
        pose: (x [m], y [m], theta [rad]) of the scanner in the map frame.
        angles: [rad] beam angles relative to theta.
        discs: (m, 3) x, y, radius [m] of the live discs (None: none).
    """
    blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
    if blocked.ndim != 2:
        raise ValueError(f'blocked must be a 2-D grid, got shape {blocked.shape}')
    discs = np.zeros((0, 3)) if discs is None else \
        np.ascontiguousarray(np.asarray(discs, dtype=float).reshape(-1, 3))
    x, y, theta = (float(v) for v in pose)
    if not all(math.isfinite(v) for v in (x, y, theta)):
        raise ValueError(f'pose must be finite, got {pose}')
    return _cast_scan(blocked, float(origin[0]), float(origin[1]), float(resolution), x, y,
                      theta, np.ascontiguousarray(angles, dtype=float), float(range_max), discs)


class Lidar:
    """A scanner over one static grid; each :meth:`scan` draws fresh noise from its seed.

    Args:
        blocked: (height, width) bool, the static map's occupied cells (row 0 at the bottom).
        resolution: [m/cell] > 0; origin: [m] map-frame lower-left corner of cell (0, 0).
        params: the scanner; seed: of its noise generator (same seed, same scans).
    """

    def __init__(self, blocked: np.ndarray, resolution: float,
                 origin: tuple[float, float] = (0.0, 0.0), params: LidarParams = LidarParams(),
                 seed: int = 0) -> None:
        self.blocked, self.resolution, self.origin = checked_grid(blocked, resolution, origin,
                                                                  'blocked')
        self.params = params
        self._angles = params.angles
        self._rng = np.random.default_rng(seed)

    def true_ranges(self, pose: tuple[float, float, float],
                    discs: np.ndarray | None = None) -> np.ndarray:
        """Noise-free ranges [m] with REP-117's -inf / +inf (beams, ) float64."""
        ranges = cast_scan(self.blocked, self.resolution, self.origin, pose, self._angles,
                           self.params.range_max, discs)
        ranges[ranges < self.params.range_min] = -np.inf
        return ranges

    def scan(self, pose: tuple[float, float, float],
             discs: np.ndarray | None = None) -> np.ndarray:
        """One scan from ``pose`` (x [m], y [m], theta [rad]) among the live ``discs`` (m, 3):
        (beams,) float64 ranges [m], noisy, with REP-117's -inf / +inf."""
        ranges = self.true_ranges(pose, discs)
        noise = self._rng.normal(0.0, 1.0, ranges.shape[0]) * self.params.noise_std
        valid = np.isfinite(ranges)
        ranges[valid] = np.clip(ranges[valid] + noise[valid], self.params.range_min,
                                self.params.range_max)
        return ranges
