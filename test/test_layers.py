"""The packages form layers, and rclpy stays in the nodes: both rules computed from the sources.

Layers: uv_common at the bottom, uv_planning and uv_control on it, uv_sim on top.

rclpy: a module that is not a node never reaches rclpy through any of its imports, followed
transitively through the package's own modules (imports inside functions count as much as those
at the top) and through the libraries it imports (each imported in a fresh interpreter, to see
whether it loads rclpy).  A node is a module that defines an rclpy ``Node`` subclass or creates a
node's subscriptions, publishers or timers (the monitor), a ``*_node.py`` file, or a module that
runs nodes (makes one, as the runner does, or reaches one that does, as the scenario tool); a
console script that runs no node (``bag_reindex``, ``plot_run``) is checked like the rest, and so
is a module that imports a node module only to use something in it.

No file list: every ``.py`` file under the four packages, sub-packages included, is a module of
its top package.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from dataclasses import dataclass, field
from functools import cache, lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ALLOWED = {'uv_common': set(), 'uv_planning': {'uv_common'}, 'uv_control': {'uv_common'},
           'uv_sim': {'uv_common', 'uv_planning', 'uv_control'}}
PACKAGES = tuple(ALLOWED)
ROS_CLIENT = 'rclpy'
ENDPOINTS = {'create_subscription', 'create_publisher', 'create_timer', 'create_service',
             'create_client', 'create_polled_input'}


@dataclass
class Module:
    """One source file: its dotted name, the modules it names in imports (anywhere in the file),
    and the names of the classes it defines with their base classes' names.
    """

    name: str
    path: Path
    imports: set[str] = field(default_factory=set)           # dotted, absolute
    classes: dict[str, set[str]] = field(default_factory=dict)  # class -> base names (last part)
    endpoints: bool = False          # calls a node's create_subscription / _publisher / _timer ...
    names: set[str] = field(default_factory=set)              # every name and attribute used

    @property
    def package(self) -> str:
        return self.name.split('.')[0]


def module_name(path: Path) -> str:
    """``uv_sim/tools/replay.py`` -> ``uv_sim.tools.replay``; ``pkg/__init__.py`` -> ``pkg``."""
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _imports(tree: ast.AST, name: str, is_package: bool) -> set[str]:
    """Every module named by an import statement of ``tree``: ``import a.b`` gives ``a.b``,
    ``from a import b`` gives ``a`` and ``a.b`` (b may be a module), relative imports resolved.
    """
    base = name.split('.') if is_package else name.split('.')[:-1]
    out: set[str] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                anchor = base[:len(base) - (n.level - 1)]
                mod = '.'.join(anchor + ([n.module] if n.module else []))
            else:
                mod = n.module or ''
            out.add(mod)
            out.update(f'{mod}.{a.name}' for a in n.names if a.name != '*')
    return {m for m in out if m}


@lru_cache(maxsize=1)
def modules() -> dict[str, Module]:
    """Every module of the four packages, found by walking their folders."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            name = module_name(path)
            tree = ast.parse(path.read_text(), str(path))
            mod = Module(name, path, _imports(tree, name, path.name == '__init__.py'))
            for n in ast.walk(tree):
                if isinstance(n, ast.ClassDef):
                    mod.classes[n.name] = {b.attr if isinstance(b, ast.Attribute) else getattr(b, 'id', '')
                                           for b in n.bases}
                elif isinstance(n, ast.Attribute):
                    mod.names.add(n.attr)
                    mod.endpoints |= n.attr in ENDPOINTS
                elif isinstance(n, ast.Name):
                    mod.names.add(n.id)
            found[name] = mod
    return found


def internal_targets(imported: str) -> list[str]:
    """The package modules that importing ``imported`` runs: it and its parent packages, when
    they are modules of this tree (``from a import b`` names ``a.b`` even when b is a function).
    """
    mods = modules()
    parts = imported.split('.')
    return [m for m in ('.'.join(parts[:i]) for i in range(1, len(parts) + 1)) if m in mods]


def is_internal(imported: str) -> bool:
    return imported.split('.')[0] in PACKAGES


def external_imports(names: frozenset[str]) -> set[str]:
    """The library modules that the package modules ``names`` import."""
    return {i for n in names for i in modules()[n].imports if not is_internal(i)}


