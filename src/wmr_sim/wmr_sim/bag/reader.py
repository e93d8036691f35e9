"""Read rosbag2 MCAP bags: a bag directory or a single ``.mcap`` file, complete or truncated.

A complete file (footer and summary present) is read through its summary and chunk indexes
(the mcap library's seeking reader), chunk CRCs checked: a corrupt chunk in it is a
:class:`BagFormatError` naming the file. A file without a valid footer, e.g. left by a recorder
killed with SIGKILL, is read from the start with the mcap library's stream reader: every record
that is complete on disk is kept (schemas, channels and messages of every complete chunk, each
chunk's CRC checked), reading stops at the first incomplete or corrupt record, and
:class:`Recovery` says how much was recovered and why reading stopped.

Messages come out in log-time order (rosbag2's playback order) as :class:`BagMessage` with the
payload bytes exactly as recorded; :meth:`BagReader.decode` decodes one with the schema stored
in the bag through mcap-ros2-support's decoder factory, without rclpy.
"""

from __future__ import annotations

import heapq
import os
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from .errors import BagError, BagFormatError, BagNotFoundError
from .metadata import METADATA_FILENAME, BagMetadata, read_metadata_file
from .qos import QosProfile, parse_qos_profiles
from .schemas import normalize_type_name

__all__ = ['BagMessage', 'TopicSummary', 'Recovery', 'BagReader', 'open_bag']

MAGIC = bytes((137, 77, 67, 65, 80, 48, 13, 10))
_FOOTER_RECORD_SIZE = 1 + 8 + 20


@dataclass(frozen=True)
class BagMessage:
    """One recorded message; ``data`` is the CDR payload byte for byte, times in [ns]."""

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int


@dataclass(frozen=True)
class TopicSummary:
    """A topic of the bag: type, recorded publisher QoS, type hash, count and schema."""

    name: str
    type: str
    offered_qos_profiles: tuple[QosProfile, ...]
    type_description_hash: str
    message_count: int
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_text: str


@dataclass(frozen=True)
class Recovery:
    """What could be read from a storage file that was not closed (no valid footer/summary)."""

    file: str
    file_size: int  # [bytes]
    recovered_bytes: int  # [bytes] up to the end of the last complete record
    complete_chunks: int
    messages: int
    reason: str

    @property
    def lost_bytes(self) -> int:
        return self.file_size - self.recovered_bytes

    def describe(self) -> str:
        """One sentence for users, e.g. in logs and the report."""
        return (f'{self.file} was not closed cleanly: recovered {self.messages} messages from '
                f'{self.complete_chunks} complete chunks ({self.recovered_bytes} of '
                f'{self.file_size} bytes); {self.reason}')

    def to_dict(self) -> dict[str, object]:
        return {'file': self.file, 'file_size': self.file_size,
                'recovered_bytes': self.recovered_bytes, 'lost_bytes': self.lost_bytes,
                'complete_chunks': self.complete_chunks, 'messages': self.messages,
                'reason': self.reason, 'description': self.describe()}


@dataclass
class _StorageFile:
    """One .mcap file: its schemas, channels, counts, and how to iterate its messages."""

    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start_time: int | None = None  # [ns]
    end_time: int | None = None  # [ns]
    recovery: Recovery | None = None
    linear: bool = False  # messages were read by a linear scan (into recovered_messages)
    recovered_messages: list[Message] = field(default_factory=list)

    def messages(self, channel_ids: set[int] | None,
                 start_time: int | None) -> Iterator[tuple[Channel, Message]]:
        if self.linear:
            for message in self.recovered_messages:
                if channel_ids is not None and message.channel_id not in channel_ids:
                    continue
                if start_time is not None and message.log_time < start_time:
                    continue
                yield self.channels[message.channel_id], message
            return
        topics = None if channel_ids is None else \
            [self.channels[i].topic for i in channel_ids]
        if topics == []:
            return
        with open(self.path, 'rb') as stream:
            try:
                for _schema, channel, message in SeekingReader(
                        stream, validate_crcs=True).iter_messages(
                            topics=topics, starting_at=start_time, log_time_order=True):
                    yield channel, message
            except Exception as error:  # noqa: BLE001 - any decoding failure means corruption
                raise BagFormatError(f'{self.path}: corrupt data while reading messages '
                                     f'({_reason(error)})') from error


