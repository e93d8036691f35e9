"""wmr_sim.bag.qos: offered_qos_profiles as rosbag2 Jazzy writes them, and its adaptation rules."""

from __future__ import annotations

import pytest
import yaml

from wmr_sim.bag import (
    BagFormatError,
    QosProfile,
    adapt_offer_to_recorded_offers,
    adapt_request_to_offers,
    parse_qos_profiles,
    serialize_qos_profiles,
)
from wmr_sim.bag.qos import INFINITE_NS

pytestmark = pytest.mark.unit

# What rmw reports for a remote reliable, volatile publisher with default deadline etc.
REMOTE = QosProfile(history='unknown', depth=0, reliability='reliable', durability='volatile',
                    deadline=INFINITE_NS, lifespan=INFINITE_NS, liveliness='automatic',
                    liveliness_lease_duration=INFINITE_NS)
LATCHED = QosProfile(history='keep_last', depth=1, reliability='reliable',
                     durability='transient_local')
BEST_EFFORT = QosProfile(reliability='best_effort')

# rosbag2 metadata version 9: policy names, durations as sec/nsec, yaml-cpp block style,
# RMW_DURATION_INFINITE = 2^63 - 1 ns = 9223372036 s + 854775807 ns.
REMOTE_V9 = """- history: unknown
  depth: 0
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_serialized_profiles_are_rosbag2_v9_text():
    assert serialize_qos_profiles([REMOTE]) == REMOTE_V9


def test_several_profiles_and_none():
    text = serialize_qos_profiles([REMOTE, LATCHED])
    assert text == REMOTE_V9 + '\n' + serialize_qos_profiles([LATCHED])
    assert serialize_qos_profiles([]) == '[]'
    assert parse_qos_profiles('[]') == [] and parse_qos_profiles('') == []


def test_round_trip():
    profiles = [REMOTE, LATCHED, BEST_EFFORT]
    assert parse_qos_profiles(serialize_qos_profiles(profiles)) == profiles


def test_version_8_integer_policies_are_read():
    # rosbag2 <= version 8 wrote rmw enum values: history 3 unknown, reliability 1 reliable,
    # durability 1 transient_local, liveliness 1 automatic.
    v8 = yaml.safe_dump([{
        'history': 3, 'depth': 0, 'reliability': 1, 'durability': 1,
        'deadline': {'sec': 2147483647, 'nsec': 4294967295},  # a Foxy-era "infinity"
        'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 1,
        'liveliness_lease_duration': {'sec': 1, 'nsec': 500000000},
        'avoid_ros_namespace_conventions': False}])
    (profile,) = parse_qos_profiles(v8)
    assert profile == QosProfile(history='unknown', depth=0, reliability='reliable',
                                 durability='transient_local', deadline=INFINITE_NS,
                                 lifespan=0, liveliness='automatic',
                                 liveliness_lease_duration=1_500_000_000)


@pytest.mark.parametrize('text, match', [
    ('- history: [', 'not valid YAML'),
    ('just text', 'must be a list'),
    ('- history: keep_last', "has no 'depth'"),
    (REMOTE_V9.replace('reliable', 'sometimes'), "policy 'sometimes' is not one of"),
    (REMOTE_V9.replace('history: unknown', 'history: 17'), 'not an rmw enum value'),
])
def test_malformed_profiles_raise_a_clear_error(text, match):
    with pytest.raises(BagFormatError, match=match):
        parse_qos_profiles(text)


@pytest.mark.parametrize('offers, reliability, durability', [
    ([], 'reliable', 'volatile'),
    ([REMOTE], 'reliable', 'volatile'),
    ([LATCHED], 'reliable', 'transient_local'),
    ([LATCHED, LATCHED], 'reliable', 'transient_local'),
    ([LATCHED, REMOTE], 'reliable', 'volatile'),  # one volatile publisher: volatile
    ([REMOTE, BEST_EFFORT], 'best_effort', 'volatile'),  # one best effort: best effort
])
def test_request_adapts_to_every_offer(offers, reliability, durability):
    request = adapt_request_to_offers(offers, depth=123)
    assert (request.reliability, request.durability) == (reliability, durability)
    assert (request.history, request.depth) == ('keep_last', 123)


def test_playback_offers_the_recorded_profile_when_publishers_agree():
    profile, agreed = adapt_offer_to_recorded_offers([LATCHED, LATCHED], depth=7)
    assert agreed and profile.durability == 'transient_local'
    assert (profile.history, profile.depth) == ('keep_last', 7)
    # history and lifespan do not affect compatibility
    other = QosProfile(history='keep_all', depth=0, reliability='reliable',
                       durability='transient_local', lifespan=5)
    assert adapt_offer_to_recorded_offers([LATCHED, other])[1]


def test_playback_falls_back_to_the_default_when_publishers_disagree():
    profile, agreed = adapt_offer_to_recorded_offers([LATCHED, BEST_EFFORT])
    assert not agreed
    assert profile == QosProfile()


def test_invalid_profiles_are_rejected():
    with pytest.raises(ValueError, match='reliability'):
        QosProfile(reliability='maybe')
    with pytest.raises(ValueError, match='depth'):
        QosProfile(depth=-1)
