from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from uv_planning.dwa import (
    Critics,
    DistanceField,
    DwaConfig,
    NoAdmissibleRollout,
    PathReference,
    RolloutContext,
    Verdict,
    dwa_step,
    dynamic_window,
    make_critics,
    rollout,
)
from uv_planning.grid import GridSpec, obstacle_distance_m

SPEC = GridSpec.from_bounds(0, 0, 25, 25, 0.1)


def critics_for(occupied, cfg, **parts):
    return Critics(cfg, DistanceField(SPEC, obstacle_distance_m(occupied, SPEC)), **parts)


def straight_path(y=5.0):
    return PathReference(np.stack([np.linspace(1, 24, 231), np.full(231, y)], axis=1))


def test_free_straight_path_gives_max_speed_and_zero_yaw_rate():
    cfg = DwaConfig()
    crit = critics_for(np.zeros(SPEC.shape, bool), cfg)
    res = dwa_step(2.0, 5.0, 0.0, cfg.max_speed_mps, 0.0, straight_path(), crit)
    assert res.v_mps == pytest.approx(cfg.max_speed_mps)
    assert res.w_radps == pytest.approx(0.0, abs=1e-9)


def drive(path, crit, steps=300):
    """Execute the chosen command of each step for one control period, exactly."""
    x, y, yaw, v, w = 2.0, 5.0, 0.0, 0.5, 0.0
    closest = np.inf
    for _ in range(steps):
        try:
            res = dwa_step(x, y, yaw, v, w, path, crit)
            v, w = res.v_mps, res.w_radps
        except NoAdmissibleRollout:
            v, w = 0.0, 0.0                                     # the planner stops the vehicle
        ro = rollout(x, y, yaw, np.array([v]), np.array([w]), 0.1, 0.1)
        x, y, yaw = ro.x[0, -1], ro.y[0, -1], ro.yaw[0, -1]
        closest = min(closest, crit.sample_distance(np.array([x]), np.array([y]))[0])
    return x, closest


@pytest.mark.parametrize('detour', [False, True])
def test_obstacle_ahead_is_never_passed_closer_than_the_passing_distance(detour):
    cfg = DwaConfig()
    occ = np.zeros(SPEC.shape, bool)
    r, c = SPEC.world_to_cell(10.0, 5.0)
    occ[r - 3:r + 4, c - 3:c + 4] = True                        # a post on the straight line
    crit = critics_for(occ, cfg)
    if detour:                                                  # as A* would plan it
        xs = np.linspace(1, 24, 231)
        path = PathReference(np.stack([xs, 5.0 + 3.5 * np.exp(-((xs - 10.0) / 3.0) ** 2)], axis=1))
    else:                                                       # straight through the post
        path = straight_path()
    x, closest = drive(path, crit)
    assert closest >= cfg.passing_distance_m
    if detour:
        assert x > 14.0                                         # and it got past


def test_limits_and_accelerations_are_respected():
    cfg = DwaConfig()
    v_lo, v_hi, w_lo, w_hi = dynamic_window(0.8, 0.5, cfg)
    assert v_lo == pytest.approx(0.75) and v_hi == pytest.approx(0.85)
    assert w_lo == pytest.approx(0.3) and w_hi == pytest.approx(0.7)
    v_lo, v_hi, w_lo, w_hi = dynamic_window(0.99, 0.79, cfg)
    assert v_hi <= cfg.max_speed_mps and w_hi <= cfg.max_yaw_rate_radps
    crit = critics_for(np.zeros(SPEC.shape, bool), cfg)
    res = dwa_step(2, 5, 0, 0.2, -0.3, straight_path(), crit)
    assert abs(res.v_mps - 0.2) <= cfg.accel_mps2 * cfg.control_period_s + 1e-9
    assert abs(res.w_radps + 0.3) <= cfg.yaw_accel_radps2 * cfg.control_period_s + 1e-9


def test_trajectory_ends_on_the_goal_inside_the_horizon():
    cfg = DwaConfig()
    res = dwa_step(2, 5, 0, 1.0, 0, straight_path(), critics_for(np.zeros(SPEC.shape, bool), cfg),
                   goal_xy=np.array([3.5, 5.0]))
    assert res.trajectory[-1, :2] == pytest.approx([3.5, 5.0])


