"""rosbag2 bag metadata (``metadata.yaml`` and the MCAP ``rosbag2`` metadata record).

rosbag2 (Jazzy) describes a bag with ``BagMetadata`` version 9. The same YAML appears twice:

* ``<bag>/metadata.yaml``, under the key ``rosbag2_bagfile_information``, written when the
  recorder closes the bag;
* inside the ``.mcap`` file, as the value of ``serialized_metadata`` of a metadata record named
  ``rosbag2`` (without the outer key), written when the file is opened (no messages yet,
  ``starting_time`` the int64 maximum) and again when it is closed.

Times are nanoseconds: ``starting_time`` since the epoch of the log clock, ``duration`` from the
first to the last message's log time. :func:`emit_yaml` writes YAML the way yaml-cpp does for
rosbag2 (block style, key order kept, ``""`` for empty strings, ``~`` for empty maps, no
trailing newline), so our files are byte-for-byte of the same shape as rosbag2's.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ._yaml import emit_yaml
from .errors import BagFormatError, BagNotFoundError
from .qos import QosProfile, qos_profiles_from_yaml, serialize_qos_profiles

__all__ = [
    'METADATA_FILENAME',
    'METADATA_VERSION',
    'INT64_MAX',
    'TopicMetadata',
    'TopicInformation',
    'FileInformation',
    'BagMetadata',
    'emit_yaml',
    'read_metadata_file',
]

METADATA_FILENAME = 'metadata.yaml'
METADATA_VERSION = 9  # rosbag2 Jazzy
INT64_MAX = 0x7FFFFFFFFFFFFFFF  # rosbag2's starting_time before the first message [ns]


@dataclass
class TopicMetadata:
    """One topic: name, type (``pkg/msg/Type``), ``cdr``, the publishers' QoS and type hash."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ''

    def to_node(self, version: int = METADATA_VERSION) -> dict[str, Any]:
        profiles: Any = [p.to_yaml_dict() for p in self.offered_qos_profiles]
        if version < 9:
            profiles = serialize_qos_profiles(self.offered_qos_profiles)
        return {
            'name': self.name,
            'type': self.type,
            'serialization_format': self.serialization_format,
            'offered_qos_profiles': profiles,
            'type_description_hash': self.type_description_hash,
        }


@dataclass
class TopicInformation:
    """A topic and how many messages the bag holds on it."""

    topic_metadata: TopicMetadata
    message_count: int = 0


@dataclass
class FileInformation:
    """One storage file of the bag, its path relative to the bag directory."""

    path: str
    starting_time: int = INT64_MAX  # [ns] log time of the file's first message
    duration: int = 0  # [ns]
    message_count: int = 0


