#!/usr/bin/env python3
"""Compile the nodes' numba kernels into numba's on-disk cache; ``make build`` runs it.

A node loads its kernels from the cache at start-up, or compiles what is not there. On a fresh
clone nothing is, and the planner alone needs about a minute of a 2-core machine to compile
its kernels: the first ``make run`` gave up on the graph after its 60 s ("graph did not come
up"). Compiling once here, after colcon, leaves every node a cache to load (numba recompiles a
module's kernels when its source file changes, so re-running this after an edit compiles only
those).

    python scripts/compile_kernels.py

What it runs is what the nodes run at start-up: the planners' warm-up
(``wmr_planner.planning.warm_up``), one obstacle-layer update, one LiDAR scan and one step of
a fuzzy law.

Exit status: 0 compiled (or loaded from the cache); 1 a kernel failed (one line naming it).
"""

from __future__ import annotations

import sys
import time

import numpy as np


def compile_planners() -> None:
    from wmr_planner.planning import warm_up

    warm_up()


def compile_obstacle_layer() -> None:
    from wmr_planner.obstacle_layer import ObstacleLayer

    layer = ObstacleLayer(np.zeros((4, 4), dtype=bool), 1.0)
    layer.update((2.0, 2.0, 0.0), np.array([1.0, np.inf]), 0.0, 1.0, 0.1, 10.0)


def compile_lidar() -> None:
    from wmr_sim.lidar import Lidar, LidarParams

    lidar = Lidar(np.zeros((4, 4), dtype=bool), 1.0, (0.0, 0.0), LidarParams())
    lidar.scan((2.0, 2.0, 0.0), np.array([[3.0, 3.0, 0.5]]))


def compile_fuzzy_laws() -> None:
    from wmr_control.laws import make_law

    make_law('f3m', distance=1.0).compute(0.5, 0.1, 0.01)


KERNELS = (
    ('the planners', compile_planners),
    ('the obstacle layer', compile_obstacle_layer),
    ('the LiDAR', compile_lidar),
    ('the fuzzy laws', compile_fuzzy_laws),
)


def main() -> int:
    began = time.perf_counter()
    for name, compile_kernels in KERNELS:
        try:
            compile_kernels()
        except Exception as error:  # noqa: BLE001 - one line, not a traceback
            print(f'compile_kernels: {name} failed: {type(error).__name__}: {error}',
                  file=sys.stderr)
            return 1
    print(f'numba kernels compiled or loaded in {time.perf_counter() - began:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
