"""Sweep runner: determinism, the cache on run directories, executors (local
pool, Dask), the pool loop's progress report and Ctrl-C."""

import concurrent.futures as cf
import threading
from pathlib import Path

import pytest

from mjcbf.errors import MjcbfError
from mjcbf.experiments import (TIMING_KEYS, grid, open_executor, run_sweep, run_tasks)
from mjcbf.experiments import runner as runner_mod
from mjcbf.rundir import MARKER

SCENE = str(Path(__file__).resolve().parents[1] / "scenes" / "circle{n}.toml")
SHORT = ("duration=4",)


class InlineExecutor(cf.Executor):
    """Runs every submission at once in this process and counts them."""

    def __init__(self):
        self.submitted = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        fut = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller like a pool
            fut.set_exception(exc)
        return fut


def _comparable(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def _specs():
    return grid(["vo"], [2], [0, 1], scene=SCENE, overrides=SHORT, tag="t")


def _fake_metrics(spec, run_dir):
    return {"key": spec.key}


@pytest.mark.slow
def test_local_pool_deterministic_and_cached_rerun_simulates_nothing(tmp_path):
    specs = _specs()
    first = run_sweep(specs, tmp_path / "a", workers=2, progress=False)
    assert first.simulated == 2 and first.reused == 0
    again = run_sweep(specs, tmp_path / "b", workers=2, progress=False)
    for (_, m1), (_, m2) in zip(first.records, again.records):
        assert _comparable(m1) == _comparable(m2)
    assert first.records[0][1]["seed"] == 0 and first.records[1][1]["seed"] == 1
    assert _comparable(first.records[0][1]) != _comparable(first.records[1][1])
    run_dir = tmp_path / "a" / specs[0].key
    assert (run_dir / MARKER).is_file() and (run_dir / "spec.json").is_file()

    def must_not_run(spec, run_dir):
        raise AssertionError(f"simulated {spec.key} although cached")

    ex = InlineExecutor()
    cached = run_sweep(specs, tmp_path / "a", executor=ex, progress=False, runner=must_not_run)
    assert ex.submitted == 0 and cached.simulated == 0 and cached.reused == 2
    assert [m for _, m in cached.records] == [m for _, m in first.records]
    # force reruns everything and replaces the marked run directories.
    before = (run_dir / "metrics.json").stat().st_mtime_ns
    forced = run_sweep(specs, tmp_path / "a", executor=ex, force=True, progress=False)
    assert ex.submitted == 2 and forced.simulated == 2
    assert (run_dir / "metrics.json").stat().st_mtime_ns >= before
    assert sorted(p.name for p in (tmp_path / "a" / "t" / "vo").iterdir()) == \
        ["n02-s000", "n02-s001"]   # replaced in place, no leftovers beside them


def test_changed_spec_is_not_reused(tmp_path):
    ex = InlineExecutor()
    calls = []

    def fake(spec, run_dir):
        calls.append(spec.key)
        return runner_mod.execute(spec, run_dir)

    run_sweep(_specs()[:1], tmp_path, executor=ex, progress=False, runner=fake)
    changed = grid(["vo"], [2], [0], scene=SCENE, overrides=("duration=3",), tag="t")
    res = run_sweep(changed, tmp_path, executor=ex, progress=False, runner=fake)
    assert res.simulated == 1 and len(calls) == 2
    assert res.records[0][1]["sim_time"] == pytest.approx(3.0)


def test_foreign_files_in_the_cache_fail_before_any_run(tmp_path):
    specs = _specs()
    ex = InlineExecutor()
    (tmp_path / specs[1].key).mkdir(parents=True)
    (tmp_path / specs[1].key / "notes.txt").write_text("mine")
    with pytest.raises(MjcbfError, match="not a mjcbf run directory"):
        run_sweep(specs, tmp_path, executor=ex, progress=False, runner=_fake_metrics)
    assert ex.submitted == 0 and (tmp_path / specs[1].key / "notes.txt").read_text() == "mine"
    (tmp_path / "file").write_text("x")
    with pytest.raises(MjcbfError, match="--out: .* is not a directory"):
        run_sweep(specs, tmp_path / "file", executor=ex, progress=False, runner=_fake_metrics)
    assert ex.submitted == 0


def test_run_error_names_the_run(tmp_path):
    def bad(spec, run_dir):
        raise MjcbfError("method: broken")

    with pytest.raises(MjcbfError, match=r"^sweep: run t/vo/n02-s000: method: broken$"):
        run_sweep(_specs()[:1], tmp_path, executor=InlineExecutor(), progress=False,
                  runner=bad)


def test_progress_off_a_terminal_is_one_plain_line_per_run(tmp_path, capsys):
    res = run_sweep(_specs(), tmp_path, executor=InlineExecutor(), progress=True,
                    runner=_fake_metrics)
    assert res.simulated == 2
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert len(lines) == 2 and lines[0].startswith("sweep: 1/2 t/vo/n02-s00")
    assert lines[1].startswith("sweep: 2/2 ")
    run_sweep(_specs(), tmp_path / "q", executor=InlineExecutor(), progress=False,
              runner=_fake_metrics)
    assert capsys.readouterr().err == ""


def test_run_tasks_orders_results_and_reports_each(tmp_path):
    seen = []
    got = run_tasks(pow, [(2, 3), (3, 2), (5, 0)], executor=InlineExecutor(),
                    on_result=lambda i, r: seen.append((i, r)))
    assert got == [8, 9, 1] and sorted(seen) == [(0, 8), (1, 9), (2, 1)]
    assert run_tasks(pow, [], executor=InlineExecutor()) == []


def test_run_tasks_local_pool_keeps_task_order():
    assert run_tasks(divmod, [(7, 2), (9, 4), (1, 1)], workers=2) == [(3, 1), (2, 1), (1, 0)]


class _InterruptingExecutor(cf.Executor):
    """Task 0 raises KeyboardInterrupt at once (as Ctrl-C would in the wait);
    task 1 is running and finishes shortly after; task 2 is still queued."""

    def __init__(self):
        self.futures = []

    def submit(self, fn, /, *args, **kwargs):
        fut = cf.Future()
        k = len(self.futures)
        self.futures.append(fut)
        if k == 0:
            fut.set_exception(KeyboardInterrupt())
        elif k == 1:
            fut.set_running_or_notify_cancel()
            threading.Timer(0.05, fut.set_result, args=("late",)).start()
        return fut


def test_ctrl_c_waits_for_running_runs_and_says_so(capsys):
    ex = _InterruptingExecutor()
    with pytest.raises(KeyboardInterrupt):
        run_tasks(pow, [(1, 1), (2, 2), (3, 3)], executor=ex, name="sweep")
    err = capsys.readouterr().err
    assert err == ("sweep: interrupted: waiting for 1 running run to finish "
                   "(Ctrl-C again to abandon them)\n")
    assert ex.futures[1].result() == "late" and ex.futures[2].cancelled()


def test_local_pool_workers_and_executor_address_errors():
    pool = runner_mod.local_pool(3)
    try:
        assert pool.workers == 3
    finally:
        pool.shutdown()
    with pytest.raises(MjcbfError, match="--executor: expected 'local' or 'dask://HOST:PORT'"):
        with open_executor("ftp://x"):
            pass


@pytest.mark.slow
def test_dask_local_cluster_matches_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed",
                                      reason="dask distributed (extra 'cluster') not installed")
    specs = _specs()
    local = run_sweep(specs, tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = run_sweep(specs, tmp_path / "dask", executor=client.get_executor(),
                           progress=False)
        # The CLI's address form, dask://HOST:PORT, reaches the same scheduler.
        address = "dask://" + cluster.scheduler_address.removeprefix("tcp://")
        with open_executor(address) as ex:
            by_address = run_sweep(specs[:1], tmp_path / "addr", executor=ex, progress=False)
    assert remote.simulated == 2 and by_address.simulated == 1
    for (_, m1), (_, m2) in zip(local.records, remote.records):
        assert _comparable(m1) == _comparable(m2)
    assert _comparable(by_address.records[0][1]) == _comparable(local.records[0][1])
