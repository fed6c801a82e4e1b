import numpy as np
import pytest
from scipy import ndimage

from uv_planning.dwa import (
    Critics,
    DwaConfig,
    NoAdmissibleRollout,
    PathReference,
    dwa_step,
    dynamic_window,
    rollout,
)
from uv_planning.grid import GridSpec

SPEC = GridSpec.from_bounds(0, 0, 25, 25, 0.1)


def critics_for(occupied, cfg):
    dist = ndimage.distance_transform_edt(~occupied) * SPEC.resolution if occupied.any() \
        else np.full(SPEC.shape, np.inf)
    return Critics(cfg, SPEC, dist)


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


def test_zero_weight_critic_is_skipped_and_scores_are_exposed():
    cfg = DwaConfig()
    cfg.weights = dict(cfg.weights, speed=0.0)
    res = dwa_step(2, 5, 0, 0.5, 0, straight_path(), critics_for(np.zeros(SPEC.shape, bool), cfg))
    assert 'speed' not in res.scores and 'clearance' in res.scores
    assert all(s.shape == res.admissible.shape for s in res.scores.values())


def test_trajectory_ends_on_the_goal_inside_the_horizon():
    cfg = DwaConfig()
    res = dwa_step(2, 5, 0, 1.0, 0, straight_path(), critics_for(np.zeros(SPEC.shape, bool), cfg),
                   goal_xy=np.array([3.5, 5.0]))
    assert res.trajectory[-1, :2] == pytest.approx([3.5, 5.0])
