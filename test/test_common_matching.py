"""wmr_common.matching: the match reports nodes log and the mission's readiness decision.

D12 (issue 16): at real-time factor 1000 the mission unpaused while the graph listed both
motors' /wheel_cmd subscriptions but the controller's publisher had matched only the recorder,
and the robot stood still for 0.63 s of sim time. A graph-level count cannot see that; the
publisher's own report can.
"""

from __future__ import annotations

import pytest

from wmr_common.matching import latest_reports, match_report, parse_match_report, unmatched

pytestmark = pytest.mark.unit

CONTROLLER_LOG = """\
[INFO] [1797434752.1] [controller]: controller ready: law f3mpi, 100 Hz
[INFO] [1797434754.2] [controller]: /controller/state: 1 subscription(s) matched
[INFO] [1797434755.8] [controller]: /wheel_cmd: 1 subscription(s) matched
"""


def test_a_report_round_trips_through_a_log_line() -> None:
    line = f'[INFO] [1797434755.8] [controller]: {match_report("/controller/state", 2)}'
    assert parse_match_report(line) == ('/controller/state', 2)
    assert parse_match_report('[INFO] [1.0] [controller]: new plan: 4 waypoints') is None


def test_the_latest_report_of_each_topic_counts() -> None:
    log = CONTROLLER_LOG + '[INFO] [1797434755.9] [controller]: /wheel_cmd: 3 subscription(s) ' \
        'matched\n[INFO] [1797434759.8] [controller]: /wheel_cmd: 2 subscription(s) matched\n'
    assert latest_reports(log) == {'/controller/state': 1, '/wheel_cmd': 2}


def test_d12_the_graph_count_is_not_enough() -> None:
    """The graph shows motor_left, motor_right and record on /wheel_cmd; the controller's
    writer has matched one of them: not ready (the old check, subscriber counts only, was)."""
    graph_view = {('controller', '/wheel_cmd'): 3, ('controller', '/controller/state'): 2,
                  ('robot', '/odom'): 3}
    reported = {('controller', topic): count
                for topic, count in latest_reports(CONTROLLER_LOG).items()}
    reported[('robot', '/odom')] = 3
    assert unmatched(graph_view, reported) == {('controller', '/wheel_cmd'): (1, 3),
                                               ('controller', '/controller/state'): (1, 2)}
    reported.update({('controller', '/wheel_cmd'): 3, ('controller', '/controller/state'): 2})
    assert unmatched(graph_view, reported) == {}


def test_a_publisher_that_never_reported_is_short_by_everything() -> None:
    assert unmatched({('robot', '/clock'): 6}, {}) == {('robot', '/clock'): (0, 6)}
    assert unmatched({('robot', '/clock'): 6}, {('robot', '/clock'): 7}) == {}
