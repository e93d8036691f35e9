"""Shared fixtures: isolated ROS graphs for tests that start nodes.

Every test that starts nodes gets its own ``ROS_DOMAIN_ID`` (allocated with a
lock file, so concurrent pytest processes on one machine never share one) and
localhost-only discovery. Nodes run as separate processes through
``wmr_sim.graph.NodeGraph`` and are stopped at teardown; their logs are
printed when a test fails.
"""

from __future__ import annotations

import fcntl
import os
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from wmr_sim.graph import LEASED_DOMAINS, NodeGraph, lease_domain

REPO_ROOT = Path(__file__).resolve().parent.parent

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')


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


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()
    setattr(item, f'rep_{report.when}', report)


class CapturedPublisher:
    """Stands in for a node's publisher in in-process node tests: keeps what is published."""

    def __init__(self) -> None:
        self.messages: list = []

    def publish(self, msg) -> None:
        self.messages.append(msg)


class RosProbe:
    """An rclpy node in the test process, in the graph's domain, spun in a thread."""

    def __init__(self, domain_id: int, name: str = 'test_probe') -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.errors: list[str] = []  # exceptions raised while spinning (callbacks, takes)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                return
            except Exception as error:  # noqa: BLE001 - kept, shown by wait_for, spin goes on
                if not self.context.ok():
                    return  # the context was shut down under us
                self.errors.append(f'{type(error).__name__}: {error}')

    def wait_for(self, predicate: Callable[[], bool], timeout: float,
                 what: str = 'condition') -> None:
        """Poll ``predicate`` until true; fail the test with ``what`` after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        errors = f'; the probe\'s executor raised: {self.errors[-3:]}' if self.errors else ''
        raise AssertionError(f'timed out after {timeout} s waiting for {what}{errors}')

    def wait_for_nodes(self, names: list[str], timeout: float = 20.0) -> None:
        """Wait until every node name (without namespace) is visible in the graph."""
        def present() -> bool:
            found = {name for name, _ns in self.node.get_node_names_and_namespaces()}
            return set(names) <= found
        self.wait_for(present, timeout, f'nodes {names}')

    def call(self, client, request, timeout: float = 30.0):
        """Call a service synchronously from the test thread."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f'service {client.srv_name} not available after {timeout} s')
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f'response from {client.srv_name}')
        return future.result()

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)
        self.executor.shutdown()


@pytest.fixture
def ros_probe(ros_domain: int) -> Iterator[RosProbe]:
    """An in-process rclpy node in the same domain as the ``graph`` fixture."""
    probe = RosProbe(ros_domain)
    try:
        yield probe
    finally:
        probe.close()