# ---- critics as parts --------------------------------------------------------------------------

def post_scene():
    occ = np.zeros(SPEC.shape, bool)
    r, c = SPEC.world_to_cell(10.0, 5.0)
    occ[r - 3:r + 4, c - 3:c + 4] = True
    xs = np.linspace(1, 24, 231)
    return occ, PathReference(np.stack([xs, 5.0 + 3.5 * np.exp(-((xs - 10.0) / 3.0) ** 2)], axis=1))


@dataclass(frozen=True)
class Exploding:
    """A critic that must never be evaluated."""

    weight: float
    name: ClassVar[str] = 'exploding'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        raise AssertionError('a zero-weight critic was evaluated')


@dataclass(frozen=True)
class PreferLeft:
    """Cost 1 for every rollout turning right (ω < 0), 0 otherwise."""

    weight: float
    name: ClassVar[str] = 'prefer_left'

    def score(self, ctx: RolloutContext) -> np.ndarray:
        return (ctx.rollouts.w < 0).astype(float)


@dataclass(frozen=True)
class NoLeftTurn:
    """Admit only rollouts with ω ≤ ``max_w``; keep all their points."""

    max_w: float
    name: ClassVar[str] = 'no_left_turn'

    def check(self, ctx: RolloutContext) -> Verdict:
        ok = ctx.rollouts.w <= self.max_w
        return Verdict(ok, np.full(ok.shape, ctx.rollouts.x.shape[1]))

    def reason(self, ctx: RolloutContext) -> str:
        return f'no rollout turns by at most {self.max_w} rad/s'


def test_zero_weight_critic_is_not_evaluated_and_does_not_change_the_choice():
    occ, path = post_scene()
    cfg = DwaConfig()
    state = (7.0, 5.3, 0.3, 0.8, 0.1)
    ref = dwa_step(*state, path, critics_for(occ, cfg))
    res = dwa_step(*state, path, critics_for(occ, cfg, parts=[*make_critics(cfg), Exploding(0.0)]))
    assert (res.v_mps, res.w_radps) == (ref.v_mps, ref.w_radps)
    np.testing.assert_array_equal(res.trajectory, ref.trajectory)
    assert set(res.scores) == set(ref.scores)
    # A zero weight in the config is the same as leaving the critic out, and is not a no-op
    # change here: weighted, the speed critic picks a faster command.
    zero = DwaConfig(weights=dict(cfg.weights, speed=0.0))
    absent = DwaConfig(weights={k: w for k, w in cfg.weights.items() if k != 'speed'})
    res0 = dwa_step(*state, path, critics_for(occ, zero))
    res1 = dwa_step(*state, path, critics_for(occ, absent))
    assert (res0.v_mps, res0.w_radps, res0.best) == (res1.v_mps, res1.w_radps, res1.best)
    assert 'speed' not in res0.scores and res.v_mps > res0.v_mps
    assert all(s.shape == res.admissible.shape for s in res.scores.values())


def test_an_added_critic_and_check_act_without_touching_the_others():
    cfg = DwaConfig()
    free = np.zeros(SPEC.shape, bool)
    state = (3.0, 6.0, 1.2, 0.6, 0.0)                               # turned away: wants ω < 0
    plain = dwa_step(*state, straight_path(), critics_for(free, cfg))
    assert plain.w_radps < 0
    left = critics_for(free, cfg, parts=[*make_critics(cfg), PreferLeft(100.0)])
    res = dwa_step(*state, straight_path(), left)
    assert res.w_radps >= 0 and res.scores['prefer_left'][res.best] == 0.0
    assert set(res.scores) == set(plain.scores) | {'prefer_left'}
    checked = critics_for(free, cfg, checks=[*critics_for(free, cfg).checks, NoLeftTurn(-0.05)])
    res = dwa_step(*state, straight_path(), checked)
    ws = np.linspace(-0.2, 0.2, cfg.w_samples)                    # the window around ω = 0
    assert res.w_radps <= -0.05 and res.admissible.sum() == cfg.v_samples * (ws <= -0.05).sum()
    with pytest.raises(NoAdmissibleRollout, match='turns by at most -5'):
        dwa_step(*state, straight_path(), critics_for(free, cfg, checks=[NoLeftTurn(-5.0)]))


