"""Running many simulations: one process per run, on a local process pool or
any ``concurrent.futures``-style executor (a Dask client's, for a cluster).

:func:`run_tasks` is the one pool loop (progress, Ctrl-C, errors) used by
:func:`run_sweep` and by the result scripts. :func:`run_sweep` runs
:class:`~mjcbf.experiments.spec.RunSpec` s with :func:`execute`, which writes
each run with :func:`mjcbf.sim.write_run` to ``OUT/<tag>/<method>/n<N>-s<seed>/``
(plus ``spec.json``). A run whose directory already holds ``metrics.json``
and the same ``spec.json`` is read back instead of simulated (``force=True``
reruns it and replaces the directory); a run directory appears whole or not
at all (:mod:`mjcbf.rundir`), so an interrupted sweep resumes where it stopped.

With the optional extra ``cluster`` (``pip install 'mjcbf[cluster]'``),
``open_executor("dask://HOST:PORT")`` sends the runs to a Dask distributed
scheduler; the workers need mjcbf installed and the output directory on a
shared file system.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TypeVar

from ..errors import MjcbfError
from .checks import check_out_dir
from .spec import RunSpec

R = TypeVar("R")

TIMING_KEYS = ("wall_time_s", "controller_time_us", "qp_time_us", "compute_us_per_agent_step",
               "versions")
"""Metrics that measure the machine, not the run; excluded from determinism checks."""


# ---------------------------------------------------------------------------
# One run (executed in a worker).


def execute(spec: RunSpec, run_dir: str) -> dict[str, Any]:
    """Simulate one run, write its directory, return its metrics (no event list)."""
    from ..sim import run, write_run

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
# Executors.


class LocalPool(cf.ProcessPoolExecutor):
    """A process pool whose workers ignore Ctrl-C (the parent decides whether
    running runs finish or are abandoned) and can be terminated."""

    @property
    def workers(self) -> int:
        """Number of worker processes."""
        return self._max_workers

    def _spawn_process(self) -> None:  # ProcessPoolExecutor's hook, one worker per call
        with _sigint_ignored():
            super()._spawn_process()  # type: ignore[misc]

    def abandon(self) -> None:
        """Terminate the worker processes (their runs are lost)."""
        for proc in list((getattr(self, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                proc.terminate()


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    # Spawned workers inherit an ignored SIGINT across exec, so a Ctrl-C while
    # they import mjcbf neither kills them nor prints their tracebacks.
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def local_pool(workers: int = 2) -> LocalPool:
    """A process pool of ``workers`` processes (spawned: no state forked from
    a parent that may hold a GL context or MuJoCo callbacks)."""
    return LocalPool(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                     initializer=_ignore_sigint)


def check_executor(address: str) -> None:
    """Fail (one line) if ``address`` is neither ``local`` nor ``dask://HOST:PORT``
    with Dask installed; connects to nothing."""
    if address == "local":
        return
    if not address.startswith("dask://"):
        raise MjcbfError(f"--executor: expected 'local' or 'dask://HOST:PORT', got {address!r}")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MjcbfError("--executor: dask needs the extra: pip install 'mjcbf[cluster]'"
                         ) from None


@contextlib.contextmanager
def open_executor(address: str = "local", workers: int = 2) -> Iterator[cf.Executor]:
    """``local`` -> a process pool; ``dask://HOST:PORT`` -> a Dask client's executor."""
    check_executor(address)
    if address == "local":
        with local_pool(workers) as pool:
            yield pool
        return
    from distributed import Client

    try:
        client = Client("tcp://" + address[len("dask://"):], timeout=10)
    except OSError as exc:
        raise MjcbfError(f"--executor: cannot reach the Dask scheduler at {address} ({exc})"
                         ) from None
    try:
        yield client.get_executor()
    finally:
        client.close()


# ---------------------------------------------------------------------------
# The pool loop.


