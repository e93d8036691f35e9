"""wmr_common.parameters: specs check values exactly, tables check the whole set, docs render.

The node tables themselves (wmr_sim.parameters, wmr_control.parameters) are checked in
test_parameter_docs.py and by the nodes' tests.
"""

from __future__ import annotations

import math

import pytest

from wmr_common.parameters import ParameterSpec, ParameterTable, format_number, markdown_table

pytestmark = pytest.mark.unit


def test_the_kind_is_the_type_of_the_default() -> None:
    kinds = [ParameterSpec('a', True, '').kind, ParameterSpec('b', 3, '').kind,
             ParameterSpec('c', 0.5, '', low=0.0, high=1.0).kind, ParameterSpec('d', 'x', '').kind,
             ParameterSpec('e', (), '').kind, ParameterSpec('f', ('/a',), '').kind]
    assert kinds == ['bool', 'integer', 'double', 'string', 'string_array', 'string_array']
    assert ParameterSpec('e', (), '').unset and not ParameterSpec('f', ('/a',), '').unset


@pytest.mark.parametrize('value,reason', [
    (1.0, None), (0.0, None), (0.5, None),
    (1.000001, 'rate must be in [0, 1] Hz, got 1.000001'),  # rclpy's 1e-6 tolerance: refused
    (-1e-300, 'rate must be in [0, 1] Hz, got -1e-300'),
    (math.nan, 'rate must be in [0, 1] Hz, got nan'),
    (math.inf, 'rate must be in [0, 1] Hz, got inf'),
    (1, 'rate must be a double, got 1'),  # exact types, as rclpy's
    (True, 'rate must be a double, got True'),
    ('0.5', "rate must be a double, got '0.5'"),
])
def test_a_double_is_checked_exactly(value, reason) -> None:
    spec = ParameterSpec('rate', 0.5, 'how often', 'Hz', 0.0, 1.0)
    assert spec.check(value) == reason


def test_integers_open_bounds_and_choices() -> None:
    count = ParameterSpec('count', 5, '', low=0, high=30)
    assert count.check(30) is None and count.check(31) == 'count must be in [0, 30], got 31'
    assert count.check(5.0) == 'count must be an integer, got 5.0'
    assert count.check(False) == 'count must be an integer, got False'
    rho = ParameterSpec('rho', 0.2, '', low=0.0, high=1.0, open_low=True, open_high=True)
    assert rho.check(0.0) == 'rho must be in (0, 1), got 0.0' and rho.check(1e-9) is None
    law = ParameterSpec('law', 'p', '', choices=('p', 'pi'))
    assert law.check('pi') is None and law.check('f9m') == "law 'f9m' is not one of: p, pi"
    topics = ParameterSpec('topics', (), '')
    assert topics.check(['/a', '/b']) is None and topics.check(None) is None
    assert topics.check([1]) == 'topics must be a list of strings, got (1,)'


@pytest.mark.parametrize('arguments,match', [
    (dict(name='x', default=0.5, description=''), 'a double parameter needs a range'),
    (dict(name='x', default=2.0, description='', low=0.0, high=1.0), 'the default is invalid'),
    (dict(name='x', default=1, description='', low=2, high=1), 'low 2 is above high 1'),
    (dict(name='x', default='a', description='', low=0, high=1), 'only numbers have a range'),
    (dict(name='x', default=1, description='', choices=('1',)), 'only strings have choices'),
    (dict(name='x', default=None, description=''), 'no parameter kind'),
])
def test_inconsistent_specs_are_refused(arguments, match) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        ParameterSpec(**arguments)


def _ordered(values) -> None:
    if values['low'] >= values['high']:
        raise ValueError(f"low ({values['low']}) must be below high ({values['high']})")


TABLE = ParameterTable('node', (
    ParameterSpec('low', 0.0, 'lower', 'm', -10.0, 10.0),
    ParameterSpec('high', 1.0, 'upper', 'm', -10.0, 10.0, read_only=True),
), validate=_ordered)


def test_a_table_checks_each_value_then_the_combination() -> None:
    assert TABLE.names == ('low', 'high') and 'low' in TABLE and 'other' not in TABLE
    assert TABLE.check(TABLE.defaults()) is None
    assert TABLE.check({'low': 20.0, 'high': 1.0}) == 'low must be in [-10, 10] m, got 20.0'
    assert TABLE.check({'low': 2.0, 'high': 1.0}) == 'low (2.0) must be below high (1.0)'
    current = TABLE.defaults()
    assert TABLE.check_changes(current, {'low': 0.5}) is None
    assert TABLE.check_changes(current, {'low': 1.5}) == 'low (1.5) must be below high (1.0)'
    assert TABLE.check_changes(current, {'use_sim_time': True}) is None  # not the table's
    with pytest.raises(KeyError, match="node has no parameter 'other'"):
        TABLE['other']


def test_a_name_may_appear_once_per_table() -> None:
    spec = ParameterSpec('a', 1, '')
    with pytest.raises(ValueError, match=r"declared twice: \['a'\]"):
        ParameterTable('node', (spec, spec))


@pytest.mark.parametrize('value,text', [
    (10.0, '10'), (0.001, '0.001'), (1e-9, '1e-9'), (1e6, '1e6'), (1e8, '1e8'), (-1e6, '-1e6'),
    (1.7e308, '1.7e308'), (0.0001, '1e-4'), (0.0, '0'), (-2.5, '-2.5'),
    (2**31 - 1, '2147483647'), (math.inf, '.inf'), (-math.inf, '-.inf'), (0.00125, '0.00125'),
    (True, 'true'),
])
def test_numbers_are_written_as_people_write_them(value, text) -> None:
    assert format_number(value) == text


def test_markdown_table_merges_identical_specs_of_several_nodes() -> None:
    shared = ParameterSpec('radius', 0.1, 'wheel radius', 'm', 1e-4, 10.0, read_only=True)
    rate = ParameterSpec('rate', 2.0, 'how often', 'Hz', 0.0, 1e6)
    first = ParameterTable('motor', (ParameterSpec('side', '', 'which | wheel'), shared))
    second = ParameterTable('robot', (shared, ParameterSpec('topics', (), 'to record'), rate))
    text = markdown_table([first, second], ('parameter', 'node', 'type', 'default', 'unit',
                                           'range', 'read-only', 'meaning'))
    assert text == (
        '| parameter | node | type | default | unit | range | read-only | meaning |\n'
        '| --- | --- | --- | --- | --- | --- | --- | --- |\n'
        '| `side` | motor | string | `""` | — |  |  | which \\| wheel |\n'
        '| `radius` | motor, robot | double | 0.1 | m | [1e-4, 10] | yes | wheel radius |\n'
        '| `topics` | robot | string_array | empty | — |  |  | to record |\n'
        '| `rate` | robot | double | 2.0 | Hz | [0, 1e6] |  | how often |\n')
    with pytest.raises(ValueError, match='unknown columns'):
        markdown_table([first], ('parameter', 'colour'))
