"""builtin_interfaces/Time <-> integer nanoseconds and seconds (no rclpy here).

Nodes keep sim time as integer nanoseconds (docs/architecture.md, "Timing"), so ticks and
physics steps add up exactly; these convert at the message boundary.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time

__all__ = ['NS', 'seconds', 'stamp_ns', 'to_time']

NS = 1_000_000_000  # nanoseconds per second


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time (anything with ``sec`` and ``nanosec``) -> integer nanoseconds."""
    return stamp.sec * NS + stamp.nanosec


def seconds(stamp: Any) -> float:
    """builtin_interfaces/Time -> seconds [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_time(nanoseconds: int) -> Time:
    """Integer nanoseconds (>= 0) -> builtin_interfaces/Time."""
    sec, nanosec = divmod(nanoseconds, NS)
    return Time(sec=sec, nanosec=nanosec)
