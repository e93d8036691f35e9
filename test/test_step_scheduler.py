"""wmr_control.step_scheduler: which control steps are due, from sim time and odometry stamps.

Every expectation is worked out by hand from the rule (docs/architecture.md, "Timing"): a step
is due at each multiple of the period, runs with the odometry of its instant when one is
expected, is answered in order when behind, and stops on stale odometry.
"""

from __future__ import annotations

import pytest

from wmr_control.step_scheduler import StepScheduler

pytestmark = pytest.mark.unit

MS = 1_000_000  # [ns]
PERIOD = 10 * MS  # 100 Hz


@pytest.fixture
def scheduler() -> StepScheduler:
    return StepScheduler(PERIOD, odom_timeout=0.5)


def test_nothing_is_due_without_odometry(scheduler) -> None:
    assert scheduler.due(50 * MS).instants == []


def test_the_first_step_is_the_current_instant(scheduler) -> None:
    scheduler.odometry(20 * MS)
    assert scheduler.due(27 * MS).instants == [20 * MS]  # 27 ms: the instant is 20 ms
    assert scheduler.due(29 * MS).instants == []  # 20 ms is done; 30 ms is not yet due


def test_a_step_whose_odometry_is_expected_waits_for_it(scheduler) -> None:
    scheduler.odometry(0)
    scheduler.odometry(10 * MS)  # odometry every 10 ms
    assert scheduler.due(10 * MS).instants == [10 * MS]
    # /clock = 20 ms seen before /odom stamped 20 ms: that odometry is on its way
    assert scheduler.due(20 * MS).instants == []
    scheduler.odometry(20 * MS)
    assert scheduler.due(20 * MS).instants == [20 * MS]


def test_odometry_at_half_the_rate_answers_every_instant(scheduler) -> None:
    scheduler.odometry(0)
    scheduler.odometry(20 * MS)  # 50 Hz odometry, 100 Hz control
    assert scheduler.due(20 * MS).instants == [20 * MS]
    assert scheduler.due(30 * MS).instants == [30 * MS]  # 10 ms < the 20 ms odometry period
    assert scheduler.due(40 * MS).instants == []  # 20 ms after the pose: its update is due
    scheduler.odometry(40 * MS)
    assert scheduler.due(40 * MS).instants == [40 * MS]


def test_behind_sim_time_every_missed_instant_is_answered_in_order(scheduler) -> None:
    scheduler.odometry(0)
    assert scheduler.due(0).instants == [0]
    scheduler.odometry(50 * MS)  # one odometry for a 50 ms gap (a busy node)
    assert scheduler.due(50 * MS).instants == [10 * MS, 20 * MS, 30 * MS, 40 * MS, 50 * MS]


def test_more_than_a_second_behind_it_skips_ahead(scheduler) -> None:
    scheduler.odometry(0)
    assert scheduler.due(0).instants == [0]
    scheduler.odometry(1500 * MS)
    assert scheduler.due(1500 * MS).instants == [1500 * MS]


def test_sim_time_jumping_back_restarts_the_schedule(scheduler) -> None:
    scheduler.odometry(500 * MS)
    assert scheduler.due(500 * MS).instants == [500 * MS]
    scheduler.odometry(30 * MS)
    assert scheduler.due(30 * MS).instants == [30 * MS]


def test_stale_odometry_stops_the_steps(scheduler) -> None:
    scheduler.odometry(0)
    assert scheduler.due(0).instants == [0]
    due = scheduler.due(600 * MS)  # the instant 10 ms is answered, ..., 510 ms is too old
    assert due.instants == [k * 10 * MS for k in range(1, 51)]
    assert due.stale_age == pytest.approx(0.51)
    assert scheduler.due(605 * MS).instants == []  # still stale, nothing more is answered
    scheduler.odometry(605 * MS)
    assert scheduler.due(610 * MS).instants == [610 * MS]


def test_a_new_period_restarts_at_the_current_instant(scheduler) -> None:
    scheduler.odometry(0)
    assert scheduler.due(0).instants == [0]
    scheduler.set_period(20 * MS)
    scheduler.odometry(50 * MS)
    assert scheduler.due(50 * MS).instants == [40 * MS]
    scheduler.odometry(60 * MS)
    assert scheduler.due(60 * MS).instants == [60 * MS]
