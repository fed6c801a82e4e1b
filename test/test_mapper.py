"""The plain mapping pipeline (uv_planning.mapper.Mapper) without ROS, 2-D and 3-D: readings wait for
odometry and are integrated at the pose interpolated at their stamp (checked against the geometry of
the return), the publish schedule, the drops; the one distance-to-cost step; the one pose history."""

import math

import numpy as np
import pytest

from uv_common.frames import Mount, MountTable, Pose, PoseHistory
from uv_planning.grid import LETHAL, SOFT_MAX, UNKNOWN, VIRTUAL, VISITED, CellMarks, layer_costmap, layer_costmap_numpy
from uv_planning.mapper import Mapper, PipelineConfig, make_mapper
from uv_planning.mapping import MapperConfig, OccupancyMapper, Scan
from uv_planning.voxel import Cloud, LogOddsVoxelMap

BOUNDS = {'x_min': 0.0, 'y_min': 0.0, 'x_max': 10.0, 'y_max': 10.0}


def values(mode='2d', **over):
    from dataclasses import fields

    from uv_planning.voxel import VoxelGridConfig
    v = {f.name: f.default for cls in (MapperConfig, PipelineConfig, VoxelGridConfig) for f in fields(cls)}
    return {**v, **BOUNDS, 'mode': mode, 'resolution_m': 0.1 if mode == '2d' else 0.25, 'depth_max_m': 8.0, **over}


def mapper(mode='2d', mounts=(), **over) -> Mapper:
    return make_mapper(values(mode, **over), MountTable('base_link', list(mounts)))


def stamp(t_s: float) -> tuple[int, int]:
    sec = int(math.floor(t_s))
    return sec, int(round((t_s - sec) * 1e9))


def scan(t_s, ranges, frame='base_link', angle_min=0.0, increment=0.01) -> Scan:
    return Scan(frame, stamp(t_s), angle_min, increment, np.asarray(ranges, float), 0.1, 8.0)


def hottest_cell(m: Mapper) -> tuple[int, ...]:
    lo = m.map.log_odds
    return tuple(int(i) for i in np.unravel_index(np.argmax(lo), lo.shape))


def test_make_mapper_chooses_the_map_once():
    assert isinstance(mapper('2d').map, OccupancyMapper)
    assert isinstance(mapper('3d').map, LogOddsVoxelMap)


def test_2d_scan_waits_for_odometry_and_integrates_at_the_interpolated_pose():
    m = mapper()
    m.take_odometry(1.0, Pose(3.0, 5.0, 0.0))
    out = m.take_reading(scan(1.5, [2.0]))                       # one beam straight ahead
    assert out.integrated == [] and len(m.pending) == 1          # odometry has not reached 1.5 s
    out = m.take_odometry(2.0, Pose(5.0, 5.0, math.pi / 2))
    assert out.integrated == [((1, 500_000_000), 'base_link')] and m.integrated == 1
    # At 1.5 s the vehicle was at (4, 5) facing 45°: the return is 2 m along that heading.
    x, y = 4.0 + 2.0 * math.cos(math.pi / 4), 5.0 + 2.0 * math.sin(math.pi / 4)
    assert hottest_cell(m) == tuple(int(v) for v in m.map.spec.world_to_cell(x, y))
    assert [p.stamp for p in out.publications] == [(1, 500_000_000)]       # the first: published


