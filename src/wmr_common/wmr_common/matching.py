"""The publisher-side match report every wmr node logs, and what a supervisor makes of it.

DDS discovery is asymmetric: a subscriber can see a publisher (so the graph lists both) before
the publisher's writer has matched it, and what the writer publishes meanwhile never reaches
that subscriber. Only the publishing node knows when its writer matched; wmr nodes log it on
every change, as ``/wheel_cmd: 3 subscription(s) matched`` (``wmr_common.ros_node.log_matches``).
The mission runner reads these reports from the nodes' logs and waits, before letting sim time
run, until every publisher that matters has matched every subscription the graph shows for its
topic (:func:`unmatched`). No rclpy here.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Mapping

__all__ = ['latest_reports', 'match_report', 'parse_match_report', 'unmatched']

_PATTERN = re.compile(r'(/[\w/]+): (\d+) subscription\(s\) matched')


def match_report(topic: str, count: int) -> str:
    """The log line for ``count`` subscriptions matched by the node's ``topic`` publisher."""
    return f'{topic}: {count} subscription(s) matched'


def parse_match_report(text: str) -> tuple[str, int] | None:
    """(topic, count) of a match report found in ``text`` (a log line), else None."""
    found = _PATTERN.search(text)
    return None if found is None else (found.group(1), int(found.group(2)))


def latest_reports(log: str) -> dict[str, int]:
    """Topic -> the count of the last match report in a node's log (later lines win)."""
    return {found.group(1): int(found.group(2)) for found in _PATTERN.finditer(log)}


def unmatched(expected: Mapping[Hashable, int], reported: Mapping[Hashable, int]
              ) -> dict[Hashable, tuple[int, int]]:
    """The publishers whose reported match count is below the expected one.

    Both map a publisher (e.g. (node, topic)) to a number of subscriptions: ``expected`` those
    the graph shows for the topic, ``reported`` those the publisher says it matched (absent: no
    report yet, 0). Returns publisher -> (reported, expected) for every one still short.
    """
    return {key: (reported.get(key, 0), want) for key, want in expected.items()
            if reported.get(key, 0) < want}
