"""MCAP schemas for ROS 2 message types, built from the installed interface files.

rosbag2 (Jazzy) stores one schema per message type, named ``pkg/msg/Type`` with encoding
``ros2msg``. Its text is the type's ``.msg`` file followed by the ``.msg`` file of every type it
depends on (recursively, each once), each dependency after a two-line delimiter: a line of exactly
80 ``=`` and a line ``MSG: pkg/msg/Type`` (the format in rosbag2's
``docs/message_definition_encoding.md``). Dependencies are visited depth first, in sorted order of
their names, as rosbag2's local message definition source does.

The ``.msg`` files and the RIHS01 type hashes (``<Type>.json``, key ``type_hashes``) are read from
``share/<pkg>/msg/`` of the package's ament prefix, so the venv's ROS 2 interfaces and the
workspace's ``wmr_msgs`` are found the same way. No rclpy is imported.
"""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

from .errors import UnknownTypeError

__all__ = [
    'SCHEMA_ENCODING',
    'DEFINITION_DELIMITER',
    'PRIMITIVE_TYPES',
    'normalize_type_name',
    'split_type_name',
    'field_dependencies',
    'message_definition',
    'message_definition_text',
    'type_hash',
]

SCHEMA_ENCODING = 'ros2msg'
DEFINITION_DELIMITER = '=' * 80

# Field types of the .msg language that are not messages (rosbag2's list plus wstring).
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

_TYPE_NAME = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$')
_FIELD_TYPE = re.compile(r'^([A-Za-z0-9_/]+)(?:<=\d+)?(?:\[[^\]]*\])?$')


def split_type_name(type_name: str) -> tuple[str, str]:
    """``'nav_msgs/msg/Odometry'`` or ``'nav_msgs/Odometry'`` -> ``('nav_msgs', 'Odometry')``.

    Raises:
        UnknownTypeError: the name is not of the form pkg/msg/Type or pkg/Type.
    """
    match = _TYPE_NAME.match(type_name.strip()) if isinstance(type_name, str) else None
    if match is None:
        raise UnknownTypeError(
            f"'{type_name}' is not a ROS 2 message type name (expected pkg/msg/Type)")
    return match.group(1), match.group(2)


def normalize_type_name(type_name: str) -> str:
    """The canonical ``pkg/msg/Type`` spelling of a message type name."""
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'


def _share_directory(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError as error:
        raise UnknownTypeError(
            f"package '{package}' is not in the ament index; source install/setup.bash "
            'so its interfaces can be found') from error


@cache
def _msg_file_text(type_name: str) -> str:
    package, name = split_type_name(type_name)
    path = _share_directory(package) / 'msg' / f'{name}.msg'
    try:
        return path.read_text(encoding='utf-8')
    except FileNotFoundError as error:
        raise UnknownTypeError(f"no definition for '{type_name}': {path} does not exist") from error


def field_dependencies(text: str, package: str) -> list[str]:
    """Message types used by the fields of a .msg text, as ``pkg/Type``, sorted, each once.

    A type without a package is in ``package`` (the .msg language's rule); primitive types and
    constants' types are not dependencies.
    """
    dependencies: set[str] = set()
    for line in text.splitlines():
        code = line.split('#', 1)[0].strip()
        if not code:
            continue
        match = _FIELD_TYPE.match(code.split()[0])
        if match is None:
            continue
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        if '/' not in field_type:
            field_type = f'{package}/{field_type}'
        dep_package, dep_name = split_type_name(field_type)
        dependencies.add(f'{dep_package}/{dep_name}')
    return sorted(dependencies)


@cache
def message_definition_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name``: its .msg text and every dependency.

    Raises:
        UnknownTypeError: the type or one of its dependencies has no installed .msg file.
    """
    root = normalize_type_name(type_name)
    seen: set[str] = set()

    def append_recursive(name: str, depth: int) -> str:
        if depth <= 0:
            raise UnknownTypeError(f"definition of '{root}' nests deeper than 50 levels")
        text = _msg_file_text(name)
        package, _ = split_type_name(name)
        for dependency in field_dependencies(text, package):
            canonical = normalize_type_name(dependency)
            if canonical in seen:
                continue
            seen.add(canonical)
            text += f'\n{DEFINITION_DELIMITER}\nMSG: {canonical}\n'
            text += append_recursive(canonical, depth - 1)
        return text

    return append_recursive(root, 50)


def message_definition(type_name: str) -> tuple[str, str, bytes]:
    """``(schema name, schema encoding, schema data)`` of the MCAP schema for ``type_name``."""
    return normalize_type_name(type_name), SCHEMA_ENCODING, \
        message_definition_text(type_name).encode('utf-8')


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``type_name`` from its installed ``<Type>.json``.

    Returns ``''`` (rosbag2's value for "unknown") when the package installs no hash file.
    """
    canonical = normalize_type_name(type_name)
    package, name = split_type_name(canonical)
    path = _share_directory(package) / 'msg' / f'{name}.json'
    try:
        document = json.loads(path.read_text(encoding='utf-8'))
    except FileNotFoundError:
        return ''
    except (OSError, ValueError) as error:
        raise UnknownTypeError(f'{path}: not a type description file ({error})') from error
    for entry in document.get('type_hashes', []):
        if entry.get('type_name') == canonical:
            return str(entry.get('hash_string', ''))
    return ''
