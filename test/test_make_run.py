"""`make run` — the README's first command — completes and prints its summary."""

from __future__ import annotations

import os
import subprocess

from conftest import REPO_ROOT


def test_make_run_succeeds(ros_domain: int) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    result = subprocess.run(['make', 'run'], cwd=REPO_ROOT, env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert 'nodes up (separate processes)' in result.stdout
    assert 'PlanPath (1, 1) -> (20, 20): error_code=0' in result.stdout
