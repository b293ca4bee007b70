"""Car-like agents on the circle swap: bicycle and wheeled (Ackermann) cars.

Command (writes results/table_cars.md):

    python scripts/reproduce_cars.py [--seeds 10] [--workers 2] [--out results/table_cars.md]

For each vehicle (scenes/cars<N>.toml, scenes/ackermann<N>.toml) and N = 2, 4, 8,
runs seeds 0..seeds-1 (the seed draws the start-position noise) and tabulates:
success rate (every agent inside its goal tolerance at the same time, within
the scene's duration), MuJoCo contact events per run (agent-agent onsets on
the true geometry, counted by ContactMonitor), episode time, minimum
clearance (true geometry: sphere gaps for the bicycle, mj_geomDistance
between chassis hulls for the wheeled car), controller time per agent-step
QP failures (exact QPs PIQP did not solve; each was answered by the
relaxed QP or braking), the QP conflicts among them (every pair had h >= 0 and
a Farkas certificate shows no admissible input), the fallbacks (relaxed QP /
braking) and the smallest barrier value ``min_h_c`` of the run's braking row.

``--barrier sampled`` gives the cars the kinematic bicycle's sampled-data
row (``docs/safety.md``; writes e.g. results/table_cars_sampled.md with
``--out``).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import positive_int  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
VEHICLES = (("bicycle", "cars"), ("ackermann", "ackermann"))
SIZES = (2, 4, 8)


def one(job: tuple[str, int, int, str | None]) -> dict:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    prefix, n, seed, barrier = job
    overrides = [f'params.barrier="{barrier}"'] if barrier else []
    scene = load_scene(ROOT / "scenes" / f"{prefix}{n}.toml", seed=seed, overrides=overrides)
    m = run(scene).metrics
    return {"prefix": prefix, "n": n, "seed": seed, "success": m["success"],
            "episode_time": m["episode_time"], "collisions": m["collisions"],
            "obstacle_collisions": m["obstacle_collisions"],
            "min_clearance": m["min_clearance"], "qp_failures": m["qp_failures"],
            "qp_conflicts": m.get("qp_conflicts", 0), "fallback_relaxed": m["fallback_relaxed"],
            "fallback_brake": m["fallback_brake"],
            "hard_row_violations": m["hard_row_violations"], "min_h_c": m["min_h_c"],
            "ctrl_us": m["controller_time_us"]["mean"], "sim_time": m["sim_time"]}


def pm(values) -> str:
    a = np.asarray([v for v in values if v is not None], dtype=float)
    if a.size == 0:
        return "–"
    return f"{a.mean():.2f}±{a.std():.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes, at most 2 [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "table_cars.md",
                    help="the report to write [results/table_cars.md]")
    add_overwrite(ap)
    ap.add_argument("--barrier", default=None,
                    help="params.barrier for every run (default: the vehicles' own, continuous)")
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    jobs = [(prefix, n, s, args.barrier) for _, prefix in VEHICLES for n in SIZES
            for s in range(args.seeds)]
    from mjcbf.experiments import run_tasks

    t0 = time.perf_counter()
    workers = max(1, min(2, args.workers))
    rows = run_tasks(one, [(job,) for job in jobs], workers=workers, progress=True,
                     name="reproduce_cars", labels=[f"{p}{n} seed {s}" for p, n, s, _ in jobs])
    wall = time.perf_counter() - t0

    lines = [
        "# Car-like agents on the circle swap (CBF-VO)",
        "",
        "Produced by `python scripts/reproduce_cars.py --seeds "
        f"{args.seeds} --workers {workers}"
        + (f" --barrier {args.barrier}" if args.barrier else "")
        + (f" --out {args.out}"
           if args.out.resolve() != (ROOT / "results" / "table_cars.md").resolve() else "")
        + f"` ({wall:.0f} s wall on a shared 2-core machine; "
        f"Python {platform.python_version()}).",
        "",
        "Setup (the authors' car configuration, reference notes section 4): circle radius "
        "15 m, agent radius 1 m, start noise std 0.01 m, cars at rest facing their goal, "
        "dt = 0.05 s; v_pref 2, v_max 10, u_max 3, alpha_vo 100, alpha_c 10, k_u 1, k_vo 1, "
        "goal tolerance 1 m. Bicycle: tan(phi) max 2, duration 60 s. Wheeled car "
        "(models/ackermann_car.xml, planned with the bicycle model): tan(phi) max 1, "
        "duration 120 s. Seeds 0.."
        f"{args.seeds - 1} per row.",
        "",
        "| vehicle | N | S.R. | contact events / run | episode time (s) | min clearance (m), "
        "min / mean | controller µs per agent-step | QP failures (total) | QP conflicts | "
        "fallbacks, relaxed / brake | min h_c (m) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for vehicle, prefix in VEHICLES:
        for n in SIZES:
            rs = [r for r in rows if r["prefix"] == prefix and r["n"] == n]
            sr = np.mean([r["success"] for r in rs])
            clear = [r["min_clearance"] for r in rs if r["min_clearance"] is not None]
            lines.append(
                f"| {vehicle} | {n} | {sr:.1f} | {pm(r['collisions'] for r in rs)} | "
                f"{pm(r['episode_time'] for r in rs)} | "
                f"{min(clear):.3f} / {np.mean(clear):.3f} | "
                f"{np.mean([r['ctrl_us'] for r in rs]):.0f} | "
                f"{sum(r['qp_failures'] for r in rs)} | "
                f"{sum(r['qp_conflicts'] for r in rs)} | "
                f"{sum(r['fallback_relaxed'] for r in rs)} / "
                f"{sum(r['fallback_brake'] for r in rs)} | "
                f"{min(r['min_h_c'] for r in rs if r['min_h_c'] is not None):.3f} |")
    fails = [r for r in rows if not r["success"] or r["collisions"]]
    lines += ["", "Runs that failed or had contacts: "
              + (", ".join(f"{r['prefix']}{r['n']} seed {r['seed']} (success {r['success']}, "
                           f"contacts {r['collisions']}, sim time {r['sim_time']:.1f} s)"
                           for r in fails) if fails else "none."),
              "", "Episode time is the first instant every car is inside its goal tolerance "
              "(the run stops there). Controller time includes the bicycle-model rows and "
              "one PIQP solve per agent; timings are noisy (shared machine)."]
    write_atomic(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("reproduce_cars.py: interrupted")
