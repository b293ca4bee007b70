"""Where a run came from: mjcbf's version and commit, its dependencies'
versions, Python, the platform and the machine's numerics (``metrics.json``
and ``scene.json``)."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from ..version import __version__

PACKAGES = ("mujoco", "dm-control", "piqp", "numba", "numpy", "scipy")


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source checkout mjcbf runs from (``+dirty`` with
    uncommitted changes), or ``None`` outside a git checkout."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "mjcbf"],
                               capture_output=True, text=True, timeout=5)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else what :mod:`platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


@functools.lru_cache(maxsize=1)
def numerics() -> dict[str, str]:
    """What a run's last bits depend on besides the code and the versions:
    the CPU, the widest vector extension numpy dispatches to (its own loops
    for ``tan``, ``exp``, ``arctan2`` ... differ from the C library's where
    AVX-512 is used), the PIQP build its package loaded (``piqp`` ships one
    per instruction set) and the CPU numba compiles the kernels for. Two runs
    of one scene that differ in their last bits (``scripts/digests.py``)
    usually differ here (docs/architecture.md)."""
    out = {"cpu": cpu_model()}
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
        out["numpy_simd"] = next((f for f in ("AVX512_SKX", "AVX512F", "AVX2", "SSE42",
                                              "ASIMD") if feats.get(f)), "baseline")
    except ImportError:   # (a private name: another numpy may not have it)
        out["numpy_simd"] = "unknown"
    try:
        import piqp
        out["piqp_build"] = piqp.DenseSolver.__module__.rpartition(".")[2]
    except ImportError:
        out["piqp_build"] = "absent"
    try:
        import numba
        from llvmlite import binding
        out["numba_cpu"] = numba.config.CPU_NAME or binding.get_host_cpu_name()
    except ImportError:
        out["numba_cpu"] = "absent"
    return out


def provenance() -> dict[str, object]:
    """``{"mjcbf", "git_commit", "python", "platform", "packages": {...},
    "numerics": {...}}`` (:func:`numerics`)."""
    return {"mjcbf": __version__, "git_commit": git_commit(),
            "python": platform.python_version(), "platform": platform.platform(),
            "packages": dict(_versions()), "numerics": dict(numerics())}
