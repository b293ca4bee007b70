"""The hard scene suite (``scenes/hard/``, ``scripts/hard_suite.py``): every
scene loads and says what it tests, every run of the suite starts inside the
braking barrier's safe set (h_c >= 0 for every pair: the entry condition of
the guarantee), two scenes run a few steps, the library lists the
subdirectory, and the script's rows, selection, skipped cells and table
behave. Nothing here runs the suite itself (the lead does)."""

import importlib.util
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mjcbf
from mjcbf.cli.scenes import listing
from mjcbf.scenefile import find_scene, load_scene, shipped_scenes
from mjcbf.world import World, resolve_params

ROOT = Path(__file__).resolve().parents[1]
HARD = sorted((ROOT / "scenes" / "hard").glob("*.toml"))
SCRIPTS = ROOT / "scripts"


def _suite():
    if str(SCRIPTS) not in sys.path:  # the script imports scripts/_provenance.py
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location("hard_suite", SCRIPTS / "hard_suite.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["hard_suite"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


suite = _suite()
ROWS = suite.rows()


def test_the_suite_has_its_scenes():
    assert {p.stem for p in HARD} == {"circle16_r3", "circle32_r6", "random20", "cross4_fast",
                                      "radii8", "crossing100", "mixed_cars_discs"}


@pytest.mark.parametrize("path", HARD, ids=lambda p: p.stem)
def test_every_hard_scene_loads_and_says_what_it_tests(path):
    scene = load_scene(path)
    assert scene.name == path.stem
    assert scene.description and "\n" not in scene.description
    assert scene.method == "cbfvo"
    # A comment block first: what the scene tests and why it is hard.
    head = path.read_text().splitlines()
    assert head[0].startswith("# ") and head[1].startswith("# ") and head[2].startswith("# ")


def h_brake_start(scene) -> float:
    """Smallest braking barrier h_c over every ordered pair at t = 0, in [m], with the
    inflated radii and braking at the worst support of the 16-gon input set."""
    params = resolve_params(scene)
    worst = math.inf
    for i, j in itertools.permutations(range(len(scene.agents)), 2):
        a, b = scene.agents[i], scene.agents[j]
        p = np.subtract(b.position, a.position)
        v = np.subtract(b.velocity, a.velocity)
        d = float(np.linalg.norm(p))
        nu = min(0.0, float(v @ p) / d)
        delta = a.radius * (1 + params[i].inflation) + b.radius * (1 + params[j].inflation)
        brake = params[i].u_max * math.cos(math.pi / params[i].input_sides)
        worst = min(worst, d - delta - nu * nu / (2.0 * brake))
    return worst


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.name)
def test_every_run_of_the_suite_starts_with_h_c_positive(row):
    for seed in range(10):
        scene = suite.load(row, "cbfvo", seed)
        assert h_brake_start(scene) > 0.0, (row.name, seed)


def test_rows_cover_the_issue_and_reference_the_shipped_doorways():
    names = [r.name for r in ROWS]
    assert names == ["circle16_r3-code", "circle16_r3-paper", "circle32_r6-code",
                     "circle32_r6-paper", "random20", "cross4_fast", "radii8", "doorway",
                     "doorway_narrow", "crossing100", "mixed_cars_discs",
                     "mixed_cars_discs-whole"]
    for r in ROWS:
        assert (ROOT / r.scene).is_file(), r.scene
    by = {r.name: r for r in ROWS}
    assert by["doorway"].scene == "scenes/doorway.toml"
    assert by["doorway_narrow"].scene == "scenes/doorway_narrow.toml"
    paper = suite.load(by["circle16_r3-paper"], "cbfvo", 0)
    code = suite.load(by["circle16_r3-code"], "cbfvo", 0)
    assert (paper.timestep, paper.params.alpha_vo) == (0.01, 10.0)
    assert (code.timestep, code.params.alpha_vo) == (0.05, 100.0)
    assert paper.agents == code.agents


def test_load_applies_method_seed_jitter_and_duration_cap():
    by = {r.name: r for r in ROWS}
    cross = by["cross4_fast"]
    exact = suite.load(cross, "cbfvo", 0)
    assert [a.position for a in exact.agents] == [a.position for a in load_scene(
        ROOT / cross.scene).agents]
    moved = suite.load(cross, "cbfvo+deadlock", 1)
    assert moved.method == "cbfvo" and moved.table("deadlock").enabled
    assert not exact.table("deadlock").enabled
    shift = np.subtract([a.position for a in moved.agents], [a.position for a in exact.agents])
    assert 0 < np.abs(shift).max() < 0.3
    door = suite.load(by["doorway"], "rvo", 0)
    assert door.method == "rvo" and door.seed == 0
    assert door.agents != load_scene(ROOT / "scenes/doorway.toml").agents  # seed 0 jittered
    assert suite.load(by["doorway_narrow"], "cbfvo", 0).duration == 240.0
    assert suite.load(by["doorway_narrow"], "cbfvo", 0, duration=5.0).duration == 5.0
    assert suite.load(by["cross4_fast"], "cbfvo", 0, duration=500.0).duration == 180.0


def test_select_rows_by_name_or_stem():
    assert [r.name for r in suite.select(ROWS, "circle32_r6,doorway")] == [
        "circle32_r6-code", "circle32_r6-paper", "doorway"]
    assert [r.name for r in suite.select(ROWS, "circle16_r3-paper")] == ["circle16_r3-paper"]
    assert suite.select(ROWS, None) == ROWS
    with pytest.raises(SystemExit, match=r"--rows: unknown row 'doorway_wide' \(valid: "):
        suite.select(ROWS, "doorway,doorway_wide")


