"""Random scene generator: seeded, non-overlapping, inside the region, strict errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcbf.errors import SceneError
from mjcbf.formations.random import RandomSceneConfig, generate, random_scene_document
from mjcbf.scenefile import load_scene


def _gaps(points: np.ndarray, radii: np.ndarray) -> float:
    """Smallest surface gap between discs (inf for fewer than two)."""
    if len(points) < 2:
        return math.inf
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    g = d - (radii[:, None] + radii[None])
    np.fill_diagonal(g, np.inf)
    return float(g.min())


def test_formation_is_seeded_and_depends_on_the_seed():
    doc = {"seed": 3, "formation": {"kind": "random", "agents": 10, "passive": 2}}
    a = load_scene(doc).agents
    b = load_scene(doc).agents
    c = load_scene(doc, seed=4).agents
    assert a == b
    assert [x.position for x in a] != [x.position for x in c]


def test_starts_goals_and_discs_respect_gap_region_and_ranges():
    doc = random_scene_document(11, 15, passive=3, obstacles=4, region=(14.0, 12.0),
                                radius_range=(0.2, 0.8), min_gap=0.5, min_travel=3.0,
                                passive_speed=(0.4, 0.9))
    scene = load_scene(doc)
    agents = scene.agents
    assert len(agents) == 18 and len(scene.obstacles) == 4
    ctrl = [a for a in agents if not a.passive]
    pas = [a for a in agents if a.passive]
    assert len(ctrl) == 15 and len(pas) == 3
    starts = np.array([a.position for a in agents])
    r = np.array([a.radius for a in agents])
    assert np.all((r >= 0.2) & (r <= 0.8))
    assert np.all(np.abs(starts[:, 0]) + r <= 7.0 + 1e-9)
    assert np.all(np.abs(starts[:, 1]) + r <= 6.0 + 1e-9)
    assert _gaps(starts, r) >= 0.5 - 1e-9
    goals = np.array([a.goal for a in ctrl])
    rc = np.array([a.radius for a in ctrl])
    assert _gaps(goals, rc) >= 0.5 - 1e-9
    assert np.all(np.linalg.norm(goals - starts[:15], axis=1) >= 3.0)
    discs = np.array([o.position for o in scene.obstacles])
    dr = np.array([o.radius for o in scene.obstacles])
    for pts, rad in ((starts, r), (goals, rc)):
        gap = np.linalg.norm(pts[:, None] - discs[None], axis=2) - rad[:, None] - dr[None]
        assert gap.min() >= 0.5 - 1e-9
    speeds = [math.hypot(*a.velocity) for a in pas]
    assert all(0.4 - 1e-9 <= s <= 0.9 + 1e-9 for s in speeds)
    assert all(a.velocity == (0.0, 0.0) for a in ctrl)


def test_passive_agents_head_into_the_region():
    cfg = RandomSceneConfig(agents=1, passive=20, region=(20.0, 20.0))
    agents, _ = generate(cfg, np.random.default_rng(0), "double_integrator")
    for a in agents[1:]:
        p, v = np.array(a.position), np.array(a.velocity)
        # Aimed at the central half: the heading points at most 90 deg away from the
        # centre for a start outside the central square.
        if max(abs(p[0]), abs(p[1])) > 5.0:
            assert float(np.dot(-p, v)) > 0.0


def test_initial_braking_barriers_of_cooperative_agents_are_positive():
    # With zero start velocities and min_gap 0.5 m, h_c(0) = d - 1.1 (ri + rj) > 0.
    scene = load_scene(random_scene_document(5, 20, radius_range=(0.3, 1.0)))
    p = np.array([a.position for a in scene.agents])
    r = np.array([a.radius for a in scene.agents]) * (1.0 + scene.params.inflation)
    assert _gaps(p, r) > 0.0


@pytest.mark.parametrize("formation, field", [
    ({"agents": 500, "region": [5.0, 5.0]}, "formation.agents"),
    ({"agents": 20000, "region": [10.0, 10.0]}, "formation.agents"),
    ({"agents": 3, "region": [1.0, 5.0], "radius_range": [0.5, 0.6]}, "formation.region"),
    ({"agents": 3, "radius_range": [0.6, 0.5]}, "formation.radius_range"),
    ({"agents": 3, "radius_range": [0.0, 0.5]}, "formation.radius_range"),
    ({"agents": 3, "passive_speed": [-1.0, 0.5]}, "formation.passive_speed"),
    ({"agents": 3, "region": [0.0, 5.0]}, "formation.region"),
    ({"agents": 3, "min_travel": 100.0}, "formation.min_travel"),
    ({"agents": 3, "bogus": 1}, "formation.bogus"),
    ({"agents": 10**9}, "formation.agents"),
    ({"agents": 0}, "formation.agents"),
])
def test_impossible_requests_fail_with_one_line(formation, field):
    # Too dense requests are refused by the fill estimate, before any sampling.
    with pytest.raises(SceneError) as info:
        load_scene({"formation": {"kind": "random", **formation}})
    msg = str(info.value)
    assert "\n" not in msg and f"{field}:" in msg


def test_many_agents_are_placed():
    scene = load_scene({"formation": {"kind": "random", "agents": 2000,
                                      "region": [120.0, 120.0]}})
    assert len(scene.agents) == 2000


def test_document_round_trips_and_carries_extra_tables():
    doc = random_scene_document(2, 4, obstacles=1, perturbation={"delay_steps": 1})
    scene = load_scene(doc)
    again = load_scene(scene.to_document())
    assert again.agents == scene.agents and again.obstacles == scene.obstacles
    assert scene.table("perturbation").delay_steps == 1
