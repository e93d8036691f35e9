"""Errors raised by the bag core: one family, each message naming the file and the problem."""

from __future__ import annotations

__all__ = ['BagError', 'BagNotFoundError', 'BagFormatError', 'UnknownTypeError']


class BagError(Exception):
    """Base class of every error the bag core raises on bad input."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag directory, the .mcap file or a file its metadata names does not exist."""


class BagFormatError(BagError):
    """The input exists but is not a readable rosbag2/MCAP bag (corrupt, wrong format, bad YAML)."""


class UnknownTypeError(BagError, LookupError):
    """A message type whose definition is not installed (not in the ament index) or malformed."""
