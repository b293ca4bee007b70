"""Speed and scale benchmark of CBF-VO against ORCA (RVO2 via pyrvo).

For each N: the scene (``circle12`` for N = 12, else the ``crossing``
formation with N agents and the scale defaults of ``scenes/crossing1000.toml``)
runs for ``--steps`` control steps (or to the goal). Reported per N:

* CBF-VO controller time per agent-step (mean, p95), in [us], as in
  ``metrics.json`` (:meth:`ControllerStats.per_agent_step_us`);
* PIQP time per solve (mean), in [us], and the share of QPs answered in closed
  form (``u = u_ref``);
* ``mj_step`` time per step, in [ms];
* the process's peak resident memory after this N (``ru_maxrss``, monotone);
* MuJoCo contact onsets, and whether every agent reached its goal;
* the same with the compiled exact solver (``params.qp_solver = "exact"``),
  interleaved, and its ratios to PIQP and to ORCA;
* ORCA (``pyrvo.RVOSimulator``) on the same starts and goals, same time step,
  radius and speed limit: ``do_step`` time per agent-step, collisions (true
  radii, centre distance) and agents not at their goal in the same window.

Obstacle scenes (``--obstacles``, default doorway, corridor, pillars: boxes
and capsules) run beside circle12 in the same process, each scene and solver
``--repeats`` times interleaved; the median controller time per agent-step
and its ratio to circle12's with the same solver are printed and written in
their own section; so do 3-D scenes (``--three-d``, default sphere16 and quad16) and car
scenes (``--cars``, default cars8 and ackermann8), each in a section of its own.

Also: one block-diagonal sparse PIQP problem per step versus the per-agent
dense solves, on the QPs of a few captured steps (``--block-steps``).

``--against REV`` runs only a comparison with another git revision instead
(nothing is written): circle12 (full episode) and crossing1000 (``--against-steps``
steps), or the scenes ``--against-scenes`` names, in subprocesses importing this tree or a temporary worktree of REV,
alternating, and the ratio of the median controller times
(``scripts/compare_revisions.py``).

Usage::

    python scripts/bench.py [--sizes 12 50 100 500 1000] [--steps 600] [--repeats 5]
                            [--obstacles doorway corridor pillars] [--three-d sphere16 quad16]
                            [--cars cars8 ackermann8] [--out results/bench.md]
    python scripts/bench.py --against REV [--current REV] [--against-repeats 5]
                            [--against-steps 200] [--against-set KEY=VALUE] [--max-ratio 1.05]
                            [--against-scenes circle12 crossing1000]

Timings depend on the machine and its load; the file records the CPU model.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

# mjcbf and mujoco are imported where used: --help and --against (which runs
# each tree in its own subprocess) do not import this tree's package.
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _args import (command_line, nonnegative_int, positive_int,  # noqa: E402
                   scene_stem)  # (scripts/_args.py)
from _provenance import cpu_model  # noqa: E402  (scripts/_provenance.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)


def scene_for(n: int, steps: int, solver: str = "piqp"):
    from mjcbf.scenefile import load_scene, read_document

    overrides = [f'params.qp_solver="{solver}"']
    if n == 12:
        return load_scene(ROOT / "scenes" / "circle12.toml", overrides=overrides)
    doc = read_document(ROOT / "scenes" / "crossing1000.toml")
    doc["name"] = f"crossing{n}"
    doc["formation"]["agents"] = n
    return load_scene(doc, overrides=overrides)


def named_scene(name: str, solver: str):
    from mjcbf.scenefile import load_scene

    return load_scene(ROOT / "scenes" / f"{name}.toml", overrides=[f'params.qp_solver="{solver}"'])


def obstacle_runs(names: list[str], steps: int, repeats: int) -> list[dict]:
    """circle12 and each scene of ``names`` with both solvers, ``repeats``
    times interleaved; one row per (scene, solver) with the median run's
    figures and its ratio to circle12's median with the same solver."""
    scenes = ["circle12"] + [n for n in names if n != "circle12"]
    runs: dict[tuple[str, str], list[dict]] = {}
    for _ in range(repeats):
        for name in scenes:
            for solver in ("piqp", "exact", "stretch"):
                scene = named_scene(name, "exact" if solver == "stretch" else solver)
                runs.setdefault((name, solver), []).append(
                    run_stretched(scene, steps) if solver == "stretch" else run_cbfvo(scene, steps))
    out = []
    for (name, solver), rs in runs.items():
        med = sorted(rs, key=lambda x: x["ctrl_mean"])[len(rs) // 2]
        out.append({"scene": name, "solver": solver, "runs": [x["ctrl_mean"] for x in rs],
                    **{k: v for k, v in med.items() if k != "captured"}})
    base = {r["solver"]: r for r in out if r["scene"] == "circle12"}
    for r in out:
        b = base[r["solver"]]
        r["ratio"] = r["ctrl_mean"] / b["ctrl_mean"]
        r["ratio_cpu"] = r["ctrl_cpu"] / b["ctrl_cpu"]
        print(f"{r['scene']} [{solver_label(r['solver'])}]: ctrl {r['ctrl_mean']:.1f} "
              f"us/agent-step (CPU {_f(r['ctrl_cpu'], '.1f')}), {r['ratio']:.2f}x circle12 "
              f"(CPU {_f(r['ratio_cpu'], '.2f')}x)", file=sys.stderr, flush=True)
    return out


def median_run(runs: list[dict]) -> dict:
    """The median of ``runs`` by mean controller time, with every run's mean
    as its ``ctrl_runs``."""
    med = sorted(runs, key=lambda x: x["ctrl_mean"])[len(runs) // 2]
    med["ctrl_runs"] = [x["ctrl_mean"] for x in runs]
    return med


def solver_label(solver: str) -> str:
    return {"piqp": "PIQP", "exact": "exact", "stretch": "exact, stretches"}[solver]


def _f(x: float, fmt: str) -> str:
    """``x`` formatted, or "-" where not measured (NaN)."""
    return "-" if x != x else format(x, fmt)


def run_cbfvo(scene, steps: int, capture: set[int] | None = None):
    import mujoco

    from mjcbf.controllers import make_controller
    from mjcbf.qp.problem import problem_of
    from mjcbf.sim.contacts import ContactMonitor
    from mjcbf.world import World

    gc.collect()   # (the previous run's worlds are cyclic garbage: start from a collected heap)
    t_build = time.perf_counter()
    world = World(scene)
    t_build = time.perf_counter() - t_build
    model, data = world.model, world.data
    ctrl = make_controller(scene.method, world)
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    captured: dict[int, list] = {}
    if capture:
        # (every PIQP solve of the controller goes through solve_arrays)
        original = ctrl.pool.solve_arrays

        def solve(*arrays):
            if ctrl.stats.steps in capture:
                captured.setdefault(ctrl.stats.steps, []).append(problem_of(*arrays))
            return original(*arrays)

        ctrl.pool.solve_arrays = solve
    mj, mon, cpu = [], [], []
    done = False
    failed = []   # (per step: an agent's exact QP failed, the fallback ran in Python)
    solves_at_capture = 0   # (the controller's own count, to check the capture against)
    kernel_s = [0.0]   # (the compiled step's calls, summed [s])
    for _ in range(min(steps, scene.steps)):
        f0, s0, step = ctrl.stats.qp_failures, ctrl.stats.qp_solves, ctrl.stats.steps
        c0 = time.process_time()
        with _timed_kernel(kernel_s):
            ctrl(model, data)
        cpu.append(time.process_time() - c0)
        failed.append(ctrl.stats.qp_failures > f0)
        if capture and step in capture:
            solves_at_capture += ctrl.stats.qp_solves - s0
        t0 = time.perf_counter()
        mujoco.mj_step(model, data)
        t1 = time.perf_counter()
        monitor.update(data)
        mj.append(t1 - t0)
        mon.append(time.perf_counter() - t1)
        P = world.read(data)[1]
        if np.all(world.at_goal(P)[world.controlled]):
            done = True
            break
    st = ctrl.stats
    per = st.per_agent_step_us()
    secs = np.asarray(st.step_seconds)
    flags = np.asarray(failed[:len(secs)], dtype=bool)
    return {
        "ctrl_mean": float(per.mean()), "ctrl_p95": float(np.percentile(per, 95)),
        "ctrl_cpu": float(np.mean(cpu) * 1e6 / max(ctrl.n_controlled, 1)),
        "qp_mean": float(np.mean(st.solve_seconds) * 1e6) if st.solve_seconds else 0.0,
        # (the time inside PIQP's own update/solve calls: what no Python work can remove)
        "piqp_calls": ctrl.pool.piqp_seconds * 1e6 / max(st.agent_steps, 1),
        "kernel_calls": kernel_s[0] * 1e6 / max(st.agent_steps, 1),
        "closed_form": getattr(ctrl, "closed_form_solves", 0) / max(st.agent_steps, 1),
        "piqp_share": st.qp_solves / max(st.agent_steps, 1),
        "pairs": getattr(ctrl, "pairs_considered", 0) / max(st.agent_steps, 1),
        "mj_ms": float(np.mean(mj) * 1e3), "monitor_ms": float(np.mean(mon) * 1e3),
        "steps": st.steps, "done": done,
        "collisions": monitor.report.collisions, "qp_failures": st.qp_failures,
        "sim_time": float(data.time), "captured": captured, "build_s": t_build,
        "solves_at_capture": solves_at_capture,
        "fail_steps": int(flags.sum()),
        "fail_share": float(secs[flags].sum() / secs.sum()) if secs.sum() > 0 else 0.0,
    }


@contextlib.contextmanager
def _timed_kernel(acc: list[float]):
    """Within the block, every call of the controller's compiled step
    (``mjcbf.controllers.cbfvo.kernel.step``, whole or fused mode) adds its
    wall time [s] to ``acc[0]`` (a Python wrapper: well under a microsecond a
    call)."""
    from mjcbf.controllers.cbfvo import kernel

    real = kernel.step

    def timed(*args):
        t0 = time.perf_counter()
        try:
            return real(*args)
        finally:
            acc[0] += time.perf_counter() - t0

    kernel.step = timed
    try:
        yield
    finally:
        kernel.step = real


def run_stretched(scene, steps: int) -> dict:
    """The scene through ``mjcbf.run`` (at most ``steps`` steps), whose loop
    runs compiled stretches of steps where the run allows them
    (``mjcbf/sim/stretch.py``: the exact solver and the whole step). Its
    controller times are the controller's own; the CPU time and the split
    of ``mj_step`` and the contact monitor are not measured per step there
    (NaN)."""
    import dataclasses

    from mjcbf.sim.loop import run

    gc.collect()
    capped = dataclasses.replace(scene, duration=min(steps, scene.steps) * scene.timestep)
    r = run(capped)
    st = r.controller.stats
    per = st.per_agent_step_us()
    nan = float("nan")
    return {"ctrl_mean": float(per.mean()), "ctrl_p95": float(np.percentile(per, 95)),
            "ctrl_cpu": nan, "qp_mean": float(np.mean(st.solve_seconds) * 1e6)
            if st.solve_seconds else 0.0,
            "closed_form": r.metrics["closed_form_solves"] / max(st.agent_steps, 1),
            "piqp_share": st.qp_solves / max(st.agent_steps, 1),
            "steps": st.steps, "done": bool(r.metrics["success"]),
            "collisions": r.metrics["collisions"], "qp_failures": st.qp_failures,
            "stretch_steps": st.stretch_steps, "fail_steps": nan, "fail_share": nan}


def run_orca(scene, steps: int):
    from mjcbf.controllers.orca import import_pyrvo

    pyrvo = import_pyrvo()   # (OpenMP's waiting threads made passive: see its docstring)

    p = scene.params
    dt = scene.timestep
    n = scene.n_agents
    r = np.array([a.radius for a in scene.agents])
    goal = np.array([a.goal for a in scene.agents])
    gc.collect()
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(dt)
    # neighbor_dist, max_neighbors, time_horizon, time_horizon_obst, radius, max_speed
    neigh = p.sensing_radius if np.isfinite(p.sensing_radius) else 15.0
    sim.set_agent_defaults(neigh, 20, 3.0, 3.0, float(r.max() * (1 + p.inflation)), p.v_max)
    for a in scene.agents:
        sim.add_agent(tuple(a.position))
    from scipy.spatial import cKDTree

    active: set[tuple[int, int]] = set()
    collisions = 0
    t_step, c_step = [], []
    P = np.array([a.position for a in scene.agents])
    for _ in range(min(steps, scene.steps)):
        err = goal - P
        dist = np.linalg.norm(err, axis=1, keepdims=True)
        pref = err / np.maximum(dist, 1e-9) * np.minimum(p.v_pref, dist / dt)
        for i in range(n):
            sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))
        t0, c0 = time.perf_counter(), time.process_time()
        sim.do_step()
        t_step.append(time.perf_counter() - t0)
        c_step.append(time.process_time() - c0)
        P = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)])
        pairs = cKDTree(P).query_pairs(2.0 * float(r.max()), output_type="ndarray")
        now = {(int(a), int(b)) for a, b in pairs
               if np.linalg.norm(P[a] - P[b]) < r[a] + r[b]}
        collisions += len(now - active)
        active = now
        if np.all(np.linalg.norm(goal - P, axis=1) <= p.goal_tolerance):
            break
    at_goal = np.linalg.norm(goal - P, axis=1) <= p.goal_tolerance
    return {"step_us": float(np.mean(t_step) * 1e6 / n),
            "cpu_us": float(np.mean(c_step) * 1e6 / n), "collisions": collisions,
            "not_at_goal": int(np.sum(~at_goal)), "steps": len(t_step)}


