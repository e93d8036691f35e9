"""builtin_interfaces/Time <-> integer nanoseconds of sim time, for the motor and robot nodes.

The nodes keep sim time as integer nanoseconds (docs/architecture.md, "Timing"), so ticks and
physics steps add up exactly; these convert at the message boundary.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time

__all__ = ['NS', 'stamp_ns', 'to_time']

NS = 1_000_000_000  # nanoseconds per second


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * NS + stamp.nanosec


def to_time(nanoseconds: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    sec, nanosec = divmod(nanoseconds, NS)
    return Time(sec=sec, nanosec=nanosec)
