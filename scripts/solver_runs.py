"""Whole runs of every shipped scene with either QP solver -> results/solver_runs.md.

Issue 17 (point 2) asks that runs with PIQP (the default) and with the exact
solver (``params.qp_solver = "exact"``) have the same outcomes, and
trajectories equal to PIQP's within the closed-loop amplification. For every
scene of ``scenes/`` and ``scenes/hard/`` (the large ones cut short,
:data:`TRUNCATE`) this script makes four runs:

- the scene with PIQP and with the exact solver (``mjcbf.run``; contacts are
  MuJoCo's, on the true geometry);
- two rounding-level changes of the PIQP run, to show what such a
  difference does in closed loop on its own: PIQP with tolerances
  :data:`TIGHT` (100 and 10 times tighter than the controller's), and every
  start nudged by :data:`NUDGE` m (the pattern of ``scripts/shake.py``);
- a same-snapshot replay (``scripts/replay_check.py``): PIQP drives, the
  exact solver's controller is evaluated on the identical state at every
  step, which gives the per-step input difference without the amplification;
- the closed-loop amplification of a difference of that size: the PIQP run
  with every control input changed at every step by the replay's mean
  per-step difference (times a fixed pattern ``sin(1 + 2 j + 3 step)`` over
  inputs ``j``). The exact run is *within the amplification* where its gap
  (below) is at most this run's.

One row per scene: success, contacts, QP failures, fallbacks (relaxed and
braking) and joint QPs resolved of each run; the largest distance between
an agent's positions in each other run and in the PIQP run,
over their common recorded times; the replay's largest and 99th-percentile
``max |du|`` relative to the scene's largest ``u_max``. The exit status is 0
(the table is the result, not a pass/fail test).

Usage::

    python scripts/solver_runs.py [--scenes doorway hard/random20 ...] [--workers 2]
                                  [--out results/solver_runs.md]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)

TRUNCATE = {"circle100": 10.0, "crossing1000": 3.0}
"""Simulated seconds of the scenes cut short (their full PIQP runs take minutes)."""
NUDGE = 1e-9
"""The start displacement of the nudged PIQP run, in [m]."""
TIGHT = (1e-10, 1e-10)
"""PIQP's ``eps_abs``, ``eps_rel`` in the tight run (the controller's: 1e-8, 1e-9)."""
OUTCOME = ("success", "collisions", "obstacle_collisions", "qp_failures", "fallback_relaxed",
           "fallback_brake", "joint_resolved")
"""metrics.json keys compared between the runs."""


def scene_of(name: str, solver: str, eps: float = 0.0):
    import mjcbf
    from shake import nudged

    scene = mjcbf.load_scene(ROOT / "scenes" / f"{name}.toml",
                             overrides=[f'params.qp_solver="{solver}"'])
    if name.split("/")[-1] in TRUNCATE:
        scene = dataclasses.replace(scene, duration=TRUNCATE[name.split("/")[-1]])
    return nudged(scene, eps)


def largest_gap(a: dict, b: dict) -> float:
    """The largest distance [m] between one agent's recorded positions in the
    trajectories ``a`` and ``b`` at the times both recorded."""
    common, ia, ib = np.intersect1d(np.round(a["t"], 9), np.round(b["t"], 9),
                                    return_indices=True)
    if not len(common):
        return float("nan")
    d = np.linalg.norm(a["pos"][ia] - b["pos"][ib], axis=-1)
    return float(d.max())


def one(name: str) -> dict:
    """The four runs of scene ``name`` (module doc) and their row."""
    import mjcbf
    from mjcbf.controllers import make_controller
    from mjcbf.qp.solver import SolverPool
    from replay_check import replay_worlds

    t0 = time.perf_counter()
    runs = {key: mjcbf.run(scene_of(name, solver, eps))
            for key, solver, eps in (("piqp", "piqp", 0.0), ("exact", "exact", 0.0),
                                     ("nudged", "piqp", NUDGE))}
    defaults = SolverPool.__init__.__defaults__
    SolverPool.__init__.__defaults__ = (*TIGHT, *defaults[2:])   # (this worker's pools only)
    try:
        runs["tight"] = mjcbf.run(scene_of(name, "piqp"))
    finally:
        SolverPool.__init__.__defaults__ = defaults
    piqp, exact = scene_of(name, "piqp"), scene_of(name, "exact")
    rep = replay_worlds(piqp, exact, lambda w: make_controller(piqp.method, w),
                        lambda w: make_controller(exact.method, w))
    u_max = float(runs["piqp"].world.param_array("u_max").max())
    runs["perturbed"] = _perturbed_run(piqp, rep["mean"])
    out = {"scene": name, "steps": {k: r.metrics["steps"] for k, r in runs.items()},
           **{k: {m: r.metrics.get(m) for m in OUTCOME} for k, r in runs.items()},
           "gap_exact": largest_gap(runs["piqp"].trajectory, runs["exact"].trajectory),
           "gap_nudged": largest_gap(runs["piqp"].trajectory, runs["nudged"].trajectory),
           "gap_tight": largest_gap(runs["piqp"].trajectory, runs["tight"].trajectory),
           "gap_perturbed": largest_gap(runs["piqp"].trajectory,
                                        runs["perturbed"].trajectory),
           "du_max": rep["max"] / u_max, "du_p99": rep["p99"] / u_max,
           "du_mean": rep["mean"] / u_max, "replay_failures": rep["qp_failures"],
           "replay_steps": rep["steps"], "seconds": time.perf_counter() - t0}
    out["same"] = out["piqp"] == out["exact"]
    out["nudge_same"] = out["piqp"] == out["nudged"] == out["tight"]
    out["within"] = out["gap_exact"] <= out["gap_perturbed"]
    return out


def _perturbed_run(scene, size: float):
    """``mjcbf.run(scene)`` with every control input changed after each
    control step by ``size sin(1 + 2 j + 3 step)`` (input ``j``, ctrl units)."""
    import mjcbf
    from mjcbf.controllers.cbfvo.controller import CbfVoController

    real = CbfVoController._write

    def write(self, data, commands):
        real(self, data, commands)
        step = round(data.time / self.world.scene.timestep)
        data.ctrl[:] += size * np.sin(1.0 + 2.0 * np.arange(data.ctrl.shape[0]) + 3.0 * step)

    CbfVoController._write = write
    try:
        return mjcbf.run(scene)
    finally:
        CbfVoController._write = real


def _cell(o: dict) -> str:
    s = "yes" if o["success"] else "no"
    return (f"{s}, {o['collisions']}+{o['obstacle_collisions']}, {o['qp_failures']}, "
            f"{o['fallback_relaxed']}/{o['fallback_brake']}, {o['joint_resolved']}")


def write(rows: list[dict], path: Path, argv: list[str]) -> None:
    same = sum(r["same"] for r in rows)
    within = sum(r["within"] for r in rows)
    differ = [r for r in rows if not r["same"]]
    sensitive = [r for r in differ if not r["nudge_same"]]
    calm = [r for r in rows if r["nudge_same"]]
    keys = ("piqp", "exact", "tight", "nudged", "perturbed")
    sc = sum(r["piqp"]["success"] == r["exact"]["success"]
             and r["piqp"]["collisions"] == r["exact"]["collisions"]
             and r["piqp"]["obstacle_collisions"] == r["exact"]["obstacle_collisions"]
             for r in rows)
    contacts = sum(r[k]["collisions"] + r[k]["obstacle_collisions"] for r in rows for k in keys)
    same_fail = sum(r["replay_failures"][0] == r["replay_failures"][1] for r in rows)
    lines = [
        "# Whole runs of every shipped scene with either QP solver", "",
        f"Command: `{' '.join(['python scripts/solver_runs.py', *argv])}` "
        f"({code_version()}, {cpu_model()})", "",
        "Each scene runs with PIQP (the default), with the exact solver "
        "(`params.qp_solver = \"exact\"`), with PIQP at tolerances eps_abs, eps_rel = "
        f"{TIGHT[0]:g}, {TIGHT[1]:g} (the controller's: 1e-08, 1e-09) and with PIQP and "
        f"every start nudged by {NUDGE:g} m (`scripts/shake.py`'s pattern); then a "
        "same-snapshot replay "
        "(`scripts/replay_check.py`): PIQP drives, the exact solver's controller is "
        "evaluated on the identical state at every step. Outcome cells: success, "
        "MuJoCo contacts agent-agent+agent-obstacle (true geometry), QP failures, "
        "relaxed/braking fallbacks, joint QPs resolved. Gap: the largest distance "
        "between an agent's positions in that run and in the PIQP run at the times "
        "both recorded [m]. du: the replay's per-step max |u_exact - u_piqp| over "
        "the scene's largest u_max (max, 99th percentile). Perturbed: the PIQP run "
        "with every control input changed at every step by the replay's mean "
        "per-step difference (times sin(1 + 2 j + 3 step) over inputs j): the "
        "closed-loop amplification of a difference of that size; *within* where the "
        "exact run's gap is at most the perturbed run's. "
        + ", ".join(f"{k} is cut to {v:g} s" for k, v in TRUNCATE.items()) + ".", "",
        f"**Success and contacts the same with either solver: {sc} of {len(rows)} "
        f"scenes; MuJoCo contacts in all {len(rows) * len(keys)} runs of the table: "
        f"{contacts}.** On identical states (the replay) both solvers' QPs fail at as "
        f"many steps in {same_fail} of {len(rows)} scenes (column *replay failures*).", "",
        f"**Outcomes (success, contacts, QP failures, fallbacks, joint QPs) the same "
        f"with either solver: {same} of {len(rows)} scenes.** "
        + (f"Where they differ ({', '.join(r['scene'] for r in differ)}), a "
           f"rounding-level change of the PIQP run alone (tighter tolerances or the "
           f"nudge) changes its outcome in {len(sensitive)} of {len(differ)}. "
           if differ else "")
        + f"In the {len(calm)} scenes where neither rounding-level change moves the "
        f"outcome, the exact solver's outcome is the same in "
        f"{sum(r['same'] for r in calm)}. **The exact run's trajectory is within the "
        f"closed-loop amplification of its per-step difference in {within} of "
        f"{len(rows)} scenes.**", "",
        "| scene | steps PIQP / exact / tight / nudged | PIQP | exact | PIQP tight "
        "| PIQP nudged | same outcome | gap exact [m] | gap tight [m] | gap nudged [m] "
        "| gap perturbed [m] | within | du max | du p99 | du mean | replay failures "
        "PIQP / exact |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        st = r["steps"]
        lines.append(
            f"| {r['scene']} | {st['piqp']} / {st['exact']} / {st['tight']} / "
            f"{st['nudged']} | {_cell(r['piqp'])} | {_cell(r['exact'])} | "
            f"{_cell(r['tight'])} | {_cell(r['nudged'])} | "
            f"{'yes' if r['same'] else '**no**'} | {r['gap_exact']:.2e} | "
            f"{r['gap_tight']:.2e} | {r['gap_nudged']:.2e} | {r['gap_perturbed']:.2e} | "
            f"{'yes' if r['within'] else '**no**'} | {r['du_max']:.1e} | "
            f"{r['du_p99']:.1e} | {r['du_mean']:.1e} | {r['replay_failures'][0]} / "
            f"{r['replay_failures'][1]} |")
    path.write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    from stretch_check import shipped

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=None,
                    help="scene names under scenes/ (default: every shipped scene)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "solver_runs.md")
    args = ap.parse_args(argv)
    names = args.scenes or shipped()
    missing = [n for n in names if not (ROOT / "scenes" / f"{n}.toml").exists()]
    if missing:
        print(f"solver_runs: --scenes: no scene file for {', '.join(missing)}", file=sys.stderr)
        return 2
    rows = {}
    with cf.ProcessPoolExecutor(args.workers) as pool:
        for name, row in zip(names, pool.map(one, names)):
            rows[name] = row
            print(f"{name}: same outcome {row['same']} (rounding-level {row['nudge_same']}), "
                  f"gap {row['gap_exact']:.1e} m (tight {row['gap_tight']:.1e}, nudged "
                  f"{row['gap_nudged']:.1e}, perturbed {row['gap_perturbed']:.1e}), du max "
                  f"{row['du_max']:.1e} u_max, {row['seconds']:.0f} s", file=sys.stderr, flush=True)
    write([rows[n] for n in names], args.out, sys.argv[1:] if argv is None else argv)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
