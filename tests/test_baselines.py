"""Baselines: penalties on hand-computed cases, sampling bounds, the
controllers in short runs (vo, rvo, ovvo, hvo, cbf, orca)."""

import math
import os

import numpy as np
import pytest

from mjcbf.controllers import make_controller, method_names
from mjcbf.controllers import sampling as S
from mjcbf.errors import MjcbfError
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.world import World


def _one(cand, p_o=((5.0, 0.0),), v_o=None, v_i=(0.0, 0.0), v_des=(1.0, 0.0), r=1.0):
    """One agent at the origin, arrays shaped as the penalties expect."""
    cand = np.asarray(cand, dtype=float)[None]
    p_o = np.asarray(p_o, dtype=float)
    v_o = np.zeros_like(p_o) if v_o is None else v_o
    return dict(cand=cand, p_i=np.zeros((1, 2)), v_i=np.asarray([v_i], dtype=float),
                p_o=p_o, v_o=np.asarray(v_o, dtype=float), r=np.full((1, len(p_o)), r),
                mask=np.ones((1, len(p_o)), bool), v_des=np.asarray([v_des], dtype=float))


def test_vo_penalty_hand_computed():
    a = _one([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    J = S.vo_penalty(**a)
    # Straight at B (5 m, radii sum 1 m) at 1 m/s: T_col = 4 s, on v_des.
    assert J[0, 0] == pytest.approx(0.25)
    # Sideways: B's relative path (5, -t) never comes within 1 m: no collision.
    assert J[0, 1] == pytest.approx(math.sqrt(2.0))
    # Away: no collision, |(-1,0) - (1,0)| = 2.
    assert J[0, 2] == pytest.approx(2.0)


def test_vo_penalty_takes_most_urgent_and_overlap():
    a = _one([[1.0, 0.0]], p_o=[(5.0, 0.0), (3.0, 0.0)])
    assert S.vo_penalty(**a)[0, 0] == pytest.approx(1.0 / 2.0)   # T_col 2 s beats 4 s
    b = _one([[0.0, 0.0]], p_o=[(0.5, 0.0)], v_des=(0.0, 0.0))
    assert S.vo_penalty(**b, t_overlap=1e-3)[0, 0] == pytest.approx(1000.0)
    c = _one([[1.0, 0.0]])
    c["mask"][:] = False
    assert S.vo_penalty(**c)[0, 0] == pytest.approx(0.0)


def test_rvo_penalty_uses_reciprocal_velocity():
    # v_A = 0, v' = (1, 0): 2v' - v_A - v_B = (2, 0) -> T_col = 2 s.
    a = _one([[1.0, 0.0]])
    J = S.vo_penalty(**a, reciprocal=np.ones((1, 1), bool))
    assert J[0, 0] == pytest.approx(0.5)
    # v_A = (1, 0) already: 2v' - v_A = (1, 0) -> T_col = 4 s, like VO.
    b = _one([[1.0, 0.0]], v_i=(1.0, 0.0))
    assert S.vo_penalty(**b, reciprocal=np.ones((1, 1), bool))[0, 0] == pytest.approx(0.25)
    # Non-reciprocating objects (obstacles, passive agents) fall back to VO.
    assert S.vo_penalty(**a, reciprocal=np.zeros((1, 1), bool))[0, 0] == pytest.approx(0.25)


def test_pass_time_and_clearance():
    t_p, d_v = S.pass_time_clearance(np.array([[5.0, 0.0], [5.0, 0.0], [5.0, 0.0]]),
                                     np.array([[1.0, 1.0], [-1.0, 0.0], [0.0, 0.0]]),
                                     np.array([1.0, 1.0, 1.0]))
    assert t_p[0] == pytest.approx(2.5)                      # p.w / |w|^2 = 5 / 2
    assert d_v[0] == pytest.approx(math.hypot(2.5, 2.5) - 1.0)
    assert t_p[1] < 0                                         # moving apart
    assert t_p[2] == -np.inf and d_v[2] == pytest.approx(4.0)


def test_ovvo_penalty_hand_computed():
    cfg = S.SamplingConfig()
    a = _one([[1.0, 1.0], [1.0, 0.0], [-1.0, 0.0]], v_des=(1.0, 1.0))
    J = S.ovvo_penalty(a["cand"], a["p_i"], a["p_o"], a["v_o"], a["r"], a["mask"],
                       a["v_des"], cfg)
    d = math.hypot(2.5, 2.5) - 1.0
    assert J[0, 0] == pytest.approx(2.0 / (d * 2.5))
    # Head-on: inside the cone, d_v clamped to 0.01 m, t_p = 5 s; plus |v'-v_des| = 1.
    assert J[0, 1] == pytest.approx(2.0 / (0.01 * 5.0) + 1.0)
    # Moving apart: no clearance term.
    assert J[0, 2] == pytest.approx(math.hypot(2.0, 1.0))
    # Weights and exponents enter as written.
    cfg2 = S.SamplingConfig(k_tp=4.0, k_vd=0.5, c1=2.0, c2=0.0)
    J2 = S.ovvo_penalty(a["cand"], a["p_i"], a["p_o"], a["v_o"], a["r"], a["mask"],
                        a["v_des"], cfg2)
    assert J2[0, 0] == pytest.approx(4.0 / d ** 2)


@pytest.mark.parametrize("speed", [0.0, 1.0, 1.99, 2.0])
def test_samples_respect_reach_and_speed(speed):
    rng = np.random.default_rng(3)
    ang = rng.uniform(0, 2 * np.pi, 6)
    v = speed * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    reach = np.full(6, 0.05)
    v_max = np.full(6, 2.0)
    c = S.sample_velocities(rng, v, reach, v_max, 250)
    assert c.shape == (6, 250, 2)
    assert np.all(np.linalg.norm(c - v[:, None], axis=-1) <= 0.05 + 1e-12)
    assert np.all(np.linalg.norm(c, axis=-1) <= 2.0 + 1e-12)
    # Spread over the disc, not collapsed on its centre or rim.
    d = np.linalg.norm(c - v[:, None], axis=-1)
    assert d.min() < 0.02 and d.max() > 0.04


def _scene(n=2, method="vo", seed=0, duration=None, **extra):
    over = [f"duration={duration}"] if duration else []
    over += [f"{k}={v}" for k, v in extra.items()]
    return load_scene(_path(n), overrides=over, seed=seed, method=method)


def _path(n):
    from pathlib import Path
    return Path(__file__).resolve().parents[1] / "scenes" / f"circle{n}.toml"


def test_all_methods_registered():
    assert {"cbfvo", "vo", "rvo", "ovvo", "hvo", "cbf", "orca"} <= set(method_names())


@pytest.mark.parametrize("method", ["vo", "rvo", "ovvo"])
def test_sampling_run_bounds_and_determinism(method):
    res = run(_scene(4, method, seed=2, duration=4.0))
    tr = res.trajectory
    u = tr["ctrl"].reshape(len(tr["t"]), -1, 2)
    assert np.all(np.linalg.norm(u, axis=-1) <= 1.0 + 1e-9)            # u_max
    assert np.all(np.linalg.norm(tr["vel"], axis=-1) <= 2.0 + 1e-9)    # v_max
    again = run(_scene(4, method, seed=2, duration=4.0))
    assert np.array_equal(tr["pos"], again.trajectory["pos"])
    other = run(_scene(4, method, seed=3, duration=4.0))
    assert not np.array_equal(tr["pos"], other.trajectory["pos"])


def test_step_streams_differ_by_step_and_method():
    w = World(_scene(2, "vo"))
    vo, rvo = make_controller("vo", w), make_controller("rvo", w)
    assert vo.step_rng(5).random() == vo.step_rng(5).random()
    assert vo.step_rng(5).random() != vo.step_rng(6).random()
    assert vo.step_rng(5).random() != rvo.step_rng(5).random()


def test_sampling_table_overrides_and_rejects():
    sc = _scene(2, "vo", **{"sampling.samples": 7})
    assert make_controller("vo", World(sc)).config.samples == 7
    with pytest.raises(MjcbfError, match="sampling"):
        _scene(2, "vo", **{"sampling.bogus": 1})


def test_sampling_two_agents_swap():
    m = run(_scene(2, "rvo")).metrics
    assert m["success"] and m["collisions"] == 0
    assert 14.0 < m["sim_time"] < 17.0   # PD cruise ~2/3 m/s, like the paper's 15.1 s


def test_hvo_stops_on_infeasibility_at_8_agents():
    m = run(_scene(8, "hvo", seed=1)).metrics
    assert m["infeasible_stop"] and not m["success"]
    assert m["sim_time"] < 1.0 and m["qp_failures"] >= 1


def test_orca_two_agent_swap():
    pytest.importorskip("pyrvo", reason="pyrvo (extra 'peers') not installed")
    res = run(_scene(2, "orca"))
    m = res.metrics
    assert m["success"] and m["collisions"] == 0
    u = res.trajectory["ctrl"].reshape(len(res.trajectory["t"]), -1, 2)
    assert np.all(np.linalg.norm(u, axis=-1) <= 1.0 + 1e-9)


def test_orca_without_pyrvo_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pyrvo", None)
    with pytest.raises(MjcbfError, match=r"peers"):
        make_controller("orca", World(_scene(2, "orca")))


@pytest.mark.parametrize("method", ["vo", "rvo", "ovvo", "orca", "hvo", "cbf"])
def test_methods_run_with_passive_agents_in_the_group(method):
    """Vehicle methods take the whole group; passive agents must not break a method."""
    if method == "orca":
        pytest.importorskip("pyrvo", reason="ORCA needs the 'peers' extra (pyrvo)")
    scene = load_scene({
        "name": "passive_mix", "timestep": 0.05, "duration": 3.0, "method": method,
        "agents": [
            {"position": [-4.0, 0.0], "goal": [4.0, 0.0]},
            {"position": [0.0, -5.0], "goal": [0.0, 5.0], "velocity": [0.0, 0.5],
             "passive": True},
            {"position": [4.0, 1.0], "goal": [-4.0, 1.0]},
        ],
    })
    m = run(scene).metrics
    assert m["steps"] > 0 and m["collisions"] == 0


def test_pyrvo_import_makes_openmp_waiting_passive_unless_set(monkeypatch):
    """RVO2's OpenMP threads spin after each doStep by default, taking the
    core from what runs next (mjcbf.controllers.orca.import_pyrvo): the
    policy is set to passive before pyrvo loads, and a user's own kept."""
    from mjcbf.controllers.orca import import_pyrvo

    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    import_pyrvo()
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    import_pyrvo()
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE"