@dataclass
class BagMetadata:
    """rosbag2 ``BagMetadata``, version 9 fields in rosbag2's order."""

    version: int = METADATA_VERSION
    storage_identifier: str = 'mcap'
    duration: int = 0  # [ns]
    starting_time: int = INT64_MAX  # [ns]
    message_count: int = 0
    topics_with_message_count: list[TopicInformation] = field(default_factory=list)
    compression_format: str = ''
    compression_mode: str = ''
    relative_file_paths: list[str] = field(default_factory=list)
    files: list[FileInformation] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ''

    def to_node(self) -> dict[str, Any]:
        """The metadata as the ordered mapping rosbag2 serializes."""
        return {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': self.duration},
            'starting_time': {'nanoseconds_since_epoch': self.starting_time},
            'message_count': self.message_count,
            'topics_with_message_count': [
                {'topic_metadata': info.topic_metadata.to_node(self.version),
                 'message_count': info.message_count}
                for info in self.topics_with_message_count],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': list(self.relative_file_paths),
            'files': [
                {'path': f.path,
                 'starting_time': {'nanoseconds_since_epoch': f.starting_time},
                 'duration': {'nanoseconds': f.duration},
                 'message_count': f.message_count}
                for f in self.files],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': self.ros_distro,
        }

    def serialized(self) -> str:
        """The ``serialized_metadata`` value of the MCAP ``rosbag2`` metadata record."""
        return emit_yaml(self.to_node())

    def to_yaml(self) -> str:
        """The text of ``metadata.yaml``."""
        return emit_yaml({'rosbag2_bagfile_information': self.to_node()})

    def write(self, bag_directory: str | os.PathLike[str]) -> Path:
        """Write ``<bag_directory>/metadata.yaml`` atomically (write, then rename)."""
        path = Path(bag_directory) / METADATA_FILENAME
        temporary = path.with_name(path.name + '.tmp')
        temporary.write_text(self.to_yaml(), encoding='utf-8')
        os.replace(temporary, path)
        return path

    def topic(self, name: str) -> TopicInformation | None:
        """The entry of topic ``name``, if the bag has it."""
        for info in self.topics_with_message_count:
            if info.topic_metadata.name == name:
                return info
        return None

    @classmethod
    def from_node(cls, node: Any, source: str = 'metadata') -> BagMetadata:
        """Parse the mapping under ``rosbag2_bagfile_information`` (or a serialized_metadata).

        Raises:
            BagFormatError: naming ``source`` and the missing or malformed field.
        """
        if not isinstance(node, dict):
            raise BagFormatError(f'{source}: expected a mapping of bag metadata, got '
                                 f'{type(node).__name__}')
        try:
            version = int(node['version'])
            topics = []
            for entry in node.get('topics_with_message_count') or []:
                meta = entry['topic_metadata']
                topics.append(TopicInformation(
                    TopicMetadata(
                        name=str(meta['name']),
                        type=str(meta['type']),
                        serialization_format=str(meta.get('serialization_format', 'cdr')),
                        offered_qos_profiles=qos_profiles_from_yaml(
                            meta.get('offered_qos_profiles')),
                        type_description_hash=str(meta.get('type_description_hash') or '')),
                    int(entry.get('message_count', 0))))
            files = [FileInformation(str(f['path']),
                                     int(f['starting_time']['nanoseconds_since_epoch']),
                                     int(f['duration']['nanoseconds']),
                                     int(f['message_count']))
                     for f in node.get('files') or []]
            return cls(
                version=version,
                storage_identifier=str(node['storage_identifier']),
                duration=int(node['duration']['nanoseconds']),
                starting_time=int(node['starting_time']['nanoseconds_since_epoch']),
                message_count=int(node['message_count']),
                topics_with_message_count=topics,
                compression_format=str(node.get('compression_format') or ''),
                compression_mode=str(node.get('compression_mode') or ''),
                relative_file_paths=[str(p) for p in node.get('relative_file_paths') or []],
                files=files,
                custom_data={str(k): str(v) for k, v in (node.get('custom_data') or {}).items()},
                ros_distro=str(node.get('ros_distro') or ''),
            )
        except BagFormatError as error:
            raise BagFormatError(f'{source}: {error}') from error
        except KeyError as error:
            raise BagFormatError(f'{source}: missing field {error.args[0]!r}') from error
        except (TypeError, ValueError, AttributeError) as error:
            raise BagFormatError(f'{source}: malformed bag metadata ({error})') from error

    @classmethod
    def from_yaml(cls, text: str, source: str = 'metadata') -> BagMetadata:
        """Parse a ``metadata.yaml`` text (with the outer key) or a serialized_metadata."""
        node = _load_yaml(text, source)
        if isinstance(node, dict) and 'rosbag2_bagfile_information' in node:
            node = node['rosbag2_bagfile_information']
        return cls.from_node(node, source)


def _load_yaml(text: str, source: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise BagFormatError(f'{source}: not valid YAML ({error})') from error


def read_metadata_file(bag_directory: str | os.PathLike[str]) -> BagMetadata:
    """Read ``<bag_directory>/metadata.yaml``.

    Raises:
        BagNotFoundError: there is no metadata.yaml.
        BagFormatError: it is not rosbag2 bag metadata.
    """
    path = Path(bag_directory) / METADATA_FILENAME
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError as error:
        raise BagNotFoundError(f'{path}: no such file') from error
    except (OSError, UnicodeDecodeError) as error:
        raise BagFormatError(f'{path}: cannot be read ({error})') from error
    node = _load_yaml(text, str(path))
    if not isinstance(node, dict) or 'rosbag2_bagfile_information' not in node:
        raise BagFormatError(f'{path}: not a rosbag2 metadata file '
                             '(no rosbag2_bagfile_information key)')
    return BagMetadata.from_node(node['rosbag2_bagfile_information'], str(path))
