"""The exact 2-D QP solver (mjcbf.qp.exact) against PIQP on seeded random
problems, ties and degenerate sets included, and its certificates."""

from __future__ import annotations

import numpy as np
import pytest

from mjcbf import qp
from mjcbf.qp import exact

U_MAX = 2.0
_E2, _E1 = np.zeros((0, 2)), np.zeros(0)


def polygon(n=8, r=U_MAX):
    th = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(th), np.sin(th)], 1), np.full(n, r * np.cos(np.pi / n))


def random_problem(rng, kind):
    """(u_ref, k_u, Gs, hs, ws, A, b) of one of several shapes."""
    u_ref = rng.normal(size=2) * U_MAX
    k_u = float(rng.uniform(0.2, 5.0))
    m = int(rng.integers(0, 25)) if kind != "many_soft" else 60
    Gs = rng.normal(size=(m, 2))
    hs = rng.normal(size=m) * U_MAX
    ws = rng.uniform(0.1, 100.0, size=m)
    r = int(rng.integers(0, 6))
    Ab = rng.normal(size=(r, 2))
    bb = rng.normal(size=r) * U_MAX * 0.5 + 0.3
    Ap, bp = polygon(int(rng.integers(4, 17)))
    A, b = np.concatenate([Ab, Ap]), np.concatenate([bb, bp])
    if kind == "duplicate" and len(A) > 1:
        i = int(rng.integers(0, len(A)))
        A, b = np.concatenate([A, A[i:i + 1] * 3.0]), np.concatenate([b, b[i:i + 1] * 3.0])
    elif kind == "parallel":
        i = int(rng.integers(0, len(A)))
        A = np.concatenate([A, A[i:i + 1], -A[i:i + 1]])
        b = np.concatenate([b, b[i:i + 1] - 0.1, -b[i:i + 1] + 0.5])
    elif kind == "vertex":
        # Several rows through one point, the reference beyond it.
        v = rng.uniform(-0.5, 0.5, size=2)
        th = rng.uniform(0, 2 * np.pi, size=4)
        N = np.stack([np.cos(th), np.sin(th)], 1) * rng.uniform(0.5, 2, size=(4, 1))
        A, b = np.concatenate([N, Ap]), np.concatenate([N @ v, bp])
        u_ref = v + N.sum(0) * 2.0
    elif kind == "scaled":
        # The same sets with every row scaled by 1e-3 .. 1e3.
        sc = 10.0 ** rng.uniform(-3, 3, size=len(b))
        A, b = A * sc[:, None], b * sc
        ss = 10.0 ** rng.uniform(-3, 3, size=m)
        Gs, hs = Gs * ss[:, None], hs * ss
    elif kind == "heavy":
        ws = ws * 1e5            # the relaxed fallback QP's weights
    elif kind == "near_parallel":
        i = int(rng.integers(0, len(A)))
        th = rng.normal(size=3) * 1e-9
        R = [np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) for t in th]
        A = np.concatenate([A] + [A[i:i + 1] @ Rt.T for Rt in R])
        b = np.concatenate([b, b[i] + rng.normal(size=3) * 1e-9])
    elif kind == "interior":
        u_ref = rng.uniform(-0.3, 0.3, size=2)
        b = np.abs(b) + 1.0
    return u_ref, k_u, Gs, hs, ws, A, b


def piqp(u_ref, k_u, Gs, hs, ws, A, b):
    prob = qp.build(u_ref, k_u, [(Gs, hs, ws)], [(A, b)])
    sol = qp.SolverPool().solve(prob)
    return sol.ok, sol.x[:2]


KINDS = ["plain", "duplicate", "parallel", "vertex", "interior", "many_soft", "scaled", "heavy",
         "near_parallel"]


