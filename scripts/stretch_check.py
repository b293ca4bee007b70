"""Every shipped scene with the exact solver, with and without compiled stretches.

``mjcbf.run`` runs compiled stretches of steps where the run allows them
(``mjcbf/sim/stretch.py``). This script runs every scene of ``scenes/`` and
``scenes/hard/`` with ``params.qp_solver = "exact"`` twice, with
``stretches=False`` (a step at a time in Python) and with the default, and
checks that the two runs are the same to the bit: every ``trajectory.npz``
array, every ``metrics.json`` value but the timings and ``stretch_steps``,
every controller statistic, the final ``MjData`` state, and for the whole
step the PD memory and the ``last`` entry. It writes one row per scene with
the steps that ran in stretches and both controller times; the exit status
is 1 if any run differs. The large scenes are cut short (:data:`TRUNCATE`).

Usage::

    python scripts/stretch_check.py [--scenes circle12 hard/random20 ...]
                                    [--out results/stretch_check.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)
from _args import command_line  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

TRUNCATE = {"circle100": 10.0, "crossing1000": 3.0}
"""Simulated seconds of the scenes cut short (their full runs take minutes)."""
TIMING = {"controller_time_us", "controller_setup_s", "qp_time_us", "wall_time_s",
          "compute_us_per_agent_step", "stretch_steps"}
"""metrics.json keys that differ between any two runs (or count the stretches)."""
_STATS_TIMING = {"step_seconds", "solve_seconds", "setup_seconds", "stretch_steps"}


def differences(a, b) -> list[str]:
    """What differs between two ``mjcbf.run`` results of one scene (empty: the
    same run to the bit, timings aside)."""
    out = []
    if a.trajectory.keys() != b.trajectory.keys():
        out.append("trajectory keys")
    out += [f"trajectory[{k}]" for k in a.trajectory
            if k in b.trajectory and not np.array_equal(a.trajectory[k], b.trajectory[k])]
    ma = {k: v for k, v in a.metrics.items() if k not in TIMING}
    mb = {k: v for k, v in b.metrics.items() if k not in TIMING}
    out += [f"metrics[{k}]" for k in sorted(ma.keys() | mb.keys()) if ma.get(k) != mb.get(k)]
    sa, sb = a.controller.stats, b.controller.stats
    out += [f"stats.{f.name}" for f in dataclasses.fields(sa)
            if f.name not in _STATS_TIMING and getattr(sa, f.name) != getattr(sb, f.name)]
    if len(sa.step_seconds) != sa.steps or len(sb.step_seconds) != sb.steps:
        out.append("stats.step_seconds (one per step)")
    da, db = a.world.data, b.world.data
    out += [f"data.{f}" for f in ("qpos", "qvel", "ctrl", "qacc_warmstart")
            if not np.array_equal(getattr(da, f), getattr(db, f))]
    if da.time != db.time:
        out.append("data.time")
    wa, wb = getattr(a.controller, "_whole", None), getattr(b.controller, "_whole", None)
    if wa is not None and wb is not None:
        if not np.array_equal(wa.vehicle.pd_memory, wb.vehicle.pd_memory):
            out.append("PD memory")
        la, lb = a.controller.last, b.controller.last
        if len(la) != len(lb):
            out.append("last (entries)")
        for ga, gb in zip(la, lb):
            out += [f"last.{f}" for f in ("index", "u_ref", "u", "answer")
                    if not np.array_equal(getattr(ga, f), getattr(gb, f))]
            if not (np.array_equal(ga.hard.G, gb.hard.G) and np.array_equal(ga.hard.h, gb.hard.h)):
                out.append("last.hard")
    return out


def shipped() -> list[str]:
    """Every scene file of ``scenes/`` and ``scenes/hard/``, as names."""
    return sorted(str(p.relative_to(ROOT / "scenes").with_suffix(""))
                  for p in list((ROOT / "scenes").glob("*.toml"))
                  + list((ROOT / "scenes" / "hard").glob("*.toml")))


def scene_of(name: str, solver: str = "exact"):
    """Shipped scene ``name`` (:func:`shipped`) with ``params.qp_solver =
    solver``, cut short per :data:`TRUNCATE` (also scripts/solver_runs.py's)."""
    from mjcbf.scenefile import load_scene

    scene = load_scene(ROOT / "scenes" / f"{name}.toml",
                       overrides=[f'params.qp_solver="{solver}"'])
    if Path(name).name in TRUNCATE:
        scene = dataclasses.replace(scene, duration=TRUNCATE[Path(name).name])
    return scene


def check(name: str) -> dict:
    """Both runs of scene ``name`` with the exact solver, and what differs."""
    from mjcbf.sim.loop import run

    scene = scene_of(name)
    slow = run(scene, stretches=False)
    fast = run(scene)
    if slow.metrics["interrupted"] or fast.metrics["interrupted"]:
        # (mjcbf.run ends a run on Ctrl-C; its shorter trajectory is no difference)
        raise KeyboardInterrupt
    return {"scene": name, "steps": fast.controller.stats.steps,
            "stretch": fast.metrics["stretch_steps"],
            "slow_us": slow.metrics["controller_time_us"]["mean"],
            "fast_us": fast.metrics["controller_time_us"]["mean"],
            "diff": differences(fast, slow)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", help="scene names under scenes/ (default: all)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "stretch_check.md",
                    help="the report to write [results/stretch_check.md]")
    add_overwrite(ap)
    args = ap.parse_args()
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    names = args.scenes or shipped()
    unknown = [n for n in names if not (ROOT / "scenes" / f"{n}.toml").is_file()]
    if unknown:
        sys.exit(f"stretch_check.py: --scenes: no scenes/{unknown[0]}.toml")
    rows = []
    for name in names:
        r = check(name)
        rows.append(r)
        print(f"{name}: {'same' if not r['diff'] else 'DIFFERENT: ' + ', '.join(r['diff'])}; "
              f"{r['stretch']} of {r['steps']} steps in stretches", file=sys.stderr, flush=True)
    same = sum(not r["diff"] for r in rows)
    lines = [
        "# Compiled stretches of steps against a step at a time in Python", "",
        f"Command: `{command_line(__file__)}` ({code_version()}). CPU: {cpu_model()}.", "",
        "Every shipped scene with `params.qp_solver = \"exact\"`, run with `mjcbf.run(scene, "
        "stretches=False)` and with `mjcbf.run(scene)` (compiled stretches where the run allows "
        "them, `mjcbf/sim/stretch.py`). *Same* means: every `trajectory.npz` array, every "
        "`metrics.json` value but the timings and `stretch_steps`, every controller statistic, "
        "the final `qpos`, `qvel`, `ctrl`, `qacc_warmstart` and time, and for the whole step "
        "the PD memory and the `last` entry are equal to the bit. "
        + ", ".join(f"{k} ran {v:g} s" for k, v in TRUNCATE.items()) + ". Controller time: "
        "`metrics.json`'s mean per agent-step, one run each (the run in Python first).", "",
        f"**{same} of {len(rows)} scenes the same.**", "",
        "| scene | steps | steps in stretches | same | controller [us/agent-step], in Python "
        "| with stretches |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['steps']} | {r['stretch']} | "
                     f"{'yes' if not r['diff'] else 'no: ' + ', '.join(r['diff'])} | "
                     f"{r['slow_us']:.2f} | {r['fast_us']:.2f} |")
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}: {same} of {len(rows)} the same", file=sys.stderr)
    sys.exit(0 if same == len(rows) else 1)


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
