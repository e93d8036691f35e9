"""Glue between the rclpy-free bag core and rclpy, shared by the record and replay nodes.

Converts :class:`wmr_sim.bag.QosProfile` to and from ``rclpy.qos.QoSProfile`` and
``TopicEndpointInfo`` and imports message classes by type name (rosidl_runtime_py is not
available). The nodes' parameters are in ``wmr_sim.parameters``.
"""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from .bag.errors import UnknownTypeError
from .bag.qos import INFINITE_NS, QosProfile
from .bag.schemas import split_type_name

__all__ = [
    'import_message_type',
    'qos_from_rclpy',
    'qos_from_endpoint',
    'qos_to_rclpy',
]


def import_message_type(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type`` (imported by name, as ros2 CLI tools do).

    Raises:
        UnknownTypeError: the name is malformed or the package/type is not installed.
    """
    package, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{package}.msg')
    except ImportError as error:
        raise UnknownTypeError(f"message package '{package}' is not installed "
                               f'(cannot import {package}.msg: {error})') from error
    message_type = getattr(module, name, None)
    if not isinstance(message_type, type) or \
            not hasattr(message_type, 'get_fields_and_field_types'):
        raise UnknownTypeError(f"'{package}/msg/{name}' is not a message type of {package}")
    return message_type


def _nanoseconds(duration: Duration) -> int:
    return min(int(duration.nanoseconds), INFINITE_NS)


def qos_from_rclpy(profile: QoSProfile) -> QosProfile:
    """rclpy's profile (e.g. an endpoint's offered QoS) as the bag core's QosProfile."""
    return QosProfile(
        history=HistoryPolicy(profile.history).name.lower(),
        depth=int(profile.depth),
        reliability=ReliabilityPolicy(profile.reliability).name.lower(),
        durability=DurabilityPolicy(profile.durability).name.lower(),
        deadline=_nanoseconds(profile.deadline),
        lifespan=_nanoseconds(profile.lifespan),
        liveliness=LivelinessPolicy(profile.liveliness).name.lower(),
        liveliness_lease_duration=_nanoseconds(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def qos_from_endpoint(endpoint: Any) -> QosProfile:
    """The offered QoS of a ``TopicEndpointInfo`` (``get_publishers_info_by_topic``)."""
    return qos_from_rclpy(endpoint.qos_profile)


def qos_to_rclpy(profile: QosProfile) -> QoSProfile:
    """The bag core's profile as an rclpy profile for a subscription or publisher.

    An ``unknown`` history (what rmw reports for remote publishers) becomes keep_last.
    """
    history = HistoryPolicy[profile.history.upper()]
    if history in (HistoryPolicy.UNKNOWN, HistoryPolicy.SYSTEM_DEFAULT):
        history = HistoryPolicy.KEEP_LAST

    def policy(enum: Any, name: str) -> Any:
        value = enum[name.upper()]
        return enum.SYSTEM_DEFAULT if value.name == 'UNKNOWN' else value

    return QoSProfile(
        history=history,
        depth=max(int(profile.depth), 1),
        reliability=policy(ReliabilityPolicy, profile.reliability),
        durability=policy(DurabilityPolicy, profile.durability),
        deadline=Duration(nanoseconds=profile.deadline),
        lifespan=Duration(nanoseconds=profile.lifespan),
        liveliness=policy(LivelinessPolicy, profile.liveliness),
        liveliness_lease_duration=Duration(nanoseconds=profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )
