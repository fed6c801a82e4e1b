import shutil
import subprocess
import sys

from conftest import ROOT


def test_ruff_clean():
    ruff = shutil.which('ruff') or str(__import__('pathlib').Path(sys.executable).parent / 'ruff')
    proc = subprocess.run([ruff, 'check', str(ROOT)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