class _Progress:
    """A tqdm bar on a terminal; elsewhere one plain line per finished run."""

    def __init__(self, total: int, name: str, enabled: bool):
        self.total, self.name, self.done = total, name, 0
        self.t0 = time.perf_counter()
        self.bar = None
        self.enabled = enabled and total > 0
        if self.enabled and _is_terminal(sys.stderr):
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=name, unit="run")

    def update(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(label, refresh=False)
        else:
            print(f"{self.name}: {self.done}/{self.total} {label} "
                  f"({time.perf_counter() - self.t0:.0f} s)", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def run_tasks(fn: Callable[..., R], tasks: Sequence[tuple], *,
              executor: cf.Executor | None = None, workers: int = 2, progress: bool = False,
              name: str = "runs", labels: Sequence[str] | None = None,
              on_result: Callable[[int, R], None] | None = None) -> list[R]:
    """``[fn(*task) for task in tasks]``, each call in a worker.

    Args:
        fn: A picklable (module-level) function.
        tasks: Argument tuples, one per call.
        executor: Any ``concurrent.futures``-style executor; ``None`` makes a
            :func:`local_pool` of ``workers`` processes for this call.
        workers: Size of that pool.
        progress: Report each finished call on stderr: a progress bar on a
            terminal, else one plain line per call.
        name: What the progress lines and errors start with.
        labels: One label per task for progress and errors (default: its index).
        on_result: Called as ``on_result(index, result)`` in this process as
            each call finishes (in the order they finish).

    Returns:
        The results in the order of ``tasks``.

    Raises:
        MjcbfError: ``<name>: run <label>: <message>`` if a call raised one;
            the calls not started yet are cancelled.
        KeyboardInterrupt: On Ctrl-C, after the calls already running have
            finished (a second Ctrl-C abandons them).
    """
    labels = list(labels) if labels is not None else [str(i) for i in range(len(tasks))]
    results: dict[int, R] = {}
    if not tasks:
        return []
    own = executor is None
    ex = local_pool(workers) if own else executor
    # A local pool gets no more calls than it has workers, so every call
    # submitted is running (Ctrl-C then waits for exactly those).
    window = getattr(ex, "workers", None) or len(tasks)
    queue = iter(enumerate(tasks))
    in_flight: dict[cf.Future, int] = {}
    abandoned = False

    def fill() -> None:
        for i, task in queue:
            in_flight[ex.submit(fn, *task)] = i
            if len(in_flight) >= window:
                return

    bar = _Progress(len(tasks), name, progress)
    try:
        fill()
        while in_flight:
            finished, _ = cf.wait(list(in_flight), return_when=cf.FIRST_COMPLETED)
            for fut in sorted(finished, key=in_flight.__getitem__):
                i = in_flight.pop(fut)
                try:
                    results[i] = fut.result()
                except MjcbfError as exc:
                    raise MjcbfError(f"{name}: run {labels[i]}: {exc}") from None
                except cf.BrokenExecutor as exc:
                    raise MjcbfError(f"{name}: run {labels[i]}: its worker process died "
                                     f"({exc})") from None
                bar.update(labels[i])
                if on_result is not None:
                    on_result(i, results[i])
            fill()
    except KeyboardInterrupt:
        bar.close()
        abandoned = not _finish_running(in_flight, ex, name)
        raise
    except BaseException:
        for f in in_flight:
            f.cancel()
        raise
    finally:
        bar.close()
        if own:
            ex.shutdown(wait=not abandoned, cancel_futures=True)
    return [results[i] for i in range(len(tasks))]


def _finish_running(futures: dict[cf.Future, int], ex: cf.Executor, name: str) -> bool:
    """After Ctrl-C: cancel the calls not started, wait for the running ones.
    Returns ``False`` if a second Ctrl-C abandoned them."""
    running = [f for f in futures if not f.done() and not f.cancel()]
    if not running:
        return True
    s = "" if len(running) == 1 else "s"
    print(f"{name}: interrupted: waiting for {len(running)} running run{s} to finish "
          f"(Ctrl-C again to abandon them)", file=sys.stderr, flush=True)
    try:
        cf.wait(running)
    except KeyboardInterrupt:
        abandon = getattr(ex, "abandon", None)
        if abandon is not None:
            abandon()
        return False
    return True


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


def run_sweep(specs: Sequence[RunSpec], out: Path, *, executor: cf.Executor | None = None,
              workers: int = 2, force: bool = False, progress: bool = True,
              runner: Callable[[RunSpec, str], dict[str, Any]] = execute) -> SweepResult:
    """Run every spec not cached in ``out`` (all with ``force``) on ``executor``.

    Every run directory to be written is checked (:func:`mjcbf.rundir.check_run_dir`)
    before the first run starts.

    Args:
        specs: The runs.
        out: Output directory (one sub-directory per run).
        executor: Any ``concurrent.futures``-style executor; ``None`` makes a
            local process pool of ``workers`` processes for this call.
        workers: Size of that pool.
        force: Rerun cached runs.
        progress: Report finished runs on stderr (a progress bar on a terminal,
            else one line per run).
        runner: The function run per spec, ``runner(spec, run_dir) -> metrics``.

    Returns:
        A :class:`SweepResult`.
    """
    from ..rundir import check_run_dir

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
        check_out_dir(out)
        for s in todo:
            check_run_dir(out / s.key)
        out.mkdir(parents=True, exist_ok=True)
        done = run_tasks(runner, [(s, str(out / s.key)) for s in todo], executor=executor,
                         workers=workers, progress=progress, name="sweep",
                         labels=[s.key for s in todo])
        metrics.update((s.key, m) for s, m in zip(todo, done))
    result.simulated = len(todo)
    result.records = [(s, metrics[s.key]) for s in specs]
    result.wall_s = time.perf_counter() - t0
    return result
