"""The compiled world: per-agent parameters resolved once, and the edits of
the compiled model that only the world makes."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mjcbf
from mjcbf.world import World, agent_params, resolve_params


def _mixed_scene(**params):
    return mjcbf.load_scene({
        "name": "mixed", "dynamics": "bicycle", "timestep": 0.05, "duration": 1.0,
        "params": params,
        "agents": [
            {"position": [-8.0, 0.0], "goal": [8.0, 0.0], "radius": 0.5,
             "dynamics": "double_integrator", "name": "disc"},
            {"position": [8.0, 0.05], "goal": [-8.0, 0.05], "radius": 1.0},
            {"position": [0.05, -8.0], "goal": [0.05, 8.0], "radius": 1.0},
            {"position": [0.0, 8.0], "goal": [0.0, -8.0], "radius": 1.0,
             "dynamics": "ackermann"}]})


def test_parameters_are_resolved_once_per_vehicle_kind():
    scene = _mixed_scene(goal_tolerance=0.7)
    params = resolve_params(scene)
    assert params == [agent_params(scene, a) for a in scene.agents]
    assert params[1] is params[2] is scene.params
    world = World(scene)
    assert world.params == params
    assert [g.vehicle.params for g in world.groups] == [[params[0]], params[1:3], [params[3]]]


def test_param_array_is_cached_read_only_and_in_agent_order():
    world = World(_mixed_scene())
    u_max = world.param_array("u_max")
    np.testing.assert_array_equal(u_max, [p.u_max for p in world.params])
    assert u_max.dtype == np.float64 and u_max.shape == (world.n,)
    assert world.param_array("u_max") is u_max
    assert not u_max.flags.writeable
    assert world.param_array("discrete_guard").dtype == np.bool_
    with pytest.raises(mjcbf.ParameterError, match=r"params\.no_such: unknown parameter"):
        world.param_array("no_such")


def test_agent_params_doc_lists_every_agents_resolved_parameters_as_json():
    world = World(_mixed_scene(goal_tolerance=0.7))
    doc = json.loads(json.dumps(world.agent_params_doc(), allow_nan=False))
    assert [d["agent"] for d in doc] == [0, 1, 2, 3]
    assert [d["dynamics"] for d in doc] == ["double_integrator", "bicycle", "bicycle",
                                           "ackermann"]
    assert doc[0]["name"] == "disc"
    assert doc[0]["params"]["u_max"] == 1.0 and doc[1]["params"]["u_max"] == 3.0
    assert all(d["params"]["goal_tolerance"] == 0.7 for d in doc)
    assert doc[0]["params"]["tcol_horizon"] == "inf"
    assert doc[3]["params"]["steer_max"] == 1.0


def test_scale_agent_masses_scales_agent_bodies_once_and_keeps_the_state():
    world = World(_mixed_scene())
    model = world.model
    bodies = np.concatenate(world.agent_bodies())
    assert len(world.agent_bodies()) == world.n and all(len(b) for b in world.agent_bodies())
    others = np.setdiff1d(np.arange(model.nbody), bodies)
    mass, inertia = model.body_mass.copy(), model.body_inertia.copy()
    qpos = world.data.qpos.copy()
    world.scale_agent_masses(1.3)
    np.testing.assert_array_equal(model.body_mass[bodies], mass[bodies] * 1.3)
    np.testing.assert_array_equal(model.body_inertia[bodies], inertia[bodies] * 1.3)
    np.testing.assert_array_equal(model.body_mass[others], mass[others])
    assert model.body_subtreemass[0] == pytest.approx(1.3 * mass[bodies].sum()
                                                      + mass[others].sum())
    np.testing.assert_array_equal(world.data.qpos, qpos)
    world.scale_agent_masses(1.3)                     # a reused world: not twice
    np.testing.assert_array_equal(model.body_mass[bodies], mass[bodies] * 1.3)


def test_rendering_edits_touch_only_visual_fields():
    world = World(_mixed_scene())
    model = world.model
    mass = model.body_mass.copy()
    world.tone_lights()
    assert list(model.vis.headlight.ambient) == pytest.approx([0.35] * 3)
    assert model.nlight and model.light_diffuse.sum() == pytest.approx(0.3 * 3, rel=1e-6)
    world.set_offscreen_samples(8)
    assert model.vis.quality.offsamples == 8
    np.testing.assert_array_equal(model.body_mass, mass)
