"""rclpy's MultiThreadedExecutor without its busy loop (imports rclpy).

In rclpy 7.1 (Jazzy) the executor's wait yields again every task it has handed to the thread
pool that has not yet started, and returns at once instead of waiting while such a task
exists (ros2/rclpy#1452, fixed upstream in #1547, after Jazzy's 7.1.5). The spin thread then
loops holding the GIL, re-queueing the same task, and the pool's threads barely get to start
it: a planner node fed 100-400 Hz odometry sat at a whole core doing nothing else, and its
colonies ran 5-20x slower. :class:`MultiThreadedExecutor` hands each task to the pool once;
seeing it again before it has started, the spin thread sleeps briefly (releasing the GIL) so a
pool thread can take it.
"""

from __future__ import annotations

import time

from rclpy import executors

__all__ = ['MultiThreadedExecutor']

# [s] the spin thread's pause when the wait yields a task still queued in the pool
QUEUED_TASK_PAUSE = 2e-4


class MultiThreadedExecutor(executors.MultiThreadedExecutor):
    """rclpy's MultiThreadedExecutor, handing each task to its pool only once."""

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        try:
            handler, _entity, _node = self.wait_for_ready_callbacks(
                timeout_sec, None, wait_condition)
        except (executors.ExternalShutdownException, executors.ShutdownException,
                executors.TimeoutException, executors.ConditionReachedException):
            return
        if any(handler is queued for queued in self._futures):
            time.sleep(QUEUED_TASK_PAUSE)  # queued, not started: let a pool thread take it
        else:
            self._executor.submit(handler)
            self._futures.append(handler)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exceptions
