"""wmr_sim.command_timeout: cmd_vel_timeout as diff_drive_controller applies it."""

from __future__ import annotations

import math

import pytest

from wmr_sim.command_timeout import CommandTimeout

pytestmark = pytest.mark.unit

STOP = (0.0, 0.0)


def test_nothing_received_means_stop():
    timeout = CommandTimeout(0.5, STOP)
    assert timeout.command(now=100.0) == STOP and timeout.expired(100.0)
    assert timeout.age(100.0) == math.inf


def test_a_command_is_followed_until_it_is_older_than_the_timeout():
    timeout = CommandTimeout(0.5, STOP)
    timeout.received((1.0, 0.2), stamp=10.0, now=10.05)
    assert timeout.command(now=10.4) == (1.0, 0.2)
    assert timeout.command(now=10.5) == (1.0, 0.2)  # exactly 0.5 s old: still followed
    assert timeout.command(now=10.5001) == STOP  # older than 0.5 s: stop
    assert timeout.age(10.25) == pytest.approx(0.25)


def test_the_age_counts_from_the_stamp_not_from_receipt():
    # stamped 0.4 s before it arrived (a slow link): 0.1 s of it is left
    timeout = CommandTimeout(0.5, STOP)
    timeout.received((0.3, 0.0), stamp=20.0, now=20.4)
    assert timeout.command(now=20.45) == (0.3, 0.0)
    assert timeout.command(now=20.55) == STOP


def test_an_unstamped_command_is_stamped_on_receipt():
    timeout = CommandTimeout(0.5, STOP)
    timeout.received((0.3, 0.1), stamp=0.0, now=7.0)
    assert timeout.command(now=7.5) == (0.3, 0.1) and timeout.command(now=7.6) == STOP


def test_a_newer_command_replaces_the_old_one():
    timeout = CommandTimeout(0.5, STOP)
    timeout.received((1.0, 0.0), stamp=1.0, now=1.0)
    timeout.received((0.5, -0.5), stamp=1.4, now=1.4)
    assert timeout.command(now=1.8) == (0.5, -0.5)


@pytest.mark.parametrize('value', [0.0, -1.0, math.nan, math.inf])
def test_bad_timeouts_are_refused(value):
    with pytest.raises(ValueError, match='cmd_vel_timeout must be a positive number'):
        CommandTimeout(value, STOP)


def test_non_finite_stamps_are_refused():
    with pytest.raises(ValueError, match='stamps must be finite'):
        CommandTimeout(0.5, STOP).received((1.0, 0.0), stamp=math.nan, now=1.0)
