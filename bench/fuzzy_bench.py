"""Fuzzy inference speed: wmr's Mamdani engine vs scikit-fuzzy, measured in the same run.

For each rule base (F3M 9 rules, F5M 25, F7M 49) it prints inferences per second
(one inference = both wheel speeds for one (distance, heading) sample):

- wmr single sample: ``MamdaniController.infer`` called in a Python loop;
- wmr batched: ``MamdaniController.infer_batch`` on 10,000 samples;
- skfuzzy: ``skfuzzy.control.ControlSystemSimulation.compute`` on the same MFs and rules
  (1001-point universes, centroid), the baseline of the ratios.

Targets on the 2-core development machine: F7M single >= 20,000/s, batched >= 1,000,000/s.
It also times the full 45-run reproduction of table 4.6 (target <= 60 s).

    python bench/fuzzy_bench.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from wmr_control.rules import RULE_BASES, RuleBase, build_controller

# the skfuzzy reference is the tests' (test/support/references.py): the benchmark times the
# system test_fuzzy.py checks
sys.path.append(str(Path(__file__).resolve().parent.parent / 'test'))

BATCH = 10_000
DISTANCE_MAX = 32.0  # [m] the 30x10y universe


def _rate(function, budget: float, minimum: int = 3) -> float:
    """Calls per second of ``function()``: the best of short timed chunks over ``budget`` s.

    A chunk is sized to take about ``budget / 50`` seconds; the fastest chunk is the
    rate. Many short chunks keep the figure stable on a shared machine, where a long
    window is almost always cut by other processes.
    """
    chunk = 1
    while True:
        begin = time.perf_counter()
        for _ in range(chunk):
            function()
        elapsed = time.perf_counter() - begin
        if elapsed >= budget / 50:
            break
        chunk *= 2
    best = chunk / elapsed
    started, rounds = time.perf_counter(), 1
    while time.perf_counter() - started < budget or rounds < minimum:
        begin = time.perf_counter()
        for _ in range(chunk):
            function()
        best = max(best, chunk / (time.perf_counter() - begin))
        rounds += 1
    return best


def _snap(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """values moved to the nearest of the 1001 universe points skfuzzy samples."""
    step = (high - low) / 1000
    return low + np.clip(np.round((values - low) / step), 0, 1000) * step


def bench_rule_base(base: RuleBase, budget: float, rng: np.random.Generator) -> dict:
    controller = build_controller(base, DISTANCE_MAX)
    distance = rng.uniform(0.0, DISTANCE_MAX, BATCH)
    heading = rng.uniform(-1.0, 1.0, BATCH)
    controller.infer_batch(distance[:10], heading[:10])  # compiled already; warm caches

    samples = iter(range(1 << 62))

    def single() -> None:
        k = next(samples) % BATCH
        controller.infer(distance[k], heading[k])

    single_rate = _rate(single, budget)
    batch_rate = BATCH * _rate(lambda: controller.infer_batch(distance, heading), budget)

    from support.references import skfuzzy_control_system  # test/ is on sys.path (above)

    simulation = skfuzzy_control_system(controller, base)
    # skfuzzy interpolates its sampled terms linearly between universe points, an error of up
    # to 2e-3 m/s near F7M's peaks (test_fuzzy.py); on the points themselves it is exact, so
    # the agreement is measured there: the sample snapped to its nearest universe point.
    distance_grid = _snap(distance, controller.distance.low, controller.distance.high)
    heading_grid = _snap(heading, controller.heading.low, controller.heading.high)
    reference = []

    def skfuzzy_single() -> None:
        k = next(samples) % BATCH
        simulation.input['distance'] = distance_grid[k]
        simulation.input['heading'] = heading_grid[k]
        simulation.compute()
        reference.append((k, simulation.output['left'], simulation.output['right']))

    skfuzzy_rate = _rate(skfuzzy_single, budget, minimum=3)
    agreement = 0.0
    for k, left, right in reference:  # every sample skfuzzy computed, not one
        mine = controller.infer(distance_grid[k], heading_grid[k])
        agreement = max(agreement, abs(mine.left - left), abs(mine.right - right))
    return {'rules': len(base.heading_terms) * len(base.distance_terms), 'single': single_rate,
            'batch': batch_rate, 'skfuzzy': skfuzzy_rate, 'agreement': agreement}


def bench_reproduction() -> float:
    """Wall time [s] of the 45 runs of scripts/reproduce_thesis.py controllers."""
    from wmr_control.evaluation import run_thesis_targets

    started = time.perf_counter()
    run_thesis_targets()
    return time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='shorter timing budgets')
    args = parser.parse_args(argv)
    budget = 0.5 if args.quick else 2.0
    rng = np.random.default_rng(0)

    started = time.perf_counter()
    build_controller(RULE_BASES['F3M'], DISTANCE_MAX).infer(1.0, 0.0)  # numba compile/load
    print(f'engine start-up (numba compile or cache load): {time.perf_counter() - started:.2f} s')
    print(f'{"base":5s} {"rules":>5s} {"wmr single/s":>13s} {"wmr batch/s":>13s} '
          f'{"skfuzzy/s":>10s} {"single x":>10s} {"batch x":>10s} {"|diff| m/s":>10s}')
    results = {}
    for name, base in RULE_BASES.items():
        row = results[name] = bench_rule_base(base, budget, rng)
        print(f'{name:5s} {row["rules"]:5d} {row["single"]:13,.0f} {row["batch"]:13,.0f} '
              f'{row["skfuzzy"]:10,.1f} {row["single"] / row["skfuzzy"]:10,.0f} '
              f'{row["batch"] / row["skfuzzy"]:10,.0f} {row["agreement"]:10.1e}')
    print('|diff|: max over every sample skfuzzy computed, inputs on its 1001-point universes')
    seconds = bench_reproduction()
    print(f'table 4.6 reproduction, 45 runs: {seconds:.1f} s (target <= 60 s)')
    f7m = results['F7M']
    checks = [('F7M single-sample >= 20,000/s', f7m['single'] >= 20_000),
              ('F7M batched (10,000 samples) >= 1,000,000/s', f7m['batch'] >= 1_000_000),
              ('45-run reproduction <= 60 s', seconds <= 60.0)]
    for what, ok in checks:
        print(f'target {what}: {"met" if ok else "NOT met"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
