"""The quadrotor swaps, 10 seeds: runs scripts/quad_sweep.py and writes results/quad.md.

Rows: quad4, quad8, quad16 with the nominal quadrotor (planner and attitude
controller share a 30 degree tilt limit) and with ``quad_plan30_ctrl10``
(the controller clips the tilt at 10 degrees while CBF-VO still plans with
30: the model mismatch made larger on purpose). Contacts are MuJoCo's between
vehicles; crashes are floor contacts after take-off (the ``quadrotor`` metric).

Usage::

    python scripts/quad_results.py [--seeds 10] [--out results/quad.md]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections import OrderedDict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import ROOT, code_version  # noqa: E402
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

SCENES = "quad4,quad8,quad16"
VARIANTS = "quadrotor,quad_plan30_ctrl10"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "quad.md",
                    help="the report to write [results/quad.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    seeds = ",".join(str(s) for s in range(args.seeds))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "quad_sweep.py"), SCENES,
                          VARIANTS, seeds], capture_output=True, text=True, check=True).stdout
    wall = time.perf_counter() - t0
    rows = [line.split() for line in out.splitlines()
            if line.startswith("quad") and " wall " in line]
    # quad_sweep.py columns: scene dyn seed outcome t_ep coll min_clear qpfail brake crash
    # track_mean track_p95 track_max tilt_max sat
    agg: OrderedDict = OrderedDict()
    for r in rows:
        agg.setdefault((r[0], r[1]), []).append(r)
    cmd = command_line(__file__, argv)
    lines = ["# Quadrotor swaps (CBF-VO plans a 3-D double integrator, an SO(3) controller flies)",
             "", f"Command: `{cmd.strip()}`", "",
             f"{len(rows)} runs, {wall:.0f} s wall on a 2-core machine; {code_version()}. "
             f"Seeds 0-{args.seeds - 1} per row. Tracking error: commanded vs achieved "
             "acceleration in flight; the columns give the largest per-run mean, p95 and max "
             "over the seeds.", "",
             "| scene | vehicle variant | success | vehicle-vehicle contacts | crashes | "
             "episode time (s) | min clearance (m) | QP failures | tracking error mean / p95 / "
             "max (m/s^2), worst seed | max tilt (deg) | saturated rotor steps |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (sc, dyn), rs in agg.items():
        t = [float(r[4]) for r in rs if r[3] == "success"]
        lines.append(
            f"| {sc} | {dyn} | {sum(r[3] == 'success' for r in rs)}/{len(rs)} | "
            f"{sum(int(r[5]) for r in rs)} | {sum(int(r[9]) for r in rs)} | "
            + (f"{sum(t) / len(t):.2f}" if t else "–")
            + f" | {min(float(r[6]) for r in rs):.3f} | {sum(int(r[7]) for r in rs)} | "
            f"{max(float(r[10]) for r in rs):.2f} / {max(float(r[11]) for r in rs):.2f} / "
            f"{max(float(r[12]) for r in rs):.2f} | {max(float(r[13]) for r in rs):.1f} | "
            f"{sum(int(r[14]) for r in rs)} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
