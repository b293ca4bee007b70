"""Formations (mjcbf.formations): the registry, the built-in scenes each
formation declares, and a formation registered from outside the package."""

import numpy as np
import pytest

from mjcbf.controllers.cbfvo import default_sensing_radius
from mjcbf.errors import SceneError
from mjcbf.formations import FORMATIONS, Formation, formation_kinds, get_formation
from mjcbf.params import Params
from mjcbf.scenefile import builtin_scene, load_scene
from mjcbf.spec import AgentSpec


def test_built_in_kinds_are_registered_with_descriptions():
    assert {"circle", "crossing", "random"} <= set(formation_kinds())
    for kind in ("circle", "crossing", "random"):
        form = get_formation(kind)
        assert isinstance(form, Formation)
        assert form.description and "\n" not in form.description


def test_builtin_circle_is_the_papers_setting():
    assert builtin_scene("circle") == {
        "name": "circle12", "timestep": 0.05, "duration": 60.0, "seed": 0,
        "formation": {"kind": "circle", "agents": 12, "radius": 5.0, "agent_radius": 0.5,
                      "noise_std": 0.005}}
    assert builtin_scene("circle", 3)["formation"]["agents"] == 3


def test_builtin_crossing_senses_within_the_suggested_radius():
    doc = builtin_scene("crossing", 40)
    radius = default_sensing_radius(Params(), 0.05, 0.5, 0.5)
    assert doc["params"] == {"sensing_radius": radius}
    assert radius == 10.1
    assert doc["record"] == {"every": 10, "dtype": "float32"}
    assert doc["duration"] == 300.0 and doc["formation"] == {"kind": "crossing", "agents": 40}
    # Each call builds a fresh document: editing one leaves the declaration alone.
    doc["record"]["every"] = 1
    assert builtin_scene("crossing", 40)["record"]["every"] == 10


def test_builtin_random_has_no_defaults():
    assert builtin_scene("random", 5) == {"name": "random5",
                                          "formation": {"kind": "random", "agents": 5}}


def test_unknown_builtin_lists_the_kinds():
    with pytest.raises(SceneError, match=r"no such file, shipped scene or built-in formation "
                                         r"'spiral' \(`mjcbf scenes` lists them; built-ins: "
                                         r"circle, crossing, layers, quad, random, random3d"):
        builtin_scene("spiral")


def _line(f, rng, dynamics):
    """Agents on a line along x, each heading straight up."""
    n = f.integer("agents", minimum=1)
    gap = f.number("gap", 2.0, positive=True)
    return [AgentSpec(position=(k * gap, 0.0), goal=(k * gap, 5.0), radius=0.5,
                      dynamics=dynamics) for k in range(n)]


@pytest.fixture
def toy_formations():
    FORMATIONS.register("toy_line", Formation(generate=_line, description="a line",
                                              agents=3, scene={"duration": 2.0},
                                              table={"gap": 3.0}))
    FORMATIONS.register("toy_bare", _line)
    try:
        yield
    finally:
        FORMATIONS.unregister("toy_line")
        FORMATIONS.unregister("toy_bare")


def test_a_formation_registered_from_outside_is_usable(toy_formations):
    scene = load_scene({"formation": {"kind": "toy_line", "agents": 4, "gap": 1.5}})
    np.testing.assert_allclose([a.position for a in scene.agents],
                               [(0.0, 0.0), (1.5, 0.0), (3.0, 0.0), (4.5, 0.0)])
    assert scene.formation == {"kind": "toy_line", "agents": 4, "gap": 1.5}
    # Its keys are checked like a built-in's.
    with pytest.raises(SceneError, match=r"formation\.colour: unknown key"):
        load_scene({"formation": {"kind": "toy_line", "agents": 2, "colour": "red"}})
    # Its declared built-in scene.
    doc = builtin_scene("toy_line")
    assert doc == {"name": "toy_line3", "duration": 2.0,
                   "formation": {"kind": "toy_line", "agents": 3, "gap": 3.0}}
    assert load_scene(doc).n_agents == 3
    # A bare generator function works too (no built-in defaults).
    assert load_scene({"formation": {"kind": "toy_bare", "agents": 2}}).n_agents == 2
    assert builtin_scene("toy_bare", 2)["formation"] == {"kind": "toy_bare", "agents": 2}
    assert "toy_line" in formation_kinds()


def test_unknown_kind_names_the_valid_ones(toy_formations):
    with pytest.raises(SceneError, match=r"formation\.kind: unknown value 'spiral' "
                                         r"\(valid: circle, crossing, layers, quad, random, random3d, "
                                         r"sphere, toy_bare, toy_line\)"):
        load_scene({"formation": {"kind": "spiral", "agents": 2}})


def test_circle_generator_is_seeded_and_symmetric():
    a = load_scene(builtin_scene("circle", 6))
    b = load_scene(builtin_scene("circle", 6))
    assert a.agents == b.agents
    p = np.array([s.position for s in a.agents])
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 5.0, atol=0.05)
    np.testing.assert_allclose([s.goal for s in a.agents], -p)
