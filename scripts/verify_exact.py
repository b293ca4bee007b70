"""Check the exact 2-D QP solver (:mod:`mjcbf.qp.exact`) on real controller QPs.

Runs the shipped scenes (the large ones truncated), then random soak-like
scenes, records every QP the controller hands to PIQP (its exact QPs and the
relaxed fallback QPs, ``nu = 2`` only) with PIQP's answer, and solves each
again with the exact solver in the same process. Prints the verdict
agreement, the largest ``|u - u_piqp| / u_max`` (and, where that is large,
which answer has the lower objective), the distance to an independent
reference (PIQP's answer polished on its active set with numpy), the largest
KKT measure, the hand-offs (status 2) and the time per QP of both solvers.

Usage::

    python scripts/verify_exact.py [--max-qps 100000] [--random-agents 12] [--dump odd.pkl]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import mjcbf
from mjcbf.formations.random import random_scene_document
from mjcbf.qp import exact
from mjcbf.qp.solver import SolverPool

ROOT = Path(__file__).resolve().parents[1]
TRUNCATE = {"circle100": 30.0, "crossing1000": 8.0}
"""Scenes simulated only for this long, in [s]."""


class _Enough(Exception):
    """Raised from the recording hook once the budget is reached."""


def arrays_of(prob):
    """``(u_ref, k_u, Gs, hs, ws, A, b)`` of a :class:`mjcbf.qp.Problem`
    (slacks eliminated: a row with a -1 slack entry is soft)."""
    nu = prob.nu
    P, c, G, h = prob.P, prob.c, prob.G, prob.h
    k_u = P[0, 0] / 2.0
    u_ref = -c[:nu] / (2.0 * k_u)
    slack = G[:, nu:]
    soft = (slack == -1.0).any(axis=1)
    cols = np.argmax(slack == -1.0, axis=1)[soft] if slack.shape[1] else np.zeros(0, int)
    ws = np.diag(P)[nu + cols] / 2.0
    Gs, hs = np.ascontiguousarray(G[soft, :nu]), np.ascontiguousarray(h[soft])
    A, b = np.ascontiguousarray(G[~soft, :nu]), np.ascontiguousarray(h[~soft])
    return u_ref, float(k_u), Gs, hs, np.ascontiguousarray(ws), A, b


def record(scene, budget):
    """Run ``scene`` and return ``[(arrays, piqp_ok, piqp_u, piqp_seconds)]``
    (at most ``budget``) and the scene's largest ``u_max``."""
    out = []
    orig = SolverPool.solve

    def solve(self, prob):
        sol = orig(self, prob)
        if prob.nu == 2:
            out.append((arrays_of(prob), sol.ok, sol.x[:2].copy(), sol.seconds))
            if len(out) >= budget:
                raise _Enough
        return sol

    SolverPool.solve = solve
    try:
        world = mjcbf.World(scene)
        u_max = float(world.param_array("u_max").max())
        mjcbf.run(scene, world=world)
    except _Enough:
        pass
    finally:
        SolverPool.solve = orig
    return out, u_max


def objective(args, u):
    """``f(u)`` of the slack-eliminated QP."""
    r, k, Gs, hs, ws, _, _ = args
    return k * float(np.sum((u - r) ** 2)) + float(np.sum(ws * np.maximum(0.0, Gs @ u - hs) ** 2))


def polish(args, x):
    """An independent reference: PIQP's answer ``x`` polished on its active
    sets (hard rows within ``delta`` of binding for several ``delta``; soft rows
    with a positive residual), each an equality-constrained least-squares
    problem solved with numpy; the feasible candidate of lowest ``f``, or None."""
    r, k, Gs, hs, ws, A, b = args
    best, fbest = None, np.inf
    scale = 1.0 + np.abs(b) + np.hypot(A[:, 0], A[:, 1]) * (1.0 + np.abs(x).max())
    for delta in (1e-9, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3):
        H = A @ x - b > -delta * scale
        u = x
        for _ in range(3):
            S = Gs @ u - hs > 0.0
            Q = k * np.eye(2) + (ws[S, None] * Gs[S]).T @ Gs[S]
            q = k * r + (ws[S] * hs[S]) @ Gs[S]
            AH = A[H]
            K = np.block([[Q, AH.T], [AH, np.zeros((len(AH), len(AH)))]])
            sol = np.linalg.lstsq(K, np.concatenate([q, b[H]]), rcond=None)[0]
            u = sol[:2]
        if (A @ u - b <= 1e-12 * scale).all():
            fu = objective(args, u)
            if fu < fbest:
                best, fbest = u, fu
    return best


