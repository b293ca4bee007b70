#!/usr/bin/env python
"""Deadlock resolution: CBF-VO without a scheme and with each scheme -> results/deadlock.md.

Cases (:data:`CASES`):

* ``doorway``, ``doorway_narrow``: the shipped scenes; seed s jitters every
  start by N(0, 0.05^2) m per axis from ``numpy.random.default_rng(s)``
  (goals unchanged), as scripts/scenes_table.py and scripts/hard_suite.py do;
  ``doorway_narrow`` runs 120 s (its file: 60 s; the hard suite: 240 s);
* ``circle16_r3-paper``: scenes/circle12.toml with 16 agents on a 3 m circle
  and the paper's Table I parameters (``paper_overrides()``: dt 0.01 s,
  alpha_vo 10), 120 s, starts drawn from the seed (the formation's noise) —
  the paper row of scenes/hard/circle16_r3.toml;
* ``cross4_fast``: 4 agents from W, E, S, N, 6 m from the centre, starting
  at 2 m/s straight at each other (:data:`CROSS4_FAST`, the geometry of
  scenes/hard/cross4_fast.toml); seed 0 is exactly symmetric, seed s >= 1
  jitters the starts by N(0, 0.001^2) m (near-symmetric: 1 mm is enough to
  decide some runs, not all).

Schemes (:data:`VARIANTS`): ``none``; ``symmetry/speed`` (the symmetry
breaker with its original speed trigger); ``symmetry/progress`` (the same
with the progress trigger); ``right_hand`` (the right-hand rule, progress
trigger), each without the yielding of parked agents (``yield_distance = 0``;
yielding is compared on the hard suite). Every run is one process-pool task
(mjcbf.experiments.run_tasks).

Usage::

    python scripts/deadlock_compare.py                       # seeds 0-9, 2 workers
    python scripts/deadlock_compare.py --seeds 3 --out /tmp/deadlock.md
    python scripts/deadlock_compare.py --cases doorway --schemes none,right_hand
    python scripts/deadlock_compare.py --json runs.json ...   # keep the records
    python scripts/deadlock_compare.py --from-json runs.json  # rewrite --out from them
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from _args import command_line, positive_int, read_json  # noqa: E402  (scripts/_args.py)
from _provenance import code_version  # scripts/_provenance.py
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]

CROSS4_FAST = {
    "name": "cross4_fast", "dynamics": "double_integrator", "method": "cbfvo",
    "description": "4 disc agents start at 2 m/s toward each other from W, E, S, N",
    "timestep": 0.05, "duration": 60.0, "seed": 0,
    "agents": [{"position": [-6.0, 0.0], "goal": [6.0, 0.0], "velocity": [2.0, 0.0]},
               {"position": [6.0, 0.0], "goal": [-6.0, 0.0], "velocity": [-2.0, 0.0]},
               {"position": [0.0, -6.0], "goal": [0.0, 6.0], "velocity": [0.0, 2.0]},
               {"position": [0.0, 6.0], "goal": [0.0, -6.0], "velocity": [0.0, -2.0]}]}
"""The crossing at 2 m/s (every pair starts with h_c >= 0)."""


@dataclass(frozen=True)
class Case:
    """One scene of the comparison.

    Attributes:
        scene: Scene file relative to the repository, or ``"cross4_fast"``.
        overrides: ``--set`` assignments.
        jitter: Start jitter std per seed, in [m] (0: none).
        jitter_seed0: Jitter seed 0 too.
        note: How the case is built, for the table.
    """

    scene: str
    overrides: tuple[str, ...] = ()
    jitter: float = 0.0
    jitter_seed0: bool = True
    note: str = ""


def _paper() -> tuple[str, ...]:
    from mjcbf.experiments import paper_overrides

    return tuple(paper_overrides())


CASES = {
    "doorway": Case("scenes/doorway.toml", jitter=0.05, note="jittered 0.05 m"),
    "doorway_narrow": Case("scenes/doorway_narrow.toml", ("duration=120.0",), jitter=0.05,
                           note="duration 120 s (file: 60 s), jittered 0.05 m"),
    "circle16_r3-paper": Case("scenes/circle12.toml",
                              ("formation.agents=16", "formation.radius=3.0", "duration=120.0",
                               *_paper()),
                              note="circle12 with 16 agents on 3 m, 120 s, "
                                   + ", ".join(_paper())),
    "cross4_fast": Case("cross4_fast", jitter=0.001, jitter_seed0=False,
                        note="seed 0 exact, seeds >= 1 jittered 1 mm"),
}
ON = ("deadlock.enabled=true", "deadlock.yield_distance=0")
"""The schemes alone: yielding (on by default) is compared on the hard suite
(results/hard.md against results/hard_noyield.md)."""
VARIANTS = {
    "none": (),
    "symmetry/speed": ON + ("deadlock.scheme=symmetry", "deadlock.trigger=speed"),
    "symmetry/progress": ON + ("deadlock.scheme=symmetry", "deadlock.trigger=progress"),
    "right_hand": ON + ("deadlock.scheme=right_hand", "deadlock.trigger=progress"),
}
"""Scheme label -> its ``--set`` assignments (every other field: the table's default)."""


def load(case: str, variant: str, seed: int, duration: float | None = None):
    """The scene of one run."""
    from mjcbf.scenefile import load_scene, with_agents

    c = CASES[case]
    overrides = list(c.overrides) + list(VARIANTS[variant])
    src = CROSS4_FAST if c.scene == "cross4_fast" else ROOT / c.scene
    scene = load_scene(src, overrides=overrides, seed=seed)
    if duration is not None and scene.duration > duration:
        scene = load_scene(src, overrides=overrides + [f"duration={duration!r}"], seed=seed)
    if c.jitter > 0 and (seed > 0 or c.jitter_seed0):
        rng = np.random.default_rng(seed)
        agents = [replace(a, position=(a.position[0] + float(rng.normal(0, c.jitter)),
                                       a.position[1] + float(rng.normal(0, c.jitter))))
                  for a in scene.agents]
        scene = with_agents(scene, agents)
    return scene


KEYS = ("success", "outcome", "episode_time", "collisions", "obstacle_collisions",
        "stalled_agents", "stalled_at_end", "qp_failures", "fallback_relaxed",
        "hard_row_violations", "min_h_c")


def one(case: str, variant: str, seed: int, duration: float | None) -> dict:
    """Run one (case, scheme, seed) in a worker; returns its record."""
    from mjcbf.sim import run

    t0 = time.perf_counter()
    res = run(load(case, variant, seed, duration))
    m = res.metrics
    filters = getattr(res.controller, "deadlock_filters", [])
    return {"case": case, "scheme": variant, "seed": seed, **{k: m.get(k) for k in KEYS},
            "triggers": int(sum(f.triggers for f in filters)),
            "wall": time.perf_counter() - t0}


def _stat(xs, fn) -> str:
    return f"{fn(xs):.1f}" if xs else "–"


def table(records: list[dict], cases: list[str], variants: list[str]) -> str:
    lines = ["| scene | scheme | success | contacts (runs) | stalled agents (runs) / at end | "
             "QP failures (runs) | hard-row violations | min h_c [m] | episode time mean [s] | "
             "episode time max [s] | fired / run | wall / run [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in cases:
        for v in variants:
            rs = [r for r in records if r["case"] == case and r["scheme"] == v]
            if not rs:
                continue
            contacts = [r["collisions"] + r["obstacle_collisions"] for r in rs]
            stalled = [r["stalled_agents"] for r in rs]
            qpf = [r["qp_failures"] for r in rs]
            times = [r["episode_time"] for r in rs if r["success"]]
            lines.append(
                f"| {case} | {v} | {sum(r['success'] for r in rs)}/{len(rs)} | "
                f"{sum(contacts)} ({sum(c > 0 for c in contacts)}) | "
                f"{sum(stalled)} ({sum(s > 0 for s in stalled)}) / "
                f"{sum(r['stalled_at_end'] for r in rs)} | "
                f"{sum(qpf)} ({sum(q > 0 for q in qpf)}) | "
                f"{sum(r['hard_row_violations'] for r in rs)} | "
                f"{min(r['min_h_c'] for r in rs):.3f} | {_stat(times, np.mean)} | "
                f"{_stat(times, np.max)} | "
                f"{np.mean([r['triggers'] for r in rs]):.1f} | "
                f"{np.mean([r['wall'] for r in rs]):.1f} |")
    return "\n".join(lines)


def document(records, cases, variants, args, command: str, wall: float, code: str) -> str:
    seeds = f"seeds 0-{args.seeds - 1}" if args.seeds > 1 else "seed 0"
    capped = f"; every duration capped at {args.duration:g} s" if args.duration else ""
    lines = [f"Command: `{command}`", "",
             "# Deadlock resolution: CBF-VO without a scheme and with each scheme", "",
             f"Code: {code}. {seeds} per cell{capped}; {len(records)} runs, wall "
             f"time {wall:.0f} s with {args.workers} worker(s) on a shared 2-core machine. "
             "Schemes: `docs/deadlock.md`; each changes only the reference input.", "",
             "Cases (`CASES` in scripts/deadlock_compare.py):", ""]
    lines += [f"- `{c}`: `{CASES[c].scene}` ({CASES[c].note})" for c in cases]
    lines += ["", "Schemes (`VARIANTS`): " + "; ".join(
        f"`{v}`: " + (" ".join(f"`{o}`" for o in VARIANTS[v]) or "no `[deadlock]`")
        for v in variants) + ".", "",
        "Columns. Success: runs where every controlled agent reached its goal. Contacts: "
        "MuJoCo contact onsets on the true geometry, agent-agent plus agent-obstacle, total "
        "(runs with any). Stalled agents: metrics.json's progress-based stall report "
        "(mjcbf/sim/stall.py: distance to goal down by less than 0.25 m over 10 s outside "
        "the goal tolerance), agents flagged at some time summed over runs (runs with any) / "
        "still stalled at the end. QP failures: agent-steps whose exact QP had no solution "
        "(total (runs)). Hard-row violations: agent-steps whose applied input violates a "
        "hard row. min h_c: smallest braking barrier of any pair over the runs. Episode time "
        "over successful runs. Fired: times the scheme fired, per run. Wall: one run.", "",
        table(records, cases, variants), ""]
    short = [f"- {r['case']} {r['scheme']} seed {r['seed']}: {r['outcome']}"
             for r in records if not r["success"]]
    lines += ["## Runs that did not succeed", ""] + (short or ["None."]) + [""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--seeds", type=positive_int, default=10, help="seeds 0..N-1 per cell [10]")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated cases [%(default)s]")
    ap.add_argument("--schemes", default=",".join(VARIANTS),
                    help="comma-separated schemes [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--duration", type=float, default=None,
                    help="cap every case's duration, in [s] (smoke tests)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "deadlock.md",
                    help="the report to write [results/deadlock.md]")
    ap.add_argument("--json", type=Path, default=None,
                    help="also write every run's record (and the command) here")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="rewrite --out from a --json file of an earlier call, running nothing")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out, "--json": args.json}, overwrite=args.overwrite)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    variants = [v.strip() for v in args.schemes.split(",") if v.strip()]
    for name, given, valid in (("--cases", cases, CASES), ("--schemes", variants, VARIANTS)):
        bad = [x for x in given if x not in valid]
        if bad:
            raise SystemExit(f"deadlock_compare.py: {name}: unknown {bad[0]!r} "
                             f"(valid: {', '.join(valid)})")
    if args.seeds < 1 or args.workers < 1:
        raise SystemExit("deadlock_compare.py: --seeds and --workers must be >= 1")
    if args.duration is not None and not args.duration > 0:
        raise SystemExit("deadlock_compare.py: --duration must be > 0")
    if args.from_json is not None:
        # The runs, command and options of the call that wrote the file.
        saved = read_json(args.from_json, "--from-json", ("records", "command", "wall", "code",
                                                          "options"))
        records, command, wall = saved["records"], saved["command"], saved["wall"]
        code = saved["code"]
        args = argparse.Namespace(**{**vars(args), **saved["options"]})
        cases = [c for c in CASES if any(r["case"] == c for r in records)]
        variants = [v for v in VARIANTS if any(r["scheme"] == v for r in records)]
    else:
        code = code_version()
        records, command, wall = run(args, cases, variants, argv)
    text = document(records, cases, variants, args, command, wall, code)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, text)
    if args.json is not None:
        options = {k: getattr(args, k) for k in ("seeds", "workers", "duration")}
        write_atomic(args.json, json.dumps({"command": command, "code": code, "wall": wall,
                                         "options": options, "records": records},
                                        indent=1) + "\n")
    print(text)
    return 0


def run(args, cases: list[str], variants: list[str], argv) -> tuple[list[dict], str, float]:
    """Every (case, scheme, seed) on the process pool: ``(records, command, wall)``."""
    from mjcbf.errors import MjcbfError
    from mjcbf.experiments import run_tasks

    tasks = [(c, v, s, args.duration) for c in cases for v in variants
             for s in range(args.seeds)]
    command = command_line(__file__, argv)
    t0 = time.perf_counter()
    try:
        records = run_tasks(one, tasks, workers=args.workers, progress=True,
                            name="deadlock_compare",
                            labels=[f"{c} {v} seed {s}" for c, v, s, _ in tasks])
    except MjcbfError as exc:
        raise SystemExit(f"deadlock_compare.py: {exc}") from None
    return records, command.strip(), time.perf_counter() - t0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("deadlock_compare.py: interrupted")
