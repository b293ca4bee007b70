"""Scale features: the crossing formation and decimated float32 recording
(neighbour culling: test_neighbours.py; the exact shortcuts: test_cbfvo.py,
test_shortcuts.py)."""

import numpy as np
import pytest

from mjcbf.scenefile import builtin_scene, load_scene
from mjcbf.sim import run


def test_crossing_formation_is_deterministic_and_non_overlapping():
    doc = builtin_scene("crossing", 200)
    a, b = load_scene(doc), load_scene(doc)
    P = np.array([s.position for s in a.agents])
    G = np.array([s.goal for s in a.agents])
    assert len(a.agents) == 200
    np.testing.assert_array_equal(P, np.array([s.position for s in b.agents]))
    np.testing.assert_array_equal(G, np.array([s.goal for s in b.agents]))
    for X in (P, G, np.concatenate([P, G])):
        d = np.linalg.norm(X[:, None] - X[None], axis=2)
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 2.0 - 1e-9  # spacing 2.5 - 2 * jitter 0.25
    c = load_scene(doc, seed=1)
    assert not np.array_equal(P, np.array([s.position for s in c.agents]))
    two = load_scene(doc, overrides=["formation.groups=2"])
    assert len(two.agents) == 200
    assert a.duration >= 300 and a.params.sensing_radius == pytest.approx(10.1)


def test_crossing_rejects_bad_groups_and_overlapping_spacing():
    from mjcbf.errors import SceneError

    with pytest.raises(SceneError, match="formation.groups"):
        load_scene(builtin_scene("crossing", 20), overrides=["formation.groups=3"])
    with pytest.raises(SceneError, match="formation.spacing"):
        load_scene(builtin_scene("crossing", 20), overrides=["formation.spacing=1.2"])


def test_record_decimation_and_float32_keep_metrics_exact():
    base = {"name": "rec", "timestep": 0.05, "duration": 3.0, "stop_at_goal": False,
            "formation": {"kind": "circle", "agents": 4, "radius": 2.0}}
    full = run(load_scene(base))
    dec = run(load_scene(dict(base, record={"every": 4, "dtype": "float32",
                                            "clearance_every": 3})))
    steps = full.metrics["steps"]
    assert full.trajectory["pos"].shape == (steps + 1, 4, 2)
    kept = len(range(0, steps + 1, 4)) + (0 if steps % 4 == 0 else 1)  # + the last step
    assert dec.trajectory["pos"].shape == (kept, 4, 2)
    assert dec.trajectory["pos"].dtype == np.float32 and dec.trajectory["qpos"].dtype == np.float32
    np.testing.assert_allclose(dec.trajectory["pos"][1], full.trajectory["pos"][4], atol=1e-5)
    assert dec.metrics["collisions"] == full.metrics["collisions"]
    assert dec.metrics["episode_time"] == full.metrics["episode_time"]
    assert dec.metrics["min_clearance"] >= full.metrics["min_clearance"] - 1e-12
    from mjcbf.errors import SceneError

    with pytest.raises(SceneError, match="record.dtype"):
        load_scene(dict(base, record={"dtype": "float16"}))
    with pytest.raises(SceneError, match="record.every"):
        load_scene(dict(base, record={"every": 0}))