def test_the_mixed_scene_holds_two_vehicle_groups():
    scene = load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml")
    world = World(scene)
    assert {g.vehicle.name for g in world.groups} == {"bicycle", "double_integrator"}
    cars = [p for p, a in zip(world.params, scene.agents) if a.dynamics == "bicycle"]
    assert len(cars) == 4 and {p.v_pref for p in cars} == {2.0}


def test_the_radii_scene_spans_0_15_to_2_m():
    radii = [a.radius for a in load_scene(ROOT / "scenes/hard/radii8.toml").agents]
    assert radii == sorted(radii) and radii[0] == 0.15 and radii[-1] == 2.0


def test_cross_starts_at_2_m_s_toward_the_centre():
    res = mjcbf.run(load_scene(ROOT / "scenes/hard/cross4_fast.toml",
                               overrides=["duration=0.25"]))
    m = res.metrics
    assert m["steps"] == 5 and m["collisions"] == 0
    v0 = res.trajectory["vel"][0]
    p0 = res.trajectory["pos"][0]
    np.testing.assert_allclose(np.linalg.norm(v0, axis=1), 2.0, atol=1e-9)
    np.testing.assert_allclose(np.einsum("ij,ij->i", v0, -p0) / np.linalg.norm(p0, axis=1), 2.0,
                               atol=1e-9)


def test_a_mixed_run_and_a_skipped_cell():
    row = {r.name: r for r in ROWS}["mixed_cars_discs"]
    ran = suite.run_one(row, "cbfvo", 0, 0.25)
    assert "error" not in ran and "skipped" not in ran, ran
    assert ran["sim_time"] == pytest.approx(0.25) and ran["collisions"] == 0
    assert set(suite.KEYS) <= set(ran)
    skipped = suite.run_one(row, "orca", 0, 0.25)
    assert "needs double-integrator agents" in skipped["skipped"]
    assert "\n" not in skipped["skipped"]


def test_a_scene_that_cannot_be_built_is_an_error_not_a_skip():
    # min_travel 3 m leaves seed 4 of random20 unplaceable (the scene uses 1 m).
    row = suite.Row("bad", "scenes/hard/random20.toml", ("formation.min_travel=3.0",))
    out = suite.run_one(row, "cbfvo", 4, 0.25)
    assert "skipped" not in out and "could not place disc" in out["error"]
    assert "error: " in suite.cell([out])[0]


def _record(row, method, seed, **kw):
    base = {"row": row, "method": method, "seed": seed, "success": True, "episode_time": 20.0,
            "sim_time": 20.0, "outcome": "success", "outcome_reason": "ok", "collisions": 0,
            "obstacle_collisions": 0, "qp_failures": 0, "fallback_relaxed": 0,
            "fallback_brake": 0, "hard_row_violations": 0, "min_h_c": 0.01,
            "stalled_agents": 0, "stalled_at_end": 0, "stall_time": None,
            "min_clearance": 0.1, "min_obstacle_clearance": None, "wall_time_s": 1.0,
            "wall": 1.0}
    base.update(kw)
    return base


def test_table_counts_and_skips():
    rows = [r for r in ROWS if r.name in ("cross4_fast", "mixed_cars_discs")]
    recs = [_record("cross4_fast", "cbfvo", 0),
            _record("cross4_fast", "cbfvo", 1, success=False, episode_time=None,
                    outcome="deadlock", outcome_reason="stalled agents", collisions=2,
                    qp_failures=3, fallback_relaxed=3, min_h_c=-0.02, stalled_agents=4,
                    stalled_at_end=2, wall=3.0),
            _record("cross4_fast", "orca", 0, episode_time=30.0),
            {"row": "mixed_cars_discs", "method": "orca", "seed": 0,
             "skipped": "method: 'orca' needs double-integrator agents"}]
    text = suite.table(recs, rows, ["cbfvo", "orca"])
    lines = text.splitlines()
    assert len(lines) == 5 and all(line.count("|") == 12 for line in lines)
    assert lines[2] == ("| cross4_fast | cbfvo | 1/2 | 2 (1) | 0 (0) | 3 (1) | 3 (1) | -0.020 "
                        "| 4 (1) / 2 | 20.0 (20.0) | 2.0 |")
    assert lines[3] == ("| cross4_fast | orca | 1/1 | 0 (0) | 0 (0) | – | – | 0.010 | 0 (0) / 0 "
                        "| 30.0 (30.0) | 1.0 |")
    assert "skipped: method: 'orca' needs double-integrator agents" in lines[4]
    short = suite.shortfalls(recs, ["cbfvo", "orca"])
    assert short == ["- cross4_fast cbfvo seed 1: deadlock, 2 contacts (stalled agents)"]


def test_the_document_starts_with_its_command():
    class Args:
        seeds, workers, duration = 1, 2, 20.0

    text = suite.document([_record("radii8", "cbfvo", 0)],
                          [r for r in ROWS if r.name == "radii8"], ["cbfvo"], Args(),
                          "python scripts/hard_suite.py --seeds 1", 3.0)
    assert text.splitlines()[0] == "Command: `python scripts/hard_suite.py --seeds 1`"
    assert "capped at 20 s" in text and "## CBF-VO runs that fell short\n\nNone." in text


def test_the_library_lists_and_finds_the_subdirectory(capsys):
    names = {s.name for s in shipped_scenes()}
    assert {f"hard/{p.stem}" for p in HARD} <= names
    assert find_scene("hard/radii8") == HARD[[p.stem for p in HARD].index("radii8")]
    assert find_scene("radii8") == find_scene("hard/radii8")  # a unique bare name
    assert find_scene("doorway") == ROOT / "scenes" / "doorway.toml"
    text = listing()
    assert "  hard/cross4_fast " in text