def test_3d_cloud_integrates_at_the_interpolated_pose_through_the_mount():
    sonar = Mount.from_xyz_rpy('base_link', 'sonar_link', [0.5, 0.0, 0.0], [0.0, 0.0, 0.0])
    m = mapper('3d', mounts=[sonar])
    yaw0, yaw1 = 0.0, math.pi / 2
    q = [(0.0, 0.0, math.sin(a / 2), math.cos(a / 2)) for a in (yaw0, yaw1)]
    m.take_odometry(1.0, Pose(2.0, 5.0, yaw0, -2.0, q[0]))
    m.take_odometry(2.0, Pose(4.0, 5.0, yaw1, -4.0, q[1]))
    out = m.take_reading(Cloud('sonar_link', stamp(1.5), np.array([[3.0, 0.0, 0.0]]), 20.0))
    assert out.integrated == [((1, 500_000_000), 'sonar_link')]
    # At 1.5 s: at (3, 5, -3) facing 45°; the sonar 0.5 m ahead, the return 3 m beyond it.
    d = 3.5
    x, y, z = 3.0 + d * math.cos(math.pi / 4), 5.0 + d * math.sin(math.pi / 4), -3.0
    want = tuple(int(v) for v in m.map.spec.world_to_voxel(x, y, z))
    assert hottest_cell(m) == want
    layers = out.publications[0].layers
    assert layers.points is not None and layers.costmap.shape == m.map.grid.shape
    assert m.map.spec.layer_of_depth(3.0) == want[0]          # the layer at the vehicle's depth


def test_publish_schedule_on_change_and_at_the_rate_of_reading_time():
    m = mapper(publish_rate_hz=2.0)
    published = []
    for k in range(30):
        t = 0.1 * (k + 1)
        m.take_odometry(t, Pose(5.0, 5.0, 0.0))
        # Ahead nothing within range; behind, a wall seen twice (occupied at the second), else no return.
        ranges = [math.inf, 3.0 if k in (20, 21) else math.nan]
        out = m.take_reading(scan(t, ranges, increment=math.pi))
        published += [p.stamp_s for p in out.publications]
        assert all(p.stamp == stamp(t) for p in out.publications)
    # Free space only clears: the 2 Hz schedule (0.1, 0.6, ...); the second hit makes the wall
    # occupied and is published at once (2.2 s), the schedule goes on from there.
    assert published == pytest.approx([0.1, 0.6, 1.1, 1.6, 2.1, 2.2, 2.7])


def test_drops_are_counted_with_their_reasons():
    tilted = Mount.from_xyz_rpy('base_link', 'tilted_link', [0.0, 0.0, 0.0], [0.3, 0.0, 0.0])
    m = mapper(mounts=[tilted], max_scan_lead_s=1.0)
    m.take_odometry(10.0, Pose(5.0, 5.0, 0.0))
    assert 'frame "laser" has no mount' in m.take_reading(scan(10.0, [1.0], frame='laser')).dropped[0]
    assert 'not a horizontal scan' in m.take_reading(scan(10.0, [1.0], frame='tilted_link')).dropped[0]
    assert m.take_reading(scan(5.0, [1.0])).dropped == ['no odometry near its stamp']
    assert m.take_reading(scan(50.0, [1.0])).dropped == ['stamped 40 s after the newest odometry']
    assert m.drop('no ranges').dropped == ['no ranges']
    assert (m.integrated, m.dropped) == (0, 5)
    for k in range(51):                                          # the queue holds 50
        out = m.take_reading(scan(10.5 + 0.001 * k, [1.0]))
    assert out.dropped == ['no odometry up to its stamp'] and m.dropped == 6


def test_odometry_time_going_back_resets_the_queue_and_the_history():
    m = mapper()
    m.take_odometry(10.0, Pose(5.0, 5.0, 0.0))
    m.take_reading(scan(10.5, [1.0]))
    out = m.take_odometry(1.0, Pose(5.0, 5.0, 0.0))
    assert out.odometry and 'reset' in out.odometry[0]
    assert len(m.pending) == 0 and m.poses.latest_s == 1.0


def test_a_changed_passing_distance_recomputes_the_distance_field():
    m = mapper()
    m.take_odometry(1.0, Pose(2.0, 5.0, 0.0))
    for k in range(3):
        m.take_odometry(1.1 + 0.1 * k, Pose(2.0, 5.0, 0.0))
        m.take_reading(scan(1.1 + 0.1 * k, [3.0]))
    assert m.map.occupied.any()
    m.configure(m.config, MapperConfig(passing_distance_m=0.5, soft_cost_distance_m=0.0))
    r, c = (int(v) for v in m.map.spec.world_to_cell(5.0 - 1.0, 5.0))      # 1 m from the wall
    assert m.map.distance_m[r, c] == pytest.approx(0.5) and m.map.costmap()[r, c] != VIRTUAL


