"""What every mission test asserts of a run that reached its goal (scripts/mission.py's
summary)."""

from __future__ import annotations

import math

GOAL_TOLERANCE = 0.1  # [m] the controller's default goal_tolerance


def assert_reached(code: int, output: str, summary: dict) -> None:
    assert code == 0, output[-4000:]
    assert summary['reached'] is True and summary['error'] is None, summary
    assert summary['reach_time'] > 0
    assert summary['min_clearance'] > 0, f'collision: {summary}'
    assert summary['plan_length'] > 0 and summary['optimal_length'] > 0
    goal = summary['goal']
    assert math.dist(summary['final_position'], goal) <= GOAL_TOLERANCE + 0.05, summary