@pytest.mark.parametrize("kind", KINDS)
def test_against_piqp(kind):
    rng = np.random.default_rng(17 + len(kind))
    counts = {0: 0, 1: 0, 2: 0}
    for _ in range(150):
        args = random_problem(rng, kind)
        st, u, lam, kkt = exact.solve_exact(*args)
        counts[st] += 1
        ok, x = piqp(*args)
        A, b = args[5], args[6]
        if st == 0:
            assert kkt <= 1e-9 and lam.min() >= 0.0
            # Independent checks: feasible, and stationary with lam.
            scale = np.hypot(A[:, 0], A[:, 1]) * (1 + np.abs(u).max()) + np.abs(b)
            assert (A @ u - b <= 1e-12 * scale).all()
            r, k, Gs, hs, ws = args[:5]
            terms = np.concatenate([[2 * k * (u - r)],
                                    2 * (ws * np.maximum(0, Gs @ u - hs))[:, None] * Gs,
                                    lam[:, None] * A])
            res = terms.sum(0)
            if np.abs(res).max() > 1e-8 * (1 + np.abs(terms).sum()):
                # Round-off of stiff rows: the distance to the optimum that
                # the residual bounds (f is 2 k-strongly convex) is tiny.
                act = np.nonzero(lam > 0)[0]
                assert len(act) <= 1
                if len(act):
                    d = np.array([-A[act[0], 1], A[act[0], 0]]) / np.hypot(*A[act[0]])
                    step = abs(d @ res) / (2 * k)
                else:
                    step = np.hypot(*res) / (2 * k)
                assert step <= 1e-8 * (1 + np.abs(u).max())
            if ok:
                assert np.abs(u - x).max() <= 1e-6 * U_MAX
            else:
                # PIQP calls some badly scaled feasible problems infeasible.
                assert kind == "scaled"
        elif st == 1:
            assert not ok
            assert lam.min() >= 0 and lam @ b < 0
            assert np.abs(lam @ A).max() <= 1e-10 * np.abs(lam).sum()
    assert counts[0] >= 80
    assert counts[2] <= 3


def test_infeasible_by_hand():
    # u0 <= -1 and u0 >= 1, plus a box: infeasible, certified by the two rows.
    A = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [-1.0, 0.0]])
    b = np.array([2.0, -1.0, 2.0, 2.0, -1.0])
    st, u, lam, res = exact.solve_exact(np.zeros(2), 1.0, _E2, _E1, _E1, A, b)
    assert st == 1
    assert lam @ b < 0 and np.allclose(lam @ A, 0.0)
    assert not piqp(np.zeros(2), 1.0, _E2, _E1, _E1, A, b)[0]


def test_infeasible_three_rows():
    # A triangle pointing away from the reference: no two rows are parallel.
    A = np.array([[1.0, 0.0], [-1.0, 1.0], [-1.0, -1.0]])
    b = np.array([-1.0, 0.0, 0.0])
    st, u, lam, res = exact.solve_exact(np.array([3.0, 0.0]), 1.0, _E2, _E1, _E1, A, b)
    assert st == 1 and (lam > 0).sum() == 3
    assert lam @ b < 0 and np.allclose(lam @ A, 0.0)


