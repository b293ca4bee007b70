"""Whole runs of every shipped scene with either QP solver -> results/solver_runs.md.

Issue 17 (point 2) asks that runs with PIQP (the default) and with the exact
solver (``params.qp_solver = "exact"``) have the same outcomes, and
trajectories equal to PIQP's within the closed-loop amplification. For every
scene of ``scenes/`` and ``scenes/hard/`` (the large ones cut short,
``scripts/stretch_check.py``'s :data:`TRUNCATE`) this script makes four runs:

- the scene with PIQP and with the exact solver (``mjcbf.run``; contacts are
  MuJoCo's, on the true geometry);
- two small changes of the PIQP run, to show what such a difference does
  in closed loop on its own: *accurate* PIQP, with the tolerances
  :data:`TIGHT` (the controller's PIQP stops at its default duality-gap
  tolerance, 1e-8 absolute, which on these small objectives can leave an
  answer more than 1e-5 u_max off the optimum: tests/test_piqp_accuracy.py),
  and every start nudged by
  :data:`NUDGE` m (the pattern of ``scripts/shake.py``);
- a same-snapshot replay (``scripts/replay_check.py``): PIQP drives, the
  exact solver's controller is evaluated on the identical state at every
  step, which gives the per-step input difference without the amplification;
- the closed-loop amplification of a difference of that size: the PIQP run
  with every control input changed at every step by the replay's mean
  per-step difference (times a fixed pattern ``sin(1 + 2 j + 3 step)`` over
  inputs ``j``). The exact run is *within the perturbation* where its gap
  (below) is at most this run's, and *within PIQP's own error* where it is
  at most the larger of this run's and the accurate PIQP run's (the
  default PIQP run's own error, amplified).

Where a run diverges, those largest gaps reach the scene's size whatever
the cause, so the table also has when each run leaves another (the first
time an agent is more than :data:`DEPART` apart): the exact run *leaves no
sooner* where it leaves the PIQP run no earlier than the accurate PIQP run
does, at each distance, and *stays with accurate* where it stays with the
accurate PIQP run at least as long as either stays with the default one.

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
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)
from stretch_check import TRUNCATE, scene_of, shipped  # noqa: E402  (the same scenes)

NUDGE = 1e-9
"""The start displacement of the nudged PIQP run, in [m]."""
TIGHT = {"eps_abs": 1e-10, "eps_rel": 1e-10, "eps_duality_gap_abs": 1e-10,
         "eps_duality_gap_rel": 1e-11}
"""PIQP's settings in the accurate run (the controller's: 1e-8, 1e-9, and PIQP's
default duality-gap tolerances 1e-8, 1e-9)."""
DEPART = (1e-6, 1e-4, 1e-2)
"""Distances [m] at which the time one run leaves another is taken (:func:`departure`)."""
LEAVE = (("exact", "piqp"), ("tight", "piqp"), ("exact", "tight"))
"""The pairs of runs whose departure times are taken."""
OUTCOME = ("success", "collisions", "obstacle_collisions", "qp_failures", "fallback_relaxed",
           "fallback_brake", "joint_resolved")
"""metrics.json keys compared between the runs."""


def _apart(a: dict, b: dict) -> tuple[np.ndarray, np.ndarray]:
    """The times [s] both trajectories ``a`` and ``b`` recorded, and at each
    the largest distance [m] between one agent's positions in them."""
    common, ia, ib = np.intersect1d(np.round(a["t"], 9), np.round(b["t"], 9),
                                    return_indices=True)
    return common, np.linalg.norm(a["pos"][ia] - b["pos"][ib], axis=-1).max(axis=1, initial=0.0)


def largest_gap(a: dict, b: dict) -> float:
    """The largest distance [m] between one agent's recorded positions in the
    trajectories ``a`` and ``b`` at the times both recorded."""
    common, g = _apart(a, b)
    return float(g.max()) if len(common) else float("nan")


