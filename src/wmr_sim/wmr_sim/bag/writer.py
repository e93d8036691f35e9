"""Write a rosbag2 (Jazzy) bag directory with one MCAP storage file.

The layout is what ``ros2 bag record -s mcap`` writes::

    <bag>/
      <bag>_0.mcap      header profile "ros2"; a schema per type (ros2msg), a channel per topic
                        (message encoding "cdr", metadata offered_qos_profiles and
                        topic_type_hash); messages with log, publish time and sequence; the
                        "rosbag2" metadata record; chunked, zstd, with summary and indexes
      metadata.yaml     rosbag2_bagfile_information version 9, written by close()

Crash safety: messages are collected in memory until a chunk is full; each finished chunk is
handed to the operating system at once (the file is unbuffered), so after a SIGKILL the file
holds every chunk completed before it, and :mod:`wmr_sim.bag.reader` recovers them. A clean
close adds the summary, the indexes, the final metadata record and metadata.yaml.

The container format is the ``mcap`` library's; this module adds the ROS 2 conventions.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .errors import BagError
from .metadata import (
    INT64_MAX,
    BagMetadata,
    FileInformation,
    TopicInformation,
    TopicMetadata,
)
from .qos import QosProfile, serialize_qos_profiles
from .schemas import message_definition, normalize_type_name, type_hash

__all__ = ['BagWriter', 'COMPRESSIONS', 'DEFAULT_CHUNK_SIZE', 'MCAP_PROFILE']

MCAP_PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'none': CompressionType.NONE}
# [bytes] uncompressed chunk size: a SIGKILL loses at most this much of the latest messages
DEFAULT_CHUNK_SIZE = 256 * 1024


class _UnbufferedFile:
    """A write-only file for the MCAP writer that passes every write straight to the OS.

    The MCAP writer writes whole records (a chunk at a time), so no user-space buffering is
    needed, and without it nothing written is lost when the process is killed.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class _Topic:
    channel_id: int
    information: TopicInformation
    last_sequence: int = field(default=0)


