"""Helpers for tests that talk to ROS: an in-process probe node, node processes' output.

- :class:`RosProbe`: an rclpy node in the test process, in the graph's domain, spun in a
  thread (the ``ros_probe`` fixture of conftest.py);
- :class:`CapturedPublisher`: stands in for a node's publisher in in-process node tests;
- :func:`start_publisher`, :func:`published_counts`: the recording tests' publisher process
  (support/publisher.py) and the counts it printed;
- :func:`wait_for_output`, :func:`matched`: wait for a line of a node process's log, or for
  its match report (wmr_common.matching) to reach a count.
"""

from __future__ import annotations

import json
import re
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from wmr_common.matching import latest_reports

__all__ = ['NOT_ROSOUT', 'CapturedPublisher', 'RosProbe', 'matched', 'published_counts',
           'start_publisher', 'wait_for_output']

PUBLISHER = Path(__file__).resolve().parent / 'publisher.py'
PUBLISHED = re.compile(r'^PUBLISHED (\{.*\})$', re.MULTILINE)
NOT_ROSOUT = '^/(rosout|parameter_events)$'  # a recorder exclude: the graph's own topics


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

    def call(self, client, request, timeout: float = 30.0, resend_after: float | None = None):
        """Call a service synchronously from the test thread.

        With ``resend_after`` [s] an unanswered request is sent again (for idempotent requests:
        a new client can see a server before the server's response writer has matched it, and
        a response sent then is lost; scripts/mission.py does the same).
        """
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f'service {client.srv_name} not available after {timeout} s')
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            attempt = min(deadline, time.monotonic() + (resend_after or timeout))
            while not future.done() and time.monotonic() < attempt:
                time.sleep(0.02)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                errors = f'; the probe\'s executor raised: {self.errors[-3:]}' \
                    if self.errors else ''
                raise AssertionError(f'timed out after {timeout} s waiting for a response from '
                                     f'{client.srv_name}{errors}')

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)
        self.executor.shutdown()


def start_publisher(graph, *args: str, label: str = 'publisher'):
    """Start support/publisher.py in ``graph`` with ``args``."""
    return graph.start_command([sys.executable, str(PUBLISHER), *args], label=label)


def wait_for_output(probe: RosProbe, process, text: str, timeout: float = 60.0) -> None:
    """Wait until ``text`` is in the process's log (fail at once if the process died)."""
    probe.wait_for(lambda: text in process.output() or not process.alive(), timeout,
                   f"'{text}' from {process.label}")
    assert text in process.output(), process.output()


def published_counts(probe: RosProbe, process, timeout: float = 120.0) -> dict[str, int]:
    """The counts the publisher process printed when it finished."""
    probe.wait_for(lambda: not process.alive(), timeout, f'{process.label} to finish')
    assert process.returncode == 0, process.output()
    match = PUBLISHED.search(process.output())
    assert match, process.output()
    return json.loads(match.group(1))


def matched(probe: RosProbe, process, topic: str, count: int, timeout: float) -> None:
    """Wait until the node's ``topic`` publisher reports ``count`` or more matches."""
    probe.wait_for(lambda: latest_reports(process.output()).get(topic, 0) >= count, timeout,
                   f'{process.label} {topic} matched by {count} subscription(s)')
