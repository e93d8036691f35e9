"""Node parameters as data: one spec per parameter, one table per node (no rclpy here).

A :class:`ParameterSpec` holds everything about one parameter that a node, a script or the
docs need: name, type (that of its default), unit, description, an inclusive range or a list
of choices, read-only. A :class:`ParameterTable` is the ordered set of one node's specs plus an
optional check of the values as a whole (e.g. "clock_period must be a multiple of
physics_step"). The node declares from its table (``wmr_common.ros_parameters``), the mission
runner checks its arguments against the same ranges before starting anything, and
:func:`markdown_table` writes the README and architecture tables from them
(``scripts/parameter_tables.py``), so the bounds live in one place.

This is the shape of diff_drive_controller's generated parameter library
(``diff_drive_controller_parameter.yaml``: type, default, description, validation per
parameter), in plain Python.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    'KINDS',
    'ParameterSpec',
    'ParameterTable',
    'format_number',
    'frame_id_error',
    'markdown_table',
]

# Parameter kinds, named after the rcl_interfaces ParameterType they declare as.
KINDS = ('bool', 'integer', 'double', 'string', 'string_array')
_KIND_TEXT = {'bool': 'a bool', 'integer': 'an integer', 'double': 'a double',
              'string': 'a string', 'string_array': 'a list of strings'}


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, tuple) and all(isinstance(item, str) for item in value):
        return 'string_array'
    raise TypeError(f'no parameter kind for a default of type {type(value).__name__}: {value!r}')


def format_number(value: float) -> str:
    """A bound or default as people write it: 10, 0.001, 1e-9, 1e6, 2147483647, .inf (YAML)."""
    if isinstance(value, bool):
        return str(value).lower()
    if not isinstance(value, float):
        return str(value)
    if math.isinf(value):
        return '.inf' if value > 0 else '-.inf'
    if value != 0.0 and not 1e-3 <= abs(value) < 1e6:
        mantissa, exponent = f'{value:.12e}'.split('e')
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    if value.is_integer():
        return str(int(value))
    return f'{value:.12g}'


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: everything needed to declare it, check a value and document it.

    ``default`` gives the type (``kind``); an empty tuple is an unset string array. ``low`` and
    ``high`` are inclusive unless ``open_low``/``open_high``; every double has a range (so that
    rclpy rejects NaN). ``choices`` restricts a string. ``read_only`` parameters can only be
    set at start-up (``-p`` or ``--params-file``).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    open_low: bool = False
    open_high: bool = False
    kind: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'kind', _kind_of(self.default))
        if (self.low is None) != (self.high is None):
            raise ValueError(f'{self.name}: give both low and high, or neither')
        if self.low is not None:
            if self.kind not in ('integer', 'double'):
                raise ValueError(f'{self.name}: only numbers have a range')
            if not self.low <= self.high:
                raise ValueError(f'{self.name}: low {self.low} is above high {self.high}')
        if self.kind == 'double' and self.low is None:
            raise ValueError(f'{self.name}: a double parameter needs a range')
        if self.choices and self.kind != 'string':
            raise ValueError(f'{self.name}: only strings have choices')
        reason = self.check(self.default)
        if reason is not None:
            raise ValueError(f'{self.name}: the default is invalid: {reason}')

    @property
    def unset(self) -> bool:
        """An empty string array is declared by type only (rclpy cannot type an empty list)."""
        return self.kind == 'string_array' and not self.default

    def check(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable (one sentence naming the parameter), or None.

        Types are exact, as rclpy's (an integer is not a double). Bounds are exact: rclpy's
        own descriptor check lets doubles within a relative 1e-6 beyond a bound through
        (``Node.PARAM_REL_TOL``); this does not.
        """
        if self.kind == 'string_array' and isinstance(value, list):
            value = tuple(value)
        if value is None and self.unset:
            return None
        try:
            kind = _kind_of(value)
        except TypeError:
            kind = type(value).__name__
        if kind != self.kind:
            return f'{self.name} must be {_KIND_TEXT[self.kind]}, got {value!r}'
        if self.choices and value not in self.choices:
            return f"{self.name} {value!r} is not one of: {', '.join(self.choices)}"
        if self.low is not None:
            below = value <= self.low if self.open_low else value < self.low
            above = value >= self.high if self.open_high else value > self.high
            if math.isnan(value) or below or above:
                return f'{self.name} must be in {self.range_text()}{self._unit()}, got {value!r}'
        return None

    def range_text(self) -> str:
        """The range as an interval: [0.001, 3600], (0, 1), or '' without one."""
        if self.low is None:
            return ''
        return (('(' if self.open_low else '[') + format_number(self.low) + ', '
                + format_number(self.high) + (')' if self.open_high else ']'))

    def _unit(self) -> str:
        return f' {self.unit}' if self.unit else ''

    def default_text(self) -> str:
        """The default as the docs show it: 0.5, 2.0, 100, true, `f3mpi`, `""`, empty.

        A double always shows as one (2.0, not 2): ``-p name:=2`` would be an integer, which a
        double parameter refuses.
        """
        if self.kind == 'string':
            return f'`{self.default}`' if self.default else '`""`'
        if self.kind == 'string_array':
            return ', '.join(f'`{item}`' for item in self.default) or 'empty'
        text = format_number(self.default)
        if self.kind == 'double' and text.lstrip('-').isdigit():
            text += '.0'
        return text

    def allowed_text(self) -> str:
        """The range or the choices, for a docs table."""
        if self.choices:
            return ', '.join(self.choices)
        return self.range_text()