def test_unknown_critic_names_and_duplicates_are_refused():
    with pytest.raises(ValueError, match='unknown critics'):
        critics_for(np.zeros(SPEC.shape, bool), DwaConfig(weights={'clearence': 1.0}))
    cfg = DwaConfig()
    with pytest.raises(ValueError, match='unique'):
        critics_for(np.zeros(SPEC.shape, bool), cfg, parts=[*make_critics(cfg), *make_critics(cfg)])


# ---- regression: the results of the dwa.py before critics became parts (commit 959f4bd) ---------

def regression_situations():
    free = np.zeros(SPEC.shape, bool)
    post, detour = post_scene()
    wall = np.zeros(SPEC.shape, bool)
    wall[:, SPEC.world_to_cell(6.0, 0.0)[1]] = True
    off = np.zeros(SPEC.shape, bool)
    off[118:125, 148:155] = True                                   # bench.py's scene
    xs = np.linspace(1, 24, 231)
    straight, diagonal = straight_path(), PathReference(np.stack([xs, xs], axis=1))
    only_clearance = dict(clearance=1.0, path_distance=0.0, heading=0.0, speed=0.0, progress=0.0)
    no_speed = dict(DwaConfig().weights, speed=0.0)
    # name: occupancy, path, (x, y, yaw, v, w), goal, weights
    return {
        'free straight': (free, straight, (2.0, 5.0, 0.0, 1.0, 0.0), None, None),
        'free, turned away': (free, straight, (3.0, 6.0, 1.2, 0.6, 0.3), None, None),
        'post, detour': (post, detour, (7.0, 5.3, 0.3, 0.8, 0.1), None, None),
        'post, straight through': (post, straight, (6.5, 5.0, 0.0, 1.0, 0.0), None, None),
        'inside the passing distance': (post, detour, (8.3, 5.2, 0.2, 0.3, 0.0), None, None),
        'bench': (off, diagonal, (5.0, 5.0, 0.7, 0.8, 0.1), None, None),
        'goal in the horizon': (free, straight, (2.0, 5.0, 0.0, 1.0, 0.0), (3.5, 5.0), None),
        'speed weight 0': (post, detour, (7.0, 5.3, 0.3, 0.8, 0.1), None, no_speed),
        'clearance only': (post, detour, (7.0, 5.3, 0.3, 0.8, 0.1), None, only_clearance),
        'wall ahead': (wall, straight, (3.6, 5.0, 0.0, 1.0, 0.0), None, None),
    }


