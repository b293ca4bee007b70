"""The 3-D formations ``layers`` and ``random3d``."""

import itertools

import numpy as np
import pytest

import mjcbf
from mjcbf.scenefile import load_scene, scene_source


def _scene(kind, agents, **table):
    doc = {"name": kind, "dynamics": "double_integrator_3d", "timestep": 0.05,
           "duration": 1.0, "seed": 3, "formation": {"kind": kind, "agents": agents, **table}}
    return load_scene(doc)


def test_layers_swap_heights_and_sides():
    s = _scene("layers", 8, length=12.0, spacing=3.0, z_low=2.0, z_high=5.0)
    P = np.array([a.position for a in s.agents])
    G = np.array([a.goal for a in s.agents])
    assert P.shape == (8, 3)
    low, high = P[:4], P[4:]
    np.testing.assert_allclose(low[:, 2], 2.0)
    np.testing.assert_allclose(high[:, 2], 5.0)
    np.testing.assert_allclose(G[:4, 2], 5.0)
    np.testing.assert_allclose(G[4:, 2], 2.0)
    assert np.all(low[:, 0] < 0) and np.all(G[:4, 0] > 0)      # low layer flies +x
    assert np.all(high[:, 0] > 0) and np.all(G[4:, 0] < 0)
    np.testing.assert_allclose(G[:, 0] - P[:, 0], np.r_[[12.0] * 4, [-12.0] * 4])


@pytest.mark.parametrize("table, field", [({"agents": 7}, "agents"),
                                          ({"spacing": 0.9}, "spacing"),
                                          ({"z_high": 2.5}, "z_high"),
                                          ({"z_low": 0.2}, "z_low")])
def test_layers_bad_input_names_the_field(table, field):
    table = {"agents": 8, **table}
    with pytest.raises(mjcbf.MjcbfError, match=f"formation.{field}"):
        _scene("layers", **table)


def test_random3d_keeps_separation_travel_and_is_deterministic():
    s = _scene("random3d", 24)
    P = np.array([a.position for a in s.agents])
    G = np.array([a.goal for a in s.agents])
    R = np.array([a.radius for a in s.agents])
    for X in (P, G):
        for i, j in itertools.combinations(range(len(R)), 2):
            assert np.linalg.norm(X[i] - X[j]) >= R[i] + R[j] + 0.5 - 1e-12
        assert np.all(X[:, 2] - R >= 0.5 - 1e-12) and np.all(X[:, 2] + R <= 6.5 + 1e-12)
    assert np.all(np.linalg.norm(G - P, axis=1) >= 3.0)
    assert np.all((R >= 0.3) & (R <= 0.6))
    again = _scene("random3d", 24)
    assert [a.position for a in again.agents] == [a.position for a in s.agents]


def test_random3d_refuses_an_overfull_region():
    with pytest.raises(mjcbf.MjcbfError, match="formation.agents"):
        _scene("random3d", 200, region=[4.0, 4.0, 4.0])


@pytest.mark.parametrize("kind, n", [("layers", 8), ("random3d", 10)])
def test_built_in_3d_formations_run_without_contact(kind, n):
    src, ov = scene_source(kind, n, ["duration=4"])
    m = mjcbf.run(load_scene(src, overrides=ov)).metrics
    assert m["collisions"] == 0 and m["qp_failures"] == 0 and m["min_h_c"] >= 0.0
    assert m["floor_contacts"] == 0
