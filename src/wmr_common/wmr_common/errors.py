"""The exception a node raises when it cannot start with its configuration (no rclpy here)."""

from __future__ import annotations

__all__ = ['StartupError']


class StartupError(Exception):
    """The node cannot start: a bad parameter value, an input it cannot open.

    ``wmr_common.ros_node.run_node`` logs the message as one line and exits with code 2.
    """
