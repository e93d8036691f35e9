"""README.md, "Control (wmr_control)": its commands run and its numbers are what the code gives."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

from wmr_control.gains import THESIS_REACH_TIMES, THESIS_TARGETS
from wmr_control.laws import LAW_NAMES

README = (REPO_ROOT / 'README.md').read_text()
SECTION = README[README.index('## Control (wmr_control)'):]
SECTION = SECTION[:SECTION.index('\n## ', 1)]


def _blocks(language: str) -> list[str]:
    return re.findall(rf'```{language}\n(.*?)```', SECTION, flags=re.S)


@pytest.mark.slow
def test_python_example_prints_what_the_readme_says() -> None:
    (code,) = _blocks('python')
    result = subprocess.run([sys.executable, '-c', code], cwd=REPO_ROOT, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    expected = re.search(r'prints `([^`]*)` and `([^`]*)`', SECTION).groups()
    assert result.stdout.splitlines() == list(expected)


@pytest.mark.graph
def test_controller_command_starts_the_node_with_that_law(graph, ros_probe) -> None:
    command = next(line for block in _blocks('bash') for line in block.splitlines()
                   if 'lib/wmr_control/controller' in line)
    process = graph.start_command(shlex.split(command), label='readme-controller',
                                  cwd=REPO_ROOT)
    ros_probe.wait_for_nodes(['controller'], timeout=120.0)
    ros_probe.wait_for(lambda: 'controller ready: law f5mpid' in process.output(), 120.0,
                       'the controller started by the README command')
    assert process.alive()


@pytest.mark.slow
def test_reproduction_command_and_table_match_the_code(tmp_path) -> None:
    command = next(line for block in _blocks('bash') for line in block.splitlines()
                   if 'reproduce_thesis.py controllers' in line)
    arguments = shlex.split(command)
    assert arguments[:2] == ['python', 'scripts/reproduce_thesis.py']
    arguments = [sys.executable, str(REPO_ROOT / arguments[1]), *arguments[2:]]
    result = subprocess.run(arguments, cwd=tmp_path, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    runs = json.loads((tmp_path / 'controller_runs.json').read_text())['runs']
    assert len(list((tmp_path / 'controller_plots').glob('*.png'))) == 15

    table = {cells[0]: cells[1:] for cells in (
        [cell.strip() for cell in line.strip('|').split('|')]
        for line in SECTION.splitlines() if line.startswith('| '))
        if cells[0] in LAW_NAMES or cells[0] == 'lower bound'}
    assert list(table)[:-1] == list(LAW_NAMES)
    for law in LAW_NAMES:
        for k, target in enumerate(THESIS_TARGETS):
            wmr, thesis, ratio = table[law][3 * k:3 * k + 3]
            run = next(r for r in runs if r['law'] == law and tuple(r['target']) == target.goal)
            assert float(wmr) == pytest.approx(run['reach_time'], abs=0.006), (law, target.name)
            assert float(ratio) == pytest.approx(
                run['reach_time'] / run['reach_time_lower_bound'], abs=0.006)
            assert float(thesis) == THESIS_REACH_TIMES[law][k]
    bounds = table['lower bound'][0::3]
    for k, target in enumerate(THESIS_TARGETS):
        run = next(r for r in runs if tuple(r['target']) == target.goal)
        assert float(bounds[k]) == pytest.approx(run['reach_time_lower_bound'], abs=0.006)
