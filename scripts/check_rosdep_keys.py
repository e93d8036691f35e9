#!/usr/bin/env python3
"""Check every dependency key of the workspace's package.xml files against a rosdistro checkout.

    python scripts/check_rosdep_keys.py ROSDISTRO_DIR [--write-record docs/rosdep-keys.json]

ROSDISTRO_DIR is a checkout of https://github.com/ros/rosdistro. A key is found when
``rosdep install`` could resolve it there: a system key in ``rosdep/base.yaml``,
``rosdep/python.yaml`` or ``rosdep/ruby.yaml`` (the default sources) with a definition for the
target platform (Jazzy's Ubuntu, noble, unless ``--os``), or a ROS package released in
``<distro>/distribution.yaml``. Keys naming a package of this workspace are not looked up
(rosdep resolves them from the workspace). It prints one line per key: where it was found and
what it installs, or MISSING.

``--write-record`` also writes the derived record the tests check package.xml against (the keys,
where each was found, and the rosdistro commit); the rosdistro files themselves are never copied.

Exit codes: 0 every key found; 1 some key missing (they are listed); 2 bad usage or
ROSDISTRO_DIR is not a rosdistro checkout (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
ROSDEP_FILES = ('rosdep/base.yaml', 'rosdep/python.yaml', 'rosdep/ruby.yaml')
# package.xml (format 3) tags whose content is a rosdep key
DEPENDENCY_TAGS = ('depend', 'build_depend', 'build_export_depend', 'buildtool_depend',
                   'buildtool_export_depend', 'exec_depend', 'test_depend', 'doc_depend')
# installer names a rosdep definition may use instead of a plain package list
INSTALLERS = frozenset({'apt', 'pip', 'source', 'dnf', 'yum', 'homebrew', 'pacman', 'emerge',
                        'portage', 'zypper', 'apk', 'pkg', 'nix', 'gem', 'npm', 'macports'})


class CheckError(Exception):
    """Bad input: the message is the one line printed."""


def workspace_packages(src: Path) -> dict[str, Path]:
    """``{package name: package.xml}`` of every package under ``src``."""
    packages = {}
    for path in sorted(src.glob('*/package.xml')):
        name = ElementTree.parse(path).getroot().findtext('name')
        if name:
            packages[name.strip()] = path
    return packages


def declared_keys(src: Path) -> dict[str, list[str]]:
    """``{key: ['<package>: <tag>', ...]}`` for every dependency key outside the workspace."""
    packages = workspace_packages(src)
    keys: dict[str, list[str]] = {}
    for package, path in packages.items():
        root = ElementTree.parse(path).getroot()
        for tag in DEPENDENCY_TAGS:
            for element in root.iter(tag):
                key = (element.text or '').strip()
                if key and key not in packages:
                    keys.setdefault(key, []).append(f'{package}: {tag}')
    return dict(sorted(keys.items()))


def _load_yaml(path: Path) -> dict:
    import yaml

    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except FileNotFoundError as error:
        raise CheckError(f'{path} does not exist: not a rosdistro checkout') from error
    except (OSError, yaml.YAMLError) as error:
        raise CheckError(f'{path} cannot be read as YAML ({error})') from error
    if not isinstance(document, dict):
        raise CheckError(f'{path} is not a rosdep/rosdistro YAML mapping')
    return document


def resolve(definition: object, os_name: str, os_version: str) -> str | None:
    """What a rosdep definition installs on one platform (e.g. ``apt: python3-numpy``).

    None when the key has no definition there (missing or null). Follows REP 111's shapes: a
    package list, ``{installer: {packages: [...]}}``, either keyed by OS version or ``'*'``.
    """
    if not isinstance(definition, dict):
        return None
    value = definition.get(os_name)
    if isinstance(value, dict) and not INSTALLERS & set(value):
        value = value.get(os_version, value.get('*'))
    if value is None:
        return None
    if isinstance(value, list):
        return 'apt: ' + (' '.join(map(str, value)) or '(nothing to install)')
    if isinstance(value, dict):
        installer = next(iter(value))
        packages = value[installer]
        if isinstance(packages, dict):
            packages = packages.get('packages', [])
        if packages is None:
            return None
        return f'{installer}: ' + ' '.join(map(str, packages))
    return None


def released_packages(distribution: dict) -> dict[str, str]:
    """``{ROS package: repository}`` of every package released in a distribution.yaml."""
    packages = {}
    for repository, entry in (distribution.get('repositories') or {}).items():
        release = (entry or {}).get('release')
        if not release:
            continue
        for name in release.get('packages') or [repository]:
            packages[name] = repository
    return packages


def rosdistro_commit(directory: Path) -> str:
    """The checked-out commit of ROSDISTRO_DIR, or 'unknown' if it is not a git checkout."""
    try:
        completed = subprocess.run(['git', '-C', str(directory), 'rev-parse', 'HEAD'],
                                   capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    commit = completed.stdout.strip()
    return commit if completed.returncode == 0 and re.fullmatch(r'[0-9a-f]{40}', commit) \
        else 'unknown'


def check(rosdistro: Path, distro: str, os_name: str, os_version: str,
          src: Path) -> tuple[dict[str, dict], list[str]]:
    """(found keys with where and what they install, missing keys)."""
    if not rosdistro.is_dir():
        raise CheckError(f'{rosdistro} is not a directory')
    sources = {name: _load_yaml(rosdistro / name) for name in ROSDEP_FILES}
    distribution_file = f'{distro}/distribution.yaml'
    released = released_packages(_load_yaml(rosdistro / distribution_file))
    found: dict[str, dict] = {}
    missing: list[str] = []
    for key in declared_keys(src):
        entry = None
        if key in released:
            entry = {'source': distribution_file, 'repository': released[key],
                     'installs': f"apt: ros-{distro}-{key.replace('_', '-')}"}
        else:
            for name, document in sources.items():
                if key in document:
                    installs = resolve(document[key], os_name, os_version)
                    if installs is not None:
                        entry = {'source': name, 'installs': installs}
                    break
        if entry is None:
            missing.append(key)
        else:
            found[key] = entry
    return found, missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('rosdistro', type=Path, metavar='ROSDISTRO_DIR',
                        help='a checkout of github.com/ros/rosdistro')
    parser.add_argument('--distro', default='jazzy', help='ROS distribution (default: jazzy)')
    parser.add_argument('--os', default='ubuntu:noble', metavar='OS:VERSION',
                        help="platform rosdep keys must resolve on (default: 'ubuntu:noble')")
    parser.add_argument('--src', type=Path, default=REPO_ROOT / 'src',
                        help='the workspace source directory (default: this repository)')
    parser.add_argument('--write-record', type=Path, metavar='FILE',
                        help='also write the verified keys as JSON (docs/rosdep-keys.json)')
    args = parser.parse_args(argv)
    os_name, _, os_version = args.os.partition(':')
    try:
        if not os_version:
            raise CheckError(f"--os must be OS:VERSION such as ubuntu:noble, got '{args.os}'")
        found, missing = check(args.rosdistro, args.distro, os_name, os_version, args.src)
    except CheckError as error:
        print(f'check_rosdep_keys: error: {error}', file=sys.stderr)
        return 2
    commit = rosdistro_commit(args.rosdistro)
    print(f'rosdistro {args.rosdistro} at commit {commit}; {args.distro} on '
          f'{os_name} {os_version}')
    for key, entry in found.items():
        print(f"  {key:28s} found in {entry['source']} ({entry['installs']})")
    for key in missing:
        print(f'  {key:28s} MISSING')
    print(f'{len(found)} keys found, {len(missing)} missing')
    if args.write_record is not None and not missing:
        record = {'rosdistro': 'https://github.com/ros/rosdistro', 'commit': commit,
                  'distro': args.distro, 'platform': f'{os_name}:{os_version}',
                  'checked_by': 'scripts/check_rosdep_keys.py', 'keys': found}
        args.write_record.write_text(json.dumps(record, indent=2) + '\n', encoding='utf-8')
        print(f'wrote {args.write_record}')
    elif args.write_record is not None:
        print(f'not writing {args.write_record}: some keys are missing', file=sys.stderr)
    return 1 if missing else 0


if __name__ == '__main__':
    sys.exit(main())