def check(recs, u_max, rows, odd=None):
    """Solve each recorded QP exactly; append one result tuple per QP (and the
    QPs where the answers differ to ``odd``, if given)."""
    for (args, ok, x, t_piqp) in recs:
        t0 = time.perf_counter()
        st, u, lam, kkt = exact.solve_exact(*args)
        t_ex = time.perf_counter() - t0
        both = st == 0 and ok
        du = float(np.abs(u - x).max()) / u_max if both else np.nan
        # PIQP's answer judged by the same certificate, and which objective is lower.
        kp = exact.certificate(x, *args)[0] if ok else np.nan
        # Exact at least as good: lower objective, or PIQP's answer violates a hard row.
        better = both and (objective(args, u) <= objective(args, x)
                           or bool((args[5] @ x - args[6] > 0.0).any()))
        up = polish(args, x) if both else None
        dp = float(np.abs(u - up).max()) / u_max if up is not None else np.nan
        # A feasible reference point (no tolerance) with a lower objective would refute u.
        fu = objective(args, u) if st == 0 else np.nan
        lower = (up is not None and bool((args[5] @ up - args[6] <= 0.0).all())
                 and objective(args, up) < fu - 1e-12 * (1.0 + abs(fu)))
        rows.append((st, ok, du, kkt if st == 0 else np.nan, t_ex, t_piqp,
                     len(args[3]), len(args[6]), kp, better, dp, lower))
        if odd is not None and (st == 2 or (both and du > 1e-6 and not better)
                                or (st == 0) != ok or dp > 1e-9 or lower):
            odd.append((args, ok, x, st, u, u_max))
    # The same problems in one compiled call (no per-call Python overhead).
    return batch_seconds(recs) if recs else 0.0


def batch_seconds(recs):
    """Wall time of :func:`exact.solve_batch` over ``recs`` (one call)."""
    k = len(recs)
    blocks = []
    for sel in ((2, 3, 4), (5, 6)):
        parts = [tuple(r[0][i] for i in sel) for r in recs]
        G = np.ascontiguousarray(np.concatenate([p[0] for p in parts]).reshape(-1, 2))
        h = np.concatenate([p[1] for p in parts])
        w = np.concatenate([p[2] for p in parts]) if len(sel) == 3 else None
        off = np.cumsum([0] + [len(p[1]) for p in parts]).astype(np.int64)
        blocks.append((G, h, w, off))
    (Gs, hs, ws, so), (A, b, _, ao) = blocks
    U_ref = np.array([r[0][0] for r in recs])
    k_u = np.array([r[0][1] for r in recs])
    todo = np.ones(k, dtype=np.bool_)
    t0 = time.perf_counter()
    exact.solve_batch(U_ref, k_u, (Gs,), (hs,), (ws,), (so,), (A,), (b,), (ao,), todo)
    return time.perf_counter() - t0


def jobs(random_agents):
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        ov = [f"duration={TRUNCATE[path.stem]}"] if path.stem in TRUNCATE else []
        yield path.stem, lambda p=path, o=ov: mjcbf.load_scene(p, overrides=o)
    seed = 0
    while True:
        n = random_agents + seed % 9
        doc = random_scene_document(seed, n, passive=seed % 3, obstacles=seed % 5,
                                    duration=40.0)
        yield f"random{seed}(n={n})", lambda d=doc: mjcbf.load_scene(d)
        seed += 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-qps", type=int, default=100000)
    ap.add_argument("--random-agents", type=int, default=12)
    ap.add_argument("--dump", help="pickle the QPs where the two solvers differ to this file")
    args = ap.parse_args(argv)
    exact.warm_up()
    SolverPool().solve(mjcbf.qp.build(np.zeros(2), 1.0, [], [(np.ones((1, 2)), np.ones(1))]))
    rows: list[tuple] = []
    batch_t = 0.0
    per_scene = []
    odd: list[tuple] = []
    t_start = time.perf_counter()
    for name, make in jobs(args.random_agents):
        left = args.max_qps - len(rows)
        if left <= 0:
            break
        recs, u_max = record(make(), left)
        n0 = len(rows)
        batch_t += check(recs, u_max, rows, odd)
        per_scene.append((name, len(rows) - n0))
        print(f"{name}: {len(rows) - n0} QPs, total {len(rows)} "
              f"({time.perf_counter() - t_start:.0f} s)", file=sys.stderr, flush=True)
    summary(rows, batch_t, per_scene)
    if args.dump:
        import pickle
        with open(args.dump, "wb") as fh:
            pickle.dump(odd, fh)
    return 0


