"""One home per parameter: the declared tables, the config dataclasses and the YAML files agree.

Nothing here is a hand-kept list of tables or classes: the node tables are the ``PARAMS`` of the
package's modules, the config classes every dataclass named ``*Config`` in a module that is not
a node, found by walking the sources.  A node's configs are those its module names (``DwaConfig(...)``,
``param_rows(RegulatorConfig)``, ``MapperConfig.__dataclass_fields__``) and those built from its
parameter values in the modules it imports (``AStar3DConfig(max_expansions=p['max_expansions'])``).

- a node parameter named like a field of one of its configs has that field's default (unless the
  node gives its own, once, in ``param_rows(Config, field=...)``), and for a field made with
  :func:`uv_common.config.setting` that field's description and range;
- every YAML key (``config/*.yaml``, ``config/3d/*.yaml``) is declared, its value passes the row's
  checks, and its comment names the unit the row's description names;
- a parameter two nodes share (the passing distance, the thruster constants) has one value.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import re
from functools import cache, lru_cache

import pytest
import yaml
from conftest import CONFIG
from test_layers import modules, node_modules, reach

from uv_common import config

SHARED = [('passing_distance_m', 'mapper', 'planner'),
          ('thrust_coeff_n_per_rpm2', 'vehicle_sim', 'regulator'),
          ('max_rpm', 'vehicle_sim', 'regulator'),
          ('thruster_arm_m', 'vehicle_sim', 'regulator')]

#: (node, config class) pairs known to disagree, with why (none: issue 23 made them one).
KNOWN: dict[tuple[str, str], str] = {}

#: Config classes that no node builds from its parameters, with why (none today).
NOT_A_NODES: dict[str, str] = {}


def _defines_params(tree: ast.Module) -> bool:
    """A module-level ``PARAMS``: assigned there, or imported from the plain module that makes it."""
    return any(isinstance(n, (ast.Assign, ast.AnnAssign)) and any(
        isinstance(t, ast.Name) and t.id == 'PARAMS' for t in (n.targets if isinstance(n, ast.Assign) else [n.target]))
        or isinstance(n, ast.ImportFrom) and any(a.name == 'PARAMS' and a.asname is None for a in n.names)
        for n in tree.body)


@lru_cache(maxsize=1)
def trees() -> dict[str, ast.Module]:
    return {name: ast.parse(m.path.read_text()) for name, m in modules().items()}


@lru_cache(maxsize=1)
def tables() -> dict[str, list]:
    """{node name: its parameter rows}: every module-level ``PARAMS`` of a node module; the node is
    named after its module (``mapper_node`` -> ``mapper``)."""
    out = {}
    for name, tree in trees().items():
        if name in node_modules() and _defines_params(tree):
            node = name.rsplit('.', 1)[-1].removesuffix('_node')
            out[node] = list(importlib.import_module(name).PARAMS)
    return out


def node_module(node: str) -> str:
    return next(n for n, t in trees().items() if n.rsplit('.', 1)[-1].removesuffix('_node') == node
                and n in node_modules() and _defines_params(t))


DUPLICATES: list[str] = []


@lru_cache(maxsize=1)
def config_classes() -> dict[str, type]:
    """{class name: class} of every dataclass named ``*Config`` in a module that is not a node."""
    out: dict[str, type] = {}
    for name, tree in trees().items():
        if name in node_modules():
            continue
        names = [n.name for n in tree.body if isinstance(n, ast.ClassDef) and n.name.endswith('Config')]
        if names:
            mod = importlib.import_module(name)
            for cls_name in names:
                cls = getattr(mod, cls_name)
                if dataclasses.is_dataclass(cls):
                    if cls_name in out:
                        DUPLICATES.append(f'{cls_name} in {out[cls_name].__module__} and {name}')
                    out[cls_name] = cls
    return out


def _name(n: ast.expr) -> str:
    """``A.AStarConfig`` -> 'AStarConfig', ``DwaConfig`` -> 'DwaConfig'."""
    return n.attr if isinstance(n, ast.Attribute) else getattr(n, 'id', '')


def _called_name(call: ast.Call) -> str:
    return _name(call.func)


@cache
def own_defaults(node: str) -> frozenset[tuple[str, str]]:
    """(class, field) pairs the node gives its own default, written once where its rows are made (in
    its module or one it imports): ``param_rows(VoxelGridConfig, resolution_m=0.25)``."""
    out = set()
    for n in (n for mod in reach(node_module(node)) for n in ast.walk(trees()[mod])):
        if isinstance(n, ast.Call) and _called_name(n) == 'param_rows' and n.args:
            out.update((_name(n.args[0]), kw.arg) for kw in n.keywords if kw.arg and kw.arg != 'skip')
    return frozenset(out)


def _parameter_keyword(value: ast.expr) -> str | None:
    """``p['radar_beams']`` -> 'radar_beams' (a value read as it is from the parameter values)."""
    if isinstance(value, ast.Subscript) and isinstance(value.slice, ast.Constant) \
            and isinstance(value.slice.value, str):
        return value.slice.value
    return None


@cache
def configs_of(node: str) -> tuple[frozenset[str], dict[tuple[str, str], str]]:
    """(config classes the node's module names, {(class, field): parameter} of the config fields
    filled from the parameter of their name in the modules the node imports: ``Config(f=p['f'])``,
    ``Config(**values)``, ``from_values(Config, p)``, ``param_rows(Config)``)."""
    classes = config_classes()
    mod = node_module(node)
    named = {_name(n) for n in ast.walk(trees()[mod]) if isinstance(n, (ast.Name, ast.Attribute))} & set(classes)
    fed: dict[tuple[str, str], str] = {}
    for other in reach(mod):
        for n in ast.walk(trees()[other]):
            if not isinstance(n, ast.Call):
                continue
            called = _called_name(n)
            if called in ('from_values', 'param_rows') and n.args and _name(n.args[0]) in classes:
                fed.update(((_name(n.args[0]), f.name), f.name)            # every field, by its name
                           for f in dataclasses.fields(classes[_name(n.args[0])]))
            elif called in classes:
                for kw in n.keywords:
                    if kw.arg is None:                                       # Config(**values)
                        fed.update(((called, f.name), f.name) for f in dataclasses.fields(classes[called]))
                    elif _parameter_keyword(kw.value) == kw.arg:             # Config(f=p['f'])
                        fed[(called, kw.arg)] = kw.arg
    return frozenset(named), fed


def _default(f: dataclasses.Field):
    """A field's default; None (a field's "absent", e.g. no such sensor) declares none, as a
    field without a default does."""
    if f.default is None:
        return dataclasses.MISSING
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _same(row_default, field_default) -> bool:
    if isinstance(field_default, tuple):
        field_default = list(field_default)
    return row_default == field_default and type(row_default) is type(field_default) or (
        isinstance(row_default, float) and isinstance(field_default, float) and row_default == field_default)


def compare(rows: dict, cls: type, fields: set[str], own: set[str]) -> list[str]:
    """What parameter ``rows`` (by name) and the ``fields`` of config ``cls`` that share their
    name disagree on: the default (unless the node gives its own, ``own``), and for a
    :func:`~uv_common.config.setting` field the description, range and choices."""
    settings = {name: s for name, _, s in config.settings(cls)}
    wrong = []
    for f in dataclasses.fields(cls):
        default = _default(f)
        if f.name not in fields or f.name not in rows or default is dataclasses.MISSING:
            continue
        row = rows[f.name]
        if not _same(row.default, default) and f.name not in own:
            wrong.append(f'{f.name}: default {row.default!r} here, {cls.__name__}.{f.name} = {default!r}')
        s = settings.get(f.name)
        if s is not None:
            got = (row.description, row.low, row.high, row.choices)
            want = (s.description, s.low, s.high, s.choices)
            if got != want:
                wrong.append(f'{f.name}: (description, low, high, choices) {got} here, {want} in {cls.__name__}')
    return wrong


def disagreements(node: str, cls_name: str) -> list[str]:
    """What the node's rows and the fields of config ``cls_name`` disagree on."""
    cls = config_classes()[cls_name]
    named, fed = configs_of(node)
    fields = {f.name for f in dataclasses.fields(cls)} if cls_name in named else \
        {f for c, f in fed if c == cls_name}
    own = {f for c, f in own_defaults(node) if c == cls_name}
    return compare({p.name: p for p in tables()[node]}, cls, fields, own)


