"""scripts/compile_kernels.py: make build fills numba's cache so fresh nodes start fast."""

from __future__ import annotations

import importlib.util

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.unit


def load_script():
    spec = importlib.util.spec_from_file_location(
        'compile_kernels', REPO_ROOT / 'scripts' / 'compile_kernels.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_kernel_group_compiles_and_is_timed(capsys) -> None:
    script = load_script()
    assert script.main() == 0
    out = capsys.readouterr().out
    assert out.startswith('numba kernels compiled or loaded in ') and out.endswith(' s\n')


def test_a_failing_kernel_is_one_line_and_exit_1(capsys, monkeypatch) -> None:
    script = load_script()
    ran = []

    def broken() -> None:
        raise TypeError('cannot determine Numba type of <class object>')

    monkeypatch.setattr(script, 'KERNELS', (('the first', lambda: ran.append(1)),
                                            ('the broken one', broken),
                                            ('the last', lambda: ran.append(3))))
    assert script.main() == 1
    err = capsys.readouterr().err
    assert err == ('compile_kernels: the broken one failed: TypeError: cannot determine Numba '
                   'type of <class object>\n')
    assert ran == [1]  # stops at the failure
