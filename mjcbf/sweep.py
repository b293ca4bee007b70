"""Sweeps: methods x agent counts x seeds, one process per run, cached per run.

:func:`run_sweep` takes a list of :class:`RunSpec` and any
``concurrent.futures``-style executor (default: a local
``ProcessPoolExecutor`` with 2 workers). Each run is simulated by
:func:`execute` in a worker and written with :func:`mjcbf.sim.write_run` to
``OUT/<tag>/<method>/n<N>-s<seed>/`` (plus ``spec.json``). A run whose
directory already holds ``metrics.json`` and the same ``spec.json`` is read
back instead of simulated (``force=True`` reruns it); a run directory appears
atomically, so an interrupted sweep resumes where it stopped.

With the optional extra ``cluster`` (``pip install 'mjcbf[cluster]'``),
``--executor dask://HOST:PORT`` sends the runs to a Dask distributed
scheduler; the workers need mjcbf installed and the output directory on a
shared file system.

:func:`aggregate` turns the per-run metrics into one row per
``(tag, N, method)`` and :func:`format_markdown` / :func:`write_csv` write
the comparison table with the paper's Table II beside it.

CLI: ``mjcbf sweep --methods cbfvo,vo --agents 2,4,8,12 --seeds 10 --out runs/sweep``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import csv
import hashlib
import json
import math
import multiprocessing
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from .errors import MjcbfError

METHOD_ORDER = ("cbfvo", "vo", "rvo", "hvo", "ovvo", "cbf", "orca")
"""Row order of the table (unknown methods follow, sorted)."""

PAPER_NAMES = {"cbfvo": "Ours", "vo": "VO", "rvo": "RVO", "hvo": "hVO", "ovvo": "OVVO"}

PAPER_TABLE2: dict[tuple[int, str], tuple[float, str, str, str]] = {
    # (N, method): (S.R., collisions, simulation time [s], computation [ms]) — paper, Table II.
    (2, "cbfvo"): (1.0, "0.00±0.00", "15.28±0.06", "4.86±1.09"),
    (2, "vo"): (1.0, "0.00±0.00", "15.18±0.08", "3.84±0.70"),
    (2, "rvo"): (1.0, "0.00±0.00", "15.13±0.08", "3.64±0.50"),
    (2, "hvo"): (1.0, "0.00±0.00", "15.25±0.08", "5.00±0.00"),
    (2, "ovvo"): (1.0, "0.00±0.00", "17.66±0.34", "13.86±1.11"),
    (4, "cbfvo"): (1.0, "0.00±0.00", "17.39±0.76", "4.98±0.76"),
    (4, "vo"): (1.0, "0.00±0.00", "17.31±1.36", "10.82±0.60"),
    (4, "rvo"): (1.0, "0.00±0.00", "15.77±0.84", "10.32±0.72"),
    (4, "hvo"): (0.8, "0.00±0.00", "14.45±6.17", "5.60±0.00"),
    (4, "ovvo"): (1.0, "0.00±0.00", "30.62±8.22", "28.24±2.30"),
    (8, "cbfvo"): (1.0, "0.00±0.00", "21.2±0.82", "4.96±0.81"),
    (8, "vo"): (1.0, "0.80±1.40", "27.28±7.78", "12.70±4.73"),
    (8, "rvo"): (1.0, "0.00±0.00", "19.76±1.40", "18.11±0.70"),
    (8, "hvo"): (0.0, "0.00±0.00", "0.73±0.22", "6.99±0.26"),
    (8, "ovvo"): (0.6, "3.50±4.50", "29.69±16.43", "48.09±3.13"),
    (12, "cbfvo"): (1.0, "0.00±0.00", "25.38±1.91", "6.18±0.06"),
    (12, "vo"): (1.0, "15.00±6.78", "33.24±5.37", "17.30±6.37"),
    (12, "rvo"): (1.0, "0.30±0.95", "23.43±1.98", "24.94±1.12"),
    (12, "hvo"): (0.0, "0.00±0.00", "0.65±0.11", "7.90±0.60"),
    (12, "ovvo"): (0.0, "13.80±5.63", "29.80±26.06", "70.40±3.68"),
}

TIMING_KEYS = ("wall_time_s", "controller_time_us", "qp_time_us", "compute_us_per_agent_step",
               "versions")
"""Metrics that measure the machine, not the run; excluded from determinism checks."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        method: Controller name.
        agents: Number of agents (fills ``{n}`` in ``scene``).
        seed: Scene seed (start noise, sampling streams).
        scene: Scene file path (``{n}`` is replaced by ``agents``) or a
            built-in formation name (``circle``).
        overrides: ``--set`` assignments, e.g. ``("timestep=0.01",)``.
        tag: Name of the parameter setting; groups runs in the output tree.
    """

    method: str
    agents: int
    seed: int
    scene: str = "circle"
    overrides: tuple[str, ...] = ()
    tag: str = "default"

    @property
    def key(self) -> str:
        """Run directory relative to the sweep's output directory."""
        return f"{self.tag}/{self.method}/n{self.agents:02d}-s{self.seed:03d}"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["overrides"] = list(self.overrides)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunSpec":
        return cls(**{**d, "overrides": tuple(d.get("overrides", ()))})

    def load(self):
        """The scene of this run."""
        from .scene import builtin_scene, load_scene

        src: Any = self.scene.replace("{n}", str(self.agents))
        overrides = list(self.overrides)
        if Path(src).suffix:
            if "{n}" not in self.scene:
                overrides = [f"formation.agents={self.agents}"] + overrides
        else:
            src = builtin_scene(src, self.agents)
        return load_scene(src, overrides=overrides, seed=self.seed, method=self.method)


