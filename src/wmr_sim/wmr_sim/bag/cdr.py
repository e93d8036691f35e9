"""Decode CDR-serialized ROS 2 messages from the ``ros2msg`` schema stored in the bag.

A bag is self-describing: every MCAP schema holds the complete ``.msg`` text of its type. This
module parses that text and decodes payloads with it, so bags can be read (the report, tools)
without rclpy and without the types being installed.

Serialization (OMG CDR as rmw_fastrtps writes it, "XCDR1"): a 4-byte encapsulation header
(``00 01`` little endian, ``00 00`` big endian, two option bytes), then the fields in order, each
primitive aligned to its size (at most 8) relative to the end of the header; a string is a uint32
length counting the terminating NUL, then the bytes; a sequence (``T[]``, ``T[<=N]``) a uint32
count then the elements; a fixed array (``T[N]``) just the elements; a message with no fields
carries one uint8 (rosidl's ``structure_needs_at_least_one_member``).

Decoded messages are :class:`DecodedMessage` objects with one attribute per field; arrays of
numbers are numpy arrays, other arrays lists.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from .errors import BagFormatError, UnknownTypeError
from .schemas import DEFINITION_DELIMITER, normalize_type_name, split_type_name

__all__ = ['DecodedMessage', 'Field', 'parse_definitions', 'MessageDecoder']

# primitive -> (struct format, size [bytes]); numpy dtype char for arrays
_PRIMITIVES: dict[str, tuple[str, int]] = {
    'bool': ('?', 1), 'byte': ('B', 1), 'char': ('B', 1), 'int8': ('b', 1), 'uint8': ('B', 1),
    'int16': ('h', 2), 'uint16': ('H', 2), 'int32': ('i', 4), 'uint32': ('I', 4),
    'int64': ('q', 8), 'uint64': ('Q', 8), 'float32': ('f', 4), 'float64': ('d', 8),
}
_DTYPES = {'bool': '?', 'byte': 'u1', 'char': 'u1', 'int8': 'i1', 'uint8': 'u1', 'int16': 'i2',
           'uint16': 'u2', 'int32': 'i4', 'uint32': 'u4', 'int64': 'i8', 'uint64': 'u8',
           'float32': 'f4', 'float64': 'f8'}


_FIELD_NAME = re.compile(r'([A-Za-z][A-Za-z0-9_]*)\s*(=)?')


class DecodedMessage(SimpleNamespace):
    """A decoded message: one attribute per field; ``_type`` is ``pkg/msg/Type``."""


@dataclass(frozen=True)
class Field:
    """One field of a message definition.

    ``array`` is None for a single value, -1 for a sequence (``[]`` or ``[<=N]``), N for a
    fixed array ``[N]``.
    """

    name: str
    type: str  # a primitive name, 'string', 'wstring' or a canonical 'pkg/msg/Type'
    array: int | None = None


def _parse_field_type(token: str, package: str) -> tuple[str, int | None]:
    array: int | None = None
    if token.endswith(']'):
        start = token.index('[')
        inside = token[start + 1:-1]
        token = token[:start]
        if inside == '' or inside.startswith('<='):
            array = -1
        else:
            array = int(inside)
    if token.startswith('string<=') or token.startswith('wstring<='):
        token = token.split('<=', 1)[0]
    if token in _PRIMITIVES or token in ('string', 'wstring'):
        return token, array
    if '/' not in token:
        token = 'std_msgs/Header' if token == 'Header' and package != 'std_msgs' else \
            f'{package}/{token}'
    return normalize_type_name(token), array


def _parse_message(text: str, type_name: str) -> list[Field]:
    package, _ = split_type_name(type_name)
    fields: list[Field] = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith('#'):
            continue
        parts = stripped.split(None, 1)
        if len(parts) < 2:
            raise BagFormatError(f"definition of {type_name}: cannot parse line '{line}'")
        field_type, rest = parts
        match = _FIELD_NAME.match(rest)
        if match is None:
            raise BagFormatError(f"definition of {type_name}: cannot parse line '{line}'")
        if match.group(2):
            continue  # a constant, NAME=VALUE: not serialized
        name = match.group(1)
        try:
            base, array = _parse_field_type(field_type, package)
        except (ValueError, UnknownTypeError) as error:
            raise BagFormatError(f"definition of {type_name}: bad field type '{field_type}' "
                                 f'({error})') from error
        fields.append(Field(name, base, array))
    return fields


def parse_definitions(schema_name: str, schema_text: str) -> dict[str, list[Field]]:
    """Parse a complete ``ros2msg`` definition into ``{pkg/msg/Type: fields}``.

    Raises:
        BagFormatError: the text is not a ros2msg definition.
    """
    root = normalize_type_name(schema_name)
    definitions: dict[str, list[Field]] = {}
    name, lines = root, []
    for line in schema_text.splitlines() + [DEFINITION_DELIMITER]:
        if line.strip() == DEFINITION_DELIMITER:
            if name is not None:
                definitions[name] = _parse_message('\n'.join(lines), name)
            name, lines = None, []
            continue
        if name is None:
            header = line.strip()
            if header.startswith('IDL:'):
                raise BagFormatError(f'schema {schema_name}: ros2idl definitions are not '
                                     'supported, only ros2msg')
            if not header.startswith('MSG:'):
                raise BagFormatError(f"schema {schema_name}: expected 'MSG: pkg/msg/Type' "
                                     f"after a delimiter, got '{header}'")
            try:
                name = normalize_type_name(header[4:].strip())
            except UnknownTypeError as error:
                raise BagFormatError(f'schema {schema_name}: {error}') from error
            continue
        lines.append(line)
    return definitions


class _Cursor:
    __slots__ = ('data', 'offset', 'little')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4:
            raise BagFormatError(f'CDR payload of {len(data)} bytes is shorter than its header')
        kind = data[1]
        if data[0] != 0 or kind not in (0, 1):
            raise BagFormatError(f'unsupported CDR encapsulation {data[:2].hex()} '
                                 '(expected 0001 little or 0000 big endian)')
        self.data = memoryview(data)[4:]
        self.offset = 0
        self.little = kind == 1

    def align(self, size: int) -> None:
        self.offset += (-self.offset) % size

    def take(self, size: int) -> memoryview:
        end = self.offset + size
        if end > len(self.data):
            raise BagFormatError(f'CDR payload truncated: needs {end} bytes, has '
                                 f'{len(self.data)}')
        chunk = self.data[self.offset:end]
        self.offset = end
        return chunk

    def primitive(self, name: str) -> Any:
        fmt, size = _PRIMITIVES[name]
        self.align(size)
        return struct.unpack(('<' if self.little else '>') + fmt, self.take(size))[0]

    def string(self) -> str:
        length = self.primitive('uint32')
        if length == 0:
            return ''
        raw = bytes(self.take(length))
        return raw[:-1].decode('utf-8', errors='replace') if raw.endswith(b'\0') else \
            raw.decode('utf-8', errors='replace')

    def primitive_array(self, name: str, count: int) -> np.ndarray:
        size = _PRIMITIVES[name][1]
        if count:
            self.align(size)
        dtype = np.dtype(_DTYPES[name]).newbyteorder('<' if self.little else '>')
        return np.frombuffer(self.take(size * count), dtype=dtype).copy()


class MessageDecoder:
    """Decodes payloads of one schema (type ``schema_name``, its complete ros2msg text)."""

    def __init__(self, schema_name: str, schema_text: str) -> None:
        self.type_name = normalize_type_name(schema_name)
        self.definitions = parse_definitions(schema_name, schema_text)
        missing = {f.type for fields in self.definitions.values() for f in fields
                   if '/' in f.type and f.type not in self.definitions}
        if missing:
            raise BagFormatError(f'schema {schema_name} lacks the definitions of '
                                 f'{sorted(missing)}')

    def decode(self, data: bytes) -> DecodedMessage:
        """Decode one CDR payload.

        Raises:
            BagFormatError: the payload does not match the schema (truncated, bad header).
        """
        return self._read_message(_Cursor(data), self.type_name)

    __call__ = decode

    def _read_message(self, cursor: _Cursor, type_name: str) -> DecodedMessage:
        fields = self.definitions[type_name]
        message = DecodedMessage(_type=type_name)
        if not fields:
            cursor.primitive('uint8')  # structure_needs_at_least_one_member
            return message
        for item in fields:
            setattr(message, item.name, self._read_field(cursor, item))
        return message

    def _read_value(self, cursor: _Cursor, type_name: str) -> Any:
        if type_name in _PRIMITIVES:
            return cursor.primitive(type_name)
        if type_name == 'string':
            return cursor.string()
        if type_name == 'wstring':
            raise BagFormatError('wstring fields are not supported')
        return self._read_message(cursor, type_name)

    def _read_field(self, cursor: _Cursor, item: Field) -> Any:
        if item.array is None:
            return self._read_value(cursor, item.type)
        count = cursor.primitive('uint32') if item.array < 0 else item.array
        if count > len(cursor.data):
            raise BagFormatError(f'field {item.name}: sequence length {count} exceeds the '
                                 'payload')
        if item.type in _PRIMITIVES:
            return cursor.primitive_array(item.type, count)
        return [self._read_value(cursor, item.type) for _ in range(count)]