def block_sparse_vs_dense(problems_by_step: dict[int, list]) -> dict:
    """Time the captured per-agent QPs: dense PIQP each vs one sparse block-diagonal."""
    import piqp
    import scipy.sparse as sp

    from mjcbf.qp import SolverPool

    dense_t, sparse_t, diff = [], [], []
    pool = SolverPool()
    for probs in problems_by_step.values():
        if not probs:
            continue
        t0 = time.perf_counter()
        xs = [pool.solve(pr).x for pr in probs]
        dense_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        P = sp.block_diag([pr.P for pr in probs], format="csc")
        G = sp.block_diag([pr.G for pr in probs], format="csc")
        c = np.concatenate([pr.c for pr in probs])
        h = np.concatenate([pr.h for pr in probs])
        lb = np.concatenate([pr.lb for pr in probs])
        ub = np.concatenate([pr.ub for pr in probs])
        s = piqp.SparseSolver()
        s.settings.verbose = False
        s.settings.eps_abs, s.settings.eps_rel = pool.eps_abs, pool.eps_rel
        s.setup(P, c, None, None, G, None, h, lb, ub)
        s.solve()
        x = np.array(s.result.x)
        sparse_t.append(time.perf_counter() - t0)
        diff.append(float(np.max(np.abs(x - np.concatenate(xs)))))
    return {"steps": len(dense_t), "qps": sum(len(v) for v in problems_by_step.values()),
            "dense_ms": float(np.mean(dense_t) * 1e3) if dense_t else 0.0,
            "sparse_ms": float(np.mean(sparse_t) * 1e3) if sparse_t else 0.0,
            "max_dx": max(diff, default=0.0)}