def _read_complete(path: Path, size: int) -> _StorageFile | str:
    """Open a file through its summary; return why not (a reason) if it has none usable."""
    if size < len(MAGIC) * 2 + _FOOTER_RECORD_SIZE:
        return 'the file ends before a footer'
    with open(path, 'rb') as stream:
        stream.seek(size - len(MAGIC))
        if stream.read(len(MAGIC)) != MAGIC:
            return 'it has no footer (the recorder did not close it)'
        stream.seek(0)  # the reader starts by checking the leading magic
        try:
            reader = SeekingReader(stream, validate_crcs=True)
            summary = reader.get_summary()
            header = reader.get_header()
        except (McapError, ValueError, struct.error, EOFError, StopIteration) as error:
            return f'its summary is unreadable ({_reason(error)})'
        if summary is None or summary.statistics is None:
            return 'it has no summary statistics'
        result = _StorageFile(path, size, header, dict(summary.schemas), dict(summary.channels))
        statistics = summary.statistics
        result.counts = dict(statistics.channel_message_counts)
        if statistics.message_count:
            result.start_time = statistics.message_start_time
            result.end_time = statistics.message_end_time
    return result


class _BoundedFile:
    """A read-only view of a file that never reads past its size, for the stream reader.

    A corrupt length field inside an otherwise complete record would otherwise make a single
    ``read`` allocate that many bytes; here it gets the rest of the file (and the record fails to
    parse, which ends the scan as corruption).
    """

    def __init__(self, stream: Any, size: int) -> None:
        self._stream = stream
        self._size = size
        self._position = stream.tell()  # [bytes] kept here: the reader reads field by field

    def read(self, length: int = -1) -> bytes:
        remaining = self._size - self._position
        data = self._stream.read(remaining if length < 0 else min(length, remaining))
        self._position += len(data)
        return data

    def tell(self) -> int:
        return self._position


def _scan(path: Path, size: int, why: str) -> _StorageFile:
    """Read a file record by record, keeping everything before the first incomplete record.

    The mcap library's stream reader splits the file into records; a chunk is kept only when it
    is complete and its CRC matches, so a partly written chunk contributes nothing.
    """
    result = _StorageFile(path, size)
    chunks = 0
    footer_seen = False
    offset = len(MAGIC)  # [bytes] end of the last complete record
    reason = 'the file ends exactly after a complete record'
    with open(path, 'rb') as raw:
        stream = _BoundedFile(raw, size)
        records = StreamReader(stream, emit_chunks=True, record_size_limit=size).records
        try:
            for record in records:
                if isinstance(record, Chunk):
                    contents = breakup_chunk(record, validate_crc=True)
                    chunks += 1
                else:
                    contents = [record]
                for item in contents:
                    _collect(result, item)
                offset = stream.tell()
                if isinstance(record, Footer):
                    footer_seen = True
                    break
        except Exception as error:  # noqa: BLE001 - any decoding failure ends the readable part
            reason = _stop_reason(raw, offset, size, error)
    result.linear = True
    result.recovered_messages.sort(key=lambda m: m.log_time)
    if not footer_seen:  # a complete file without a usable summary is read linearly, no loss
        result.recovery = Recovery(str(path), size, offset, chunks,
                                   len(result.recovered_messages), f'{why}; {reason}')
    return result


