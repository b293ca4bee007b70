"""The example plug-in package (examples/toy_plugin) installs with pip and adds
a vehicle and a method to mjcbf through its entry points alone."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, mjcbf
from mjcbf.controllers import METHODS
from mjcbf.vehicles import VEHICLES
scene = mjcbf.load_scene({"name": "toy", "dynamics": "toy_square", "method": "straight",
                          "duration": 30.0,
                          "agents": [{"position": [-3.0, 0.0], "goal": [3.0, 0.0]}]})
res = mjcbf.run(scene)
plate = res.world.model.geom("agent0/plate")
print(json.dumps({"methods": METHODS.names(), "vehicles": VEHICLES.names(),
                  "success": res.metrics["success"], "plate": float(plate.size[0])}))
"""


@pytest.mark.slow
def test_the_example_plugin_installs_and_registers(tmp_path):
    target = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--target", str(target),
                          str(ROOT / "examples" / "toy_plugin")],
                         capture_output=True, text=True, timeout=300)
    assert pip.returncode == 0, pip.stderr
    env = dict(os.environ, PYTHONPATH=str(target), MUJOCO_GL="egl")
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         env=env, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert "straight" in got["methods"] and "toy_square" in got["vehicles"]
    assert got["success"] and got["plate"] == pytest.approx(0.35)