# ---- the one distance-to-cost step ---------------------------------------------------------------

def test_distance_to_cost_follows_the_ramp():
    d = np.array([[0.0, 1.99, 2.0, 2.5, 2.99, 3.0, 9.0]], np.float32)
    occupied = d == 0.0
    assert layer_costmap(d, occupied, 2.0, 1.0).tolist() == [[LETHAL, VIRTUAL, SOFT_MAX, 49, 1, 0, 0]]
    log_odds = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0]], np.float32)       # one cell seen free
    marks = CellMarks(np.array([[False, True]]), np.zeros(1, np.int64), np.array([0, 1, 0, 1, 0, 0, 1]))
    got = layer_costmap(d, occupied, 2.0, 1.0, log_odds, -0.3, marks)
    assert got.tolist() == [[LETHAL, VIRTUAL, SOFT_MAX, VISITED, 1, 0, VISITED]]
    assert layer_costmap(d, occupied, 2.0, 1.0, log_odds, -0.3)[0, 6] == UNKNOWN
    assert math.ceil(SOFT_MAX * 0.5) == 49                           # halfway along the 1 m ramp


@pytest.mark.parametrize('shape', [(40, 50), (6, 40, 50)])
def test_compiled_distance_to_cost_equals_numpy_in_2d_and_3d(shape):
    rng = np.random.default_rng(3)
    d = rng.uniform(0.0, 4.0, shape).astype(np.float32)
    d.ravel()[:6] = [np.nextafter(np.float32(2.0), -1), 2.0, np.nextafter(np.float32(2.0), 9), 3.0, 0.0, 1.3]
    occupied = rng.random(shape) < 0.05
    log_odds = rng.uniform(-1.0, 1.0, shape).astype(np.float32)
    log_odds.ravel()[:3] = [np.nextafter(np.float32(-0.3), -1), np.float32(-0.3), np.nextafter(np.float32(-0.3), 1)]
    marks = CellMarks(rng.random((5, 6)) < 0.3, rng.integers(0, 5, shape[-2]), rng.integers(0, 6, shape[-1]))
    for passing, soft in ((2.0, 1.0), (1.3, 0.7), (2.0, 0.0)):
        for lo in (None, log_odds):
            for m in (None, marks):
                np.testing.assert_array_equal(layer_costmap(d, occupied, passing, soft, lo, -0.3, m),
                                              layer_costmap_numpy(d, occupied, passing, soft, lo, -0.3, m))


# ---- the one pose history --------------------------------------------------------------------------

def test_pose_history_interpolates_position_yaw_and_orientation():
    h = PoseHistory()
    q = [(0.0, 0.0, math.sin(a / 2), math.cos(a / 2)) for a in (3.0, -3.0)]
    h.add(1.0, Pose(0.0, 0.0, 3.0, -1.0, q[0]))
    h.add(2.0, Pose(2.0, 4.0, -3.0, -3.0, q[1]))
    p = h.at(1.5, 0.1)
    assert (p.x, p.y, p.z) == pytest.approx((1.0, 2.0, -2.0))
    assert abs(p.yaw) == pytest.approx(math.pi, abs=0.15)          # the shorter way, through ±π
    r = p.rotation()                                                 # the orientation agrees
    assert math.atan2(r[1, 0], r[0, 0]) == pytest.approx(math.atan2(math.sin(p.yaw), math.cos(p.yaw)), abs=1e-6)
    assert h.at(2.05, 0.1) == Pose(2.0, 4.0, -3.0, -3.0, q[1]) and h.at(3.0, 0.1) is None
