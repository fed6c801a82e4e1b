"""Overrides and parameter files of the wrong shape are refused before a run, with one line
(issue 24): empty values, lists where a number goes, mappings, YAML tags, undeclared names."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from conftest import CONFIG

from uv_sim.tools.run_config import BadInput, check_overrides, check_params_dir, parse_overrides
from uv_sim.tools.runner import declared_parameters

TABLES = declared_parameters()

BAD_VALUES = ['', '~', '[1.0, a]', '[]', '{a: 1.0}', '!!binary aGVsbG8=', 'abc', 'true']


@pytest.mark.parametrize('value', BAD_VALUES)
def test_set_value_of_the_wrong_type_is_refused(value: str) -> None:
    overrides = parse_overrides([f'planner.passing_distance_m={value}'])
    with pytest.raises(BadInput, match='planner.passing_distance_m'):
        check_overrides(overrides, TABLES)


@pytest.mark.parametrize('item', ['planner.heuristic=', 'planner.heuristic=manhattan',
                                  'mapper.radar_mount_xyz={x: 0.0}', 'mapper.radar_mount_xyz=[0, 0]',
                                  'regulator.nonexistent=1.0'])
def test_other_bad_overrides_are_refused(item: str) -> None:
    with pytest.raises(BadInput):
        check_overrides(parse_overrides([item]), TABLES)


def test_an_integer_for_a_float_is_that_float() -> None:
    overrides = parse_overrides(['planner.passing_distance_m=3', 'mapper.radar_mount_xyz=[0, 1, 0]'])
    check_overrides(overrides, TABLES)
    value = overrides['planner']['passing_distance_m']
    assert value == 3.0 and isinstance(value, float)
    assert overrides['mapper']['radar_mount_xyz'] == [0.0, 1.0, 0.0]


@pytest.mark.parametrize('value', ['{a: 1.0}', '[1.0, "a"]', '~', '!!binary aGVsbG8=', '[]'])
def test_params_file_value_of_the_wrong_shape_names_file_and_parameter(tmp_path: Path, value: str) -> None:
    for f in CONFIG.glob('*.yaml'):
        shutil.copy(f, tmp_path / f.name)
    text = (tmp_path / 'regulator.yaml').read_text().splitlines()
    text = [(line.split(':')[0] + f': {value}') if line.strip().startswith('v_max_mps:') else line for line in text]
    (tmp_path / 'regulator.yaml').write_text('\n'.join(text) + '\n')
    with pytest.raises(BadInput) as e:
        check_params_dir(tmp_path, TABLES)
    assert 'regulator.yaml' in str(e.value) and 'v_max_mps' in str(e.value) and '\n' not in str(e.value)


def test_shipped_parameter_files_pass() -> None:
    check_params_dir(CONFIG, TABLES)
    check_params_dir(CONFIG / '3d', TABLES)


def test_a_node_refuses_a_parameter_it_does_not_declare(ros) -> None:
    """A mapping where a value was meant arrives as ``v_max_mps.a``: refused at start-up by name."""
    from rclpy.parameter import Parameter

    from uv_common.ros import ParameterError
    from uv_control.regulator_node import RegulatorNode
    with pytest.raises(ParameterError, match=r"v_max_mps\.a.*mapping where the value of 'v_max_mps'"):
        RegulatorNode(context=ros.context, parameter_overrides=[Parameter('v_max_mps.a', value=1.0)])
