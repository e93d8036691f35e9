"""rosdep keys: every key a package.xml declares was verified against ros/rosdistro.

docs/rosdep-keys.json is the record scripts/check_rosdep_keys.py wrote from a rosdistro
checkout (its commit is in the record); the rosdistro files are not in this repository. A new
key in a package.xml fails here until the script has been run again against rosdistro. The
script itself is tested on small rosdistro-shaped directories written by the tests, and on a
real checkout when ROSDISTRO_DIR names one.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import REPO_ROOT

RECORD = REPO_ROOT / 'docs' / 'rosdep-keys.json'
SCRIPT = REPO_ROOT / 'scripts' / 'check_rosdep_keys.py'
TAGS = r'(?:build_|build_export_|buildtool_|buildtool_export_|exec_|test_|doc_)?depend'


def package_xml_keys(src: Path = REPO_ROOT / 'src') -> dict[str, set[str]]:
    """{key: packages declaring it}, the workspace's own packages left out."""
    xmls = {path.parent.name: path.read_text() for path in src.glob('*/package.xml')}
    names = {re.search(r'<name>([^<]+)</name>', xml).group(1).strip() for xml in xmls.values()}
    keys: dict[str, set[str]] = {}
    for package, xml in xmls.items():
        for key in re.findall(rf'<{TAGS}>([^<]+)</{TAGS}>', xml):
            if key.strip() not in names:
                keys.setdefault(key.strip(), set()).add(package)
    return keys


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.unit
def test_every_declared_key_is_in_the_verified_record():
    record = json.loads(RECORD.read_text())
    unverified = {key: sorted(users) for key, users in package_xml_keys().items()
                  if key not in record['keys']}
    assert not unverified, (
        f'keys not verified against rosdistro: {unverified}; run '
        'scripts/check_rosdep_keys.py ROSDISTRO_DIR --write-record docs/rosdep-keys.json')


@pytest.mark.unit
def test_the_record_lists_only_keys_in_use_and_where_each_was_found():
    record = json.loads(RECORD.read_text())
    assert re.fullmatch(r'[0-9a-f]{40}', record['commit'])
    assert (record['distro'], record['platform']) == ('jazzy', 'ubuntu:noble')
    assert set(record['keys']) == set(package_xml_keys()), 'stale keys in the record'
    for key, entry in record['keys'].items():
        assert entry['source'] in ('rosdep/base.yaml', 'rosdep/python.yaml',
                                   'rosdep/ruby.yaml', 'jazzy/distribution.yaml'), key
        assert re.fullmatch(r'(apt|pip): \S.*', entry['installs']), key


@pytest.mark.unit
def test_keys_without_a_rosdep_definition_are_not_used():
    # found missing from rosdistro (issue 14): replaced by the pip keys that exist
    keys = package_xml_keys()
    assert 'python3-zstandard' not in keys and 'python3-control' not in keys
    assert {'mcap-ros2-support', 'python-control-pip'} <= set(keys)


def fake_rosdistro(root: Path, python_keys: str = '', released: str = 'rclpy') -> Path:
    """A directory shaped like a rosdistro checkout, with a few definitions."""
    (root / 'rosdep').mkdir(parents=True)
    (root / 'jazzy').mkdir()
    (root / 'rosdep' / 'base.yaml').write_text('cmake:\n  ubuntu: [cmake]\n')
    (root / 'rosdep' / 'ruby.yaml').write_text('{}\n')
    (root / 'rosdep' / 'python.yaml').write_text(textwrap.dedent(python_keys))
    packages = '\n'.join(f'      - {name}' for name in released.split())
    (root / 'jazzy' / 'distribution.yaml').write_text(
        'repositories:\n  ros2_core:\n    release:\n      packages:\n' + packages + '\n'
        '  std_msgs:\n    release: {version: 1.0.0-1}\n')
    return root


def fake_workspace(root: Path, dependencies: str) -> Path:
    package = root / 'src' / 'demo'
    package.mkdir(parents=True)
    (package / 'package.xml').write_text(
        f'<package format="3"><name>demo</name>{dependencies}</package>')
    other = root / 'src' / 'other'
    other.mkdir()
    (other / 'package.xml').write_text('<package format="3"><name>other</name></package>')
    return root / 'src'


PYTHON_KEYS = """\
    python3-numpy:
      ubuntu: [python3-numpy]
    python3-thing-pip:
      ubuntu:
        pip:
          packages: [thing]
    python3-versioned:
      ubuntu:
        focal: [python3-versioned]
        noble: null
    """


