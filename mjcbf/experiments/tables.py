"""The sweep's comparison table: :func:`aggregate` per-run metrics into one
row per ``(tag, N, method)``, then :func:`write_csv` / :func:`format_markdown`
with the paper's Table II beside it.

Rows are ordered by :func:`method_order`: the paper's methods in the paper's
order (``paper_table2.json``), then every other method by name.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..sim.metrics import METRICS
from .paper import paper_names, paper_table2
from .spec import RunSpec


def method_order(method: str) -> tuple[int, int, str]:
    """Sort key of a method in tables: the paper's methods first, in its order."""
    paper = list(paper_names())
    return (0, paper.index(method), method) if method in paper else (1, 0, method)


def ordered_methods(names: Iterable[str]) -> list[str]:
    """``names`` in table order (see :func:`method_order`)."""
    return sorted(names, key=method_order)


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else 0.0


def aggregate(records: Sequence[tuple[RunSpec, dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per ``(tag, N, method)``: means, sample stds (ddof 1) and counts.

    ``sim_time`` is the simulated time when the run ended (all agents at their
    goals, infeasibility stop, or the 60 s limit), the paper's "simulation time".
    """
    groups: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for spec, m in records:
        groups.setdefault((spec.tag, spec.agents, spec.method), []).append(m)
    paper_rows = paper_table2()
    rows = []
    for (tag, n, method), ms in sorted(groups.items(),
                                       key=lambda kv: (kv[0][0], kv[0][1],
                                                       method_order(kv[0][2]))):
        col_m, col_s = _mean_std([m["collisions"] + m["obstacle_collisions"] for m in ms])
        t_m, t_s = _mean_std([m["sim_time"] for m in ms])
        c_m, c_s = _mean_std([m["compute_us_per_agent_step"] for m in ms])
        clear = [m["min_clearance"] for m in ms if m["min_clearance"] is not None]
        row = {
            "tag": tag, "N": n, "method": method, "runs": len(ms),
            "timestep": ms[0]["timestep"], "alpha_vo": ms[0]["params"]["alpha_vo"],
            "success_rate": float(np.mean([m["success"] for m in ms])),
            "collisions_mean": col_m, "collisions_std": col_s,
            "sim_time_mean": t_m, "sim_time_std": t_s,
            "compute_us_mean": c_m, "compute_us_std": c_s,
            "jerk_ms_mean": _mean_std([m["jerk_ms"] for m in ms])[0],
            "path_ratio_mean": _mean_std([m["path_length_ratio"] for m in ms])[0],
            "min_clearance": float(min(clear)) if clear else math.nan,
            "deadlock_runs": int(sum(bool(m["deadlock"]) for m in ms)),
            "infeasible_stops": int(sum(bool(m["infeasible_stop"]) for m in ms)),
            "qp_failures": int(sum(m["qp_failures"] for m in ms)),
            "hard_row_violations": int(sum(m["hard_row_violations"] for m in ms)),
        }
        for name in METRICS.names():  # plug-in metrics: a mean column each
            values = [m.get(name) for m in ms]
            if values and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                              for v in values):
                row[f"{name}_mean"] = float(np.mean(values))
        paper = paper_rows.get((n, method))
        row["paper_success_rate"] = paper[0] if paper else None
        row["paper_collisions"] = paper[1] if paper else None
        row["paper_sim_time"] = paper[2] if paper else None
        row["paper_compute_ms"] = paper[3] if paper else None
        rows.append(row)
    return rows


CSV_COLUMNS = ("tag", "N", "method", "runs", "timestep", "alpha_vo", "success_rate",
               "collisions_mean", "collisions_std", "sim_time_mean", "sim_time_std",
               "compute_us_mean", "compute_us_std", "jerk_ms_mean", "path_ratio_mean",
               "min_clearance", "deadlock_runs", "infeasible_stops", "qp_failures",
               "hard_row_violations", "paper_success_rate", "paper_collisions",
               "paper_sim_time", "paper_compute_ms")


def extra_columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Columns of registered plug-in metrics (``<name>_mean``) present in ``rows``."""
    names = [f"{n}_mean" for n in METRICS.names()]
    return [c for c in names if any(c in r for r in rows)]


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = list(CSV_COLUMNS) + extra_columns(rows)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else
                            (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]))
                        for k in columns})


def _pm(m: float, s: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(m) else f"{m:.{digits}f}±{s:.{digits}f}"


def format_markdown(rows: Sequence[dict[str, Any]], *, title: str = "",
                    command: str = "", notes: str = "") -> str:
    """The comparison table as markdown (ours, then the paper's Table II)."""
    names = paper_names()
    lines = []
    if title:
        lines += [f"# {title}", ""]
    if command:
        lines += ["Produced by:", "", "```", command, "```", ""]
    if notes:
        lines += [notes.rstrip(), ""]
    extra = extra_columns(rows)
    for tag in dict.fromkeys(r["tag"] for r in rows):
        sel = [r for r in rows if r["tag"] == tag]
        lines += [f"## Setting `{tag}` (dt = {sel[0]['timestep']} s, "
                  f"alpha_vo = {sel[0]['alpha_vo']:g})", "",
                  "| N | method | runs | S.R. | collisions | sim time (s) | compute (µs/agent-step)"
                  " | jerk² (m²/s⁶) | path ratio | min clearance (m) | deadlocks | infeasible stops"
                  " | QP fail | paper S.R. | paper collisions | paper sim time (s)"
                  " | paper compute (ms) |" + "".join(f" {c} |" for c in extra),
                  "|" + "---|" * (17 + len(extra))]
        for r in sel:
            name = names.get(r["method"], r["method"])
            label = r["method"] if name == r["method"] else f"{r['method']} ({name})"
            lines.append(
                f"| {r['N']} | {label} | {r['runs']} | {r['success_rate']:.2g} | "
                f"{_pm(r['collisions_mean'], r['collisions_std'])} | "
                f"{_pm(r['sim_time_mean'], r['sim_time_std'])} | "
                f"{_pm(r['compute_us_mean'], r['compute_us_std'], 0)} | "
                f"{r['jerk_ms_mean']:.3g} | {r['path_ratio_mean']:.3f} | "
                f"{r['min_clearance']:.3f} | {r['deadlock_runs']} | {r['infeasible_stops']} | "
                f"{r['qp_failures']} | "
                + " | ".join("–" if r[k] is None else (f"{r[k]:g}" if isinstance(r[k], float)
                                                       else str(r[k]))
                             for k in ("paper_success_rate", "paper_collisions",
                                       "paper_sim_time", "paper_compute_ms"))
                + " |" + "".join(f" {r[c]:.4g} |" if c in r else " – |" for c in extra))
        lines.append("")
    return "\n".join(lines)
