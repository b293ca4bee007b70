"""Arrivals over time of a run: how many agents are at their goal, and how
the others move (for accounts of jams and deadlocks at scale).

Reads ``RUN_DIR/trajectory.npz`` and ``RUN_DIR/metrics.json`` (goal
tolerance) and prints a markdown table: time, agents within their goal
tolerance, the others' mean speed and how many of them are slower than
``--slow`` m/s, and how many of them are inside the square ``--inside`` m
(half side, centred at the origin; the crossing formation's square).

Usage::

    python scripts/arrivals.py RUN_DIR [--every 50] [--slow 0.05] [--inside 28.75]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from mjcbf.errors import MjcbfError
from mjcbf.rundir import read_trajectory

from _args import nonnegative_float, positive_float  # noqa: E402  (scripts/_args.py)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path,
                    help="run directory with trajectory.npz and metrics.json (mjcbf run --out)")
    ap.add_argument("--every", type=positive_float, default=50.0,
                    help="table period, s, > 0 [%(default)s]")
    ap.add_argument("--slow", type=float, default=0.05, help="stalled below this speed, m/s")
    ap.add_argument("--inside", type=nonnegative_float, default=None,
                    help="half side of a centred square, m, >= 0 (count the others inside it) "
                         "[no such column]")
    args = ap.parse_args()
    try:
        tr = read_trajectory(args.run_dir, ("t", "pos", "vel", "goal", "passive"))
        metrics = json.loads((args.run_dir / "metrics.json").read_text())
    except (MjcbfError, OSError, ValueError) as exc:
        sys.exit(f"arrivals.py: {exc}")
    tol = float(metrics["params"]["goal_tolerance"])
    t, pos, vel = tr["t"], tr["pos"].astype(float), tr["vel"].astype(float)
    ctrl = ~tr["passive"].astype(bool)
    at_goal = np.linalg.norm(pos - tr["goal"][None], axis=2) <= tol      # (T, N)
    speed = np.linalg.norm(vel, axis=2)
    head = "| t [s] | at goal | others' mean speed [m/s] | others slower than " \
           f"{args.slow} m/s |" + (" others inside the square |" if args.inside is not None else "")
    print(f"Run: {args.run_dir} ({int(ctrl.sum())} controlled agents, goal tolerance "
          f"{tol} m)\n")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    marks = np.arange(0.0, t[-1] + 1e-9, args.every)
    if marks[-1] < t[-1] - 1e-9:
        marks = np.append(marks, t[-1])
    for m in marks:
        s = int(np.argmin(np.abs(t - m)))
        others = ctrl & ~at_goal[s]
        row = (f"| {t[s]:.1f} | {int((at_goal[s] & ctrl).sum())} | "
               f"{speed[s, others].mean() if others.any() else 0.0:.2f} | "
               f"{int((speed[s] < args.slow)[others].sum())} |")
        if args.inside is not None:
            inside = np.all(np.abs(pos[s]) <= args.inside, axis=1)
            row += f" {int((inside & others).sum())} |"
        print(row)


if __name__ == "__main__":
    main()
