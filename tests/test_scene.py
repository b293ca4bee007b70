"""Scene parsing (mjcbf.scenefile.parse and .checks): the schema, formations,
and one-line errors for bad input."""

import math

import numpy as np
import pytest

from mjcbf import SceneError, load_scene
from mjcbf.scenefile import with_agents
from mjcbf.spec import AgentSpec


def base_doc(**extra):
    doc = {"name": "t", "timestep": 0.05, "duration": 5.0,
           "agents": [{"position": [0.0, -3.0], "goal": [0.0, 3.0], "radius": 0.5}]}
    doc.update(extra)
    return doc


def test_shipped_circle_scenes_parse(scenes_dir):
    for n in (2, 4, 8, 12):
        s = load_scene(scenes_dir / f"circle{n}.toml")
        assert s.n_agents == n
        assert s.method == "cbfvo" and s.dynamics == "double_integrator"
        assert s.params.alpha_vo == 100.0 and s.params.v_max == 2.0
        pos = np.array([a.position for a in s.agents])
        goal = np.array([a.goal for a in s.agents])
        np.testing.assert_allclose(goal, -pos)               # antipodes of the noisy start
        np.testing.assert_allclose(np.linalg.norm(pos, axis=1), 5.0, atol=0.05)


def test_formation_noise_is_seeded(scenes_dir):
    a = load_scene(scenes_dir / "circle4.toml", seed=3)
    b = load_scene(scenes_dir / "circle4.toml", seed=3)
    c = load_scene(scenes_dir / "circle4.toml", seed=4)
    assert a.agents == b.agents
    assert a.agents != c.agents


def test_explicit_agents_and_formation_combine():
    doc = base_doc(formation={"kind": "circle", "agents": 3, "radius": 10.0})
    s = load_scene(doc)
    assert s.n_agents == 4


def test_document_roundtrip_rebuilds_the_same_agents(scenes_dir):
    s = load_scene(scenes_dir / "circle8.toml", seed=5)
    again = load_scene(s.to_document())
    assert again.agents == s.agents and again.params == s.params


@pytest.mark.parametrize("doc,field,problem", [
    (base_doc(colour="red"), "colour", "unknown key"),
    (base_doc(agents=[{"position": [0, 0], "goal": [1, 1], "radius": -0.5}]),
     "agents[0].radius", "must be > 0"),
    (base_doc(agents=[{"position": [0, 0], "goal": [1, 1], "radius": 0.5},
                      {"position": [0.6, 0], "goal": [2, 2], "radius": 0.5}]),
     "agents[1].position", "overlaps agent 0"),
    (base_doc(timestep=math.nan), "timestep", "NaN"),
    (base_doc(agents=[{"position": [0, math.nan], "goal": [1, 1]}]),
     "agents[0].position", "finite"),
    (base_doc(params={"alpha_vo": -1.0}), "params.alpha_vo", "must be > 0"),
    (base_doc(params={"alpah_vo": 1.0}), "params.alpah_vo", "unknown parameter"),
    (base_doc(method="magic"), "method", "unknown value 'magic'"),
    (base_doc(dynamics="hovercraft"), "dynamics", "unknown value"),
    (base_doc(agents=[{"position": [0, 0]}]), "agents[0].goal", "is required"),
    (base_doc(agents=[{"position": "here", "goal": [1, 1]}]), "agents[0].position",
     "list of two numbers"),
    (base_doc(formation={"kind": "circle", "agents": 0, "radius": 5.0}), "formation.agents",
     ">= 1"),
    (base_doc(formation={"kind": "spiral", "agents": 3}), "formation.kind", "unknown value"),
    (base_doc(agents=[{"position": [0, 0], "goal": [1, 1], "name": "a"},
                      {"position": [3, 0], "goal": [1, 1], "name": "a"}]),
     "agents[1].name", "duplicate"),
    (base_doc(agents=[]), "agents", "no agents"),
    (base_doc(obstacles=[{"position": [0.0, -3.2], "radius": 0.5}]), "agents[0].position",
     "overlaps obstacles[0]"),
    (base_doc(duration=0.01), "duration", "at least one timestep"),
    (base_doc(params={"v_pref": 3.0}), "params.v_pref", "<= v_max"),
])
def test_bad_documents_raise_one_line_errors_naming_the_field(doc, field, problem):
    with pytest.raises(SceneError) as err:
        load_scene(doc)
    msg = str(err.value)
    assert "\n" not in msg
    assert field in msg and problem in msg, msg


def test_with_agents_checks_overlaps():
    s = load_scene(base_doc(obstacles=[{"position": [3.0, 0.0], "radius": 0.5}]))
    moved = with_agents(s, [AgentSpec(position=(0.0, 0.0), goal=(0.0, 3.0), radius=0.5)])
    assert moved.agents[0].position == (0.0, 0.0) and moved.obstacles == s.obstacles
    with pytest.raises(SceneError, match=r"agents\[0\]\.position: start overlaps obstacles\[0\]"):
        with_agents(s, [AgentSpec(position=(3.2, 0.0), goal=(0.0, 3.0), radius=0.5)])