def test_vertex_optimum_multipliers():
    A = np.array([[1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])   # three rows through (0.2, 0)
    b = np.array([0.2, 0.2, 0.2])
    st, u, lam, kkt = exact.solve_exact(np.array([1.0, 0.0]), 1.0, _E2, _E1, _E1, A, b)
    assert st == 0 and np.allclose(u, [0.2, 0.0])
    grad = 2.0 * (u - [1.0, 0.0])
    assert np.allclose(grad + lam @ A, 0.0, atol=1e-12) and lam.min() >= 0


def test_soft_rows_only():
    Gs = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    hs = np.array([0.0, 0.0, -1.0])
    ws = np.array([1.0, 3.0, 2.0])
    A, b = polygon()
    st, u, lam, kkt = exact.solve_exact(np.array([1.0, 0.0]), 1.0, Gs, hs, ws, A, b)
    # Minimiser: u0 = 1 / (1 + 4) (rows 0, 1), u1 = -2 / (1 + 2) (row 2).
    assert st == 0 and np.allclose(u, [0.2, -2.0 / 3.0]) and not lam.any()


def test_zero_row():
    A, b = np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([-1e-3, 1.0])
    assert exact.solve_exact(np.zeros(2), 1.0, _E2, _E1, _E1, A, b)[0] == 1
    b[0] = 0.0
    assert exact.solve_exact(np.zeros(2), 1.0, _E2, _E1, _E1, A, b)[0] == 0


def test_tangent_degenerate():
    # The feasible set is one point (two parallel rows meet): correct or handed off.
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([0.5, -0.5, 1.0, 1.0])
    st, u, lam, kkt = exact.solve_exact(np.array([-2.0, 3.0]), 1.0, _E2, _E1, _E1, A, b)
    assert st == 2 or (st == 0 and np.allclose(u, [0.5, 1.0]))


def test_batch_matches_single():
    rng = np.random.default_rng(5)
    probs = [random_problem(rng, "plain") for _ in range(12)]
    k = len(probs)

    def block(parts, with_w):
        G = np.concatenate([p[0] for p in parts])
        h = np.concatenate([p[1] for p in parts])
        off = np.cumsum([0] + [len(p[1]) for p in parts]).astype(np.int64)
        w = np.concatenate([p[2] for p in parts]) if with_w else None
        return G, h, w, off

    Gs, hs, ws, so = block([(p[2], p[3], p[4]) for p in probs], True)
    # Hard rows split into three blocks as the controller's (braking rows,
    # then the polygon in two: its speed and input rows).
    Ga, ha, _, ao = block([(p[5][:-4], p[6][:-4]) for p in probs], False)
    Gb, hb, _, bo = block([(p[5][-4:-2], p[6][-4:-2]) for p in probs], False)
    Gc, hc, _, co = block([(p[5][-2:], p[6][-2:]) for p in probs], False)
    U_ref = np.array([p[0] for p in probs])
    k_u = np.array([p[1] for p in probs])
    todo = np.ones(k, dtype=bool)
    todo[3] = False
    st, U, lam, kkt = exact.solve_batch(U_ref, k_u, (Gs,), (hs,), (ws,), (so,), (Ga, Gb, Gc),
                                        (ha, hb, hc), (ao, bo, co), todo)
    assert st[3] == -1
    for n, p in enumerate(probs):
        if n == 3:
            continue
        s1, u1, l1, _ = exact.solve_exact(*p)
        assert st[n] == s1
        if s1 == 0:
            assert np.allclose(U[n], u1, rtol=0, atol=1e-12)
            m = len(ha) + len(hb)
            lb = np.concatenate([lam[ao[n]:ao[n + 1]], lam[len(ha) + bo[n]:len(ha) + bo[n + 1]],
                                 lam[m + co[n]:m + co[n + 1]]])
            assert np.allclose(lb, l1)


def test_offsets():
    owner = np.array([0, 0, 2, 2, 2], dtype=np.int64)
    assert exact.offsets(owner, 4).tolist() == [0, 2, 2, 5, 5]


def test_batch_on_controller_rows(monkeypatch):
    """solve_batch on a controller's own row blocks (circle8, a few seconds):
    every agent PIQP solved gets a certified answer close to PIQP's."""
    import mjcbf
    from mjcbf.controllers.cbfvo.controller import CbfVoController

    seen = []
    orig = CbfVoController._group

    def group(self, *a):
        out = orig(self, *a)
        g = self.last[-1]
        k = len(g.index)
        off = [exact.offsets(b.owner, k) for b in (g.soft, g.hard, g.speed, g.inputs)]
        todo = g.answer == 2
        st, U, lam, kkt = exact.solve_batch(
            g.u_ref, self.k_u[g.index], (g.soft.G,), (g.soft.h,), (g.soft.w,), (off[0],),
            (g.hard.G, g.speed.G, g.inputs.G), (g.hard.h, g.speed.h, g.inputs.h),
            tuple(off[1:]), todo)
        seen.extend((st[n], kkt[n], np.abs(U[n] - g.u[n]).max()) for n in np.nonzero(todo)[0])
        return out

    monkeypatch.setattr(CbfVoController, "_group", group)
    monkeypatch.setattr(CbfVoController, "use_whole", False)   # (its kernel does _group's work)
    from pathlib import Path

    scene = Path(__file__).resolve().parents[1] / "scenes" / "circle8.toml"
    mjcbf.run(mjcbf.load_scene(scene, overrides=["duration=6"]))
    assert len(seen) > 50
    for st, kkt, du in seen:
        assert st == 0 and kkt <= 1e-9 and du <= 1e-3
