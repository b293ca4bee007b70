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
* ORCA (``pyrvo.RVOSimulator``) on the same starts and goals, same time step,
  radius and speed limit: ``do_step`` time per agent-step, collisions (true
  radii, centre distance) and agents not at their goal in the same window.

Also: one block-diagonal sparse PIQP problem per step versus the per-agent
dense solves, on the QPs of a few captured steps (``--block-steps``).

Usage::

    python scripts/bench.py [--sizes 12 50 100 500 1000] [--steps 600] [--repeats 3]
                            [--out results/bench.md]
                            [--reference FILE_OR_GIT_REV ...]

Timings depend on the machine and its load; the file records the CPU model.
"""

from __future__ import annotations

import argparse
import platform
import resource
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from mjcbf.contacts import ContactMonitor
from mjcbf.controllers import make_controller
from mjcbf.scenefile import load_scene, read_document
from mjcbf.world import World

ROOT = Path(__file__).resolve().parents[1]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def reference_file(spec: str) -> str:
    """``spec`` if it is a file, else ``git show spec:mjcbf/controllers/cbfvo.py``
    written to a temporary file."""
    import subprocess
    import tempfile

    if Path(spec).is_file():
        return spec
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{spec}:mjcbf/controllers/cbfvo.py"],
                         capture_output=True, text=True)
    if src.returncode != 0:
        sys.exit(f"bench.py: --reference {spec}: neither a file nor a git revision "
                 f"({src.stderr.strip()})")
    tmp = tempfile.NamedTemporaryFile("w", suffix="_cbfvo.py", delete=False)
    tmp.write(src.stdout)
    tmp.close()
    return tmp.name


def scene_for(n: int, steps: int):
    if n == 12:
        return load_scene(ROOT / "scenes" / "circle12.toml")
    doc = read_document(ROOT / "scenes" / "crossing1000.toml")
    doc["name"] = f"crossing{n}"
    doc["formation"]["agents"] = n
    return load_scene(doc)


def run_cbfvo(scene, steps: int, capture: set[int] | None = None, factory=None):
    world = World(scene)
    model, data = world.model, world.data
    ctrl = factory(world) if factory is not None else make_controller(scene.method, world)
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    captured: dict[int, list] = {}
    if capture:
        original = ctrl.pool.solve

        def solve(prob):
            if ctrl.stats.steps in capture:
                captured.setdefault(ctrl.stats.steps, []).append(prob)
            return original(prob)

        ctrl.pool.solve = solve
    mj, mon, cpu = [], [], []
    done = False
    for _ in range(min(steps, scene.steps)):
        c0 = time.process_time()
        ctrl(model, data)
        cpu.append(time.process_time() - c0)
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
    return {
        "ctrl_mean": float(per.mean()), "ctrl_p95": float(np.percentile(per, 95)),
        "ctrl_cpu": float(np.mean(cpu) * 1e6 / max(ctrl.n_controlled, 1)),
        "qp_mean": float(np.mean(st.solve_seconds) * 1e6) if st.solve_seconds else 0.0,
        "closed_form": getattr(ctrl, "closed_form_solves", 0) / max(st.agent_steps, 1),
        "pairs": getattr(ctrl, "pairs_considered", 0) / max(st.agent_steps, 1),
        "mj_ms": float(np.mean(mj) * 1e3), "monitor_ms": float(np.mean(mon) * 1e3),
        "steps": st.steps, "done": done,
        "collisions": monitor.report.collisions, "qp_failures": st.qp_failures,
        "sim_time": float(data.time), "captured": captured,
    }


def run_orca(scene, steps: int):
    import pyrvo

    p = scene.params
    dt = scene.timestep
    n = scene.n_agents
    r = np.array([a.radius for a in scene.agents])
    goal = np.array([a.goal for a in scene.agents])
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[12, 50, 100, 500, 1000])
    ap.add_argument("--steps", type=int, default=600,
                    help="control steps per N (fewer if all agents arrive first)")
    ap.add_argument("--block-steps", type=int, nargs="+", default=[300, 301, 302],
                    help="steps whose QPs are captured for the sparse block-diagonal test")
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs per N (CBF-VO and ORCA); the median run is reported")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench.md")
    ap.add_argument("--reference", action="append", default=[], metavar="FILE|REV",
                    help="a reference cbfvo.py, or a git revision whose "
                         "mjcbf/controllers/cbfvo.py is used, timed on circle12 in the same "
                         "process for a load-independent speed-up ratio (repeatable)")
    args = ap.parse_args()
    rows, block, refs = [], {}, []
    for spec in args.reference:
        sys.path.insert(0, str(ROOT / "scripts"))
        from replay_check import load_reference

        Reference = load_reference(reference_file(spec))
        circle = scene_for(12, args.steps)
        ref = []
        for _ in range(3):  # interleaved, median: the machine's load drifts
            old = run_cbfvo(circle, args.steps, factory=Reference)
            new = run_cbfvo(circle, args.steps)
            ref.append((old["ctrl_mean"], new["ctrl_mean"], old["ctrl_cpu"], new["ctrl_cpu"]))
        refs.append((spec, ref))
        print(f"reference {spec}: {ref}", file=sys.stderr, flush=True)
    for n in args.sizes:
        scene = scene_for(n, args.steps)
        cap = set(args.block_steps) if n == max(args.sizes) else None
        # Repeats, interleaved with ORCA; the median run (by mean controller
        # time) is reported: one run can land in a slow spell of a shared VM.
        runs = []
        for r in range(args.repeats):
            runs.append((run_cbfvo(scene, args.steps, cap if r == 0 else None),
                         run_orca(scene, args.steps)))
        rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        means = [c["ctrl_mean"] for c, _ in runs]
        c = sorted(runs, key=lambda co: co[0]["ctrl_mean"])[len(runs) // 2][0]
        c["captured"] = runs[0][0]["captured"]
        c["ctrl_runs"] = means
        o = sorted((o for _, o in runs), key=lambda o: o["step_us"])[len(runs) // 2]
        if cap:
            block = block_sparse_vs_dense(c["captured"])
        rows.append((n, scene.name, c, o, rss_mb))
        print(f"N={n}: ctrl {c['ctrl_mean']:.1f} us (p95 {c['ctrl_p95']:.1f}), qp "
              f"{c['qp_mean']:.1f} us, orca {o['step_us']:.2f} us, mj_step {c['mj_ms']:.2f} ms,"
              f" rss {rss_mb:.0f} MB", file=sys.stderr, flush=True)
    write_md(args, rows, block, refs)


def write_md(args, rows, block, refs=()) -> None:
    cmd = "python scripts/bench.py " + " ".join(sys.argv[1:])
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
        "that N (monotone over the table). Each N ran "
        f"{args.repeats} times (CBF-VO and ORCA interleaved); the table shows the median run "
        "by mean controller time (ORCA: by doStep time), the last column every run's "
        "mean.", "",
        "| N | scene | steps | ctrl mean [us/agent-step] | ctrl p95 | ctrl CPU mean | "
        "PIQP [us/solve] | "
        "closed form | pairs/agent | mj_step [ms/step] | ContactMonitor [ms/step] | "
        "peak RSS [MB] | contacts | QP fail "
        "| ORCA doStep [us/agent-step] | CBF-VO / ORCA | ORCA collisions | ORCA not at goal "
        "| ORCA doStep CPU | CBF-VO / ORCA (CPU) | CBF-VO all at goal | ctrl mean, each run |",
        "|" + "---|" * 22,
    ]
    for n, name, c, o, rss in rows:
        ratio = c["ctrl_mean"] / o["step_us"] if o["step_us"] > 0 else float("nan")
        lines.append(
            f"| {n} | {name} | {c['steps']} | {c['ctrl_mean']:.1f} | {c['ctrl_p95']:.1f} | "
            f"{c['ctrl_cpu']:.1f} | "
            f"{c['qp_mean']:.1f} | {100 * c['closed_form']:.0f} % | {c['pairs']:.1f} | "
            f"{c['mj_ms']:.3f} | {c['monitor_ms']:.3f} | {rss:.0f} | {c['collisions']} | "
            f"{c['qp_failures']} | "
            f"{o['step_us']:.2f} | {ratio:.0f}x | {o['collisions']} | {o['not_at_goal']} | "
            f"{o['cpu_us']:.2f} | {c['ctrl_cpu'] / max(o['cpu_us'], 1e-9):.0f}x | {c['done']} | "
            + " / ".join(f"{x:.1f}" for x in c.get("ctrl_runs", [c["ctrl_mean"]])) + " |")
    by_n = {n: c for n, _, c, _, _ in rows}
    if 100 in by_n and 1000 in by_n:
        g = by_n[1000]["ctrl_mean"] / by_n[100]["ctrl_mean"]
        gc = by_n[1000]["ctrl_cpu"] / by_n[100]["ctrl_cpu"]
        lines += ["", f"Growth of the controller time per agent-step from N = 100 to "
                      f"N = 1000: {g:.2f}x wall, {gc:.2f}x CPU."]
    for spec, ref in refs:
        old = float(np.median([r[0] for r in ref]))
        new = float(np.median([r[1] for r in ref]))
        old_c = float(np.median([r[2] for r in ref]))
        new_c = float(np.median([r[3] for r in ref]))
        lines += ["", f"## Same-process comparison with `{spec}` on circle12", "",
                  f"The controller module `mjcbf/controllers/cbfvo.py` of `{spec}` (run on "
                  "this version's vehicles, QP builder and solver pool) against this version. "
                  "Three interleaved runs each (controller time per agent-step, us, wall / "
                  "CPU): reference "
                  + ", ".join(f"{r[0]:.1f} / {r[2]:.1f}" for r in ref) + "; this version "
                  + ", ".join(f"{r[1]:.1f} / {r[3]:.1f}" for r in ref)
                  + f". Median speed-up: {old / new:.2f}x wall, {old_c / new_c:.2f}x CPU."]
    if block:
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
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
