"""The 3-D formations ``layers`` and ``random3d`` and the obstacle scene
``sphere_gate``: CBF-VO and RVO, 10 seeds.

Usage::

    python scripts/formations_3d.py --seeds 10 --out results/formations_3d.md

Each cell runs the built-in scene (``mjcbf run layers --agents 16``,
``mjcbf run random3d --agents 20``) with ``seed = s`` (layers: start noise;
random3d: the whole placement); ``scenes/sphere_gate.toml`` and ``scenes/quad_gate.toml`` list their agents,
so seed ``s`` jitters every start by N(0, 0.05^2) m per axis
(``default_rng(s)``; the quadrotors, on the floor, in x and y only), as
``scripts/scenes_table.py`` does in the plane. Contacts are MuJoCo's on the true spheres;
floor contacts the geometric count of ``metrics.json`` (``floor_contacts``).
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
CASES = (("layers", 16), ("random3d", 20), ("sphere_gate", 12), ("quad_gate", 4))
SCENE_FILES = {"sphere_gate": 3, "quad_gate": 2}
"""Scene-file cases and how many leading coordinates of each start are
jittered (the quadrotors start on the floor: x and y only)."""
JITTER = 0.05
"""Start jitter of the scene-file cases, in [m] (std per axis)."""
METHODS = ("cbfvo", "rvo")
ONLY = {"quad_gate": ("cbfvo",)}
"""Cases some methods cannot run (the sampling baselines refuse the quadrotor)."""


def one(job):
    kind, n, method, seed = job
    from mjcbf.scenefile import load_scene, scene_source
    from mjcbf.sim import run

    if kind in SCENE_FILES:
        from dataclasses import replace

        from mjcbf.scenefile import with_agents

        scene = load_scene(ROOT / "scenes" / f"{kind}.toml", overrides=[f"seed={seed}"],
                           method=method)
        rng = np.random.default_rng(seed)
        axes = SCENE_FILES[kind]
        scene = with_agents(scene, [replace(a, position=tuple(
            float(c + rng.normal(0.0, JITTER)) if e < axes else float(c)
            for e, c in enumerate(a.position))) for a in scene.agents])
    else:
        src, ov = scene_source(kind, n, [f"seed={seed}"])
        scene = load_scene(src, overrides=ov, method=method)
    m = run(scene).metrics
    return {"kind": kind, "n": n, "method": method, "seed": seed,
            **{k: m[k] for k in ("success", "episode_time", "collisions", "obstacle_collisions",
                                 "floor_contacts",
                                 "qp_failures", "min_h_c", "min_clearance", "outcome")}}


def table(rows) -> str:
    out = ["| scene | method | success | contacts (runs) | obstacle contacts | floor contacts "
           "| episode time [s] mean (max) | QP failures | min h_c [m] | min clearance [m] |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for kind, n in CASES:
        for method in METHODS:
            rs = [r for r in rows if r["kind"] == kind and r["method"] == method]
            if not rs:
                continue
            ok = [r for r in rs if r["success"]]
            t = [r["episode_time"] for r in ok]
            et = f"{np.mean(t):.1f} ({np.max(t):.1f})" if t else "–"
            cc = sum(r["collisions"] for r in rs)
            cr = sum(r["collisions"] > 0 for r in rs)
            fc = sum(r["floor_contacts"] or 0 for r in rs)
            oc = sum(r["obstacle_collisions"] for r in rs)
            qp = str(sum(r["qp_failures"] for r in rs)) if method == "cbfvo" else "–"
            hc = f"{min(r['min_h_c'] for r in rs):.4f}" if method == "cbfvo" else "–"
            mc = min(r["min_clearance"] for r in rs)
            label = kind if kind in SCENE_FILES else f"{kind}{n}"
            out.append(f"| {label} | {method} | {len(ok)}/{len(rs)} | {cc} ({cr}) | {oc} | {fc}"
                       f" | {et}"
                       f" | {qp} | {hc} | {mc:.3f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "formations_3d.md",
                    help="the report to write [results/formations_3d.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    from mjcbf.experiments import run_tasks

    jobs = [(k, n, m, s) for k, n in CASES for m in ONLY.get(k, METHODS)
            for s in range(args.seeds)]
    t0 = time.perf_counter()
    rows = run_tasks(one, [(j,) for j in jobs], workers=args.workers, progress=True,
                     name="formations_3d", labels=[f"{k}{n} {m} seed {s}" for k, n, m, s in jobs])
    wall = time.perf_counter() - t0
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip() or "unknown"
    cmd = command_line(__file__, argv)
    text = ["# 3-D formations and the 3-D obstacle scenes: two layers crossing, random starts "
            "in a box, spheres and quadrotors through gates", "",
            f"Command: `{cmd.strip()}`", "",
            f"{args.seeds} seeds per row (seed s = the scene seed); commit {commit}; "
            f"{len(jobs)} runs, {wall:.0f} s wall with {args.workers} worker(s) on a shared "
            "2-core machine. Contacts: MuJoCo contact onsets between agents (true spheres), "
            "obstacle contacts those between agents and obstacles, "
            "'(runs)' = runs with at least one. Floor contacts: `floor_contacts` of "
            "metrics.json. Episode time over successful runs.", "", table(rows)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, "\n".join(text) + "\n")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
