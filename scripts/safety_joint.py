"""Certified conflicts resolved jointly (``params.joint_conflicts``) on the
paper's circle swaps: both Table II settings, N = 2 / 4 / 8 / 12, and the 3-D
sphere swap, N = 8 / 16 / 32 (as ``results/table_3d.md``), ``--seeds`` seeds,
CBF-VO with the fallback alone and with the joint QP first.

Writes ``--out`` (default ``results/safety_joint.md``): per row S.R., MuJoCo
contacts, episode time, QP failures (certified conflicts), failures solved
jointly, the fallback's answers (relaxed / braking), hard-row violations and
the smallest ``h_c``; and how many runs hold the barrier by construction
(every failure solved jointly, no fallback, no hard-row violation,
``min h_c >= 0``).

Usage::

    python scripts/safety_joint.py [--seeds 10] [--workers 2] [--out results/safety_joint.md]
"""

from __future__ import annotations

import argparse
import subprocess
import time
from pathlib import Path

import numpy as np
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
AGENTS = (2, 4, 8, 12)
AGENTS_3D = (8, 16, 32)
MODES = {"fallback": "params.joint_conflicts=false", "joint": "params.joint_conflicts=true"}


def by_construction(m: dict) -> bool:
    """The run's safety held by construction (as ``mjcbf run`` reports it)."""
    return (m["qp_failures"] == m.get("joint_resolved", 0) and m["fallback_relaxed"] == 0
            and m["fallback_brake"] == 0 and m["hard_row_violations"] == 0
            and m["min_h_c"] is not None and m["min_h_c"] >= 0.0)


def row(setting: str, n: int, mode: str, runs: list[dict]) -> str:
    t = [m["episode_time"] for m in runs if m["success"]]
    s = lambda k: sum(int(m.get(k, 0)) for m in runs)  # noqa: E731
    hmin = min((m["min_h_c"] for m in runs if m["min_h_c"] is not None), default=None)
    return (f"| {setting} | {n} | {mode} | {sum(m['success'] for m in runs)}/{len(runs)} | "
            f"{s('collisions') + s('obstacle_collisions')} | "
            + (f"{np.mean(t):.2f} (max {max(t):.2f})" if t else "–")
            + f" | {s('qp_failures')} ({s('qp_conflicts')}) | {s('joint_resolved')} | "
            f"{s('fallback_relaxed')} / {s('fallback_brake')} | {s('hard_row_violations')} | "
            + ("–" if hmin is None else f"{hmin:.4f}")
            + f" | {sum(by_construction(m) for m in runs)}/{len(runs)} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--agents", type=positive_int, nargs="+", default=list(AGENTS),
                    help="circle-swap sizes N, in both settings [2 4 8 12]")
    ap.add_argument("--agents-3d", type=positive_int, nargs="*", default=list(AGENTS_3D),
                    help="sphere-swap sizes (none: no 3-D rows)")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "safety_joint",
                    help="per-run directory (re-run every time)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "safety_joint.md",
                    help="the report to write [results/safety_joint.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    out = args.out

    from mjcbf import experiments as sweep
    settings = {"code": ("timestep=0.05", "params.alpha_vo=100"),
                "paper": sweep.paper_overrides()}
    scene = str(ROOT / "scenes" / "circle{n}.toml")
    specs = []
    for s, sets in settings.items():
        for mode, flag in MODES.items():
            specs += sweep.grid(["cbfvo"], args.agents, range(args.seeds), scene=scene,
                                overrides=(*sets, flag), tag=f"{s}-{mode}")
    for mode, flag in MODES.items():
        specs += sweep.grid(["cbfvo"], args.agents_3d, range(args.seeds), scene="sphere",
                            overrides=(flag,), tag=f"sphere-{mode}")
    t0 = time.time()
    with sweep.open_executor("local", args.workers) as ex:
        res = sweep.run_sweep(specs, args.runs, executor=ex, force=True, progress=True)
    wall = time.time() - t0
    by = {}
    for spec, m in res.records:
        by.setdefault((spec.tag, spec.agents), []).append(m)
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                         capture_output=True, text=True).stdout.strip()
    command = command_line(__file__, argv)
    lines = ["# Conflicts solved jointly on the paper's circle swaps and the sphere swap", "",
             f"Command: `{command.strip()}` (commit {rev}; {len(specs)} runs, wall time "
             f"{wall:.0f} s on {args.workers} workers)", "",
             "CBF-VO with the sampled braking row (the default), the Table II settings "
             "(code: dt 0.05 s, alpha_vo 100; paper: dt 0.01 s and the paper's gains) and "
             "the 3-D sphere swap (`sphere`, defaults, as results/table_3d.md), "
             f"seeds 0..{args.seeds - 1}. `fallback`: `params.joint_conflicts = false` "
             "(a failed QP takes the relaxed fallback); `joint`: true (the default; a failed "
             "QP is first solved jointly with its controlled neighbours, their pair rows "
             "un-split: `mjcbf/controllers/cbfvo/joint.py`). Contacts: MuJoCo contact onsets "
             "on the true geometry. QP failures: agents' own QPs without a solution, in "
             "brackets the certified conflicts (every pair had h_c >= 0). By construction: "
             "runs where every failure was solved jointly, no fallback acted, no applied "
             "input violated a hard row and min h_c >= 0.", "",
             "| setting | N | conflicts | S.R. | contacts | episode time [s] mean (max) | "
             "QP failures (certified conflicts) | solved jointly | fallback relaxed / brake "
             "| hard-row violations | min h_c [m] | runs by construction |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s, sizes in [(s, args.agents) for s in settings] + [("sphere", args.agents_3d)]:
        for n in sizes:
            for mode in MODES:
                lines.append(row(s, n, mode, by[(f"{s}-{mode}", n)]))
    write_atomic(out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
