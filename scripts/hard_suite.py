#!/usr/bin/env python
"""The hard scene suite (issue 14, point 4) x four methods x seeds -> results/hard.md.

Rows (:func:`rows`): the scenes of ``scenes/hard/`` plus the shipped
``doorway`` and ``doorway_narrow`` (referenced, not copied); the two packed
circles run in both Table II settings (``code``: the scene as written, the
authors' dt 0.05 s and alpha_vo 100; ``paper``: the paper's Table I overrides
from mjcbf/experiments/paper_table2.json, as scripts/reproduce_table.py).

Methods: a base method (``cbfvo``, ``rvo``, ``orca``) and options joined by
``+`` (:data:`OPTIONS`): ``+deadlock`` (``--set deadlock.enabled=true``: the
symmetry breaker with yielding, the default scheme), ``+noyield``
(``deadlock.yield_distance=0``: the breaker alone) and ``+nojoint``
(``params.joint_conflicts=false``: failed QPs go to the fallback alone),
``+ymove`` (``deadlock.yield_moving=true``: blocked agents that block each
other give way by index too), ``+progress`` (``deadlock.trigger=progress``:
the breaker fires on too little progress toward the goal instead of too
little speed), ``+peragent`` (``params.conflict_fallback="agent"``: where a
joint QP fails, each failed agent's own relaxed QP, the previous default). A
method that cannot drive a row's vehicles (the sampling methods and ORCA need
double-integrator agents, so not the cars of ``mixed_cars_discs``) is skipped
with its one-line reason in the table.

Seeds: a formation row draws its starts from the scene seed. A row of explicit
``[[agents]]`` changes nothing by itself with the seed, so seed s jitters every
start by N(0, 0.05^2) m per axis from ``numpy.random.default_rng(s)`` (goals
unchanged), exactly as scripts/scenes_table.py (the doorway rows are the runs
of results/scenes.md); ``cross4_fast`` keeps seed 0 unjittered, its exactly
symmetric case.

Usage::

    python scripts/hard_suite.py                        # every row, 10 seeds, 2 workers
    python scripts/hard_suite.py --rvo-seeds 3          # RVO on 3 seeds only (it is slow)
    python scripts/hard_suite.py --seeds 1 --rows cross4_fast,doorway --duration 20 \\
        --out /tmp/hard.md
    python scripts/hard_suite.py --list                 # the rows and their scenes
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from _args import command_line, nonnegative_int, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
OPTIONS = {
    "deadlock": ("deadlock.enabled=true",),   # the one switch
    "noyield": ("deadlock.yield_distance=0",),
    "nojoint": ("params.joint_conflicts=false",),
    "ymove": ("deadlock.yield_moving=true",),
    "noroom": ("deadlock.yield_room=false",),
    "progress": ("deadlock.trigger=progress",),
    "peragent": ('params.conflict_fallback="agent"',),
}
"""The ``--set`` overrides of each ``+option`` of a method name."""
METHODS = ("cbfvo", "cbfvo+deadlock", "cbfvo+deadlock+noyield", "cbfvo+nojoint",
           "cbfvo+deadlock+nojoint", "cbfvo+deadlock+ymove", "cbfvo+deadlock+progress",
           "rvo", "orca")
"""The methods a run takes by default (``--methods``)."""
VALID = METHODS + ("cbfvo+peragent", "cbfvo+deadlock+peragent", "cbfvo+deadlock+noroom")
"""Every method name ``--methods`` accepts."""
JITTER = 0.05
"""Start jitter std of explicit-agent rows, in [m] (scripts/scenes_table.py's default)."""


@dataclass(frozen=True)
class Row:
    """One row of the suite.

    Attributes:
        name: What ``--rows`` selects (``circle16_r3-paper``; ``circle16_r3``
            selects both settings).
        scene: Scene file, relative to the repository.
        overrides: ``--set`` assignments of the row (setting, duration).
        jitter: Start jitter std per seed, in [m] (0: the formation's own noise).
        jitter_seed0: Jitter seed 0 too (``False``: seed 0 runs the file as written).
        note: What the row's setting is, for the table.
    """

    name: str
    scene: str
    overrides: tuple[str, ...] = ()
    jitter: float = 0.0
    jitter_seed0: bool = True
    note: str = ""


def _paper() -> tuple[str, ...]:
    from mjcbf.experiments import paper_overrides

    return tuple(paper_overrides())


def rows() -> list[Row]:
    """Every row of the suite, in table order."""
    paper = _paper()
    setting = "paper: " + ", ".join(paper)
    out = []
    for stem in ("circle16_r3", "circle32_r6"):
        out.append(Row(f"{stem}-code", f"scenes/hard/{stem}.toml",
                       note="code: dt 0.05 s, alpha_vo 100 (as written)"))
        out.append(Row(f"{stem}-paper", f"scenes/hard/{stem}.toml", paper, note=setting))
    out += [
        Row("random20", "scenes/hard/random20.toml", note="placement drawn from the seed"),
        Row("cross4_fast", "scenes/hard/cross4_fast.toml", jitter=JITTER, jitter_seed0=False,
            note=f"seed 0 exact, seeds >= 1 jittered {JITTER} m"),
        Row("radii8", "scenes/hard/radii8.toml"),
        # Longer than the files (120 s, 60 s): the deadlock option's sweeps along
        # the wall took doorway_narrow seed 0 111 s. The first 120 s of a doorway
        # run are the run of results/scenes.md (same jitter, same seed).
        Row("doorway", "scenes/doorway.toml", ("duration=240.0",), jitter=JITTER,
            note=f"duration 240 s, the file 120 s; jittered {JITTER} m"),
        Row("doorway_narrow", "scenes/doorway_narrow.toml", ("duration=240.0",),
            jitter=JITTER, note=f"duration 240 s, the file 60 s; jittered {JITTER} m"),
        Row("crossing100", "scenes/hard/crossing100.toml", note="lattice drawn from the seed"),
        Row("mixed_cars_discs", "scenes/hard/mixed_cars_discs.toml", jitter=JITTER,
            note=f"jittered {JITTER} m; discs and cars share one barrier"),
        # (the reading before the shared barrier: each side takes the pair whole)
        Row("mixed_cars_discs-whole", "scenes/hard/mixed_cars_discs.toml",
            ('params.mixed_pairs="whole"',), jitter=JITTER,
            note=f"jittered {JITTER} m; params.mixed_pairs=\"whole\""),
    ]
    return out


def select(all_rows: list[Row], spec: str | None) -> list[Row]:
    """The rows named in ``spec`` (comma-separated names or stems), in table order."""
    if not spec:
        return list(all_rows)
    wanted = [w.strip() for w in spec.split(",") if w.strip()]
    unknown = [w for w in wanted
               if not any(r.name == w or r.name.startswith(w + "-") for r in all_rows)]
    if unknown:
        raise SystemExit(f"hard_suite.py: --rows: unknown row {unknown[0]!r} (valid: "
                         f"{', '.join(r.name for r in all_rows)})")
    return [r for r in all_rows
            if any(r.name == w or r.name.startswith(w + "-") for w in wanted)]


# ---------------------------------------------------------------------------
# One run (in a worker).


def load(row: Row, method: str, seed: int, duration: float | None = None):
    """The scene of one cell run: the row's overrides, the method's, the seed,
    its start jitter, and the duration capped at ``duration`` (``None``: not)."""
    from mjcbf.scenefile import load_scene, with_agents

    base, *options = method.split("+")
    overrides = list(row.overrides) + [o for opt in options for o in OPTIONS[opt]]
    scene = load_scene(ROOT / row.scene, overrides=overrides, seed=seed, method=base)
    if duration is not None and duration < scene.duration:
        scene = load_scene(ROOT / row.scene, overrides=overrides + [f"duration={duration!r}"],
                           seed=seed, method=base)
    std = row.jitter if (seed > 0 or row.jitter_seed0) else 0.0
    if std > 0:
        rng = np.random.default_rng(seed)
        scene = with_agents(scene, [replace(a, position=(a.position[0] + float(rng.normal(0, std)),
                                                         a.position[1] + float(rng.normal(0, std))))
                                    for a in scene.agents])
    return scene


KEYS = ("success", "episode_time", "sim_time", "outcome", "outcome_reason", "collisions",
        "obstacle_collisions", "qp_failures", "qp_conflicts", "joint_resolved", "joint_failed",
        "joint_infeasible", "fallback_relaxed", "fallback_brake", "hard_row_violations",
        "min_h_c", "stalled_agents", "stalled_at_end", "stall_time", "min_clearance",
        "min_obstacle_clearance", "wall_time_s")
"""The ``metrics.json`` keys a cell keeps (missing keys become ``None``)."""


def run_one(row: Row, method: str, seed: int, duration: float | None = None) -> dict:
    """Run one cell; never raises. ``skipped`` holds the one-line reason when
    the method refuses the scene (an mjcbf ``method:`` error), ``error`` any
    other failure."""
    from mjcbf.errors import MjcbfError
    from mjcbf.sim import run

    out: dict = {"row": row.name, "method": method, "seed": seed}
    t0 = time.perf_counter()
    try:
        scene = load(row, method, seed, duration)
        m = run(scene).metrics
    except MjcbfError as exc:
        # The method refusing the scene's vehicles is a skipped cell; any other
        # error (a scene that cannot be built, for one) is an error.
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        out["skipped" if text.startswith("method:") else "error"] = text
        return out
    except Exception as exc:  # a broken method must not hide the other cells
        text = str(exc).splitlines()[0][:160] if str(exc) else ""
        out["error"] = f"{type(exc).__name__}: {text}"
        return out
    out.update({k: m.get(k) for k in KEYS})
    out["wall"] = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------------------
# The table.


def _num(x, nd: int) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def _count(rs: list[dict], key: str) -> str:
    """Total over the runs and, in brackets, the runs where it is > 0."""
    vals = [r.get(key) or 0 for r in rs]
    return f"{int(sum(vals))} ({sum(v > 0 for v in vals)})"


def _infeasible(rs: list[dict]) -> str:
    """``"; J certified"`` where joint QPs failed: of the failed agents whose
    joint QP had no solution, those whose rows admit no admissible input at
    all (``joint_infeasible``, a Farkas certificate: :mod:`mjcbf.qp.farkas`)."""
    failed = sum(r.get("joint_failed") or 0 for r in rs)
    if not failed:
        return ""
    return f"; {sum(r.get('joint_infeasible') or 0 for r in rs)} of {failed} certified"


def cell(rs: list[dict], qp: bool = True) -> list[str]:
    """The table columns of one (row, method) from its runs (``qp``: the method
    solves QPs, so its QP failures and fallbacks are counted; else "–")."""
    ran = [r for r in rs if "skipped" not in r and "error" not in r]
    if not ran:
        why = next((r.get("skipped") or r.get("error") for r in rs), "no runs")
        kind = "skipped" if any("skipped" in r for r in rs) else "error"
        return [f"{kind}: {why}"] + [""] * 8
    ok = [r for r in ran if r["success"]]
    times = [r["episode_time"] for r in ok if r["episode_time"] is not None]
    hcs = [r["min_h_c"] for r in ran if r.get("min_h_c") is not None]
    stalled = sum(r.get("stalled_agents") or 0 for r in ran)
    stall_runs = sum((r.get("stalled_agents") or 0) > 0 for r in ran)
    at_end = sum(r.get("stalled_at_end") or 0 for r in ran)
    failed = len(rs) - len(ran)
    sr = f"{len(ok)}/{len(ran)}" + (f" ({failed} errors)" if failed else "")
    return [sr, _count(ran, "collisions"), _count(ran, "obstacle_collisions"),
            _count(ran, "qp_failures") if qp else "–",
            (_count(ran, "fallback_relaxed") + _infeasible(ran)) if qp else "–",
            _num(min(hcs), 3) if hcs else "–",
            f"{stalled} ({stall_runs}) / {at_end}",
            f"{np.mean(times):.1f} ({np.max(times):.1f})" if times else "–",
            _num(float(np.mean([r["wall"] for r in ran])), 1)]


HEADER = ("| row | method | success | agent-agent contacts (runs) | agent-obstacle contacts "
          "(runs) | QP failures (runs) | relaxed fallbacks (runs); failed joint QPs certified "
          "infeasible | min h_c [m] | stalled agents "
          "(runs) / at end | episode time [s] mean (max) | wall [s/run] |")


def table(records: list[dict], selected: list[Row], methods: list[str]) -> str:
    lines = [HEADER, "|" + "---|" * 11]
    for row in selected:
        for method in methods:
            rs = [r for r in records if r["row"] == row.name and r["method"] == method]
            if rs:
                cols = cell(rs, qp=method.startswith("cbfvo"))
                lines.append(f"| {row.name} | {method} | " + " | ".join(cols) + " |")
    return "\n".join(lines)


def shortfalls(records: list[dict], methods: list[str]) -> list[str]:
    """One line per CBF-VO run (with or without the deadlock scheme) that did not
    succeed or had a contact: seed, outcome and its reason."""
    out = []
    for r in records:
        if not r["method"].startswith("cbfvo") or r["method"] not in methods:
            continue
        if "skipped" in r or "error" in r:
            out.append(f"- {r['row']} {r['method']} seed {r['seed']}: "
                       f"{r.get('skipped') or r.get('error')}")
            continue
        contacts = (r["collisions"] or 0) + (r["obstacle_collisions"] or 0)
        if not r["success"] or contacts:
            out.append(f"- {r['row']} {r['method']} seed {r['seed']}: {r['outcome']}"
                       f"{f', {contacts} contacts' if contacts else ''} "
                       f"({r['outcome_reason']})")
    return out


def document(records: list[dict], selected: list[Row], methods: list[str], args,
             command: str, wall: float) -> str:
    capped = f"; every duration capped at {args.duration:g} s (`--duration`)" \
        if args.duration is not None else ""
    rvo = "" if getattr(args, "rvo_seeds", None) in (None, args.seeds) else \
        f" ({args.rvo_seeds} for rvo, `--rvo-seeds`)"
    lines = [f"Command: `{command}`", "",
             "# Hard scene suite: CBF-VO, CBF-VO with the deadlock scheme, RVO, ORCA", "",
             f"Code: {code_version()}. {args.seeds} seed(s) per cell{rvo}{capped}; wall time "
             f"{wall:.0f} s with {args.workers} worker(s) on a shared 2-core machine "
             f"({cpu_model()}: the outcomes of jammed runs move with a machine's "
             f"rounding).", "",
             "Rows (`rows()` in scripts/hard_suite.py):", ""]
    for row in selected:
        lines.append(f"- `{row.name}`: `{row.scene}`" + (f" ({row.note})" if row.note else ""))
    lines += [
        "", "Columns. Success: runs where every controlled agent reached its goal. Contacts: "
        "MuJoCo contact onsets on the true geometry (ContactMonitor), total and (runs with "
        "any). QP failures: steps where an agent's exact QP had no solution; relaxed "
        "fallbacks: those answered by the relaxed QP (CBF-VO only: RVO and ORCA solve no "
        "QP, \"–\"). min h_c: smallest braking barrier over the run (CBF-VO only). Stalled agents: "
        "the progress-based stall report of metrics.json (mjcbf/sim/stall.py: distance to "
        "goal down by less than 0.25 m over 10 s outside the goal), agents flagged at some "
        "time summed over runs, (runs with any) / still stalled at the end. Episode time "
        "over successful runs. Wall: mean wall time of one run.", "",
        table(records, selected, methods), ""]
    short = shortfalls(records, methods)
    lines += ["## CBF-VO runs that fell short", ""] + (short or ["None."]) + [""]
    errors = [f"- {r['row']} {r['method']} seed {r['seed']}: {r['error']}"
              for r in records if "error" in r]
    if errors:
        lines += ["## Runs that raised an error", ""] + errors + [""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--seeds", type=positive_int, default=10, help="seeds 0..N-1 per cell [10]")
    ap.add_argument("--rows", default=None,
                    help="comma-separated rows (a stem such as circle16_r3 selects both "
                         "settings); default: all")
    ap.add_argument("--methods", default=",".join(METHODS),
                    help="comma-separated methods (a wrong name lists the valid ones) "
                         f"[{', '.join(METHODS)}]")
    ap.add_argument("--rvo-seeds", type=nonnegative_int, default=None,
                    help="seeds of the rvo cells [--seeds]: RVO's sampling is slow with many "
                         "agents (one crossing100 run took 1400 s)")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--duration", type=float, default=None,
                    help="cap every row's duration, in [s] (smoke tests)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "hard.md",
                    help="the report to write [results/hard.md]")
    ap.add_argument("--json", type=Path, default=None,
                    help="also write every run's metrics here [OUT with .json]")
    ap.add_argument("--list", action="store_true", help="print the rows and exit")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    all_rows = rows()
    if args.list:
        for r in all_rows:
            print(f"{r.name:<20} {r.scene:<36} {' '.join(r.overrides)}")
        return 0
    check_outputs({"--out": args.out, "--json": args.json or args.out.with_suffix(".json")},
                  overwrite=args.overwrite)
    if args.seeds < 1 or args.workers < 1 or (args.rvo_seeds is not None
                                              and args.rvo_seeds < 0):
        raise SystemExit("hard_suite.py: --seeds and --workers must be >= 1, --rvo-seeds >= 0")
    if args.duration is not None and not args.duration > 0:
        raise SystemExit("hard_suite.py: --duration must be > 0")
    selected = select(all_rows, args.rows)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in VALID]
    if bad:
        raise SystemExit(f"hard_suite.py: --methods: unknown {bad[0]!r} "
                         f"(valid: {', '.join(VALID)})")
    rvo_seeds = args.seeds if args.rvo_seeds is None else args.rvo_seeds
    jobs = [(row, m, s, args.duration) for row in selected for m in methods
            for s in range(rvo_seeds if m == "rvo" else args.seeds)]
    command = command_line(__file__, argv)
    from mjcbf.experiments import run_tasks

    t0 = time.perf_counter()

    def progress(i: int, r: dict) -> None:
        done[0] += 1
        what = (f"skipped ({r['skipped']})" if "skipped" in r else
                f"ERROR {r['error']}" if "error" in r else
                f"{r['outcome']}, {r['sim_time']:.1f} s simulated, "
                f"{r['collisions'] + r['obstacle_collisions']} contacts, "
                f"{r['stalled_agents']} stalled, {r['wall']:.1f} s wall")
        print(f"hard_suite: {done[0]}/{len(jobs)} {r['row']} {r['method']} seed {r['seed']}: "
              f"{what} (elapsed {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    done = [0]
    records = run_tasks(run_one, jobs, workers=args.workers, progress=False, name="hard_suite",
                        labels=[f"{r.name} {m} seed {s}" for r, m, s, _ in jobs],
                        on_result=progress)
    wall = time.perf_counter() - t0
    text = document(records, selected, methods, args, command, wall)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, text)
    js = args.json or args.out.with_suffix(".json")
    write_atomic(js, json.dumps({"command": command, "records": records}, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("hard_suite.py: interrupted")
