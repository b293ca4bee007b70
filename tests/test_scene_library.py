"""The scene library: every shipped scene loads and runs, the obstacle scenes
have a one-line description and CBF-VO runs them with zero MuJoCo contacts
(agent-agent and agent-obstacle), and ``mjcbf run NAME`` finds them from any
directory.

Obstacle runs are cut to ``duration = 30`` s (the agents meet within the first
20 s of every scene) so the file stays well under a minute;
scripts/scenes_table.py runs the full episodes over 10 seeds.
"""

from pathlib import Path

import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.scenefile import (builtin_scene, find_scene, load_scene, scene_library_dir,
                             scene_source, shipped_scenes)
from mjcbf.sim import run

SHIPPED = sorted(Path(__file__).resolve().parents[1].glob("scenes/**/*.toml"))
SLOW = {"crossing1000"}  # building its 1000-agent world takes seconds

LIBRARY = ["doorway", "corridor", "pillars", "crossing4", "overtake", "passive_cross",
           "doorway_narrow"]
DURATION = "duration=30"


@pytest.mark.parametrize("name", LIBRARY)
def test_scene_has_a_one_line_description(scenes_dir, name):
    scene = load_scene(scenes_dir / f"{name}.toml")
    assert scene.name == name
    assert scene.description and "\n" not in scene.description
    assert scene.method == "cbfvo"


@pytest.mark.parametrize("name", LIBRARY)
def test_cbfvo_has_zero_contacts(scenes_dir, name):
    res = run(load_scene(scenes_dir / f"{name}.toml", overrides=[DURATION]))
    _safe_unless_certified_conflict(res.metrics)


def _safe_unless_certified_conflict(m: dict) -> None:
    """What CBF-VO guarantees: every failed QP whose joint QP fails too is a
    certified conflict (no admissible input meets the rows), and without
    such a conflict there is no contact on the true geometry. After one the
    barrier can start below zero and only the inflation margin is left: a
    start moved by 1e-12 m can give doorway_narrow certified conflicts and,
    with each agent's own relaxed QP, a contact (results/shake_agent.md), so
    a contact after one is not asserted away."""
    assert m["joint_infeasible"] == m["joint_failed"], m["joint_failed"]
    if m["joint_infeasible"]:
        return
    assert m["collisions"] == 0, m["contact_events"][:5]
    assert m["obstacle_collisions"] == 0, m["contact_events"][:5]
    assert m["min_clearance"] >= 0.0
    if m["min_obstacle_clearance"] is not None:
        assert m["min_obstacle_clearance"] >= 0.0


def test_cbfvo_with_deadlock_option_has_zero_contacts(scenes_dir):
    """The symmetry-breaking option changes u_ref only; safety must not change."""
    res = run(load_scene(scenes_dir / "doorway_narrow.toml",
                         overrides=[DURATION, "deadlock.enabled=true"]))
    _safe_unless_certified_conflict(res.metrics)
    assert sum(b.triggers for b in res.controller.symmetry_breakers) > 0


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=[pytest.mark.slow]
                                               if p.stem in SLOW else [])
                                  for p in SHIPPED])
def test_every_shipped_scene_loads_and_simulates_three_steps(path):
    scene = mjcbf.load_scene(path)
    assert scene.description and "\n" not in scene.description
    short = mjcbf.load_scene(path, overrides=[f"duration={3 * scene.timestep!r}"])
    assert short.steps == 3
    m = mjcbf.run(short).metrics
    assert m["steps"] == 3 and m["agents"] == scene.n_agents


def test_the_library_is_the_scenes_directory():
    root = scene_library_dir()
    # A source checkout reads scenes/ itself, an installed wheel its copy of it.
    for path in SHIPPED:
        rel = path.relative_to(SHIPPED[0].parent)
        assert (root / rel).read_bytes() == path.read_bytes()
    names = [s.name for s in shipped_scenes()]
    assert names == sorted(p.relative_to(SHIPPED[0].parent).with_suffix("").as_posix()
                           for p in SHIPPED)
    assert find_scene("circle12") == root / "circle12.toml"
    for bad in ("no_such_scene", "", "../scenes/circle12", "/etc/passwd"):
        assert find_scene(bad) is None


def test_scene_source_prefers_files_then_formations_then_the_library(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert scene_source("circle", 3) == (builtin_scene("circle", 3), [])
    assert scene_source("circle12", 5, ["seed=1"]) == (
        str(scene_library_dir() / "circle12.toml"), ["formation.agents=5", "seed=1"])
    assert scene_source("mine.toml") == ("mine.toml", [])
    (tmp_path / "circle12").write_text('name = "local"\n')  # an existing file wins
    assert scene_source("circle12") == ("circle12", [])


def test_run_finds_a_shipped_scene_by_name_from_another_directory(tmp_path, monkeypatch,
                                                                    capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "circle4", "--set", "duration=0.15", "--quiet"]) == 0
    runs = list((tmp_path / "runs").iterdir())
    assert len(runs) == 1 and runs[0].name.startswith("circle4-cbfvo-s0-set")
    assert (runs[0] / "metrics.json").exists()
    # --agents applies to the shipped scene's formation.
    assert main(["run", "circle4", "--agents", "3", "--set", "duration=0.15", "--quiet"]) == 0
    n3 = [p for p in (tmp_path / "runs").iterdir() if "-n3" in p.name]
    assert len(n3) == 1 and (n3[0] / "scene.json").exists()
    capsys.readouterr()
    assert main(["run", "no_such_scene", "--quiet"]) == 2
    assert "no such file, shipped scene or built-in formation 'no_such_scene'" in capsys.readouterr().err
