"""YAML in yaml-cpp's block style, as rosbag2 writes it (shared by metadata and QoS texts).

Block style, key order kept, ``""`` for empty strings, ``~`` for empty maps, no trailing newline.
"""

from __future__ import annotations

import json
import re
from typing import Any

import yaml

__all__ = ['emit_yaml']

_PLAIN = re.compile(r'^[A-Za-z0-9_./][A-Za-z0-9_./+-]*$')


def _scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return str(value)
    text = str(value)
    if text and _PLAIN.match(text) and yaml.safe_load(text) == text:
        return text
    return json.dumps(text, ensure_ascii=False)  # a JSON string is a YAML double-quoted scalar


def _emit(value: Any, indent: int, lines: list[str], prefix: str) -> None:
    """Append ``value`` (a mapping or sequence) at ``indent``; ``prefix`` starts its first line."""
    pad = ' ' * indent
    if isinstance(value, dict):
        first = True
        for key, item in value.items():
            head = (prefix if first else pad) + f'{_scalar(key)}:'
            first = False
            if isinstance(item, dict) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            elif isinstance(item, list) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            elif isinstance(item, dict):
                lines.append(f'{head} ~')
            elif isinstance(item, list):
                lines.append(f'{head} []')
            else:
                lines.append(f'{head} {_scalar(item)}')
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                _emit(item, indent + 2, lines, pad + '- ')
            else:
                lines.append(pad + '- ' + ('~' if isinstance(item, dict) else
                                           '[]' if isinstance(item, list) else _scalar(item)))
    else:
        lines.append(prefix + _scalar(value))


def emit_yaml(node: Any) -> str:
    """``node`` as yaml-cpp's ``YAML::Dump`` writes it (block style, no trailing newline)."""
    lines: list[str] = []
    _emit(node, 0, lines, '')
    return '\n'.join(lines)
