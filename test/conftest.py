"""Test tiers, and isolated ROS graphs for the tests that start nodes.

Tiers (pytest.ini registers the markers; every test has exactly one):

- ``unit``: starts no process (``make test-fast`` runs exactly these). Enforced: while a unit
  test runs, starting a process (subprocess, fork, posix_spawn, os.system) raises and fails it.
- ``graph``: starts ROS 2 node processes; each gets its own ``ROS_DOMAIN_ID`` (a lock-file
  lease, so concurrent pytest processes on one machine never share one) and localhost-only
  discovery. Nodes run as separate processes through ``wmr_sim.graph.NodeGraph`` and are
  stopped at teardown; their logs are printed when a test fails. The ``graph`` fixture is for
  graph tests only.
- ``slow``: starts other processes: scripts, benchmarks, an interpreter, make.

A failed graph or slow test is run once more (pytest-rerunfailures; see ``RERUN_ONCE``).

Helpers shared by test modules live in the ``support`` package (test/support), never in
another test module.
"""

from __future__ import annotations

import _posixsubprocess
import fcntl
import os
import subprocess
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from wmr_sim.graph import LEASED_DOMAINS, NodeGraph, lease_domain

from support.ros import RosProbe

REPO_ROOT = Path(__file__).resolve().parent.parent
TIERS = ('unit', 'graph', 'slow')
pytest_plugins = ['pytester']  # test_tiers.py runs small test files in this process

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')


# --- tiers --------------------------------------------------------------------------------------

@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Check that every test has exactly one tier (before ``-m`` selects by it), or stop the run."""
    problems = []
    for item in items:
        tiers = {marker.name for marker in item.iter_markers() if marker.name in TIERS}
        if len(tiers) != 1:
            problems.append(f'{item.nodeid}: {"no tier" if not tiers else sorted(tiers)}; '
                            f'mark it with exactly one of {", ".join(TIERS)}')
        elif 'graph' in item.fixturenames and tiers != {'graph'}:
            problems.append(f'{item.nodeid}: uses the graph fixture but is marked '
                            f'{tiers.pop()}, not graph')
    if problems:
        raise pytest.UsageError('test tiers:\n  ' + '\n  '.join(problems))
    for item in items:
        if item.get_closest_marker('unit') is None:
            item.add_marker(RERUN_ONCE)


# A test that starts processes runs on the shared machine's schedule: under load one misses a
# timing mark or a deadline now and then and passes alone (each clean-clone run of this suite
# failed 0-3 different ones). A failed graph or slow test is run once more; pytest's summary
# counts the reruns, and one that fails twice fails the run. Unit tests are never rerun.
RERUN_ONCE = pytest.mark.flaky(reruns=1, reruns_delay=2)


class ProcessInUnitTest(AssertionError):
    """A unit test started a process."""


# subprocess binds fork_exec at import (subprocess._fork_exec), multiprocessing calls it from
# _posixsubprocess, both may use os.posix_spawn
_SPAWNERS = [(os, name) for name in ('fork', 'forkpty', 'posix_spawn', 'posix_spawnp', 'system')
             if hasattr(os, name)] + [(subprocess, '_fork_exec'), (_posixsubprocess, 'fork_exec')]


@contextmanager
def _no_processes(nodeid: str, violations: list[str]) -> Iterator[None]:
    """Make every way of starting a process raise (and be remembered) for ``nodeid``."""
    def refuse(owner: object, name: str) -> Callable[..., object]:
        def refused(*_args: object, **_kwargs: object) -> object:
            violations.append(f'{owner.__name__}.{name}')
            raise ProcessInUnitTest(f'{nodeid} is marked unit but started a process '
                                    f'({owner.__name__}.{name}); mark it graph or slow')
        return refused

    saved = [(owner, name, getattr(owner, name)) for owner, name in _SPAWNERS]
    for owner, name, _original in saved:
        setattr(owner, name, refuse(owner, name))
    try:
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


_VIOLATIONS = pytest.StashKey[list]()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> object:
    if item.get_closest_marker('unit') is None:
        return (yield)
    violations = item.stash.setdefault(_VIOLATIONS, [])
    with _no_processes(item.nodeid, violations):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> pytest.TestReport:
    report = yield
    violations = item.stash.get(_VIOLATIONS, [])
    if violations and report.passed and report.when == 'call':
        # the refusal was caught by the code under test: the test fails all the same
        report.outcome = 'failed'
        report.longrepr = (f'{item.nodeid} is marked unit but started processes '
                           f'({", ".join(violations)}); mark it graph or slow')
    setattr(item, f'rep_{report.when}', report)
    return report


def pytest_sessionstart(session: pytest.Session) -> None:
    # matplotlib builds its font cache with a subprocess (fc-list) the first time it is used;
    # on a fresh clone that must not happen inside a unit test
    import matplotlib.font_manager  # noqa: F401


# --- ROS domains and graphs ---------------------------------------------------------------------

class DomainLease:
    """An exclusive lease on one ROS_DOMAIN_ID, held through an flock'ed file."""

    def __init__(self) -> None:
        count = len(LEASED_DOMAINS)
        start = (os.getpid() * 7) % count  # pid-dependent, so concurrent runs rarely collide
        self.domain_id, self._handle = lease_domain(
            LEASED_DOMAINS[(start + offset) % count] for offset in range(count))

    def release(self) -> None:
        fcntl.flock(self._handle, fcntl.LOCK_UN)
        self._handle.close()


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID no other test on this machine is using right now."""
    lease = DomainLease()
    try:
        yield lease.domain_id
    finally:
        lease.release()


@pytest.fixture
def graph(request: pytest.FixtureRequest, ros_domain: int, tmp_path: Path) -> Iterator[NodeGraph]:
    """Start nodes as processes in an isolated domain; all are stopped at teardown."""
    node_graph = NodeGraph(tmp_path / 'logs', domain_id=ros_domain)
    try:
        yield node_graph
    finally:
        node_graph.stop_all()
        report = getattr(request.node, 'rep_call', None)
        if report is not None and report.failed:
            for process in node_graph.processes:
                print(f'----- {process.label} (exit {process.returncode}) -----')
                print(process.output()[-4000:])


@pytest.fixture
def ros_probe(ros_domain: int) -> Iterator[RosProbe]:
    """An in-process rclpy node in the same domain as the ``graph`` fixture."""
    probe = RosProbe(ros_domain)
    try:
        yield probe
    finally:
        probe.close()
