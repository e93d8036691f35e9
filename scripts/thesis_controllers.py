"""Placeholder: the controllers experiment of scripts/reproduce_thesis.py (not implemented yet)."""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this experiment's own options (beyond --json and --plots)."""


def run(args: argparse.Namespace) -> int:
    print('reproduce_thesis.py controllers: not implemented yet', file=sys.stderr)
    return 2
