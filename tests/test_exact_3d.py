"""The exact 3-D QP solver (mjcbf.qp.exact3) and the 3-D slack-eliminated
minimiser (mjcbf.qp.shortcuts.soft_minimiser_3d): against PIQP on seeded
random problems (ties, parallel planes and degenerate sets included), their
certificates checked independently, against brute force, and the 2-D code
unchanged."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from mjcbf import qp
from mjcbf.qp import exact, exact3, shortcuts
from mjcbf.vehicles.double_integrator_3d import geodesic_polyhedron

U_MAX = 2.0
_E3, _E1 = np.zeros((0, 3)), np.zeros(0)


def polyhedron(r=U_MAX):
    _, N, off = geodesic_polyhedron()
    return np.array(N), r * np.array(off)


def unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def random_problem(rng, kind):
    """(u_ref, k_u, Gs, hs, ws, A, b) of one of several shapes, nu = 3."""
    u_ref = rng.normal(size=3) * U_MAX
    k_u = float(rng.uniform(0.2, 5.0))
    m = int(rng.integers(0, 20)) if kind != "many_soft" else 60
    Gs = rng.normal(size=(m, 3))
    hs = rng.normal(size=m) * U_MAX
    ws = rng.uniform(0.1, 100.0, size=m)
    r = int(rng.integers(0, 6))
    Ab = rng.normal(size=(r, 3))
    bb = rng.normal(size=r) * U_MAX * 0.5 + 0.3
    Ap, bp = polyhedron()
    A, b = np.concatenate([Ab, Ap]), np.concatenate([bb, bp])
    if kind == "duplicate" and len(A) > 1:
        i = int(rng.integers(0, len(Ab) + 1))
        A, b = np.concatenate([A[:i], A[i:i + 1] * 3.0, A[i:]]), \
            np.concatenate([b[:i], b[i:i + 1] * 3.0, b[i:]])
    elif kind == "parallel":
        i = int(rng.integers(0, len(A)))
        A = np.concatenate([A[i:i + 1], -A[i:i + 1], A])
        b = np.concatenate([b[i:i + 1] - 0.1, -b[i:i + 1] + rng.uniform(-0.1, 0.6), b])
    elif kind == "vertex":
        # Several planes through one point, the reference beyond it.
        v = rng.uniform(-0.5, 0.5, size=3)
        N = unit(rng, 5) * rng.uniform(0.5, 2, size=(5, 1))
        A, b = np.concatenate([N, Ap]), np.concatenate([N @ v, bp])
        u_ref = v + N.sum(0) * 2.0
    elif kind == "edge":
        # Three planes through one line (a tie on the edge).
        v, d = rng.uniform(-0.5, 0.5, size=3), unit(rng, 1)[0]
        N = np.cross(d, unit(rng, 3))
        A, b = np.concatenate([N, Ap]), np.concatenate([N @ v, bp])
        u_ref = v + N.sum(0) * 3.0
    elif kind == "scaled":
        sc = 10.0 ** rng.uniform(-3, 3, size=len(b))
        A, b = A * sc[:, None], b * sc
        ss = 10.0 ** rng.uniform(-3, 3, size=m)
        Gs, hs = Gs * ss[:, None], hs * ss
    elif kind == "heavy":
        ws = ws * 1e5            # the relaxed fallback QP's weights
    elif kind == "near_parallel":
        i = int(rng.integers(0, len(A)))
        A = np.concatenate([A[i] + rng.normal(size=(3, 3)) * 1e-9, A])
        b = np.concatenate([b[i] + rng.normal(size=3) * 1e-9, b])
    elif kind == "interior":
        u_ref = rng.uniform(-0.3, 0.3, size=3)
        b = np.abs(b) + 1.0
    C = np.ascontiguousarray
    return C(u_ref), k_u, C(Gs), C(hs), C(ws), C(A), C(b)


def piqp(u_ref, k_u, Gs, hs, ws, A, b):
    sol = qp.SolverPool().solve(qp.build(u_ref, k_u, [(Gs, hs, ws)], [(A, b)]))
    return sol.ok, sol.x[:3]


def objective(args, u):
    r, k, Gs, hs, ws = args[:5]
    return k * float(np.sum((u - r) ** 2)) + float(np.sum(ws * np.maximum(0.0, Gs @ u - hs) ** 2))


def assert_kkt(args, u, lam):
    """Feasible, and stationary with the multipliers ``lam >= 0`` (checked
    here with numpy, independent of the solver's own measure)."""
    r, k, Gs, hs, ws, A, b = args
    scale = np.linalg.norm(A, axis=1) * (1 + np.abs(u).max()) + np.abs(b)
    assert (A @ u - b <= 1e-12 * scale).all()
    assert lam.min() >= 0.0 and (lam > 0).sum() <= 3
    terms = np.concatenate([[2 * k * (u - r)],
                            2 * (ws * np.maximum(0, Gs @ u - hs))[:, None] * Gs,
                            lam[:, None] * A])
    gs = 1 + np.abs(terms[:len(hs) + 1]).sum()
    assert np.all(lam * np.abs(A @ u - b) <= 1e-8 * gs * (1 + np.abs(u).max()))
    res = terms.sum(0)
    if np.abs(res).max() > 1e-8 * (1 + np.abs(terms).sum()):
        # Round-off of stiff rows: the distance to the optimum that the
        # residual bounds in the active rows' subspace (f is 2k-strongly convex).
        act = A[lam > 0]
        if len(act):
            Q, _ = np.linalg.qr(act.T)
            res = res - Q @ (Q.T @ res)
        assert np.linalg.norm(res) / (2 * k) <= 1e-8 * (1 + np.abs(u).max())


def assert_farkas(args, lam):
    A, b = args[5], args[6]
    sy = lam @ (np.linalg.norm(A, axis=1) + np.abs(b))
    assert lam.min() >= 0 and sy > 0 and (lam > 0).sum() <= 4
    assert np.linalg.norm(lam @ A) <= 1e-11 * sy
    assert lam @ b < -1e-10 * sy


KINDS = ["plain", "duplicate", "parallel", "vertex", "edge", "interior", "many_soft", "scaled",
         "heavy", "near_parallel"]


@pytest.mark.parametrize("kind", KINDS)
def test_against_piqp(kind):
    rng = np.random.default_rng(31 + len(kind))
    counts = {0: 0, 1: 0, 2: 0}
    for _ in range(100):
        args = random_problem(rng, kind)
        st, u, lam, kkt = exact3.solve_exact3(*args)
        counts[st] += 1
        ok, x = piqp(*args)
        if st == 0:
            assert kkt <= exact.KKT_TOL
            assert_kkt(args, u, lam)
            if ok:
                # Close to PIQP's answer; where not very close, no worse.
                du = np.abs(u - x).max()
                assert du <= 1e-4 * U_MAX
                if du > 1e-7 * U_MAX:
                    assert objective(args, u) <= objective(args, x) or \
                        (args[5] @ x - args[6] > 0).any()
            else:
                assert kind == "scaled"   # PIQP calls some badly scaled problems infeasible
        elif st == 1:
            assert not ok
            assert_farkas(args, lam)
    assert counts[0] >= 30 and counts[2] <= 3
    if kind in ("plain", "parallel"):
        assert counts[1] >= 5     # infeasible problems were met


def test_infeasible_tetrahedron_needs_four_rows():
    # a_k.u <= -1 with the outward normals of a regular tetrahedron (sum 0):
    # any three rows are feasible, all four are not; y = (1, 1, 1, 1).
    N = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float) / np.sqrt(3)
    args = (np.array([3.0, 0.5, 0.0]), 1.0, _E3, _E1, _E1, N, -np.ones(4))
    st, u, lam, res = exact3.solve_exact3(*args)
    assert st == 1 and (lam > 0).sum() == 4
    assert_farkas(args, lam)
    np.testing.assert_allclose(lam / lam.max(), 1.0, rtol=1e-12)
    assert not piqp(*args)[0]


