#!/usr/bin/env python
"""Which zero-contact records survive a rounding-level nudge -> results/shake.md.

Two machines (or two library builds) round differently, and a jammed scene
amplifies a last-bit difference into a different jam: the same scene and seed
is deterministic on one machine, not across machines (docs/architecture.md).
This script asks what such a difference can do. Every shipped 2-D disc scene
listed in :data:`SCENES` runs once as shipped and once per nudge ``eps`` of
:data:`NUDGES`: agent ``i``'s start moves by ``eps (sin(1 + 2 i), sin(2 + 2 i))``
metres (the pattern of ``MJCBF_TEST_SHAKE`` in tests/conftest.py), everything
else as shipped. A row per scene and nudge: success, MuJoCo contacts on the
true geometry, QP failures, failed and certified-infeasible joint QPs
(``joint_failed`` / ``joint_infeasible``), smallest ``h_c``, and whether the
run held its barrier *by construction* (no certified conflict, no fallback,
``min h_c >= 0``).

Usage::

    python scripts/shake.py                       # -> results/shake.md (about 3 min, 2 workers)
    python scripts/shake.py --scenes doorway_narrow --nudges 1e-12 --out /tmp/shake.md
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)
from _args import command_line  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("doorway", "doorway_narrow", "corridor", "pillars", "crossing4", "overtake",
          "passive_cross", "circle12")
NUDGES = (0.0, 1e-12, -1e-12, 1e-10, -1e-10, 1e-8, -1e-8)
"""Start displacements, in [m] (0: the scene as shipped)."""


def nudged(scene, eps: float):
    """``scene`` with agent ``i``'s start moved by ``eps (sin(1 + 2 i), sin(2 + 2 i))``."""
    from mjcbf.scenefile import with_agents

    if eps == 0.0:
        return scene
    return with_agents(scene, [
        replace(a, position=(a.position[0] + eps * math.sin(1.0 + 2 * i),
                             a.position[1] + eps * math.sin(2.0 + 2 * i)) + tuple(a.position[2:]))
        for i, a in enumerate(scene.agents)])


def one(job: tuple[str, float, tuple[str, ...]]) -> dict:
    import mjcbf

    name, eps, overrides = job
    scene = mjcbf.load_scene(ROOT / "scenes" / f"{name}.toml", overrides=list(overrides))
    m = mjcbf.run(nudged(scene, eps)).metrics
    fallbacks = m["fallback_relaxed"] + m["fallback_brake"]
    hmin = math.inf if m["min_h_c"] is None else float(m["min_h_c"])
    by_construction = (m["joint_infeasible"] == 0 and fallbacks == 0 and hmin >= 0.0
                       and m["hard_row_violations"] == 0)
    return {"scene": name, "eps": eps, "success": bool(m["success"]),
            "contacts": int(m["collisions"]) + int(m["obstacle_collisions"]),
            "qp_failures": int(m["qp_failures"]), "joint_failed": int(m["joint_failed"]),
            "joint_infeasible": int(m["joint_infeasible"]), "fallbacks": int(fallbacks),
            "min_h_c": hmin, "sim_time": float(m["sim_time"]),
            "by_construction": by_construction}


def table(rows: list[dict], command: str, wall: float, workers: int, code: str) -> str:
    lines = [f"Command: `{command}`", "", "# Rounding-level nudges of the starts", "",
             f"Code: {code}. CPU: {cpu_model()}; wall time {wall:.0f} s with "
             f"{workers} worker(s) on a shared 2-core machine.", "",
             "Each scene as shipped (nudge 0) and with agent i's start moved by "
             "eps (sin(1 + 2i), sin(2 + 2i)) m, everything else unchanged (`scripts/shake.py`). "
             "Contacts: MuJoCo contact onsets on the true geometry, agent-agent plus "
             "agent-obstacle. Joint QPs: failed joint QPs / those certified infeasible "
             "(a Farkas certificate: no admissible inputs meet the rows). By construction: "
             "no certified conflict, no fallback, no hard-row violation and min h_c >= 0.", "",
             "| scene | nudge [m] | success | contacts | QP failures | joint QPs failed / "
             "certified | fallbacks | min h_c [m] | by construction | simulated [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['eps']:g} | {'yes' if r['success'] else 'no'} | "
                     f"{r['contacts']} | {r['qp_failures']} | {r['joint_failed']} / "
                     f"{r['joint_infeasible']} | {r['fallbacks']} | {r['min_h_c']:.4f} | "
                     f"{'yes' if r['by_construction'] else 'no'} | {r['sim_time']:.2f} |")
    lines += ["", "## Per scene", "",
              "| scene | runs | with contacts | by construction | with certified conflicts |",
              "|---|---|---|---|---|"]
    for name in dict.fromkeys(r["scene"] for r in rows):
        mine = [r for r in rows if r["scene"] == name]
        lines.append(f"| {name} | {len(mine)} | {sum(r['contacts'] > 0 for r in mine)} | "
                     f"{sum(r['by_construction'] for r in mine)} | "
                     f"{sum(r['joint_infeasible'] > 0 for r in mine)} |")
    touched = [r for r in rows if r["contacts"]]
    lines += ["", "Every run with a contact had certified conflicts: "
              + ("yes" if all(r["joint_infeasible"] > 0 for r in touched) else "**no**")
              + f" ({len(touched)} run(s) with contacts).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene names")
    ap.add_argument("--nudges", default=",".join(f"{e:g}" for e in NUDGES),
                    help="comma-separated start displacements in m (0: as shipped)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE", help="scene override for every run (repeatable)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "shake.md",
                    help="the report to write [results/shake.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    try:
        nudges = [float(x) for x in args.nudges.split(",") if x.strip()]
    except ValueError:
        print(f"shake: --nudges: not a comma-separated list of numbers: {args.nudges!r}",
              file=sys.stderr)
        return 2
    scenes = [s for s in args.scenes.split(",") if s.strip()]
    missing = [s for s in scenes if not (ROOT / "scenes" / f"{s}.toml").is_file()]
    if missing:
        print(f"shake: --scenes: no scenes/{missing[0]}.toml", file=sys.stderr)
        return 2
    if args.workers < 1:
        print("shake: --workers: must be at least 1", file=sys.stderr)
        return 2
    jobs = [(s, e, tuple(args.overrides)) for s in scenes for e in nudges]
    code = code_version()
    t0 = time.perf_counter()
    rows = []
    from mjcbf.experiments import run_tasks

    done = [0]

    def report(_, r):
        done[0] += 1
        print(f"shake: {done[0]}/{len(jobs)} {r['scene']} nudge {r['eps']:g}: "
              f"{r['contacts']} contacts, {r['joint_infeasible']} certified conflicts, "
              f"min h_c {r['min_h_c']:.4f}", file=sys.stderr, flush=True)

    # (run_tasks, not a bare process pool: Ctrl-C stops the workers instead of hanging)
    rows = run_tasks(one, [(job,) for job in jobs], workers=args.workers, name="shake",
                     on_result=report)
    command = command_line(__file__, argv)
    text = table(rows, command, time.perf_counter() - t0, args.workers, code)
    write_atomic(args.out, text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main, errors=True)
