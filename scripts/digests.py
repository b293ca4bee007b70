"""Digests of every shipped scene's run, to prove a refactor changes no behaviour.

Runs every scene in ``scenes/`` (the large ones truncated) with its own method,
and every registered method on ``circle8``, then writes one SHA-256 digest per
``trajectory.npz`` array and per ``metrics.json`` key (timings and versions
left out: they differ between any two runs). Two digest files from two
revisions are compared with ``--compare``: every entry must be equal; keys
that only one side has are listed separately (a new metric is not a change of
behaviour).

Bit-equal digests are a promise of one machine and one library stack: another
CPU can round differently (for instance through the SIMD paths that numpy,
BLAS and numba pick for the host), and the jammed scenes amplify that (one Intel
Xeon and one AMD EPYC gave different trajectories for 37 of the 42 cases). The file
therefore records where it was made (``_machine``), and ``--compare`` says
when the two files come from different ones.

Usage::

    python scripts/digests.py --out /tmp/digests_before.json
    python scripts/digests.py --out /tmp/digests_after.json --compare /tmp/digests_before.json

Only the public API (``mjcbf.load_scene``, ``mjcbf.run``) is used, so the same
script runs on the revisions before and after a redesign.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import time
from pathlib import Path

import numpy as np
from _args import positive_int, read_json  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
TRUNCATE = {"circle100": 20.0, "crossing1000": 20.0}
"""Scenes simulated only for this long, in [s] (their full episodes take minutes)."""
METHODS_ON = "circle8"
PERTURBED = ["perturbation.velocity_noise=0.1", "perturbation.position_noise=0.05",
             "perturbation.delay_steps=1", "perturbation.disturbance_force=0.3",
             "perturbation.mass_scale=1.2", "duration=15"]
OPTIONS = {"circle8+perturbation": ("circle8", PERTURBED),
           "circle8+deadlock": ("circle8", ["deadlock.enabled=true", "duration=15"]),
           "cars4+deadlock": ("cars4", ["deadlock.enabled=true", "duration=15"])}
"""Cases with the optional wrappers (perturbations, deadlock handling) on."""
TIMING_KEYS = {"wall_time_s", "controller_time_us", "controller_setup_s", "qp_time_us",
               "compute_us_per_agent_step", "versions", "provenance", "wall_time"}


def _digest_value(value) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _digest_array(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()[:16]


def case(job: tuple[str, str | None]) -> tuple[str, dict[str, str]]:
    """Run one case: ``(scene file, method or option case)`` -> (case name, digests)."""
    import mjcbf

    path, method = job
    name = Path(path).stem
    overrides = [f"duration={TRUNCATE[name]}"] if name in TRUNCATE else []
    if method in OPTIONS:
        overrides, label, method = OPTIONS[method][1], method, None
    scene = mjcbf.load_scene(path, overrides=overrides, method=method)
    result = mjcbf.run(scene)
    out = {f"traj.{k}": _digest_array(np.asarray(v)) for k, v in result.trajectory.items()}
    for key, value in result.metrics.items():
        if key not in TIMING_KEYS:
            out[f"metrics.{key}"] = _digest_value(value)
    if "label" not in locals():
        label = f"{name}[{method}]" if method else name
    return label, out


def jobs() -> list[tuple[str, str | None]]:
    import mjcbf

    try:
        from mjcbf.controllers import method_names
    except ImportError:  # pragma: no cover - a layout without that module
        method_names = mjcbf.method_names  # type: ignore[attr-defined]
    scenes = sorted(str(p) for p in (ROOT / "scenes").rglob("*.toml"))
    methods = [m for m in method_names() if m != "cbfvo"]
    try:
        import pyrvo  # noqa: F401
    except ImportError:
        methods = [m for m in methods if m != "orca"]
    circle = str(ROOT / "scenes" / f"{METHODS_ON}.toml")
    options = [(str(ROOT / "scenes" / f"{scene}.toml"), label)
               for label, (scene, _) in OPTIONS.items()]
    return [(s, None) for s in scenes] + [(circle, m) for m in methods] + options


MACHINE = "_machine"
"""Key of the entry that says where a digest file was made."""


def machine() -> dict[str, str]:
    """The CPU, Python and the numerical libraries whose rounding the digests
    depend on."""
    import platform
    from importlib import metadata

    try:
        from mjcbf.numerics import numerics
    except ImportError:   # (a package from before mjcbf.numerics: docstring's "revisions")
        from _provenance import cpu_model

        out = {"cpu": cpu_model()}
    else:
        out = numerics()
    out["python"] = platform.python_version()
    for dist in ("numpy", "scipy", "numba", "mujoco", "piqp"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "absent"
    return out


def compare(new: dict, old: dict, only: str | None = None) -> int:
    """Print what differs; status 1 if a digest changed or went missing.
    With ``only`` (``--only``), cases of ``old`` that the filter did not run
    are left out of the comparison."""
    changed, only_new, only_old = [], [], []
    if only is not None:
        old = {k: v for k, v in old.items() if k == MACHINE or k in new}
    here, there = new.get(MACHINE), old.get(MACHINE)
    if here and there:   # (a file from before a key was recorded: compare the others)
        shared = here.keys() & there.keys()
        here, there = ({k: d[k] for k in sorted(shared)} for d in (here, there))
    if there and there.get("mode") == "portable" and (here or {}).get("mode") != "portable":
        print("note: the old file was made with MJCBF_NUMERICS=portable and this one was not: "
              "make both in one mode (README: MJCBF_NUMERICS=portable OPENBLAS_CORETYPE=Haswell "
              "NPY_DISABLE_CPU_FEATURES=\"X86_V4 AVX512_ICL AVX512_SPR\")")
    elif here and there and here.get("mode") == there.get("mode") == "portable":
        print("note: both files were made with MJCBF_NUMERICS=portable: the shipped scenes' "
              "digests agreed to the bit on the two x86-64 CPUs with AVX2 it was checked on "
              "(mjcbf/numerics.py)")
    elif here != there:
        print(f"note: the files were made on different machines or library stacks "
              f"(new: {here}; old: {there or 'not recorded'}); rounding-level "
              f"differences are then expected: compare digests made on one machine")
    new = {k: v for k, v in new.items() if k != MACHINE}
    old = {k: v for k, v in old.items() if k != MACHINE}
    for label in sorted(set(new) | set(old)):
        if label not in old:
            only_new.append(label)
            continue
        if label not in new:
            only_old.append(label)
            continue
        a, b = new[label], old[label]
        for key in sorted(set(a) | set(b)):
            if key not in b:
                only_new.append(f"{label}:{key}")
            elif key not in a:
                only_old.append(f"{label}:{key}")
            elif a[key] != b[key]:
                changed.append(f"{label}:{key}")
    for title, items in (("changed", changed), ("only in the new file", only_new),
                         ("only in the old file", only_old)):
        print(f"{title}: {len(items)}")
        for item in items:
            print(f"  {item}")
    return 1 if changed or only_old else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="digest file to write (.json)")
    ap.add_argument("--compare", type=Path, default=None, help="digest file to compare with")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--only", default=None,
                    help="run only the cases whose scene file stem contains this, or whose method "
                         "or option case (e.g. circle8+deadlock) is this")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    before = None if args.compare is None else read_json(args.compare, "--compare")
    todo = jobs()
    if args.only:
        todo = [j for j in todo if args.only in Path(j[0]).stem or args.only == j[1]]
    if not todo:
        ap.error(f"--only: no case matches {args.only!r}")
    t0 = time.perf_counter()
    results: dict[str, dict[str, str]] = {}
    with cf.ProcessPoolExecutor(max_workers=args.workers) as pool:
        for label, digests in pool.map(case, todo):
            results[label] = digests
            print(f"{label}: {len(digests)} digests", flush=True)
    results[MACHINE] = machine()
    write_atomic(args.out, json.dumps(results, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out} ({len(results) - 1} cases, {time.perf_counter() - t0:.0f} s)")
    if before is not None:
        return compare(results, before, args.only)
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