@dataclass(frozen=True)
class ParameterTable:
    """The parameters of one node: specs in declaration order, and a check of the whole set.

    ``validate(values)`` receives a value for every spec and raises ValueError with the reason
    when the combination is invalid (each value alone has been checked against its spec).
    """

    node: str
    specs: tuple[ParameterSpec, ...]
    validate: Callable[[Mapping[str, Any]], None] | None = None

    def __post_init__(self) -> None:
        names = [spec.name for spec in self.specs]
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise ValueError(f'{self.node}: parameters declared twice: {duplicates}')

    def __iter__(self) -> Iterator[ParameterSpec]:
        return iter(self.specs)

    def __contains__(self, name: object) -> bool:
        return any(spec.name == name for spec in self.specs)

    def __getitem__(self, name: str) -> ParameterSpec:
        for spec in self.specs:
            if spec.name == name:
                return spec
        raise KeyError(f'{self.node} has no parameter {name!r}')

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in self.specs)

    def defaults(self) -> dict[str, Any]:
        return {spec.name: spec.default for spec in self.specs}

    def check(self, values: Mapping[str, Any], changed: Iterable[str] | None = None
              ) -> str | None:
        """Why this complete set of values is not acceptable, or None.

        Only the names in ``changed`` (default: all) are checked one by one; then the whole
        set, with its ``validate``.
        """
        for name in self.names if changed is None else changed:
            if name in self:
                reason = self[name].check(values[name])
                if reason is not None:
                    return reason
        if self.validate is not None:
            try:
                self.validate(values)
            except ValueError as error:
                return str(error)
        return None

    def check_changes(self, current: Mapping[str, Any], changes: Mapping[str, Any]
                      ) -> str | None:
        """Why ``changes`` (name -> value) may not be applied to ``current``, or None."""
        merged = {**current, **{name: value for name, value in changes.items() if name in self}}
        return self.check(merged, [name for name in changes if name in self])


# --- documentation --------------------------------------------------------------------------

COLUMNS = {
    'parameter': lambda spec, nodes: f'`{spec.name}`',
    'node': lambda spec, nodes: ', '.join(nodes),
    'type': lambda spec, nodes: spec.kind,
    'default': lambda spec, nodes: spec.default_text(),
    'unit': lambda spec, nodes: spec.unit or '—',
    'range': lambda spec, nodes: spec.allowed_text(),
    'read-only': lambda spec, nodes: 'yes' if spec.read_only else '',
    'meaning': lambda spec, nodes: spec.description,
}


def frame_id_error(name: str, value: str) -> str | None:
    """Why parameter ``name`` = ``value`` is not a tf frame id (None if it is one): a letter or
    _, then letters, digits, _ or / (``r1/base_link`` for a namespaced robot)."""
    if re.fullmatch(r'[A-Za-z_][\w/]*', value):
        return None
    return (f'{name} must be a frame id (a letter or _, then letters, digits, _ or /), got '
            f'{value!r}')


def markdown_table(tables: Iterable[ParameterTable],
                   columns: Iterable[str] = ('parameter', 'type', 'default', 'unit', 'range',
                                             'read-only', 'meaning')) -> str:
    """The parameters of ``tables`` as one Markdown table, one row per parameter name.

    A name declared by several nodes with the same spec is one row whose ``node`` column names
    them all (in the order the tables are given); with different specs, one row per node.
    """
    columns = tuple(columns)
    unknown = [column for column in columns if column not in COLUMNS]
    if unknown:
        raise ValueError(f'unknown columns {unknown}; known: {list(COLUMNS)}')
    rows: list[tuple[ParameterSpec, list[str]]] = []
    for table in tables:
        for spec in table:
            same = next((row for row in rows if row[0] == spec), None)
            if same is not None:
                same[1].append(table.node)
            else:
                rows.append((spec, [table.node]))
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + ' --- |' * len(columns)]
    for spec, nodes in rows:
        cells = [COLUMNS[column](spec, nodes).replace('|', '\\|') for column in columns]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'
