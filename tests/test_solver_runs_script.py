"""scripts/solver_runs.py: its replay sees no difference between a controller
and itself, its gap measure, and one scene's row."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script(name: str):
    sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["circle2", "cars2"])   # (cars: a speed in data.act)
def test_the_replay_of_a_controller_against_itself_is_zero(name):
    from mjcbf.controllers import make_controller

    rc, sr = _script("replay_check"), _script("solver_runs")
    scene = sr.scene_of(name, "piqp")
    make = lambda w: make_controller(scene.method, w)   # noqa: E731
    same = rc.replay_worlds(scene, scene, make, make, steps=60)
    assert same["steps"] == 60 and same["max"] == 0.0 and same["mean"] == 0.0


def test_the_replay_sees_the_other_solver():
    from mjcbf.controllers import make_controller

    rc, sr = _script("replay_check"), _script("solver_runs")
    scene = sr.scene_of("circle2", "piqp")
    make = lambda w: make_controller(scene.method, w)   # noqa: E731
    exact = sr.scene_of("circle2", "exact")
    other = rc.replay_worlds(scene, exact, make, make, steps=60)
    assert 0.0 <= other["mean"] <= other["max"] < 1e-3


def test_the_gap_is_taken_at_common_times():
    sr = _script("solver_runs")
    t = np.arange(5) * 0.05
    a = {"t": t, "pos": np.zeros((5, 2, 2))}
    b = {"t": t[1:], "pos": np.zeros((4, 2, 2))}
    b["pos"][2, 1] = (3.0, 4.0)   # (time 0.15)
    assert sr.largest_gap(a, b) == 5.0
    assert np.isnan(sr.largest_gap(a, {"t": t + 1.0, "pos": a["pos"]}))


def test_a_departure_is_the_first_common_time_past_the_distance():
    sr = _script("solver_runs")
    t = np.arange(6) * 0.05
    a = {"t": t, "pos": np.zeros((6, 2, 2))}
    b = {"t": t[1:], "pos": np.zeros((5, 2, 2))}
    b["pos"][1, 0] = (1e-5, 0.0)   # (time 0.10: agent 0 past 1e-6 m)
    b["pos"][3, 1] = (0.0, 0.02)   # (time 0.20: agent 1 past 1e-2 m)
    assert [sr.departure(a, b, d) for d in (1e-6, 1e-4, 1e-2)] == [0.10, 0.20, 0.20]
    assert sr.departure(a, b, 0.1) == np.inf and sr.departure(a, a, 0.0) == np.inf
    assert np.isnan(sr.departure(a, {"t": t + 1.0, "pos": a["pos"]}, 1e-6))


def test_one_scenes_row(tmp_path):
    sr = _script("solver_runs")
    row = sr.one("circle2")
    assert row["same"] and row["piqp"]["success"] and row["exact"]["collisions"] == 0
    assert set(row["steps"]) == {"piqp", "exact", "nudged", "tight", "perturbed"}
    assert row["gap_exact"] >= 0.0 and row["du_max"] >= row["du_mean"] >= 0.0
    leave = row["leave"][("exact", "piqp")]
    assert len(leave) == 3 and leave == sorted(leave)   # (farther: no sooner)
    assert row["leaves_late"] == all(
        e >= t for e, t in zip(leave, row["leave"][("tight", "piqp")]))
    out = tmp_path / "s.md"
    sr.write([row], out, ["--scenes", "circle2"])
    text = out.read_text()
    assert "Success and contacts the same with either solver: 1 of 1 scenes" in text
    assert "the same with either solver: 1 of 1 scenes." in text
    assert "| circle2 |" in text
    assert "leaves the PIQP run no sooner than the accurate PIQP run does" in text
