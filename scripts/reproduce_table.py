#!/usr/bin/env python
"""Reproduce the paper's Table II (circle swap, double integrator), extended.

    python scripts/reproduce_table.py [--methods cbfvo,vo,rvo,hvo,ovvo,cbf,orca]
        [--seeds 10] [--agents 2 4 8 12] [--workers 2] [--executor local|dask://HOST:PORT]
        [--runs runs/sweep] [--results results] [--force]

Built on :mod:`mjcbf.experiments` (one process per run, per-run cache in ``--runs``:
rerunning only simulates what is missing). Two parameter settings, because the
authors' code and the paper's table disagree (reference notes, section 2):

* ``code``:  timestep 0.05 s, alpha_vo = 100 (the authors' MATLAB configuration)
  — every method of ``--methods``;
* ``paper``: timestep 0.01 s, alpha_vo = 10 (the paper's Table I) — CBF-VO,
  hVO, VO and RVO (``--paper-methods``): hVO's feasibility and the sampling
  methods' jerk depend on dt and alpha_vo; OVVO, the ablation and ORCA are
  left out there to keep the whole table under 45 minutes on 2 cores.

Writes

* ``results/table.md`` and ``results/table.csv``: every method and setting,
  with the paper's numbers beside its methods' rows;
* ``results/table_ours.md``: the CBF-VO rows of both settings against the
  paper's "Ours" rows (the core issue's table).

Collisions are MuJoCo contact onsets on the true radii (agent-agent plus
agent-obstacle).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from mjcbf.experiments import paper_overrides, paper_table2
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = {"code": ("timestep=0.05", "params.alpha_vo=100"), "paper": paper_overrides()}
"""Scene overrides per setting: the authors' code, and the paper's Table I
(from mjcbf/experiments/paper_table2.json)."""


def circle_sizes() -> list[int]:
    """The N with a shipped ``scenes/circle{N}.toml``, ascending."""
    stems = (p.stem[len("circle"):] for p in (ROOT / "scenes").glob("circle*.toml"))
    return sorted(int(x) for x in stems if x.isdigit())


def fmt(values) -> str:
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.2f}±{a.std(ddof=1) if a.size > 1 else 0.0:.2f}"


def ours_table(records, settings, agents, command: str, wall: float) -> str:
    """The CBF-VO rows of every setting against the paper's 'Ours' rows."""
    paper = paper_table2()
    lines = [
        "# CBF-VO on the circle swap (paper Table II, 'Ours' rows)", "",
        f"Command: `{command}` (wall time of that call {wall:.0f} s, cached runs are not "
        f"re-simulated; the CBF-VO runs' own wall times sum to "
        f"{sum(m['wall_time_s'] for s, m in records if s.method == 'cbfvo'):.0f} s; machine "
        "shared with other jobs).", "",
        "Collisions are MuJoCo contact onsets between true (not inflated) agent geoms. "
        "Episode time: first instant all agents are inside their 0.5 m goal tolerance "
        "(successful runs). Controller time: wall time of the whole controller step per "
        "agent (row assembly + PIQP solve + fallback), mean over steps and seeds; the "
        "paper's column is MATLAB's per-iteration time.", "",
        "| setting | N | S.R. | paper S.R. | collisions | paper coll. | episode time (s) | "
        "paper time (s) | Δ time | controller µs/agent-step (mean / p95) | paper ms/iter | "
        "QP failures (total) | hard-row violations | min clearance (m) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in settings:
        for n in agents:
            rows = [m for spec, m in records
                    if spec.tag == s and spec.agents == n and spec.method == "cbfvo"]
            if not rows:
                continue
            sr = np.mean([m["success"] for m in rows])
            coll = [m["collisions"] + m["obstacle_collisions"] for m in rows]
            times = [m["episode_time"] for m in rows if m["episode_time"] is not None]
            ct = np.mean([m["controller_time_us"]["mean"] for m in rows])
            cp = np.mean([m["controller_time_us"]["p95"] for m in rows])
            qf = sum(m["qp_failures"] for m in rows)
            hv = sum(m["hard_row_violations"] for m in rows)
            mc = min(m["min_clearance"] for m in rows)
            if (n, "cbfvo") in paper:
                p_sr, p_coll, p_time, p_ms = paper[(n, "cbfvo")]
                paper_mean = float(p_time.split("±")[0])
                delta = (np.mean(times) / paper_mean - 1) * 100 if times else float("nan")
                p_sr, d_time = f"{p_sr:.0f}", f"{delta:+.1f} %"
            else:  # an N the paper's Table II does not have
                p_sr = p_coll = p_time = p_ms = d_time = "–"
            dt, alpha = (x.split("=")[1] for x in SETTINGS[s])
            lines.append(
                f"| {s} (dt {dt} s, α_vo {alpha}) | {n} | {sr:.1f} | {p_sr} | "
                f"{fmt(coll)} | {p_coll} | {fmt(times) if times else 'n/a'} | {p_time} | "
                f"{d_time} | {ct:.1f} / {cp:.1f} | {p_ms} | {qf} | {hv} | {mc:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--methods", default="cbfvo,vo,rvo,hvo,ovvo,cbf,orca",
                    help="methods of the 'code' setting (comma-separated)")
    ap.add_argument("--paper-methods", default="cbfvo,hvo,vo,rvo",
                    help="methods of the 'paper' setting (comma-separated)")
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS),
                    help="code (dt 0.05 s, alpha_vo 100), paper (Table I) [code paper]")
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per cell [%(default)s]")
    ap.add_argument("--agents", type=positive_int, nargs="+", default=[2, 4, 8, 12],
                    help="circle sizes N, scenes/circle{N}.toml (the paper's columns are "
                         "empty for an N its Table II does not have) [2 4 8 12]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes of the local executor [%(default)s]")
    ap.add_argument("--executor", default="local", help="'local' or dask://HOST:PORT")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "sweep",
                    help="per-run cache directory")
    ap.add_argument("--results", type=Path, default=ROOT / "results",
                    help="where table.md, table.csv and table_ours.md go")
    ap.add_argument("--force", action="store_true", help="rerun cached runs")
    ap.add_argument("--quiet", action="store_true",
                    help="no progress report on stderr, and no table printed at the end")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    have = circle_sizes()
    bad = [n for n in args.agents if n not in have]
    if bad:
        ap.error(f"argument --agents: no scenes/circle{bad[0]}.toml "
                 f"(N can be {', '.join(map(str, have))})")
    args.agents = list(dict.fromkeys(args.agents))
    check_outputs({f"--results ({name})": args.results / name
                   for name in ("table.md", "table.csv", "table_ours.md")},
                  overwrite=args.overwrite)

    from mjcbf import experiments as sweep

    scene = str(ROOT / "scenes" / "circle{n}.toml")
    specs = []
    for s in args.settings:
        methods = args.methods if s == "code" else args.paper_methods
        specs += sweep.grid([m for m in methods.split(",") if m], args.agents,
                            range(args.seeds), scene=scene, overrides=SETTINGS[s], tag=s)
    command = command_line(__file__, argv)
    t0 = time.time()
    with sweep.open_executor(args.executor, args.workers) as ex:
        res = sweep.run_sweep(specs, args.runs, executor=ex, force=args.force,
                              progress=not args.quiet)
    wall = time.time() - t0
    rows = sweep.aggregate(res.records)
    run_cpu = sum(m["wall_time_s"] for _, m in res.records)
    notes = (f"{len(specs)} runs ({res.simulated} simulated now, {res.reused} from the cache "
             f"in `{args.runs.name}/`), wall time of this call {wall:.0f} s; the runs' own "
             f"wall times sum to {run_cpu:.0f} s (about {run_cpu / args.workers:.0f} s from "
             f"scratch on {args.workers} workers), measured on 2 cores shared with other "
             "jobs. Columns: S.R. = fraction of runs where every agent reached its goal "
             "tolerance (hVO runs that stop on an infeasible QP count as failures); "
             "collisions = MuJoCo contact onsets per run (true radii), mean±std (ddof 1); "
             "sim time = simulated time when the run ended (all at goal, infeasibility stop, "
             "or 60 s); compute = controller wall time per agent-step (Python, this machine; "
             "the paper's column is MATLAB ms per iteration); jerk² = mean squared jerk of "
             "the applied acceleration; path ratio = path length / start-goal distance "
             "(runs stop 0.5 m before the goal, so ~0.95 is straight); min clearance = "
             "smallest true surface gap over the runs (negative = overlap); deadlocks = runs "
             "where an agent stayed below 0.05 m/s for 5 s outside its goal. See "
             "docs/baselines.md for every method's definition and choice.")
    args.results.mkdir(parents=True, exist_ok=True)
    write_atomic(args.results / "table.md", sweep.format_markdown(
        rows, title="Circle swap: CBF-VO, the paper's baselines and ORCA (Table II, extended)",
        command=command, notes=notes))
    from mjcbf.rundir import write_file

    write_file(args.results / "table.csv", lambda tmp: sweep.write_csv(rows, tmp))
    write_atomic(args.results / "table_ours.md",
        ours_table(res.records, args.settings, args.agents, command, wall))
    if not args.quiet:
        print((args.results / "table.md").read_text())
        print(f"{res.simulated} simulated, {res.reused} reused, {wall:.0f} s")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("reproduce_table.py: interrupted (finished runs are cached; rerun to resume)")
