"""The motor node's timing protocol as plain classes: commands, lock-step, ticks (no rclpy).

docs/architecture.md ("Timing") states the protocol; ``wmr_sim.motor_node`` only converts
messages and forwards its callbacks here. Sim time is integer nanoseconds; the wall clock is an
argument (``wall``, seconds of a monotonic clock), never read here.

- :class:`CommandSchedule`: the commands of one wheel over sim time. A command stamped in the
  future applies from the first physics step at or after its stamp; one stamped with a tick
  already integrated (a controller answering ``/clock`` = t) from t + clock_period, or from the
  next step integrated if that is later; stamp zero means "now". A command older than the one
  in force is ignored; ``cmd_timeout`` after its stamp (its arrival for stamp zero) the
  setpoint is zero.
- :class:`LockStep`: a command that answers a tick tells the motor a controller is answering;
  it learns the controller's period from consecutive answers (one tick until known) and says
  whether a tick must wait for the next answer, for at most ``command_wait`` of wall time.
- :class:`MotorTicker`: the motor state and its integration frontier; what the node does on
  a command, on ``/clock`` and on its wait timer, composed from the two above and
  :class:`~wmr_sim.motor.DcMotor`.
"""

from __future__ import annotations

import enum
import heapq
from dataclasses import dataclass, field

import numpy as np

from wmr_common.stamps import NS
from wmr_sim.motor import DcMotor

__all__ = ['CommandSchedule', 'LockStep', 'MotorEvent', 'MotorTicker', 'TickOutcome']

MAX_PENDING = 1000  # future-stamped commands kept at most


class CommandSchedule:
    """Setpoints [m/s] of one wheel over sim time [ns]: pending commands, the one in force."""

    def __init__(self, tick_ns: int, cmd_timeout_ns: int, max_pending: int = MAX_PENDING
                 ) -> None:
        self.tick_ns = tick_ns
        self.cmd_timeout_ns = cmd_timeout_ns
        self.max_pending = max_pending
        self.setpoint = 0.0  # [m/s] in force
        self.setpoint_stamp_ns: int | None = None  # its age reference (None: no command yet)
        self.pending: list[tuple[int, int, float, int]] = []  # (apply_ns, seq, setpoint, age)
        self._sequence = 0

    def add(self, setpoint: float, stamp_ns: int, frontier_ns: int) -> tuple[bool, bool]:
        """Schedule a command stamped ``stamp_ns`` given the integration frontier.

        Returns (answer, dropped): whether it answers a tick already integrated, and whether
        the earliest pending command was dropped to make room.
        """
        answer = 0 < stamp_ns <= frontier_ns  # answers a tick, not scheduled for the future
        if stamp_ns == 0:
            apply_at, age_reference = frontier_ns, frontier_ns
        elif answer:
            apply_at, age_reference = max(stamp_ns + self.tick_ns, frontier_ns), stamp_ns
        else:
            apply_at, age_reference = stamp_ns, stamp_ns
        dropped = len(self.pending) >= self.max_pending
        if dropped:
            heapq.heappop(self.pending)
        heapq.heappush(self.pending, (apply_at, self._sequence, setpoint, age_reference))
        self._sequence += 1
        return answer, dropped

    def apply_due(self, now_ns: int) -> None:
        """Make the latest command due at ``now_ns`` the one in force."""
        while self.pending and self.pending[0][0] <= now_ns:
            _, _, setpoint, age_reference = heapq.heappop(self.pending)
            if self.setpoint_stamp_ns is not None and age_reference < self.setpoint_stamp_ns:
                continue  # older than the command in force
            self.setpoint, self.setpoint_stamp_ns = setpoint, age_reference

    def next_due(self) -> int | None:
        """Sim time [ns] at which the earliest pending command applies (None: none pending)."""
        return self.pending[0][0] if self.pending else None

    def timeout_at(self) -> int | None:
        """First sim time [ns] at which the command in force is too old, None if none is."""
        if self.setpoint_stamp_ns is None or self.setpoint == 0.0:
            return None
        return self.setpoint_stamp_ns + self.cmd_timeout_ns + 1

    def clear(self) -> None:
        """Forget every command: at rest, as before the first one."""
        self.pending.clear()
        self.setpoint, self.setpoint_stamp_ns = 0.0, None


