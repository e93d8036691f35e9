#!/usr/bin/env python3
"""Sweep benchmark: simulations per second on Dask with 1 and 2 workers, and per-task overhead.

The same batch of sweep simulations (wmr_control.robustness: laws p, f3mpi, f7mpid on
perturbed robots to the thesis's first two targets) is run

* in this process (``Cluster(workers=0)``, the baseline),
* on an embedded ``LocalCluster`` of 1 single-threaded worker process, then of 2;

each process first runs every law once (imports, numba's cached kernels: ``warm_up``). The
per-task overhead is the wall time per no-op task (a task that returns its argument) on the
1-worker cluster, beside the mean in-process time of one simulation. Printed with the load
average, since the 2-worker ratio needs two idle cores.

Run: ``source install/setup.bash && python bench/sweep_bench.py`` (or ``make bench``: a short
default of 24 simulations; ``--sims 120`` for steadier figures).
"""

from __future__ import annotations

import argparse
import os
import time

from wmr_control.cluster import Cluster
from wmr_control.robustness import CONTROL_PERIOD, draw
from wmr_control.tuning import EvalTask, LawSetting, evaluate

LAWS = ('p', 'f3mpi', 'f7mpid')
GOALS = ((10.0, 10.0), (30.0, 10.0))


def tasks(count: int) -> list[EvalTask]:
    out = []
    k = 0
    while len(out) < count:
        error, latency = draw(0, k)
        for law in LAWS:
            for goal in GOALS:
                out.append(EvalTask(law, LawSetting(), goal, model_error=error,
                                    command_latency=round(latency * CONTROL_PERIOD, 6)))
        k += 1
    return out[:count]


def identity(value):
    return value


def warm_up() -> None:
    """One short run of every law in the batch: imports and numba's cached kernels loaded."""
    for law in LAWS:
        evaluate(EvalTask(law, LawSetting(), (1.0, 0.5)))


def timed_map(cluster: Cluster, batch: list) -> tuple[float, list]:
    start = time.perf_counter()
    results = cluster.map(evaluate, batch)
    return time.perf_counter() - start, results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--sims', type=int, default=24, help='simulations per run (default 24)')
    parser.add_argument('--noops', type=int, default=200,
                        help='no-op tasks for the overhead (default 200)')
    args = parser.parse_args()
    batch = tasks(args.sims)
    print(f'sweep bench: {len(batch)} simulations (laws {", ".join(LAWS)}, perturbed robots, '
          f'goals {GOALS}); load average before {os.getloadavg()[0]:.2f}')

    with Cluster(workers=0) as serial:
        serial.on_every_worker(warm_up)
        serial_time, reference = timed_map(serial, batch)
    rates = {'in-process': len(batch) / serial_time}
    overhead = None
    for workers in (1, 2):
        with Cluster(workers=workers) as cluster:
            cluster.on_every_worker(warm_up)
            elapsed, results = timed_map(cluster, batch)
            assert results == reference, 'the cluster changed a result'
            rates[f'{workers} worker{"s" if workers > 1 else ""}'] = len(batch) / elapsed
            if workers == 1:
                cluster.map(identity, list(range(10)))
                start = time.perf_counter()
                cluster.map(identity, list(range(args.noops)))
                overhead = (time.perf_counter() - start) / args.noops

    print(f'{"where":12s} {"sims/s":>8s} {"x in-process":>13s}')
    for name, rate in rates.items():
        print(f'{name:12s} {rate:8.2f} {rate / rates["in-process"]:13.2f}')
    print(f'2 workers / 1 worker: {rates["2 workers"] / rates["1 worker"]:.2f}x')
    mean_sim = serial_time / len(batch)
    print(f'per-task overhead (no-op task, 1 worker): {1e3 * overhead:.2f} ms, '
          f'{100 * overhead / mean_sim:.1f} % of a mean simulation ({1e3 * mean_sim:.0f} ms '
          'in-process)')
    print(f'load average after {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
