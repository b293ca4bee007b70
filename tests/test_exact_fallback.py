"""The fallback with ``params.qp_solver = "exact"``: the exact solver answers
an agent's relaxed QP (certified optima only; else PIQP, as with the default
solver), and a failure the exact solver certified infeasible is not tested
again for ``qp_conflicts``."""

from __future__ import annotations

import numpy as np
import pytest

import mjcbf
from mjcbf.controllers.cbfvo import fallback
from mjcbf.qp import exact
from mjcbf.qp.solver import SolverPool


def _doorway(solver: str):
    return mjcbf.load_scene("scenes/doorway.toml", overrides=[f'params.qp_solver="{solver}"'])


@pytest.fixture(scope="module")
def relaxed_qps():
    """The relaxed QPs of doorway's failed QPs with the exact solver:
    ``relaxed_solve``'s arguments after the pool."""
    seen = []
    real = fallback.relaxed_solve

    def spy(pool, *args):
        seen.append(tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a
                          for a in args))
        return real(pool, *args)

    fallback.relaxed_solve = spy
    try:
        r = mjcbf.run(_doorway("exact"))
    finally:
        fallback.relaxed_solve = real
    assert r.metrics["qp_failures"] == len(seen) > 0   # (then resolved jointly)
    return seen


def test_the_exact_relaxed_answer_is_certified_and_matches_piqps(relaxed_qps):
    pool = SolverPool()
    for u_ref, k_u, soft, relax, inputs, w, use_exact in relaxed_qps:
        assert use_exact
        u = fallback.relaxed_solve(pool, u_ref, k_u, soft, relax, inputs, w, True)
        u_piqp = fallback.relaxed_solve(pool, u_ref, k_u, soft, relax, inputs, w, False)
        G = np.concatenate([soft[0]] + [g for g, _ in relax])
        h = np.concatenate([soft[1]] + [b for _, b in relax])
        ws = np.concatenate([soft[2], np.broadcast_to(w, (len(h) - len(soft[1]),))])
        kkt, _ = exact.certificate(u, u_ref, float(k_u), G, h, ws, *inputs)
        assert kkt <= exact.KKT_TOL
        u_max = float(np.max(inputs[1] / np.linalg.norm(inputs[0], axis=1)))
        assert np.max(np.abs(u - u_piqp)) <= 1e-6 * u_max


def test_an_uncertain_exact_answer_goes_to_piqp(relaxed_qps, monkeypatch):
    u_ref, k_u, soft, relax, inputs, w, _ = relaxed_qps[0]
    pool = SolverPool()
    u_piqp = fallback.relaxed_solve(pool, u_ref, k_u, soft, relax, inputs, w, False)
    monkeypatch.setattr(fallback, "solve_exact",
                        lambda *a: (2, np.full(2, 1e3), np.zeros(0), 1.0))
    u = fallback.relaxed_solve(pool, u_ref, k_u, soft, relax, inputs, w, True)
    assert np.array_equal(u, u_piqp)


def test_conflicts_counted_without_a_second_certificate(monkeypatch):
    # Each failed QP is counted a conflict exactly where its braking, speed
    # and input rows admit no input (certified_infeasible, asked here for
    # every failure), though the controller no longer asks it.
    expected, asked = [], []
    real_fail, real_cert = fallback.fail, fallback.certified_infeasible

    def fail(ctrl, veh, X_all, row, i, u_ref, n, hard, soft, speed, inputs, certified=False):
        if ctrl._hmin_a[n] >= 0.0:
            expected.append(real_cert(u_ref, (hard.rows_of(n)[:2], speed.rows_of(n)[:2],
                                              inputs.rows_of(n)[:2])))
        return real_fail(ctrl, veh, X_all, row, i, u_ref, n, hard, soft, speed, inputs,
                         certified)

    def cert(*args):
        asked.append(1)
        return real_cert(*args)

    monkeypatch.setattr(fallback, "fail", fail)
    monkeypatch.setattr(fallback, "certified_infeasible", cert)
    from mjcbf.controllers.cbfvo import controller
    monkeypatch.setattr(controller, "fail", fail)
    r = mjcbf.run(_doorway("exact"))
    assert r.metrics["qp_failures"] > 0 and asked == []
    assert r.metrics["qp_conflicts"] == sum(expected)
