"""The map forgets what has left (issue 25, perception): clearing of vacated cells by the beams that
pass them, decay of unconfirmed (transient) cells with ``decay_time_constant_s``, static walls kept
while out of view, and returns the tracker flags as moving, in 2-D and in the voxel map.

Truth: the rule's closed forms (``uv_planning.mapping`` docstring) and the scene's geometry at the
instant of each reading (the simulator's radar and sonar see moving obstacles where they are).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_common.frames import Mount, PlanarMount, Pose
from uv_planning.grid import GridSpec
from uv_planning.mapping import (
    DECAY_FLUSH_S,
    EVIDENCE_NONE,
    EVIDENCE_STATIC,
    EVIDENCE_TRANSIENT,
    MapperConfig,
    OccupancyMapper,
    Scan,
    misses_to_clear,
)
from uv_planning.voxel import Cloud, LogOddsVoxelMap, VoxelSpec
from uv_sim.radar import Radar, RadarConfig
from uv_sim.scene import distance, parse_scene
from uv_sim.sonar import Sonar, SonarConfig

SPEC = GridSpec.from_bounds(-2.0, -10.0, 20.0, 10.0, 0.1)
VSPEC = VoxelSpec.from_bounds(-2.0, -6.0, 16.0, 6.0, 8.0, 0.25)
RADAR = Radar(RadarConfig(beams=720, range_max_m=10.0))
SCAN_S = 0.1                                         # 10 Hz radar
PING_S = 0.2                                         # 5 Hz sonar


def scene(obstacles: list[dict], **extra) -> object:
    return parse_scene({'bounds': {'x_min': -2, 'y_min': -10, 'x_max': 20, 'y_max': 10},
                        'start': {'x': 0, 'y': 0}, 'goal': {'x': 18, 'y': 0}, 'obstacles': obstacles, **extra})


def sweep(m: OccupancyMapper, sc, t_s: float, pose=(0.0, 0.0, 0.0), moving=None) -> np.ndarray:
    """One radar sweep of ``sc`` as it stands at ``t_s``, integrated at that stamp; its ranges."""
    r = RADAR.scan(sc.at(t_s).geometry, *pose)
    m.integrate_scan(*pose, RADAR.body_angles_rad, r, 10.0, t_s=t_s, moving=moving)
    return r


def near_surface(sc, t_s: float, xy: np.ndarray, tol_m: float) -> np.ndarray:
    """True where points (N, 2) lie within ``tol_m`` of an obstacle of ``sc`` at ``t_s`` (or inside it)."""
    return distance(sc.at(t_s).geometry, xy) <= tol_m


def occupied_xy(m: OccupancyMapper) -> np.ndarray:
    r, c = np.nonzero(m.occupied)
    return np.stack(SPEC.cell_to_world(r, c), axis=1)


# ---- clearing ---------------------------------------------------------------------------------

@pytest.mark.parametrize('cfg', [MapperConfig(), MapperConfig(log_odds_max=2.0, log_odds_miss=-0.3),
                                 MapperConfig(log_odds_max=6.0, log_odds_miss=-1.0, occupied_threshold=2.0)])
def test_a_saturated_cell_clears_in_the_bounded_number_of_passing_beams_2d(cfg):
    m = OccupancyMapper(SPEC, cfg)
    angle = np.array([0.0])
    for i in range(40):                                       # hit for 4 s: static, at the clamp
        m.integrate_scan(0.0, 0.0, 0.0, angle, np.array([5.05]), 10.0, t_s=i * SCAN_S)
    r, c = SPEC.world_to_cell(5.05, 0.0)
    assert m.log_odds[r, c] == pytest.approx(cfg.log_odds_max) and m.evidence[r, c] == EVIDENCE_STATIC
    k = misses_to_clear(cfg)
    assert k == math.ceil((cfg.log_odds_max - cfg.occupied_threshold) / -cfg.log_odds_miss - 1e-9)
    for j in range(k):
        assert m.occupied[r, c], j
        m.integrate_scan(0.0, 0.0, 0.0, angle, np.array([np.inf]), 10.0, t_s=4.0 + j * SCAN_S)
    assert not m.occupied[r, c]


def test_a_saturated_voxel_clears_in_the_bounded_number_of_passing_rays_3d():
    cfg = MapperConfig()
    m = LogOddsVoxelMap(VSPEC, cfg)
    o = np.array([0.0, 0.0, -3.0])
    wall = np.array([[6.1, 0.1, -3.1]])
    for i in range(40):
        m.insert_cloud(wall, o, 20.0, t_s=i * PING_S)
    v = VSPEC.world_to_voxel(*wall[0])
    assert m.evidence[v] == EVIDENCE_STATIC and m.log_odds[v] == pytest.approx(cfg.log_odds_max)
    beyond = np.array([[12.1, 0.1, -3.1]])                    # the ray to it passes the wall's voxel
    for j in range(misses_to_clear(cfg)):
        assert m.occupied[v], j
        m.insert_cloud(beyond, o, 20.0, t_s=8.0 + j * PING_S)
    assert not m.occupied[v]


def test_a_parked_obstacle_that_leaves_is_cleared_by_the_radar_within_the_bound():
    """A circle parked 5 m ahead for 20 s (confirmed static), then it leaves north at 1 m/s: once it
    is out of the beams' way, its cells clear within ``misses_to_clear`` sweeps, while the static
    post beside it stays."""
    sc = scene([{'type': 'circle', 'center': [5.0, 0.0], 'radius': 0.5,
                 'motion': {'velocity': [0.0, 1.0], 'start_s': 20.0}},
                {'type': 'circle', 'center': [0.0, -5.0], 'radius': 0.5}])
    m = OccupancyMapper(SPEC, MapperConfig())
    t = 0.0
    while t < 20.0 - 1e-9:
        sweep(m, sc, t)
        t = round(t + SCAN_S, 6)
    parked = occupied_xy(m)[occupied_xy(m)[:, 0] > 4.0]
    assert len(parked) > 5 and np.all(near_surface(sc, 0.0, parked, 0.15))
    pr, pc = SPEC.world_to_cell(parked[:, 0], parked[:, 1])
    assert np.all(m.evidence[pr, pc] == EVIDENCE_STATIC)      # stood still long enough: static
    # Out of the way of every beam to those cells (they lie within 0.6 m of the axis, x ≤ 5.5) once
    # its centre is 0.5 + 0.5 + 0.6 m north of the axis: 1.6 s after it starts.
    t_gone = 20.0 + 1.6
    k = misses_to_clear(m.config)
    while t < t_gone + k * SCAN_S + 1e-9:
        sweep(m, sc, t)
        t = round(t + SCAN_S, 6)
    assert not m.occupied[pr, pc].any()
    post = occupied_xy(m)[occupied_xy(m)[:, 1] < -3.0]
    assert len(post) > 5 and np.all(near_surface(sc, t, post, 0.15))


# ---- decay ------------------------------------------------------------------------------------

def test_an_unconfirmed_cell_decays_as_exp_minus_t_over_tau_2d():
    tau = 4.0
    cfg = MapperConfig(decay_time_constant_s=tau)
    m = OccupancyMapper(SPEC, cfg)
    for t in (0.0, 0.1):                                      # two hits 0.1 s apart: occupied, transient
        m.integrate_scan(0.0, 0.0, 0.0, np.array([0.0]), np.array([5.05]), 10.0, t_s=t)
    r, c = SPEC.world_to_cell(5.05, 0.0)
    l0 = cfg.log_odds_hit * (1.0 + math.exp(-0.1 / tau))    # the first hit decayed for 0.1 s
    assert m.occupied[r, c] and m.evidence[r, c] == EVIDENCE_TRANSIENT
    t_free = 0.1 + tau * math.log(l0 / cfg.occupied_threshold)          # closed form
    for i in range(1, 200):                                   # scans that look the other way
        t = 0.1 + i * SCAN_S
        m.integrate_scan(0.0, 0.0, 0.0, np.array([math.pi]), np.array([1.05]), 10.0, t_s=t)
        want = l0 * math.exp(-(t - 0.1) / tau)
        if want > 0.05:
            assert m.log_odds[r, c] == pytest.approx(want, rel=1e-4), t
        if t < t_free - 0.02:
            assert m.occupied[r, c], t
        if t > t_free + DECAY_FLUSH_S + 0.02:                 # applied at most DECAY_FLUSH_S late
            assert not m.occupied[r, c], t
    assert m.evidence[r, c] == EVIDENCE_NONE                  # faded: its episode is over


def test_decay_off_keeps_an_unconfirmed_cell():
    m = OccupancyMapper(SPEC, MapperConfig(decay_time_constant_s=0.0))
    for t in (0.0, 0.1):
        m.integrate_scan(0.0, 0.0, 0.0, np.array([0.0]), np.array([5.05]), 10.0, t_s=t)
    m.integrate_scan(0.0, 0.0, 0.0, np.array([math.pi]), np.array([1.05]), 10.0, t_s=1000.0)
    r, c = SPEC.world_to_cell(5.05, 0.0)
    assert m.occupied[r, c] and m.log_odds[r, c] == pytest.approx(1.7)


def test_an_unconfirmed_voxel_decays_as_exp_minus_t_over_tau_3d():
    tau = 3.0
    cfg = MapperConfig(decay_time_constant_s=tau)
    m = LogOddsVoxelMap(VSPEC, cfg)
    o = np.array([0.0, 0.0, -3.0])
    p = np.array([[6.1, 0.1, -3.1]])
    for t in (0.0, PING_S):
        m.insert_cloud(p, o, 20.0, t_s=t)
    v = VSPEC.world_to_voxel(*p[0])
    assert m.occupied[v] and m.evidence[v] == EVIDENCE_TRANSIENT
    l0 = cfg.log_odds_hit * (1.0 + math.exp(-PING_S / tau))
    away = np.array([[-1.9, 0.1, -3.1]])
    was = True
    for i in range(1, 40):
        t = PING_S + i * PING_S
        changed = m.insert_cloud(away, o, 20.0, t_s=t)
        want = l0 * math.exp(-(t - PING_S) / tau)
        assert m.log_odds[v] == pytest.approx(want, rel=1e-4)
        t_free = PING_S + tau * math.log(l0 / cfg.occupied_threshold)
        if t < t_free - 0.02:
            assert m.occupied[v], t
        if was and not m.occupied[v]:
            assert changed and m.distance_at(*p[0]) > 0.0     # reported (a publication), field follows
            assert t_free - 0.02 < t < t_free + DECAY_FLUSH_S + PING_S
        was = m.occupied[v]
    assert not m.occupied[v]


def test_a_moving_obstacles_trail_decays_while_decay_off_keeps_it_2d():
    """A circle closing head-on at 0.5 m/s: the cells its front held are soon behind it, hidden from
    the radar, so no beam clears them.  With decay every occupied cell stays within the distance the
    rule allows of the obstacle's present surface; without, the trail stays where it began."""
    sc = scene([{'type': 'circle', 'center': [9.0, 0.0], 'radius': 1.0, 'motion': {'velocity': [-0.5, 0.0]}}])
    tau = 2.0
    maps = {tau: OccupancyMapper(SPEC, MapperConfig(decay_time_constant_s=tau)),
            0.0: OccupancyMapper(SPEC, MapperConfig(decay_time_constant_s=0.0))}
    t = 0.0
    while t < 8.0:
        for m in maps.values():
            sweep(m, sc, t)
        t = round(t + SCAN_S, 6)
    cfg = maps[tau].config
    # A cell it left at most log_odds_max / log-odds of one hit…: gone τ·ln(L_max / threshold) after its
    # last hit, during which the surface moved 0.5 m/s times that, plus a cell's diagonal.
    reach = 0.5 * tau * math.log(cfg.log_odds_max / cfg.occupied_threshold) + 0.15
    xy = occupied_xy(maps[tau])
    assert len(xy) > 0 and np.all(near_surface(sc, t - SCAN_S, xy, reach))
    trail = occupied_xy(maps[0.0])
    assert trail[:, 0].max() > 7.5                           # where its front was at t = 0 (x = 8)


