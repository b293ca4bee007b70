"""The CBF-VO controller (mjcbf.controllers.cbfvo): every exact answer it gives
(u_ref, the slack-eliminated minimiser, PIQP) is the optimum of that agent's
QP, judged by KKT residuals and against PIQP; the answer accounting."""

import numpy as np
import pytest
from scipy.optimize import nnls

from mjcbf import qp
from mjcbf.controllers.cbfvo import CBF, CBFVO, HVO, ROW_TOL, CbfVoController, GroupStep
from mjcbf.world import World

from cbfvo_support import random_scene, set_state


def agent_qp(step: GroupStep, n: int, k_u: float, vo_hard: bool):
    """Agent ``n``'s exact QP from the step's row blocks: ``(soft, hard)``
    lists of ``(G, h, w)`` and ``(G, h)`` (the controller's QP, module doc of
    mjcbf.controllers.cbfvo.controller; the scene has no non-disc obstacle)."""
    gv, hv, wv = step.soft.rows_of(n)
    hard = [step.hard.rows_of(n)[:2], step.speed.rows_of(n)[:2], step.inputs.rows_of(n)[:2]]
    if vo_hard:
        return [], hard + [(gv, hv)]
    return [(gv, hv, wv)], hard


def kkt_residual(u, u_ref, k_u, soft, hard, active_tol):
    """KKT residuals of ``min k_u |u - u_ref|^2 + sum w max(0, G u - h)^2`` s.t.
    the hard rows, with multipliers ``mu >= 0`` on the hard rows within
    ``active_tol`` (relative) of active, from an NNLS: ``(stationarity,
    complementarity mu . slack, scale of the gradient's terms)``."""
    grad = 2.0 * k_u * (u - u_ref)
    scale = 1.0 + np.abs(grad).max()
    for G, h, w in soft:
        t = 2.0 * (w * np.maximum(G @ u - h, 0.0))[:, None] * G
        grad = grad + t.sum(axis=0)
        scale += np.abs(t).sum()
    G = np.concatenate([b[0] for b in hard])
    h = np.concatenate([b[1] for b in hard])
    act = G @ u - h >= -active_tol * (1.0 + np.abs(h))
    if not act.any():
        return float(np.abs(grad).max()), 0.0, scale
    mu, res = nnls(G[act].T, -grad)
    return float(res), float(mu @ np.abs(h[act] - G[act] @ u)), scale


def hard_violation(u, hard):
    G = np.concatenate([b[0] for b in hard])
    h = np.concatenate([b[1] for b in hard])
    return float(np.max(G @ u - h, initial=0.0)), float(np.max(np.abs(h), initial=0.0))


def _check_step(ctrl, step, pool, vo_hard):
    """Check every exact answer of one group step; its answer counts (5,)."""
    for n, i in enumerate(step.index.tolist()):
        a = int(step.answer[n])
        u, u_ref, k_u = step.u[n], step.u_ref[n], float(ctrl.k_u[i])
        if a == 3:                                 # relaxed: only the input set stays hard
            gi, hi, _ = step.inputs.rows_of(n)
            assert hard_violation(u, [(gi, hi)])[0] <= ROW_TOL
        if a > 2:
            continue
        soft, hard = agent_qp(step, n, k_u, vo_hard)
        viol, hmax = hard_violation(u, hard)
        if a <= 1:
            assert viol <= 0.0                     # checked exactly by the controller
        else:
            assert viol <= ROW_TOL * (1.0 + hmax)
        # PIQP's answers are interior-point solutions: a row that binds at the
        # optimum may be inactive by ~1e-6 there (its multiplier still needed).
        tol = 1e-10 if a <= 1 else 1e-5
        res, comp, scale = kkt_residual(u, u_ref, k_u, soft, hard, 1e-10 if a <= 1 else 1e-4)
        assert res <= tol * scale and comp <= tol * scale, (a, res, comp, scale)
        if a == 0:
            np.testing.assert_array_equal(u, u_ref)
        # The same QP, built here from the documented blocks, solved afresh
        # by PIQP (an interior-point answer: ~1e-6 off where a row nearly binds).
        sol = pool.solve(qp.build(u_ref, k_u, soft, hard))
        assert sol.ok
        np.testing.assert_allclose(u, sol.x[:len(u)], atol=1e-5)
    return np.bincount(step.answer, minlength=5)


@pytest.mark.parametrize("config", [CBFVO, CBF, HVO], ids=["cbfvo", "cbf", "hvo"])
def test_exact_answers_are_optimal_for_their_qp(config):
    # Random states of a dense and a sparse scene: every answer 0 (u_ref),
    # 1 (minimiser) and 2 (PIQP) is feasible for the agent's hard rows and
    # stationary (KKT), and equals PIQP's solution of the same QP.
    pool = qp.SolverPool()
    counts = np.zeros(5, dtype=int)
    for box, vmax in ((18.0, 1.0), (30.0, 0.1)):
        world = World(random_scene(n=40, box=box, seed=1))
        ctrl = CbfVoController(world, config)
        rng = np.random.default_rng(5)
        agent_steps = 0
        for trial in range(3):
            set_state(world, rng, vmax=vmax)
            world.data.time = 0.05 * (trial + 1)
            ctrl.compute(world.data)
            assert len(ctrl.last) == 1
            step = ctrl.last[0]
            np.testing.assert_array_equal(step.index, world.controlled)
            agent_steps += len(step.index)
            counts += _check_step(ctrl, step, pool, config.vo_hard)
        # PIQP's exact solves and the shortcuts add up to the controlled agent-steps.
        assert ctrl.stats.qp_solves + ctrl.closed_form_solves == agent_steps
    assert counts[0] > 0 and counts[2] > 0        # the states exercise the shortcuts and PIQP
    if config is CBFVO:
        assert counts[1] > 10
    else:
        assert counts[1] == 0                      # no soft rows (CBF) or hard VO rows (hVO)
