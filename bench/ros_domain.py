"""A ROS_DOMAIN_ID for a benchmark's node graph that no test or benchmark on this machine uses.

The lease of ``wmr_sim.graph.lease_domain`` (the tests' too): one flock'ed file per domain,
held until the process exits (or the returned file is closed). Benchmarks take domains from the
top down, the tests from a pid-dependent start, so they rarely probe each other's locks.
"""

from __future__ import annotations

from typing import IO

from wmr_sim.graph import LEASED_DOMAINS
from wmr_sim.graph import lease_domain as lease


def lease_domain() -> tuple[int, IO[str]]:
    """(domain id, the lock file holding it); SystemExit when every domain is taken."""
    try:
        return lease(reversed(LEASED_DOMAINS))
    except RuntimeError as error:
        raise SystemExit(str(error)) from None