PROBE = r'''
import importlib, json, sys
out = {}
for name in json.loads(sys.argv[1]):
    if any(m == "rclpy" or m.startswith("rclpy.") for m in sys.modules):
        break
    try:
        importlib.import_module(name)
    except Exception:      # not a module (a name imported from one), or not installed here
        out[name] = None
        continue
    out[name] = any(m == "rclpy" or m.startswith("rclpy.") for m in sys.modules)
print(json.dumps(out))
'''


@lru_cache(maxsize=1)
def libraries_reaching_rclpy() -> frozenset[str]:
    """The library modules imported by the package that load rclpy when imported (rclpy itself
    included), each tried in a fresh interpreter until one loads it (then a new one goes on).
    """
    every = sorted(external_imports(frozenset(modules())))
    reaching = {m for m in every if m.split('.')[0] == ROS_CLIENT}
    todo = [m for m in every if m not in reaching]
    while todo:
        proc = subprocess.run([sys.executable, '-c', PROBE, json.dumps(todo)], capture_output=True,
                              text=True, timeout=120, cwd='/')
        assert proc.returncode == 0, proc.stderr
        done = json.loads(proc.stdout)
        reaching.update(m for m, loads in done.items() if loads)
        assert done, f'the probe imported nothing of {todo[:3]}...'
        todo = todo[len(done):]
    return frozenset(reaching)


@lru_cache(maxsize=1)
def node_modules() -> frozenset[str]:
    """The modules that may reach rclpy: those that define a Node subclass (through any chain of
    the package's classes; ``GuardedNode`` too) or work a node's endpoints (create its
    subscriptions, publishers, timers: the monitor), the ``*_node.py`` files, and the modules that
    run nodes: those that make one (name a Node subclass that no class of the package derives
    from: the runner, the replay) and those that reach such a module through their imports (the
    scenario tool).  Importing a node module for something else does not make a module a node.
    """
    mods = modules()
    node_classes = {'Node'}
    grew = True
    while grew:
        grew = False
        for m in mods.values():
            for cls, bases in m.classes.items():
                if cls not in node_classes and bases & node_classes:
                    node_classes.add(cls)
                    grew = True
    derived_from = {b for m in mods.values() for bases in m.classes.values() for b in bases}
    defining = {n for n, m in mods.items()
                if m.endpoints or any(bases & node_classes for bases in m.classes.values())}
    run = {cls for m in mods.values() for cls, bases in m.classes.items()
           if bases & node_classes and cls not in derived_from}              # the nodes that are run
    leaves = {n for n, m in mods.items() if n.endswith('_node') or set(m.classes) & run}
    starters = {n for n, m in mods.items() if n not in leaves and m.names & run}   # they make nodes
    running = {n for n in mods if reach(n) & starters}
    return frozenset(defining | leaves | running)


@cache
def reach(name: str) -> frozenset[str]:
    """Every package module that importing ``name`` runs, transitively, itself included."""
    seen, todo = {name}, [name]
    while todo:
        for imported in modules()[todo.pop()].imports:
            for target in internal_targets(imported):
                if target not in seen:
                    seen.add(target)
                    todo.append(target)
    return frozenset(seen)


def rclpy_path(name: str) -> list[str] | None:
    """A chain of imports from module ``name`` to a library that loads rclpy, or None."""
    bad = libraries_reaching_rclpy()
    parent: dict[str, str | None] = {name: None}
    todo = [name]
    while todo:
        cur = todo.pop(0)
        for imported in sorted(modules()[cur].imports):
            if not is_internal(imported) and imported in bad:
                chain = [imported, cur]
                while parent[chain[-1]] is not None:
                    chain.append(parent[chain[-1]])
                return chain[::-1]
            for target in internal_targets(imported):
                if target not in parent:
                    parent[target] = cur
                    todo.append(target)
    return None


# ------------------------------------------------------------------ the rules


def test_every_package_imports_only_the_layers_below():
    wrong = {}
    for name, mod in modules().items():
        for imported in mod.imports:
            top = imported.split('.')[0]
            if top in ALLOWED and top != mod.package and top not in ALLOWED[mod.package]:
                wrong.setdefault(name, set()).add(imported)
    assert not wrong, f'imports from a layer above or beside: {wrong}'


def test_the_simulator_never_reaches_the_tools_that_run_whole_systems():
    """``uv_sim`` is the simulator; ``uv_sim.tools`` (runner, monitor, replay, bags, plots) sits on it."""
    wrong = {n: sorted(t for t in reach(n) if t.startswith('uv_sim.tools'))
             for n in modules() if n.startswith('uv_sim') and not n.startswith('uv_sim.tools')}
    wrong = {n: ts for n, ts in wrong.items() if ts}
    assert not wrong, f'simulator modules that import the tools: {wrong}'