def test_infeasible_parallel_planes():
    A = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]])
    b = np.array([-1.0, 5.0, -2.0])             # u2 <= -1 and u2 >= 1
    args = (np.zeros(3), 1.0, _E3, _E1, _E1, A, b)
    st, _, lam, _ = exact3.solve_exact3(*args)
    assert st == 1 and lam[1] == 0.0
    assert_farkas(args, lam)


def test_vertex_optimum_multipliers():
    # Five planes through (0.2, 0, 0), the reference straight beyond.
    A = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [1, 0, 0]], float)
    b = A @ np.array([0.2, 0.0, 0.0])
    args = (np.array([1.0, 0.0, 0.0]), 1.0, _E3, _E1, _E1, A, b)
    st, u, lam, kkt = exact3.solve_exact3(*args)
    assert st == 0 and np.allclose(u, [0.2, 0.0, 0.0], atol=1e-14)
    assert_kkt(args, u, lam)


def test_batch_matches_single_solves():
    rng = np.random.default_rng(5)
    probs = [random_problem(rng, "plain") for _ in range(12)]
    Ap = polyhedron()[0]

    def block(parts, with_w):
        G = np.ascontiguousarray(np.concatenate([p[0] for p in parts]).reshape(-1, 3))
        h = np.concatenate([p[1] for p in parts])
        off = np.cumsum([0] + [len(p[1]) for p in parts]).astype(np.int64)
        return G, h, (np.concatenate([p[2] for p in parts]) if with_w else None), off

    n_in = len(Ap)
    Gs, hs, ws, so = block([p[2:5] for p in probs], True)
    Ga, ha, _, ao = block([(p[5][:-n_in], p[6][:-n_in]) for p in probs], False)
    # The polyhedron in two blocks: three hard blocks, as the controller's
    # (braking, speed, input set).
    half = n_in // 2
    Gb, hb, _, bo = block([(p[5][-n_in:-half], p[6][-n_in:-half]) for p in probs], False)
    Gc, hc, _, co = block([(p[5][-half:], p[6][-half:]) for p in probs], False)
    todo = np.ones(len(probs), dtype=bool)
    todo[3] = False
    st, U, lam, kkt = exact3.solve_batch3(np.array([p[0] for p in probs]),
                                          np.array([p[1] for p in probs]), (Gs,), (hs,), (ws,),
                                          (so,), (Ga, Gb, Gc), (ha, hb, hc), (ao, bo, co), todo)
    assert st[3] == -1 and set(st[todo]) <= {0, 1}
    for n, p in enumerate(probs):
        if n == 3:
            continue
        s1, u1, l1, _ = exact3.solve_exact3(*p)
        assert st[n] == s1
        m = len(ha) + len(hb)
        lb = np.concatenate([lam[ao[n]:ao[n + 1]], lam[len(ha) + bo[n]:len(ha) + bo[n + 1]],
                             lam[m + co[n]:m + co[n + 1]]])
        assert np.array_equal(U[n], u1) and np.array_equal(lb, l1)


