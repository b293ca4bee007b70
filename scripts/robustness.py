"""Robustness sweep: how much noise, delay, disturbance and model error each
method tolerates before its first MuJoCo contact.

For every method (CBF-VO, and RVO and ORCA when registered), scene (the
12-agent circle swap and a 20-agent random scene) and perturbation of
:mod:`mjcbf.sim.perturbation`, runs increasing levels over several seeds and
records collisions (MuJoCo contact onsets, agent-agent plus agent-obstacle),
min clearance, success and QP failures. The seed changes the circle's start
noise and the random scene's layout, and seeds the perturbation.

Writes ``results/robustness.md`` (tables, with the largest level tested with
zero contacts over all seeds), ``results/robustness.png`` (collisions vs level
per method) and the raw rows ``results/robustness.json``.

Usage::

    python scripts/robustness.py                     # the documented sweep
    python scripts/robustness.py --seeds 2 --methods cbfvo --out-dir /tmp/rob
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from _args import command_line, positive_int, read_json  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)
from _provenance import code_version  # scripts/_provenance.py

ROOT = Path(__file__).resolve().parents[1]
VERSION = ["unknown"]
"""Code version of the run, set by main() when it starts."""

LEVELS: dict[str, list[float]] = {
    "position_noise": [0.0, 0.05, 0.1, 0.2],            # m
    "velocity_noise": [0.0, 0.1, 0.2, 0.5],             # m/s
    "delay_steps": [0, 2, 4, 8],                        # steps of 0.05 s
    "disturbance_force": [0.0, 0.25, 0.5, 1.0],         # N (agent mass 1 kg, u_max 1 m/s^2)
    "mass_scale": [1.0, 1.3, 2.0, 4.0],                 # true / nominal mass
}
UNITS = {"position_noise": "m", "velocity_noise": "m/s", "delay_steps": "steps",
         "disturbance_force": "N", "mass_scale": "x"}
SCENES = ("circle12", "random20")


def scene_doc(name: str, seed: int) -> dict:
    """The document of a sweep scene for one seed."""
    from mjcbf.formations.random import random_scene_document
    from mjcbf.scenefile import read_document

    if name == "circle12":
        doc = read_document(ROOT / "scenes" / "circle12.toml")
        doc["seed"] = seed
        return doc
    return random_scene_document(seed, 20, duration=60.0, name="random20")


def run_task(task: tuple[str, str, str, float, int]) -> dict:
    """One run: (method, scene, perturbation, level, seed) -> metrics row."""
    import mjcbf  # noqa: F401  (registers every method and table)
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    method, scene_name, pert, level, seed = task
    doc = scene_doc(scene_name, seed)
    baseline = level == LEVELS[pert][0]
    if not baseline:
        doc["perturbation"] = {pert: int(level) if pert == "delay_steps" else float(level)}
    row = {"method": method, "scene": scene_name, "perturbation": pert, "level": level,
           "seed": seed}
    t0 = time.perf_counter()
    try:
        m = run(load_scene(doc, method=method)).metrics
        row.update(collisions=m["collisions"] + m["obstacle_collisions"],
                   min_clearance=m["min_clearance"], success=m["success"],
                   qp_failures=m["qp_failures"], min_h_c=m["min_h_c"], error=None)
    except Exception as exc:  # recorded, the sweep goes on
        row.update(collisions=None, min_clearance=None, success=False, qp_failures=None,
                   min_h_c=None, error=f"{exc.__class__.__name__}: {exc}")
    row["wall_s"] = time.perf_counter() - t0
    return row


def tasks_for(methods: list[str], seeds: dict[str, int], levels: dict[str, dict[str, list]],
              scenes: dict[str, tuple[str, ...]] | None = None) -> list[tuple]:
    """All runs; each baseline (level 0) once per method, scene and seed."""
    out = []
    for method in methods:
        for scene in (scenes or {}).get(method, SCENES):
            for seed in range(seeds[method]):
                out.append((method, scene, "position_noise", LEVELS["position_noise"][0], seed))
                for pert, lv in levels[method].items():
                    # (the baseline, each perturbation's first level, is the run above)
                    for level in lv:
                        if level != LEVELS[pert][0]:
                            out.append((method, scene, pert, level, seed))
    return out


def aggregate(rows: list[dict]) -> dict:
    """(method, scene, perturbation, level) -> summary over seeds; baselines shared."""
    base = {}
    for r in rows:
        if r["level"] == LEVELS[r["perturbation"]][0]:
            base.setdefault((r["method"], r["scene"]), []).append(r)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["level"] != LEVELS[r["perturbation"]][0]:
            groups.setdefault((r["method"], r["scene"], r["perturbation"], r["level"]),
                              []).append(r)
    methods = sorted({r["method"] for r in rows})
    for (method, scene), rs in base.items():
        for pert in LEVELS:
            if any(k[0] == method and k[2] == pert for k in groups):
                groups[(method, scene, pert, LEVELS[pert][0])] = rs
    out = {}
    for key, rs in groups.items():
        ok = [r for r in rs if r["error"] is None]
        clear = [r["min_clearance"] for r in ok if r["min_clearance"] is not None]
        out[key] = {"runs": len(rs), "errors": len(rs) - len(ok),
                    "contacts": sum(r["collisions"] for r in ok),
                    "runs_with_contact": sum(1 for r in ok if r["collisions"]),
                    "min_clearance": min(clear) if clear else None,
                    "success": sum(1 for r in ok if r["success"]),
                    "qp_failures": sum(r["qp_failures"] or 0 for r in ok)}
    out["_methods"] = methods
    return out


def tolerated(agg: dict, method: str, pert: str, scenes=SCENES) -> tuple[str, str]:
    """(largest level with zero contacts at it and every lower level, first level with one)."""
    levels = sorted({k[3] for k in agg if k != "_methods" and k[0] == method and k[2] == pert
                     and k[1] in scenes})
    best, first = None, None
    for lv in levels:
        c = sum(agg[(method, s, pert, lv)]["contacts"] for s in scenes
                if (method, s, pert, lv) in agg)
        if c == 0 and first is None:
            best = lv
        elif c > 0 and first is None:
            first = lv
    if not levels:
        return "not run", "not run"
    fmt = (lambda x: "none" if x is None else f"{x:g} {UNITS[pert]}")
    return fmt(best), fmt(first)


def write_markdown(rows: list[dict], agg: dict, seeds: dict[str, int], command: str,
                   wall: float, path: Path) -> None:
    methods = agg["_methods"]
    lines = ["# Robustness of CBF-VO and the compared methods to perturbations", "",
             f"Command: `{command}`", "",
             f"Measured on a shared 2-core machine (other jobs running); wall time {wall:.0f} s, "
             f"{len(rows)} runs. Code: {VERSION[0]}. Seeds per method: "
             + ", ".join(f"{m} {seeds[m]}" for m in methods) + ". Scenes: `circle12` "
             "(scenes/circle12.toml, the seed changes the 5 mm start noise) and `random20` "
             "(`random_scene_document(seed, 20)`: 20 agents, radii 0.3-0.7 m, a new layout "
             "per seed). Collisions are MuJoCo contact onsets on the true geometry, summed "
             "over seeds. Every run lasts until all agents are at their goals or 60 s."
             + (" RVO (about 10-20x slower per run here) ran fewer seeds, levels and scenes: "
                "see the tables; its \"zero contacts up to\" is therefore coarse."
                if "rvo" in methods else ""), "",
             "## Largest level tested with zero contacts (over all seeds, both scenes)", "",
             "A level counts only if it and every lower level had no contact; \"first "
             "contact\" is the lowest level with one.", "",
             "| perturbation | " + " | ".join(f"{m}: zero contacts up to / first contact at"
                                             for m in methods) + " |",
             "|---|" + "---|" * len(methods)]
    for pert in LEVELS:
        cells = []
        for m in methods:
            best, first = tolerated(agg, m, pert)
            cells.append(f"{best} / {first}")
        lines.append(f"| {pert} | " + " | ".join(cells) + " |")
    lines += ["", "Per scene:", "",
              "| perturbation | scene | " + " | ".join(methods) + " |",
              "|---|---|" + "---|" * len(methods)]
    for pert in LEVELS:
        for s in SCENES:
            cells = []
            for m in methods:
                best, first = tolerated(agg, m, pert, (s,))
                cells.append(f"{best} / {first}")
            lines.append(f"| {pert} | {s} | " + " | ".join(cells) + " |")
    lines += ["", "## All levels", "",
              "contacts (runs with a contact) / worst min clearance [m] / reached goals / QP "
              "failures, over the seeds.", ""]
    for pert in LEVELS:
        lines += [f"### {pert} [{UNITS[pert]}]", "",
                  "| method | scene | " + " | ".join(f"{lv:g}" for lv in LEVELS[pert]) + " |",
                  "|---|---|" + "---|" * len(LEVELS[pert])]
        for m in methods:
            for s in SCENES:
                cells = []
                for lv in LEVELS[pert]:
                    a = agg.get((m, s, pert, lv))
                    if a is None:
                        cells.append("-")
                        continue
                    mc = "n/a" if a["min_clearance"] is None else f"{a['min_clearance']:.3f}"
                    err = f" ({a['errors']} errors)" if a["errors"] else ""
                    cells.append(f"{a['contacts']} ({a['runs_with_contact']}) / {mc} / "
                                 f"{a['success']}/{a['runs']} / {a['qp_failures']}{err}")
                lines.append(f"| {m} | {s} | " + " | ".join(cells) + " |")
        lines.append("")
    errors = [r for r in rows if r["error"]]
    if errors:
        lines += ["## Errors", ""] + [f"- {r['method']} {r['scene']} {r['perturbation']}="
                                      f"{r['level']} seed {r['seed']}: {r['error']}"
                                      for r in errors] + [""]
    lines += ["![collisions vs level](robustness.png)", ""]
    write_atomic(path, "\n".join(lines))


def plot(agg: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = agg["_methods"]
    fig, axes = plt.subplots(len(SCENES), len(LEVELS), figsize=(3.2 * len(LEVELS), 5.6),
                             squeeze=False)
    for r, s in enumerate(SCENES):
        for c, pert in enumerate(LEVELS):
            ax = axes[r][c]
            for k, m in enumerate(methods):
                pts = [(lv, agg[(m, s, pert, lv)]["contacts"]) for lv in LEVELS[pert]
                       if (m, s, pert, lv) in agg]
                if pts:
                    # Distinct markers and sizes: lines that coincide at zero stay visible.
                    ax.plot(*zip(*pts), marker="os^D"[k % 4], markersize=8 - 2 * k,
                            linewidth=2.2 - 0.5 * k, label=m, alpha=0.85)
            ax.set_title(f"{s}: {pert}", fontsize=9)
            ax.set_xlabel(f"level [{UNITS[pert]}]", fontsize=8)
            if c == 0:
                ax.set_ylabel("collisions (sum over seeds)", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    from mjcbf.rundir import write_file

    write_file(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)



PARTIAL = "robustness.partial.json"
"""The rows of a sweep under way (every 25 runs, and at Ctrl-C): never the
finished ``robustness.json``, which a stopped sweep must not replace."""


def _save(out: Path, rows: list[dict], wall: float, command: str, seeds: dict, planned: int,
          name: str = PARTIAL) -> None:
    """Raw rows so far into ``out / name`` (sorted: the same sweep gives the
    same file whatever order its workers finish in)."""
    rows = sorted(rows, key=lambda r: (r["method"], r["scene"], r["perturbation"], r["level"],
                                       r["seed"]))
    doc = {"command": command, "version": VERSION[0], "seeds": seeds, "wall_s": wall,
           "planned": planned, "partial": len(rows) < planned, "rows": rows}
    write_atomic(out / name, json.dumps(doc, indent=1) + "\n")


def main(argv=None) -> int:
    import mjcbf  # noqa: F401
    from mjcbf.controllers import method_names

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--methods", default="cbfvo,rvo,orca",
                    help="comma-separated; unregistered ones are skipped")
    ap.add_argument("--seeds", type=positive_int, default=10, help="seeds per level (CBF-VO, ORCA)")
    ap.add_argument("--rvo-seeds", type=positive_int, default=2,
                    help="seeds for RVO (about 10-20x slower per run than CBF-VO here)")
    ap.add_argument("--rvo-levels", default="0,3",
                    help="indices into each perturbation's levels that RVO runs")
    ap.add_argument("--rvo-scenes", default="circle12",
                    help="comma-separated scenes that RVO runs")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--out-dir", type=Path, default=ROOT / "results",
                    help="directory for robustness.md, .png and .json [results]")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="write the report from the rows saved by an earlier sweep")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    outputs = ("robustness.md", "robustness.png") + (
        () if args.from_json else ("robustness.json", PARTIAL))
    check_outputs({f"--out-dir ({name})": args.out_dir / name for name in outputs},
                  overwrite=args.overwrite)
    saved = None if args.from_json is None else read_json(
        args.from_json, "--from-json", ("rows", "wall_s", "command", "version", "seeds"))
    command = command_line(__file__, argv)
    methods = [m for m in args.methods.split(",") if m in method_names()]
    seeds = {m: (args.rvo_seeds if m == "rvo" else args.seeds) for m in methods}
    try:
        idx = [int(i) for i in args.rvo_levels.split(",")]
    except ValueError:
        ap.error(f"--rvo-levels: comma-separated integers, got {args.rvo_levels!r}")
    top = min(len(lv) for lv in LEVELS.values()) - 1
    if any(not 0 <= i <= top for i in idx):
        ap.error(f"--rvo-levels: indices must be in 0..{top}, got {args.rvo_levels!r}")
    levels = {m: ({p: [lv[i] for i in idx if i < len(lv)] for p, lv in LEVELS.items()}
                  if m == "rvo" else dict(LEVELS)) for m in methods}
    scenes = {"rvo": tuple(args.rvo_scenes.split(","))}
    tasks = tasks_for(methods, seeds, levels, scenes)
    # Slow methods first so the two workers finish together.
    tasks.sort(key=lambda t: t[0] != "rvo")
    VERSION[0] = code_version()
    t0 = time.perf_counter()
    rows = []
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    if saved is not None:
        # Re-write the report from the raw rows of an earlier (possibly partial) sweep.
        rows, wall, command = saved["rows"], saved["wall_s"], saved["command"]
        VERSION[0], seeds = saved["version"], saved["seeds"]
        if saved.get("partial"):
            command += f"` (stopped after {len(rows)} of {saved['planned']} runs; report " \
                       f"from `--from-json`)`"
    else:
        from mjcbf.experiments import run_tasks

        rows = []

        def collect(_index: int, row: dict) -> None:
            rows.append(row)
            if len(rows) % 25 == 0:
                print(f"{len(rows)}/{len(tasks)} runs, {time.perf_counter() - t0:.0f} s",
                      file=sys.stderr, flush=True)
                _save(out, rows, time.perf_counter() - t0, command, seeds, len(tasks))

        try:
            run_tasks(run_task, [(t,) for t in tasks], workers=args.workers,
                      name="robustness", on_result=collect)
        except KeyboardInterrupt:
            _save(out, rows, time.perf_counter() - t0, command, seeds, len(tasks))
            print(f"robustness: interrupted; the {len(rows)} finished runs are in "
                  f"{out / PARTIAL} (--from-json writes their report)", file=sys.stderr)
            raise
        wall = time.perf_counter() - t0
        _save(out, rows, wall, command, seeds, len(tasks), name="robustness.json")
        (out / PARTIAL).unlink(missing_ok=True)
    rows.sort(key=lambda r: (r["method"], r["scene"], r["perturbation"], r["level"], r["seed"]))
    agg = aggregate(rows)
    write_markdown(rows, agg, seeds, command, wall, out / "robustness.md")
    plot(agg, out / "robustness.png")
    print((out / "robustness.md").read_text())
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main, interrupted=None)   # (main said where the rows so far are)