class LockStep:
    """Whether a tick must wait for a controller's answer, and for how long (wall time)."""

    def __init__(self, tick_ns: int, command_wait: float) -> None:
        self.tick_ns = tick_ns
        self.command_wait = command_wait  # [s] wall; 0 disables the lock-step
        self.last_answer_ns: int | None = None
        self.answer_period_ns: int | None = None  # the controller's, once two answers came
        self.expecting = False
        self.deferred_ns: int | None = None  # /clock time whose tick waits for an answer
        self.deferred_since = 0.0  # [s] wall (monotonic) when it began to wait

    def note_answer(self, stamp_ns: int) -> None:
        if self.last_answer_ns is not None:
            if stamp_ns <= self.last_answer_ns:
                return
            gap = stamp_ns - self.last_answer_ns
            self.answer_period_ns = gap if gap <= NS else None
        self.last_answer_ns = stamp_ns
        self.expecting = True

    def must_wait(self, now_ns: int) -> bool:
        """Whether the tick starting at ``now_ns`` needs an answer that has not arrived."""
        if self.command_wait <= 0.0 or not self.expecting or self.last_answer_ns is None:
            return False
        expected = self.last_answer_ns + (self.answer_period_ns or self.tick_ns)
        return expected <= now_ns - self.tick_ns  # it would apply at or before now_ns

    def defer(self, now_ns: int, wall: float) -> None:
        self.deferred_ns, self.deferred_since = now_ns, wall

    def expired(self, wall: float) -> bool:
        """A deferred tick has waited ``command_wait`` [s] of wall time."""
        return self.deferred_ns is not None and wall - self.deferred_since >= self.command_wait

    def give_up(self) -> None:
        """Stop expecting answers until the next one arrives (a dead controller waits once)."""
        self.expecting = False


class MotorEvent(enum.Enum):
    """What the node should tell its user about (each logged at its own call site)."""

    COMMAND_DROPPED = 'more than MAX_PENDING future commands queued; dropped the earliest'
    TIMED_OUT = 'no command for cmd_timeout: setpoint 0'
    OFF_GRID = '/clock off the physics-step grid: the remainder of the step skipped'
    CLOCK_JUMPED_BACK = '/clock jumped back: restarted at rest'
    GAVE_UP_WAITING = 'no answer within command_wait: integrated without it'


@dataclass
class TickOutcome:
    """What a callback did: whether a tick ran (publish the state), and events with their time.

    ``events`` holds (event, sim time [ns]): the tick's end for OFF_GRID, the new clock for
    CLOCK_JUMPED_BACK, the tick start for GAVE_UP_WAITING, 0 otherwise.
    """

    ran: bool = False
    events: list[tuple[MotorEvent, int]] = field(default_factory=list)


