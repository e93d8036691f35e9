"""Independent references the tests (and the benchmarks that time them) compare against.

Each is built from a second library, never from the wmr core it checks: skfuzzy's own Mamdani
machinery, scipy's ODE solver, networkx's grid graph.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import skfuzzy
from scipy.integrate import solve_ivp
from skfuzzy import control as skfuzzy_control

from wmr_control.fuzzy import MamdaniController
from wmr_control.rules import RuleBase
from wmr_sim.motor import armature_voltage
from wmr_sim.params import RobotParams

__all__ = ['UNIVERSE_POINTS', 'networkx_grid', 'scipy_reference', 'skfuzzy_control_system']

UNIVERSE_POINTS = 1001  # samples of every skfuzzy universe


def skfuzzy_control_system(controller: MamdaniController,
                           base: RuleBase) -> skfuzzy_control.ControlSystemSimulation:
    """The same MFs and rules as a skfuzzy ``ControlSystem``: skfuzzy's own Mamdani machinery.

    Every variable lives on a 1001-point universe; skfuzzy fuzzifies an input by
    interpolating the sampled terms, ANDs with min, clips and max-aggregates the output
    terms and takes the centroid. bench/fuzzy_bench.py times this same system.
    """
    def variable(kind, label, linguistic):
        universe = np.linspace(linguistic.low, linguistic.high, UNIVERSE_POINTS)
        made = kind(universe, label)
        for term, mf in linguistic.terms:
            made[term] = skfuzzy.trimf(universe, [mf.a, mf.b, mf.d])
        return made

    distance = variable(skfuzzy_control.Antecedent, 'distance', controller.distance)
    heading = variable(skfuzzy_control.Antecedent, 'heading', controller.heading)
    right = variable(skfuzzy_control.Consequent, 'right', controller.speed)
    left = variable(skfuzzy_control.Consequent, 'left', controller.speed)
    rules = [skfuzzy_control.Rule(heading[h] & distance[d],
                                  (right[base.right[i][j]], left[base.left[i][j]]))
             for i, h in enumerate(base.heading_terms)
             for j, d in enumerate(base.distance_terms)]
    return skfuzzy_control.ControlSystemSimulation(skfuzzy_control.ControlSystem(rules))


def scipy_reference(controller, params: RobotParams, duration: float, tolerance: float,
                    control_period: float = 0.01) -> tuple[float, float, float]:
    """Final pose of motors (eq. 3.28) + eq. 3.9 solved by scipy's solve_ivp (DOP853).

    An independent solution (also bench/sim_bench.py's baseline): ``controller`` is sampled
    every ``control_period`` and its command held, integrated period by period to
    ``tolerance`` (rtol and atol).
    """
    gain, tau = params.motor_gain, params.motor_time_constant
    radius, separation = params.wheel_radius, params.wheel_separation
    state = np.zeros(5)  # x, y, theta, omega_left, omega_right
    for k in range(round(duration / control_period)):
        t = k * control_period
        command = controller(t, tuple(state[:3]), (radius * state[3], radius * state[4]))
        volts = [armature_voltage(value, params) for value in command]

        def rhs(_t, z, volts=volts):
            v_left, v_right = radius * z[3], radius * z[4]
            speed, omega = 0.5 * (v_left + v_right), (v_right - v_left) / separation
            return [speed * math.cos(z[2]), speed * math.sin(z[2]), omega,
                    (gain * volts[0] - z[3]) / tau, (gain * volts[1] - z[4]) / tau]

        state = solve_ivp(rhs, (t, t + control_period), state, method='DOP853',
                          rtol=tolerance, atol=tolerance).y[:, -1]
    return tuple(state[:3])


def networkx_grid(blocked: np.ndarray) -> nx.Graph:
    """The 8-connected grid graph built independently: weights 1 and sqrt(2), no corner cutting."""
    height, width = blocked.shape
    graph = nx.Graph()
    for y in range(height):
        for x in range(width):
            if blocked[y, x]:
                continue
            graph.add_node((x, y))
            for dx, dy in [(1, 0), (0, 1), (1, 1), (-1, 1)]:
                nx_, ny = x + dx, y + dy
                if not (0 <= nx_ < width and 0 <= ny < height) or blocked[ny, nx_]:
                    continue
                if dx and dy and (blocked[y, nx_] or blocked[ny, x]):
                    continue
                graph.add_edge((x, y), (nx_, ny), weight=math.hypot(dx, dy))
    return graph
