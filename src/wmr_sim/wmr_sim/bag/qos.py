"""QoS profiles as rosbag2 (Jazzy) records them, without rclpy.

A bag stores, per topic, the QoS profiles its publishers offered (``offered_qos_profiles``): in
each MCAP channel's metadata as a YAML text, and in ``metadata.yaml`` as a YAML list. Metadata
version 9 (Jazzy) writes the policies as names (``reliable``, ``transient_local``); versions up to
8 wrote the rmw enum integers. Both are read; version 9 is written.

The two adaptation rules are rosbag2's:

* recording subscribes reliable only if every publisher offers reliable, and transient local
  only if every publisher offers it (so it connects to all, and receives latched messages when
  it can): :func:`adapt_request_to_offers`;
* playback offers the recorded profile when all recorded publishers agree on the policies that
  affect compatibility, else the default profile: :func:`adapt_offer_to_recorded_offers`.

The nodes convert :class:`QosProfile` to and from ``rclpy.qos.QoSProfile``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import yaml

from ._yaml import emit_yaml
from .errors import BagFormatError

__all__ = [
    'INFINITE_NS',
    'DEFAULT_DEPTH',
    'QosProfile',
    'serialize_qos_profiles',
    'parse_qos_profiles',
    'qos_profiles_from_yaml',
    'adapt_request_to_offers',
    'adapt_offer_to_recorded_offers',
]

INFINITE_NS = 0x7FFFFFFFFFFFFFFF  # RMW_DURATION_INFINITE [ns] = {sec: 9223372036, nsec: 854775807}
DEFAULT_DEPTH = 10  # rmw_qos_profile_default.depth

# rmw enum values (rmw/types.h) and their rmw_qos_*_to_str names, in enum order.
HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', None, 'manual_by_topic', 'unknown', 'best_available')

# The rosbag2 "infinity" values of Foxy-era rmw implementations, read as RMW_DURATION_INFINITE.
_FOXY_INFINITIES = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF),
                    (INFINITE_NS // 10**9, INFINITE_NS % 10**9)}


@dataclass(frozen=True)
class QosProfile:
    """One QoS profile, policies by rmw name, durations in nanoseconds.

    The defaults are ``rmw_qos_profile_default`` (keep_last 10, reliable, volatile).

    Attributes:
        history: ``keep_last``, ``keep_all``, ``system_default`` or ``unknown`` (what rmw reports
            for a remote publisher).
        depth: history depth (0 when unknown).
        reliability: ``reliable``, ``best_effort``, ...
        durability: ``volatile``, ``transient_local``, ...
        deadline: [ns]; ``INFINITE_NS`` is none, 0 the rmw default (unspecified).
        lifespan: [ns].
        liveliness: ``automatic``, ``manual_by_topic``, ...
        liveliness_lease_duration: [ns].
        avoid_ros_namespace_conventions: as in rmw_qos_profile_t.
    """

    history: str = 'keep_last'
    depth: int = DEFAULT_DEPTH
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: int = 0
    lifespan: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (('history', HISTORY), ('reliability', RELIABILITY),
                              ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, name) not in allowed or getattr(self, name) is None:
                raise ValueError(f'{name} {getattr(self, name)!r} is not one of '
                                 f'{[a for a in allowed if a]}')
        if self.depth < 0:
            raise ValueError(f'depth must be >= 0, got {self.depth}')

    def to_yaml_dict(self) -> dict[str, Any]:
        """The profile as rosbag2 version 9 writes it, keys in rosbag2's order."""
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration_to_yaml(self.deadline),
            'lifespan': _duration_to_yaml(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration_to_yaml(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_yaml_dict(cls, node: Any) -> QosProfile:
        """Parse one profile written by rosbag2 version <= 8 (integers) or 9 (names).

        Raises:
            BagFormatError: a field is missing or has an impossible value.
        """
        if not isinstance(node, dict):
            raise BagFormatError(f'a QoS profile must be a mapping, got {node!r}')
        try:
            return cls(
                history=_policy(node['history'], HISTORY),
                depth=int(node['depth']),
                reliability=_policy(node['reliability'], RELIABILITY),
                durability=_policy(node['durability'], DURABILITY),
                deadline=_duration_from_yaml(node['deadline']),
                lifespan=_duration_from_yaml(node['lifespan']),
                liveliness=_policy(node['liveliness'], LIVELINESS),
                liveliness_lease_duration=_duration_from_yaml(node['liveliness_lease_duration']),
                avoid_ros_namespace_conventions=bool(node['avoid_ros_namespace_conventions']),
            )
        except KeyError as error:
            raise BagFormatError(f'QoS profile {node!r} has no {error.args[0]!r}') from error
        except (TypeError, ValueError) as error:
            raise BagFormatError(f'QoS profile {node!r} is invalid: {error}') from error


def _duration_to_yaml(nanoseconds: int) -> dict[str, int]:
    return {'sec': nanoseconds // 10**9, 'nsec': nanoseconds % 10**9}


def _duration_from_yaml(node: Any) -> int:
    sec, nsec = int(node['sec']), int(node['nsec'])
    if (sec, nsec) in _FOXY_INFINITIES:
        return INFINITE_NS
    return min(sec * 10**9 + nsec, INFINITE_NS)


def _policy(value: Any, names: Sequence[str | None]) -> str:
    if isinstance(value, bool):
        raise ValueError(f'policy {value!r} is neither a name nor an rmw enum value')
    if isinstance(value, int):
        if 0 <= value < len(names) and names[value] is not None:
            return str(names[value])
        raise ValueError(f'policy value {value} is not an rmw enum value')
    if isinstance(value, str) and value in names:
        return value
    raise ValueError(f'policy {value!r} is not one of {[n for n in names if n]}')


def serialize_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` text of an MCAP channel, as yaml-cpp emits it for rosbag2.

    A block sequence of mappings, no trailing newline; an empty list is ``[]``.
    """
    return emit_yaml([profile.to_yaml_dict() for profile in profiles]) or '[]'


def qos_profiles_from_yaml(node: Any) -> list[QosProfile]:
    """Profiles from an already parsed YAML value (a list, or a YAML text as in version <= 8)."""
    if node is None or node == '':
        return []
    if isinstance(node, str):
        return parse_qos_profiles(node)
    if not isinstance(node, list):
        raise BagFormatError(f'offered_qos_profiles must be a list, got {type(node).__name__}')
    return [QosProfile.from_yaml_dict(item) for item in node]


def parse_qos_profiles(text: str) -> list[QosProfile]:
    """Parse an ``offered_qos_profiles`` YAML text (channel metadata, or metadata.yaml v4-v8).

    Raises:
        BagFormatError: the text is not YAML or not a list of profiles.
    """
    if not text.strip():
        return []
    try:
        node = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise BagFormatError(f'offered_qos_profiles is not valid YAML: {error}') from error
    if isinstance(node, str):
        raise BagFormatError(f'offered_qos_profiles must be a list, got the text {node!r}')
    return qos_profiles_from_yaml(node)


def adapt_request_to_offers(offers: Sequence[QosProfile],
                            depth: int = DEFAULT_DEPTH) -> QosProfile:
    """The profile a recorder subscribes with, given the publishers' offered profiles.

    Reliable only if every publisher is reliable; transient local only if every publisher is;
    history keep_last ``depth``; deadline, lifespan and liveliness left at their defaults, which
    every publisher is compatible with. No publishers: reliable, volatile.
    """
    request = QosProfile(history='keep_last', depth=depth)
    if not offers:
        return request
    reliable = all(offer.reliability == 'reliable' for offer in offers)
    transient_local = all(offer.durability == 'transient_local' for offer in offers)
    return replace(request,
                   reliability='reliable' if reliable else 'best_effort',
                   durability='transient_local' if transient_local else 'volatile')


def _effectively_same(a: QosProfile, b: QosProfile) -> bool:
    # history and lifespan are local to the publisher; they do not affect compatibility
    return (a.reliability, a.durability, a.deadline, a.liveliness, a.liveliness_lease_duration) \
        == (b.reliability, b.durability, b.deadline, b.liveliness, b.liveliness_lease_duration)


def adapt_offer_to_recorded_offers(recorded: Sequence[QosProfile],
                                   depth: int = DEFAULT_DEPTH) -> tuple[QosProfile, bool]:
    """The profile a player publishes with, and whether the recorded publishers agreed.

    When every recorded profile has the same compatibility-relevant policies, that profile with
    history keep_last ``depth``; otherwise (or with none recorded) the default profile.
    """
    if not recorded:
        return QosProfile(depth=depth), True
    if all(_effectively_same(recorded[0], other) for other in recorded[1:]):
        return replace(recorded[0], history='keep_last', depth=depth), True
    return QosProfile(depth=depth), False
