"""Issue 26: a planning failure leaves nothing behind once handled.

The defect this guards (README, "Long missions"): in one process field_56x140's memory grew with the
mission (1.1 GB at the end), because a failed attempt's exception was kept in a local (``error =
exc``) after its ``except`` block.  That is a reference cycle (the exception, its traceback, the
frame, the local), and it held every frame of the failed search with its arrays (a 60 m window's step
multipliers: 2.7 MB each) until the cyclic collector ran, which the scenario's spin makes rare.  With
the collector off, such a cycle is never freed: the frames of ``uv_planning`` still alive after the
calls return are exactly what those cycles hold (counted objects, no timing).
"""

import ast
import gc
import types
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from test_rolling import cut, grid_planner, world_costmap

from uv_planning import astar as A
from uv_planning.coarse import CoarseLayer, coarse_route
from uv_planning.grid import GridSpec

PACKAGES = ('uv_planning', 'uv_common', 'uv_sim', 'uv_control')


def planning_frames() -> list[types.FrameType]:
    """Frame objects of ``uv_planning`` code that are alive (none is on the stack between calls)."""
    return [o for o in gc.get_objects()
            if type(o) is types.FrameType and '/uv_planning/' in o.f_code.co_filename]


@pytest.fixture
def no_collector():
    """The cyclic collector off (what a cycle holds then stays), on again afterwards."""
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
        gc.collect()


def failure_kind(call) -> str:
    """``call()``'s PlanningError type name ('' when it returns); the exception itself is not kept."""
    try:
        call()
    except A.PlanningError as exc:
        return type(exc).__name__
    return ''


def boxed_goal_costmap() -> np.ndarray:
    """A 200 × 200 costmap (0.1 m) whose goal (150, 150) is walled in; visit marks (98) on the way, so
    A* tries with and without them, with and without the extra mask: four failed attempts.
    """
    cm = np.zeros((200, 200), np.int8)
    cm[130:171, 130] = cm[130:171, 170] = cm[130, 130:171] = cm[170, 130:171] = 100
    cm[40:60, 40:60] = A.VISITED
    return cm


def test_a_failed_plan_with_fallbacks_leaves_no_frames(no_collector):
    cm = boxed_goal_costmap()
    extra = np.zeros(cm.shape, bool)
    extra[100, :50] = True
    before = len(planning_frames())
    for _ in range(20):
        kind = failure_kind(lambda: A.plan_on_costmap(cm, (10, 10), (150, 150), 0.1, A.AStarConfig(), extra))
        assert kind == 'NoPath'
    assert len(planning_frames()) == before


def test_a_failed_coarse_route_over_its_widened_boxes_leaves_no_frames(no_collector):
    layer = CoarseLayer(1.0, -100.0, -100.0)
    spec = GridSpec(40.0, -10.0, 0.1, 200, 200)                   # a closed square round (50, 0), seen
    seen = np.zeros(spec.shape, np.int8)
    seen[0, :] = seen[-1, :] = seen[:, 0] = seen[:, -1] = 100
    layer.write(seen, spec)
    before = len(planning_frames())
    for _ in range(3):
        kind = failure_kind(lambda: coarse_route(layer, (-50.0, 0.0), (50.0, 0.0), 2.3, A.AStarConfig(),
                                                 (-100.0, -100.0, 100.0, 100.0)))
        assert kind in ('NoPath', 'GoalOccupied')
    assert len(planning_frames()) == before


def test_a_planner_driven_over_many_window_shifts_holds_no_failed_searches(no_collector):
    """The window moves east 1 m at a time over 40 m; a goal off the window is walled in (every plan
    fails, through the coarse route), and one in the window behind a wall with marks is reached by
    the fallbacks: no frame, and so no array of theirs, outlives a call.
    """
    world = GridSpec.from_bounds(0.0, -30.0, 300.0, 30.0, 0.1)
    walls = [((40.0, -10.0), (40.0, 3.0)),
             ((200.0, -5.0), (210.0, -5.0)), ((210.0, -5.0), (210.0, 5.0)),
             ((210.0, 5.0), (200.0, 5.0)), ((200.0, 5.0), (200.0, -5.0))]
    full, _ = world_costmap(world, walls)
    gp = grid_planner(world)
    gp.take_map(cut(full, world, (0, 0)))
    gp.take_map(cut(full, world, (0, 1900)))                       # the walled-in goal seen once
    before = len(planning_frames())
    kinds = set()
    for c in range(0, 400, 10):
        gp.take_map(cut(full, world, (0, c)))
        if c % 40:
            continue
        x = 5.0 + c * world.resolution
        kinds.add(failure_kind(partial(gp.plan, (x, 20.0), (205.0, 0.0), 0, False)))
        kinds.add(failure_kind(partial(gp.plan, (x, 20.0), (50.0 + c * world.resolution, 0.0), 0, False)))
    assert gp.window_moves >= 30
    assert 'NoPath' in kinds and '' in kinds                      # both failures and plans happened
    assert len(planning_frames()) == before


def kept_exceptions(tree: ast.AST) -> list[int]:
    """Lines where an ``except ... as NAME`` block assigns NAME itself to a plain local."""
    lines = []
    for handler in ast.walk(tree):
        if isinstance(handler, ast.ExceptHandler) and handler.name:
            for node in ast.walk(handler):
                if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Name)
                        and node.value.id == handler.name
                        and any(isinstance(t, ast.Name) for t in node.targets)):
                    lines.append(node.lineno)
    return lines


def test_no_exception_is_kept_in_a_local_past_its_except_block():
    """The idiom that made the cycle, anywhere in the packages: keep failures with
    :class:`uv_planning.astar.LastFailure` (or only their text) instead.
    """
    found = []
    for package in PACKAGES:
        for path in sorted(Path(ROOT, package).rglob('*.py')):
            found += [f'{path.relative_to(ROOT)}:{n}' for n in kept_exceptions(ast.parse(path.read_text()))]
    assert not found, found


def test_last_failure_raises_the_kept_failure_once():
    kept = A.LastFailure()
    try:
        raise A.NoPath('no path from (0, 0) to (5, 5)')
    except A.NoPath as exc:
        kept.keep(exc)
    assert kept.error is not None and kept.error.__traceback__ is None
    with pytest.raises(A.NoPath, match='no path from'):
        kept.raise_it()
    assert kept.error is None
