"""wmr_control.fuzzy: the Mamdani engine against scikit-fuzzy and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import skfuzzy

from wmr_control.fuzzy import (
    LinguisticVariable,
    MamdaniController,
    Trapezoid,
    evenly_spaced,
    triangle,
)
from wmr_control.rules import F3M, F5M, F7M, RuleBase, build_controller

from support.references import UNIVERSE_POINTS, skfuzzy_control_system

pytestmark = pytest.mark.unit

SAMPLES = 1000


def _skfuzzy_mamdani(controller: MamdaniController, base: RuleBase, distance: np.ndarray,
                     heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same MFs and rules through skfuzzy's own membership, aggregation and defuzz.

    Inputs are fuzzified with ``skfuzzy.trimf`` on the sample arrays; each output lives on
    a 1001-point universe; the centroid is ``skfuzzy.defuzz(..., 'centroid')``.
    """
    speed = controller.speed
    universe = np.linspace(speed.low, speed.high, UNIVERSE_POINTS)
    output_mf = {label: skfuzzy.trimf(universe, [mf.a, mf.b, mf.d]) for label, mf in speed.terms}
    mu_distance = {label: skfuzzy.trimf(distance, [mf.a, mf.b, mf.d])
                   for label, mf in controller.distance.terms}
    mu_heading = {label: skfuzzy.trimf(heading, [mf.a, mf.b, mf.d])
                  for label, mf in controller.heading.terms}
    crisp = {}
    for wheel, table in (('right', base.right), ('left', base.left)):
        aggregate = np.zeros((len(distance), UNIVERSE_POINTS))
        for i, heading_term in enumerate(base.heading_terms):
            for j, distance_term in enumerate(base.distance_terms):
                strength = np.fmin(mu_heading[heading_term], mu_distance[distance_term])
                clipped = np.fmin(strength[:, None], output_mf[table[i][j]][None, :])
                aggregate = np.fmax(aggregate, clipped)
        crisp[wheel] = np.array([skfuzzy.defuzz(universe, row, 'centroid')
                                 for row in aggregate])
    return crisp['left'], crisp['right']


@pytest.mark.parametrize('base,distance_max,seed', [(F3M, 14.0, 1), (F5M, 32.0, 2),
                                                    (F7M, 63.0, 3)],
                         ids=['F3M', 'F5M', 'F7M'])
@pytest.mark.filterwarnings('ignore:Passing more than 2 positional arguments:DeprecationWarning')
def test_engine_equals_skfuzzy_control_system_with_array_inputs(
        base: RuleBase, distance_max: float, seed: int) -> None:
    """1,000 random inputs through skfuzzy's ControlSystemSimulation in one array call.

    The inputs are random points of the 1001-point input universes: there skfuzzy's
    sampled terms are exact. Between them skfuzzy interpolates linearly, which cuts the
    peaks of F7M's terms (peaks at sixths of the universe, not on the grid) by up to
    0.3 %, a skfuzzy discretisation error of up to 2e-3 m/s; the test below covers
    arbitrary inputs with skfuzzy's exact ``trimf``.
    """
    controller = build_controller(base, distance_max)
    rng = np.random.default_rng(seed)
    distance = np.linspace(0.0, distance_max, UNIVERSE_POINTS)[
        rng.integers(0, UNIVERSE_POINTS, SAMPLES)]
    heading = np.linspace(-1.0, 1.0, UNIVERSE_POINTS)[rng.integers(0, UNIVERSE_POINTS, SAMPLES)]
    simulation = skfuzzy_control_system(controller, base)
    simulation.input['distance'] = distance
    simulation.input['heading'] = heading
    simulation.compute()
    left, right = controller.infer_batch(distance, heading)
    assert np.max(np.abs(left - simulation.output['left'])) < 1e-3
    assert np.max(np.abs(right - simulation.output['right'])) < 1e-3


@pytest.mark.parametrize('base,distance_max,seed', [(F3M, 14.0, 1), (F5M, 32.0, 2),
                                                    (F7M, 63.0, 3)],
                         ids=['F3M', 'F5M', 'F7M'])