def _stop_reason(stream: Any, offset: int, size: int, error: Exception) -> str:
    """Why the record at ``offset`` (after the last complete one) could not be read."""
    if offset >= size:
        return 'the file ends exactly after a complete record'
    if offset + 9 > size:
        return f'the file ends inside a record header at byte {offset}'
    stream.seek(offset)  # the record header (opcode, length) names what was cut
    opcode, length = struct.unpack('<BQ', stream.read(9))
    if offset + 9 + length > size:
        return (f'the file ends {size - offset} bytes into an incomplete '
                f'{_opcode_name(opcode)} record of {9 + length} bytes at byte {offset}')
    return f'corrupt {_opcode_name(opcode)} record at byte {offset} ({_reason(error)})'


def _collect(result: _StorageFile, record: object) -> None:
    if isinstance(record, Schema):
        result.schemas[record.id] = record
    elif isinstance(record, Channel):
        result.channels[record.id] = record
    elif isinstance(record, Message):
        if record.channel_id not in result.channels:
            return  # a message of an unknown channel cannot be interpreted
        result.recovered_messages.append(record)
        result.counts[record.channel_id] = result.counts.get(record.channel_id, 0) + 1
        result.start_time = record.log_time if result.start_time is None else \
            min(result.start_time, record.log_time)
        result.end_time = record.log_time if result.end_time is None else \
            max(result.end_time, record.log_time)
    elif isinstance(record, Header):
        result.header = record


def _reason(error: Exception) -> str:
    """An exception as a short reason; its class name when it has no message."""
    return str(error) or type(error).__name__


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f'unknown (opcode 0x{opcode:02x})'


def _open_storage_file(path: Path) -> _StorageFile:
    try:
        size = path.stat().st_size
        with open(path, 'rb') as stream:
            magic = stream.read(len(MAGIC))
    except FileNotFoundError as error:
        raise BagNotFoundError(f'{path}: no such file') from error
    except OSError as error:
        raise BagFormatError(f'{path}: cannot be read ({error})') from error
    if magic != MAGIC:
        shown = magic[:8].hex() if magic else 'nothing (empty file)'
        raise BagFormatError(f'{path}: not an MCAP file (it starts with {shown}, '
                             'not the MCAP magic 894d434150300d0a)')
    complete = _read_complete(path, size)
    if isinstance(complete, _StorageFile):
        return complete
    return _scan(path, size, complete)


