"""Where the guarantee stops: a passive agent coming head-on at a resting CBF-VO
agent, and a CBF-VO agent starting at speed straight at a static disc, on both
sides of the braking distance h_c(0) = 0.

Writes ``results/guarantee_line.md`` (one row per case: h_c(0), contacts, QP
failures, min h_c, min clearance; contacts are MuJoCo contacts).

Usage::

    python scripts/guarantee_line.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _args import command_line  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)
SPEEDS = [0.5, 1.0, 1.5, 1.9, 2.0, 2.5, 3.0, 4.0]          # m/s
DISTANCES = [3.0, 6.0, 20.0]                               # m, centre distance at t = 0
DISC_CASES = [(2.0, 3.0), (2.0, 2.2), (2.0, 1.9), (2.0, 1.0), (1.0, 1.0), (1.0, 0.5),
              (1.5, 1.3), (1.5, 1.0)]                        # (speed m/s, true gap m)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "guarantee_line.md",
                    help="the report to write [results/guarantee_line.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    import mjcbf  # noqa: F401
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    infl = 1.1
    lines = ["# The guarantee line: braking distance h_c(0) vs MuJoCo contacts", "",
             f"Command: `{command_line(__file__, argv)}`", "",
             "Default parameters (u_max 1 m/s^2, v_max 2 m/s, inflation 10 %, dt 0.05 s), "
             "radii 0.5 m. `h_c(0) = d - 1.1 (r_i + r_j) - w^2 / (2 u_max)` with `w` the "
             "closing speed at the start.", "",
             "## A passive agent head-on at a resting CBF-VO agent", "",
             "| speed w [m/s] | start distance [m] | h_c(0) [m] | contacts | QP failures | "
             "min h_c [m] | min clearance [m] |", "|---|---|---|---|---|---|---|"]
    for w in SPEEDS:
        for L in DISTANCES:
            doc = {"name": "headon", "stop_at_goal": False, "duration": (L + 6.0) / w,
                   "agents": [{"position": [0.0, 0.0], "goal": [0.0, 0.0], "radius": 0.5},
                              {"position": [-L, 0.0], "goal": [-L, 0.0], "radius": 0.5,
                               "velocity": [w, 0.0], "passive": True}]}
            m = run(load_scene(doc)).metrics
            h0 = L - infl - w * w / 2.0
            lines.append(f"| {w:g} | {L:g} | {h0:.2f} | {m['collisions']} | "
                         f"{m['qp_failures']} | {m['min_h_c']:.3f} | {m['min_clearance']:.3f} |")
    lines += ["", "## A CBF-VO agent starting at speed straight at a static disc", "",
              "| speed [m/s] | true gap [m] | h_c(0) [m] | contacts | QP failures | "
              "min h_c [m] | min clearance [m] |", "|---|---|---|---|---|---|---|"]
    for v, g in DISC_CASES:
        doc = {"name": "disc", "stop_at_goal": False, "duration": 8.0,
               "agents": [{"position": [0.0, 0.0], "goal": [12.0, 0.0], "radius": 0.5,
                           "velocity": [v, 0.0]}],
               "obstacles": [{"position": [1.0 + g, 0.0], "radius": 0.5}]}
        m = run(load_scene(doc)).metrics
        h0 = 1.0 + g - infl - v * v / 2.0
        lines.append(f"| {v:g} | {g:g} | {h0:.2f} | {m['obstacle_collisions']} | "
                     f"{m['qp_failures']} | {m['min_h_c']:.3f} | "
                     f"{m['min_obstacle_clearance']:.3f} |")
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
