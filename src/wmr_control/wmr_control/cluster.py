"""Where the tuning and sweep simulations run: in-process, a local Dask cluster, or a remote one.

    with Cluster(workers=2) as cluster:        # embedded LocalCluster, nothing to start
        results = cluster.map(evaluate, tasks)  # in the order of tasks

- ``workers=0``: no Dask, every task in this process (the reference the others must match);
- ``scheduler=None`` (the default): an embedded ``distributed.LocalCluster`` of ``workers``
  single-threaded worker processes on this machine, started and stopped with the context;
- ``scheduler='tcp://HOST:PORT'``: an existing cluster (``dask scheduler`` and any number of
  ``dask worker tcp://HOST:PORT`` processes, each started in the workspace environment,
  ``source install/setup.bash``, so it can import wmr_control). If nothing answers within
  ``connect_timeout`` seconds, ``ClusterError``.

Results depend only on the tasks: ``map`` returns them in task order whatever worker ran
which, and every task carries its own seed. A progress bar (tqdm, on stderr) counts finished
tasks when ``progress`` is true.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Sequence

__all__ = ['Cluster', 'ClusterError', 'progress_wanted']


class ClusterError(RuntimeError):
    """The cluster could not be reached or started."""


def progress_wanted(flag: bool | None = None) -> bool:
    """Progress bars on stderr: on for a terminal unless ``flag`` is False."""
    if flag is False:
        return False
    return bool(flag) or sys.stderr.isatty()


class Cluster:
    """A ``map`` over a Dask cluster (or none); a context manager owning what it started."""

    def __init__(self, workers: int = 2, scheduler: str | None = None, *,
                 progress: bool = False, connect_timeout: float = 5.0,
                 description: str = 'simulations') -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ValueError(f'workers must be an integer >= 0, got {workers!r}')
        if scheduler is not None and not scheduler.startswith(('tcp://', 'tls://', 'inproc://')):
            raise ValueError(f'scheduler must be an address like tcp://HOST:PORT, '
                             f'got {scheduler!r}')
        self.workers = workers
        self.scheduler = scheduler
        self.progress = progress
        self.connect_timeout = connect_timeout
        self.description = description
        self._client = None
        self._local = None
        self._bar = None

    @property
    def distributed(self) -> bool:
        return self._client is not None

    def __enter__(self) -> Cluster:
        if self.scheduler is None and self.workers == 0:
            return self
        try:
            from distributed import Client, LocalCluster
        except ImportError as error:  # pragma: no cover - a pinned requirement
            raise ClusterError(f'dask distributed is not installed: {error}') from error
        for name in ('distributed', 'tornado', 'asyncio'):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        try:
            if self.scheduler is None:
                # loopback only; ':0' puts the scheduler's HTTP endpoints on a free port
                self._local = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                           processes=True, host='127.0.0.1',
                                           dashboard_address=':0',
                                           silence_logs=logging.CRITICAL)
                self._client = Client(self._local, timeout=self.connect_timeout)
            else:
                self._client = Client(self.scheduler, timeout=self.connect_timeout)
                self._client.wait_for_workers(1, timeout=self.connect_timeout)
        except (OSError, TimeoutError) as error:
            self.close()
            where = self.scheduler or 'the local cluster'
            raise ClusterError(f'no Dask scheduler with a worker answered at {where} within '
                               f'{self.connect_timeout:g} s ({type(error).__name__})') from None
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.stop_progress()
        client, local = self._client, self._local
        self._client = self._local = None
        if client is not None:
            client.close()
        if local is not None:
            local.close()

    def worker_count(self) -> int:
        """Workers available now (1 for the in-process map)."""
        if self._client is None:
            return 1
        return len(self._client.scheduler_info(n_workers=-1)['workers'])

    def on_every_worker(self, function: Callable[[], object]) -> None:
        """Call ``function()`` once in every worker process (here when there is no cluster):
        a warm-up, e.g. loading numba's cached kernels before anything is timed."""
        if self._client is None:
            function()
        else:
            self._client.run(function)

    def start_progress(self, total: int, description: str | None = None) -> None:
        """One progress bar over the next ``total`` tasks of every ``map`` (if ``progress``)."""
        self.stop_progress()
        if self.progress and total > 0:
            from tqdm import tqdm
            self._bar = tqdm(total=total, unit='sim', desc=description or self.description,
                             file=sys.stderr, dynamic_ncols=True)

    def stop_progress(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def map(self, function: Callable, items: Sequence) -> list:
        """``[function(item) for item in items]``, on the cluster; results in item order."""
        items = list(items)
        bar = self._bar
        if self._client is None:
            results = []
            for item in items:
                results.append(function(item))
                if bar is not None:
                    bar.update(1)
            return results
        from distributed import as_completed
        futures = self._client.map(function, items, pure=False)
        if bar is not None:
            for _ in as_completed(futures):
                bar.update(1)
        return self._client.gather(futures)

    def __call__(self, function: Callable, items: Sequence) -> list:
        return self.map(function, items)