def departure(a: dict, b: dict, d: float) -> float:
    """The first time [s] both trajectories ``a`` and ``b`` recorded at which
    an agent's positions in them are more than ``d`` [m] apart (``inf``:
    never; NaN: no common time)."""
    common, g = _apart(a, b)
    if not len(common):
        return math.nan
    hit = np.flatnonzero(g > d)
    return float(common[hit[0]]) if len(hit) else math.inf


def one(name: str) -> dict:
    """The runs and the replay of scene ``name`` (module doc) and their row."""
    import mjcbf
    from mjcbf.controllers import make_controller
    from replay_check import replay_worlds
    from shake import nudged

    t0 = time.perf_counter()
    piqp, exact = scene_of(name, "piqp"), scene_of(name, "exact")
    runs = {"piqp": mjcbf.run(piqp), "exact": mjcbf.run(exact),
            "nudged": mjcbf.run(nudged(piqp, NUDGE)), "tight": _accurate_run(piqp)}
    rep = replay_worlds(piqp, exact, lambda w: make_controller(piqp.method, w),
                        lambda w: make_controller(exact.method, w))
    u_max = float(runs["piqp"].world.param_array("u_max").max())
    runs["perturbed"] = _perturbed_run(piqp, rep["mean"])
    out = {"scene": name, "steps": {k: r.metrics["steps"] for k, r in runs.items()},
           **{k: {m: r.metrics.get(m) for m in OUTCOME} for k, r in runs.items()},
           "gap_exact": largest_gap(runs["piqp"].trajectory, runs["exact"].trajectory),
           "gap_nudged": largest_gap(runs["piqp"].trajectory, runs["nudged"].trajectory),
           "gap_tight": largest_gap(runs["piqp"].trajectory, runs["tight"].trajectory),
           "gap_exact_tight": largest_gap(runs["exact"].trajectory, runs["tight"].trajectory),
           "gap_perturbed": largest_gap(runs["piqp"].trajectory,
                                        runs["perturbed"].trajectory),
           # (when each run leaves another: the gaps above saturate at the scene's
           # size, the first time past a distance does not)
           "leave": {pair: [departure(runs[pair[0]].trajectory, runs[pair[1]].trajectory, d)
                            for d in DEPART] for pair in LEAVE},
           "du_max": rep["max"] / u_max, "du_p99": rep["p99"] / u_max,
           "du_mean": rep["mean"] / u_max, "replay_failures": rep["qp_failures"],
           "replay_steps": rep["steps"], "seconds": time.perf_counter() - t0}
    out["same"] = out["piqp"] == out["exact"]
    out["small_same"] = out["piqp"] == out["nudged"] == out["tight"]
    out["within"] = out["gap_exact"] <= out["gap_perturbed"]
    out["within_own"] = out["gap_exact"] <= max(out["gap_perturbed"], out["gap_tight"])
    lv = out["leave"]
    # The exact run leaves the PIQP run no sooner than the accurate PIQP run
    # does (at every distance of DEPART), and stays with the accurate run at
    # least as long as either stays with the default one.
    out["leaves_late"] = all(e >= t for e, t in zip(lv[("exact", "piqp")], lv[("tight", "piqp")]))
    out["stays_accurate"] = all(et >= max(e, t) for et, e, t in zip(
        lv[("exact", "tight")], lv[("exact", "piqp")], lv[("tight", "piqp")]))
    return out


def _accurate_run(scene):
    """``mjcbf.run(scene)`` with PIQP's settings :data:`TIGHT` (this process's
    solver pools, for this run only)."""
    import mjcbf
    from mjcbf.qp.solver import SolverPool

    real_new = SolverPool._new

    def accurate(self):
        solver = real_new(self)
        for key, value in TIGHT.items():
            setattr(solver.settings, key, value)
        return solver

    SolverPool._new = accurate
    try:
        return mjcbf.run(scene)
    finally:
        SolverPool._new = real_new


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


def _times(ts: list[float]) -> str:
    return " / ".join("never" if math.isinf(t) else f"{t:.2f}" for t in ts)