def test_certificate_rejects_a_perturbed_answer():
    rng = np.random.default_rng(9)
    args = random_problem(rng, "vertex")
    st, u, lam, kkt = exact3.solve_exact3(*args)
    assert st == 0 and exact3.certificate3(u, *args)[0] <= exact.KKT_TOL
    assert exact3.certificate3(u + np.array([1e-5, -1e-5, 1e-5]), *args)[0] > 1e-7


def test_lifted_2d_problems_match_the_2d_solver():
    # A 2-D problem with a free third input (no row touches it): the 3-D
    # optimum is the 2-D one with u2 = u_ref2.
    from test_exact import random_problem as random_2d

    rng = np.random.default_rng(3)
    for kind in ("plain", "vertex", "parallel", "heavy"):
        for _ in range(30):
            r, k, Gs, hs, ws, A, b = random_2d(rng, kind)
            z = np.zeros((len(A), 1)), np.zeros((len(Gs), 1))
            lift = (np.append(r, 0.7), k, np.hstack([Gs, z[1]]), hs, ws, np.hstack([A, z[0]]), b)
            st2, u2, lam2, _ = exact.solve_exact(r, k, Gs, hs, ws, A, b)
            st3, u3, lam3, _ = exact3.solve_exact3(*(np.ascontiguousarray(a) if
                                                    isinstance(a, np.ndarray) else a for a in lift))
            assert st3 == st2
            if st2 == 0:
                np.testing.assert_allclose(u3, np.append(u2, 0.7), rtol=0, atol=1e-9)


def test_2d_code_unchanged():
    """The 2-D solver and minimiser on seeded problems give the answers they
    gave before the 3-D code (digest of their outputs, 12 significant digits);
    the dispatcher returns the 2-D kernel's arrays bit for bit."""
    from test_exact import random_problem as random_2d

    rng = np.random.default_rng(2025)
    out = []
    for kind in ("plain", "vertex", "parallel", "scaled"):
        for _ in range(25):
            st, u, lam, _ = exact.solve_exact(*random_2d(rng, kind))
            out.append(np.concatenate([[st], u, lam]))
    U_ref = rng.normal(size=(40, 2))
    owner = np.sort(rng.integers(0, 40, size=120)).astype(np.int64)
    G, h, w = rng.normal(size=(120, 2)), rng.normal(size=120), rng.uniform(1, 50, size=120)
    U, ok = shortcuts.soft_minimiser_2d(U_ref, np.ones(40), G, h, w, owner, 4)
    U_d, ok_d = shortcuts.soft_minimiser(U_ref, np.ones(40), G, h, w, owner, 4)
    assert np.array_equal(U, U_d) and np.array_equal(ok, ok_d)
    out.append(U.ravel())
    text = ",".join(f"{x:.12g}" for x in np.concatenate(out))
    assert hashlib.sha256(text.encode()).hexdigest()[:16] == DIGEST_2D


