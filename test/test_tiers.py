"""The test tiers are enforced: a unit test cannot start a process, every test has one tier.

Each case runs a small test file through pytest in this process (``pytester``), with this
directory's conftest.py, and checks the outcome pytest reports.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

HERE = Path(__file__).resolve().parent


@pytest.fixture
def tiered(pytester: pytest.Pytester) -> pytest.Pytester:
    """A pytester directory with the project's conftest, pytest.ini markers and support."""
    shutil.copy(HERE / 'conftest.py', pytester.path / 'conftest.py')
    shutil.copytree(HERE / 'support', pytester.path / 'support')
    shutil.copy(HERE.parent / 'pytest.ini', pytester.path / 'pytest.ini')
    (pytester.path / 'pytest.ini').write_text(
        (pytester.path / 'pytest.ini').read_text().replace('testpaths = test\n', ''))
    return pytester


def test_a_unit_test_that_starts_a_process_fails(tiered) -> None:
    tiered.makepyfile(test_spawn='''
        import os, subprocess, sys
        import pytest

        @pytest.mark.unit
        def test_runs_an_interpreter():
            subprocess.run([sys.executable, '-c', 'pass'])

        @pytest.mark.unit
        def test_swallows_the_refusal():
            try:
                os.system('true')
            except Exception:
                pass

        @pytest.mark.unit
        def test_starts_nothing():
            assert sum(range(4)) == 6
    ''')
    result = tiered.runpytest_inprocess('-p', 'no:cacheprovider')
    result.assert_outcomes(passed=1, failed=2)
    result.stdout.fnmatch_lines(['*is marked unit but started a process (subprocess._fork_exec)*',
                                 '*is marked unit but started processes (os.system)*'])


def test_every_test_needs_exactly_one_tier(tiered) -> None:
    tiered.makepyfile(test_untiered='''
        import pytest

        def test_nothing():
            pass

        @pytest.mark.unit
        @pytest.mark.slow
        def test_two():
            pass
    ''')
    result = tiered.runpytest_inprocess('-p', 'no:cacheprovider')
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(['*test_nothing: no tier*', "*test_two: *'slow', 'unit'*"])


def test_the_graph_fixture_is_for_graph_tests(tiered) -> None:
    tiered.makepyfile(test_fixture='''
        import pytest

        @pytest.mark.unit
        def test_graph_in_a_unit_test(graph):
            pass
    ''')
    result = tiered.runpytest_inprocess('-p', 'no:cacheprovider')
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(['*uses the graph fixture but is marked unit, not graph*'])


def test_an_unknown_marker_is_an_error(tiered) -> None:
    tiered.makepyfile(test_typo='''
        import pytest

        @pytest.mark.unti
        def test_typo():
            pass
    ''')
    result = tiered.runpytest_inprocess('-p', 'no:cacheprovider')
    assert result.ret != pytest.ExitCode.OK
    result.stdout.fnmatch_lines(["*'unti' not found in `markers` configuration option*"])


def test_a_failed_graph_or_slow_test_runs_once_more_and_a_unit_test_never(tiered) -> None:
    """Each test counts its calls in a file: the slow one fails its first call and passes the
    rerun; the graph-marked one fails twice and fails the run; the unit one is not rerun."""
    tiered.makepyfile(test_reruns='''
        from pathlib import Path
        import pytest

        def calls(name):
            path = Path(name)
            count = int(path.read_text()) + 1 if path.exists() else 1
            path.write_text(str(count))
            return count

        @pytest.mark.slow
        def test_slow_fails_once():
            assert calls('slow') > 1

        @pytest.mark.graph
        def test_graph_fails_always():
            calls('graph')
            assert False

        @pytest.mark.unit
        def test_unit_fails_once():
            assert calls('unit') > 1
    ''')
    result = tiered.runpytest_inprocess('-p', 'no:cacheprovider')
    result.assert_outcomes(passed=1, failed=2)
    assert result.parseoutcomes()['rerun'] == 2
    assert [(tiered.path / name).read_text() for name in ('slow', 'graph', 'unit')] == \
        ['2', '2', '1']
