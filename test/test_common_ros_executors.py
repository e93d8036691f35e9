"""wmr_common.ros_executors.MultiThreadedExecutor: each callback goes to the thread pool once.

Truth: the pool's own submissions, counted per task. Both pool threads are held by two
callbacks while a 10 ms timer keeps firing; its task waits in the pool's queue, where rclpy
7.1's executor hands it to the pool again on every spin (ros2/rclpy#1452) while the spin thread
loops. Every callback still runs: none is lost by submitting once.
"""

from __future__ import annotations

import threading
import time
from collections import Counter

import pytest
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup

from wmr_common.ros_executors import MultiThreadedExecutor

pytestmark = pytest.mark.unit


def test_a_queued_callback_is_handed_to_the_pool_once_and_still_runs(ros_domain: int) -> None:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    node = rclpy.create_node('executor_probe', context=context)
    release = threading.Event()
    held, ticks = [], []
    submitted: Counter = Counter()
    kept = []  # every task submitted stays alive, so no id is reused
    submit = executor._executor.submit

    def counted(task, *args, **kwargs):
        kept.append(task)
        submitted[id(task)] += 1
        return submit(task, *args, **kwargs)

    executor._executor.submit = counted

    def hold(timer_name: str) -> None:
        if timer_name not in held:  # its first call keeps a pool thread until released
            held.append(timer_name)
            release.wait(5.0)

    group = ReentrantCallbackGroup()
    for name in ('first', 'second'):
        node.create_timer(0.001, lambda name=name: hold(name), group)
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()), group)
    executor.add_node(node)
    try:
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert sorted(held) == ['first', 'second']  # both pool threads were held
        release.set()
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 2.0  # what is queued runs before the node goes
        while not all(task.done() for task in kept) and time.monotonic() < end:
            time.sleep(0.01)
    finally:
        release.set()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert submitted and max(submitted.values()) == 1, submitted.most_common(3)
    assert ticks  # the queued timer callback ran once a pool thread was free
