"""The README's videos (``docs/media/*.mp4``), rendered by its commands, and
what each run did (``results/media.md``).

Each video is one ``mjcbf run ... --video`` of a shipped scene (seed 0, the
scene file's settings, PIQP), its run directory under ``runs/media/``; the
table lists the run's outcome, episode time, MuJoCo contacts (true
geometry) and QP failures from its ``metrics.json``, so the docs describe the
video from a results file. The outcome of a jammed scene can depend on the
machine's rounding (doorway deadlocks here on an AMD EPYC; it succeeded on
the machine of the earlier videos).

    python scripts/media.py                     # all of them (about 4 min on 2 cores)
    python scripts/media.py --only doorway      # some, in the table's order
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import command_line, run_main  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)
from _provenance import ROOT, code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)

SMALL = ("--fps", "20", "--size", "480x360")
CARS = ("--fps", "20", "--size", "640x480")
VIDEOS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    # (video name, scene stem, mjcbf run options besides --video)
    ("cars8", "cars8", CARS),
    ("ackermann8", "ackermann8", CARS),
    ("doorway", "doorway", SMALL),
    ("doorway_deadlock", "doorway", ("--set", "deadlock.enabled=true", *SMALL)),
    ("corridor", "corridor", SMALL),
    ("sphere16", "sphere16", ()),
    ("quad8", "quad8", ()),
    ("sphere_gate", "sphere_gate", ("--fps", "20")),
    ("quad_gate", "quad_gate", ()),
)
NAMES = tuple(v[0] for v in VIDEOS)


def video_names(text: str) -> str:
    if text not in NAMES:
        raise argparse.ArgumentTypeError(f"no video {text!r} (videos: {', '.join(NAMES)})")
    return text


def command(name: str, scene: str, options: tuple[str, ...]) -> list[str]:
    """The ``mjcbf run`` arguments of one video (without the run directory)."""
    return ["run", f"scenes/{scene}.toml", "--video", f"docs/media/{name}.mp4", "--overwrite",
            *options]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", type=video_names, default=None, metavar="VIDEO",
                    help=f"render only these (of {', '.join(NAMES)}) [all]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "media.md",
                    help="the table to write [results/media.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    todo = [v for v in VIDEOS if args.only is None or v[0] in args.only]
    check_outputs({"--out": args.out,
                   **{f"video {n}": ROOT / "docs" / "media" / f"{n}.mp4" for n, _, _ in todo}},
                  overwrite=args.overwrite)
    code = code_version()
    rows = []
    t0 = time.perf_counter()
    for name, scene, options in todo:
        cmd = command(name, scene, options)
        run_dir = ROOT / "runs" / "media" / name
        print(f"media: {name}: mjcbf {' '.join(cmd)}", file=sys.stderr, flush=True)
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "mjcbf", *cmd, "--out", str(run_dir),
                            "--quiet"], cwd=ROOT)
        if r.returncode != 0:
            print(f"media: {name}: mjcbf run failed (exit {r.returncode}); nothing written",
                  file=sys.stderr)
            return 1
        m = json.loads((run_dir / "metrics.json").read_text())
        rows.append((name, "mjcbf " + " ".join(shlex.quote(a) for a in cmd), m,
                     time.perf_counter() - t))
    lines = ["# The README's videos and what their runs did", "",
             f"Command: `{command_line(__file__, argv)}` ({code}; CPU: {cpu_model()}; "
             f"{time.perf_counter() - t0:.0f} s)", "",
             "Each video is the `mjcbf run` command of its row (seed 0, PIQP), its run directory "
             "`runs/media/<video>/`. Episode time: when every agent was at its goal (none: "
             "it ended otherwise). Contacts: MuJoCo contact onsets on the agents' true "
             "geometry, between agents / with obstacles.", "",
             "| video | command | outcome | episode time [s] | simulated [s] | contacts "
             "(agents / obstacles) | QP failures | min clearance [m] | how it ended |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, cmd, m, _ in rows:
        ep = m.get("episode_time")
        reason = str(m.get("outcome_reason", "")).replace("|", "/")
        lines.append(f"| {name} | `{cmd}` | {m['outcome']} | "
                     f"{'none' if ep is None else f'{ep:.2f}'} | {m['sim_time']:.2f} | "
                     f"{m['collisions']} / {m.get('obstacle_collisions', 0)} | "
                     f"{m['qp_failures']} | {m['min_clearance']:.3f} | {reason} |")
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    run_main(main)
