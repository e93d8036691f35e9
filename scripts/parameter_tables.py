#!/usr/bin/env python3
"""Write the parameter tables of README.md and docs/architecture.md from the nodes' specs.

Each table sits between ``<!-- parameter table: NAME -->`` and ``<!-- end of parameter table
-->`` and is generated from the node's ParameterTable (wmr_sim.parameters,
wmr_control.parameters, wmr_planner.config), so the documented names, defaults, units and
ranges are the ones the nodes declare (test_parameter_docs.py checks the files equal what this
script writes).

    python scripts/parameter_tables.py          rewrite the tables in place
    python scripts/parameter_tables.py --check  exit 1 if a table differs from its specs

Exit status: 0 done (or up to date); 1 with --check, a table is out of date; 2 a file lacks a
table it should have.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from wmr_common.parameters import ParameterTable, markdown_table
from wmr_control.parameters import CONTROLLER_PARAMETERS, NAVIGATOR_PARAMETERS
from wmr_planner.config import PLANNER_PARAMETERS
from wmr_sim.parameters import (
    MOTOR_PARAMETERS,
    RECORD_PARAMETERS,
    REPLAY_PARAMETERS,
    ROBOT_PARAMETERS,
    WORLD_PARAMETERS,
)

REPO_ROOT = Path(__file__).resolve().parent.parent
SHORT = ('parameter', 'default', 'unit', 'meaning')
FULL = ('parameter', 'type', 'default', 'unit', 'range', 'read-only', 'meaning')

# table name -> (file, the node tables, columns)
TABLES: dict[str, tuple[str, tuple[ParameterTable, ...], tuple[str, ...]]] = {
    'sim': ('README.md', (MOTOR_PARAMETERS, ROBOT_PARAMETERS),
            ('parameter', 'node', 'default', 'unit', 'meaning')),
    'record': ('README.md', (RECORD_PARAMETERS,), SHORT),
    'replay': ('README.md', (REPLAY_PARAMETERS,), SHORT),
    'motor-robot': ('docs/architecture.md', (MOTOR_PARAMETERS, ROBOT_PARAMETERS),
                    ('parameter', 'node', 'type', 'default', 'unit', 'range', 'read-only',
                     'meaning')),
    'controller': ('docs/architecture.md', (CONTROLLER_PARAMETERS,), FULL),
    'navigator-readme': ('README.md', (NAVIGATOR_PARAMETERS,), SHORT),
    'navigator': ('docs/architecture.md', (NAVIGATOR_PARAMETERS,), FULL),
    'world-readme': ('README.md', (WORLD_PARAMETERS,), SHORT),
    'world': ('docs/architecture.md', (WORLD_PARAMETERS,), FULL),
    'planner-readme': ('README.md', (PLANNER_PARAMETERS,), SHORT),
    'planner': ('docs/architecture.md', (PLANNER_PARAMETERS,), FULL),
}

END = '<!-- end of parameter table -->'


def begin(name: str) -> str:
    return f'<!-- parameter table: {name} -->'


def render(name: str, text: str) -> str:
    """``text`` (a whole file) with table ``name`` regenerated.

    Raises:
        LookupError: the file has no such table (or its end marker is missing).
    """
    _path, tables, columns = TABLES[name]
    pattern = re.compile(re.escape(begin(name)) + r'\n.*?' + re.escape(END), re.DOTALL)
    if not pattern.search(text):
        raise LookupError(f'no "{begin(name)} ... {END}" block')
    table = markdown_table(tables, columns)
    return pattern.sub(lambda _match: f'{begin(name)}\n{table}{END}', text, count=1)


def rendered_files(root: Path = REPO_ROOT) -> dict[Path, tuple[str, str]]:
    """Every documented file: (its text now, its text with every table regenerated)."""
    files: dict[Path, tuple[str, str]] = {}
    for name, (relative, _tables, _columns) in TABLES.items():
        path = root / relative
        current, new = files.get(path, (path.read_text(), path.read_text()))
        try:
            files[path] = (current, render(name, new))
        except LookupError as error:
            raise LookupError(f'{relative}: {error}') from None
    return files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true',
                        help='only check that the tables are up to date')
    args = parser.parse_args(argv)
    try:
        files = rendered_files()
    except LookupError as error:
        print(f'parameter_tables.py: error: {error}', file=sys.stderr)
        return 2
    stale = [path for path, (current, new) in files.items() if current != new]
    if args.check:
        for path in stale:
            print(f'{path.relative_to(REPO_ROOT)}: parameter tables out of date; run '
                  'python scripts/parameter_tables.py', file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(files[path][1])
        print(f'rewrote the parameter tables of {path.relative_to(REPO_ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