class BagReader:
    """A rosbag2 bag: a directory (``metadata.yaml`` + ``.mcap`` files) or one ``.mcap``.

    Raises:
        BagNotFoundError: the path, or a file metadata.yaml lists, does not exist.
        BagFormatError: the input is not a readable MCAP rosbag2 bag; the message says which file
            and what is wrong.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.metadata_file: BagMetadata | None = None
        if self.path.is_dir():
            self.files = [_open_storage_file(p) for p in self._directory_files()]
        elif self.path.is_file():
            self.files = [_open_storage_file(self.path)]
        else:
            raise BagNotFoundError(f'{self.path}: no such bag directory or .mcap file')
        for storage in self.files:
            _check_ros2_channels(storage)
        self.topics = self._topic_summaries()
        self._decoders: dict[str, Callable[[bytes], Any]] = {}

    def _directory_files(self) -> list[Path]:
        if (self.path / METADATA_FILENAME).exists():
            self.metadata_file = read_metadata_file(self.path)
            if self.metadata_file.storage_identifier != 'mcap':
                raise BagFormatError(
                    f'{self.path / METADATA_FILENAME}: storage '
                    f"'{self.metadata_file.storage_identifier}' is not supported, only mcap")
            names = self.metadata_file.relative_file_paths
            if not names:
                raise BagFormatError(f'{self.path / METADATA_FILENAME}: lists no storage files')
            paths = [self.path / name for name in names]
            for path in paths:
                if not path.is_file():
                    raise BagNotFoundError(f'{path}: listed in {METADATA_FILENAME} but missing')
            return paths
        paths = sorted(self.path.glob('*.mcap'), key=_split_index)
        if not paths:
            raise BagFormatError(f'{self.path}: not a bag directory (no {METADATA_FILENAME} '
                                 'and no .mcap file)')
        return paths

    # --- what the bag holds ---------------------------------------------------------------------

    def _topic_summaries(self) -> dict[str, TopicSummary]:
        topics: dict[str, TopicSummary] = {}
        counts: dict[str, int] = {}
        for storage in self.files:
            for channel_id, channel in storage.channels.items():
                counts[channel.topic] = counts.get(channel.topic, 0) + \
                    storage.counts.get(channel_id, 0)
                if channel.topic in topics:
                    continue
                schema = storage.schemas.get(channel.schema_id)
                topics[channel.topic] = _topic_summary(storage.path, channel, schema)
        return {name: _with_count(summary, counts[name]) for name, summary in topics.items()}

    @property
    def recovered(self) -> list[Recovery]:
        """One entry per storage file that was not closed cleanly (empty for a complete bag)."""
        return [s.recovery for s in self.files if s.recovery is not None]

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_time(self) -> int | None:
        """[ns] log time of the first message."""
        times = [s.start_time for s in self.files if s.start_time is not None]
        return min(times) if times else None

    @property
    def end_time(self) -> int | None:
        """[ns] log time of the last message."""
        times = [s.end_time for s in self.files if s.end_time is not None]
        return max(times) if times else None

    @property
    def profile(self) -> str:
        headers = [s.header for s in self.files if s.header is not None]
        return headers[0].profile if headers else ''

    # --- messages -------------------------------------------------------------------------------

    def messages(self, topics: Iterable[str] | None = None,
                 start_time: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, optionally only ``topics`` and from ``start_time`` [ns]."""
        wanted = None if topics is None else set(topics)
        streams = []
        for index, storage in enumerate(self.files):
            ids = None if wanted is None else \
                {i for i, c in storage.channels.items() if c.topic in wanted}
            streams.append(self._file_messages(storage, ids, start_time, index))
        for _key, message in heapq.merge(*streams, key=lambda item: item[0]):
            yield message

    def _file_messages(self, storage: _StorageFile, ids: set[int] | None,
                       start_time: int | None, index: int):
        for channel, message in storage.messages(ids, start_time):
            summary = self.topics[channel.topic]
            yield (message.log_time, index), BagMessage(
                channel.topic, summary.type, bytes(message.data), message.log_time,
                message.publish_time, message.sequence)

    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        """The decoder of ``topic``'s type (payload -> message), from the schema in the bag.

        mcap-ros2-support's decoder factory builds it from the ``ros2msg`` text. The factory
        caches decoders by schema id, which is only unique within one storage file, so each
        type gets its own factory and this reader caches by type name.
        """
        summary = self.topics.get(topic)
        if summary is None:
            raise BagError(f"{self.path}: no topic '{topic}' (topics: {sorted(self.topics)})")
        decoder = self._decoders.get(summary.type)
        if decoder is None:
            if summary.schema_encoding != 'ros2msg':
                raise BagFormatError(f"{self.path}: topic '{topic}' has schema encoding "
                                     f"'{summary.schema_encoding}', only ros2msg is decoded")
            schema = Schema(id=0, name=summary.schema_name, encoding=summary.schema_encoding,
                            data=summary.schema_text.encode('utf-8'))
            try:
                decoder = DecoderFactory().decoder_for(summary.message_encoding, schema)
            except Exception as error:  # noqa: BLE001 - the library's .msg parser, any failure
                raise BagFormatError(f"{self.path}: topic '{topic}': schema "
                                     f'{summary.schema_name} cannot be parsed '
                                     f'({_reason(error)})') from error
            if decoder is None:  # not cdr: refused when the bag was opened
                raise BagFormatError(f"{self.path}: topic '{topic}' cannot be decoded")
            self._decoders[summary.type] = decoder
        return decoder

    def decode(self, message: BagMessage) -> Any:
        """Decode a message of this bag: an object with one attribute per field.

        Numeric arrays come back as lists (``uint8[]``/``byte[]`` as bytes), nested messages as
        objects; ``_type`` is ``pkg/Type``.

        Raises:
            BagFormatError: the payload does not match its schema (truncated, another type, an
                encapsulation other than plain CDR), or the schema lacks a definition.
        """
        decoder = self.decoder(message.topic)
        try:
            _check_encapsulation(message.data)
            return decoder(message.data)
        except Exception as error:  # noqa: BLE001 - the library's decoder, any failure
            raise BagFormatError(f'{self.path}: message on {message.topic} at log time '
                                 f'{message.log_time} ns does not match its schema '
                                 f'{self.topics[message.topic].schema_name} '
                                 f'({_reason(error)})') from error

    def describe(self) -> str:
        """A short summary in the spirit of ``ros2 bag info``."""
        lines = [f'bag: {self.path}', f'messages: {self.message_count}']
        if self.start_time is not None and self.end_time is not None:
            lines.append(f'duration: {(self.end_time - self.start_time) / 1e9:.3f} s')
        for summary in self.topics.values():
            lines.append(f'  {summary.name} [{summary.type}] {summary.message_count} messages')
        lines.extend(f'recovered: {r.describe()}' for r in self.recovered)
        return '\n'.join(lines)


