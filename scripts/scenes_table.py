"""Scene library x methods x seeds -> results/scenes.md.

Every library scene (scenes/doorway.toml, corridor, pillars, crossing4, overtake,
passive_cross, and the single-file stress case doorway_narrow) is run with each method for ``--seeds`` seeds. The library scenes
list their agents explicitly, so a seed changes nothing by itself; seed ``s``
therefore jitters every start position by N(0, ``--jitter``^2) per axis, drawn
from ``numpy.random.default_rng(s)`` (goals unchanged), and sets the scene seed
(which seeds the sampling baselines and the deadlock option). Contacts are
MuJoCo's (ContactMonitor); ``deadlock`` is the speed-based metric of
mjcbf.sim.metrics (some controlled agent slower than 0.05 m/s for 5 s outside its
goal); ``stalled`` the progress-based detector of mjcbf.sim.stall.

Methods: ``cbfvo``, ``cbfvo+deadlock`` (the ``[deadlock]`` option on, defaults),
and the baselines ``rvo`` and ``orca`` when registered.

Usage::

    python scripts/scenes_table.py --seeds 10 --jobs 2 --out results/scenes.md
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from _args import command_line, positive_float, positive_int  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("doorway", "corridor", "pillars", "crossing4", "overtake", "passive_cross",
           "doorway_narrow")
METHODS = ("cbfvo", "cbfvo+deadlock", "rvo", "orca")
SUFFIXES = ("deadlock",)
"""The one method suffix: ``+deadlock`` turns the ``[deadlock]`` option on."""


def name_list(valid: tuple[str, ...], what: str):
    """An argparse type: a comma-separated list of names out of ``valid``
    (spaces around the names stripped, empty entries and repeats dropped)."""
    def parse(text: str) -> list[str]:
        names = list(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
        if not names:
            raise argparse.ArgumentTypeError(f"no {what} given (valid: {', '.join(valid)})")
        for x in names:
            suffix = x.partition("+")[2]
            if what == "method" and suffix and suffix not in SUFFIXES:
                raise argparse.ArgumentTypeError(
                    f"{x!r}: unknown suffix '+{suffix}' (the only one is "
                    f"{', '.join('+' + s for s in SUFFIXES)}; valid: {', '.join(valid)})")
            if x not in valid:
                raise argparse.ArgumentTypeError(
                    f"unknown {what} {x!r} (valid: {', '.join(valid)})")
        return names
    return parse


def jittered(scene, seed: int, std: float):
    """The scene with start positions jittered by N(0, std^2), seeded."""
    from mjcbf.scenefile import with_agents

    if std <= 0:
        return scene
    rng = np.random.default_rng(seed)
    agents = [replace(a, position=(a.position[0] + float(rng.normal(0, std)),
                                   a.position[1] + float(rng.normal(0, std))))
              for a in scene.agents]
    return with_agents(scene, agents)


def scene_of(name: str, method: str, seed: int, duration, sets):
    """The library scene ``name`` set up for ``method`` (``+deadlock``: the
    option on), ``sets`` and ``duration`` (``None``: the scene's own)."""
    from mjcbf.scenefile import load_scene

    overrides = ["deadlock.enabled=true"] if method.endswith("+deadlock") else []
    overrides += list(sets)
    if duration is not None:
        overrides.append(f"duration={duration}")
    return load_scene(ROOT / "scenes" / f"{name}.toml", overrides=overrides, seed=seed,
                      method=method.split("+")[0])


def check_scenes(names, methods, sets, duration) -> None:
    """Exit 2 with one line, before any run, if a scene does not load with
    ``--set`` and ``--duration`` (e.g. a duration shorter than a timestep)."""
    from mjcbf.errors import MjcbfError

    flags = "/".join(f for f, v in (("--set", sets), ("--duration", duration)) if v)
    for name in names:
        for method in methods:
            try:
                scene_of(name, method, 0, duration, sets)
            except MjcbfError as exc:
                said = f"{flags}: {exc}" if flags and flags not in str(exc) else str(exc)
                print(f"{Path(sys.argv[0]).name}: {said}", file=sys.stderr)
                sys.exit(2)


def one(job):
    """Run one (scene, method, seed); returns a row of metrics."""
    name, method, seed, jitter, duration, sets = job
    from mjcbf.sim import run

    scene = scene_of(name, method, seed, duration, sets)
    scene = jittered(scene, seed, jitter)
    t0 = time.perf_counter()
    try:
        m = run(scene).metrics
    except Exception as exc:  # a broken baseline must not hide the other cells
        return {"scene": name, "method": method, "seed": seed,
                "error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:120]}"}
    return {"scene": name, "method": method, "seed": seed, "success": m["success"],
            "episode_time": m["episode_time"], "collisions": m["collisions"],
            "obstacle_collisions": m["obstacle_collisions"],
            "min_clearance": m["min_clearance"], "min_obstacle_clearance":
                m["min_obstacle_clearance"], "deadlock": bool(m.get("deadlock", False)),
            "stalled_at_end": m["stalled_at_end"], "qp_failures": m["qp_failures"],
            "qp_conflicts": m.get("qp_conflicts", 0), "fallback_relaxed": m["fallback_relaxed"],
            "joint_resolved": m.get("joint_resolved", 0), "joint_failed": m.get("joint_failed", 0),
            "joint_infeasible": m.get("joint_infeasible", 0),
            "min_h_c": m["min_h_c"], "wall": time.perf_counter() - t0}


def fmt(x, nd=2):
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def table(rows, seeds: int) -> str:
    lines = ["| scene | method | success | agent-agent contacts (runs) | agent-obstacle contacts "
             "(runs) | episode time [s] mean (max) | deadlock runs (speed) | runs ending "
             "with stalled agents (agents) | QP failures (certified conflicts) / solved jointly / "
             "relaxed fallbacks (of the failed joint QPs, certified infeasible) | min h_c [m] | min clearance agent / obstacle [m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in LIBRARY:
        for method in METHODS:
            rs = [r for r in rows if r["scene"] == name and r["method"] == method]
            errors = [r for r in rs if "error" in r]
            if errors:
                lines.append(f"| {name} | {method} | error in {len(errors)}/{len(rs)} runs: "
                             f"`{errors[0]['error']}` | | | | | | | | |")
            rs = [r for r in rs if "error" not in r]
            if not rs:
                continue
            ok = [r for r in rs if r["success"]]
            cc = sum(r["collisions"] for r in rs)
            cr = sum(r["collisions"] > 0 for r in rs)
            oc = sum(r["obstacle_collisions"] for r in rs)
            orr = sum(r["obstacle_collisions"] > 0 for r in rs)
            times = [r["episode_time"] for r in ok]
            et = f"{np.mean(times):.1f} ({np.max(times):.1f})" if times else "–"
            dl = sum(r["deadlock"] for r in rs)
            mc = min((r["min_clearance"] for r in rs if r["min_clearance"] is not None),
                     default=None)
            mo = min((r["min_obstacle_clearance"] for r in rs
                      if r["min_obstacle_clearance"] is not None), default=None)
            st_runs = sum(r["stalled_at_end"] > 0 for r in rs)
            st_agents = sum(r["stalled_at_end"] for r in rs)
            qf = sum(r["qp_failures"] for r in rs)
            qc = sum(r["qp_conflicts"] for r in rs)
            fr = sum(r["fallback_relaxed"] for r in rs)
            hc = min((r["min_h_c"] for r in rs if r["min_h_c"] is not None), default=None)
            jr = sum(r["joint_resolved"] for r in rs)
            jf = sum(r["joint_failed"] for r in rs)
            ji = sum(r["joint_infeasible"] for r in rs)
            qp = (f"{qf} ({qc}) / {jr} / {fr}" + (f" ({ji} of {jf})" if jf else "")
                  if method.startswith("cbfvo") else "–")
            lines.append(f"| {name} | {method} | {len(ok)}/{len(rs)} | {cc} ({cr}) | {oc} ({orr})"
                         f" | {et} | {dl}/{len(rs)} | {st_runs}/{len(rs)} ({st_agents}) | {qp}"
                         f" | {fmt(hc, 3) if method.startswith('cbfvo') else '–'}"
                         f" | {fmt(mc, 3)} / {fmt(mo, 3)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=10,
                    help="seeds 0..N-1 per cell [%(default)s]")
    ap.add_argument("--jobs", type=positive_int, default=2, help="worker processes [%(default)s]")
    ap.add_argument("--jitter", type=float, default=0.05, help="start jitter std, in [m]")
    ap.add_argument("--duration", type=positive_float, default=None, metavar="SECONDS",
                    help="set every scene's duration (the episode's time limit) to SECONDS > 0, "
                         "replacing the scene file's value, shorter or longer, and any --set "
                         "duration=... [each scene's own]")
    ap.add_argument("--scenes", type=name_list(LIBRARY, "scene"), default=",".join(LIBRARY),
                    help="comma-separated library scenes, out of %(default)s [all]")
    ap.add_argument("--methods", type=name_list(METHODS, "method"), default=",".join(METHODS),
                    help="comma-separated methods, out of %(default)s (baselines not "
                         "registered are skipped and listed in the report) [all]")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scene override for every run (repeatable), e.g. params.pin_range=2")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "scenes.md",
                    help="the report to write [results/scenes.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    from mjcbf.controllers import method_names

    known = set(method_names())
    methods = [m for m in args.methods if m.split("+")[0] in known]
    missing = [m for m in args.methods if m.split("+")[0] not in known]
    check_scenes(args.scenes, methods, args.set, args.duration)
    jobs = [(s, m, seed, args.jitter, args.duration, tuple(args.set))
            for s in args.scenes
            for m in methods for seed in range(args.seeds)]
    from mjcbf.experiments import run_tasks

    t0 = time.perf_counter()
    rows = run_tasks(one, [(job,) for job in jobs], workers=max(1, args.jobs), progress=True,
                     name="scenes_table", labels=[f"{s} {m} seed {k}" for s, m, k, *_ in jobs])
    wall = time.perf_counter() - t0
    cmd = command_line(__file__, argv)
    text = ["# Scene library: success, contacts, episode time, deadlocks",
            "", f"Command: `{cmd.strip()}`", "",
            f"{args.seeds} seeds per cell; seed s jitters every start by N(0, {args.jitter}^2) m "
            "per axis (`default_rng(s)`). Contacts: MuJoCo contact onsets "
            "(ContactMonitor), agent-agent and agent-obstacle counted separately; "
            "'(runs)' = runs with at least one. Episode time over successful runs. "
            "Deadlock (speed): some controlled agent slower than 0.05 m/s for 5 s outside its "
            "goal (mjcbf.sim.metrics; blind to agents chattering at exactly u_max dt). "
            "Stalled: the progress-based detector (mjcbf.sim.stall): agents outside their "
            "goal without net progress over its window when the run ended. QP failures: "
            "exact QPs without a solution, in brackets those certified infeasible while "
            "every pair of the agent had h_c >= 0 (qp_conflicts); solved jointly: answered by "
            "one QP over the agent and its controlled neighbours (params.joint_conflicts, "
            "the default); where that QP has no solution the fallback acts, and in brackets "
            "are the failed joint QPs' agents whose rows a Farkas certificate shows admit no "
            "input of the members' polygons (mjcbf.qp.farkas); min h_c over all runs "
            "(CBF-VO rows only). Clearances on true geometry (negative = overlap)."
            + (f" Every run with {', '.join(f'`{x}`' for x in args.set)}." if args.set else ""),
            "",
            table(rows, args.seeds), "",
            f"Total wall time {wall:.0f} s with {args.jobs} worker(s) on a shared 2-core "
            f"machine."]
    if missing:
        text += ["", f"Not run (method not registered): {', '.join(missing)}."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, "\n".join(text) + "\n")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("scenes_table.py: interrupted")
