"""The installed package is laid out as ROS 2 expects (ament index, share/, executables)."""

import shutil
import sys
from pathlib import Path

import pytest
from conftest import ROOT

PREFIX = Path(sys.prefix)
EXECUTABLES = ['vehicle_sim', 'mapper', 'planner', 'regulator', 'run_scenario', 'bag_record',
               'bag_play', 'plot_run', 'run_campaign']


@pytest.mark.skipif(not (PREFIX / 'share' / 'uv_navigation').exists(),
                    reason='package not installed into this interpreter (make test installs it)')
def test_pip_install_puts_ament_index_share_and_executables_in_place():
    assert (PREFIX / 'share/ament_index/resource_index/packages/uv_navigation').is_file()
    assert (PREFIX / 'share/uv_navigation/package.xml').read_text() == (ROOT / 'package.xml').read_text()
    for f in ('vehicle_sim', 'mapper', 'planner', 'regulator'):
        assert (PREFIX / f'share/uv_navigation/config/{f}.yaml').is_file()
    assert (PREFIX / 'share/uv_navigation/config/scenes/fig3d.yaml').is_file()
    for exe in EXECUTABLES:
        assert shutil.which(exe, path=str(PREFIX / 'bin')), exe


def test_setup_cfg_sends_scripts_where_ros2_run_looks():
    text = (ROOT / 'setup.cfg').read_text()
    assert 'script_dir=$base/lib/uv_navigation' in text
    assert 'install_scripts=$base/lib/uv_navigation' in text


def _setup_packages() -> list[str]:
    """The ``packages=`` of setup.py: its list, or what its ``find_packages(...)`` call finds."""
    import ast

    import setuptools
    tree = ast.parse((ROOT / 'setup.py').read_text())
    kw = next(k for n in ast.walk(tree) if isinstance(n, ast.Call) for k in n.keywords if k.arg == 'packages')
    if isinstance(kw.value, ast.Call):
        args = {k.arg: ast.literal_eval(k.value) for k in kw.value.keywords}
        return setuptools.find_packages(str(ROOT), **args)
    return ast.literal_eval(kw.value)


def test_setup_installs_every_package_and_sub_package():
    """A sub-package (a folder of uv_* with __init__.py) missing from setup.py would be left out
    of the installed package."""
    found = sorted('.'.join(p.parent.relative_to(ROOT).parts) for p in ROOT.glob('uv_*/**/__init__.py'))
    assert sorted(_setup_packages()) == found
