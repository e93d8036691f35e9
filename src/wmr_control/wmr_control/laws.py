"""The thesis's 15 go-to-goal control laws behind one ``compute`` call (sections 3.2, 4.1).

Every law maps (distance error [m], heading error [rad], dt [s]) to (left, right)
wheel rim speeds [m/s]. A law is data: an optional fuzzy rule base plus an optional
set of PID terms,

    wheels = limit(fuzzy(d, e) + pid_terms(d, e))

- ``fuzzy(d, e)`` is the Mamdani controller of F3M/F5M/F7M (tables 3.1-3.6); it
  gives both wheel speeds directly;
- ``pid_terms`` are two PID channels with the same gains (the thesis lists one gain
  set per law and target): the distance channel adds a common speed
  ``v = PID(d)`` to both wheels, the heading channel a differential ``w = PID(e)``
  (right + w, left - w), so a positive heading error (goal on the left) turns the
  robot counter-clockwise, as the rule tables do;
- ``limit`` scales both wheels by one factor so neither exceeds the 6 m/s limit,
  which keeps the curvature the law asked for (wmr_control.wheels).

The conventional laws P, PI, PID (fig. 3.8) have no fuzzy part; F3M/F5M/F7M no PID
part; the hybrids FP, FPI, FPID (figs. 3.20-3.25, block diagrams missing from the
text) add the PID terms to the fuzzy output. docs/thesis-notes.md says why.

Anti-windup: the distance channel holds its integral while the wheel limiter is
saturating or a speed cap is holding the forward speed down (the error is a distance,
always >= 0, so integrating could only push further into saturation); the heading
channel holds its integral while a speed cap below the limit is in force (the robot is
then turning on the spot: the integral would wind up and steer it off the next segment
afterwards); both integral terms are bounded by +-max_wheel_speed. Neither channel's
output is clipped on its own: only the final wheel limiter acts, so the ratio of the
two channels (the curvature) survives.

    law = make_law('f3mpi', THESIS_TARGETS[0])
    left, right = law.compute(distance_error=12.0, heading_error=0.3, dt=0.01)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from wmr_control.fuzzy import MamdaniController
from wmr_control.gains import THESIS_GAINS, ThesisTarget, nearest_thesis_target
from wmr_control.membership import MembershipFunctions
from wmr_control.pid import Pid, PidGains
from wmr_control.rules import F3M, F5M, F7M, HEADING_LIMIT, RuleBase, build_controller
from wmr_control.wheels import WheelSpeedLimiter, WheelSpeeds
from wmr_sim.params import THESIS_ROBOT

__all__ = [
    'LawSpec',
    'LawConfig',
    'ControlLaw',
    'LAWS',
    'LAW_NAMES',
    'UnknownLawError',
    'make_law',
    'law_config_for',
]


@dataclass(frozen=True)
class LawSpec:
    """What a law is made of: a rule base (or none) and which PID terms (or none)."""

    name: str
    rule_base: RuleBase | None
    pid_terms: str  # '', 'p', 'pi' or 'pid'
    family: str     # 'conventional', 'fuzzy', 'fp', 'fpi' or 'fpid'

    @property
    def uses_pid(self) -> bool:
        return bool(self.pid_terms)


def _registry() -> dict[str, LawSpec]:
    # conventional: section 3.2.1, fig. 3.8, eq. 3.29, table 4.1
    laws = [LawSpec(terms, None, terms, 'conventional') for terms in ('p', 'pi', 'pid')]
    # fuzzy: section 3.2.2, tables 3.1-3.6, table 4.2
    laws += [LawSpec(base.name.lower(), base, '', 'fuzzy') for base in (F3M, F5M, F7M)]
    # hybrids: sections 3.2.3.1-3.2.3.3, tables 4.3-4.5
    for terms, family in (('p', 'fp'), ('pi', 'fpi'), ('pid', 'fpid')):
        for base in (F3M, F5M, F7M):
            laws.append(LawSpec(f'{base.name.lower()}{terms}', base, terms, family))
    return {law.name: law for law in laws}


# the 15 laws, by name (table 4.6 order)
LAWS: dict[str, LawSpec] = _registry()
LAW_NAMES: tuple[str, ...] = tuple(LAWS)


class UnknownLawError(KeyError):
    """A law name that is not one of the 15."""

    def __init__(self, name: object) -> None:
        self.name = name
        super().__init__(f'unknown control law {name!r}; valid laws are: {", ".join(LAW_NAMES)}')

    def __str__(self) -> str:
        return self.args[0]


def law_spec(name: str) -> LawSpec:
    try:
        return LAWS[name]
    except (KeyError, TypeError):
        raise UnknownLawError(name) from None


@dataclass(frozen=True)
class LawConfig:
    """The numbers a law needs besides its structure."""

    distance_universe: float  # [m] top of the fuzzy distance universe
    gains: PidGains | None = None  # PID gains; None for the pure fuzzy laws
    heading_universe: float = HEADING_LIMIT  # [rad] fuzzy heading universe is +-this
    max_wheel_speed: float = THESIS_ROBOT.max_wheel_speed  # [m/s] output, limit (fig. 3.14)
    # fuzzy terms; None: evenly spaced (wmr's default, the thesis's figures are missing)
    membership: MembershipFunctions | None = None

    def __post_init__(self) -> None:
        for name in ('distance_universe', 'heading_universe', 'max_wheel_speed'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')


def _only_terms(gains: PidGains, terms: str) -> PidGains:
    """The gains with the terms the law does not have set to zero."""
    return replace(gains, ki=gains.ki if 'i' in terms else 0.0,
                   kd=gains.kd if 'd' in terms[1:] else 0.0)


class ControlLaw:
    """One instance of a law: its fuzzy controller and PID state; ``compute`` per step."""

    def __init__(self, spec: LawSpec, config: LawConfig) -> None:
        if spec.uses_pid and config.gains is None:
            raise ValueError(f'law {spec.name} needs PID gains')
        self.spec = spec
        self.config = config
        self.name = spec.name
        self._fuzzy: MamdaniController | None = None
        if spec.rule_base is not None:
            self._fuzzy = build_controller(
                spec.rule_base, config.distance_universe,
                heading_universe=(-config.heading_universe, config.heading_universe),
                speed_universe=(0.0, config.max_wheel_speed),
                membership=config.membership)
        self.gains = _only_terms(config.gains, spec.pid_terms) if spec.uses_pid else None
        limit = config.max_wheel_speed
        self._distance_pid = Pid(self.gains, integral_limit=limit) if self.gains else None
        self._heading_pid = (Pid(self.gains, integral_limit=limit,
                                 error_period=2.0 * math.pi) if self.gains else None)
        self._limiter = WheelSpeedLimiter(limit)
        self._held = False  # the last command was limited: hold the distance integral

    def reset(self) -> None:
        """Forget the PID state (integrals, derivative filters)."""
        for pid in (self._distance_pid, self._heading_pid):
            if pid is not None:
                pid.reset()
        self._limiter.saturated = False
        self._held = False

    @property
    def integral_terms(self) -> tuple[float, float]:
        """(distance, heading) integral terms [m/s] (zero for laws without I)."""
        if self._distance_pid is None or self._heading_pid is None:
            return 0.0, 0.0
        return self._distance_pid.integral, self._heading_pid.integral

    @property
    def saturated(self) -> bool:
        """Whether the last command had to be scaled down to the wheel speed limit."""
        return self._limiter.saturated

    def compute(self, distance_error: float, heading_error: float, dt: float, *,
                speed_cap: float | None = None) -> WheelSpeeds:
        """Wheel speed command [m/s] for this step.

        Args:
            distance_error: distance to the goal [m], >= 0.
            heading_error: bearing of the goal minus the heading [rad], in [-pi, pi].
            dt: time since the previous call [s] (the PID step).
            speed_cap: optional limit [m/s] on the common (forward) speed, applied
                before the wheel limiter; the waypoint follower uses it at corners.
        """
        if not (math.isfinite(distance_error) and distance_error >= 0.0):
            raise ValueError(f'distance_error must be finite and >= 0, got {distance_error}')
        if not math.isfinite(heading_error):
            raise ValueError(f'heading_error must be finite, got {heading_error}')
        left = right = 0.0
        if self._fuzzy is not None:
            left, right = self._fuzzy.infer(distance_error, heading_error)
        if self._distance_pid is not None and self._heading_pid is not None:
            speed = self._distance_pid.update(distance_error, dt, hold_integral=self._held)
            governed = speed_cap is not None and speed_cap < self.config.max_wheel_speed
            turn = self._heading_pid.update(heading_error, dt, hold_integral=governed)
            left += speed - turn
            right += speed + turn
        capped = False
        if speed_cap is not None:
            common, differential = 0.5 * (left + right), 0.5 * (right - left)
            capped = abs(common) > speed_cap
            common = min(max(common, -speed_cap), speed_cap)
            left, right = common - differential, common + differential
        command = self._limiter.limit(left, right)
        self._held = capped or self._limiter.saturated
        return command


def law_config_for(name: str, target: ThesisTarget, *,
                   distance_universe: float | None = None,
                   gains: PidGains | None = None,
                   heading_universe: float = LawConfig.heading_universe,
                   max_wheel_speed: float = LawConfig.max_wheel_speed,
                   membership: MembershipFunctions | None = None) -> LawConfig:
    """The thesis's configuration of law ``name`` for one of its targets.

    ``distance_universe`` and ``gains`` override the thesis's values (table 4.x gains,
    the target's 14/32/63 m universe); ``membership`` the evenly spaced fuzzy terms
    (ignored by the conventional laws).
    """
    spec = law_spec(name)
    if gains is None and spec.uses_pid:
        gains = THESIS_GAINS[name][target.name]
    return LawConfig(
        distance_universe=target.distance_universe if distance_universe is None
        else distance_universe,
        gains=gains if spec.uses_pid else None,
        heading_universe=heading_universe, max_wheel_speed=max_wheel_speed,
        membership=membership if spec.rule_base is not None else None)


def make_law(name: str, target: ThesisTarget | None = None, *,
             distance: float | None = None, **overrides) -> ControlLaw:
    """A ready law by name.

    Either give a thesis ``target`` (its gains and universe), or the initial
    ``distance`` [m] to an arbitrary goal: the gains are then those of the thesis
    target nearest in distance and the distance universe is ``distance`` itself
    (the thesis sets it to the initial distance to the goal). ``overrides`` go to
    ``law_config_for`` (distance_universe, gains, heading_universe, max_wheel_speed,
    membership).
    """
    spec = law_spec(name)
    if target is None:
        if distance is None:
            raise ValueError('make_law needs a thesis target or the initial distance to the goal')
        target = nearest_thesis_target(distance)
        overrides.setdefault('distance_universe', distance)
    return ControlLaw(spec, law_config_for(name, target, **overrides))


if __name__ == '__main__':
    from wmr_control.gains import THESIS_TARGETS

    for law_name in LAW_NAMES:
        law = make_law(law_name, THESIS_TARGETS[1])
        command = law.compute(distance_error=31.6, heading_error=0.32, dt=0.01)
        print(f'{law_name:7s} ({law.spec.family:12s}) at 31.6 m, 0.32 rad: '
              f'left {command.left:5.2f} m/s, right {command.right:5.2f} m/s')
