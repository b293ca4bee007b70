#!/usr/bin/env python
"""The numba compile a first run pays -> results/compile_time.md.

Each scene runs twice with ``mjcbf run`` in a fresh process, both times with
the same new, empty ``NUMBA_CACHE_DIR``: the first run compiles the
controller's kernels (cold), the second loads them (warm). The table gives
``controller_setup_s`` (``metrics.json``: building the controller, which
compiles or loads every kernel a step needs) and the whole process's wall
time. A planar scene compiles the 2-D solvers and the compiled step only, a
scene in space the 3-D solvers (mjcbf.qp.warm_up). ``SCENE:exact`` runs the
scene with ``params.qp_solver = "exact"``: where the run takes compiled
stretches of steps (mjcbf/sim/stretch.py) their loop is compiled too.

Usage::

    python scripts/compile_time.py
    python scripts/compile_time.py --scenes scenes/circle12.toml --out /tmp/c.md
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _args import command_line, scene_file  # noqa: E402  (scripts/_args.py)
from _provenance import code_version, cpu_model  # scripts/_provenance.py
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
SCENES = ["scenes/circle12.toml", "scenes/circle12.toml:exact", "scenes/sphere16.toml"]


def one_run(scene: str, cache: Path, work: Path, tag: str) -> tuple[float, float]:
    """``(controller_setup_s, wall s)`` of one ``mjcbf run`` of ``scene``
    (1 s of simulated time) with numba's cache in ``cache``."""
    path, _, solver = scene.partition(":")
    out = work / f"{_label(scene)}-{tag}".replace(" ", "_")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    extra = ["--set", f'params.qp_solver="{solver}"'] if solver else []
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mjcbf", "run", path, "--out", str(out), "--quiet",
                    "--set", "duration=1.0", *extra], cwd=ROOT, env=env, check=True)
    wall = time.perf_counter() - t0
    return json.loads((out / "metrics.json").read_text())["controller_setup_s"], wall


def _label(scene: str) -> str:
    """A table row's name: the scene's stem, and its solver if given."""
    path, _, solver = scene.partition(":")
    return Path(path).stem + (f" ({solver} solver)" if solver else "")


def scene_arg(text: str) -> str:
    """``--scenes``: a scene file, optionally with ``:piqp`` or ``:exact``."""
    path, _, solver = text.partition(":")
    if solver not in ("", "piqp", "exact"):
        raise argparse.ArgumentTypeError(f"{text!r}: unknown solver {solver!r} (piqp, exact)")
    return scene_file(path) + (f":{solver}" if solver else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", type=scene_arg, default=SCENES,
                    help="scene files, each optionally with :SOLVER (piqp or exact)")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "compile_time.md",
                    help="the report to write [results/compile_time.md]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    code = code_version()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for scene in args.scenes:
            cache = Path(tmp) / f"cache-{_label(scene)}".replace(" ", "_")
            cache.mkdir()
            cold = one_run(scene, cache, Path(tmp), "cold")
            warm = one_run(scene, cache, Path(tmp), "warm")
            rows.append((scene, cold, warm))
            print(f"{scene}: setup cold {cold[0]:.1f} s, warm {warm[0]:.2f} s", flush=True)
    lines = ["# The compile a first run pays", "",
             f"Command: `{command_line(__file__, argv)}`  ",
             f"Code: {code}; CPU: {cpu_model()} ({os.cpu_count()} logical cores); "
             f"Python {platform.python_version()}.", "",
             "Each scene ran twice as `mjcbf run SCENE --set duration=1.0` in a new process, "
             "both with the same new, empty `NUMBA_CACHE_DIR`: the first compiles the "
             "controller's numba kernels (cold), the second loads them (warm). Setup is "
             "`controller_setup_s` of `metrics.json`; wall is the whole process.", "",
             "| scene | setup, cold [s] | setup, warm [s] | process wall, cold [s] "
             "| process wall, warm [s] |",
             "|---|---|---|---|---|"]
    for scene, cold, warm in rows:
        lines.append(f"| {_label(scene)} | {cold[0]:.1f} | {warm[0]:.2f} | {cold[1]:.1f} "
                     f"| {warm[1]:.1f} |")
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
