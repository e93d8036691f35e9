#!/usr/bin/env python3
"""Reproduce the thesis's result tables beside wmr's own results.

    python scripts/reproduce_thesis.py controllers [--json FILE] [--plots DIR]
    python scripts/reproduce_thesis.py planner [--json FILE] [--plots DIR]

``controllers``: the 15 control laws x 3 targets of tables 4.1-4.6 in the batch simulator
(scripts/thesis_controllers.py). ``planner``: the ACO experiments of tables 4.7-4.11
(scripts/thesis_planner.py). Run inside the workspace environment
(``source install/setup.bash``).
"""

from __future__ import annotations

import argparse
import sys

import thesis_controllers  # scripts/ is this script's directory, so it is on sys.path
import thesis_planner

EXPERIMENTS = {
    'controllers': thesis_controllers,
    'planner': thesis_planner,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    commands = parser.add_subparsers(dest='experiment', required=True, metavar='EXPERIMENT')
    for name, module in EXPERIMENTS.items():
        sub = commands.add_parser(name, help=module.__doc__.strip().splitlines()[0])
        sub.add_argument('--json', metavar='FILE', help='write every run as JSON to FILE')
        sub.add_argument('--plots', metavar='DIR', help='write PNG figures to DIR')
        module.add_arguments(sub)
    args = parser.parse_args(argv)
    return EXPERIMENTS[args.experiment].run(args)


if __name__ == '__main__':
    sys.exit(main())