class BagWriter:
    """Create ``bag_directory`` and record messages into ``<name>_0.mcap``.

    Args:
        bag_directory: the bag directory; like rosbag2, it must not exist yet.
        compression: chunk compression, ``'zstd'`` or ``'none'``.
        chunk_size: [bytes] uncompressed size at which a chunk is closed and written.
        ros_distro: stored in the metadata; default ``$ROS_DISTRO`` or ``'jazzy'``.
        custom_data: string key/values stored in the metadata (rosbag2's ``custom_data``).

    Raises:
        BagError: the directory exists or cannot be created, or an option is invalid.
    """

    def __init__(self, bag_directory: str | os.PathLike[str], *,
                 compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 ros_distro: str | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"unknown compression '{compression}' "
                           f'(expected one of {sorted(COMPRESSIONS)})')
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise BagError(f'chunk_size must be a positive number of bytes, got {chunk_size!r}')
        self.directory = Path(bag_directory)
        if self.directory.exists():
            raise BagError(f'bag directory already exists ({self.directory}), '
                           "can't overwrite an existing bag")
        try:
            self.directory.mkdir(parents=True)
        except OSError as error:
            raise BagError(f'cannot create bag directory {self.directory}: {error}') from error
        file_name = f'{self.directory.name}_0.mcap'
        self.path = self.directory / file_name
        self._file = _UnbufferedFile(self.path)
        self._mcap = Writer(self._file, chunk_size=chunk_size,
                            compression=COMPRESSIONS[compression])
        self._mcap.start(profile=MCAP_PROFILE, library=_library_identifier())
        self.metadata = BagMetadata(
            relative_file_paths=[file_name],
            files=[FileInformation(file_name)],
            custom_data=dict(custom_data or {}),
            ros_distro=ros_distro if ros_distro is not None
            else os.environ.get('ROS_DISTRO') or 'jazzy',
            compression_format='',  # rosbag2: '' for MCAP chunk compression (storage-level)
            compression_mode='',
        )
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._first_log_time = INT64_MAX  # [ns] of the messages written so far
        self._last_log_time = 0  # [ns]
        self._closed = False
        # rosbag2 writes the metadata once when the file is opened (no messages yet) ...
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': self.metadata.serialized()})

    # --- topics ---------------------------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, *,
                  offered_qos_profiles: Iterable[QosProfile] = (),
                  type_description_hash: str | None = None) -> int:
        """Register topic ``name`` of ``type_name``; return its channel id.

        The schema is built from the installed .msg files; the type hash, when not given (the
        publishers' hash, as rosbag2 takes it), from the installed type description.

        Raises:
            UnknownTypeError: the type's definition is not installed.
            BagError: the topic exists with another type, or the bag is closed.
        """
        self._check_open()
        canonical = normalize_type_name(type_name)
        existing = self._topics.get(name)
        if existing is not None:
            if existing.information.topic_metadata.type != canonical:
                raise BagError(f"topic '{name}' is already recorded as "
                               f'{existing.information.topic_metadata.type}, not {canonical}')
            return existing.channel_id
        profiles = list(offered_qos_profiles)
        if type_description_hash is None:
            type_description_hash = type_hash(canonical)
        schema_id = self._schemas.get(canonical)
        if schema_id is None:
            schema_name, encoding, data = message_definition(canonical)
            schema_id = self._mcap.register_schema(schema_name, encoding, data)
            self._schemas[canonical] = schema_id
        channel_id = self._mcap.register_channel(
            topic=name, message_encoding=MESSAGE_ENCODING, schema_id=schema_id,
            metadata={'offered_qos_profiles': serialize_qos_profiles(profiles),
                      'topic_type_hash': type_description_hash})
        topic = TopicMetadata(name, canonical, MESSAGE_ENCODING, profiles, type_description_hash)
        self._topics[name] = _Topic(channel_id, TopicInformation(topic, 0))
        return channel_id

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    # --- messages -------------------------------------------------------------------------------

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int | None = None) -> None:
        """Append one serialized (CDR) message.

        Args:
            topic: a topic added with :meth:`add_topic`.
            data: the serialized message, stored byte for byte.
            log_time: [ns] when it was received (rosbag2's recv_timestamp).
            publish_time: [ns] when it was published (source timestamp); default ``log_time``.
            sequence: the publisher's sequence number (wrapped to 32 bits); default a per-topic
                counter starting at 1.
        """
        entry = self._topics.get(topic)
        if entry is None:
            self._check_open()
            raise BagError(f"topic '{topic}' was not added to the bag before writing")
        if self._closed:
            self._check_open()
        if log_time < 0:
            raise BagError(f'log_time must be >= 0 ns, got {log_time}')
        if sequence is None:
            sequence = entry.last_sequence + 1
        entry.last_sequence = sequence
        self._mcap.add_message(channel_id=entry.channel_id, log_time=log_time, data=data,
                               publish_time=log_time if publish_time is None else publish_time,
                               sequence=sequence & 0xFFFFFFFF)
        entry.information.message_count += 1
        if log_time < self._first_log_time:
            self._first_log_time = log_time
        if log_time > self._last_log_time:
            self._last_log_time = log_time

    # --- closing --------------------------------------------------------------------------------

    def close(self) -> BagMetadata:
        """Finish the MCAP file (last chunk, summary, indexes) and write metadata.yaml."""
        if self._closed:
            return self.metadata
        self._closed = True
        self._fill_counts()
        # ... and once more when it is closed, with the counts.
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': self.metadata.serialized()})
        self._mcap.finish()
        self._file.close()
        self.metadata.write(self.directory)
        return self.metadata

    def _fill_counts(self) -> None:
        """The bag's and its one file's count, start and duration, from the messages written."""
        metadata = self.metadata
        metadata.topics_with_message_count = [t.information for t in self._topics.values()]
        count = sum(t.message_count for t in metadata.topics_with_message_count)
        # rosbag2's starting time of an empty bag is the int64 maximum
        start = self._first_log_time if count else INT64_MAX
        duration = self._last_log_time - self._first_log_time if count else 0
        for target in (metadata, metadata.files[0]):
            target.starting_time, target.duration, target.message_count = start, duration, count

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {self.directory} is closed')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _library_identifier() -> str:
    from mcap.writer import LIBRARY_IDENTIFIER

    return f'wmr_sim.bag; {LIBRARY_IDENTIFIER}'
