"""wmr_control.laws: the registry of 15 laws and their one compute() interface."""

from __future__ import annotations

import math

import pytest

from wmr_control.gains import THESIS_GAINS, THESIS_TARGETS
from wmr_control.laws import LAW_NAMES, LAWS, UnknownLawError, make_law
from wmr_control.pid import PidGains
from wmr_control.rules import F3M, F5M, F7M, build_controller

pytestmark = pytest.mark.unit

T10, T30, T60 = THESIS_TARGETS


def test_registry_holds_the_fifteen_laws_in_table_4_6_order() -> None:
    assert LAW_NAMES == ('p', 'pi', 'pid', 'f3m', 'f5m', 'f7m', 'f3mp', 'f5mp', 'f7mp',
                         'f3mpi', 'f5mpi', 'f7mpi', 'f3mpid', 'f5mpid', 'f7mpid')
    for name, spec in LAWS.items():
        base = {'f3': F3M, 'f5': F5M, 'f7': F7M}.get(name[:2])
        assert spec.rule_base is base
        assert spec.pid_terms == (name[3:] if base else name)
    assert {spec.family for spec in LAWS.values()} == {
        'conventional', 'fuzzy', 'fp', 'fpi', 'fpid'}


def test_unknown_law_is_rejected_with_the_valid_names() -> None:
    with pytest.raises(UnknownLawError, match='valid laws are: p, pi, pid, f3m') as info:
        make_law('f9m', T10)
    assert 'f7mpid' in str(info.value)


@pytest.mark.parametrize('name', LAW_NAMES)
def test_every_law_shares_one_compute_interface(name: str) -> None:
    law = make_law(name, T30)
    command = law.compute(distance_error=10.0, heading_error=0.3, dt=0.01)
    assert max(abs(command.left), abs(command.right)) <= 6.0
    assert command.right > command.left  # goal on the left: turn counter-clockwise
    law.reset()
    assert law.compute(10.0, 0.3, 0.01) == command  # reset restores the initial state


def test_p_law_by_hand_unsaturated() -> None:
    # table 4.1, P at 10x10y: Kp = 20. d = 0.1 m, e = 0.05 rad:
    # v = 20 * 0.1 = 2, w = 20 * 0.05 = 1 -> left 1, right 3 m/s
    command = make_law('p', T10).compute(0.1, 0.05, 0.01)
    assert command.left == pytest.approx(1.0)
    assert command.right == pytest.approx(3.0)


def test_saturated_command_keeps_the_curvature() -> None:
    # P, Kp = 20: d = 14, e = 0.785 -> left 280 - 15.7, right 280 + 15.7, scaled to 6
    command = make_law('p', T10).compute(14.0, 0.785, 0.01)
    left, right = 20 * 14.0 - 20 * 0.785, 20 * 14.0 + 20 * 0.785
    assert command.right == pytest.approx(6.0)
    assert command.left / command.right == pytest.approx(left / right)


@pytest.mark.parametrize('name,base', [('f3m', F3M), ('f5m', F5M), ('f7m', F7M)])
def test_fuzzy_law_is_its_mamdani_controller(name: str, base) -> None:
    controller = build_controller(base, T60.distance_universe)
    law = make_law(name, T60)
    for distance, heading in ((60.0, 0.3), (20.0, -0.7), (1.0, 0.05)):
        assert law.compute(distance, heading, 0.01) == controller.infer(distance, heading)


def test_fp_is_fuzzy_plus_proportional_terms() -> None:
    # table 4.3, F3MP at 10x10y: Kp = 1. d = 0.5, e = 0.1 -> fuzzy + (0.5 -+ 0.1)
    fuzzy = build_controller(F3M, 14.0).infer(0.5, 0.1)
    command = make_law('f3mp', T10).compute(0.5, 0.1, 0.01)
    assert command.left == pytest.approx(fuzzy.left + 0.5 - 0.1)
    assert command.right == pytest.approx(fuzzy.right + 0.5 + 0.1)


def test_fpi_integrates_both_errors() -> None:
    # table 4.4, F3MPI at 10x10y: Kp = 1, Ki = 0.5625; two steps of dt = 0.1 s at
    # d = 0.4, e = 0.2: integral terms 0.5625 * 0.1 * 2 * (0.4, 0.2)
    law = make_law('f3mpi', T10)
    law.compute(0.4, 0.2, 0.1)
    command = law.compute(0.4, 0.2, 0.1)
    fuzzy = build_controller(F3M, 14.0).infer(0.4, 0.2)
    speed = 0.4 + 0.5625 * 0.2 * 0.4
    turn = 0.2 + 0.5625 * 0.2 * 0.2
    assert command.left == pytest.approx(fuzzy.left + speed - turn)
    assert command.right == pytest.approx(fuzzy.right + speed + turn)


def test_distance_integral_holds_while_the_wheels_saturate() -> None:
    law = make_law('pi', T10)  # Kp 20, Ki 0.0375
    for _ in range(500):
        law.compute(14.0, 0.0, 0.01)  # 280 m/s asked: saturated every step
    assert law.saturated
    # only the very first step integrated (nothing was saturated before it)
    assert law.integral_terms[0] == pytest.approx(0.0375 * 0.01 * 14.0)


def test_speed_cap_limits_only_the_common_speed() -> None:
    law = make_law('f3mpi', T10)
    free = make_law('f3mpi', T10).compute(3.0, 0.5, 0.01)
    capped = law.compute(3.0, 0.5, 0.01, speed_cap=0.0)
    assert capped.left == pytest.approx(-capped.right)  # turn in place
    assert capped.right - capped.left == pytest.approx(
        min(free.right - free.left, 12.0), rel=0.3)  # same differential (before the limit)


def test_thesis_gains_per_target_are_used() -> None:
    assert make_law('f5mpi', T30).gains == PidGains(kp=3.3, ki=0.0825)
    assert make_law('f3mpid', T10).gains == PidGains(kp=1, ki=0.1375, kd=1.15)
    # terms a law does not have are zeroed, whatever the gains say
    law = make_law('p', T10, gains=PidGains(kp=2.0, ki=5.0, kd=1.0))
    assert law.gains == PidGains(kp=2.0)
    assert make_law('f3m', T10).gains is None


def test_arbitrary_goal_uses_nearest_target_gains_and_its_own_universe() -> None:
    law = make_law('f3mpi', distance=25.0)
    assert law.gains == THESIS_GAINS['f3mpi']['30x10y']
    assert law.config.distance_universe == 25.0
    assert make_law('f3mpi', distance=5.0).gains == THESIS_GAINS['f3mpi']['10x10y']
    assert make_law('f3mpi', distance=200.0).gains == THESIS_GAINS['f3mpi']['60x20y']


@pytest.mark.parametrize('distance,heading', [(math.nan, 0.0), (-1.0, 0.0), (1.0, math.inf)])
def test_bad_errors_are_rejected(distance: float, heading: float) -> None:
    with pytest.raises(ValueError, match='must be finite'):
        make_law('f3mpi', T10).compute(distance, heading, 0.01)
