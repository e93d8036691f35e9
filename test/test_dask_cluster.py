"""The sweep and tuning on a real Dask cluster: the JSON is the in-process run's, byte for byte.

A ``dask scheduler`` and two ``dask worker`` processes are started from the project's venv
(the ``dask`` entry point beside this Python) on localhost at free ports, each in its own
process group, and killed with their children at teardown, also when a test fails.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
DASK = Path(sys.executable).with_name('dask')
SCRIPTS = REPO / 'scripts'


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def _start(args: list[str], log: Path) -> subprocess.Popen:
    handle = log.open('w')
    return subprocess.Popen([str(DASK), *args], stdout=handle, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)


def _signal_group(process: subprocess.Popen, sig: int) -> bool:
    """Send ``sig`` to the process's group; False if the group is gone."""
    try:
        os.killpg(process.pid, sig)
        return True
    except ProcessLookupError:
        return False


def _stop(process: subprocess.Popen) -> None:
    """SIGTERM the process group (a worker's nanny has a child), SIGKILL what is left."""
    if _signal_group(process, signal.SIGTERM):
        try:
            process.wait(timeout=15.0)
        except subprocess.TimeoutExpired:
            pass
    _signal_group(process, signal.SIGKILL)  # stragglers of the group, if any
    process.wait(timeout=15.0)


def _wait_for_workers(address: str, count: int, timeout: float) -> None:
    from distributed import Client
    with Client(address, timeout=timeout) as client:
        client.wait_for_workers(count, timeout=timeout)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory) -> Iterator[str]:
    """tcp://127.0.0.1:PORT of a scheduler with two single-threaded workers."""
    assert DASK.exists(), f'no dask entry point in the venv: {DASK}'
    logs = tmp_path_factory.mktemp('dask')
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    processes = []
    try:
        processes.append(_start(['scheduler', '--host', '127.0.0.1', '--port', str(port),
                                 '--no-dashboard'], logs / 'scheduler.log'))
        for k in range(2):
            processes.append(_start(['worker', address, '--nthreads', '1', '--nworkers', '1',
                                     '--no-dashboard', '--host', '127.0.0.1',
                                     '--name', f'wmr-test-{k}', '--death-timeout', '60',
                                     '--local-directory', str(logs / f'worker{k}')],
                                    logs / f'worker{k}.log'))
        deadline = time.monotonic() + 90.0
        while True:
            try:
                _wait_for_workers(address, 2, 10.0)
                break
            except (OSError, TimeoutError):
                dead = [p.args for p in processes if p.poll() is not None]
                if dead or time.monotonic() > deadline:
                    text = '\n'.join(f.read_text()[-2000:] for f in sorted(logs.glob('*.log')))
                    pytest.fail(f'dask cluster did not come up (dead: {dead}):\n{text}')
                time.sleep(0.5)
        yield address
    finally:
        for process in reversed(processes):
            _stop(process)
        for process in processes:
            assert process.poll() is not None, f'{process.args} still running'
            # killed children leave the process table once reaped: give them a moment
            deadline = time.monotonic() + 20.0
            while _signal_group(process, 0) and time.monotonic() < deadline:
                time.sleep(0.2)
            assert not _signal_group(process, 0), f'children of {process.args} still running'


def _script(name: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPTS / name), *args, '--no-progress'],
                          capture_output=True, text=True, timeout=timeout)


def test_sweep_on_the_cluster_is_identical_to_the_local_run(cluster, tmp_path):
    common = ['--laws', 'p,f3mpi', '--samples', '3', '--seed', '11']
    local, remote = tmp_path / 'local.json', tmp_path / 'remote.json'
    done = _script('sweep.py', *common, '--workers', '0', '--json', str(local))
    assert done.returncode == 0, done.stderr
    done = _script('sweep.py', *common, '--scheduler', cluster, '--json', str(remote))
    assert done.returncode == 0, done.stderr
    assert remote.read_bytes() == local.read_bytes()
    assert len(local.read_bytes()) > 1000


def test_tuning_on_the_cluster_is_identical_to_the_local_run(cluster, tmp_path):
    common = ['--laws', 'f3m', '--trials', '4', '--population', '2', '--train-targets', '2',
              '--held-out', '0', '--seed', '5']
    local, remote = tmp_path / 'local.json', tmp_path / 'remote.json'
    done = _script('tune.py', *common, '--workers', '0', '--json', str(local))
    assert done.returncode == 0, done.stderr
    done = _script('tune.py', *common, '--scheduler', cluster, '--json', str(remote))
    assert done.returncode == 0, done.stderr
    assert remote.read_bytes() == local.read_bytes()


def test_the_work_was_spread_over_both_workers(cluster):
    from distributed import Client

    from wmr_control.cluster import Cluster
    from wmr_control.tuning import EvalTask, LawSetting, evaluate
    with Cluster(scheduler=cluster) as pool:
        assert pool.worker_count() == 2
        results = pool.map(evaluate, [EvalTask('p', LawSetting(), (4.0 + k, 1.0))
                                      for k in range(8)])
    assert [r['reached'] for r in results] == [True] * 8
    with Client(cluster, timeout=10) as client:
        def where() -> str:
            from distributed import get_worker
            return get_worker().name
        names = {client.submit(where, pure=False, workers=[w]).result()
                 for w in client.scheduler_info(n_workers=-1)['workers']}
    assert names == {'wmr-test-0', 'wmr-test-1'}


def test_an_unreachable_scheduler_is_one_line_and_exit_2():
    port = _free_port()  # nothing listens there
    for name in ('sweep.py', 'tune.py'):
        done = _script(name, '--laws', 'p', '--scheduler', f'tcp://127.0.0.1:{port}',
                       '--connect-timeout', '2', timeout=60)
        assert done.returncode == 2
        assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr
        assert 'no Dask scheduler' in done.stderr
