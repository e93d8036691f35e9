"""Issue 12's done-when: 20 seeded dynamic scenarios driven by the whole graph, never touched.

Each seed of ``wmr_sim.scenario_gen.generate`` is a 40 m box map of 0.5 m cells with a door
that vanishes, a blocker that appears on the planned route ahead of the robot and a walker
crossing the route at <= 0.5 m/s. ``scripts/mission.py --dynamic`` drives each (world,
planner with its obstacle layer and replanning, controller with its collision monitor,
navigator, recorder: one process each), two missions at a time, each in its own ROS domain.

The verdicts come from the bags, read with mcap-ros2-support (not wmr_sim.bag): the recorded
``/odom`` positions against the scenario file and the generator's map, measured by
``support.dynamic_truth`` (its own YAML reading, numpy.interp and shapely), never by the
world node's contact count. At least 19 of 20 must reach the goal, none may touch anything:
a disc of the robot's radius plus the sampling slack around every recorded position stays
clear of every cell and every live disc.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO_ROOT, DomainLease
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from wmr_sim.scenario_gen import generate

from support.dynamic_truth import clearances
from support.readme import readme_commands

pytestmark = pytest.mark.slow

SEEDS = range(20)
ROBOT_RADIUS = 0.3  # [m] the world's contact disc, the thesis robot
PARALLEL = 2  # missions at once (one per core)


def recorded_odometry(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], positions (n, 2) [m]) of /odom in the bag, by its header stamps."""
    times, positions = [], []
    for path in sorted(bag.glob('*.mcap')):
        with path.open('rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, _channel, _message, odom in reader.iter_decoded_messages(
                    topics=['/odom']):
                stamp = odom.header.stamp
                times.append(stamp.sec + stamp.nanosec * 1e-9)
                positions.append((odom.pose.pose.position.x, odom.pose.pose.position.y))
    order = np.argsort(times, kind='stable')
    return np.asarray(times)[order], np.asarray(positions, dtype=float).reshape(-1, 2)[order]


def run_mission(seed: int, root: Path) -> dict:
    scenario = generate(seed)
    directory = root / f'seed{seed}'
    files = scenario.write(directory)
    lease = DomainLease()
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        done = subprocess.run(
            [sys.executable, str(REPO_ROOT / 'scripts' / 'mission.py'),
             '--dynamic', str(files['scenario']), '--map', str(files['map']),
             '--start', *map(str, scenario.start), '--goal', *map(str, scenario.goal),
             '--seed', str(seed), '--time-limit', '90', '--no-plots',
             '--out', str(directory / 'run')],
            capture_output=True, text=True, timeout=600, env=env)
    finally:
        lease.release()
    summary_path = directory / 'run' / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    times, positions = recorded_odometry(directory / 'run' / 'bag')
    truth = clearances(times, positions, files['scenario'], scenario.map.blocked,
                       scenario.map.resolution, scenario.map.origin)
    final = positions[-1] if len(positions) else np.array([np.nan, np.nan])
    return {'seed': seed, 'code': done.returncode, 'summary': summary, 'truth': truth,
            'final_distance': float(np.hypot(*(final - np.asarray(scenario.goal)))),
            'output': done.stdout[-3000:] + done.stderr[-2000:]}


def test_twenty_seeded_dynamic_scenarios_reached_and_never_touched(tmp_path) -> None:
    with ThreadPoolExecutor(PARALLEL) as pool:
        runs = list(pool.map(lambda seed: run_mission(seed, tmp_path), SEEDS))
    lines = []
    for run in runs:
        truth, summary = run['truth'], run['summary']
        lines.append(
            f"seed {run['seed']:2d}: exit {run['code']}, reached {summary.get('reached')}, "
            f"{run['final_distance']:.2f} m from the goal, static clearance "
            f'{truth.static_min - ROBOT_RADIUS:+.3f} m, dynamic '
            f'{truth.dynamic_min - ROBOT_RADIUS:+.3f} m (slack {truth.sampling_slack:.3f}), '
            f"replans {summary.get('replans')}, stops "
            f"{summary.get('stops')}, world contacts {summary.get('collisions')}")
    report = '\n'.join(lines)
    print(report)
    touched = [(run['seed'], run['truth'].touched(ROBOT_RADIUS + run['truth'].sampling_slack))
               for run in runs]
    touched = [(seed, what) for seed, what in touched if what]
    assert not touched, f'contacts (seed, what): {touched}\n{report}'
    reached = [run for run in runs if run['code'] == 0 and run['summary'].get('reached')
               and run['final_distance'] < 0.5]
    failed = {run['seed']: run['output'][-1500:] for run in runs if run not in reached}
    assert len(reached) >= 19, f'{report}\nfailed runs: {failed}'
    # the world's own count agrees with the independent check (no contact anywhere)
    assert all(run['summary'].get('collisions') == 0 for run in runs), report


def readme_dynamic_command() -> list[str]:
    (command,) = [c for c in readme_commands()
                  if c.startswith('python scripts/mission.py --dynamic')]
    return shlex.split(command)


@pytest.mark.parametrize('scenario', ['blocker', 'walker', 'door'])
def test_shipped_scenarios_on_the_thesis_map_as_the_readme_runs_them(
        ros_domain: int, tmp_path: Path, scenario: str) -> None:
    """The README's command as written (the blocker), and the same with the other two."""
    from wmr_planner.maps import thesis_scenario

    args = readme_dynamic_command()
    args[args.index('--dynamic') + 1] = f'data/scenarios/{scenario}.yaml'
    out = tmp_path / 'run'
    done = subprocess.run([sys.executable, *args[1:], '--out', str(out), '--no-plots'],
                          cwd=REPO_ROOT, env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)),
                          capture_output=True, text=True, timeout=600)
    summary = json.loads((out / 'summary.json').read_text())
    assert done.returncode == 0 and summary['reached'], done.stdout[-3000:] + done.stderr[-2000:]
    for key in ('collisions', 'replans', 'replanning_time', 'stops', 'min_clearance_dynamic',
                'min_clearance'):
        assert key in summary, key
    occupancy = thesis_scenario().occupancy
    times, positions = recorded_odometry(out / 'bag')
    truth = clearances(times, positions, REPO_ROOT / 'data' / 'scenarios' / f'{scenario}.yaml',
                       occupancy.data >= 65, occupancy.resolution, occupancy.origin)
    assert truth.touched(ROBOT_RADIUS + truth.sampling_slack) == []
    assert summary['collisions'] == 0
    assert summary['min_clearance_dynamic'] == pytest.approx(truth.dynamic_min, abs=1e-9)
    assert summary['replans'] >= 1 and summary['replanning_time']['max'] > 0.0
