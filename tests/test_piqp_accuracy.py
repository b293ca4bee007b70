"""PIQP's accuracy on a controller QP is set by its duality-gap tolerance
(docs/scale.md, "Whole runs with either solver"): circle4's first QP of agent
0, whose objective is ~1e-9 at the optimum, with the controller's settings,
with eps_abs/eps_rel tightened and with the duality gap tightened, against the
exact solver's certified answer."""

from __future__ import annotations

import mujoco
import numpy as np
import piqp
import pytest

import mjcbf
from mjcbf import qp
from mjcbf.controllers import make_controller
from mjcbf.qp import exact
from mjcbf.world import World


@pytest.fixture(scope="module")
def first_qp():
    """Agent 0's QP at circle4's first step: ``(u_ref, k_u, soft, A, b)``."""
    scene = mjcbf.load_scene("scenes/circle4.toml")
    w = World(scene)
    c = make_controller(scene.method, w)
    mujoco.mj_step1(w.model, w.data)
    c(w.model, w.data)
    g = c.last[0]
    soft = g.soft.rows_of(0)
    A = np.concatenate([g.hard.rows_of(0)[0], g.speed.rows_of(0)[0], g.inputs.rows_of(0)[0]])
    b = np.concatenate([g.hard.rows_of(0)[1], g.speed.rows_of(0)[1], g.inputs.rows_of(0)[1]])
    return np.ascontiguousarray(g.u_ref[0]), float(c.k_u[0]), soft, A, b


def _piqp(first_qp, **settings):
    u_ref, k_u, soft, A, b = first_qp
    prob = qp.build(u_ref, k_u, [soft], [(A, b)])
    s = piqp.DenseSolver()
    s.settings.verbose = False
    s.settings.eps_abs, s.settings.eps_rel = 1e-8, 1e-9   # (mjcbf.qp.SolverPool's)
    for key, value in settings.items():
        setattr(s.settings, key, value)
    s.setup(np.asfortranarray(prob.P), prob.c, None, None, np.asfortranarray(prob.G), None,
            prob.h, prob.lb, prob.ub)
    assert s.solve() == piqp.PIQP_SOLVED
    return np.array(s.result.x[:2])


def test_the_duality_gap_tolerance_sets_piqps_accuracy(first_qp):
    u_ref, k_u, soft, A, b = first_qp
    status, u, _, kkt = exact.solve_exact(u_ref, k_u, *soft, A, b)
    assert status == 0 and kkt <= exact.KKT_TOL
    u_max = float(np.max(b / np.linalg.norm(A, axis=1)))   # (the input polygon's rows)
    err = lambda x: float(np.max(np.abs(x - u))) / u_max   # noqa: E731
    default = _piqp(first_qp)
    assert 1e-5 < err(default) < 3e-5
    assert np.max(A @ default - b) < -1e-5   # (inside the polygon, off its edge)
    assert 1e-5 < err(_piqp(first_qp, eps_abs=1e-10, eps_rel=1e-10)) < 3e-5
    assert err(_piqp(first_qp, eps_duality_gap_abs=1e-10, eps_duality_gap_rel=1e-11)) < 5e-8
    assert err(_piqp(first_qp, eps_duality_gap_abs=1e-12, eps_duality_gap_rel=1e-13)) < 5e-10