@pytest.mark.slow
def test_script_finds_apt_pip_and_ros_keys_and_skips_workspace_packages(tmp_path):
    rosdistro = fake_rosdistro(tmp_path / 'rosdistro', PYTHON_KEYS)
    src = fake_workspace(tmp_path / 'ws', '<exec_depend>python3-numpy</exec_depend>'
                         '<test_depend>python3-thing-pip</test_depend><depend>rclpy</depend>'
                         '<depend>std_msgs</depend><buildtool_depend>cmake</buildtool_depend>'
                         '<exec_depend>other</exec_depend>')
    record = tmp_path / 'record.json'
    completed = run(str(rosdistro), '--src', str(src), '--write-record', str(record))
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert re.search(r'python3-thing-pip +found in rosdep/python.yaml \(pip: thing\)',
                     completed.stdout)
    assert re.search(r'std_msgs +found in jazzy/distribution.yaml \(apt: ros-jazzy-std-msgs\)',
                     completed.stdout)
    assert '5 keys found, 0 missing' in completed.stdout
    written = json.loads(record.read_text())
    assert set(written['keys']) == {'python3-numpy', 'python3-thing-pip', 'rclpy', 'std_msgs',
                                    'cmake'}
    assert written['keys']['cmake'] == {'source': 'rosdep/base.yaml', 'installs': 'apt: cmake'}
    assert written['commit'] == 'unknown'  # not a git checkout


@pytest.mark.slow
def test_script_reports_missing_keys_and_keys_null_on_the_platform(tmp_path):
    rosdistro = fake_rosdistro(tmp_path / 'rosdistro', PYTHON_KEYS)
    src = fake_workspace(tmp_path / 'ws', '<exec_depend>python3-zstandard</exec_depend>'
                         '<exec_depend>python3-versioned</exec_depend>'
                         '<exec_depend>python3-numpy</exec_depend>')
    record = tmp_path / 'record.json'
    completed = run(str(rosdistro), '--src', str(src), '--write-record', str(record))
    assert completed.returncode == 1
    assert re.search(r'python3-zstandard +MISSING', completed.stdout)
    assert re.search(r'python3-versioned +MISSING', completed.stdout)  # null on noble
    assert '1 keys found, 2 missing' in completed.stdout
    assert not record.exists()
    focal = run(str(rosdistro), '--src', str(src), '--os', 'ubuntu:focal')
    assert re.search(r'python3-versioned +found in rosdep/python.yaml', focal.stdout)


@pytest.mark.parametrize('arguments, message', [
    (['{tmp}/nothing'], 'is not a directory'),
    (['{tmp}'], 'rosdep/base.yaml does not exist: not a rosdistro checkout'),
    (['{tmp}', '--os', 'ubuntu'], '--os must be OS:VERSION'),
])
@pytest.mark.slow
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, arguments, message):
    completed = run(*(a.format(tmp=tmp_path) for a in arguments))
    assert completed.returncode == 2
    assert completed.stderr.count('\n') == 1 and message in completed.stderr
    assert 'Traceback' not in completed.stderr


@pytest.mark.slow
def test_readme_check_command_as_written(tmp_path):
    """The README's command, on a rosdistro-shaped directory holding exactly the recorded keys."""
    readme = (REPO_ROOT / 'README.md').read_text()
    (command,) = re.findall(r'^python scripts/check_rosdep_keys\.py .*$', readme, flags=re.M)
    record = json.loads(RECORD.read_text())
    python_keys = ''.join(
        f'{key}:\n  ubuntu: [{key}]\n' for key, entry in record['keys'].items()
        if entry['source'] != 'jazzy/distribution.yaml')
    released = ' '.join(key for key, entry in record['keys'].items()
                        if entry['source'] == 'jazzy/distribution.yaml')
    rosdistro = fake_rosdistro(tmp_path / 'rosdistro', python_keys, released)
    arguments = command.split()
    assert arguments[2] == 'rosdistro'  # the checkout's directory, replaced by the fake one
    completed = subprocess.run([sys.executable, arguments[1], str(rosdistro), *arguments[3:]],
                               cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert f"{len(record['keys'])} keys found, 0 missing" in completed.stdout


@pytest.mark.skipif(not os.environ.get('ROSDISTRO_DIR'),
                    reason='set ROSDISTRO_DIR to a ros/rosdistro checkout to check it live')
@pytest.mark.unit
def test_every_key_resolves_in_a_real_rosdistro_checkout():
    completed = run(os.environ['ROSDISTRO_DIR'])
    assert completed.returncode == 0, completed.stdout + completed.stderr