def open_bag(path: str | os.PathLike[str]) -> BagReader:
    """Open a bag directory or a single .mcap file (see :class:`BagReader`)."""
    return BagReader(path)


def _split_index(path: Path) -> tuple[int, str]:
    stem = path.stem
    suffix = stem.rsplit('_', 1)[-1]
    return (int(suffix) if suffix.isdigit() else 0, path.name)


def _topic_summary(path: Path, channel: Channel, schema: Schema | None) -> TopicSummary:
    if schema is None:
        raise BagFormatError(f"{path}: topic '{channel.topic}' has no schema")
    try:
        type_name = normalize_type_name(schema.name)
    except BagError as error:
        raise BagFormatError(f"{path}: topic '{channel.topic}': {error}") from error
    try:
        profiles = parse_qos_profiles(channel.metadata.get('offered_qos_profiles', ''))
    except BagFormatError as error:
        raise BagFormatError(f"{path}: topic '{channel.topic}': {error}") from error
    return TopicSummary(channel.topic, type_name, tuple(profiles),
                        channel.metadata.get('topic_type_hash', ''), 0,
                        channel.message_encoding, schema.name, schema.encoding,
                        schema.data.decode('utf-8', errors='replace'))


def _check_encapsulation(data: bytes) -> None:
    """Refuse payloads that are not plain CDR (``00 01`` little or ``00 00`` big endian).

    The library's decoder reads only the byte-order bit of the 4-byte encapsulation header, so
    it would silently misread another encapsulation (XCDR2, parameter lists) or garbage.
    """
    if len(data) >= 2 and (data[0] != 0 or data[1] not in (0, 1)):
        raise BagFormatError(f'unsupported CDR encapsulation {bytes(data[:2]).hex()} '
                             '(expected 0001 little or 0000 big endian)')


def _with_count(summary: TopicSummary, count: int) -> TopicSummary:
    return replace(summary, message_count=count)


def _check_ros2_channels(storage: _StorageFile) -> None:
    for channel in storage.channels.values():
        if channel.message_encoding != 'cdr':
            raise BagFormatError(f"{storage.path}: topic '{channel.topic}' has message encoding "
                                 f"'{channel.message_encoding}', not cdr (not a ROS 2 bag)")


if __name__ == '__main__':
    # python -m wmr_sim.bag.reader BAG: what the bag holds, like `ros2 bag info`
    import sys

    if len(sys.argv) != 2:
        sys.exit('usage: python -m wmr_sim.bag.reader BAG_DIRECTORY_OR_MCAP')
    try:
        print(BagReader(sys.argv[1]).describe())
    except BagError as error:
        sys.exit(f'error: {error}')
