"""wmr_common.ros_parameters: a table declared on an rclpy node, every change validated.

In-process (a node in its own context, no other process): descriptors as ``ros2 param
describe`` would show them, start-up values refused with the spec's reason, run-time changes
refused with exact bounds (rclpy itself lets a double 1e-6 relative past a bound through).
"""

from __future__ import annotations

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter

from wmr_common.errors import StartupError
from wmr_common.parameters import ParameterSpec, ParameterTable
from wmr_common.ros_parameters import ParameterBinder

pytestmark = pytest.mark.unit


def _ordered(values) -> None:
    if values['low'] >= values['high']:
        raise ValueError(f"low ({values['low']}) must be below high ({values['high']})")


TABLE = ParameterTable('probe', (
    ParameterSpec('low', 0.0, 'lower bound', 'm', -10.0, 10.0),
    ParameterSpec('high', 1.0, 'upper bound', 'm', -10.0, 10.0),
    ParameterSpec('count', 3, 'how many', '', 0, 30, read_only=True),
    ParameterSpec('mode', 'fast', 'how', choices=('fast', 'exact')),
    ParameterSpec('topics', (), 'which topics'),
    ParameterSpec('enabled', True, 'on or off'),
), validate=_ordered)


@pytest.fixture
def context(ros_domain: int):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def make(context):
    nodes = []

    def make_node(*overrides: Parameter,
                  changes: list | None = None) -> tuple[Node, ParameterBinder]:
        node = Node('probe', context=context, parameter_overrides=list(overrides))
        nodes.append(node)
        return node, ParameterBinder(node, TABLE, None if changes is None else changes.append)

    yield make_node
    for node in nodes:
        node.destroy_node()


def test_every_spec_is_declared_with_its_descriptor(make) -> None:
    node, binder = make()
    assert binder.values == {'low': 0.0, 'high': 1.0, 'count': 3, 'mode': 'fast', 'topics': (),
                             'enabled': True}
    low = node.describe_parameter('low')
    assert low.type == ParameterType.PARAMETER_DOUBLE and low.description == 'lower bound [m]'
    assert (low.floating_point_range[0].from_value, low.floating_point_range[0].to_value) == \
        (-10.0, 10.0)
    count = node.describe_parameter('count')
    assert count.read_only and (count.integer_range[0].from_value,
                                count.integer_range[0].to_value) == (0, 30)
    assert node.describe_parameter('mode').additional_constraints == 'one of: fast, exact'
    assert node.describe_parameter('topics').type == ParameterType.PARAMETER_STRING_ARRAY


@pytest.mark.parametrize('override,reason', [
    (Parameter('high', value=10.000005), 'high must be in [-10, 10] m, got 10.000005'),
    (Parameter('high', value=50.0), 'high must be in [-10, 10] m, got 50.0'),
    (Parameter('count', value=2.0), 'count must be an integer, got 2.0'),
    (Parameter('mode', value='slow'), "mode 'slow' is not one of: fast, exact"),
    (Parameter('low', value=5.0), 'low (5.0) must be below high (1.0)'),
])
def test_bad_start_up_values_raise_the_specs_reason(make, override, reason) -> None:
    with pytest.raises(StartupError) as raised:
        make(override)
    assert str(raised.value) == reason


def test_start_up_values_are_taken(make) -> None:
    _node, binder = make(Parameter('topics', value=['/a', '/b']), Parameter('count', value=30),
                         Parameter('high', value=10.0))
    assert binder['topics'] == ('/a', '/b') and binder['count'] == 30 and binder['high'] == 10.0


def test_changes_are_validated_exactly_and_applied(make) -> None:
    changes: list = []
    node, binder = make(changes=changes)
    (result,) = node.set_parameters([Parameter('high', value=10.000005)])  # rclpy would accept
    assert not result.successful and result.reason == 'high must be in [-10, 10] m, got 10.000005'
    (result,) = node.set_parameters([Parameter('high', value=-1.0)])
    assert not result.successful and result.reason == 'low (0.0) must be below high (-1.0)'
    (result,) = node.set_parameters([Parameter('count', value=4)])
    assert not result.successful and 'read-only' in result.reason
    (result,) = node.set_parameters([Parameter('mode', value='slow')])
    assert not result.successful and result.reason == "mode 'slow' is not one of: fast, exact"
    assert binder.values['high'] == 1.0 and node.get_parameter('high').value == 1.0
    assert changes == []
    result = node.set_parameters_atomically([Parameter('low', value=4.0),
                                             Parameter('high', value=5.0)])
    assert result.successful, result.reason  # valid together, although low alone would not be
    assert (binder['low'], binder['high']) == (4.0, 5.0)
    assert changes == [{'low': 4.0, 'high': 5.0}]
    node.set_parameters([Parameter('topics', value=['/x'])])
    assert binder['topics'] == ('/x',) and changes[-1] == {'topics': ('/x',)}


def test_admit_sees_the_new_set_after_every_check_and_can_refuse(context) -> None:
    """``admit`` runs only for changes every check passed, with the complete new set of values;
    its reason refuses the change (nothing applied, on_change not called)."""
    node = Node('probe', context=context)
    seen: list = []
    changes: list = []

    def admit(values, changed):
        seen.append((values, changed))
        return 'mode exact is not available here' if values['mode'] == 'exact' else None

    try:
        binder = ParameterBinder(node, TABLE, changes.append, admit=admit)
        assert seen == []  # start-up values are the table's to check
        (result,) = node.set_parameters([Parameter('high', value=11.0)])
        assert not result.successful and seen == []  # refused by the spec first
        (result,) = node.set_parameters([Parameter('mode', value='exact')])
        assert not result.successful and result.reason == 'mode exact is not available here'
        assert binder['mode'] == 'fast' and changes == []
        assert seen[-1] == ({**binder.values, 'mode': 'exact'}, {'mode': 'exact'})
        (result,) = node.set_parameters([Parameter('low', value=0.5)])
        assert result.successful, result.reason
        assert seen[-1][0]['low'] == 0.5 and seen[-1][1] == {'low': 0.5}
        assert binder['low'] == 0.5 and changes == [{'low': 0.5}]
    finally:
        node.destroy_node()