def _cell(o: dict) -> str:
    s = "yes" if o["success"] else "no"
    return (f"{s}, {o['collisions']}+{o['obstacle_collisions']}, {o['qp_failures']}, "
            f"{o['fallback_relaxed']}/{o['fallback_brake']}, {o['joint_resolved']}")


def write(rows: list[dict], path: Path, argv: list[str]) -> None:
    same = sum(r["same"] for r in rows)
    within = sum(r["within"] for r in rows)
    within_own = sum(r["within_own"] for r in rows)
    closer = sum(r["gap_exact_tight"] < r["gap_exact"] for r in rows)
    differ = [r for r in rows if not r["same"]]
    sensitive = [r for r in differ if not r["small_same"]]
    calm = [r for r in rows if r["small_same"]]
    keys = ("piqp", "exact", "tight", "nudged", "perturbed")
    sc = sum(r["piqp"]["success"] == r["exact"]["success"]
             and r["piqp"]["collisions"] == r["exact"]["collisions"]
             and r["piqp"]["obstacle_collisions"] == r["exact"]["obstacle_collisions"]
             for r in rows)
    contacts = sum(r[k]["collisions"] + r[k]["obstacle_collisions"] for r in rows for k in keys)
    same_fail = sum(r["replay_failures"][0] == r["replay_failures"][1] for r in rows)
    late = sum(r["leaves_late"] for r in rows)
    stays = sum(r["stays_accurate"] for r in rows)
    tied = sum(r["leave"][("exact", "piqp")] == r["leave"][("tight", "piqp")] for r in rows)
    dists = " / ".join(f"{d:g}" for d in DEPART)
    per = " / ".join(str(sum(r["leave"][("exact", "piqp")][i] >= r["leave"][("tight", "piqp")][i]
                             for r in rows)) for i in range(len(DEPART)))
    lines = [
        "# Whole runs of every shipped scene with either QP solver", "",
        f"Command: `{command_line(__file__, argv)}` "
        f"({code_version()}, {cpu_model()})", "",
        "Each scene runs with PIQP (the default), with the exact solver "
        "(`params.qp_solver = \"exact\"`), with *accurate* PIQP ("
        + ", ".join(f"{k} {v:g}" for k, v in TIGHT.items())
        + "; the controller's: eps_abs 1e-08, eps_rel 1e-09 and PIQP's default "
        "duality-gap tolerances 1e-08, 1e-09) and with PIQP and "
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
        "exact run's gap is at most the perturbed run's, *within own* where it is at "
        "most the larger of the perturbed and the accurate run's (the default PIQP "
        "run's own error, amplified). Gap exact-accurate: between the exact and the "
        "accurate PIQP run. "
        + ", ".join(f"{k} is cut to {v:g} s" for k, v in TRUNCATE.items()) + ".", "",
        f"**Success and contacts the same with either solver: {sc} of {len(rows)} "
        f"scenes; MuJoCo contacts in all {len(rows) * len(keys)} runs of the table: "
        f"{contacts}.** On identical states (the replay) both solvers' QPs fail at as "
        f"many steps in {same_fail} of {len(rows)} scenes (column *replay failures*).", "",
        f"**Outcomes (success, contacts, QP failures, fallbacks, joint QPs) the same "
        f"with either solver: {same} of {len(rows)} scenes.** "
        + (f"Where they differ ({', '.join(r['scene'] for r in differ)}), a "
           f"small change of the PIQP run alone (accurate PIQP or the nudge) changes "
           f"its outcome in {len(sensitive)} of {len(differ)}. "
           if differ else "")
        + f"In the {len(calm)} scenes where neither small change moves the "
        f"outcome, the exact solver's outcome is the same in "
        f"{sum(r['same'] for r in calm)}. **The exact run's gap from the PIQP run is "
        f"within the perturbed run's in {within} of {len(rows)} scenes, and within the "
        f"default PIQP run's own error (the larger of the perturbed and the accurate "
        f"PIQP run's gap) in {within_own} of {len(rows)}.** The exact run is closer to "
        f"the accurate PIQP run than to the default one in {closer} of {len(rows)}.", "",
        f"Those gaps are the largest over a run, and where a run diverges they reach the "
        f"scene's size whatever the cause. *Leaves*: the first time an agent is more than "
        f"{dists} m from its position in the other run (never: not in the run). **The "
        f"exact run leaves the PIQP run no sooner than the accurate PIQP run does, at each "
        f"distance, in {late} of {len(rows)} scenes** (at the same recorded times in {tied}; "
        f"no sooner at {dists} m alone in {per}): "
        f"its departure from PIQP is the one the default PIQP run's own error makes. **It "
        f"stays with the accurate PIQP run at least as long as either stays with the "
        f"default one in {stays} of {len(rows)}.**", "",
        "| scene | steps PIQP / exact / accurate / nudged | PIQP | exact | PIQP accurate "
        "| PIQP nudged | same outcome | gap exact [m] | gap accurate [m] | gap nudged [m] "
        "| gap perturbed [m] | within | within own | gap exact-accurate [m] | du max "
        "| du p99 | du mean | replay failures PIQP / exact "
        f"| exact leaves PIQP [s] ({dists} m) | accurate leaves PIQP [s] | exact leaves "
        "accurate [s] | leaves no sooner | stays with accurate |",
        "|" + "---|" * 23,
    ]
    for r in rows:
        st = r["steps"]
        lines.append(
            f"| {r['scene']} | {st['piqp']} / {st['exact']} / {st['tight']} / "
            f"{st['nudged']} | {_cell(r['piqp'])} | {_cell(r['exact'])} | "
            f"{_cell(r['tight'])} | {_cell(r['nudged'])} | "
            f"{'yes' if r['same'] else '**no**'} | {r['gap_exact']:.2e} | "
            f"{r['gap_tight']:.2e} | {r['gap_nudged']:.2e} | {r['gap_perturbed']:.2e} | "
            f"{'yes' if r['within'] else '**no**'} | "
            f"{'yes' if r['within_own'] else '**no**'} | {r['gap_exact_tight']:.2e} | "
            f"{r['du_max']:.1e} | "
            f"{r['du_p99']:.1e} | {r['du_mean']:.1e} | {r['replay_failures'][0]} / "
            f"{r['replay_failures'][1]} | "
            + " | ".join(_times(r["leave"][pair]) for pair in LEAVE)
            + f" | {'yes' if r['leaves_late'] else '**no**'} | "
            f"{'yes' if r['stays_accurate'] else '**no**'} |")
    write_atomic(path, "\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=None,
                    help="scene names under scenes/ (default: every shipped scene)")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "solver_runs.md",
                    help="the report to write [results/solver_runs.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    names = args.scenes or shipped()
    missing = [n for n in names if not (ROOT / "scenes" / f"{n}.toml").exists()]
    if missing:
        print(f"solver_runs: --scenes: no scene file for {', '.join(missing)}", file=sys.stderr)
        return 2
    if args.workers < 1:
        print(f"solver_runs: --workers: must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    from mjcbf.experiments import run_tasks

    def report(i, row):
        print(f"{names[i]}: same outcome {row['same']} (small changes {row['small_same']}), "
              f"gap {row['gap_exact']:.1e} m (accurate {row['gap_tight']:.1e}, nudged "
              f"{row['gap_nudged']:.1e}, perturbed {row['gap_perturbed']:.1e}), du max "
              f"{row['du_max']:.1e} u_max, leaves PIQP no sooner than accurate PIQP "
              f"{row['leaves_late']}, {row['seconds']:.0f} s", file=sys.stderr, flush=True)

    # (run_tasks, not a bare process pool: Ctrl-C stops the workers instead of hanging)
    rows = run_tasks(one, [(n,) for n in names], workers=args.workers, name="solver_runs",
                     labels=names, on_result=report)
    write(rows, args.out, sys.argv[1:] if argv is None else argv)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main, errors=True)