def test_engine_equals_skfuzzy_on_random_inputs(base: RuleBase, distance_max: float,
                                                seed: int) -> None:
    """1,000 arbitrary inputs, fuzzified with skfuzzy's trimf on the input arrays."""
    controller = build_controller(base, distance_max)
    rng = np.random.default_rng(seed)
    distance = rng.uniform(0.0, distance_max, SAMPLES)
    heading = rng.uniform(-1.0, 1.0, SAMPLES)
    left, right = controller.infer_batch(distance, heading)
    expected_left, expected_right = _skfuzzy_mamdani(controller, base, distance, heading)
    assert np.max(np.abs(left - expected_left)) < 1e-3
    assert np.max(np.abs(right - expected_right)) < 1e-3


def test_single_sample_equals_batch() -> None:
    controller = build_controller(F7M, 32.0)
    rng = np.random.default_rng(7)
    distance, heading = rng.uniform(0, 32, 50), rng.uniform(-1, 1, 50)
    left, right = controller.infer_batch(distance, heading)
    for k in range(50):
        speeds = controller.infer(distance[k], heading[k])
        assert (speeds.left, speeds.right) == (left[k], right[k])


@pytest.mark.parametrize('distance,expected', [(0.0, 1.0), (7.0, 3.0), (14.0, 5.0)])
def test_one_fully_fired_term_gives_its_triangle_centroid(distance: float,
                                                          expected: float) -> None:
    # heading 0 is Ze alone; distance 0/7/14 is Zo/Mi/Fr alone: one rule fires with
    # strength 1 and concludes Sw/Me/Ft for both wheels (tables 3.1, 3.2). The centroid
    # of the triangle (a, b, c) is (a + b + c) / 3: (0+0+3)/3, (0+3+6)/3, (3+6+6)/3.
    speeds = build_controller(F3M, 14.0).infer(distance, 0.0)
    assert speeds.left == pytest.approx(expected, abs=1e-12)
    assert speeds.right == pytest.approx(expected, abs=1e-12)


def test_clipped_aggregate_centroid_by_hand() -> None:
    # d = 3.5 m: Zo 0.5, Mi 0.5; heading 0: Ze 1. Rules (Ze, Zo) -> Sw at 0.5 and
    # (Ze, Mi) -> Me at 0.5 for both wheels. Aggregate: 0.5 on [0, 4.5] except the Sw/Me
    # crossing dip at x = 1.5 where both are 0.5 (no dip: clip level equals the crossing),
    # then Me's falling edge from 0.5 at x = 4.5 to 0 at x = 6.
    # area = 0.5 * 4.5 + 0.5 * 0.5 * 1.5 = 2.625
    # moment = 0.5 * 4.5**2 / 2 + 0.5 * 1.5 * 0.5 * (4.5 + 1.5 / 3) = 5.0625 + 1.875
    speeds = build_controller(F3M, 14.0).infer(3.5, 0.0)
    assert speeds.left == pytest.approx((5.0625 + 1.875) / 2.625, abs=1e-12)


def test_inputs_outside_the_universe_are_clamped() -> None:
    controller = build_controller(F5M, 14.0)
    assert controller.infer(100.0, 3.0) == controller.infer(14.0, 1.0)
    assert controller.infer(-1.0, -3.0) == controller.infer(0.0, -1.0)


def test_worked_example_of_section_3_2_2_1() -> None:
    """Distance 1.81, heading -0.495: the thesis reports right 2.63, left 3.06 m/s.

    With evenly spaced triangles four rules fire (not the thesis's two) and the result is
    right 2.362, left 2.750 m/s (docs/thesis-notes.md); skfuzzy agrees to 1e-5.
    """
    controller = build_controller(F3M, 14.0)
    speeds = controller.infer(1.81, -0.495)
    left, right = _skfuzzy_mamdani(controller, F3M, np.array([1.81]), np.array([-0.495]))
    assert speeds.right == pytest.approx(right[0], abs=1e-5)
    assert speeds.left == pytest.approx(left[0], abs=1e-5)
    assert speeds.left > speeds.right  # negative heading error: turn clockwise, as reported
    assert (round(speeds.right, 3), round(speeds.left, 3)) == (2.362, 2.75)


def test_membership_functions_match_skfuzzy() -> None:
    x = np.linspace(-2.0, 8.0, 2001)
    for abcd in ((0.0, 0.0, 0.0, 3.0), (0.0, 3.0, 3.0, 6.0), (1.0, 2.0, 4.0, 5.0),
                 (3.0, 6.0, 6.0, 6.0)):
        mf = Trapezoid(*abcd)
        assert np.allclose(mf(x), skfuzzy.trapmf(x, list(abcd)), atol=1e-12)


