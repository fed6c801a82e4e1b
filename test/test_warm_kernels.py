"""Every compiled kernel that Python code calls is compiled (or loaded) by the nodes' warm-up.

A kernel first called mid-run compiles there: seconds on a cold cache (the coarse route's sparse
search 3.3 s, the windowed 3-D distance update 2.8 s), while the vehicle moves and its inputs pile
up.  The kernels are found in the source, not listed: every ``@njit`` function that a plain Python
function (or a module's top level) calls, resolved through the calling module's names; kernels only
other kernels call are compiled inside their callers.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('uv_common', 'uv_control', 'uv_planning', 'uv_sim')
#: A 3-D scene with hills and solids: the simulator's warm-up compiles its kernels on the scene's own
#: obstacles (what a scene lacks, its kernels never run).
SCENE_3D = ROOT / 'config' / 'scenes' / 'long' / 'seabed_transit_3d.yaml'


def _is_jit(fn: ast.FunctionDef) -> bool:
    for dec in fn.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, 'id', '')
        if name in ('njit', 'jit'):
            return True
    return False


def _python_calls(tree: ast.Module) -> set[tuple[str, ...]]:
    """Called names outside ``@njit`` bodies: ('name',) or ('module_alias', 'attr')."""
    calls: set[tuple[str, ...]] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) and _is_jit(child):
                continue
            if isinstance(child, ast.Call):
                f = child.func
                if isinstance(f, ast.Name):
                    calls.add((f.id,))
                elif isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
                    calls.add((f.value.id, f.attr))
            visit(child)

    visit(tree)
    return calls


def python_called_kernels() -> dict[str, object]:
    """'module.kernel' → the dispatcher, for every kernel some package module calls from Python."""
    from numba.core.registry import CPUDispatcher
    found: dict[str, object] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob('*.py')):
            name = '.'.join(path.relative_to(ROOT).with_suffix('').parts)
            if name.endswith('_node') or '.tools.' in name:      # rclpy nodes, tools: they call the modules
                continue
            calls = _python_calls(ast.parse(path.read_text()))
            if not calls:
                continue
            mod = importlib.import_module(name)
            for call in calls:
                obj = vars(mod).get(call[0])
                if len(call) == 2:
                    obj = getattr(obj, call[1], None) if obj is not None else None
                if isinstance(obj, CPUDispatcher):
                    found[f'{obj.py_func.__module__}.{obj.py_func.__name__}'] = obj
    return found


@pytest.fixture(scope='module')
def warmed() -> None:
    from uv_sim.scene import load_scene
    from uv_sim.tools.warmup import warm_kernels
    warm_kernels(True, load_scene(SCENE_3D))


def test_the_source_scan_finds_the_kernels() -> None:
    kernels = python_called_kernels()
    # the ones a stall was measured on, and one of each package
    for name in ('uv_planning.astar_kernel.sparse_search', 'uv_planning.voxel_edt.squared_distance_window',
                 'uv_planning.moving._predicted_clearance', 'uv_planning.coarse._block_max',
                 'uv_sim.dynamics.rk4_steps'):
        assert name in kernels, name
    assert 'uv_planning.astar_kernel.heap_pop' not in kernels          # called only from compiled code


def test_every_python_called_kernel_is_warmed(warmed: None) -> None:
    cold = sorted(name for name, disp in python_called_kernels().items() if not disp.signatures)
    assert cold == [], f'kernels the warm-up never compiles (they would compile mid-run): {cold}'