def grid(methods: Iterable[str], agents: Iterable[int], seeds: Iterable[int], *,
         scene: str = "circle", overrides: Sequence[str] = (), tag: str | None = None
         ) -> list[RunSpec]:
    """The specs of methods x agents x seeds (file paths made absolute)."""
    if Path(scene).suffix:
        scene = str(Path(scene).resolve())
    overrides = tuple(overrides)
    tag = tag or default_tag(overrides)
    return [RunSpec(m, int(n), int(s), scene, overrides, tag)
            for n in agents for m in methods for s in seeds]


def default_tag(overrides: Sequence[str]) -> str:
    """``default`` without overrides, else a short hash of them."""
    if not overrides:
        return "default"
    return "set-" + hashlib.sha1("\n".join(overrides).encode()).hexdigest()[:8]


# ---------------------------------------------------------------------------
# One run (executed in a worker).


def execute(spec: RunSpec, run_dir: str) -> dict[str, Any]:
    """Simulate one run, write its directory, return its metrics (no event list)."""
    from . import plugins  # noqa: F401  (methods and scene tables in a fresh worker)
    from .sim import run, write_run

    scene = spec.load()
    result = run(scene)
    doc = json.dumps(spec.to_dict(), indent=2) + "\n"
    write_run(result, scene, Path(run_dir),
              extra_files={"spec.json": lambda p: p.write_text(doc)})
    return _slim(result.metrics)


def _slim(metrics: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in metrics.items() if k != "contact_events"}