def _pairs() -> list:
    out = []
    for node in sorted(tables()):
        named, fed = configs_of(node)
        for cls_name in sorted(named | {c for c, _ in fed}):
            marks = [pytest.mark.xfail(reason=KNOWN[(node, cls_name)], strict=False)] \
                if (node, cls_name) in KNOWN else []
            out.append(pytest.param(node, cls_name, marks=marks, id=f'{node}-{cls_name}'))
    return out


def rows(node):
    return {p.name: p for p in tables()[node]}


def yaml_files() -> list:
    return sorted(CONFIG.glob('*.yaml')) + sorted((CONFIG / '3d').glob('*.yaml'))


def yaml_params(path, node):
    return yaml.safe_load(path.read_text())[node]['ros__parameters']


# ------------------------------------------------------------------ the rules


@pytest.mark.parametrize('node, cls_name', _pairs())
def test_node_rows_agree_with_the_config_fields(node, cls_name):
    wrong = disagreements(node, cls_name)
    assert not wrong, f'{node} and {cls_name}:\n  ' + '\n  '.join(wrong)


@pytest.mark.parametrize('name, a, b', SHARED)
def test_shared_parameters_have_one_value(name, a, b):
    assert rows(a)[name].default == rows(b)[name].default
    for d in (CONFIG, CONFIG / '3d'):
        pa, pb = yaml_params(d / f'{a}.yaml', a), yaml_params(d / f'{b}.yaml', b)
        if name in pa or name in pb:
            assert pa.get(name, rows(a)[name].default) == pb.get(name, rows(b)[name].default), (d, name)
    assert yaml_params(CONFIG / f'{a}.yaml', a)[name] == yaml_params(CONFIG / f'{b}.yaml', b)[name] \
        == rows(a)[name].default


