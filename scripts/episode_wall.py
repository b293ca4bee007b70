#!/usr/bin/env python
"""Wall time of whole episodes -> results/episode_wall.md.

Runs each (scene, solver) case once, one after another in this process, and
writes one row per run: outcome, simulated time, steps, wall time of the
whole run (``metrics.json``'s ``wall_time_s``: controller + ``mj_step`` +
contact monitor + recording), the controller's mean time per agent-step,
and MuJoCo contacts. The issue-17 target for the 1000-agent crossing is a
whole episode in <= 3 min of wall time.

Usage::

    python scripts/episode_wall.py                       # crossing1000, PIQP and exact
    python scripts/episode_wall.py --scenes scenes/circle100.toml --solvers exact
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from _args import command_line, scene_file  # noqa: E402  (scripts/_args.py)
from _provenance import code_version, cpu_model  # scripts/_provenance.py
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]


def solvers(text: str) -> str:
    """``--solvers``: comma-separated ``params.qp_solver`` values."""
    import argparse

    bad = [s for s in text.split(",") if s not in ("piqp", "exact")]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown solver {bad[0]!r} (piqp, exact)")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", type=scene_file, default=["scenes/crossing1000.toml"],
                    help="scene files (relative to the repository or as given)")
    ap.add_argument("--solvers", type=solvers, default="piqp,exact",
                    help="comma-separated params.qp_solver values")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "episode_wall.md",
                    help="the report to write [results/episode_wall.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    code = code_version()
    rows = []
    for scene_path in args.scenes:
        for solver in args.solvers.split(","):
            scene = load_scene(ROOT / scene_path, overrides=[f'params.qp_solver="{solver}"'])
            t0 = time.perf_counter()
            m = run(scene).metrics
            wall = time.perf_counter() - t0
            rows.append((scene.name, solver, m["outcome"], m["sim_time"], m["steps"],
                         m["wall_time_s"], wall, m["controller_time_us"]["mean"], m["collisions"]))
            print(f"episode_wall: {scene.name} {solver}: {m['outcome']}, {m['sim_time']:.2f} s "
                  f"simulated, {m['wall_time_s']:.1f} s wall", file=sys.stderr)
    cmd = command_line(__file__, argv)
    lines = ["# Whole episodes: wall time", "",
             f"Command: `{cmd}`  ",
             f"Code: {code}. CPU: {cpu_model()}; one run per "
             "row, one after another in one process, on a shared 2-core machine.", "",
             "Wall: `metrics.json`'s `wall_time_s` (the simulation loop: controller, `mj_step`, "
             "contact monitor, recording); with setup: the whole `mjcbf.run` call, world "
             "building and kernel loading included.", "",
             "| scene | solver | outcome | simulated [s] | steps | wall [s] | wall with setup [s] "
             "| controller [us/agent-step] | MuJoCo contacts |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, solver, outcome, sim, steps, wall, total, ctrl, col in rows:
        lines.append(f"| {name} | {solver} | {outcome} | {sim:.2f} | {steps} | {wall:.1f} | "
                     f"{total:.1f} | {ctrl:.1f} | {col} |")
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
