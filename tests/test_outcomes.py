"""Every outcome of a run comes from a real run, appears in metrics.json and
in the summary's first line; ``mjcbf run --check`` gates on it."""

from __future__ import annotations

import json

import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.cli.run import summary

BLOCKED = {  # a wall between the agent and its goal: it stops in front of it
    "name": "wall", "duration": 30.0,
    "agents": [{"position": [-2.0, 0.0], "goal": [2.0, 0.0]}],
    "obstacles": [{"shape": "box", "position": [0.0, 0.0], "size": [0.2, 6.0]}]}


def _outcome(scene, **kwargs):
    m = mjcbf.run(scene, **kwargs).metrics
    assert m["outcome"] in summary(m).splitlines()[0]
    assert m["outcome_reason"] in summary(m).splitlines()[0]
    json.dumps(m, allow_nan=False, default=str)
    return m


def test_success():
    m = _outcome(mjcbf.load_scene("scenes/circle2.toml"))
    assert m["outcome"] == "success" and m["success"]
    assert f"{m['episode_time']:.2f} s" in m["outcome_reason"]


def test_timeout_names_the_farthest_agent():
    m = _outcome(mjcbf.load_scene("scenes/circle4.toml", overrides=["duration=3"]))
    assert m["outcome"] == "timeout" and "4 of 4 agents not at their goal" in m["outcome_reason"]


def test_deadlock():
    m = _outcome(mjcbf.load_scene(BLOCKED))
    assert m["outcome"] == "deadlock" and m["deadlock"] and "stalled agents" in m["outcome_reason"]


def test_infeasible_hvo():
    scene = mjcbf.load_scene({"name": "c8", "formation": {"kind": "circle", "agents": 8,
                                                           "radius": 5.0, "noise_std": 0.005}},
                             method="hvo", seed=1)
    m = _outcome(scene)
    assert m["outcome"] == "infeasible" and m["infeasible_stop"]
    assert "had no solution" in m["outcome_reason"]


def test_diverged_wheeled_car_reports_the_time_it_diverged():
    scene = mjcbf.load_scene("scenes/circle8.toml", overrides=["dynamics=ackermann"])
    m = _outcome(scene)
    assert m["outcome"] == "diverged" and m["diverged"]
    assert m["sim_time"] > 1.0      # not the reset state's time


def test_interrupted():
    def stop(world, data, step, snapshot):
        if step == 10:
            raise KeyboardInterrupt

    m = _outcome(mjcbf.load_scene("scenes/circle4.toml"), on_step=stop)
    assert m["outcome"] == "interrupted" and m["interrupted"] and m["steps"] == 10


@pytest.mark.parametrize("method,status", [("cbfvo", 0), ("vo", 1)])
def test_check_exits_non_zero_unless_a_collision_free_success(method, status, tmp_path, capsys):
    # VO has MuJoCo contacts on the 4-agent swap; CBF-VO has none.
    code = main(["run", "scenes/circle4.toml", "--method", method, "--check", "--quiet",
                 "--out", str(tmp_path / "run")])
    assert code == status
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert (m["collisions"] > 0) == (status == 1)
    if status:
        assert "check failed" in capsys.readouterr().err


def test_provenance_and_agent_params_are_recorded(tmp_path):
    scene = mjcbf.load_scene("scenes/circle2.toml")
    out = mjcbf.write_run(mjcbf.run(scene), scene, tmp_path / "run")
    m = json.loads((out / "metrics.json").read_text())
    prov = m["provenance"]
    assert prov["mjcbf"] == mjcbf.__version__ and prov["python"]
    assert {"mujoco", "dm-control", "piqp", "numba", "numpy"} <= set(prov["packages"])
    assert all(prov["packages"][k] for k in ("mujoco", "piqp", "numba", "numpy"))
    # (the machine's numerics: why two machines' runs differ in their last bits)
    assert set(prov["numerics"]) == {"mode", "cpu", "numpy_loop", "blas_core", "piqp_build",
                                     "numba_cpu"}
    assert prov["numerics"]["piqp_build"].startswith("piqp_python")
    (group,) = m["agent_params"]
    assert group["agents"] == [0, 1] and group["params"]["u_max"] == 1.0
    assert group["params"]["tcol_horizon"] == "inf"      # strict JSON: non-finite as strings
    doc = json.loads((out / "scene.json").read_text())
    assert doc["provenance"]["mjcbf"] == mjcbf.__version__