@pytest.mark.parametrize('path', yaml_files(), ids=lambda p: str(p.relative_to(CONFIG)))
def test_yaml_keys_are_declared_valid_and_commented_with_their_unit(path):
    node = path.stem
    table = rows(node)
    text = path.read_text()
    for key, value in yaml_params(path, node).items():
        if key == 'use_sim_time':
            continue
        assert key in table, f'{path.name}: {key} is not declared'
        row = table[key]
        value = float(value) if isinstance(row.default, float) and isinstance(value, int) else value
        assert row.problem(value) is None, (node, key, row.problem(value))
        unit = re.search(r'\[([^\]]+)\]', row.description)
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(f'{key}:'))
        if unit:
            assert f'[{unit.group(1)}]' in line, f'{path.name}: {key} comment lacks [{unit.group(1)}]'


# ------------------------------------------------------------------ the discovery finds what it must


def test_config_class_names_are_unique():
    config_classes()
    assert not DUPLICATES, DUPLICATES


def test_every_config_class_is_checked_against_a_node():
    """Each config class found is one a node builds (or names), so the checks above cover it."""
    checked = {c for node in tables() for c in configs_of(node)[0] | {k for k, _ in configs_of(node)[1]}}
    found = set(config_classes())
    assert {'DwaConfig', 'MapperConfig', 'RegulatorConfig', 'AStarConfig', 'NavigatorConfig'} <= found
    assert {'vehicle_sim', 'mapper', 'planner', 'regulator', 'bag_play', 'bag_record'} <= set(tables())
    unchecked = found - checked - set(NOT_A_NODES)
    assert not unchecked, (f'config classes no node builds from its parameters: {sorted(unchecked)} '
                           '(or list one in NOT_A_NODES, saying why)')


def test_a_disagreement_is_found(monkeypatch):
    """A node row whose default differs from its config field's is reported."""
    table = [dataclasses.replace(p, default=p.default + 1.0) if p.name == 'surge_kp' else p
             for p in tables()['regulator']]
    monkeypatch.setitem(tables(), 'regulator', table)
    assert any(w.startswith('surge_kp: default') for w in disagreements('regulator', 'RegulatorConfig'))


def test_compare_finds_each_kind_of_disagreement():
    """On a made-up config: a default, a description, a range differ; a node's own default and a
    field no row shares are fine."""
    from uv_common.ros import Param

    @dataclasses.dataclass(frozen=True)
    class MadeUpConfig:
        a_m: float = config.setting(1.0, 'a [m]', 0.0, 5.0)
        b_s: float = config.setting(2.0, 'b [s]', 0.0, 5.0)
        c_hz: float = config.setting(3.0, 'c [Hz]', 0.0, 5.0)
        d: int = 4
        e: int = 5
        lonely: int = 6

    rows = {p.name: p for p in [Param('a_m', 1.5, 'a [m]', 0.0, 5.0), Param('b_s', 2.0, 'b, other [s]', 0.0, 5.0),
                                Param('c_hz', 3.0, 'c [Hz]', 0.0, 9.0), Param('d', 40, 'd'), Param('e', 5, 'e')]}
    fields = {f.name for f in dataclasses.fields(MadeUpConfig)}
    wrong = compare(rows, MadeUpConfig, fields, own=set())
    assert [w.split(':')[0] for w in wrong] == ['a_m', 'b_s', 'c_hz', 'd']
    assert compare(rows, MadeUpConfig, fields, own={'a_m', 'd'}) == wrong[1:3]
    assert compare(rows, MadeUpConfig, {'e', 'lonely'}, own=set()) == []
