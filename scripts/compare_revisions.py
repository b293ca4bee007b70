"""Controller speed of this tree against another git revision, measured in one run.

``scripts/bench.py --against REV`` calls :func:`compare`. REV is checked out
into a temporary ``git worktree`` (removed afterwards, also on an error,
Ctrl-C or SIGTERM); each timed run is a fresh subprocess whose ``mjcbf`` is
imported from one tree only (``PYTHONPATH=<tree>``, ``python -P``, and a
check of ``mjcbf.__file__``). The runs of the two trees alternate
(REV, current, REV, current, ...) so that the machine's load drifts over both
alike; the ratio compares the medians.

The probe in each subprocess uses only ``mjcbf.load_scene``, ``mjcbf.run`` and
the ``controller_time_us`` / ``compute_us_per_agent_step`` metrics, which every
revision since the scene-file API has, so the same probe runs on old and new
layouts. Each subprocess first runs two short untimed scenes (circle12 and a
50-agent crossing), so neither numba compilation nor loading its cache is
timed; each tree is warmed once beforehand so its numba cache exists.

Run directly, this file is the probe: ``python -P compare_revisions.py probe
JSON`` prints one line ``PROBE {...}``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("circle12", "crossing1000")
WARM = [("circle12", ["duration=1.0"]),
        ("crossing1000", ["formation.agents=50", "duration=0.5"])]
"""Untimed in-process runs before the timed one: ``(scene file stem, overrides)``."""
CHECK_KEYS = ("collisions", "episode_time", "min_clearance", "qp_solves")
"""Metrics that must agree between the trees (the same work was timed)."""


def probe(job: dict) -> dict:
    """Run the warm-up scenes, then the timed one; metrics of the timed run."""
    import mjcbf

    for stem, overrides in job["warm"]:
        mjcbf.run(mjcbf.load_scene(Path(job["scenes_dir"]) / f"{stem}.toml",
                                   overrides=overrides))
    if job.get("scene") is None:
        return {"mjcbf": mjcbf.__file__}
    scene = mjcbf.load_scene(Path(job["scenes_dir"]) / f"{job['scene']}.toml",
                             overrides=job["overrides"])
    m = mjcbf.run(scene).metrics
    return {"mjcbf": mjcbf.__file__, "steps": m["steps"],
            "ctrl_us": float(m["controller_time_us"]["mean"]),
            "compute_us": float(m["compute_us_per_agent_step"]),
            "check": [m.get(k) for k in CHECK_KEYS]}


def run_probe(tree: Path, job: dict) -> dict:
    """One probe subprocess importing ``mjcbf`` from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), MUJOCO_GL="egl")
    with tempfile.TemporaryDirectory(prefix="mjcbf-probe-") as cwd:
        res = subprocess.run([sys.executable, "-P", str(Path(__file__).resolve()), "probe",
                              json.dumps(job)], cwd=cwd, env=env, text=True,
                             capture_output=True)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("PROBE ")]
    if res.returncode != 0 or not lines:
        tail = (res.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"probe in {tree} failed (exit {res.returncode}): {tail}")
    out = json.loads(lines[-1][len("PROBE "):])
    want = (tree / "mjcbf").resolve()
    if Path(out["mjcbf"]).resolve().parent != want:
        raise RuntimeError(f"probe for {tree} imported mjcbf from {out['mjcbf']}, not {want}")
    return out


def _git(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], text=True, capture_output=True,
                          check=check)


def describe(rev: str | None) -> str:
    """``rev`` as ``name (short sha)``; None is the working tree."""
    if rev is None:
        head = _git("rev-parse", "--short", "HEAD").stdout.strip()
        dirty = _git("status", "--porcelain", "--", "mjcbf").stdout.strip()
        return f"working tree (HEAD {head}" + (", uncommitted changes in mjcbf/)" if dirty
                                                 else ", clean)")
    return f"{rev} ({_git('rev-parse', '--short', rev).stdout.strip()})"


@contextlib.contextmanager
def worktree(rev: str):
    """A detached ``git worktree`` of ``rev`` in a temporary directory, removed on exit."""
    if _git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}", check=False).returncode:
        raise SystemExit(f"bench.py: --against {rev}: not a git revision of {ROOT}")
    tmp = Path(tempfile.mkdtemp(prefix="mjcbf-against-"))
    path = tmp / "tree"
    # SIGTERM and SIGHUP end the run like Ctrl-C does, so the finally below runs.
    previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        _git("worktree", "add", "--detach", str(path), rev)
        yield path
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if _git("worktree", "remove", "--force", str(path), check=False).returncode:
            shutil.rmtree(path, ignore_errors=True)
            _git("worktree", "prune", check=False)
        shutil.rmtree(tmp, ignore_errors=True)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _scene_jobs(steps: int, scenes: tuple[str, ...] = SCENES) -> dict[str, list[str]]:
    """Overrides of the timed runs: crossing1000 for ``steps`` steps, every
    other scene whole."""
    doc = tomllib.loads((ROOT / "scenes" / "crossing1000.toml").read_text())
    return {s: [f"duration={steps * doc['timestep']!r}"] if s == "crossing1000" else []
            for s in scenes}


def _warm(scenes: tuple[str, ...]) -> list[tuple[str, list[str]]]:
    """:data:`WARM`, and half a second of each other timed scene (its vehicle's
    kernels: neither compiling nor loading them is timed)."""
    stems = {stem for stem, _ in WARM}
    return WARM + [(s, ["duration=0.5"]) for s in scenes if s not in stems]


