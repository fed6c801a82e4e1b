"""The closed loop end to end: the paper's four scenes, a walled-off goal, separate processes."""

import math

import pytest
from conftest import SCENES, TEST_SCENES

from uv_sim.tools.run_config import BadInput, parse_overrides
from uv_sim.tools.runner import run_as_processes, run_scenario


@pytest.mark.parametrize('scene', ['fig3a', 'fig3b', 'fig3c', 'fig3d'])
def test_paper_scene_is_reached_with_clearance(scene):
    r = run_scenario(SCENES / f'{scene}.yaml', timeout_s=200.0)
    assert r.reached_goal, r.to_json()
    assert not r.collision
    assert r.min_clearance_m >= 2.0, r.to_json()                 # the passing distance
    assert r.time_to_goal_s is not None and r.time_to_goal_s > 20.0
    # At about the 1 m/s speed limit, not weaving: a yaw limit cycle once halved the speed.
    assert r.time_to_goal_s <= 1.5 * r.path_length_m / 1.0, r.to_json()
    assert r.exit_code == 0


def test_start_inside_the_passing_distance_backs_away_and_reaches_the_goal():
    r = run_scenario(TEST_SCENES / 'start_inside.yaml', timeout_s=200.0)
    start_clearance = math.hypot(1.2, 1.2) - 0.4 - 1e-3         # from (2, 2) to the post of radius 0.4
    assert r.reached_goal and not r.collision, r.to_json()
    assert r.min_clearance_m >= start_clearance, r.to_json()     # never closer than it started


def test_narrow_gap_is_passed_at_the_passing_distance():
    r = run_scenario(TEST_SCENES / 'narrow_gap.yaml', timeout_s=200.0)
    assert r.reached_goal and not r.collision, r.to_json()
    assert r.min_clearance_m >= 2.0, r.to_json()


def test_walled_off_goal_is_not_reached_and_the_vehicle_stops():
    r = run_scenario(TEST_SCENES / 'walled_goal.yaml', timeout_s=200.0)
    assert not r.reached_goal and not r.collision, r.to_json()
    assert r.end_reason.startswith('unreachable'), r.to_json()
    assert r.final_speed_mps < 0.1
    assert r.exit_code == 1


def test_a_run_past_its_wall_clock_limit_ends_with_that_reason():
    """The limit holds while messages keep coming (the executor's spin may not return between them)."""
    r = run_scenario(SCENES / 'fig3a.yaml', timeout_s=200.0, wall_timeout_s=0.5)
    assert r.end_reason == 'wall-clock timeout' and not r.reached_goal, r.to_json()
    assert 0.5 <= r.wall_time_s < 5.0 and r.sim_time_s < 30.0, r.to_json()


def test_bad_input_is_refused(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('bounds: {x_min: 0}\n')
    with pytest.raises(BadInput, match='bad.yaml'):
        run_scenario(bad)
    with pytest.raises(BadInput, match='NODE.PARAM=VALUE'):
        parse_overrides(['nonsense'])
    with pytest.raises(BadInput, match='planner'):
        run_scenario(SCENES / 'fig3a.yaml', overrides={'planner': {'max_speed_mps': -1.0}})


def test_separate_processes_with_the_real_config_files(tmp_path):
    r = run_as_processes(SCENES / 'fig3a.yaml', real_time_factor=5.0, timeout_s=200.0,
                         log_dir=tmp_path)
    logs = {p.name: p.read_text()[-2000:] for p in tmp_path.glob('*.log')}
    assert r.reached_goal and not r.collision, (r.to_json(), logs)
    assert r.min_clearance_m >= 2.0


@pytest.mark.parametrize('args, says', [
    (['--set', 'planner.bogus=1'], "planner has no parameter 'bogus'"),
    (['--set', 'nobody.x=1'], 'NODE one of'),
    (['--set', 'vehicle_sim.scene_file=other.yaml'], 'chosen with --scene'),
    (['--params-dir', '/no/such/dir'], 'no such folder'),
    (['--timeout-s', 'nan'], 'positive number'),
    (['--timeout-s', '0'], 'positive number'),
    (['--wall-timeout-s', '0'], 'positive number'),
    (['--wall-timeout-s', 'inf'], 'positive number'),
    (['--plot', 'x.png'], '--plot needs --bag'),
    (['--bag', '/proc/uv_bag'], 'cannot write'),
    (['--bag', 'BAG', '--plot', '/no/such/dir/x.png'], 'does not exist'),
])
def test_run_scenario_refuses_bad_input_before_running(args, says, capsys, tmp_path):
    from uv_sim.tools.scenario import main
    args = [str(tmp_path / 'bag') if a == 'BAG' else a for a in args]
    with pytest.raises(SystemExit) as exit_:
        main(['--scene', str(SCENES / 'fig3a.yaml'), '--json', *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(err) == 1 and says in err[0], err


def test_run_scenario_refuses_a_params_file_that_does_not_parse(capsys, tmp_path):
    from uv_sim.tools.scenario import main
    (tmp_path / 'planner.yaml').write_text('planner: [unclosed\n')
    with pytest.raises(SystemExit) as exit_:
        main(['--scene', str(SCENES / 'fig3a.yaml'), '--params-dir', str(tmp_path)])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and 'planner.yaml: not a YAML file' in err
