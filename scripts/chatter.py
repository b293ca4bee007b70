"""The input chatter of CBF-VO in the code setting, and a setting that removes it.

In the authors' code setting (dt 0.05 s, alpha_vo 100) the VO row's gain
times the step is ``alpha_vo dt = 5``: the row asks ``h_vo`` to recover five
times over within one held step, so the QP's answer switches between the
input polygon's vertices from step to step. ``alpha_vo dt <= 1`` is the
discrete-time condition under which the decay the row asks for is one the
step can deliver. This script runs the 12-agent circle swap (seeds 0-9) in
the code setting with ``alpha_vo`` = 100 (the authors'), 20 (``alpha_vo dt
= 1``) and 10 (the paper's table value), and writes ``results/chatter.md``:
success, MuJoCo contacts, episode time, input jerk (``jerk_ms``; for a
double integrator the input is the trajectory's acceleration, so this is
also the trajectory's jerk), path-length ratio, QP failures and min ``h_c``.

Usage::

    python scripts/chatter.py [--seeds 10] [--workers 2] [--out results/chatter.md]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import ROOT, code_version  # noqa: E402
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

GAINS = (100.0, 20.0, 10.0)


def one(job):
    alpha, seed = job
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    scene = load_scene(ROOT / "scenes" / "circle12.toml", seed=seed,
                       overrides=[f"params.alpha_vo={alpha}"])
    m = run(scene).metrics
    return {"alpha": alpha, "seed": seed, "success": m["success"],
            "episode_time": m["episode_time"],
            "contacts": m["collisions"] + m["obstacle_collisions"], "jerk": m["jerk_ms"],
            "path": m["path_length_ratio"], "qp_failures": m["qp_failures"],
            "min_h_c": m["min_h_c"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per alpha_vo value [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "chatter.md",
                    help="the report to write [results/chatter.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    from mjcbf.experiments import run_tasks

    jobs = [(a, s) for a in GAINS for s in range(args.seeds)]
    t0 = time.perf_counter()
    rows = run_tasks(one, [(j,) for j in jobs], workers=args.workers, progress=True,
                     name="chatter", labels=[f"alpha_vo {a:g} seed {s}" for a, s in jobs])
    wall = time.perf_counter() - t0
    cmd = command_line(__file__, argv)
    lines = ["# CBF-VO input chatter on circle12 (code setting, dt 0.05 s) against alpha_vo",
             "", f"Command: `{cmd.strip()}`", "",
             f"{len(jobs)} runs, {wall:.0f} s wall on a shared 2-core machine; "
             f"{code_version()}. Seeds 0-{args.seeds - 1} per row. Input jerk: mean squared "
             "jerk of the applied acceleration, (m/s^3)^2 (for the double integrator also the "
             "trajectory's). Path ratio: path length over the straight start-goal distance.",
             "", "| alpha_vo | alpha_vo dt | S.R. | contacts (total) | episode time (s) | "
             "input jerk² (m²/s⁶) | path ratio | QP failures (total) | min h_c (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for a in GAINS:
        rs = [r for r in rows if r["alpha"] == a]
        times = [r["episode_time"] for r in rs if r["episode_time"] is not None]
        lines.append(
            f"| {a:g} | {a * 0.05:g} | {np.mean([r['success'] for r in rs]):.1f} | "
            f"{sum(r['contacts'] for r in rs)} | "
            f"{np.mean(times):.2f}±{np.std(times, ddof=1) if len(times) > 1 else 0:.2f} | "
            f"{np.mean([r['jerk'] for r in rs]):.3g} | {np.mean([r['path'] for r in rs]):.3f} | "
            f"{sum(r['qp_failures'] for r in rs)} | "
            f"{min(r['min_h_c'] for r in rs if r['min_h_c'] is not None):.3f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
