#!/usr/bin/env bash
# Run pytest and turn its exit code 5 ("no tests collected") into a clear failure:
# a test run that ran nothing must not pass silently.
set -u
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "run_pytest: pytest collected no tests from: $*" >&2
  exit 1
fi
exit "$rc"
