"""The one entry point of every wmr executable: signals, executor, exit codes (imports rclpy).

``main`` of each node is ``return run_node(NodeClass, name='...')``. :func:`run_node`:

- installs its own SIGINT/SIGTERM handlers (rclpy's and Python's are off) that only *ask* the
  spin loop to stop. Python's raises KeyboardInterrupt wherever the main thread is, also inside
  rclpy's take while it converts a message (which then fails with "Unable to convert call
  argument '0'", the RuntimeError the controller used to exit 1 with, issue 16 D8), and rclpy's
  shuts the context down under a running executor. Here nothing is interrupted and nothing is
  shut down until the loop has returned, in this order: executor, node, context; a signal
  repeated meanwhile changes nothing. The loop notices a signal within 0.1 s;
- builds the node; a :class:`~wmr_common.errors.StartupError` (bad parameters, an input that
  cannot be opened), an rclpy ParameterException or one of ``startup_errors`` is logged as
  ``cannot start: <reason>`` on one line and exits with :data:`EXIT_BAD_START` (2);
- spins until a signal arrives, or until the node's own ``spin`` returns (e.g. replay, done
  playing), and returns its exit code: 0, or :data:`EXIT_FAILURE` (1) for a failure the node
  reports. An unexpected exception propagates (a traceback, exit 1) after the clean-up.

:func:`log_matches` gives a publisher the event callback that logs its match report
(``wmr_common.matching``).
"""

from __future__ import annotations

import signal
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from wmr_common.errors import StartupError
from wmr_common.matching import match_report

__all__ = ['EXIT_BAD_START', 'EXIT_FAILURE', 'EXIT_OK', 'Stopping', 'log_matches', 'run_node',
           'spin_until_stopped']

EXIT_OK = 0
EXIT_FAILURE = 1  # the node failed while running (e.g. replay: the bag is corrupt mid-way)
EXIT_BAD_START = 2  # the node could not start with its parameters or inputs

SPIN_PERIOD = 0.1  # [s] longest executor wait, hence the longest delay in noticing a signal

Stopping = Callable[[], bool]  # true once SIGINT or SIGTERM has arrived
Spin = Callable[[Any, Executor, Stopping], int | None]


def spin_until_stopped(node: Node, executor: Executor, stopping: Stopping) -> None:
    """The default spin: serve callbacks until a signal asks to stop."""
    while not stopping():
        executor.spin_once(timeout_sec=SPIN_PERIOD)


class _StopFlag:
    """Set by a signal handler, read by the spin loop; lock-free, so re-entrant."""

    def __init__(self) -> None:
        self.stopped = False

    def set(self, *_signal_args: Any) -> None:
        self.stopped = True

    def is_set(self) -> bool:
        return self.stopped


def _one_line(error: BaseException) -> str:
    return ' '.join(str(error).split()) or type(error).__name__


def run_node(make_node: Callable[[], Node], *, name: str, args: list[str] | None = None,
             spin: Spin = spin_until_stopped,
             executor: Callable[[], Executor] = SingleThreadedExecutor,
             startup_errors: tuple[type[Exception], ...] = (),
             restore_signals: bool = False) -> int:
    """Run one node until SIGINT/SIGTERM (or until ``spin`` returns); return the exit code.

    Args:
        make_node: builds the node (after ``rclpy.init``), e.g. the node class.
        name: the logger name of start-up errors (the node's default name).
        args: command-line arguments for ``rclpy.init`` (None: ``sys.argv``).
        spin: ``spin(node, executor, stopping)`` serves the node until ``stopping()`` is true
            or it is done; returns the exit code (None: 0).
        executor: the executor class (or factory) to spin with.
        startup_errors: further exception types that mean "cannot start" (exit 2).
        restore_signals: put the previous SIGINT/SIGTERM handlers back at the end (a caller
            that goes on, e.g. a test); by default they are ignored from then on, so that a
            Ctrl-C pressed again while the process exits changes nothing.
    """
    # A plain flag, not a threading.Event: Event.set() takes a lock, and a signal arriving
    # while the handler holds it (Ctrl-C pressed twice within microseconds) re-enters the
    # handler on the same thread, which then waits for itself forever.
    stop = _StopFlag()
    previous = {number: signal.signal(number, stop.set)
                for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = make_node()
        except (StartupError, ParameterException, *startup_errors) as error:
            rclpy.logging.get_logger(name).error(f'cannot start: {_one_line(error)}')
            return EXIT_BAD_START
        runner = executor()
        try:
            runner.add_node(node)
            code = spin(node, runner, stop.is_set)
        finally:
            runner.shutdown()
            node.destroy_node()
        return EXIT_OK if code is None else int(code)
    finally:
        rclpy.try_shutdown()
        for number, handler in previous.items():
            signal.signal(number, handler if restore_signals else signal.SIG_IGN)


def log_matches(node: Node, topic: str) -> PublisherEventCallbacks:
    """Event callbacks for ``node``'s ``topic`` publisher that log its match report.

    The report names the topic as the publisher resolves it (namespace and remapping applied:
    ``odom`` of a node in ``/r1`` reports ``/r1/odom``).
    """
    logger = node.get_logger()
    topic = node.resolve_topic_name(topic)

    def matched(status: Any) -> None:
        logger.info(match_report(topic, status.current_count))

    return PublisherEventCallbacks(matched=matched)
