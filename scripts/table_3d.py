"""CBF-VO, its ablations and the sampling baselines on the 3-D sphere swap ->
results/table_3d.md.

``mjcbf run sphere --agents N`` (sphere agents on a sphere of radius 5 m
swapping to the antipodes, 3-D double integrators) for N = 8, 16, 32 and
seeds 0-9, with ``cbfvo``, ``cbf`` (braking rows only, no VO term), ``hvo``
(hard VO rows, no braking row; stops on the first infeasible QP) and the
sampling baselines ``vo``, ``rvo``, ``ovvo`` (:mod:`mjcbf.controllers.sampling`:
250 velocities sampled in the reach ball per agent and step). ORCA is planar
only and refuses 3-D scenes; it is not in this table. Contacts are MuJoCo's
on the true spheres.

Usage::

    python scripts/table_3d.py [--seeds 10] [--workers 2] [--methods cbfvo,vo]
                               [--out results/table_3d.md]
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

METHODS = ("cbfvo", "cbf", "hvo", "vo", "rvo", "ovvo")
SAMPLING = ("vo", "rvo", "ovvo")
"""Methods without a QP: their QP-failure and min h_c cells are empty."""
SIZES = (8, 16, 32)


def one(job):
    method, n, seed = job
    from mjcbf.scenefile import load_scene, scene_source
    from mjcbf.sim import run

    src, overrides = scene_source("sphere", n, [])
    scene = load_scene(src, seed=seed, method=method, overrides=overrides)
    m = run(scene).metrics
    return {"method": method, "n": n, "seed": seed, "success": m["success"],
            "wall": m["wall_time_s"],
            "outcome": m["outcome"], "episode_time": m["episode_time"],
            "sim_time": m["sim_time"], "contacts": m["collisions"] + m["obstacle_collisions"],
            "qp_failures": m["qp_failures"], "min_h_c": m["min_h_c"],
            "min_clearance": m["min_clearance"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--methods", default=",".join(METHODS),
                    help=f"comma-separated subset of {','.join(METHODS)}")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "table_3d.md",
                    help="the report to write [results/table_3d.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    methods = tuple(m for m in args.methods.split(",") if m)
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        ap.error(f"--methods: unknown {', '.join(unknown)} (valid: {', '.join(METHODS)})")
    from mjcbf.experiments import run_tasks

    jobs = [(m, n, s) for n in SIZES for m in methods for s in range(args.seeds)]
    t0 = time.perf_counter()
    rows = run_tasks(one, [(j,) for j in jobs], workers=args.workers, progress=True,
                     name="table_3d", labels=[f"{m} sphere{n} seed {s}" for m, n, s in jobs])
    wall = time.perf_counter() - t0
    cmd = command_line(__file__, argv)
    cpu = {m: sum(r["wall"] for r in rows if r["method"] == m) for m in methods}
    lines = ["# The 3-D sphere swap: CBF-VO, its ablations and the sampling baselines", "",
             f"Command: `{cmd.strip()}`", "",
             (f"{len(jobs)} runs, {wall:.0f} s wall on a shared 2-core machine; "
              f"{code_version()}. Seeds 0-{args.seeds - 1} per row. VO, RVO and OVVO sample "
              "250 velocities per agent and step in the reach ball |v' - v| <= u_max dt within "
              "the speed ball (the planar count; the planar density would need 2974, 12 times "
              "the cost, see `mjcbf/controllers/sampling_draw.py`); they solve no QP, so their "
              "QP-failure and min h_c cells are empty. ORCA is planar only and is not in this "
              "table. Contacts are MuJoCo's on the true spheres (agent-agent contact events)."),
             "",
             ("Run time per method, summed over its runs (one core each): "
              + ", ".join(f"{m} {cpu[m]:.0f} s" for m in methods) + "."), "",
             ("| N | method | S.R. | outcomes | contacts (total) | episode time (s) "
              "| sim time (s) | QP failures (total) | min h_c (m) | min clearance (m) |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    for n in SIZES:
        for method in methods:
            rs = [r for r in rows if r["method"] == method and r["n"] == n]
            times = [r["episode_time"] for r in rs if r["episode_time"] is not None]
            outcomes: dict[str, int] = {}
            for r in rs:
                outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
            hc = [r["min_h_c"] for r in rs if r["min_h_c"] is not None]
            mc = [r["min_clearance"] for r in rs if r["min_clearance"] is not None]
            qp = "–" if method in SAMPLING else str(sum(r["qp_failures"] for r in rs))
            lines.append(
                f"| {n} | {method} | {np.mean([r['success'] for r in rs]):.1f} | "
                f"{', '.join(f'{k} {v}' for k, v in sorted(outcomes.items()))} | "
                f"{sum(r['contacts'] for r in rs)} | "
                + (f"{np.mean(times):.2f}" if times else "–")
                + f" | {np.mean([r['sim_time'] for r in rs]):.2f} | {qp} | "
                + (f"{min(hc):.4f}" if hc else "–") + " | "
                + (f"{min(mc):.3f}" if mc else "–") + " |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
