"""Simulated LiDAR speed on a real-scale map: the numba DDA against straightforward casters.

The map is 1296 x 1296 cells of 0.05 m (1.68 M cells, a 64.8 m square floor): outer walls, a
grid of interior walls with door gaps, and 400 random boxes (seed 1). Scans are cast from 40
random free poses (seed 2) with the default scanner (360 beams, range_max 10 m) among 10
discs, as the world node does at 10 Hz of sim time. Three casters, in the same run:

- ``numba DDA``: ``wmr_sim.lidar`` (exact traversal, ``wmr_planner.raytrace``);
- ``python DDA`` (baseline): the same traversal written in plain Python, one beam at a time
  (exact; what one would write first), on the first 4 poses;
- ``numpy march`` (baseline): every beam sampled each resolution / 4 along its length at
  once with numpy (vectorised but approximate: it can step over a corner), on every pose.

It prints the median time per scan of each, its ratio to the numba DDA in the same run, the
share of the 100 ms a 10 Hz scanner has (and of 25 ms, the wall time of a 10 Hz sim-time scan
at the mission's real-time factor 4), and the largest range difference of each baseline from
the numba DDA (0 expected for the python DDA). It also times what the planner does with each
scan, ``wmr_planner.obstacle_layer.ObstacleLayer.update`` on the same map (Nav2's default 2.5 m
marking and 3 m clearing ranges, and 10 m for both). Absolute times depend on the machine.

    python bench/lidar_bench.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from wmr_planner.obstacle_layer import ObstacleLayer, ObstacleLayerParams
from wmr_sim.lidar import Lidar, LidarParams

SIDE = 1296  # [cells]
RESOLUTION = 0.05  # [m/cell]
ORIGIN = (-10.0, -5.0)  # [m]


def office_map(seed: int = 1) -> np.ndarray:
    """(SIDE, SIDE) bool: walls every 6 m with 1 m door gaps, and random boxes."""
    rng = np.random.default_rng(seed)
    blocked = np.zeros((SIDE, SIDE), dtype=bool)
    wall = 4  # [cells] 0.2 m thick
    blocked[:wall, :] = blocked[-wall:, :] = True
    blocked[:, :wall] = blocked[:, -wall:] = True
    room = int(6.0 / RESOLUTION)
    door = int(1.0 / RESOLUTION)
    for start in range(room, SIDE - wall, room):
        blocked[start:start + wall, :] = True
        blocked[:, start:start + wall] = True
        for gap in range(room // 2, SIDE, room):  # a door in the middle of every wall
            blocked[start:start + wall, gap:gap + door] = False
            blocked[gap:gap + door, start:start + wall] = False
    for _ in range(400):
        w, h = rng.integers(4, 24, size=2)
        x, y = rng.integers(0, SIDE - 24, size=2)
        blocked[y:y + h, x:x + w] = True
    return blocked


def free_poses(blocked: np.ndarray, count: int, seed: int = 2) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < count:
        ix, iy = rng.integers(0, SIDE, size=2)
        if not blocked[max(iy - 8, 0):iy + 8, max(ix - 8, 0):ix + 8].any():  # 0.4 m clear
            poses.append((ORIGIN[0] + (ix + 0.5) * RESOLUTION,
                          ORIGIN[1] + (iy + 0.5) * RESOLUTION, float(rng.uniform(-math.pi,
                                                                                 math.pi))))
    return poses


def python_dda(blocked, pose, angles, range_max, discs) -> np.ndarray:
    """The exact traversal in plain Python (the baseline), one beam at a time."""
    height, width = blocked.shape
    x, y, theta = pose
    gx, gy = (x - ORIGIN[0]) / RESOLUTION, (y - ORIGIN[1]) / RESOLUTION
    limit = range_max / RESOLUTION
    ranges = []
    for angle in angles:
        c, s = math.cos(theta + angle), math.sin(theta + angle)
        ix, iy = int(gx), int(gy)
        step_x, step_y = (1 if c > 0 else -1), (1 if s > 0 else -1)
        edge_x, edge_y = (ix + 1 if c > 0 else ix), (iy + 1 if s > 0 else iy)
        t, hit = 0.0, math.inf
        while t <= limit and 0 <= ix < width and 0 <= iy < height:
            if blocked[iy, ix]:
                hit = t * RESOLUTION
                break
            t_x = (edge_x - gx) / c if c else math.inf
            t_y = (edge_y - gy) / s if s else math.inf
            if t_x < t_y:
                ix, edge_x, t = ix + step_x, edge_x + step_x, t_x
            else:
                iy, edge_y, t = iy + step_y, edge_y + step_y, t_y
        for cx, cy, radius in discs:
            dx, dy = cx - x, cy - y
            along = dx * c + dy * s
            across_sq = dx * dx + dy * dy - along * along
            if along > 0 and across_sq <= radius * radius:
                hit = min(hit, along - math.sqrt(radius * radius - across_sq))
        ranges.append(hit if hit <= range_max else math.inf)
    return np.array(ranges)


def numpy_march(blocked, pose, angles, range_max, discs) -> np.ndarray:
    """Every beam sampled each resolution / 4 at once (the vectorised baseline)."""
    x, y, theta = pose
    steps = np.arange(0.0, range_max, RESOLUTION / 4)  # (k,)
    directions = theta + angles  # (b,)
    xs = x + np.cos(directions)[:, None] * steps  # (b, k)
    ys = y + np.sin(directions)[:, None] * steps
    ix = np.floor((xs - ORIGIN[0]) / RESOLUTION).astype(np.int64)
    iy = np.floor((ys - ORIGIN[1]) / RESOLUTION).astype(np.int64)
    inside = (ix >= 0) & (ix < SIDE) & (iy >= 0) & (iy < SIDE)
    hits = np.zeros_like(inside)
    hits[inside] = blocked[iy[inside], ix[inside]]
    for cx, cy, radius in discs:
        hits |= (xs - cx) ** 2 + (ys - cy) ** 2 <= radius * radius
    first = np.argmax(hits, axis=1)
    return np.where(hits.any(axis=1), steps[first], np.inf)


def median_time(function, runs) -> tuple[float, list[np.ndarray]]:
    times, results = [], []
    for args in runs:
        began = time.perf_counter()
        results.append(function(*args))
        times.append(time.perf_counter() - began)
    return float(np.median(times)), results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer poses (for the test)')
    args = parser.parse_args(argv)
    blocked = office_map()
    params = LidarParams(noise_std=0.0)
    lidar = Lidar(blocked, RESOLUTION, ORIGIN, params)
    poses = free_poses(blocked, 8 if args.quick else 40)
    rng = np.random.default_rng(3)
    discs = np.column_stack((rng.uniform(ORIGIN[0], ORIGIN[0] + SIDE * RESOLUTION, 10),
                             rng.uniform(ORIGIN[1], ORIGIN[1] + SIDE * RESOLUTION, 10),
                             rng.uniform(0.2, 0.5, 10)))
    # place half the discs 1-4 m in front of poses, so beams do meet them
    for k in range(5):
        px, py, heading = poses[k]
        discs[k, :2] = (px + (1.0 + k * 0.7) * math.cos(heading),
                        py + (1.0 + k * 0.7) * math.sin(heading))
    angles = params.angles
    lidar.scan(poses[0], discs)  # load the compiled kernel before timing
    print(f'map {SIDE} x {SIDE} = {SIDE * SIDE / 1e6:.2f} M cells of {RESOLUTION} m '
          f'({blocked.mean():.1%} occupied); {params.beams} beams, range_max '
          f'{params.range_max} m, {len(discs)} discs, {len(poses)} poses')
    numba_median, exact = median_time(lambda pose: lidar.scan(pose, discs),
                                      [(pose,) for pose in poses] * 5)
    exact = exact[:len(poses)]
    python_poses = poses[:2 if args.quick else 4]
    python_median, python_ranges = median_time(
        lambda pose: python_dda(blocked, pose, angles, params.range_max, discs),
        [(pose,) for pose in python_poses])
    numpy_median, numpy_ranges = median_time(
        lambda pose: numpy_march(blocked, pose, angles, params.range_max, discs),
        [(pose,) for pose in poses])

    def worst(results) -> float:
        """Largest |difference| from the numba DDA over beams that both see as finite, and
        the beams where only one of them sees something."""
        differences, disagree = [0.0], 0
        for mine, theirs in zip(exact, results):
            theirs = np.where(theirs < params.range_min, -np.inf, theirs)  # REP-117 as scan()
            both = np.isfinite(mine) & np.isfinite(theirs)
            differences.append(float(np.max(np.abs(mine[both] - theirs[both]), initial=0.0)))
            disagree += int(np.sum(np.isfinite(mine) != np.isfinite(theirs)))
        return max(differences), disagree

    finite = np.mean([np.isfinite(r).mean() for r in exact])
    print(f'  {finite:.0%} of beams hit something within range_max')
    rows = [('numba DDA (wmr_sim.lidar)', numba_median, 0.0, 0),
            ('python DDA (baseline)', python_median, *worst(python_ranges)),
            ('numpy march (baseline)', numpy_median, *worst(numpy_ranges))]
    for name, median, difference, disagree in rows:
        print(f'  {name:<28} median {median * 1e3:9.3f} ms/scan  '
              f'({median / numba_median:8.1f} x numba)  {median / 0.1:7.2%} of 100 ms, '
              f'{median / 0.025:7.2%} of 25 ms;  max |dr| {difference:.2e} m, '
              f'{disagree} beams hit/miss differently')
    layer_medians = {}
    for name, layer_params in (('2.5/3 m', ObstacleLayerParams()),
                               ('10/10 m', ObstacleLayerParams(obstacle_max_range=10.0,
                                                               raytrace_max_range=10.0))):
        layer = ObstacleLayer(blocked, RESOLUTION, ORIGIN, layer_params)
        runs = [(pose, ranges) for pose, ranges in zip(poses, exact)]
        layer.update(*runs[0], params.angle_min, params.angle_increment, params.range_min,
                     params.range_max)  # compile
        layer_medians[name], _ = median_time(
            lambda pose, ranges, layer=layer: layer.update(
                pose, ranges, params.angle_min, params.angle_increment, params.range_min,
                params.range_max), runs * 3)
        print(f'  {"obstacle layer " + name:<28} median '
              f'{layer_medians[name] * 1e3:9.3f} ms/scan  '
              f'({layer_medians[name] / numba_median:8.1f} x the numba scan)')
    python_exact = rows[1][2] < 1e-9 and rows[1][3] == 0
    print('\nClosing note: numba DDA median '
          f'{numba_median * 1e3:.3f} ms per 360-beam scan on {SIDE * SIDE / 1e6:.2f} M cells '
          f'(python DDA {python_median / numba_median:.0f} x slower, numpy march '
          f'{numpy_median / numba_median:.0f} x slower, same run); 10 Hz needs < 100 ms: '
          f'{"PASS" if numba_median < 0.1 else "FAIL"}; python DDA agrees exactly: '
          f'{"PASS" if python_exact else "FAIL"}; obstacle layer update '
          f'{layer_medians["2.5/3 m"] * 1e3:.3f} ms (Nav2 ranges), '
          f'{layer_medians["10/10 m"] * 1e3:.3f} ms (10 m)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
