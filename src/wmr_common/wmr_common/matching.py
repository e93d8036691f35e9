"""The publisher-side match report every wmr node logs (no rclpy here).

DDS discovery is asymmetric: a subscriber can see a publisher (so the graph lists both) before
the publisher's writer has matched it, and what the writer publishes meanwhile never reaches
that subscriber. Only the publishing node knows when its writer matched; wmr nodes log it on
every change, as ``/wheel_cmd: 3 subscription(s) matched``, through rclpy's logger, which also
publishes it on ``/rosout``. The mission runner (and the graph tests) wait for these reports
before letting sim time run.
"""

from __future__ import annotations

import re

__all__ = ['match_report', 'parse_match_report']

_PATTERN = re.compile(r'(/[\w/]+): (\d+) subscription\(s\) matched')


def match_report(topic: str, count: int) -> str:
    """The log line for ``count`` subscriptions matched by the node's ``topic`` publisher."""
    return f'{topic}: {count} subscription(s) matched'


def parse_match_report(text: str) -> tuple[str, int] | None:
    """(topic, count) of a match report found in ``text`` (a log line), else None."""
    found = _PATTERN.search(text)
    return None if found is None else (found.group(1), int(found.group(2)))