def test_rclpy_stays_out_of_every_module_that_is_not_a_node():
    algorithms = sorted(set(modules()) - node_modules())
    wrong = {n: ' -> '.join(chain) for n in algorithms if (chain := rclpy_path(n))}
    assert not wrong, 'modules that are not nodes reach rclpy:\n' + '\n'.join(
        f'  {n}: {chain}' for n, chain in wrong.items())


# ------------------------------------------------------------------ the rule finds what it must


def test_the_walk_finds_the_modules_and_nodes_of_every_package():
    mods = modules()
    assert {m.package for m in mods.values()} == set(PACKAGES)
    nodes = node_modules()
    assert {'uv_planning.planner_node', 'uv_planning.mapper_node', 'uv_control.regulator_node',
            'uv_sim.vehicle_sim_node'} <= nodes
    # the modules the hand-kept list of issue 23 missed are checked now
    for name in ('uv_planning.navigator', 'uv_planning.navigator3d', 'uv_planning.astar3d',
                 'uv_planning.voxel', 'uv_sim.sonar', 'uv_sim.solids', 'uv_common.cdr'):
        if name in mods:
            assert name not in nodes, name
    assert ROS_CLIENT in libraries_reaching_rclpy()
    assert not {'uv_sim.tools.bag_reindex', 'uv_sim.tools.plot_run'} & nodes      # console scripts that run no node


def test_the_rule_sees_an_import_inside_a_function_two_modules_away(tmp_path, monkeypatch):
    """A module that imports, inside a function, a module that imports rclpy is caught, and so is
    one in a sub-package, and one that imports a node module for a helper; one that makes a node
    is a node."""
    pkg = tmp_path / 'uv_common'
    (pkg / 'sub').mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'sub' / '__init__.py').write_text('')
    (pkg / 'sub' / 'deep.py').write_text('from rclpy.node import Node as _N\n')
    (pkg / 'algo.py').write_text('def f():\n    from .sub import deep\n    return deep\n')
    (pkg / 'pure.py').write_text('import math\n')
    (pkg / 'thing_node.py').write_text('from rclpy.node import Node\nclass ThingNode(Node):\n    pass\n'
                                       'def helper():\n    return 1\n')
    (pkg / 'uses_helper.py').write_text('from uv_common.thing_node import helper\n')
    (pkg / 'starter.py').write_text('def run():\n    from uv_common.thing_node import ThingNode\n'
                                    '    return ThingNode("thing")\n')
    for other in PACKAGES[1:]:
        (tmp_path / other).mkdir()
        (tmp_path / other / '__init__.py').write_text('')
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    for cached in (modules, reach, node_modules):
        cached.cache_clear()
    try:
        assert 'uv_common.sub.deep' in modules()
        assert rclpy_path('uv_common.algo') == ['uv_common.algo', 'uv_common.sub.deep', 'rclpy.node']
        assert rclpy_path('uv_common.pure') is None
        nodes = node_modules()
        assert {'uv_common.thing_node', 'uv_common.starter'} <= nodes       # a node, and what runs it
        assert 'uv_common.uses_helper' not in nodes                         # a helper from a node file
        assert rclpy_path('uv_common.uses_helper') == ['uv_common.uses_helper', 'uv_common.thing_node',
                                                       'rclpy.node']
    finally:
        for cached in (modules, reach, node_modules):
            cached.cache_clear()


CAMPAIGN_LIBRARIES = ('dask', 'distributed', 'pandas', 'pyarrow', 'tqdm')


def test_the_campaign_libraries_stay_in_the_campaign_tool():
    """Dask, pandas, pyarrow and tqdm (the optional ``campaign`` extra) are imported only by the
    ``uv_sim.tools.campaign*`` modules, and no other module reaches those: a vehicle never needs them."""
    users = {n for n, m in modules().items() if {i.split('.')[0] for i in m.imports} & set(CAMPAIGN_LIBRARIES)}
    assert users and all(n.startswith('uv_sim.tools.campaign') for n in users), sorted(users)
    campaign = {n for n in modules() if n.startswith('uv_sim.tools.campaign')}
    reaching = {n for n in modules() if n not in campaign and reach(n) & campaign}
    assert not reaching, sorted(reaching)