def test_static_walls_out_of_view_stay_while_a_glimpse_decays_2d():
    """A wall seen for 3 s is static: the vehicle then leaves it out of range for 20 τ and it is
    still there; a post glimpsed in two sweeps (0.1 s) has decayed."""
    tau = 2.0
    walls = scene([{'type': 'polyline', 'points': [[4.0, -3.0], [4.0, 3.0]], 'thickness': 0.3},
                   {'type': 'circle', 'center': [0.0, 6.5], 'radius': 0.3}])
    m = OccupancyMapper(SPEC, MapperConfig(decay_time_constant_s=tau))
    t = 0.0
    while t < 3.0:
        sweep(m, walls, t, pose=(0.0, -4.0, 0.0))            # the post is out of range (10.5 m)
        t = round(t + SCAN_S, 6)
    for _ in range(2):
        sweep(m, walls, t, pose=(0.0, -3.4, 0.0))            # the post at 9.6 m: two sweeps see it
        t = round(t + SCAN_S, 6)
    wall = occupied_xy(m)[occupied_xy(m)[:, 1] < 4.0]
    post = occupied_xy(m)[occupied_xy(m)[:, 1] > 5.0]
    assert len(wall) > 30 and len(post) > 0
    wr, wc = SPEC.world_to_cell(wall[:, 0], wall[:, 1])
    empty = scene([])
    t_end = t + 20 * tau
    while t < t_end:                                          # far away: nothing in range
        sweep(m, empty, t, pose=(15.0, -9.0, math.pi))
        t = round(t + 1.0, 6)
    assert m.occupied[wr, wc].all() and (m.evidence[wr, wc] == EVIDENCE_STATIC).all()
    pr, pc = SPEC.world_to_cell(post[:, 0], post[:, 1])
    assert not m.occupied[pr, pc].any()


