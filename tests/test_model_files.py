"""Where vehicles find their MJCF files: mjcbf's models/ (installed or from a
source checkout), beside a vehicle's own module, or an explicit path."""

from __future__ import annotations

import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

from mjcbf.vehicles import Vehicle, get_vehicle, model_path

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["double_integrator", "bicycle", "ackermann"])
def test_built_in_vehicles_find_their_mjcf_in_models(name):
    cls = get_vehicle(name)
    path = cls.model_path()
    assert path.is_file() and path.parent.name == "models"
    assert path == model_path(cls.model_file)


class _Declared(Vehicle):
    """Only the class attributes :meth:`Vehicle.model_path` reads."""

    name = "declared"
    nu = 2
    model_file = "nowhere.xml"


def test_model_path_order_absolute_then_model_dir_then_beside_then_models(tmp_path):
    class Absolute(_Declared):
        model_file = str(tmp_path / "car.xml")

    class InDir(_Declared):
        model_file = "car.xml"
        model_dir = tmp_path

    class Beside(_Declared):
        model_file = Path(__file__).name      # this test module stands in for an XML

    assert Absolute.model_path() == tmp_path / "car.xml"
    assert InDir.model_path() == tmp_path / "car.xml"
    assert Beside.model_path() == Path(__file__).resolve()
    # Not beside this test module: mjcbf's models/.
    assert _Declared.model_path() == model_path("nowhere.xml")


# The copy runs without site processing (-S): no .pth file, so the editable
# install's finder (which maps mjcbf.models onto models/) is not there; the
# interpreter's site-packages are added as plain path entries for the
# third-party packages only.
_CHECK = """
import importlib.util, runpy, sys
sys.path[:0] = [{root!r}]
sys.path.extend({site!r})
import mjcbf
from mjcbf.vehicles.base import model_path
assert mjcbf.__file__.startswith({root!r}), mjcbf.__file__
assert importlib.util.find_spec("mjcbf.models") is None
p = model_path("disc_agent.xml")
assert p.is_file() and str(p).startswith({root!r}), p
print("MODEL", p)
sys.argv = ["mjcbf", "--help"]
runpy.run_module("mjcbf", run_name="__main__", alter_sys=True)
"""


def test_source_checkout_runs_without_install(tmp_path):
    root = tmp_path / "checkout"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "mjcbf", root / "mjcbf", ignore=ignore)
    shutil.copytree(REPO / "models", root / "models", ignore=ignore)
    site_dirs = [d for d in site.getsitepackages() if Path(d).is_dir()]
    code = _CHECK.format(root=str(root), site=site_dirs)
    proc = subprocess.run([sys.executable, "-S", "-c", code], cwd=root, capture_output=True,
                          text=True, env={"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"},
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f"MODEL {root / 'models' / 'disc_agent.xml'}" in proc.stdout
    assert "usage" in proc.stdout.lower()
