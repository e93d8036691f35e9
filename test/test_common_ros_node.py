"""wmr_common.ros_node.run_node: exit codes, signals and clean-up, run in this process.

run_node owns the default rclpy context for its duration, as an executable's main does; each
test ends with that context shut down and the previous signal handlers back.
"""

from __future__ import annotations

import os
import signal

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node

from wmr_common.errors import StartupError
from wmr_common.matching import match_report
from wmr_common.ros_node import EXIT_BAD_START, EXIT_FAILURE, EXIT_OK, log_matches, run_node

pytestmark = pytest.mark.unit

ARGS = ['run_node_test', '--ros-args', '--log-level', 'info']
RUN = dict(name='probe', args=ARGS, restore_signals=True)  # the test process goes on


@pytest.fixture(autouse=True)
def _isolated(ros_domain: int, monkeypatch):
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain))
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    yield
    assert not rclpy.ok(), 'run_node left the context running'
    assert {number: signal.getsignal(number) for number in handlers} == handlers


def test_a_node_that_cannot_start_exits_2_with_one_line(capfd) -> None:
    def refuse() -> Node:
        raise StartupError('rate must be in [0, 1] Hz,\n got 2.0')

    assert run_node(refuse, **RUN) == EXIT_BAD_START
    assert 'cannot start: rate must be in [0, 1] Hz, got 2.0' in capfd.readouterr().err


@pytest.mark.parametrize('error', [
    InvalidParameterValueException('rate', 2.0, 'out of range'),
    KeyError('missing'),
])
def test_rclpy_parameter_errors_and_named_errors_are_start_up_errors(error) -> None:
    def fail() -> Node:
        raise error

    assert run_node(fail, startup_errors=(KeyError,), **RUN) == \
        EXIT_BAD_START


def test_an_unexpected_error_propagates_after_the_clean_up() -> None:
    def broken() -> Node:
        raise ZeroDivisionError('a bug')

    with pytest.raises(ZeroDivisionError):
        run_node(broken, **RUN)


def test_the_spin_decides_the_exit_code() -> None:
    seen = {}

    def spin(node, executor, stopping) -> int:
        seen.update(name=node.get_name(), ok=rclpy.ok(), stopping=stopping())
        executor.spin_once(timeout_sec=0.0)
        return EXIT_FAILURE

    assert run_node(lambda: Node('probe'), spin=spin, **RUN) == EXIT_FAILURE
    assert seen == {'name': 'probe', 'ok': True, 'stopping': False}


@pytest.mark.parametrize('number', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_spin_loop_and_exits_0(number) -> None:
    """The signal only asks the loop to stop: no KeyboardInterrupt inside a callback (a take
    interrupted that way is D8's 'Unable to convert call argument'), no shutdown under it."""
    calls, finished = [], []

    class Signalling(Node):
        def __init__(self) -> None:
            super().__init__('probe')
            self.create_timer(0.01, self.timer_callback)

        def timer_callback(self) -> None:
            calls.append(rclpy.ok())
            if len(calls) == 3:
                for _ in range(5):  # pressed again and again
                    os.kill(os.getpid(), number)
                sum(range(100_000))  # Python runs on here: with Python's own handler a
                finished.append(True)  # KeyboardInterrupt would be raised right here

    assert run_node(Signalling, **RUN) == EXIT_OK
    assert len(calls) >= 3 and all(calls) and finished == [True]


def test_a_destroyed_node_is_not_spun_again() -> None:
    destroyed = []

    class Tracked(Node):
        def destroy_node(self) -> None:
            destroyed.append(rclpy.ok())  # the context is still up while the node goes
            super().destroy_node()

    def spin(node, executor, stopping) -> None:
        return None

    assert run_node(lambda: Tracked('probe'), spin=spin, **RUN) == EXIT_OK
    assert destroyed == [True]


def test_log_matches_logs_the_match_report(ros_domain: int) -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = Node('probe', context=context)
        logged = []
        node.get_logger().info = logged.append  # what the callback would log
        callbacks = log_matches(node, '/wheel_cmd')

        class Status:
            current_count = 3

        callbacks.matched(Status())
        assert logged == [match_report('/wheel_cmd', 3)]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