def cached(spec: RunSpec, out: Path) -> dict[str, Any] | None:
    """Metrics of a finished run with the same spec in ``out``, else ``None``."""
    d = Path(out) / spec.key
    try:
        stored = json.loads((d / "spec.json").read_text())
        metrics = json.loads((d / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    return _slim(metrics) if stored == spec.to_dict() else None


# ---------------------------------------------------------------------------
# The sweep.


@dataclass
class SweepResult:
    """Results of :func:`run_sweep`.

    Attributes:
        records: ``(spec, metrics)`` in the order of the specs.
        simulated: Runs simulated now.
        reused: Runs read from the cache.
        wall_s: Wall time of the sweep, in [s].
    """

    records: list[tuple[RunSpec, dict[str, Any]]] = field(default_factory=list)
    simulated: int = 0
    reused: int = 0
    wall_s: float = 0.0


def local_pool(workers: int = 2) -> cf.ProcessPoolExecutor:
    """A process pool of ``workers`` processes (spawned: no state forked from
    a parent that may hold a GL context or MuJoCo callbacks)."""
    return cf.ProcessPoolExecutor(max_workers=workers,
                                  mp_context=multiprocessing.get_context("spawn"))


@contextlib.contextmanager
def open_executor(address: str = "local", workers: int = 2) -> Iterator[cf.Executor]:
    """``local`` -> a process pool; ``dask://HOST:PORT`` -> a Dask client's executor."""
    if address == "local":
        with local_pool(workers) as pool:
            yield pool
        return
    if not address.startswith("dask://"):
        raise MjcbfError(f"--executor: expected 'local' or 'dask://HOST:PORT', got {address!r}")
    try:
        from distributed import Client
    except ModuleNotFoundError:
        raise MjcbfError("--executor: dask needs the extra: pip install 'mjcbf[cluster]'"
                         ) from None
    try:
        client = Client("tcp://" + address[len("dask://"):], timeout=10)
    except OSError as exc:
        raise MjcbfError(f"--executor: cannot reach the Dask scheduler at {address} ({exc})"
                         ) from None
    try:
        yield client.get_executor()
    finally:
        client.close()


def run_sweep(specs: Sequence[RunSpec], out: Path, *, executor: cf.Executor | None = None,
              workers: int = 2, force: bool = False, progress: bool = True,
              runner: Callable[[RunSpec, str], dict[str, Any]] = execute) -> SweepResult:
    """Run every spec not cached in ``out`` (all with ``force``) on ``executor``.

    Args:
        specs: The runs.
        out: Output directory (one sub-directory per run).
        executor: Any ``concurrent.futures``-style executor; ``None`` makes a
            local process pool of ``workers`` processes for this call.
        workers: Size of that pool.
        force: Rerun cached runs.
        progress: Show a tqdm progress bar.
        runner: The function run per spec, ``runner(spec, run_dir) -> metrics``.

    Returns:
        A :class:`SweepResult`.
    """
    out = Path(out).resolve()
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise MjcbfError("sweep: two runs share a directory (duplicate method/N/seed/tag)")
    t0 = time.perf_counter()
    result = SweepResult()
    metrics: dict[str, dict[str, Any]] = {}
    todo = []
    for s in specs:
        m = None if force else cached(s, out)
        if m is None:
            todo.append(s)
        else:
            metrics[s.key] = m
    result.reused = len(specs) - len(todo)
    if todo:
        out.mkdir(parents=True, exist_ok=True)
        own = executor is None
        ex = local_pool(workers) if own else executor
        try:
            futures = {ex.submit(runner, s, str(out / s.key)): s for s in todo}
            bar = _bar(len(todo), progress)
            try:
                for fut in cf.as_completed(futures):
                    s = futures[fut]
                    try:
                        metrics[s.key] = fut.result()
                    except MjcbfError as exc:
                        raise MjcbfError(f"sweep: run {s.key}: {exc}") from None
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix_str(s.key, refresh=False)
            finally:
                if bar is not None:
                    bar.close()
        finally:
            if own:
                ex.shutdown(wait=True, cancel_futures=True)
    result.simulated = len(todo)
    result.records = [(s, metrics[s.key]) for s in specs]
    result.wall_s = time.perf_counter() - t0
    return result


def _bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="sweep", unit="run")


# ---------------------------------------------------------------------------
# The table.


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else 0.0


def _order(method: str) -> tuple[int, str]:
    return (METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER), method)


