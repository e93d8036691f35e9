"""Checks of a Foxglove layout file (docs/foxglove-layout.json) against message types and bags.

A layout names panels (``configById``) and arranges them (``layout``, a tree of splits whose
leaves are panel ids); its 3D panel names topics and frames, its plots message paths
(``/topic.field.field``) and its raw-message panel a topic. A layout that names a topic the bag
lacks, or a field its type lacks, opens in Foxglove with empty panels: these functions find
that.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ['layout_frames', 'layout_paths', 'layout_problems', 'load_layout', 'path_problem']


def load_layout(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())


def _leaves(node: Any) -> Iterator[str]:
    if isinstance(node, str):
        yield node
        return
    for side in ('first', 'second'):
        yield from _leaves(node[side])


def layout_problems(layout: Mapping[str, Any]) -> list[str]:
    """What makes the layout itself malformed (panels arranged but not configured, ...)."""
    problems = [f'missing key {key!r}' for key in ('configById', 'layout', 'globalVariables',
                                                   'userNodes', 'playbackConfig')
                if key not in layout]
    if problems:
        return problems
    arranged = list(_leaves(layout['layout']))
    configured = set(layout['configById'])
    problems += [f'panel {p!r} is arranged but not configured' for p in arranged
                 if p not in configured]
    problems += [f'panel {p!r} is configured but not arranged' for p in configured
                 if p not in arranged]
    problems += [f'panel {p!r} is arranged twice' for p in set(arranged)
                 if arranged.count(p) > 1]
    problems += [f'panel id {p!r} is not "Kind!id"' for p in configured if '!' not in p]
    return problems


def layout_paths(layout: Mapping[str, Any]) -> dict[str, set[str]]:
    """topic -> the field paths the layout reads of it ('' for the whole message)."""
    paths: dict[str, set[str]] = {}
    for panel, config in layout['configById'].items():
        kind = panel.split('!')[0]
        if kind == '3D':
            for topic in config.get('topics', {}):
                paths.setdefault(topic, set()).add('')
        elif kind == 'Plot':
            for entry in config['paths']:
                topic, _dot, field = entry['value'].partition('.')
                paths.setdefault(topic, set()).add(field)
        elif kind == 'RawMessages':
            topic, _dot, field = config['topicPath'].partition('.')
            paths.setdefault(topic, set()).add(field)
    return paths


def layout_frames(layout: Mapping[str, Any]) -> set[str]:
    """The tf frames the 3D panels follow or show."""
    frames = set()
    for panel, config in layout['configById'].items():
        if panel.startswith('3D!'):
            frames.add(config['followTf'])
            frames |= {key.split(':', 1)[1] for key in config.get('transforms', {})
                       if key.startswith('frame:')}
    return frames


def _message_class(type_name: str):
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def path_problem(type_name: str, field_path: str) -> str | None:
    """Why ``field_path`` (a.b.c) is not a path of numbers or messages in ``type_name``."""
    current = _message_class(type_name)
    for field in [part for part in field_path.split('.') if part]:
        fields = current.get_fields_and_field_types()
        if field not in fields:
            return f'{type_name} has no field {field_path!r} ({field!r} not in {sorted(fields)})'
        kind = fields[field]
        if '/' in kind:  # a nested message: pkg/Type
            package, name = kind.split('/')
            current = _message_class(f'{package}/msg/{name}')
        else:
            current = None
    return None