def test_static_walls_out_of_view_stay_while_a_moving_body_decays_3d():
    """The sonar (uv_sim) looks at a wall for 3 s and at a sphere crossing in front of it, then
    turns away for 20 τ: the wall is still there, the sphere's voxels have gone."""
    tau = 2.0
    sc = parse_scene({'bounds': {'x_min': -2, 'y_min': -6, 'x_max': 16, 'y_max': 6},
                      'start': {'x': 0, 'y': 0, 'depth': 3.0}, 'goal': {'x': 15, 'y': 0, 'depth': 3.0},
                      'obstacles': [{'type': 'box', 'center': [10.0, 0.0, 3.0], 'size': [0.5, 8.0, 4.0]},
                                    {'type': 'sphere', 'center': [6.0, -3.0, 3.0], 'radius': 0.6,
                                     'motion': {'velocity': [0.0, 1.2, 0.0]}}]})
    sonar = Sonar(SonarConfig(range_max_m=15.0))
    m = LogOddsVoxelMap(VSPEC, MapperConfig(decay_time_constant_s=tau))
    mount = Mount('base_link', 'sonar_link')

    def ping(t: float, yaw: float) -> None:
        pose = Pose(0.0, 0.0, yaw, -3.0, (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
        pts = sonar.points(sc.at(t).solids, pose.position, np.array([0.0, 0.0, yaw]))[:, :3]
        m.integrate(Cloud('sonar_link', (0, 0), pts.astype(float), 15.0), pose, mount, t)

    t = 0.0
    while t < 3.0:
        ping(t, 0.0)
        t = round(t + PING_S, 6)
    k, r, c = np.nonzero(m.occupied)
    x, y, z = VSPEC.voxel_to_world(k, r, c)
    on_wall = (x > 9.5) & (x < 10.6)
    assert on_wall.sum() > 50
    assert (m.evidence[k[on_wall], r[on_wall], c[on_wall]] == EVIDENCE_STATIC).mean() > 0.95
    t_end = t + 20 * tau
    while t < t_end:
        ping(t, math.pi)                                      # looking back: open water
        t = round(t + PING_S, 6)
    k2, r2, c2 = np.nonzero(m.occupied)
    x2, _, _ = VSPEC.voxel_to_world(k2, r2, c2)
    assert np.all(x2 > 9.5)                                   # the sphere's voxels (x < 7) have gone
    still = m.occupied[k[on_wall], r[on_wall], c[on_wall]] & (m.evidence[k[on_wall], r[on_wall], c[on_wall]]
                                                               == EVIDENCE_STATIC)
    assert still.sum() == (m.evidence[k[on_wall], r[on_wall], c[on_wall]] == EVIDENCE_STATIC).sum()


# ---- the tracker's interface: returns, static cells, returns flagged moving ----------------------

def radar_scan(ranges: np.ndarray, t: float = 0.0) -> Scan:
    return Scan('radar_link', (int(t), 0), RADAR.angle_min_rad, RADAR.angle_increment_rad, ranges, 0.1, 10.0)


def test_returns_xyz_lie_on_the_scene_and_static_occupied_tells_walls_from_movers_2d():
    sc = scene([{'type': 'polyline', 'points': [[4.0, -3.0], [4.0, 3.0]], 'thickness': 0.3},
                {'type': 'circle', 'center': [-1.0, -8.0], 'radius': 0.5, 'motion': {'velocity': [0.0, 1.5]}}])
    m = OccupancyMapper(SPEC, MapperConfig())
    mount = PlanarMount(0.0, 0.0, 0.0)
    pose = Pose(0.0, 0.0, 0.0)
    t = 0.0
    while t < 4.0:
        r = RADAR.scan(sc.at(t).geometry, 0.0, 0.0, 0.0)
        m.integrate(radar_scan(r, t), pose, mount, t)
        t = round(t + SCAN_S, 6)
    r = RADAR.scan(sc.at(t).geometry, 0.0, 0.0, 0.0)
    pts, index = m.returns_xyz(radar_scan(r), pose, mount)
    assert np.array_equal(index, np.flatnonzero(np.isfinite(r) & (r >= 0.1) & (r <= 10.0)))
    assert np.all(pts[:, 2] == 0.0) and np.all(distance(sc.at(t).geometry, pts[:, :2]) < 1e-6)
    static = m.static_occupied(pts)
    mover = np.hypot(pts[:, 0] + 1.0, pts[:, 1] - (-8.0 + 1.5 * t)) < 0.6
    on_wall = np.abs(pts[:, 0] - 3.85) < 0.05
    assert mover.sum() > 3 and on_wall.sum() > 50
    assert not static[mover].any()                            # the mover's cells never stood still long
    assert static[on_wall].mean() > 0.9


@pytest.mark.parametrize('moving_hit', [0.85, 0.0])
def test_a_beam_flagged_moving_clears_on_its_way_but_marks_no_static_cell_2d(moving_hit):
    tau = 2.0
    m = OccupancyMapper(SPEC, MapperConfig(decay_time_constant_s=tau, log_odds_hit_moving=moving_hit))
    angles = np.array([0.0, 0.5])
    for i in range(20):                                       # 2 s at a wall along beam 0 at 6 m: static
        m.integrate_scan(0.0, 0.0, 0.0, angles, np.array([6.05, 3.0]), 10.0, t_s=i * SCAN_S)
    wr, wc = SPEC.world_to_cell(6.05, 0.0)
    assert m.evidence[wr, wc] == EVIDENCE_STATIC
    # Something in front of it at 3 m, flagged moving, for 3 s (longer than static_confirm_s).
    for i in range(20, 50):
        m.integrate_scan(0.0, 0.0, 0.0, angles, np.array([3.05, 3.0]), 10.0, t_s=i * SCAN_S,
                         moving=np.array([True, False]))
    fr, fc = SPEC.world_to_cell(3.05, 0.0)
    assert m.evidence[fr, fc] != EVIDENCE_STATIC
    assert m.occupied[fr, fc] == (moving_hit > 0)             # marked transient, or not at all
    assert not m.static_occupied(np.array([[3.05, 0.0, 0.0]]))[0]
    cr, cc = SPEC.world_to_cell(1.55, 0.0)
    assert m.log_odds[cr, cc] <= MapperConfig().free_threshold        # cleared on its way
    assert m.static_occupied(np.array([[6.05, 0.0, 0.0]]))[0]         # the wall it hides stays
    # It leaves (beam 0 silent, out of view): its cell decays, it was never static.
    for i in range(50, 50 + int(3 * tau / SCAN_S)):
        m.integrate_scan(0.0, 0.0, 0.0, angles[1:], np.array([3.0]), 10.0, t_s=i * SCAN_S)
    assert not m.occupied[fr, fc] and m.occupied[wr, wc]


def test_a_return_flagged_moving_marks_no_static_voxel_3d():
    m = LogOddsVoxelMap(VSPEC, MapperConfig(decay_time_constant_s=2.0))
    mount = Mount('base_link', 'sonar_link')
    pose = Pose(0.0, 0.0, 0.0, -3.0)
    pts = np.array([[3.1, 0.1, -0.1], [6.1, 2.1, 0.4]])      # in the sonar's frame
    for i in range(20):
        cloud = Cloud('sonar_link', (0, 0), pts, 15.0)
        m.integrate(cloud, pose, mount, i * PING_S, moving=np.array([True, False]))
    world, index = m.returns_xyz(Cloud('sonar_link', (0, 0), pts, 15.0), pose, mount)
    assert list(index) == [0, 1] and world == pytest.approx(pts + [0.0, 0.0, -3.0])
    assert list(m.static_occupied(world)) == [False, True]
    assert m.occupied[VSPEC.world_to_voxel(*world[0])]        # transient, decaying
    before = VSPEC.world_to_voxel(1.6, 0.05, -3.05)           # on the flagged ray's way: cleared
    assert m.log_odds[before] < 0.0
    far = Cloud('sonar_link', (0, 0), np.array([[30.0, 0.0, 0.0]]), 15.0)
    assert len(m.returns_xyz(far, pose, mount)[1]) == 0       # beyond the range: no return that marks


def test_the_pipeline_decays_by_the_readings_stamps_and_refuses_a_mask_of_the_wrong_length():
    from dataclasses import fields

    from uv_common.frames import MountTable
    from uv_planning.mapper import PipelineConfig, make_mapper
    from uv_planning.voxel import VoxelGridConfig
    v = {f.name: f.default for cls in (MapperConfig, PipelineConfig, VoxelGridConfig) for f in fields(cls)}
    v.update(x_min=-2.0, y_min=-10.0, x_max=20.0, y_max=10.0, mode='2d', decay_time_constant_s=4.0)
    p = make_mapper(v, MountTable('base_link', []))
    odom_s = 0.0
    for t, r in ((1.0, 5.05), (1.1, 5.05), (6.0, np.inf)):    # two hits, then 4.9 s later a silent beam
        while odom_s <= t + 0.1:                              # odometry at 10 Hz, still at the origin
            p.take_odometry(odom_s, Pose(0.0, 0.0, 0.0))
            odom_s = round(odom_s + 0.1, 6)
        sec = int(t)
        out = p.take_reading(Scan('base_link', (sec, int(round((t - sec) * 1e9))), 0.0, 0.0, np.array([r]), 0.1, 8.0))
        assert len(out.integrated) == 1, out
    m = p.map
    rc = SPEC.world_to_cell(5.05, 0.0)
    assert m.clock_s == pytest.approx(6.0)
    l0 = 0.85 * (1.0 + math.exp(-0.1 / 4.0))
    # the last scan's beam passed the cell: a miss after the decay from 1.1 s to 6.0 s
    assert m.log_odds[rc] == pytest.approx(l0 * math.exp(-4.9 / 4.0) - 0.4, rel=1e-4)
    with pytest.raises(ValueError, match='2 flags for a reading of 1 beams'):
        m.integrate(Scan('base_link', (7, 0), 0.0, 0.0, np.array([3.0]), 0.1, 8.0), Pose(0.0, 0.0, 0.0),
                    PlanarMount(0.0, 0.0, 0.0), 7.0, moving=np.array([True, False]))
