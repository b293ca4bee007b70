"""``params.conflict_fallback = "cluster"``: a cluster whose joint QP has no
solution is answered by one relaxed QP over the joint QP's rows
(:func:`mjcbf.controllers.cbfvo.joint.relaxed`)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mjcbf.controllers.cbfvo import joint
from mjcbf.errors import MjcbfError
from mjcbf.scenefile import load_scene
from mjcbf.sim import run

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import shake  # noqa: E402  (scripts/shake.py)


def _nudged(eps: float, fallback: str):
    """doorway_narrow, 30 s, with the starts nudged by ``eps`` m as scripts/shake.py does."""
    scene = load_scene("scenes/doorway_narrow.toml",
                       overrides=["duration=30", f'params.conflict_fallback="{fallback}"'])
    return shake.nudged(scene, eps)


def _nudges():
    """Start nudges [m] to try, smallest first. Which of them makes a joint QP
    fail depends on the CPU (rounding: the trajectory is chaotic in the jam);
    on the AMD EPYC 1e-12 does, on an Intel Xeon with AVX-512 2e-12, and 5 of
    the 144 nudges of doorway and doorway_narrow this list and the magnitude
    1e-8 give do."""
    for mag in (1e-12, 1e-10):
        for k in range(1, 13):
            for sign in (1.0, -1.0):
                yield sign * k * mag


def _objective(x, u0, k_u, G, h, w):
    s = np.maximum(G @ x - h, 0.0)
    return k_u * float(np.sum((x - u0) ** 2)) + float(np.sum(w * s * s))


def test_a_clusters_relaxed_qp_is_optimal_and_beats_the_agents_own(monkeypatch):
    """On every cluster the first nudge with a failed joint QP produces: the
    answer meets the members' input sets, is no worse in the relaxed QP's
    objective than the inputs it started from (each failed member's own
    relaxed QP, the others' own QPs: a feasible point of the same problem),
    and no worse than 200 random admissible inputs near it (convex: local is
    global)."""
    calls, answers, inside = [], [], []
    build, original = joint.qp.build, joint.relaxed

    def recording_build(u0, k_u, soft, hard):
        if inside:   # (the cluster's problem, not an agent's own relaxed QP)
            calls.append((u0.copy(), k_u, [tuple(b.copy() for b in s) for s in soft],
                          [tuple(b.copy() for b in hh) for hh in hard]))
        return build(u0, k_u, soft, hard)

    def recording(*args):
        inside.append(1)
        try:
            x = original(*args)
        finally:
            inside.clear()
        answers.append(None if x is None else x.copy())
        return x

    monkeypatch.setattr(joint.qp, "build", recording_build)
    monkeypatch.setattr(joint, "relaxed", recording)
    for eps in _nudges():
        m = run(_nudged(eps, "cluster")).metrics
        if m["joint_relaxed"]:
            break
    assert m["joint_relaxed"] > 0 and answers and len(calls) == len(answers)
    assert m["joint_relaxed"] <= m["fallback_relaxed"]
    rng = np.random.default_rng(0)
    for (u0, k_u, [(G, h, w)], [(Gi, hi)]), x in zip(calls, answers):
        assert x is not None
        assert np.all(Gi @ x <= hi + 1e-7)
        J = _objective(x, u0, k_u, G, h, w)
        assert J <= _objective(u0, u0, k_u, G, h, w) * (1 + 1e-9) + 1e-9
        tried = 0
        while tried < 200:
            y = x + rng.normal(scale=1e-3, size=x.shape)
            if np.all(Gi @ y <= hi):
                tried += 1
                assert J <= _objective(y, u0, k_u, G, h, w) * (1 + 1e-9) + 1e-12


def test_cluster_is_the_default_and_agent_never_takes_it(monkeypatch):
    """"cluster" is the default; "agent" (the previous behaviour) neither grows
    a failed cluster nor calls its relaxed QP, even where a joint QP fails."""
    assert load_scene("scenes/doorway_narrow.toml").params.conflict_fallback == "cluster"
    monkeypatch.setattr(joint, "relaxed", lambda *a: pytest.fail("relaxed called"))
    monkeypatch.setattr(joint, "component", lambda *a: pytest.fail("component called"))
    for eps in (1e-12, -1e-12):
        m = run(_nudged(eps, "agent")).metrics
        assert m["joint_relaxed"] == 0


def test_a_bad_value_is_one_clear_error():
    with pytest.raises(MjcbfError, match="params.conflict_fallback"):
        load_scene("scenes/doorway_narrow.toml", overrides=['params.conflict_fallback="all"'])


def test_shake_script_rejects_bad_input_in_one_line(tmp_path):
    """scripts/shake.py: a bad option is one line naming it, exit 2, nothing written."""
    import subprocess

    script = Path(__file__).resolve().parents[1] / "scripts" / "shake.py"
    out = tmp_path / "shake.md"
    for args, field in ((["--nudges", "1e-12,abc"], "--nudges"),
                        (["--scenes", "no_such_scene"], "--scenes"),
                        (["--workers", "0"], "--workers")):
        r = subprocess.run([sys.executable, str(script), *args, "--out", str(out)],
                           capture_output=True, text=True)
        assert r.returncode == 2 and field in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
        assert not out.exists()


def test_a_failed_cluster_grows_to_its_component_and_is_solved_again(monkeypatch):
    """A cluster whose joint QP fails is solved once more with every controlled
    agent joined to it through pair rows: on the first nudge where that
    happens and succeeds, the grown QP's answer meets all its rows, and a
    grown cluster is only ever tried after the smaller one failed."""
    original = joint._joint_qp
    log = []

    def recording(ctrl, comp, *args):
        out = original(ctrl, comp, *args)
        log.append((ctrl.stats.steps, tuple(comp), out))
        return out

    monkeypatch.setattr(joint, "_joint_qp", recording)
    found = None
    for eps in (-1e-12, 1e-12, 1e-10, -1e-10):
        log.clear()
        run(_nudged(eps, "cluster"))
        for t, (step, comp, out) in enumerate(log):
            smaller = [c for s, c, o in log[:t] if s == step and set(c) < set(comp)]
            if smaller or any(s == step and set(c) < set(comp) for s, c, _ in log[:t]):
                assert all(o[0] is None for s, c, o in log[:t] if s == step and c in smaller)
                if out[0] is not None:
                    found = (smaller, comp, out)
        if found:
            break
    assert found is not None
    smaller, comp, jq = found
    x, G, h, joint_h = jq.x, jq.G, jq.h, jq.joint_h
    assert len(comp) > max(len(c) for c in smaller)
    assert np.all(G @ x - h <= 1e-6 * (1.0 + np.abs(h).max()))
    assert len(joint_h) >= len(comp) - 1     # (joined through pair rows)


def test_relaxed_qp_of_a_hand_made_cluster_meets_its_kkt_conditions():
    """joint.relaxed on a made-up two-agent cluster, independent of any run
    (and so of the CPU): two agents each pushed by a soft row to
    u_x >= 0.8, a soft pair row u1_x + u2_x <= 0.5 that no input meets
    together with them, input boxes |u| <= 1 hard. The answer satisfies the
    KKT conditions of min k_u |x - u0|^2 + sum_j w_j max(G_j x - h_j, 0)^2
    on the box: the gradient g vanishes on free coordinates, g <= 0 at an
    upper bound and g >= 0 at a lower one."""
    from mjcbf.qp.solver import SolverPool

    soft_G = np.array([[-1.0, 0, 0, 0], [0, 0, -1.0, 0], [1.0, 0, 1.0, 0]])
    soft_h = np.array([-0.8, -0.8, 0.5])
    soft_w = np.array([100.0, 300.0, 1000.0])
    box_G = np.vstack([np.eye(4), -np.eye(4)])
    jq = joint.JointQP(x=None, G=np.vstack([soft_G, box_G]),
                       h=np.concatenate([soft_h, np.ones(8)]),
                       slack_w=np.concatenate([soft_w, np.full(8, np.inf)]),
                       joint_h=[0.5], u0=np.array([0.9, 0.95, 0.2, -0.99]))
    k_u = 2.0
    x = joint.relaxed(jq, k_u, SolverPool())
    assert x is not None and x.shape == (4,) and np.all(np.abs(x) <= 1 + 1e-9)
    s = np.maximum(soft_G @ x - soft_h, 0.0)
    assert np.all(s > 1e-3)                    # every soft row is violated: a real conflict
    g = 2 * k_u * (x - jq.u0) + soft_G.T @ (2 * soft_w * s)
    tol = 1e-5 * (1 + np.abs(g).max())
    for i in range(4):
        if x[i] >= 1 - 1e-7:
            assert g[i] <= tol
        elif x[i] <= -1 + 1e-7:
            assert g[i] >= -tol
        else:
            assert abs(g[i]) <= tol
