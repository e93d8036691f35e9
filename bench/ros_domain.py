"""A ROS_DOMAIN_ID for a benchmark's node graph that no test or benchmark on this machine uses.

The scheme of test/conftest.py: one flock'ed file per domain in /tmp/wmr-ros-domains, held
until the process exits (or the returned file is closed). Benchmarks take domains from the top
down, the tests from a pid-dependent start, so they rarely probe each other's locks.
"""

from __future__ import annotations

import fcntl
from pathlib import Path
from typing import IO

LOCK_DIRECTORY = Path('/tmp/wmr-ros-domains')
DOMAINS = range(230, 0, -1)  # the tests' range (1..230), from the top


def lease_domain() -> tuple[int, IO[str]]:
    """(domain id, the lock file holding it); SystemExit when every domain is taken."""
    LOCK_DIRECTORY.mkdir(parents=True, exist_ok=True)
    for domain in DOMAINS:
        handle = open(LOCK_DIRECTORY / f'{domain}.lock', 'w')  # noqa: SIM115 - held until exit
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, handle
        except BlockingIOError:
            handle.close()
    raise SystemExit(f'no free ROS_DOMAIN_ID: every lock in {LOCK_DIRECTORY} is held')
