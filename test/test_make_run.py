"""`make run` — the README's first command — completes the default mission from this checkout."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
from pathlib import Path

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.graph


def test_make_run_completes_the_default_mission(ros_domain: int, tmp_path: Path) -> None:
    out = tmp_path / 'run'
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    result = subprocess.run(['make', 'run', f'RUN_ARGS=--out {out}'], cwd=REPO_ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-4000:]
    assert '== wmr mission: REACHED ==' in output
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['reached'] and summary['error'] is None
    assert math.dist(summary['final_position'], (20.0, 20.0)) <= 0.15
    assert summary['min_clearance'] > 0
    assert len(list(Path(summary['plots']).glob('*.png'))) >= 4
    # the summary prints the wall time the mission took
    assert re.search(r'wall time\s+\d+\.\d s', output)