def _changed_inputs(rev: str, scenes: tuple[str, ...] = SCENES) -> list[str]:
    """Scene and model files that differ between ``rev`` and the working tree."""
    paths = [f"scenes/{s}.toml" for s in scenes] + ["models"]
    out = _git("diff", "--name-only", rev, "--", *paths, check=False).stdout
    return out.split()


def compare(against: str, current: str | None = None, repeats: int = 5, steps: int = 200,
            max_ratio: float = 1.05, log=print, overrides: tuple[str, ...] = (),
            scenes: tuple[str, ...] = SCENES) -> bool:
    """Time both trees, alternating; print per-run times and the median ratios.

    Args:
        against: The git revision compared with.
        current: A git revision for the other side, or None for the working tree.
        repeats: Timed runs per scene and tree (at least 3).
        steps: Control steps of the crossing1000 runs.
        max_ratio: The acceptance bound printed with each ratio.
        overrides: ``--set`` assignments added to every timed scene of both
            trees (e.g. ``params.qp_solver="exact"``).
        scenes: The timed scenes (file stems under ``scenes/``).

    Returns:
        Whether every ratio (median controller time, current / against) is at
        most ``max_ratio``.
    """
    repeats = max(repeats, 3)
    jobs = {k: v + list(overrides) for k, v in _scene_jobs(steps, scenes).items()}
    warm = _warm(scenes)
    with contextlib.ExitStack() as stack:
        old = stack.enter_context(worktree(against))
        new = ROOT if current is None else stack.enter_context(worktree(current))
        trees = {"against": old, "current": new}
        names = {"against": describe(against), "current": describe(current)}
        log(f"current: {names['current']}, mjcbf from {new}/mjcbf")
        log(f"against: {names['against']}, mjcbf from {old}/mjcbf (temporary worktree)")
        changed = _changed_inputs(against, scenes) if current is None else []
        if changed:
            log(f"note: inputs differ between the trees: {', '.join(changed)} "
                "(each tree reads its own)")
        log(f"{os.cpu_count()} logical cores; load average {_load()} at start")
        t0 = time.perf_counter()
        for tree in trees.values():  # compiles into each tree's numba cache
            run_probe(tree, {"warm": warm, "scenes_dir": str(tree / "scenes"), "scene": None})
        log(f"warm-up of both trees: {time.perf_counter() - t0:.0f} s")
        runs: dict[str, dict[str, list[dict]]] = {s: {"against": [], "current": []}
                                                  for s in scenes}
        for r in range(repeats):
            for scene in scenes:
                for side, tree in trees.items():
                    job = {"warm": warm, "scenes_dir": str(tree / "scenes"), "scene": scene,
                           "overrides": jobs[scene]}
                    runs[scene][side].append(run_probe(tree, job))
            print(f"  repeat {r + 1}/{repeats} done, load average {_load()}", file=sys.stderr,
                  flush=True)
    log(f"load average {_load()} at end; {time.perf_counter() - t0:.0f} s in all")
    return _report(runs, against, max_ratio, log)


def _report(runs, against: str, max_ratio: float, log) -> bool:
    ok = True
    log("")
    log(f"Controller time per agent-step [us] (metrics controller_time_us.mean), each run "
        f"in order; ratio = median(current) / median({against})")
    for scene, sides in runs.items():
        n = sides["current"][0]["steps"]
        what = "N = 1000, first" if scene == "crossing1000" else "full episode"
        log(f"{scene} ({what} {n} steps):")
        med = {}
        for side in ("against", "current"):
            ctrl = [p["ctrl_us"] for p in sides[side]]
            comp = [p["compute_us"] for p in sides[side]]
            med[side] = (statistics.median(ctrl), statistics.median(comp))
            label = against if side == "against" else "current"
            log(f"  {label:>10}: " + " ".join(f"{x:.2f}" for x in ctrl)
                + f"  median {med[side][0]:.2f} (compute_us_per_agent_step median "
                  f"{med[side][1]:.2f})")
        ratio = med["current"][0] / med["against"][0]
        ratio_c = med["current"][1] / med["against"][1]
        ok &= ratio <= max_ratio
        log(f"  ratio current / {against}: {ratio:.3f} (compute_us_per_agent_step "
            f"{ratio_c:.3f}); <= {max_ratio}: {'yes' if ratio <= max_ratio else 'NO'}")
        # Other processes only ever slow a run down: the fastest runs are the
        # least disturbed (shown, not tested).
        fast = {side: min(p["ctrl_us"] for p in sides[side]) for side in sides}
        log(f"  fastest runs: {fast['current']:.2f} / {fast['against']:.2f} = "
            f"{fast['current'] / fast['against']:.3f}")
        checks = {json.dumps(p["check"]) for side in sides.values() for p in side}
        if len(checks) > 1:
            log(f"  warning: the runs differ in {', '.join(CHECK_KEYS)}: {sorted(checks)}")
    return ok


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


if __name__ == "__main__" and sys.argv[1:2] == ["probe"]:
    print("PROBE " + json.dumps(probe(json.loads(sys.argv[2]))), flush=True)
elif __name__ == "__main__":
    # (not a command of its own: bench.py --against is; help says so)
    print("usage: python scripts/bench.py --against REV [--against-scenes ...] "
          "(this file is its library and the timed probe)",
          file=sys.stdout if sys.argv[1:2] in (["-h"], ["--help"]) else sys.stderr)
    sys.exit(0 if sys.argv[1:2] in (["-h"], ["--help"]) else 2)