def summary(rows, batch_t, per_scene):
    if not rows:
        print("no QPs recorded")
        return
    R = np.array(rows, dtype=float)
    st, ok = R[:, 0].astype(int), R[:, 1].astype(bool)
    n = len(R)
    same = ((st == 0) & ok) | ((st == 1) & ~ok)
    print(f"\nQPs checked: {n} (from {len(per_scene)} scenes; soft rows per QP: "
          f"median {np.median(R[:, 6]):.0f}, max {R[:, 6].max():.0f}; hard rows: "
          f"median {np.median(R[:, 7]):.0f}, max {R[:, 7].max():.0f})")
    print(f"{'':34s}{'count':>10s}")
    table = [("exact optimal (status 0)", int((st == 0).sum())),
             ("exact infeasible (status 1)", int((st == 1).sum())),
             ("handed off (status 2)", int((st == 2).sum())),
             ("PIQP solved", int(ok.sum())),
             ("same verdict (0<->solved, 1<->failed)", int(same.sum())),
             ("  exact 0, PIQP failed", int(((st == 0) & ~ok).sum())),
             ("  exact 1, PIQP solved", int(((st == 1) & ok).sum())),
             ("  status 2, PIQP solved", int(((st == 2) & ok).sum()))]
    for label, v in table:
        print(f"{label:40s}{v:>10d}")
    du = R[:, 2][np.isfinite(R[:, 2])]
    kk = R[:, 3][np.isfinite(R[:, 3])]
    print(f"{'max |u - u_piqp| / u_max (both optimal)':40s}{du.max() if du.size else 0:>10.2e}")
    print(f"{'  99.9th percentile':40s}{np.quantile(du, 0.999) if du.size else 0:>10.2e}")
    big = np.isfinite(R[:, 2]) & (R[:, 2] > 1e-6)
    print(f"{'  |du| > 1e-6 u_max':40s}{int(big.sum()):>10d}")
    print(f"{'    of which f(exact)<=f(piqp) or piqp viol.':40s}{int((big & (R[:, 9] > 0)).sum()):>10d}")
    dp = R[:, 10][np.isfinite(R[:, 10])]
    print(f"{'polished PIQP reference found':40s}{dp.size:>10d}")
    print(f"{'max |u - u_polished| / u_max':40s}{dp.max() if dp.size else 0:>10.2e}")
    print(f"{'  |u - u_polished| > 1e-9 u_max':40s}{int((dp > 1e-9).sum()):>10d}")
    print(f"{'  feasible u_polished, f below f(u_exact)':40s}{int(R[:, 11].sum()):>10d}")
    print(f"{'max kkt (status 0)':40s}{kk.max() if kk.size else 0:>10.2e}")
    kp = R[:, 8][np.isfinite(R[:, 8])]
    print(f"{'kkt of PIQP answers: median / max':40s}{np.median(kp) if kp.size else 0:>10.2e}"
          f" / {kp.max() if kp.size else 0:.2e}")
    print(f"{'  PIQP answers with kkt <= 1e-9':40s}{int((kp <= exact.KKT_TOL).sum()):>10d}")
    print(f"{'time per QP, exact (Python call) [us]':40s}"
          f"{1e6 * R[:, 4].mean():>10.2f}  (median {1e6 * np.median(R[:, 4]):.2f})")
    print(f"{'time per QP, exact (solve_batch) [us]':40s}{1e6 * batch_t / n:>10.2f}")
    print(f"{'time per QP, PIQP update+solve [us]':40s}"
          f"{1e6 * R[:, 5].mean():>10.2f}  (median {1e6 * np.median(R[:, 5]):.2f})")


if __name__ == "__main__":
    sys.exit(main())
