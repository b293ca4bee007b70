"""Check the exact QP solvers (:mod:`mjcbf.qp.exact` in 2-D, :mod:`mjcbf.qp.exact3`
in 3-D) on real controller QPs.

``--dim 2`` (default) runs the shipped planar scenes (the large ones
truncated), then random soak-like scenes; ``--dim 3`` runs sphere swaps
(``mjcbf run sphere --agents N``, N = 8, 16, 32, seeds 0 and 1), the shipped
3-D scenes (quadrotors, the sphere gate), then random 3-D scenes (agents
of mixed radii in a box, some moving at the start, passive crossers, static
spheres). It records every QP the controller hands to PIQP (its exact QPs and
the relaxed fallback QPs, ``nu = dim`` only) with PIQP's answer, and solves
each again with the exact solver in the same process. Prints the verdict
agreement, the distribution of ``|u - u_piqp| / u_max`` (and, where it is
large, which answer has the lower objective and which violates a hard row),
the distance to an independent reference (PIQP's answer polished on its
active set with numpy), the largest KKT measure, the hand-offs (status 2) and
the time per QP of both solvers.

Usage::

    python scripts/verify_exact.py [--dim 2] [--max-qps 100000] [--random-agents 12]
        [--dump odd.pkl] [--out report.md]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import mjcbf
from mjcbf.formations.random import random_scene_document
from mjcbf.qp import exact, exact3
from mjcbf.qp.problem import problem_of
from mjcbf.qp.solver import SolverPool
from mjcbf.scenefile import scene_source
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
TRUNCATE = {"circle100": 30.0, "crossing1000": 8.0, "sphere_gate": 60.0}
"""Scenes simulated only for this long, in [s]."""
SOLVE = {2: exact.solve_exact, 3: exact3.solve_exact3}
CERTIFICATE = {2: exact.certificate, 3: exact3.certificate3}
BATCH = {2: exact.solve_batch, 3: exact3.solve_batch3}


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


def record(scene, budget, dim=2):
    """Run ``scene`` and return ``[(arrays, piqp_ok, piqp_u, piqp_seconds)]``
    of its QPs with ``nu = dim`` (at most ``budget``) and the scene's largest
    ``u_max``."""
    out = []
    seen = [0]
    # (every PIQP solve of the controller and its fallbacks goes through solve_arrays)
    orig = SolverPool.solve_arrays

    def solve(self, *arrays):
        x, ok, status, seconds = orig(self, *arrays)
        seen[0] += 1
        prob = problem_of(*arrays)
        if prob.nu == dim:
            out.append((arrays_of(prob), ok, x[:dim].copy(), seconds))
            if len(out) >= budget:
                raise _Enough
        return x, ok, status, seconds

    SolverPool.solve_arrays = solve
    try:
        world = mjcbf.World(scene)
        u_max = float(world.param_array("u_max").max())
        solves = mjcbf.run(scene, world=world).metrics.get("qp_solves", 0)
        # A solve path that bypassed solve_arrays would leave its QPs unchecked.
        if seen[0] < solves:
            raise SystemExit(f"verify_exact: {scene.name}: recorded {seen[0]} PIQP solves of "
                             f"the controller's {solves}; a solve bypassed SolverPool.solve_arrays")
    except _Enough:
        pass
    finally:
        SolverPool.solve_arrays = orig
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
    nu = len(r)
    best, fbest = None, np.inf
    scale = 1.0 + np.abs(b) + np.linalg.norm(A, axis=1) * (1.0 + np.abs(x).max())
    for delta in (1e-9, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3):
        H = A @ x - b > -delta * scale
        u = x
        for _ in range(3):
            S = Gs @ u - hs > 0.0
            Q = k * np.eye(nu) + (ws[S, None] * Gs[S]).T @ Gs[S]
            q = k * r + (ws[S] * hs[S]) @ Gs[S]
            AH = A[H]
            K = np.block([[Q, AH.T], [AH, np.zeros((len(AH), len(AH)))]])
            sol = np.linalg.lstsq(K, np.concatenate([q, b[H]]), rcond=None)[0]
            u = sol[:nu]
        if (A @ u - b <= 1e-12 * scale).all():
            fu = objective(args, u)
            if fu < fbest:
                best, fbest = u, fu
    return best


def check(recs, u_max, rows, odd=None):
    """Solve each recorded QP exactly; append one result tuple per QP (and the
    QPs where the answers differ to ``odd``, if given)."""
    for (args, ok, x, t_piqp) in recs:
        nu = len(args[0])
        t0 = time.perf_counter()
        st, u, lam, kkt = SOLVE[nu](*args)
        t_ex = time.perf_counter() - t0
        both = st == 0 and ok
        du = float(np.abs(u - x).max()) / u_max if both else np.nan
        # PIQP's answer judged by the same certificate, and which objective is lower.
        kp = CERTIFICATE[nu](x, *args)[0] if ok else np.nan
        # Exact at least as good: lower objective, or PIQP's answer violates a hard row.
        lower_f = both and objective(args, u) <= objective(args, x)
        A, b = args[5], args[6]
        vscale = np.linalg.norm(A, axis=1) * (1.0 + np.abs(x).max()) + np.abs(b)
        piqp_viol = float(np.max((A @ x - b) / vscale, initial=0.0)) if ok else np.nan
        exact_viol = float(np.max((A @ u - b) / vscale, initial=0.0)) if st == 0 else np.nan
        better = both and (lower_f or piqp_viol > 0.0)
        up = polish(args, x) if both else None
        dp = float(np.abs(u - up).max()) / u_max if up is not None else np.nan
        # A feasible reference point (no tolerance) with a lower objective would refute u.
        fu = objective(args, u) if st == 0 else np.nan
        lower = (up is not None and bool((args[5] @ up - args[6] <= 0.0).all())
                 and objective(args, up) < fu - 1e-12 * (1.0 + abs(fu)))
        rows.append((st, ok, du, kkt if st == 0 else np.nan, t_ex, t_piqp,
                     len(args[3]), len(args[6]), kp, better, dp, lower, lower_f, piqp_viol,
                     exact_viol))
        if odd is not None and (st == 2 or (both and du > 1e-6 and not better)
                                or (st == 0) != ok or dp > 1e-9 or lower):
            odd.append((args, ok, x, st, u, u_max))
    # The same problems in one compiled call (no per-call Python overhead).
    return batch_seconds(recs) if recs else 0.0


def batch_seconds(recs):
    """Wall time of the batch solver (:func:`exact.solve_batch`,
    :func:`exact3.solve_batch3`) over ``recs`` (one call, after a first
    call that compiles or loads it)."""
    k = len(recs)
    nu = len(recs[0][0][0])
    blocks = []
    for sel in ((2, 3, 4), (5, 6)):
        parts = [tuple(r[0][i] for i in sel) for r in recs]
        G = np.ascontiguousarray(np.concatenate([p[0] for p in parts]).reshape(-1, nu))
        h = np.concatenate([p[1] for p in parts])
        w = np.concatenate([p[2] for p in parts]) if len(sel) == 3 else None
        off = np.cumsum([0] + [len(p[1]) for p in parts]).astype(np.int64)
        blocks.append((G, h, w, off))
    (Gs, hs, ws, so), (A, b, _, ao) = blocks
    U_ref = np.array([r[0][0] for r in recs])
    k_u = np.array([r[0][1] for r in recs])
    todo = np.ones(k, dtype=np.bool_)
    args = (U_ref, k_u, (Gs,), (hs,), (ws,), (so,), (A,), (b,), (ao,), todo)
    BATCH[nu](*args)   # (compile, or load from numba's cache, outside the timing)
    t0 = time.perf_counter()
    BATCH[nu](*args)
    return time.perf_counter() - t0


def jobs(random_agents, dim=2):
    if dim == 3:
        yield from jobs_3d(random_agents)
        return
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


def jobs_3d(random_agents):
    """Sphere swaps, the shipped 3-D scenes, then random 3-D scenes."""
    for n in (8, 16, 32):
        for seed in (0, 1):
            src, ov = scene_source("sphere", n, [])
            yield f"sphere{n} seed {seed}", lambda s=src, o=ov, e=seed: mjcbf.load_scene(
                s, overrides=o, seed=e)
    for stem in ("quad4", "quad8", "quad16", "sphere_gate"):
        ov = [f"duration={TRUNCATE[stem]}"] if stem in TRUNCATE else []
        yield stem, lambda p=ROOT / "scenes" / f"{stem}.toml", o=ov: mjcbf.load_scene(p, overrides=o)
    seed = 0
    while True:
        n = random_agents + seed % 9
        doc = random_3d_document(seed, n, passive=seed % 3, obstacles=seed % 4)
        yield f"random3d{seed}(n={n})", lambda d=doc: mjcbf.load_scene(d)
        seed += 1


def random_3d_document(seed, n, *, passive=0, obstacles=0, duration=30.0):
    """A random scene in space: ``n`` sphere agents (radii 0.3 .. 0.7 m) with
    starts and goals (at least 2 m apart) in a box of about 30 m^3 per object
    above the floor, half of them moving at the start (up to 1 m/s, so some
    QPs are infeasible), ``passive`` crossers at 0.3 .. 0.8 m/s and
    ``obstacles`` static spheres (0.3 .. 1 m); starts, goals and spheres at
    least 0.5 m apart (surface to surface)."""
    rng = np.random.default_rng(1000 + seed)
    side = max(8.0, (30.0 * (n + passive + obstacles)) ** (1.0 / 3.0))
    lo, hi = np.array([-side / 2, -side / 2, 1.0]), np.array([side / 2, side / 2, 1.0 + side])
    placed = []                            # (centre, radius) of starts and spheres

    def free(p, r, others):
        return all(np.linalg.norm(p - q) >= r + rq + 0.5 for q, rq in others)

    def draw(r, others):
        for _ in range(10000):
            p = rng.uniform(lo + r, hi - r)
            if free(p, r, others):
                return p
        raise RuntimeError("random_3d_document: no room")

    spheres = []
    for _ in range(obstacles):
        r = float(rng.uniform(0.3, 1.0))
        spheres.append((draw(r, spheres), r))
    agents, goals = [], []
    for i in range(n + passive):
        r = float(rng.uniform(0.3, 0.7))
        p = draw(r, placed + spheres)
        placed.append((p, r))
        if i < n:
            for _ in range(10000):
                g = draw(r, goals + spheres)
                if np.linalg.norm(g - p) >= 2.0:
                    break
            goals.append((g, r))
            d = rng.normal(size=3)
            v = d / np.linalg.norm(d) * rng.uniform(0.0, 1.0) if rng.random() < 0.5 else 0 * d
            agents.append({"position": p.tolist(), "goal": g.tolist(), "radius": r,
                           "velocity": v.tolist()})
        else:
            d = rng.uniform(lo, hi) - p
            v = d / np.linalg.norm(d) * rng.uniform(0.3, 0.8)
            agents.append({"position": p.tolist(), "goal": p.tolist(), "radius": r,
                           "velocity": v.tolist(), "passive": True})
    return {"name": f"random3d{n}p{passive}o{obstacles}-s{seed}",
            "description": f"random 3-D scene: {n} agents, {passive} passive, {obstacles} spheres",
            "dynamics": "double_integrator_3d", "method": "cbfvo", "timestep": 0.05,
            "duration": duration, "seed": seed, "agents": agents,
            "obstacles": [{"position": p.tolist(), "radius": r} for p, r in spheres],
            "params": {"alpha_vo": 100.0} if seed % 2 else {}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2,
                    help="QPs of planar (2) or 3-D (3) scenes")
    ap.add_argument("--max-qps", type=positive_int, default=100000,
                    help="stop after this many recorded QPs (the scenes run in turn) [%(default)s]")
    ap.add_argument("--random-agents", type=positive_int, default=12,
                    help="controlled agents of random scene k: N + k mod 9 [%(default)s]")
    ap.add_argument("--dump", help="pickle the QPs where the two solvers differ to this file")
    ap.add_argument("--out", type=Path, help="also write the report (markdown) to this file")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out, "--dump": None if args.dump is None else Path(args.dump)},
                  overwrite=args.overwrite)
    dim = args.dim
    exact.warm_up()
    exact3.warm_up()
    SolverPool().solve(mjcbf.qp.build(np.zeros(dim), 1.0, [],
                                      [(np.ones((1, dim)), np.ones(1))]))
    rows: list[tuple] = []
    batch_t = 0.0
    per_scene = []
    odd: list[tuple] = []
    log: list[str] = []
    t_start = time.perf_counter()
    for name, make in jobs(args.random_agents, dim):
        left = args.max_qps - len(rows)
        if left <= 0:
            break
        recs, u_max = record(make(), left, dim)
        n0 = len(rows)
        batch_t += check(recs, u_max, rows, odd)
        per_scene.append((name, len(rows) - n0))
        log.append(f"{name}: {len(rows) - n0} QPs, total {len(rows)} "
                   f"({time.perf_counter() - t_start:.0f} s)")
        print(log[-1], file=sys.stderr, flush=True)
    lines = summary(rows, batch_t, per_scene)
    print("\n".join(lines))
    if args.out:
        cmd = command_line(__file__, argv)
        write_atomic(args.out,
            f"# The exact {dim}-D QP solver against PIQP on {len(rows)} recorded controller QPs"
            f"\n\nCommand: `{cmd}`\n\n```\n" + "\n".join(log + lines) + "\n```\n")
    if args.dump:
        import pickle
        write_atomic(Path(args.dump), pickle.dumps(odd))
    return 0


def summary(rows, batch_t, per_scene):
    """The report's lines."""
    out: list[str] = []

    def print(line):                     # noqa: A001 - collects the report
        out.append(line)

    if not rows:
        return ["no QPs recorded"]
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
    if du.size:
        q = np.quantile(du, [0.5, 0.9, 0.99])
        print(f"{'  median / 90th / 99th percentile':40s}{q[0]:>10.2e} / {q[1]:.2e} / {q[2]:.2e}")
        edges = [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2, np.inf]
        hist = np.histogram(du, bins=edges)[0]
        print("  |du| / u_max in [0,1e-12) [1e-12,1e-9) [1e-9,1e-6) [1e-6,1e-4) [1e-4,1e-2) "
              ">=1e-2: " + " ".join(str(int(c)) for c in hist))
    lf, pv, ev = R[:, 12] > 0, R[:, 13], R[:, 14]
    print(f"{'    of which f(exact) <= f(piqp)':40s}{int((big & lf).sum()):>10d}")
    # Violations relative to |a| (1 + |u|) + |b|; up to 1e-12 is round-off.
    print(f"{'    of which PIQP violates a row > 1e-12':40s}{int((big & (pv > 1e-12)).sum()):>10d}")
    print(f"{'    of which exact violates a row > 1e-12':40s}{int((big & (ev > 1e-12)).sum()):>10d}")
    print(f"{'    of which f(piqp) < f(exact), PIQP feasible':40s}"
          f"{int((big & ~lf & ~(pv > 0)).sum()):>10d}")
    pvf, evf = pv[np.isfinite(pv)], ev[np.isfinite(ev)]
    print(f"{'max hard-row violation, relative: PIQP':40s}{pvf.max() if pvf.size else 0:>10.2e}"
          f"  (answers violating a row by > 0: {int((pvf > 0).sum())}, "
          f"> 1e-12: {int((pvf > 1e-12).sum())})")
    print(f"{'  exact (status 0)':40s}{evf.max() if evf.size else 0:>10.2e}"
          f"  (answers violating a row by > 0: {int((evf > 0).sum())}, "
          f"> 1e-12: {int((evf > 1e-12).sum())})")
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
    return out


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
