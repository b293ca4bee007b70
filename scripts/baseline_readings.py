#!/usr/bin/env python
"""The sampling baselines under both readings of each open choice (issue 14, point 5).

    python scripts/baseline_readings.py [--seeds 5] [--agents 8 12] [--hvo-agents 2 4 8 12]
        [--workers 2] [--runs runs/baseline_readings] [--out results/baseline_readings.md]
        [--force]

Runs, on the circle swap (``scenes/circle{n}.toml``):

* VO and RVO with ``sampling.overlap = "all"`` (the default: every sample of
  an overlapping pair gets ``T_col = t_overlap``) and ``"approaching"``
  (samples moving the centres apart get ``T_col = inf``), in both Table II
  settings of ``scripts/reproduce_table.py``: ``code`` (dt 0.05 s,
  alpha_vo 100) and ``paper`` (the paper's Table I, dt 0.01 s, alpha_vo 10;
  alpha_vo does not enter the sampling methods);
* OVVO with ``sampling.combine = "sum"`` (the default) and ``"max"`` in the
  ``code`` setting (the only one ``reproduce_table.py`` runs OVVO in);
* hVO with its hard rows for pairs inside the cone (``hvo``) and for every
  pair (``hvo_all``) in the ``paper`` setting, at N of its own
  (``--hvo-agents``, the paper's 2, 4, 8 and 12 by default: hVO is feasible
  only at small N, so its rows span the paper's sizes).

N = 8 and 12 (hVO: 2, 4, 8, 12), seeds 0-4 by default; each reading is one
``--set`` on the shipped scene. Writes a markdown table (first line: the
command) with the paper's Table II row beside each of ours ("n/a" for an N
the paper does not have). Runs are cached in ``--runs``
(a rerun simulates only what is missing; ``--force`` reruns).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import code_version  # noqa: E402
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

from mjcbf.experiments import paper_overrides, paper_table2  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = {"code": ("timestep=0.05", "params.alpha_vo=100"), "paper": paper_overrides()}
"""The two Table II settings, as in scripts/reproduce_table.py."""
OVERLAP = ("all", "approaching")
COMBINE = ("sum", "max")


def fmt(values, digits: int = 2) -> str:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return "n/a"
    return f"{a.mean():.{digits}f}±{a.std(ddof=1) if a.size > 1 else 0.0:.{digits}f}"


def specs(seeds: int, agents, hvo_agents, sweep) -> list:
    """(setting, method, reading field, value) per spec, and the specs."""
    scene = str(ROOT / "scenes" / "circle{n}.toml")
    out = []
    for s, over in SETTINGS.items():
        for value in OVERLAP:
            out += sweep.grid(["vo", "rvo"], agents, range(seeds), scene=scene,
                              overrides=(*over, f"sampling.overlap={value}"),
                              tag=f"{s}-overlap-{value}")
    for value in COMBINE:
        out += sweep.grid(["ovvo"], agents, range(seeds), scene=scene,
                          overrides=(*SETTINGS["code"], f"sampling.combine={value}"),
                          tag=f"code-combine-{value}")
    # hVO's reading (rows only for pairs inside the cone, or for every pair),
    # in the paper's setting, where hVO is feasible at small N.
    out += sweep.grid(["hvo", "hvo_all"], hvo_agents, range(seeds), scene=scene,
                      overrides=SETTINGS["paper"], tag="paper-hvo")
    return out


HVO_AGENTS = (2, 4, 8, 12)
"""N of the hVO rows by default (the paper's Table II sizes)."""
NO_PAPER = ("n/a", "n/a", "n/a", "n/a")
"""The paper columns of an N that Table II does not have."""


def circle_sizes() -> list[int]:
    """The N with a shipped ``scenes/circle{N}.toml``, ascending."""
    stems = (p.stem[len("circle"):] for p in (ROOT / "scenes").glob("circle*.toml"))
    return sorted(int(x) for x in stems if x.isdigit())


def shipped_sizes(ap: argparse.ArgumentParser, flag: str, sizes) -> list[int]:
    """``sizes`` without repeats; exit 2 with one line (``ap.error``) if one
    has no ``scenes/circle{N}.toml``."""
    have = circle_sizes()
    bad = [n for n in sizes if n not in have]
    if bad:
        ap.error(f"argument {flag}: no scenes/circle{bad[0]}.toml "
                 f"(N can be {', '.join(map(str, have))})")
    return list(dict.fromkeys(sizes))


def paper_row(paper, n: int, method: str) -> tuple:
    """The paper's Table II row as printed (S.R., collisions, sim time, compute)."""
    row = paper.get((n, method))
    return NO_PAPER if row is None else (f"{row[0]:g}", *row[1:])


def contacts(m) -> int:
    return int(m["collisions"] + m["obstacle_collisions"])


def summary(rows) -> dict:
    """The columns of one table row from the runs' metrics (seed order)."""
    times = [m["episode_time"] for m in rows if m["episode_time"] is not None]
    c = [contacts(m) for m in rows]
    outcomes: dict[str, int] = {}
    for m in rows:
        outcomes[m["outcome"]] = outcomes.get(m["outcome"], 0) + 1
    return {
        "sr": f"{np.mean([m['success'] for m in rows]):.1f}",
        "contacts": fmt(c),
        "per_seed": ", ".join(str(x) for x in c),
        "time": fmt(times),
        "sim": fmt([m["sim_time"] for m in rows]),
        "stalled": f"{sum(m['stalled_agents'] > 0 for m in rows)} "
                   f"({sum(m['stalled_at_end'] for m in rows)})",
        "deadlock": str(sum(bool(m["deadlock"]) for m in rows)),
        "outcomes": ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())),
        "clear": f"{min(m['min_clearance'] for m in rows):.3f}",
        "wall": sum(m["wall_time_s"] for m in rows),
    }


