"""Command-line pieces shared by scripts/tune.py, scripts/sweep.py and bench/sweep_bench.py.

Exit codes (every script that uses these): 0 done; 2 bad arguments, an unreadable input file
or an unreachable Dask scheduler (one line on stderr); 1 the work failed (one line on stderr,
e.g. the output file cannot be written).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from wmr_control.laws import LAW_NAMES, LAWS
from wmr_control.objective import Weights

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

EXIT_CODES = """exit codes:
  0  done
  1  the work failed (e.g. the JSON file cannot be written); one line on stderr
  2  bad arguments, an unreadable input file or an unreachable --scheduler; one line on stderr"""


class UsageError(Exception):
    """A bad argument: reported in one line, exit 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage block) and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def parser(description: str, epilog: str = '') -> OneLineParser:
    return OneLineParser(description=description,
                         epilog=(epilog + '\n\n' if epilog else '') + EXIT_CODES,
                         formatter_class=argparse.RawDescriptionHelpFormatter)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {value}')
    return value


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'must be >= 0, got {value}')
    return value


def laws(text: str) -> list[str]:
    """'all' or a comma-separated list of the 15 laws."""
    if text.strip().lower() == 'all':
        return list(LAW_NAMES)
    names = [name.strip().lower() for name in text.split(',') if name.strip()]
    unknown = [name for name in names if name not in LAWS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f'unknown law(s) {", ".join(unknown) or "(none given)"}; valid laws are: '
            f'{", ".join(LAW_NAMES)} (or all)')
    return list(dict.fromkeys(names))


def weights(text: str) -> Weights:
    """'time=1,energy=0.2' (others keep their defaults) or a JSON file of the same keys."""
    path = Path(text)
    try:
        if '=' not in text and path.suffix == '.json':
            values = json.loads(path.read_text())
            if not isinstance(values, dict):
                raise ValueError('the JSON file must hold an object of weights')
        else:
            values = {}
            for item in text.split(','):
                key, sep, value = item.partition('=')
                if not sep:
                    raise ValueError(f'{item!r} is not NAME=VALUE')
                values[key.strip()] = float(value)
        return Weights.from_mapping(values)
    except (OSError, ValueError, TypeError) as error:
        raise argparse.ArgumentTypeError(f'bad weights {text!r}: {error}') from None


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group('where the simulations run (Dask)')
    group.add_argument('--workers', type=non_negative_int, default=2,
                       help='worker processes of the embedded local cluster (default 2; '
                            '0 runs everything in this process, without Dask)')
    group.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                       help='use an existing Dask cluster (dask scheduler + dask worker, '
                            'started in the workspace environment) instead')
    group.add_argument('--connect-timeout', type=float, default=5.0, metavar='S',
                       help='seconds to wait for --scheduler and a worker (default 5)')
    group.add_argument('--no-progress', action='store_true',
                       help='no progress bar (it is shown on stderr only for a terminal)')


def unwritable(path: str | None) -> str | None:
    """Why ``path`` cannot take the output (checked before hours of work), or None."""
    if path is None:
        return None
    target = Path(path)
    if target.is_dir():
        return f'--json {path} is a directory'
    parent = target.parent if str(target.parent) else Path('.')
    if not parent.is_dir():
        return f'--json {path}: directory {parent} does not exist'
    if not os.access(parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        return f'--json {path} is not writable'
    return None


def write_json(path: str, data: dict) -> None:
    text = json.dumps(data, indent=1, sort_keys=False, allow_nan=False) + '\n'
    Path(path).write_text(text)


def fail(prog: str, message: str, code: int) -> int:
    print(f'{prog}: error: {message}', file=sys.stderr)
    return code