def aggregate(records: Sequence[tuple[RunSpec, dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per ``(tag, N, method)``: means, sample stds (ddof 1) and counts.

    ``sim_time`` is the simulated time when the run ended (all agents at their
    goals, infeasibility stop, or the 60 s limit), the paper's "simulation time".
    """
    groups: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for spec, m in records:
        groups.setdefault((spec.tag, spec.agents, spec.method), []).append(m)
    rows = []
    for (tag, n, method), ms in sorted(groups.items(),
                                       key=lambda kv: (kv[0][0], kv[0][1], _order(kv[0][2]))):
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
        paper = PAPER_TABLE2.get((n, method))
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


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else
                            (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]))
                        for k in CSV_COLUMNS})


def _pm(m: float, s: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(m) else f"{m:.{digits}f}±{s:.{digits}f}"


def format_markdown(rows: Sequence[dict[str, Any]], *, title: str = "",
                    command: str = "", notes: str = "") -> str:
    """The comparison table as markdown (ours, then the paper's Table II)."""
    lines = []
    if title:
        lines += [f"# {title}", ""]
    if command:
        lines += ["Produced by:", "", "```", command, "```", ""]
    if notes:
        lines += [notes.rstrip(), ""]
    for tag in dict.fromkeys(r["tag"] for r in rows):
        sel = [r for r in rows if r["tag"] == tag]
        lines += [f"## Setting `{tag}` (dt = {sel[0]['timestep']} s, "
                  f"alpha_vo = {sel[0]['alpha_vo']:g})", "",
                  "| N | method | runs | S.R. | collisions | sim time (s) | compute (µs/agent-step)"
                  " | jerk² (m²/s⁶) | path ratio | min clearance (m) | deadlocks | infeasible stops"
                  " | QP fail | paper S.R. | paper collisions | paper sim time (s)"
                  " | paper compute (ms) |",
                  "|" + "---|" * 17]
        for r in sel:
            name = PAPER_NAMES.get(r["method"], r["method"])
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
                + " |")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# CLI: mjcbf sweep.


def _int_list(text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}")


def configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("--methods", default="cbfvo,vo,rvo,hvo,ovvo,cbf,orca",
                   help="comma-separated methods (default: all of the table)")
    p.add_argument("--agents", type=_int_list, default=[2, 4, 8, 12],
                   help="comma-separated agent counts (default 2,4,8,12)")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..SEEDS-1 (default 10)")
    p.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--scene", default="circle",
                   help="scene file, '{n}' replaced by the agent count "
                        "(e.g. scenes/circle{n}.toml), or a built-in formation (default circle)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="scene override for every run")
    p.add_argument("--tag", default=None, help="name of this parameter setting "
                                               "(default: 'default' or a hash of --set)")
    p.add_argument("--out", type=Path, default=Path("runs/sweep"),
                   help="cache directory of the runs (default runs/sweep)")
    p.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    p.add_argument("--executor", default="local",
                   help="'local' (process pool) or dask://HOST:PORT (extra 'cluster')")
    p.add_argument("--force", action="store_true", help="rerun cached runs")
    p.add_argument("--table", type=Path, default=None, help="write the markdown table here")
    p.add_argument("--csv", type=Path, default=None, help="write the CSV table here")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")


def handle_sweep(args: argparse.Namespace) -> int:
    from .controllers import method_names

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in method_names()]
    if unknown:
        raise MjcbfError(f"--methods: unknown {', '.join(unknown)} "
                         f"(valid: {', '.join(method_names())})")
    if args.seeds < 1 or args.first_seed < 0:
        raise MjcbfError("--seeds: must be >= 1 (and --first-seed >= 0)")
    if args.workers < 1:
        raise MjcbfError(f"--workers: must be >= 1, got {args.workers}")
    if any(n < 1 for n in args.agents):
        raise MjcbfError("--agents: every count must be >= 1")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    specs = grid(methods, args.agents, seeds, scene=args.scene, overrides=args.overrides,
                 tag=args.tag)
    specs[0].load()  # fail on a bad scene or override before starting workers
    with open_executor(args.executor, args.workers) as ex:
        res = run_sweep(specs, args.out, executor=ex, force=args.force,
                        progress=not args.quiet)
    rows = aggregate(res.records)
    import shlex
    import sys

    command = "mjcbf " + " ".join(shlex.quote(a) for a in sys.argv[1:]) \
        if sys.argv and sys.argv[0].endswith("mjcbf") else ""
    text = format_markdown(rows, command=command)
    if args.table:
        args.table.parent.mkdir(parents=True, exist_ok=True)
        args.table.write_text(text)
    if args.csv:
        write_csv(rows, args.csv)
    if not args.quiet:
        print(text)
        print(f"{res.simulated} runs simulated, {res.reused} reused from {args.out}, "
              f"{res.wall_s:.1f} s")
    return 0

