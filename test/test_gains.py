"""wmr_control.gains: tables 4.1-4.6 against the thesis's own text (verbatim OCR excerpt).

Tables 4.2-4.6 are parsed and compared cell by cell. Table 4.1 and the F7MPI row of
table 4.4 are garbled in the OCR; for them the test checks the reconstruction that
docs/thesis-notes.md documents, cell by cell, against the garbled text and the prose.
"""

from __future__ import annotations

import re

import pytest
from conftest import REPO_ROOT

from wmr_control.gains import (
    THESIS_GAINS,
    THESIS_REACH_TIMES,
    THESIS_TARGETS,
    nearest_thesis_target,
)
from wmr_control.laws import LAW_NAMES
from wmr_control.pid import PidGains

pytestmark = pytest.mark.unit

EXCERPT = (REPO_ROOT / 'test' / 'data' / 'thesis_control'
           / 'section_4_1_controller_results.txt').read_text()
LINES = EXCERPT.splitlines()
TARGETS = [target.name for target in THESIS_TARGETS]
_CYRILLIC = str.maketrans({'Р': 'P', 'К': 'K', 'р': 'p'})


def _fields(line: str) -> list[str]:
    return [field.strip().translate(_CYRILLIC) for field in line.split('\t') if field.strip()]


def _block(caption: str) -> list[list[str]]:
    """The tab-separated rows printed just before the caption ``Table 4.x ... Performance``."""
    pattern = re.compile(re.escape(caption) + r'\s*:?\s*Performance')
    end = next(k for k, line in enumerate(LINES) if pattern.match(line))
    start = end - 1
    while start > 0 and (LINES[start - 1].count('\t') or not LINES[start - 1].strip()):
        start -= 1
    return [_fields(line) for line in LINES[start:end] if '\t' in line]


def _seconds(text: str) -> float:
    return float(text.rstrip('s'))


def _gains(cells: list[str]) -> PidGains:
    values = dict(re.findall(r'(K[pid])=([0-9.]+)', ' '.join(cells)))
    return PidGains(kp=float(values['Kp']), ki=float(values.get('Ki', 0.0)),
                    kd=float(values.get('Kd', 0.0)))


def test_table_4_6_reach_times_cell_by_cell() -> None:
    rows = {row[0].lower(): row[1:4] for row in _block('Table 4.6')
            if len(row) == 4 and all(re.fullmatch(r'[0-9.]+s', cell) for cell in row[1:])}
    assert list(rows) == list(LAW_NAMES)
    for law, cells in rows.items():
        assert THESIS_REACH_TIMES[law] == tuple(_seconds(cell) for cell in cells), law


def test_table_4_2_fuzzy_reach_times() -> None:
    for row in _block('Table 4.2'):
        if row[0].startswith('F'):
            assert THESIS_REACH_TIMES[row[0].lower()] == tuple(map(_seconds, row[1:4]))


def test_table_4_3_fp_gains_cell_by_cell() -> None:
    rows = _block('Table 4.3')
    laws = [k for k, row in enumerate(rows) if row[0].startswith('F')]
    for k in laws:
        law = rows[k][0].lower()
        gains = rows[k + 1]
        assert THESIS_REACH_TIMES[law] == tuple(map(_seconds, rows[k][1:4]))
        for target, cell in zip(TARGETS, gains):
            assert THESIS_GAINS[law][target] == _gains([cell]), (law, target)