# v, w, best, admissible count, trajectory shape, its last row, its sum, {critic: sum of scores};
# computed by the old code on these situations.
EXPECTED = {
    'free straight': (
        1.0, 0.0, 840, 861, (31, 3), (4.999999955, 5.000449999996155, 0.0),
        263.50472713960204,
        {'clearance': 0.0, 'path_distance': 105.74725263792936, 'heading': 819.997108759876, 'speed':
         21.525000000000016, 'progress': 38.833333333333215}),
    'free, turned away': (
        0.65, 0.09999999999999998, 820, 861, (31, 3), (3.4254633541393833, 7.89553359325831, 1.5),
        357.9284376843594,
        {'clearance': 0.0, 'path_distance': 861.0, 'heading': 790.7144459786323, 'speed': 344.40000000000003,
         'progress': 839.7}),
    'post, detour': (
        0.8400000000000001, 0.30000000000000004, 778, 801, (11, 3),
        (7.753542346854348, 5.664002447804598, 0.6000000000000001),
        146.29993886902625,
        {'clearance': 861.0, 'path_distance': 543.0158134313986, 'heading': 513.3712075729279, 'speed': 172.2,
         'progress': 242.09180725762377}),
    'post, straight through': (
        1.0, 0.0, 840, 861, (14, 3), (7.799999996338333, 5.00008450000033, 0.0),
        170.1004094861989,
        {'clearance': 861.0, 'path_distance': 105.74725263792939, 'heading': 819.997108759876, 'speed':
         21.525000000000016, 'progress': 38.833333333333194}),
    'inside the passing distance': (
        0.25, 0.2, 40, 62, (5, 3), (8.397107897211317, 5.223763924413088, 0.28),
        69.00034574690135,
        {'clearance': 861.0, 'path_distance': 846.5227015537369, 'heading': 425.4421835551566, 'speed': 602.7,
         'progress': 680.2170213918432}),
    'bench': (
        0.8500000000000001, 0.06, 836, 861, (31, 3), (6.792383548534774, 6.808956443717033, 0.8799999999999999),
        390.31822342660524,
        {'clearance': 0.0, 'path_distance': 91.34179795055196, 'heading': 698.4784988786839, 'speed': 172.2,
         'progress': 190.09708601020327}),
    'goal in the horizon': (
        1.0, 0.0, 840, 861, (17, 3), (3.5, 5.0, -1.5707463267944448),
        130.92987364920577,
        {'clearance': 0.0, 'path_distance': 105.74725263792936, 'heading': 819.997108759876, 'speed':
         21.525000000000016, 'progress': 38.833333333333215}),
    'speed weight 0': (
        0.79, 0.30000000000000004, 368, 801, (12, 3), (7.773211318373116, 5.687913649475429, 0.6300000000000001),
        160.0309484280042,
        {'clearance': 861.0, 'path_distance': 543.0158134313986, 'heading': 513.3712075729279, 'progress':
         242.09180725762377}),
    'clearance only': (
        0.75, -0.1, 0, 801, (12, 3), (7.799959837636292, 5.500008094937482, 0.18999999999999997),
        156.59981497224706,
        {'clearance': 861.0}),
    'wall ahead': (
        'NoAdmissibleRollout',
        'all 861 rollouts pass closer than 2.00 m to a sensed obstacle (vehicle at 2.40 m)'),
}


@pytest.mark.parametrize('name', list(EXPECTED))
def test_same_results_as_before_critics_became_parts(name):
    """The sampled commands and the choice are exact; trajectory and score sums go through libm
    trigonometry, so they are compared to 1e-12 (bit-identical on the machine that made them).
    """
    occ, path, (x, y, yaw, v, w), goal, weights = regression_situations()[name]
    cfg = DwaConfig() if weights is None else DwaConfig(weights=weights)
    crit = critics_for(occ, cfg)
    goal = None if goal is None else np.array(goal)
    exp = EXPECTED[name]
    if exp[0] == 'NoAdmissibleRollout':
        with pytest.raises(NoAdmissibleRollout) as err:
            dwa_step(x, y, yaw, v, w, path, crit, goal)
        assert str(err.value) == exp[1]
        return
    res = dwa_step(x, y, yaw, v, w, path, crit, goal)
    v_exp, w_exp, best, n_admissible, shape, last, total, scores = exp
    assert (res.v_mps, res.w_radps, res.best, int(res.admissible.sum())) == (v_exp, w_exp, best, n_admissible)
    assert res.trajectory.shape == shape
    assert tuple(res.trajectory[-1]) == pytest.approx(last, rel=1e-12, abs=1e-12)
    assert float(res.trajectory.sum()) == pytest.approx(total, rel=1e-12)
    assert list(res.scores) == list(scores)
    assert {k: float(s.sum()) for k, s in res.scores.items()} == pytest.approx(scores, rel=1e-12, abs=1e-12)


def test_same_closed_loop_as_before_critics_became_parts():
    """200 steps past the post on the detour path, each command executed exactly (old code: final
    x, y, yaw, v, w and no stop).  A 1e-15 relative change per step moves the end by ~1e-12 m.
    """
    occ, path = post_scene()
    crit = critics_for(occ, DwaConfig())
    x, y, yaw, v, w = 2.0, 5.0, 0.0, 0.5, 0.0
    for _ in range(200):
        res = dwa_step(x, y, yaw, v, w, path, crit)
        v, w = res.v_mps, res.w_radps
        ro = rollout(x, y, yaw, np.array([v]), np.array([w]), 0.1, 0.1)
        x, y, yaw = ro.x[0, -1], ro.y[0, -1], ro.yaw[0, -1]
    assert (x, y, yaw, v, w) == pytest.approx(
        (13.51258991113828, 6.172086621529886, -0.668000000000009, 0.6400000000000001, 0.07999999999999916),
        abs=1e-9)
