#!/usr/bin/env python3
"""Write a run's report: summary.json and PNG plots from a bag (directory or .mcap).

    python scripts/report.py runs/<timestamp>/bag [--out DIR] [--scenario FILE]

The logic is wmr_sim.report.write_report (the mission runner calls it too). Bad input (a
missing, corrupt or truncated bag) gives one clear line on stderr and exit code 2, never a
traceback (a refused --scenario file too); a truncated bag is reported with what could be
recovered.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='bag directory or single .mcap file')
    parser.add_argument('--out', default=None,
                        help='output directory (default: <bag>/../report)')
    parser.add_argument('--scenario', default=None,
                        help="the run's scenario file (dynamic obstacles): the trajectory plot "
                        'draws their tracks')
    args = parser.parse_args(argv)

    from wmr_sim.bag import BagError
    from wmr_sim.report import write_report
    from wmr_sim.scenario import ScenarioError

    try:
        summary = write_report(args.bag, args.out, scenario=args.scenario)
    except (BagError, ScenarioError) as error:
        print(f'report: error: {error}', file=sys.stderr)
        return 2
    for recovery in summary['recovered'] or []:
        print(f"report: warning: {recovery['description']}", file=sys.stderr)
    for warning in summary['warnings']:
        print(f'report: warning: {warning}', file=sys.stderr)
    shown = {key: summary[key] for key in ('reach_time', 'distance_travelled', 'plan_length',
                                           'min_clearance', 'tracking_error')}
    print(json.dumps(shown, indent=2))
    print(f"report: wrote summary.json and {len(summary['plots'])} plots "
          f"({', '.join(summary['plots'])})")
    return 0


if __name__ == '__main__':
    sys.exit(main())