def test_table_4_4_fpi_gains_cell_by_cell() -> None:
    rows = {row[0].lower(): row[1:] for row in _block('Table 4.4') if row[0].startswith('F')}
    for law in ('f3mpi', 'f5mpi'):
        for target, cell in zip(TARGETS, rows[law]):
            time, gains = cell.split(' ', 1)
            assert THESIS_GAINS[law][target] == _gains([gains]), (law, target)
            assert THESIS_REACH_TIMES[law][TARGETS.index(target)] == _seconds(time)
    # the scrambled F7MPI row: "5.7s 5.9s Kp=0.8,Ki=0.3 Kp=1,Ki=0.5625 | 11.12s ..."
    # read in OCR order: first gains at 10x10y, second at 30x10y (docs/thesis-notes.md)
    scrambled, last = rows['f7mpi']
    times = re.findall(r'([0-9.]+)s', scrambled)
    first, second = re.findall(r'Kp=[0-9.]+,Ki=[0-9.]+', scrambled)
    assert THESIS_REACH_TIMES['f7mpi'][:2] == tuple(map(float, times))
    assert THESIS_GAINS['f7mpi']['10x10y'] == _gains([first])
    assert THESIS_GAINS['f7mpi']['30x10y'] == _gains([second])
    assert THESIS_GAINS['f7mpi']['60x20y'] == _gains([last])
    # and the prose gives the same three times
    assert 'F7MPI) with 5.7s, 5.9s and 11.12s' in EXCERPT


def test_table_4_5_fpid_gains_cell_by_cell() -> None:
    rows = _block('Table 4.5')
    for k, row in enumerate(rows):
        if not row[0].startswith('F'):
            continue
        law = row[0].lower()
        assert THESIS_REACH_TIMES[law] == tuple(map(_seconds, row[1:4]))
        for j, target in enumerate(TARGETS):
            assert THESIS_GAINS[law][target] == _gains([rows[k + 1][j], rows[k + 2][j]]), \
                (law, target)


def test_table_4_1_reconstruction_of_the_garbled_cells() -> None:
    """The OCR merged the 30x10y and 60x20y columns; what survives must be what we use."""
    rows = _block('Table 4.1')
    p_gains, pi_gains, pid_gains, kd_row = rows[3], rows[5], rows[7], rows[8]
    # P: "Kp=20 | Kp=20 Kp=30": 10x10y, then the merged 30x10y and 60x20y cell
    assert [g.kp for g in THESIS_GAINS['p'].values()] == [
        float(v) for v in re.findall(r'Kp=([0-9.]+)', ' '.join(p_gains))]
    # PI: one gain set per surviving cell, the merged cell's value used for both targets
    first, merged = (_gains([cell]) for cell in pi_gains)
    assert list(THESIS_GAINS['pi'].values()) == [first, merged, merged]
    # PID: "Kp=20,Ki=0.0375 | Kp=30,Ki=0.0375" and "Kd=0.009" three times
    first, merged = (_gains([cell, kd]) for cell, kd in zip(pid_gains, kd_row))
    assert list(THESIS_GAINS['pid'].values()) == [first, merged, merged]
    # times: the table keeps 10x10y and 60x20y, the prose gives all three
    for law in ('p', 'pi', 'pid'):
        assert THESIS_REACH_TIMES[law][0::2] == tuple(
            _seconds(cell) for cell in rows[[3, 5, 7][('p', 'pi', 'pid').index(law)] - 1][1:3])
    assert ('5.6s, 7.8s and 14.7s for target of 10x 10y,30x10y and 60x20y respectively, as '
            'compared to proportional integral (PI) 5.6s, 8.9s and 16.5s and proportional (P) '
            'with 5.7s, 9.4s and 18.2s') in EXCERPT


def test_every_law_has_gains_for_every_target() -> None:
    for law in LAW_NAMES:
        if law in ('f3m', 'f5m', 'f7m'):
            assert law not in THESIS_GAINS
        else:
            assert set(THESIS_GAINS[law]) == set(TARGETS)


@pytest.mark.parametrize('distance,name', [(0.0, '10x10y'), (14.0, '10x10y'),
                                           (21.0, '10x10y'), (22.0, '30x10y'),
                                           (44.0, '30x10y'), (45.0, '60x20y'),
                                           (1e4, '60x20y')])
def test_nearest_thesis_target_by_distance_ratio(distance: float, name: str) -> None:
    # boundaries at the geometric means: sqrt(14.14 * 31.62) = 21.1, sqrt(31.62 * 63.25) = 44.7
    assert nearest_thesis_target(distance).name == name


def test_target_distances_and_universes() -> None:
    assert [round(t.distance, 2) for t in THESIS_TARGETS] == [14.14, 31.62, 63.25]
    assert [t.distance_universe for t in THESIS_TARGETS] == [14.0, 32.0, 63.0]
