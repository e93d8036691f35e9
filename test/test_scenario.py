"""wmr_sim.scenario: the dynamic-obstacle file format, its refusals and its time queries.

Expected positions are worked out by hand in the comments (linear interpolation between path
points, held outside them).
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from wmr_sim.scenario import (
    MAX_PATH_POINTS,
    ScenarioError,
    dump_scenario,
    load_scenario,
    parse_scenario,
)

# the example of issue 12
EXAMPLE = textwrap.dedent("""\
    obstacles:
      - radius: 1.0          # [m]
        appear: 1.5          # [s] optional, default 0: not there before
        vanish: 30.0         # [s] optional, default never: gone from then on
        path: [[0.0, 12.0, 9.0]]                         # [t, x, y]: one point = static
      - radius: 0.5
        path: [[0.0, 8.0, 14.0], [2.0, 8.0, 14.0], [16.0, 15.0, 8.0]]
    """)


def write(tmp_path: Path, text: str, name: str = 'scenario.yaml') -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def example(tmp_path):
    return load_scenario(write(tmp_path, EXAMPLE))


@pytest.mark.unit
def test_the_issue_example_loads_with_its_defaults(example):
    assert len(example) == 2
    first, second = example.obstacles
    assert (first.radius, first.appear, first.vanish) == (1.0, 1.5, 30.0)
    assert (second.radius, second.appear, second.vanish) == (0.5, 0.0, math.inf)
    np.testing.assert_array_equal(second.path, [[0, 8, 14], [2, 8, 14], [16, 15, 8]])


@pytest.mark.unit
def test_centres_interpolate_and_hold(example):
    # second obstacle: held at (8, 14) until t = 2, then (7, -6) m over 14 s to (15, 8)
    cases = {
        0.0: (8.0, 14.0),
        1.0: (8.0, 14.0),  # standing still from t = 0 to 2
        2.0: (8.0, 14.0),
        9.0: (8.0 + 7.0 * 0.5, 14.0 - 6.0 * 0.5),  # half way: 7 of 14 s
        12.5: (8.0 + 7.0 * 0.75, 14.0 - 6.0 * 0.75),  # 10.5 of 14 s
        16.0: (15.0, 8.0),
        100.0: (15.0, 8.0),  # held after the last point
    }
    for t, expected in cases.items():
        centres = example.centres(t)
        assert centres.shape == (2, 2)
        np.testing.assert_allclose(centres[0], (12.0, 9.0), atol=1e-12)  # static
        np.testing.assert_allclose(centres[1], expected, atol=1e-12)
    # vectorised over times: (m, n, 2), the same values
    times = np.array(list(cases))
    np.testing.assert_allclose(example.centres(times)[:, 1], list(cases.values()), atol=1e-12)


@pytest.mark.unit
def test_a_path_that_starts_late_is_held_at_its_first_point(tmp_path):
    scenario = load_scenario(write(tmp_path, 'obstacles:\n  - radius: 0.2\n'
                                             '    path: [[5, 1, 1], [7, 3, 1]]\n'))
    np.testing.assert_allclose(scenario.centres(0.0), [[1.0, 1.0]])
    np.testing.assert_allclose(scenario.centres(6.0), [[2.0, 1.0]])
    np.testing.assert_allclose(scenario.obstacles[0].centre(6.5), (2.5, 1.0))


@pytest.mark.unit
def test_live_from_appear_until_vanish(example):
    assert list(example.live(0.0)) == [False, True]
    assert list(example.live(1.4999)) == [False, True]
    assert list(example.live(1.5)) == [True, True]  # appear is inclusive
    assert list(example.live(29.999)) == [True, True]
    assert list(example.live(30.0)) == [False, True]  # gone from vanish on
    assert example.live(np.array([0.0, 2.0, 31.0])).tolist() == [[False, True], [True, True],
                                                                  [False, True]]
    np.testing.assert_allclose(example.live_discs(9.0), [[12.0, 9.0, 1.0], [11.5, 11.0, 0.5]])
    np.testing.assert_allclose(example.live_discs(40.0), [[15.0, 8.0, 0.5]])
    assert example.live_indices(1.0).tolist() == [1]


@pytest.mark.unit
def test_track_covers_the_live_interval(tmp_path):
    scenario = load_scenario(write(tmp_path, textwrap.dedent("""\
        obstacles:
          - radius: 0.3
            appear: 1.0
            vanish: 10.0
            path: [[0, 0, 0], [4, 4, 0], [8, 4, 4]]
          - radius: 0.3
            appear: 2.0
            path: [[0, 1, 1]]
        """)))
    # appears at t=1 at (1, 0) (a quarter of the first leg), turns at t=4, stops at t=8 and
    # is held at (4, 4) until it vanishes at t=10
    np.testing.assert_allclose(scenario.track(0),
                               [[1, 1, 0], [4, 4, 0], [8, 4, 4], [10, 4, 4]])
    np.testing.assert_allclose(scenario.track(0, end=6.0), [[1, 1, 0], [4, 4, 0], [6, 4, 2]])
    assert scenario.track(0, end=0.5).shape == (0, 3)  # ends before it appears
    np.testing.assert_allclose(scenario.track(1), [[2, 1, 1]])  # static, never vanishes


@pytest.mark.unit
def test_max_speed(tmp_path):
    scenario = load_scenario(write(tmp_path, textwrap.dedent("""\
        obstacles:
          - radius: 0.3
            path: [[0, 0, 0], [2, 3, 4], [3, 3, 4.5]]
          - radius: 0.3
            path: [[0, 5, 5]]
        """)))
    # legs: 5 m in 2 s (2.5 m/s), 0.5 m in 1 s (0.5 m/s); the second is static
    assert scenario.obstacles[0].max_speed == pytest.approx(2.5)
    assert scenario.obstacles[1].max_speed == 0.0
    assert scenario.max_speed == pytest.approx(2.5)


@pytest.mark.unit
def test_an_empty_list_is_a_scenario_without_obstacles(tmp_path):
    for text in ('obstacles: []\n', 'obstacles:\n'):
        scenario = load_scenario(write(tmp_path, text))
        assert len(scenario) == 0 and scenario.max_speed == 0.0
        assert scenario.centres(3.0).shape == (0, 2)
        assert scenario.live_discs(3.0).shape == (0, 3)


@pytest.mark.unit
def test_dump_reads_back_to_the_same_scenario(example, tmp_path):
    text = dump_scenario(example, header='written by a test\nsecond line')
    assert text.startswith('# written by a test\n# second line\n')
    again = load_scenario(write(tmp_path, text, 'again.yaml'))
    for a, b in zip(example.obstacles, again.obstacles, strict=True):
        assert (a.radius, a.appear, a.vanish) == (b.radius, b.appear, b.vanish)
        np.testing.assert_array_equal(a.path, b.path)
    assert '- [0.0, 8.0, 14.0]' in text  # one path point per line


ENTRY = 'obstacles:\n  - radius: 0.5\n    path: [[0, 1, 1]]\n'


@pytest.mark.parametrize('text,match', [
    # the file as a whole
    ('', r"the file is empty"),
    ('- radius: 1\n', r"must be a mapping with an 'obstacles' list, got list"),
    ('42\n', r"must be a mapping with an 'obstacles' list, got int"),
    ('obstacle: []\n', r"unknown key\(s\) 'obstacle'; a scenario has only 'obstacles'"),
    (ENTRY + 'walls: []\n', r"unknown key\(s\) 'walls'"),
    ('obstacles: {radius: 1}\n', r"obstacles: must be a list, got dict"),
    ('obstacles: [\n', r'is not valid YAML at line 2'),
    # one entry
    ('obstacles:\n  - [0, 1, 1]\n', r'obstacles\[0\]: an obstacle must be a mapping'),
    (ENTRY + '  - radius: 0.5\n    path: [[0, 1, 1]]\n    speed: 2\n',
     r"obstacles\[1\]: unknown key\(s\) 'speed'"),
    ('obstacles:\n  - path: [[0, 1, 1]]\n', r"obstacles\[0\]: 'radius' is missing"),
    ('obstacles:\n  - radius: 1\n', r"obstacles\[0\]: 'path' is missing"),
    ('obstacles:\n  - radius: -1.0\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be > 0 m, got -1.0'),
    ('obstacles:\n  - radius: 0\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be > 0 m, got 0.0'),
    ('obstacles:\n  - radius: .nan\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be finite, got nan'),
    ('obstacles:\n  - radius: .inf\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be finite, got inf'),
    ('obstacles:\n  - radius: "0.5"\n    path: [[0, 1, 1]]\n',
     r"obstacles\[0\]: radius must be a number, got '0.5'"),
    ('obstacles:\n  - radius: true\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be a number, got True'),
    ('obstacles:\n  - radius: 1' + '0' * 400 + '\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: radius must be finite'),
    ('obstacles:\n  - radius: 1\n    appear: -2\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: appear must be >= 0 s \(sim time\), got -2.0'),
    ('obstacles:\n  - radius: 1\n    appear: 5\n    vanish: 5\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: vanish \(5.0 s\) must be after appear \(5.0 s\)'),
    ('obstacles:\n  - radius: 1\n    appear: 5\n    vanish: 3\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: vanish \(3.0 s\) must be after appear \(5.0 s\)'),
    ('obstacles:\n  - radius: 1\n    vanish: .inf\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: vanish must be finite; leave it out for never'),
    ('obstacles:\n  - radius: 1\n    vanish: .nan\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: vanish must be finite, got nan'),
    ('obstacles:\n  - radius: 1\n    appear: null\n    path: [[0, 1, 1]]\n',
     r'obstacles\[0\]: appear must be a number, got None'),
    # its path
    ('obstacles:\n  - radius: 1\n    path: []\n',
     r'obstacles\[0\]: path is empty: give at least one \[t, x, y\] point'),
    ('obstacles:\n  - radius: 1\n    path: [0, 1, 1]\n',
     r'obstacles\[0\].path\[0\]: a path point must be \[t, x, y\], got 0'),
    ('obstacles:\n  - radius: 1\n    path: {t: 0}\n',
     r'obstacles\[0\]: path must be a list of \[t, x, y\] points'),
    ('obstacles:\n  - radius: 1\n    path: [[0, 1]]\n',
     r'obstacles\[0\].path\[0\]: a path point must be \[t, x, y\], got \[0, 1\]'),
    ('obstacles:\n  - radius: 1\n    path: [[0, 1, 1], [1, 1, x]]\n',
     r"obstacles\[0\].path\[1\]: y must be a number, got 'x'"),
    ('obstacles:\n  - radius: 1\n    path: [[0, 1, 1], [1, .nan, 1]]\n',
     r'obstacles\[0\].path\[1\]: x must be finite, got nan'),
    ('obstacles:\n  - radius: 1\n    path: [[-1, 1, 1]]\n',
     r'obstacles\[0\].path\[0\]: t must be >= 0 s \(sim time\), got -1.0'),
    (ENTRY + '  - radius: 1\n    path: [[0, 1, 1], [2, 2, 2], [2, 3, 3]]\n',
     r'obstacles\[1\].path\[2\]: times must be strictly increasing, got t=2.0 after t=2.0'),
    ('obstacles:\n  - radius: 1\n    path: [[3, 1, 1], [1, 2, 2]]\n',
     r'obstacles\[0\].path\[1\]: times must be strictly increasing, got t=1.0 after t=3.0'),
])
@pytest.mark.unit
def test_bad_files_are_refused_naming_file_entry_and_reason(tmp_path, text, match):
    path = write(tmp_path, text, 'bad.yaml')
    with pytest.raises(ScenarioError, match=rf"scenario '{path}'") as raised:
        load_scenario(path)
    assert raised.match(match)


@pytest.mark.unit
def test_files_that_cannot_be_read_are_refused(tmp_path):
    missing = tmp_path / 'missing.yaml'
    with pytest.raises(ScenarioError, match=rf"scenario '{missing}': the file does not exist"):
        load_scenario(missing)
    with pytest.raises(ScenarioError, match=rf"scenario '{tmp_path}': is a directory"):
        load_scenario(tmp_path)
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'obstacles: [\xff\xfe]\n')
    with pytest.raises(ScenarioError, match=r"binary.yaml': is not UTF-8 text"):
        load_scenario(binary)


@pytest.mark.unit
def test_oversized_files_are_refused_unread(tmp_path):
    path = write(tmp_path, ENTRY + '#' * 200 + '\n')
    with pytest.raises(ScenarioError, match=r"the file is 2\d\d bytes; at most 100 are read"):
        load_scenario(path, max_bytes=100)
    assert len(load_scenario(path)) == 1  # within the default limit


@pytest.mark.unit
def test_aliases_cannot_multiply_the_work(tmp_path):
    # one path of 1000 points named 300 times is 300 000 points from a small file
    points = ', '.join(f'[{t}, 0, 0]' for t in range(1000))
    text = 'obstacles:\n' + ''.join(
        f'  - {{radius: 1, path: {"&p [" + points + "]" if i == 0 else "*p"}}}\n'
        for i in range(300))
    with pytest.raises(ScenarioError, match=rf'more than {MAX_PATH_POINTS} path points'):
        load_scenario(write(tmp_path, text))


@pytest.mark.unit
def test_deep_nesting_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r'nested too deeply|not valid YAML'):
        load_scenario(write(tmp_path, 'obstacles: ' + '[' * 20000 + ']' * 20000 + '\n'))


@pytest.mark.unit
def test_documents_parse_without_a_file():
    scenario = parse_scenario({'obstacles': [{'radius': 2, 'path': [[0, 1, 2]]}]}, 'inline')
    assert scenario.source == 'inline' and scenario.obstacles[0].radius == 2.0
    with pytest.raises(ScenarioError, match=r"scenario 'inline': obstacles\[0\]: radius"):
        parse_scenario({'obstacles': [{'radius': -2, 'path': [[0, 1, 2]]}]}, 'inline')


@pytest.mark.unit
def test_queries_refuse_times_that_are_not_finite(example):
    with pytest.raises(ValueError, match='times must be finite'):
        example.centres(math.nan)


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None\nimport wmr_sim.scenario\n"
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