class MotorTicker:
    """One wheel's motor integrated tick by tick in lock-step with /clock and a controller."""

    def __init__(self, motor: DcMotor, step_ns: int, tick_ns: int, cmd_timeout_ns: int,
                 command_wait: float) -> None:
        if step_ns <= 0 or tick_ns % step_ns:
            raise ValueError(f'the tick ({tick_ns} ns) must be a positive multiple of the '
                             f'physics step ({step_ns} ns)')
        self.motor = motor
        self.step_ns = step_ns
        self.tick_ns = tick_ns
        self.schedule = CommandSchedule(tick_ns, cmd_timeout_ns)
        self.lock_step = LockStep(tick_ns, command_wait)
        self.state: np.ndarray = motor.initial_state()
        self.time_ns: int | None = None  # integration frontier: ``state`` is at this sim time
        self.voltage = 0.0  # [V] over the last physics step

    def command(self, setpoint: float, stamp_ns: int, wall: float) -> TickOutcome:
        """A (finite) rim speed setpoint [m/s] stamped ``stamp_ns`` arrived."""
        outcome = TickOutcome()
        frontier = self.time_ns if self.time_ns is not None else 0
        answer, dropped = self.schedule.add(setpoint, stamp_ns, frontier)
        if dropped:
            outcome.events.append((MotorEvent.COMMAND_DROPPED, 0))
        if answer or (stamp_ns == 0 and frontier == self.tick_ns):
            self.lock_step.note_answer(stamp_ns)  # at t = 0 a zero stamp answers tick 0
        deferred = self.lock_step.deferred_ns
        if deferred is not None and not self.lock_step.must_wait(deferred):
            self._run_tick(deferred, outcome)
        return outcome

    def clock(self, now_ns: int, wall: float) -> TickOutcome:
        """/clock = ``now_ns``: integrate [now, now + tick) unless it must wait for an answer."""
        outcome = TickOutcome()
        if self.time_ns is None or now_ns + self.tick_ns < self.time_ns:
            if self.time_ns is not None:
                outcome.events.append((MotorEvent.CLOCK_JUMPED_BACK, now_ns))
                self.schedule.clear()
            self.time_ns, self.state = now_ns, self.motor.initial_state()
            self.lock_step.deferred_ns = None
        if self.lock_step.deferred_ns is not None:
            return outcome  # still waiting for the controller (the robot re-sent the tick)
        if now_ns + self.tick_ns > self.time_ns and self.lock_step.must_wait(now_ns):
            self.lock_step.defer(now_ns, wall)
            return outcome
        self._run_tick(now_ns, outcome)
        return outcome

    def check_wait(self, wall: float) -> TickOutcome:
        """The wait timer: give up on an answer not there after ``command_wait``."""
        outcome = TickOutcome()
        if not self.lock_step.expired(wall):
            return outcome
        deferred = self.lock_step.deferred_ns
        outcome.events.append((MotorEvent.GAVE_UP_WAITING, deferred - self.tick_ns))
        self.lock_step.give_up()
        self._run_tick(deferred, outcome)
        return outcome

    def _run_tick(self, now_ns: int, outcome: TickOutcome) -> None:
        """Integrate the tick [now, now + tick) (if not yet done); the state is then due."""
        self.lock_step.deferred_ns = None
        target = now_ns + self.tick_ns
        if target > self.time_ns:
            self._integrate_to(target, outcome)
        outcome.ran = True

    def _integrate_to(self, target_ns: int, outcome: TickOutcome) -> None:
        """Advance the motor from ``time_ns`` to ``target_ns`` in whole physics steps."""
        schedule = self.schedule
        while self.time_ns < target_ns:
            schedule.apply_due(self.time_ns)
            timeout = schedule.timeout_at()
            if timeout is not None and timeout <= self.time_ns:
                outcome.events.append((MotorEvent.TIMED_OUT, 0))
                schedule.setpoint = 0.0
                timeout = None
            until = target_ns
            due = schedule.next_due()
            if due is not None:
                until = min(until, max(due, self.time_ns + 1))
            if timeout is not None:
                until = min(until, timeout)
            steps = max(1, -(-(until - self.time_ns) // self.step_ns))  # ceil
            steps = min(steps, (target_ns - self.time_ns) // self.step_ns)
            if steps == 0:  # /clock off the physics-step grid: drop the fraction of a step
                outcome.events.append((MotorEvent.OFF_GRID, target_ns))
                self.time_ns = target_ns
                break
            self.voltage = self.motor.voltage(schedule.setpoint)
            self.state = self.motor.advance(self.state, self.voltage, steps)[-1]
            self.time_ns += steps * self.step_ns
