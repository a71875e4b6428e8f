"""Without the ``real`` extra everything imports, and each adapter says what to install."""

import subprocess
import sys

import numpy as np
import pytest

from decograsp.errors import MissingDependency
from decograsp.objects.board import MarkerBoard
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.units import BaseFromTable
from decograsp.robots.ur5_rtde import UR5Robot

VENDOR = ("rtde_control", "rtde_receive", "pyrealsense2", "pymodbus", "cv2", "rerun")

IMPORT_ALL = f"""
import importlib, pkgutil, sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {VENDOR!r}:
            raise ImportError(f"blocked: {{name}}")
sys.meta_path.insert(0, Block())
import decograsp
names = [m.name for m in pkgutil.walk_packages(decograsp.__path__, "decograsp.")]
for name in names:
    importlib.import_module(name)
from typer.testing import CliRunner
from decograsp.cli import app
for command in ([], ["calibrate"], ["run-real"], ["demo"]):
    result = CliRunner().invoke(app, [*command, "--help"])
    assert result.exit_code == 0, (command, result.output)
print(len(names))
"""


@pytest.mark.slow
def test_every_module_and_the_cli_work_with_the_vendor_sdks_absent() -> None:
    done = subprocess.run(
        [sys.executable, "-c", IMPORT_ALL], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.split()[-1]) > 50  # the walk really found the package


@pytest.mark.parametrize("module", ["rtde_control", "rtde_receive", "cv2"])
def test_each_adapter_names_the_extra_when_its_sdk_is_missing(
    module: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # (pymodbus and pyrealsense2: test_rg2.py and test_realsense.py)
    monkeypatch.setitem(sys.modules, module, None)  # `import module` now raises ImportError
    if module.startswith("rtde"):
        robot = UR5Robot("ur", RG2Gripper("box"), BaseFromTable.planar(0, 0, 0, 0), np.zeros(6))
        attempt = robot.connect
    else:
        attempt = MarkerBoard().image
    with pytest.raises(MissingDependency, match=r"pip install 'decograsp\[real\]'"):
        attempt()