DIGEST_2D = "aa6b58df7d6a14e8"
"""Recorded with the 2-D code of main (3b85e77) before the 3-D solver was added."""


def _gradient(u, u_ref, k_u, G, h, w):
    return 2 * k_u * (u - u_ref) + 2 * (w * np.maximum(G @ u - h, 0.0)) @ G


def test_soft_minimiser_3d_against_brute_force():
    rng = np.random.default_rng(11)
    k = 60
    U_ref = rng.uniform(-1.0, 1.0, size=(k, 3))
    k_u = rng.uniform(0.5, 3.0, size=k)
    owner = np.sort(rng.integers(0, k, size=200)).astype(np.int64)
    G = rng.normal(size=(200, 3))
    h = np.einsum("qj,qj->q", G, U_ref[owner]) + rng.normal(scale=0.4, size=200)
    w = rng.uniform(1.0, 200.0, size=200)
    U, ok = shortcuts.soft_minimiser_3d(U_ref, k_u, G, h, w, owner, 4)
    assert ok.mean() > 0.8
    g = np.linspace(-1.0, 1.0, 41)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    for n in range(k):
        rows = owner == n
        args = (U_ref[n], k_u[n], G[rows], h[rows], w[rows])
        # The unconstrained exact solver's answer (other code: Newton with line searches).
        st, u_x, _, _ = exact3.solve_exact3(*args, _E3, _E1)
        assert st == 0
        if not ok[n]:
            continue
        np.testing.assert_allclose(U[n], u_x, rtol=0, atol=1e-10)
        assert np.abs(_gradient(U[n], *args)).max() <= 1e-9 * (1 + w[rows].sum())
        # Brute force: no point of a grid around u (0.05 cells, 2 wide) is lower.
        pts = U[n] + grid
        res = np.maximum(pts @ G[rows].T - h[rows], 0.0)
        f = k_u[n] * ((pts - U_ref[n]) ** 2).sum(1) + (w[rows] * res * res).sum(1)
        assert f.min() >= objective(args + (None, None), U[n]) - 1e-12


def test_soft_minimiser_3d_reports_an_unconverged_active_set():
    # u_ref = 0 violates row A (u1 <= -1) only; the minimiser with A active,
    # (0, -0.5, 0), violates row B (u0 - u1 <= 0.2): one update is not enough.
    G = np.array([[0.0, 1.0, 0.0], [1.0, -1.0, 0.0]])
    h, w, owner = np.array([-1.0, 0.2]), np.ones(2), np.zeros(2, dtype=np.int64)
    _, ok1 = shortcuts.soft_minimiser_3d(np.zeros((1, 3)), np.ones(1), G, h, w, owner, 1)
    U4, ok4 = shortcuts.soft_minimiser_3d(np.zeros((1, 3)), np.ones(1), G, h, w, owner, 4)
    assert not ok1[0] and ok4[0]
    np.testing.assert_allclose(_gradient(U4[0], np.zeros(3), 1.0, G, h, w), 0.0, atol=1e-12)


def test_sphere_swap_uses_the_3d_paths(monkeypatch):
    """sphere16 (4 s): the minimiser answers 3-D agents (answer 1); with
    ``qp_solver = "exact"`` the exact solver answers every other one (5)."""
    import mjcbf
    from mjcbf.controllers.cbfvo.controller import CbfVoController

    answers = []
    orig = CbfVoController._group

    def group(self, *a):
        out = orig(self, *a)
        answers.extend(self.last[-1].answer.tolist())
        return out

    monkeypatch.setattr(CbfVoController, "_group", group)
    # The warm-up covers the 3-D kernels' argument types: no step compiles.
    kernels = [shortcuts.soft_minimiser_3d, exact3.solve_batch3]
    qp.warm_up()
    before = [len(kf.signatures) for kf in kernels]
    m = {}
    for solver in ("piqp", "exact"):
        answers.clear()
        scene = mjcbf.load_scene("scenes/sphere16.toml",
                                 overrides=["duration=4", f'params.qp_solver="{solver}"'])
        m[solver] = mjcbf.run(scene).metrics
        counts = np.bincount(answers, minlength=6)
        assert counts[1] > 50
        assert (counts[5] > 100 and counts[2] == 0) if solver == "exact" else counts[5] == 0
    assert m["exact"]["exact_solves"] > 100 and m["exact"]["qp_solves"] == 0
    assert m["exact"]["collisions"] == 0 and m["piqp"]["collisions"] == 0
    assert [len(kf.signatures) for kf in kernels] == before
