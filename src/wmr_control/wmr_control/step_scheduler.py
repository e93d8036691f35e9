"""When the controller node runs its control steps, as a plain class (no rclpy, no clock read).

A control step is due at every multiple t of the control period of sim time and uses the
odometry of that instant when the robot publishes one for it. The robot publishes ``/odom``
stamped t just before ``/clock`` = t, but the node may see the clock first, or see the next
clock before the odometry; so a due step whose odometry is expected (the robot's odometry
period has elapsed since the last one received) waits for it, and the node asks for due steps
from both its timer and its odometry callback. Behind sim time (busy, or before the motors
lock-step with the controller) every missed instant is answered in order, so the motors see one
answer per period and wait for the controller; more than ``catch_up`` behind, or with sim time
jumped back, the schedule restarts at the current instant. Odometry older than
``odom_timeout`` stops the steps (and the node commands nothing) until fresher odometry comes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wmr_common.stamps import NS

__all__ = ['CATCH_UP', 'DueSteps', 'StepScheduler']

CATCH_UP = NS  # [ns] further behind sim time than this, skip ahead instead


@dataclass
class DueSteps:
    """The instants [ns] to run a control step for now, in order; ``stale_age`` [s] is the age
    of the odometry when it was too old to go on (None: it was not)."""

    instants: list[int] = field(default_factory=list)
    stale_age: float | None = None


class StepScheduler:
    """The control steps due at a sim time, given the odometry stamps seen so far."""

    def __init__(self, period_ns: int, odom_timeout: float, catch_up_ns: int = CATCH_UP) -> None:
        self.period_ns = period_ns  # [ns] control period
        self.odom_timeout = odom_timeout  # [s]
        self.catch_up_ns = catch_up_ns
        self.pose_stamp_ns: int | None = None  # sim time of the latest odometry
        self.odom_period_ns: int | None = None  # spacing of the last two odometry stamps
        self.next_step_ns: int | None = None  # sim time of the next control step

    def set_period(self, period_ns: int) -> None:
        """A new control rate: the schedule restarts at the next call."""
        self.period_ns = period_ns
        self.next_step_ns = None

    def odometry(self, stamp_ns: int) -> None:
        """Odometry stamped ``stamp_ns`` arrived (the node takes stamp zero as now)."""
        if self.pose_stamp_ns is not None and stamp_ns > self.pose_stamp_ns:
            self.odom_period_ns = stamp_ns - self.pose_stamp_ns
        self.pose_stamp_ns = stamp_ns

    def due(self, now_ns: int) -> DueSteps:
        """Every step due by ``now_ns`` whose odometry is here, in order (none without
        odometry: the motors' cmd_timeout then stops the wheels)."""
        result = DueSteps()
        if self.pose_stamp_ns is None:
            return result
        period = self.period_ns
        if self.next_step_ns is None or now_ns - self.next_step_ns > self.catch_up_ns \
                or self.next_step_ns - now_ns > period:
            self.next_step_ns = now_ns - now_ns % period  # start, resume, or time jumped back
        while self.next_step_ns <= now_ns:
            due = self.next_step_ns
            age = (due - self.pose_stamp_ns) * 1e-9
            if age > self.odom_timeout:
                result.stale_age = age
                self.next_step_ns = now_ns + period - now_ns % period
                return result
            if self.odom_period_ns is not None and due - self.pose_stamp_ns >= self.odom_period_ns:
                return result  # odometry for this instant is on its way: its callback runs it
            result.instants.append(due)
            self.next_step_ns = due + period
        return result
