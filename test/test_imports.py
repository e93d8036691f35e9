"""Imports point one way: cores import no rclpy and no node, no module circles, no private names.

The static checks read every module's source (imports inside functions included, so a lazy
import cannot hide a circle or an rclpy dependency) and build the import graph of the wmr
packages. The runtime check imports every core in a fresh interpreter with rclpy blocked.

wmr_planner's cores are checked by the runtime test at the end (PLANNER_CORES); its import
circles are being removed by its own rewrite (issue 15, task P), after which it joins PACKAGES
here.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

PACKAGES = ('wmr_common', 'wmr_sim', 'wmr_control')


def _module_name(package: str, path: Path) -> str:
    parts = list(path.relative_to(REPO_ROOT / 'src' / package).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


def _is_package(module: str) -> bool:
    package = module.split('.')[0]
    return (REPO_ROOT / 'src' / package / Path(*module.split('.')) / '__init__.py').is_file()


def _imports(module: str, tree: ast.AST) -> set[tuple[str, str | None]]:
    """(module imported, name imported from it or None) for every import in the tree."""
    found: set[tuple[str, str | None]] = set()
    package_parts = module.split('.') if _is_package(module) else module.split('.')[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update((alias.name, None) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_parts[:len(package_parts) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            found.update((target, alias.name) for alias in node.names)
    return found


def _graph() -> dict[str, dict[str, set[str | None]]]:
    """module -> {imported module -> names imported from it} for every module of PACKAGES."""
    sources = {}
    for package in PACKAGES:
        for path in sorted((REPO_ROOT / 'src' / package / package).rglob('*.py')):
            sources[_module_name(package, path)] = ast.parse(path.read_text(), str(path))
    graph: dict[str, dict[str, set[str | None]]] = {}
    for module, tree in sources.items():
        edges: dict[str, set[str | None]] = {}
        for target, name in _imports(module, tree):
            submodule = f'{target}.{name}' if name else None
            if submodule in sources:  # `from package import module`
                edges.setdefault(submodule, set()).add(None)
            else:
                edges.setdefault(target, set()).add(name)
        graph[module] = edges
    return graph


GRAPH = _graph()


def _is_adapter(module: str) -> bool:
    """A module allowed to import rclpy: a node, or a ros_/bag_ros adapter."""
    leaf = module.rsplit('.', 1)[-1]
    return leaf.endswith('_node') or leaf.startswith('ros_') or leaf == 'bag_ros'


CORES = sorted(module for module in GRAPH if not _is_adapter(module))
ADAPTERS = sorted(module for module in GRAPH if _is_adapter(module))


def _wmr_edges(module: str) -> set[str]:
    return {target for target in GRAPH[module] if target in GRAPH}


def _closure(module: str) -> set[str]:
    seen, todo = set(), [module]
    while todo:
        current = todo.pop()
        for target in _wmr_edges(current) - seen:
            seen.add(target)
            todo.append(target)
    return seen


@pytest.mark.unit
def test_the_graph_covers_every_package() -> None:
    assert {module.split('.')[0] for module in GRAPH} == set(PACKAGES)
    assert {'wmr_sim.motor_timing', 'wmr_sim.robot_timing', 'wmr_control.step_scheduler',
            'wmr_common.parameters', 'wmr_sim.parameters', 'wmr_control.parameters'} <= set(CORES)
    assert {'wmr_sim.motor_node', 'wmr_control.controller_node', 'wmr_common.ros_node',
            'wmr_common.ros_parameters', 'wmr_sim.bag_ros'} <= set(ADAPTERS)


@pytest.mark.unit
@pytest.mark.parametrize('module', CORES)
def test_a_core_imports_no_rclpy_and_no_adapter_even_lazily(module: str) -> None:
    reached = _closure(module) | {module}
    adapters = sorted(reached & set(ADAPTERS))
    assert not adapters, f'{module} reaches the adapters {adapters}'
    with_rclpy = sorted(m for m in reached if any(t.split('.')[0] == 'rclpy' for t in GRAPH[m]))
    assert not with_rclpy, f'{module} reaches rclpy through {with_rclpy}'


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for target in sorted(_wmr_edges(module)):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == module:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for module in sorted(GRAPH):
        if module not in index:
            visit(module)
    return components


@pytest.mark.unit
def test_no_import_circles() -> None:
    assert _cycles() == []


@pytest.mark.unit
def test_the_circle_check_finds_a_circle() -> None:
    GRAPH['wmr_sim.params'].setdefault('wmr_sim.batch', set()).add(None)  # batch imports params
    try:
        assert any({'wmr_sim.batch', 'wmr_sim.params'} <= set(cycle) for cycle in _cycles())
    finally:
        GRAPH['wmr_sim.params'].pop('wmr_sim.batch')


@pytest.mark.unit
def test_no_module_imports_another_modules_private_names() -> None:
    private = sorted(f'{module}: {target}.{name}' for module, edges in GRAPH.items()
                     for target, names in edges.items() if target in GRAPH
                     for name in names if name and name.startswith('_'))
    assert private == []


@pytest.mark.slow
def test_every_core_imports_with_rclpy_unavailable() -> None:
    code = ("import sys\nsys.modules['rclpy'] = None\n"
            + ''.join(f'import {module}\n' for module in CORES)
            + "assert sys.modules['rclpy'] is None\nprint('ok')\n")
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == 'ok'


PLANNER_CORES = ['wmr_planner.grid', 'wmr_planner.maps', 'wmr_planner.astar', 'wmr_planner.aco',
                 'wmr_planner.aco_thesis', 'wmr_planner.smoothing', 'wmr_planner.planning',
                 'wmr_planner.config', 'wmr_planner.errors', 'wmr_planner.result',
                 'wmr_planner.thesis_tables', 'wmr_planner.lru']


@pytest.mark.slow
def test_planner_cores_import_without_rclpy() -> None:
    code = ("import sys\nsys.modules['rclpy'] = None\n"
            + ''.join(f'import {name}\n' for name in PLANNER_CORES)
            + "assert sys.modules['rclpy'] is None\n")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def _test_module_imports(source: str) -> list[str]:
    """The test_* modules a test source imports, lazily or not."""
    found = []
    for node in ast.walk(ast.parse(source)):
        names = ([alias.name for alias in node.names] if isinstance(node, ast.Import) else
                 [node.module or ''] if isinstance(node, ast.ImportFrom) and not node.level
                 else [])
        found += [name for name in names if name.split('.')[0].startswith('test_')]
    return found


@pytest.mark.unit
def test_no_test_module_imports_another_test_module() -> None:
    """Helpers shared by test modules live in test/support (conftest's docstring)."""
    assert _test_module_imports('def f():\n    from test_mission import assert_reached\n'
                                'import test_planning as p\n') == ['test_planning', 'test_mission']
    paths = sorted((REPO_ROOT / 'test').rglob('*.py'))
    assert len(paths) > 90
    found = {f'{path.relative_to(REPO_ROOT)}: {name}' for path in paths
             for name in _test_module_imports(path.read_text())}
    assert found == set()
