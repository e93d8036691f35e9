"""The latest velocity command while it is fresh, a stop once it is older than the timeout.

A base driven by cmd_vel must stop when its commands stop (the sender died, the network
dropped): diff_drive_controller's ``cmd_vel_timeout``. The age of a command is measured from
its stamp (the header stamp of a TwistStamped); a command stamped 0 is stamped on receipt, as
diff_drive_controller does. Times are seconds on the node's clock (sim or wall), passed in:
this class reads no clock.
"""

from __future__ import annotations

import math
from typing import Generic, TypeVar

__all__ = ['CommandTimeout']

Command = TypeVar('Command')


class CommandTimeout(Generic[Command]):
    """Hold the latest command and give ``stop`` instead once it is older than ``timeout``.

    Args:
        timeout: [s] how old a command may be and still be followed (diff_drive_controller's
            ``cmd_vel_timeout``, default 0.5 s there); a command exactly ``timeout`` old is
            still followed.
        stop: what to command when there is no fresh command, e.g. ``(0.0, 0.0)``.

    Raises:
        ValueError: ``timeout`` is not a positive finite number of seconds.
    """

    def __init__(self, timeout: float, stop: Command) -> None:
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ValueError(f'cmd_vel_timeout must be a positive number of seconds, '
                             f'got {timeout}')
        self.timeout = float(timeout)
        self.stop = stop
        self._command: Command | None = None
        self._stamp = -math.inf  # [s] of the latest command

    def received(self, command: Command, stamp: float, now: float) -> None:
        """A command arrived at ``now`` [s], stamped ``stamp`` [s] (0: not stamped)."""
        if not (math.isfinite(stamp) and math.isfinite(now)):
            raise ValueError(f'stamps must be finite seconds, got stamp={stamp}, now={now}')
        self._command = command
        self._stamp = now if stamp == 0.0 else stamp

    def age(self, now: float) -> float:
        """[s] since the latest command's stamp; ``inf`` before the first command."""
        return now - self._stamp

    def expired(self, now: float) -> bool:
        return self._command is None or self.age(now) > self.timeout

    def command(self, now: float) -> Command:
        """The command to follow at ``now`` [s]: the latest one, or ``stop`` if it is stale."""
        return self.stop if self.expired(now) else self._command
