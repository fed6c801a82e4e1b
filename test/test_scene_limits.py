"""Scene files that would cost without bound are refused at load with one line naming the limit
(issue 24): file size, alias expansion, nesting, obstacle count, points per obstacle."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from uv_sim import scene as sc

HEAD = 'bounds: {x_min: -5, y_min: -5, x_max: 30, y_max: 30}\nstart: {x: 0, y: 0}\ngoal: {x: 20, y: 20}\n'


def laughs() -> str:
    """Nine levels of ten aliases each: 10⁹ values once expanded."""
    lines = ['l0: &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]']
    lines += [f'l{i}: &l{i} [' + ', '.join([f'*l{i - 1}'] * 10) + ']' for i in range(1, 9)]
    return HEAD + '\n'.join(lines) + '\n'


def ring(n: int) -> str:
    pts = [[round(10 + 5 * math.cos(2 * math.pi * k / n), 6), round(10 + 5 * math.sin(2 * math.pi * k / n), 6)]
           for k in range(n)]
    return HEAD + f'obstacles:\n  - {{type: polygon, points: {pts}}}\n'


def circles(n: int) -> str:
    return HEAD + 'obstacles:\n' + ''.join(
        f'  - {{type: circle, center: [{5 + (i % 100) * 0.2:.2f}, {5 + (i // 100) * 0.2:.2f}], radius: 0.05}}\n'
        for i in range(n))


REFUSED = [
    ('billion laughs', laughs, 'aliases expand to more than'),
    ('recursive alias', lambda: HEAD + 'obstacles: &x [*x]\n', 'recursive'),
    ('nested 5000 deep', lambda: HEAD + 'obstacles: ' + '[' * 5000 + ']' * 5000 + '\n', 'nest'),
    ('polygon of 10 000 points', lambda: ring(10_000), 'at most 2000 per obstacle'),
    ('polyline of 10⁵ points', lambda: HEAD + 'obstacles:\n  - {type: polyline, thickness: 0.2, points: '
     + str([[i * 1e-3, (i % 2) * 1e-3] for i in range(100_000)]) + '}\n', 'at most 2000 per obstacle'),
    ('10 000 obstacles', lambda: circles(10_000), 'at most 5000 per scene'),
    ('a 9 MB comment', lambda: HEAD + '#' + 'x' * (9 * 1024 * 1024) + '\n', 'larger than 8 MiB'),
]


@pytest.mark.parametrize('name,text,reason', REFUSED, ids=[r[0] for r in REFUSED])
def test_unbounded_scene_refused_with_one_line(tmp_path: Path, name: str, text, reason: str) -> None:
    f = tmp_path / 'scene.yaml'
    f.write_text(text())
    with pytest.raises(sc.SceneError) as e:
        sc.load_scene(f)
    msg = str(e.value)
    assert reason in msg and str(f) in msg and '\n' not in msg


def test_scenes_at_the_limits_load(tmp_path: Path) -> None:
    f = tmp_path / 'ring.yaml'
    f.write_text(ring(sc.MAX_POINTS_PER_OBSTACLE))
    assert len(sc.load_scene(f).obstacles) == 1
    f.write_text(circles(sc.MAX_OBSTACLES))
    assert len(sc.load_scene(f).obstacles) == sc.MAX_OBSTACLES


def test_self_intersection_still_found_among_many_edges(tmp_path: Path) -> None:
    """The bounding-box filter keeps the exact test: a bow-tie hidden in a long polygon is refused."""
    n = 1000
    pts = [[10 + 5 * math.cos(2 * math.pi * k / n), 10 + 5 * math.sin(2 * math.pi * k / n)] for k in range(n)]
    pts[10], pts[11] = pts[11], pts[10]                 # two edges now cross
    f = tmp_path / 'bowtie.yaml'
    f.write_text(HEAD + f'obstacles:\n  - {{type: polygon, points: {pts}}}\n')
    with pytest.raises(sc.SceneError, match='self-intersecting'):
        sc.load_scene(f)
