"""wmr_control.rules: the rule tables 3.1-3.6, cell by cell against the thesis's own text.

The expected values are parsed from the verbatim OCR excerpt in
test/data/thesis_control/ (not from a second hand transcription). The only
normalisation is of OCR artefacts: Cyrillic look-alike letters, 'ft' for 'Ft' and the
row label 'P' for 'Po' in table 3.4.
"""

from __future__ import annotations

import re

import pytest
from conftest import REPO_ROOT

from wmr_control.rules import F3M, F5M, F7M, RULE_BASES, RuleBase, build_controller

pytestmark = pytest.mark.unit

EXCERPT = (REPO_ROOT / 'test' / 'data' / 'thesis_control'
           / 'section_3_2_2_fuzzy_rules.txt').read_text()

_CYRILLIC = str.maketrans({'М': 'M', 'е': 'e', 'Р': 'P', 'о': 'o', 'В': 'B', 'р': 'p',
                           'Т': 'T', 'у': 'y'})
_OCR_LABELS = {'ft': 'Ft', 'P': 'Po'}

# the six tables in the order they are printed, with the wheel each one is for
PRINTED_TABLES = [('3.1', F3M, 'right'), ('3.2', F3M, 'left'), ('3.3', F5M, 'right'),
                  ('3.4', F5M, 'left'), ('3.5', F7M, 'right'), ('3.6', F7M, 'left')]


def _label(text: str) -> str:
    text = text.strip().translate(_CYRILLIC)
    return _OCR_LABELS.get(text, text)


def _parse_tables(text: str) -> list[tuple[list[str], list[str], list[list[str]]]]:
    """Every rule table in the excerpt: (column labels, row labels, cells)."""
    lines = text.splitlines()
    tables = []
    for number, line in enumerate(lines):
        tokens = [_label(token) for token in line.split()]
        for base in (F3M, F5M, F7M):
            columns = list(base.distance_terms)
            if tokens[-len(columns):] != columns:
                continue
            rows, cells = [], []
            for row_line in lines[number + 1:number + 1 + len(base.heading_terms)]:
                fields = [_label(field) for field in row_line.split('\t') if field.strip()]
                rows.append(fields[-len(columns) - 1])
                cells.append(fields[-len(columns):])
            tables.append((columns, rows, cells))
    return tables


PARSED = _parse_tables(EXCERPT)


def test_excerpt_holds_six_tables() -> None:
    assert len(PARSED) == 6


@pytest.mark.parametrize('index', range(6), ids=[number for number, _, _ in PRINTED_TABLES])
def test_table_matches_thesis_cell_by_cell(index: int) -> None:
    number, base, wheel = PRINTED_TABLES[index]
    columns, rows, cells = PARSED[index]
    assert rows == list(base.heading_terms), f'table {number} row labels'
    assert columns == list(base.distance_terms), f'table {number} column labels'
    table = getattr(base, wheel)
    mismatches = [(row, column, table[i][j], cells[i][j])
                  for i, row in enumerate(rows) for j, column in enumerate(columns)
                  if table[i][j] != cells[i][j]]
    assert mismatches == [], f'table {number}: (row, column, wmr, thesis)'
    assert sum(len(row) for row in table) == len(rows) * len(columns)


# --------------------------------------------------------------------------- rule lists

_RULE = re.compile(
    r'Rule (\d+): IF [^()]*\((\w+)\) and [^()]*\((\w+)\)\s+then\s+the velocity of the right'
    r' motor is [^()]*\((\w+)\)[^()]*?the velocity of the left motor is [^()]*\((\w+)\)')


def _rule_lists() -> dict[str, list[tuple[int, str, str, str, str]]]:
    """The numbered rule lists, split where the numbering restarts at 1."""
    lists: list[list[tuple[int, str, str, str, str]]] = []
    for match in _RULE.finditer(EXCERPT):
        number = int(match.group(1))
        if number == 1:
            lists.append([])
        lists[-1].append((number, *(_label(group) for group in match.groups()[1:])))
    return dict(zip(('F3M', 'F5M', 'F7M'), lists))


RULE_LISTS = _rule_lists()

# Where the printed rule lists differ from the tables (docs/thesis-notes.md). Rule n is
# the table cell at row (n - 1) // columns, column (n - 1) % columns: the lists run
# through the tables row by row. (rule, field, list says, table says)
LIST_VS_TABLE = {
    'F3M': {(3, 'distance', 'Ze', 'Zo')},
    'F5M': {(9, 'distance', 'Mi', 'Nr'), (9, 'right', 'Sw', 'Vs'), (9, 'left', 'Me', 'Sw')},
    'F7M': {
        (1, 'distance', 'Vbp', 'Vbfr'),
        (4, 'distance', 'Fr', 'Mi'), (4, 'right', 'Sw', 'Vs1'), (4, 'left', 'Vf1', 'Ft'),
        (6, 'left', 'Sw', 'Me'),
        (7, 'distance', 'Ze', 'Zo'),
        (11, 'distance', 'Fr', 'Mi'), (11, 'right', 'Sw', 'Vs1'),
        (14, 'distance', 'Ze', 'Zo'),
        (27, 'left', 'Vs1', 'Sw'),
        (30, 'distance', 'Vbfr', 'Vfr'),
        (33, 'distance', 'Ne', 'Nr'),
        (37, 'distance', 'Vf', 'Vfr'),
        (42, 'distance', 'Ze', 'Zo'),
        (48, 'left', 'Vs2', 'Vs1'),
    },
}
# 'Vbf' is the lists' abbreviation of the tables' 'Vbfr' (Very Big Far): not a disagreement
_ABBREVIATIONS = {'Vbf': 'Vbfr'}


@pytest.mark.parametrize('name', ['F3M', 'F5M', 'F7M'])
def test_rule_lists_differ_from_tables_only_where_documented(name: str) -> None:
    base: RuleBase = RULE_BASES[name]
    rules = RULE_LISTS[name]
    columns = len(base.distance_terms)
    assert [rule[0] for rule in rules] == list(range(1, len(base.heading_terms) * columns + 1))
    found = set()
    for number, heading, distance, right, left in rules:
        row, column = divmod(number - 1, columns)
        expected = {'heading': base.heading_terms[row], 'distance': base.distance_terms[column],
                    'right': base.right[row][column], 'left': base.left[row][column]}
        listed = {'heading': heading, 'distance': _ABBREVIATIONS.get(distance, distance),
                  'right': right, 'left': left}
        for field, value in listed.items():
            if value != expected[field]:
                found.add((number, field, value, expected[field]))
    assert found == LIST_VS_TABLE[name]


def test_positive_heading_error_turns_counter_clockwise_in_every_base() -> None:
    """NOTES: a positive heading error makes the right wheel faster (all three bases)."""
    for base in RULE_BASES.values():
        controller = build_controller(base, distance_max=14.0)
        for distance in (0.5, 7.0, 13.5):
            speeds = controller.infer(distance, 1.0)
            assert speeds.right > speeds.left, (base.name, distance)


def test_rule_base_consequent_lookup() -> None:
    assert F3M.consequent('right', 'Po', 'Zo') == 'Ft'
    assert F3M.consequent('left', 'Po', 'Zo') == 'Sw'
    assert F7M.consequent('left', 'Vbp', 'Vfr') == 'Ft'  # a non-monotonic row, kept as printed