def block_missing(block_steps: list[int], ran: int, n: int) -> str:
    """Why no QP was captured at ``block_steps`` in a run of ``ran`` steps of N = ``n``."""
    if ran <= min(block_steps):
        return (f"the N = {n} run stopped after {ran} steps, before the captured steps "
                f"{block_steps} (--steps, or every agent arrived; see --block-steps)")
    return (f"no agent of the N = {n} run needed PIQP at steps {block_steps} (every QP had a "
            f"closed-form answer)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=positive_int, nargs="+", default=[12, 50, 100, 500, 1000],
                    help="agent counts N (12: circle12; others: the crossing formation) "
                         "[12 50 100 500 1000]")
    ap.add_argument("--steps", type=positive_int, default=600,
                    help="control steps per N (fewer if all agents arrive first)")
    ap.add_argument("--block-steps", type=nonnegative_int, nargs="+", default=[300, 301, 302],
                    help="steps whose QPs are captured for the sparse block-diagonal test")
    ap.add_argument("--repeats", type=positive_int, default=5,
                    help="runs per N (CBF-VO and ORCA) and per side-by-side scene, in rounds; "
                         "the median run is reported [5]")
    ap.add_argument("--obstacles", nargs="*", type=scene_stem, default=["doorway", "corridor", "pillars"],
                    help="scenes timed beside circle12 (both solvers); none to skip")
    ap.add_argument("--three-d", nargs="*", type=scene_stem, default=["sphere16", "quad16"],
                    help="3-D scenes timed beside circle12 (both solvers; ORCA is planar "
                         "only); none to skip")
    ap.add_argument("--cars", nargs="*", type=scene_stem, default=["cars8", "ackermann8"],
                    help="car scenes timed beside circle12 (both solvers; no compiled "
                         "stretches: those are the double integrator's)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench.md",
                    help="the report to write [results/bench.md]")
    add_overwrite(ap)
    cmp = ap.add_argument_group("comparison with another revision (replaces the benchmark)")
    cmp.add_argument("--against", metavar="REV",
                     help="time this tree's controller against git revision REV on circle12 "
                          "and crossing1000, alternating subprocesses; print the ratios and "
                          "write nothing")
    cmp.add_argument("--current", metavar="REV",
                     help="compare revision REV instead of the working tree")
    cmp.add_argument("--against-repeats", type=int, default=5,
                     help="timed runs per scene and tree (at least 3)")
    cmp.add_argument("--against-steps", type=positive_int, default=200,
                     help="control steps of the crossing1000 runs")
    cmp.add_argument("--against-set", action="append", default=[], metavar="KEY=VALUE",
                     help="scene override of both timed scenes in both trees (repeatable), "
                          "e.g. params.qp_solver=\"exact\"")
    cmp.add_argument("--against-scenes", nargs="+", metavar="SCENE", type=scene_stem,
                     default=["circle12", "crossing1000"],
                     help="the timed scenes (stems under scenes/; crossing1000 runs "
                          "--against-steps steps, the others whole)")
    cmp.add_argument("--max-ratio", type=float, default=1.05,
                     help="exit status 1 if a ratio (current / REV) is above this")
    args = ap.parse_args()
    if args.against:
        sys.path.insert(0, str(ROOT / "scripts"))
        from compare_revisions import compare

        try:
            ok = compare(args.against, args.current, args.against_repeats, args.against_steps,
                         args.max_ratio, overrides=tuple(args.against_set),
                         scenes=tuple(args.against_scenes))
        except KeyboardInterrupt:
            sys.exit("bench.py: interrupted (temporary worktrees removed)")
        except RuntimeError as exc:
            sys.exit(f"bench.py: --against {args.against}: {exc}")
        sys.exit(0 if ok else 1)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    rows, block, stretched = [], {}, {}
    scenes = {n: (scene_for(n, args.steps), scene_for(n, args.steps, "exact"))
              for n in args.sizes}
    runs = {n: [] for n in args.sizes}
    exact_runs = {n: [] for n in args.sizes}
    stretch_runs = {n: [] for n in args.sizes}
    rss_mb = {}
    # Rounds of every N, CBF-VO interleaved with ORCA within each: one N's
    # repeats lie a round apart (half a minute and more), so one slow spell
    # of a shared VM does not reach all of them; the median run is reported.
    for r in range(args.repeats):
        for n in args.sizes:
            scene, exact_scene = scenes[n]
            cap = set(args.block_steps) if n == max(args.sizes) and r == 0 else None
            runs[n].append((run_cbfvo(scene, args.steps, cap), run_orca(scene, args.steps)))
            exact_runs[n].append(run_cbfvo(exact_scene, args.steps))
            if n == 12:   # (circle12: the whole step, so compiled stretches in mjcbf.run)
                stretch_runs[n].append(run_stretched(exact_scene, args.steps))
            if r == 0:   # (peak RSS after the first run of each N: monotone in N)
                rss_mb[n] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
            print(f"round {r + 1} of {args.repeats}, N={n}: ctrl "
                  f"{runs[n][-1][0]['ctrl_mean']:.1f} us, exact solver "
                  f"{exact_runs[n][-1]['ctrl_mean']:.1f} us", file=sys.stderr, flush=True)
    for n in args.sizes:
        scene = scenes[n][0]
        cap = set(args.block_steps) if n == max(args.sizes) else None
        if stretch_runs[n]:
            stretched[n] = median_run(stretch_runs[n])
        ce = median_run(exact_runs[n])
        means = [c["ctrl_mean"] for c, _ in runs[n]]
        c = sorted(runs[n], key=lambda co: co[0]["ctrl_mean"])[len(runs[n]) // 2][0]
        c["captured"] = runs[n][0][0]["captured"]
        c["ctrl_runs"] = means
        o = sorted((o for _, o in runs[n]), key=lambda o: o["step_us"])[len(runs[n]) // 2]
        if cap:
            first = runs[n][0][0]
            n_captured = sum(len(v) for v in first["captured"].values())
            if n_captured < first["solves_at_capture"]:
                raise SystemExit(f"bench.py: the N = {n} run made {first['solves_at_capture']} "
                                 f"PIQP solves at steps {args.block_steps} and {n_captured} were "
                                 "captured: a solve bypassed SolverPool.solve_arrays")
            block = block_sparse_vs_dense(first["captured"])
            block["why"] = block_missing(args.block_steps, first["steps"], n)
        rows.append((n, scene.name, c, o, rss_mb[n], ce))
        print(f"N={n}: ctrl {c['ctrl_mean']:.1f} us (p95 {c['ctrl_p95']:.1f}), exact solver "
              f"{ce['ctrl_mean']:.1f} us, qp {c['qp_mean']:.1f} us, orca {o['step_us']:.2f} us, "
              f"mj_step {c['mj_ms']:.2f} ms, rss {rss_mb[n]:.0f} MB", file=sys.stderr, flush=True)
        if cap and not block["steps"]:
            print(f"block-QP comparison skipped: {block['why']}", file=sys.stderr)
    # (One interleaved series for every section, so circle12's runs are shared.)
    names = {key: [n for n in (getattr(args, key) or []) if n != "circle12"]
             for key, _, _ in SECTIONS}
    extra = [n for key in names for n in names[key]]
    timed = obstacle_runs(extra, args.steps, args.repeats) if extra else []
    sections = [(title, what, [r for r in timed if r["scene"] in names[key] + ["circle12"]])
                for key, title, what in SECTIONS]
    write_md(args, rows, block, sections, stretched)


SECTIONS = (
    ("obstacles", "Obstacle scenes beside circle12", "scenes with boxes and capsules"),
    ("three_d", "3-D scenes beside circle12",
     "3-D scenes (double integrators in space, and quadrotors, whose attitude controller "
     "runs after CBF-VO in `write_ctrl`, within the controller time; ORCA, which RVO2 "
     "implements in the plane, has no 3-D run here)"),
    ("cars", "Car scenes beside circle12",
     "car scenes (the kinematic bicycle and the wheeled car, whose vehicle laws run as "
     "compiled kernels called from Python, `mjcbf/vehicles/car_laws.py`; no compiled "
     "stretches, which are the double integrator's: that row is `mjcbf.run`'s loop)"))
"""The sections of scenes timed beside circle12: ``(args attribute, title,
what the scenes are)``."""


def obstacle_md(args, obstacles: list[dict], title: str, what: str) -> list[str]:
    lines = ["", f"## {title}", "",
             (f"Controller time per agent-step of {what} and of "
              f"circle12, each with both solvers, run {args.repeats} times interleaved in this "
              f"process (at most {args.steps} steps; the median run by mean controller time); "
              "the ratio is to circle12 with the same solver. *exact* runs this script's loop, "
              "a step at a time in Python; *exact, stretches* runs `mjcbf.run`, whose loop runs "
              "compiled stretches of steps where the run allows them (the whole step, "
              "`mjcbf/sim/stretch.py`: the same runs to the bit; its steps in stretches are "
              "in the last column; CPU time and failed-QP steps not measured there)."), "",
             ("| scene | solver | steps | ctrl mean [us/agent-step] | ctrl CPU | / circle12 | "
              "/ circle12 (CPU) | agent-steps solved by PIQP | contacts | QP fail | "
              "steps with a failed QP (their share of the controller time) | "
              "all at goal | ctrl mean, each run | steps in stretches |"), "|" + "---|" * 14]
    for r in obstacles:
        failed = "-" if r["fail_steps"] != r["fail_steps"] else \
            f"{r['fail_steps']} ({100 * r['fail_share']:.0f} %)"
        lines.append(
            f"| {r['scene']} | {solver_label(r['solver'])} | {r['steps']} | "
            f"{r['ctrl_mean']:.1f} | {_f(r['ctrl_cpu'], '.1f')} | {r['ratio']:.2f} | "
            f"{_f(r['ratio_cpu'], '.2f')} | {100 * r['piqp_share']:.0f} % | {r['collisions']} | "
            f"{r['qp_failures']} | {failed} | "
            f"{r['done']} | " + " / ".join(f"{x:.1f}" for x in r["runs"])
            + f" | {r.get('stretch_steps', 0)} |")
    return lines


def write_md(args, rows, block, sections=(), stretched=None) -> None:
    import mujoco

    cmd = command_line(__file__)
    lines = [
        "# CBF-VO speed and scale benchmark", "",
        f"Command: `{cmd.strip()}`  ",
        f"CPU: {cpu_model()} ({__import__('os').cpu_count()} logical cores); Python "
        f"{platform.python_version()}, MuJoCo {mujoco.__version__}.  ",
        "Timings are wall-clock (`perf_counter`, as in `metrics.json`) on this machine as it "
        "was loaded during the run; the CPU columns (`process_time`: the CPU time this process "
        "spent) are less sensitive to other processes on a shared machine.", "",
        "N = 12 is `scenes/circle12.toml`; the others are the `crossing` formation with the "
        "settings of `scenes/crossing1000.toml` (sensing radius 10.1 m) and N agents, run for "
        f"at most {args.steps} steps ({args.steps * 0.05:.0f} s). ORCA runs on the same "
        "starts and goals (radius inflated by 10 %, v_max, neighbour distance = sensing "
        "radius, 20 neighbours, time horizon 3 s). Memory is the process's peak RSS after "
        "that N's first run (monotone over the table). World build: composing and compiling the "
        "scene's model (`World(scene)`, the median run's). Each N ran "
        f"{args.repeats} times, in rounds of every N (so one N's runs are a round apart), "
        "CBF-VO and ORCA interleaved; the table shows the median run "
        "by mean controller time (ORCA: by doStep time), the last column every run's "
        "mean.", "",
        "| N | scene | steps | ctrl mean [us/agent-step] | ctrl p95 | ctrl CPU mean | "
        "PIQP [us/solve] | PIQP's calls [us/agent-step] | compiled step's calls | "
        "closed form | pairs/agent | mj_step [ms/step] | ContactMonitor [ms/step] | "
        "peak RSS [MB] | contacts | QP fail "
        "| ORCA doStep [us/agent-step] | CBF-VO / ORCA | ORCA collisions | ORCA not at goal "
        "| ORCA doStep CPU | CBF-VO / ORCA (CPU) | CBF-VO all at goal | ctrl mean, each run "
        "| World build [s] |",
        "|" + "---|" * 25,
    ]
    for n, name, c, o, rss, _ in rows:
        ratio = c["ctrl_mean"] / o["step_us"] if o["step_us"] > 0 else float("nan")
        lines.append(
            f"| {n} | {name} | {c['steps']} | {c['ctrl_mean']:.1f} | {c['ctrl_p95']:.1f} | "
            f"{c['ctrl_cpu']:.1f} | "
            f"{c['qp_mean']:.1f} | {c['piqp_calls']:.1f} | {c['kernel_calls']:.1f} | "
            f"{100 * c['closed_form']:.0f} % | "
            f"{c['pairs']:.1f} | "
            f"{c['mj_ms']:.3f} | {c['monitor_ms']:.3f} | {rss:.0f} | {c['collisions']} | "
            f"{c['qp_failures']} | "
            f"{o['step_us']:.2f} | {ratio:.0f}x | {o['collisions']} | {o['not_at_goal']} | "
            f"{o['cpu_us']:.2f} | {c['ctrl_cpu'] / max(o['cpu_us'], 1e-9):.0f}x | {c['done']} | "
            + " / ".join(f"{x:.1f}" for x in c.get("ctrl_runs", [c["ctrl_mean"]]))
            + f" | {c['build_s']:.1f} |")
    small = [(n, c) for n, _, c, _, _, _ in rows if n == min(r[0] for r in rows)]
    for n, c in small:
        both = c["piqp_calls"] + c["kernel_calls"]
        lines += ["", f"*PIQP's calls*: the time inside PIQP's own `update` and `solve` "
                      f"(`SolverPool.piqp_seconds`) per agent-step, of every agent-step, "
                      f"solved by PIQP or not; *compiled step's calls*: the time of the calls "
                      f"into the controller's compiled step (`kernel.step`, its dispatch "
                      f"included). At N = {n} PIQP's calls took {c['piqp_calls']:.1f} of the "
                      f"controller's {c['ctrl_mean']:.1f} us per agent-step and the compiled "
                      f"step's {c['kernel_calls']:.1f}: together {both:.1f} us "
                      f"({100 * both / c['ctrl_mean']:.0f} %), the rest, "
                      f"{c['ctrl_mean'] - both:.1f} us, the Python around them. While it calls PIQP "
                      f"as often and runs this compiled step, the controller cannot be faster "
                      f"than their sum on this machine."]
    lines += ["", "## The exact solver (`params.qp_solver = \"exact\"`) beside PIQP", "",
              "The same scenes with the compiled exact solver, run in the same process, "
              "interleaved with the PIQP and ORCA runs (median of the repeats by mean "
              "controller time).", "",
              "| N | scene | ctrl mean, PIQP [us/agent-step] | ctrl mean, exact | exact / PIQP "
              "| ORCA doStep | exact / ORCA | exact CPU / ORCA CPU | QP fail, exact | "
              "all at goal, exact | ctrl mean exact, each run |",
              "|" + "---|" * 11]
    for n, name, c, o, rss, ce in rows:
        lines.append(
            f"| {n} | {name} | {c['ctrl_mean']:.1f} | {ce['ctrl_mean']:.1f} | "
            f"{ce['ctrl_mean'] / c['ctrl_mean']:.2f} | {o['step_us']:.2f} | "
            f"{ce['ctrl_mean'] / max(o['step_us'], 1e-9):.1f}x | "
            f"{ce['ctrl_cpu'] / max(o['cpu_us'], 1e-9):.1f}x | {ce['qp_failures']} | "
            f"{ce['done']} | " + " / ".join(f"{x:.1f}" for x in ce["ctrl_runs"]) + " |")
    orca_by_n = {n: o for n, _, _, o, _, _ in rows}
    for n, cs in sorted((stretched or {}).items()):
        o = orca_by_n[n]
        lines += ["", f"With compiled stretches of steps (`mjcbf.run`, the exact solver: "
                      f"`mjcbf/sim/stretch.py`; {cs['stretch_steps']} of its {cs['steps']} "
                      f"steps in stretches, the same run to the bit), N = {n}: "
                      f"{cs['ctrl_mean']:.2f} us/agent-step, {cs['ctrl_mean'] / o['step_us']:.2f}x "
                      f"ORCA's doStep (each run: "
                      + " / ".join(f"{x:.2f}" for x in cs["ctrl_runs"]) + ")."]
    by_n = {n: c for n, _, c, _, _, _ in rows}
    if 100 in by_n and 1000 in by_n:
        g = by_n[1000]["ctrl_mean"] / by_n[100]["ctrl_mean"]
        gc = by_n[1000]["ctrl_cpu"] / by_n[100]["ctrl_cpu"]
        lines += ["", f"Growth of the controller time per agent-step from N = 100 to "
                      f"N = 1000: {g:.2f}x wall, {gc:.2f}x CPU."]
    if block and not block["steps"]:
        lines += ["", f"One block-diagonal sparse QP per step vs per-agent dense QPs: not "
                      f"measured, {block['why']}."]
    elif block:
        lines += ["", "## One block-diagonal sparse QP per step vs per-agent dense QPs", "",
                  f"The {block['qps']} QPs PIQP solved at steps {args.block_steps} of the "
                  f"N = {max(args.sizes)} run, solved again per agent (`SolverPool`, dense, "
                  f"solvers reused) and as one `piqp.SparseSolver` problem per step (scipy "
                  f"csc block-diagonal; set up every step because the row pattern changes).",
                  "", "| per step | dense, per agent [ms] | sparse block [ms] | max |dx| |",
                  "|---|---|---|---|",
                  f"| mean over {block['steps']} steps | {block['dense_ms']:.2f} | "
                  f"{block['sparse_ms']:.2f} | {block['max_dx']:.1e} |", "",
                  "The controller keeps the faster of the two (see docs/scale.md)."]
    for title, what, timed in sections:
        if any(r["scene"] != "circle12" for r in timed):
            lines += obstacle_md(args, timed, title, what)
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