def test_evenly_spaced_terms_form_a_partition() -> None:
    variable = evenly_spaced('distance_error', ['Zo', 'Vnz', 'Nr', 'Mi', 'Fr', 'Vfr', 'Vbfr'],
                             0.0, 63.0, 'm')
    x = np.linspace(0.0, 63.0, 1001)
    total = np.sum([mf(x) for _, mf in variable.terms], axis=0)
    assert np.allclose(total, 1.0)
    assert [mf.b for _, mf in variable.terms] == pytest.approx(np.linspace(0, 63, 7))


def test_engine_with_trapezoids_equals_skfuzzy() -> None:
    """Shoulders and flat tops: the exact centroid handles them too."""
    distance = LinguisticVariable('d', 'm', 0.0, 10.0, (
        ('Zo', Trapezoid(0.0, 0.0, 1.0, 4.0)), ('Fr', Trapezoid(2.0, 6.0, 10.0, 10.0))))
    heading = LinguisticVariable('e', 'rad', -1.0, 1.0, (
        ('Ne', Trapezoid(-1.0, -1.0, -0.3, 0.2)), ('Po', Trapezoid(-0.2, 0.4, 1.0, 1.0))))
    speed = LinguisticVariable('v', 'm/s', 0.0, 6.0, (
        ('Sw', Trapezoid(0.0, 0.0, 1.0, 3.5)), ('Me', triangle(1.5, 3.0, 4.0)),
        ('Ft', Trapezoid(2.5, 5.0, 6.0, 6.0))))
    right = [['Me', 'Sw'], ['Ft', 'Me']]  # rows Ne, Po; columns Zo, Fr
    left = [['Ft', 'Me'], ['Sw', 'Sw']]
    controller = MamdaniController(distance, heading, speed, right=right, left=left)
    rng = np.random.default_rng(11)
    d, e = rng.uniform(0, 10, 300), rng.uniform(-1, 1, 300)
    got_left, got_right = controller.infer_batch(d, e)
    universe = np.linspace(0.0, 6.0, UNIVERSE_POINTS)
    for wheel, table, got in (('right', right, got_right), ('left', left, got_left)):
        aggregate = np.zeros((300, UNIVERSE_POINTS))
        for i, (_, hmf) in enumerate(heading.terms):
            for j, (_, dmf) in enumerate(distance.terms):
                w = np.fmin(skfuzzy.trapmf(e, list(hmf.breakpoints)),
                            skfuzzy.trapmf(d, list(dmf.breakpoints)))
                out = skfuzzy.trapmf(universe, list(speed.term(table[i][j]).breakpoints))
                aggregate = np.fmax(aggregate, np.fmin(w[:, None], out[None, :]))
        expected = np.array([skfuzzy.defuzz(universe, row, 'centroid') for row in aggregate])
        assert np.max(np.abs(got - expected)) < 1e-3, wheel


def test_bad_inputs_are_rejected_with_a_reason() -> None:
    controller = build_controller(F3M, 14.0)
    with pytest.raises(ValueError, match='finite'):
        controller.infer(math.nan, 0.0)
    with pytest.raises(ValueError, match='finite'):
        controller.infer_batch(np.array([1.0, math.inf]), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match='differ in size'):
        controller.infer_batch(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match='a <= b <= c <= d'):
        Trapezoid(1.0, 0.0, 2.0, 3.0)
    with pytest.raises(KeyError, match='has no term'):
        MamdaniController(controller.distance, controller.heading, controller.speed,
                          right=[['Xx'] * 3] * 3, left=[['Sw'] * 3] * 3)
    with pytest.raises(ValueError, match='3 x 3'):
        MamdaniController(controller.distance, controller.heading, controller.speed,
                          right=[['Sw'] * 3] * 2, left=[['Sw'] * 3] * 3)


def test_uncovered_input_universe_is_rejected() -> None:
    gap = LinguisticVariable('d', 'm', 0.0, 10.0, (('Zo', triangle(0.0, 0.0, 4.0)),
                                                   ('Fr', triangle(6.0, 10.0, 10.0))))
    controller = build_controller(F3M, 14.0)
    with pytest.raises(ValueError, match='no term covers'):
        MamdaniController(gap, controller.heading, controller.speed,
                          right=[['Sw'] * 2] * 3, left=[['Sw'] * 2] * 3)
