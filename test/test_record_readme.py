"""README.md, "Recording, replay and reports": its commands run, its summary table is real.

The record, replay and report commands are taken from the README text (with ``runs/demo``
moved into a temporary directory) and run as written; the summary table lists only keys the
report writes. (The parameter tables are generated from the nodes' specs:
test_parameter_docs.py.)
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

from support.ros import published_counts, start_publisher, wait_for_output

README = (REPO_ROOT / 'README.md').read_text()
START = README.index('## Recording, replay and reports')
SECTION = README[START:README.index('\n## ', START + 1)]


def commands() -> list[str]:
    lines = []
    for block in re.findall(r'```bash\n(.*?)```', SECTION, flags=re.DOTALL):
        lines += [line for line in block.splitlines() if line and not line.startswith('source')]
    return lines


def command(start: str, demo) -> list[str]:
    (line,) = [c for c in commands() if c.startswith(start)]
    return shlex.split(line.replace('runs/demo', str(demo)))


def table(heading: str) -> list[str]:
    """First-column names of the table after ``heading``."""
    text = SECTION[SECTION.index(heading):]
    separator = text.index('| ---')
    rows = text[separator:text.index('\n\n', separator)].splitlines()[1:]
    names = []
    for row in rows:
        names += re.findall(r'`(\w+)`', row.split('|')[1])
    return names


@pytest.mark.unit
def test_the_readme_names_three_commands():
    assert [c.split()[0] for c in commands()] == [
        'install/wmr_sim/lib/wmr_sim/record', 'install/wmr_sim/lib/wmr_sim/replay', 'python']


@pytest.mark.graph
def test_record_replay_and_report_commands_run_as_written(graph, ros_probe, tmp_path):
    demo = tmp_path / 'demo'
    publisher = start_publisher(graph, '--count', '100', '--rate', '100')
    recorder = graph.start_command(command('install/wmr_sim/lib/wmr_sim/record', demo),
                                   label='record', cwd=REPO_ROOT)
    wait_for_output(ros_probe, recorder, "subscribed to '/odom'")
    published = published_counts(ros_probe, publisher)
    assert recorder.stop(timeout=20) == 0, recorder.output()
    from wmr_sim.bag import BagReader

    recorded = {n: t.message_count for n, t in BagReader(demo / 'bag').topics.items()}
    assert '/rosout' not in recorded and '/parameter_events' not in recorded  # excluded
    assert all(recorded[topic] == count for topic, count in published.items())

    replay = graph.start_command(command('install/wmr_sim/lib/wmr_sim/replay', demo),
                                 label='replay', cwd=REPO_ROOT)
    ros_probe.wait_for(lambda: not replay.alive(), 120.0, 'replay to finish')
    assert replay.returncode == 0, replay.output()
    # (the command does not wait for subscribers, so what a late listener gets is not checked)
    assert f'played {sum(recorded.values())} messages' in replay.output()

    completed = subprocess.run(command('python scripts/report.py', demo), cwd=REPO_ROOT,
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads((demo / 'report' / 'summary.json').read_text())
    assert set(table('| key |')) <= set(summary)

    (snippet,) = re.findall(r'```python\n(.*?)```', SECTION, flags=re.DOTALL)
    completed = subprocess.run([sys.executable, '-c', snippet.replace('runs/demo', str(demo))],
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.splitlines()[-1] == 'odom'
    assert '/odom [nav_msgs/msg/Odometry] 100 messages' in completed.stdout


@pytest.mark.unit
def test_the_example_images_exist():
    images = re.findall(r'\]\((docs/images/[\w.]+\.png)\)', SECTION)
    assert len(images) == 5
    for image in images:
        assert (REPO_ROOT / image).stat().st_size > 10_000