def commits(records) -> str:
    """The commits the runs were simulated at (``+dirty``: with uncommitted changes), with counts."""
    seen: dict[str, int] = {}
    for _, m in records:
        c = str(m.get("provenance", {}).get("git_commit", "unknown"))
        c = c[:7] + ("+dirty" if c.endswith("+dirty") else "")
        seen[c] = seen.get(c, 0) + 1
    return ", ".join(f"{c} ({k} runs)" for c, k in sorted(seen.items()))


def identical(records, runs: Path, method: str) -> tuple[int, int]:
    """(runs whose trajectory.npz is the same under both overlap readings, pairs compared)."""
    same = total = 0
    for spec, _ in records:
        if spec.method != method or not spec.tag.endswith("-overlap-all"):
            continue
        other = spec.key.replace("-overlap-all/", "-overlap-approaching/", 1)
        try:
            a, b = np.load(runs / spec.key / "trajectory.npz"), np.load(runs / other / "trajectory.npz")
        except OSError:
            continue
        total += 1
        same += set(a.files) == set(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    return same, total


def render(records, agents, hvo_agents, seeds: int, command: str, wall: float, n_sim: int,
           runs: Path, workers: int) -> str:
    paper = paper_table2()
    by = {}
    for spec, m in records:
        by.setdefault((spec.tag, spec.method, spec.agents), []).append(m)
    run_wall = sum(m["wall_time_s"] for _, m in records)
    lines = [
        f"Command: `{command}`", "",
        "# Sampling baselines under both readings of each open choice", "",
        f"{len(records)} runs ({n_sim} simulated by this call, {len(records) - n_sim} read from "
        f"the cache in `{runs.name}/`), wall time of this call {wall:.0f} s; the runs' own wall "
        f"times sum to {run_wall:.0f} s (about {run_wall / workers:.0f} s from scratch on "
        f"{workers} workers; 2-core machine shared with other jobs). Code of the runs "
        f"(`metrics.json` provenance): {commits(records)}; this file written at "
        f"{code_version()}. "
        "Circle swap (`scenes/circle{n}.toml`), "
        f"seeds 0-{seeds - 1} per row; each reading is one `--set` "
        "(`sampling.overlap=...`, `sampling.combine=...`). Settings as in "
        f"`scripts/reproduce_table.py`: `code` = {', '.join(SETTINGS['code'])}; `paper` = "
        f"{', '.join(SETTINGS['paper'])} (alpha_vo does not enter the sampling methods; dt "
        "does).", "",
        "Columns: S.R. = fraction of runs where every agent reached its goal tolerance; "
        "contacts = MuJoCo contact onsets per run on the true radii (agent-agent plus "
        "agent-obstacle, `metrics.json` `collisions` + `obstacle_collisions`), mean±std "
        "(ddof 1), and per seed; episode time = first instant every agent is inside its goal "
        "tolerance, successful runs only; sim time = simulated time at the end of the run "
        "(all at goal or 60 s); stalled runs (agents) = runs with an agent flagged by the "
        "progress-based stall detector (`mjcbf/sim/stall.py`: less than 0.25 m progress "
        "toward its goal in 10 s outside its goal), and in brackets the agents stalled at the "
        "end, summed; deadlock runs = runs the speed-based metric flags (an agent below "
        "0.05 m/s for 5 s outside its goal); min clearance = smallest true surface gap over "
        "the runs (negative = overlap). Paper columns: Table II.", "",
        "## VO and RVO: `sampling.overlap`", "",
        "`all` (default): every sample of a pair whose inflated discs overlap gets "
        "`T_col = t_overlap` (1 ms). `approaching`: samples that move the centres apart "
        "(`p · v_rel > 0`) get `T_col = inf`; the others keep `t_overlap`. Runs whose "
        "`trajectory.npz` is identical under both readings: "
        + "; ".join("{} {} of {}".format(m, *identical(records, runs, m)) for m in ("vo", "rvo"))
        + ".", "",
        "| setting | N | method | overlap | S.R. | contacts / run | contacts per seed | "
        "episode time (s) | stalled runs (agents) | min clearance (m) | paper S.R. | "
        "paper collisions | paper sim time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in SETTINGS:
        for n in agents:
            for method in ("vo", "rvo"):
                p_sr, p_coll, p_time, _ = paper_row(paper, n, method)
                for value in OVERLAP:
                    rows = by.get((f"{s}-overlap-{value}", method, n))
                    if not rows:
                        continue
                    x = summary(rows)
                    lines.append(
                        f"| {s} | {n} | {method} | {value} | {x['sr']} | {x['contacts']} | "
                        f"{x['per_seed']} | {x['time']} | {x['stalled']} | {x['clear']} | "
                        f"{p_sr} | {p_coll} | {p_time} |")
    lines += [
        "", "## OVVO: `sampling.combine` (setting `code`)", "",
        "`sum` (default): the objects' terms `d_v^-c1 t_p^-c2` are summed; `max`: the "
        "largest one is taken.", "",
        "| N | combine | S.R. | outcomes | deadlock runs | stalled runs (agents) | "
        "contacts / run | contacts per seed | episode time (s) | sim time (s) | "
        "min clearance (m) | paper S.R. | paper collisions | paper sim time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in agents:
        p_sr, p_coll, p_time, _ = paper_row(paper, n, "ovvo")
        for value in COMBINE:
            rows = by.get((f"code-combine-{value}", "ovvo", n))
            if not rows:
                continue
            x = summary(rows)
            lines.append(
                f"| {n} | {value} | {x['sr']} | {x['outcomes']} | {x['deadlock']} | "
                f"{x['stalled']} | {x['contacts']} | {x['per_seed']} | {x['time']} | "
                f"{x['sim']} | {x['clear']} | {p_sr} | {p_coll} | {p_time} |")
    lines += [
        "", "## hVO: hard VO rows for pairs inside the cone (`hvo`) or for every pair "
        "(`hvo_all`), setting `paper`", "",
        "`hvo` builds the hard VO row only where a collision is predicted (the pair's "
        "relative velocity is inside the cone); `hvo_all` builds it for every pair with "
        "`h_vo` defined, as the collision-cone CBF is stated. Both stop the run on the "
        "first infeasible QP. (In the `code` setting both stop at t = 0.10 s at every N.)", "",
        "| N | method | S.R. | outcomes | contacts / run | episode time (s) | sim time (s) | "
        "min clearance (m) | paper S.R. | paper collisions | paper sim time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in hvo_agents:
        p_sr, p_coll, p_time, _ = paper_row(paper, n, "hvo")
        for method in ("hvo", "hvo_all"):
            rows = by.get(("paper-hvo", method, n))
            if not rows:
                continue
            x = summary(rows)
            lines.append(
                f"| {n} | {method} | {x['sr']} | {x['outcomes']} | {x['contacts']} | "
                f"{x['time']} | {x['sim']} | {x['clear']} | {p_sr} | {p_coll} | {p_time} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=positive_int, default=5,
                    help="seeds 0..N-1 per row [%(default)s]")
    ap.add_argument("--agents", type=positive_int, nargs="+", default=[8, 12],
                    help="circle sizes N of the VO, RVO, OVVO rows, each with a "
                         "scenes/circle{N}.toml [8 12]")
    ap.add_argument("--hvo-agents", type=positive_int, nargs="+", default=list(HVO_AGENTS),
                    help="circle sizes N of the hVO rows, apart from --agents because hVO is "
                         "feasible only at small N (paper setting) and its rows span the "
                         "paper's sizes [2 4 8 12]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "baseline_readings",
                    help="per-run cache directory")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "baseline_readings.md",
                    help="the report to write [results/baseline_readings.md]")
    add_overwrite(ap)
    ap.add_argument("--force", action="store_true", help="rerun cached runs")
    ap.add_argument("--quiet", action="store_true", help="no progress report on stderr")
    args = ap.parse_args(argv)
    args.agents = shipped_sizes(ap, "--agents", args.agents)
    args.hvo_agents = shipped_sizes(ap, "--hvo-agents", args.hvo_agents)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)

    from mjcbf import experiments as sweep

    todo = specs(args.seeds, args.agents, args.hvo_agents, sweep)
    command = command_line(__file__, argv)
    t0 = time.time()
    with sweep.open_executor("local", args.workers) as ex:
        res = sweep.run_sweep(todo, args.runs, executor=ex, force=args.force,
                              progress=not args.quiet)
    wall = time.time() - t0
    text = render(res.records, args.agents, args.hvo_agents, args.seeds, command.strip(), wall,
                  res.simulated, args.runs.resolve(), args.workers)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, text)
    print(f"wrote {args.out} ({len(todo)} runs, {res.simulated} simulated, {wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
