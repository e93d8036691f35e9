"""The thesis fit (wmr_control.thesis_fit, tune.py --fit-thesis).

Truth: the worked example as docs/thesis-notes.md reports it for evenly spaced terms (right
2.362, left 2.750 m/s, four rules; skfuzzy agrees in test_fuzzy.py), the reproduction's F3M
reach times, and scikit-fuzzy for a fitted triangle set.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import skfuzzy

from wmr_control.evaluation import run_goal
from wmr_control.gains import THESIS_TARGETS
from wmr_control.membership import MembershipFunctions
from wmr_control.rules import F3M, build_controller
from wmr_control.thesis_fit import (
    CRUISE_NEEDED,
    WORKED_EXAMPLE,
    TriangleSpace,
    assess,
    cruise_speed,
    even_triangles,
    worked_example,
)
from wmr_control.waypoints import FollowerConfig

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'scripts'))
import tune  # noqa: E402  (scripts/tune.py)


def test_evenly_spaced_triangles_give_the_documented_worked_example():
    right, left, fired = worked_example(even_triangles())
    assert right == pytest.approx(2.362, abs=5e-4) and left == pytest.approx(2.750, abs=5e-4)
    assert fired == 4


def test_assess_reports_the_reproductions_f3m_times():
    out = assess(even_triangles().to_dict())
    config = FollowerConfig(distance_universe=THESIS_TARGETS[0].distance_universe)
    direct = run_goal('f3m', THESIS_TARGETS[0].goal, follower_config=config)
    assert out['reach_times'][0] == pytest.approx(direct.metrics.reach_time, abs=1e-9)
    # 30x10y takes 11.4 s here, 6.3 s in the thesis: far from a match
    assert out['relative_time_errors'][1] > 0.5 and not out['match']
    assert out['speed_error'] == pytest.approx(3.06 - 2.750, abs=1e-3)


def test_triangle_space_round_trip_keeps_label_order():
    space = TriangleSpace()
    assert space.dimension == 25
    start = even_triangles()
    assert space.decode(space.encode(start)) == start
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(space.low, space.high)
        m = space.decode(x)
        assert m.distance[0][1] == 0.0 and m.heading[1][1] == 0.5  # Zo and Ze stay at zero
        for rows in (m.distance, m.heading, m.speed):
            peaks = [row[1] for row in rows]
            assert peaks == sorted(peaks)
            assert all(row[0] < row[1] < row[3] for row in rows)


def test_fit_thesis_small_budget_closes_in_on_the_worked_example(tmp_path):
    """Stage 1 gets far closer than evenly spaced terms (0.31 m/s off) while cruising as fast
    as table 4.6 needs; skfuzzy confirms the set's worked example."""
    out = tmp_path / 'fit.json'
    assert tune.main(['--fit-thesis', '--trials', '16', '--population', '8', '--seed', '0',
                      '--workers', '0', '--no-progress', '--json', str(out)]) == 0
    report = json.loads(out.read_text())
    stage1 = report['example_only']['assessment']
    assert abs(stage1['right'] - 2.63) <= 0.1 and abs(stage1['left'] - 3.06) <= 0.1
    membership = MembershipFunctions.from_dict(report['example_only']['membership'])
    assert cruise_speed(membership) >= CRUISE_NEEDED - 0.05 > cruise_speed(even_triangles())
    controller = build_controller(F3M, 14.0, membership=membership)
    universe = np.linspace(0.0, 6.0, 12001)
    d, e = np.array([WORKED_EXAMPLE['distance']]), np.array([WORKED_EXAMPLE['heading']])

    def trap(values, term):
        return skfuzzy.trapmf(values, list(term.breakpoints))
    mu_d = {label: trap(d, t) for label, t in controller.distance.terms}
    mu_h = {label: trap(e, t) for label, t in controller.heading.terms}
    out_mf = {label: trap(universe, t) for label, t in controller.speed.terms}
    for wheel, table in (('right', F3M.right), ('left', F3M.left)):
        aggregate = np.zeros_like(universe)
        for i, h in enumerate(F3M.heading_terms):
            for j, dist in enumerate(F3M.distance_terms):
                strength = float(np.fmin(mu_h[h], mu_d[dist])[0])
                aggregate = np.fmax(aggregate, np.fmin(strength, out_mf[table[i][j]]))
        assert skfuzzy.defuzz(universe, aggregate, 'centroid') == pytest.approx(
            stage1[wheel], abs=2e-3)
    combined = report['combined']['assessment']
    assert combined['loss'] <= stage1['loss'] + 1e-12
    assert report['evaluations'][1] == 16
    assert all(math.isfinite(v) for v in combined['relative_time_errors'])
