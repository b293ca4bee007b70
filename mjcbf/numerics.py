"""The machine's numerics, and a portable setting under which runs agree to
the bit across x86-64 CPUs.

A run is deterministic on one machine. Across machines its last bits can
differ, and a jammed scene amplifies that into another run. Measured between
an AMD EPYC (AVX2) and an Intel Xeon with AVX-512, three libraries take other
code paths on the Xeon:

* PIQP ships one build per instruction set and loads the widest it can
  (``piqp_python_avx512`` there, ``piqp_python_avx2`` on the EPYC);
* OpenBLAS picks its kernels per CPU (SkylakeX there, Haswell's on the EPYC);
* numpy dispatches ``tan``, ``exp``, ``arctan2`` ... to AVX-512 loops (SVML)
  that differ from the C library's.

numba's kernels and MuJoCo gave the same bits on both (numpy from its PyPI
wheel, with the OpenBLAS it bundles: another BLAS is not pinned). With
``MJCBF_NUMERICS=portable`` the three take their AVX2 paths: PIQP's AVX2
build (chosen here, before ``piqp`` is imported), OpenBLAS's Haswell kernels
and numpy without its AVX-512 loops (:data:`PORTABLE_ENV`: environment
variables both libraries read when they load, so they must be set before
Python starts; the ``mjcbf`` command restarts itself with them). With it,
every case of ``scripts/digests.py`` on the Xeon equals the EPYC's digests
(``results/digests.json`` against ``results/digests_amd_epyc.json``); without
it 39 of 42 differ. ``scripts/regenerate_results.sh`` makes every results file
in this mode.

:func:`numerics` says what a run used (``metrics.json``'s
``provenance.numerics``); :func:`require` refuses to build a world in the
portable mode when it is not fully in effect.
"""

from __future__ import annotations

import functools
import os
import shlex
import sys
import types
from pathlib import Path

from .errors import MjcbfError

MODES = ("native", "portable")
"""``MJCBF_NUMERICS`` values: ``native`` (default: each library's fastest
path on this CPU) and ``portable`` (the AVX2 paths: the same bits on the
x86-64 CPUs with AVX2 it was checked on, but for one figure in each of two
3-D tables, ``results/README.md``)."""

PORTABLE_ENV = {"OPENBLAS_CORETYPE": "Haswell",
                "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
"""What the portable mode needs set before numpy (and its OpenBLAS) load;
the second only on a CPU with AVX-512 (:func:`portable_env`)."""

_PIQP_PORTABLE = "piqp_python_avx2"


def mode() -> str:
    """``MJCBF_NUMERICS`` (default ``native``); one line if it is neither."""
    value = os.environ.get("MJCBF_NUMERICS", "native").strip() or "native"
    if value not in MODES:
        raise MjcbfError(f"MJCBF_NUMERICS: must be one of {', '.join(MODES)}, got {value!r}")
    return value


def _asked() -> bool:
    """Is the portable mode asked for? (No error here, unlike :func:`mode`:
    this runs at import.)"""
    return os.environ.get("MJCBF_NUMERICS", "").strip() == "portable"


def select_piqp_build() -> None:
    """In the portable mode, make ``import piqp`` load PIQP's AVX2 build (its
    package loads the widest build its ``instruction_set`` module reports;
    this stands in for that module). Called by ``mjcbf/__init__.py`` before
    any mjcbf module imports piqp; nothing happens if piqp is loaded already
    (:func:`require` then says so) or the mode is native."""
    if not _asked() or "piqp" in sys.modules:
        return
    stub = types.ModuleType("piqp.instruction_set")
    stub.avx2 = _has_avx2()
    stub.avx512f = False
    sys.modules["piqp.instruction_set"] = stub


@functools.lru_cache(maxsize=None)
def _cpuinfo(field: str) -> str | None:
    """The first ``field`` line's value in ``/proc/cpuinfo`` (``None``: none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(field):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def _cpu_flags() -> frozenset[str]:
    return frozenset((_cpuinfo("flags") or "").split())


def _has_avx2() -> bool:
    return "avx2" in _cpu_flags()


def portable_env() -> dict[str, str]:
    """:data:`PORTABLE_ENV` for this CPU: numpy's AVX-512 loops are disabled
    only where it has them (numpy warns of features a CPU lacks)."""
    return {k: v for k, v in PORTABLE_ENV.items()
            if k != "NPY_DISABLE_CPU_FEATURES" or "avx512f" in _cpu_flags()}


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else what :mod:`platform` knows)."""
    import platform

    return _cpuinfo("model name") or platform.processor() or platform.machine() or "unknown"


def _numpy_loop() -> str:
    """The target numpy dispatches float64 ``tan`` to (``X86_V4``: AVX-512)."""
    try:
        from numpy._core._multiarray_umath import __cpu_targets_info__ as info
        return str(info["tan"]["dd"]["current"])
    except (ImportError, KeyError, TypeError):   # (private names: another numpy may differ)
        return "unknown"


@functools.lru_cache(maxsize=1)
def _blas_core() -> str:
    """The kernel set numpy's bundled OpenBLAS chose (``Haswell``, ``SkylakeX``, ...)."""
    import ctypes

    import numpy as np

    libs = sorted((Path(np.__file__).parent.parent / "numpy.libs").glob("*openblas*"))
    for lib in libs:
        try:
            dll = ctypes.CDLL(str(lib))
        except OSError:
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename"):
            fn = getattr(dll, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                return fn().decode()
    return "unknown"


def _piqp_build() -> str:
    try:
        import piqp
    except ImportError:
        return "absent"
    return piqp.DenseSolver.__module__.rpartition(".")[2]


def numerics() -> dict[str, str]:
    """What a run's last bits depend on besides the code and the versions:
    the mode, the CPU, numpy's ``tan`` loop, OpenBLAS's kernels, PIQP's build
    and the CPU numba compiles for."""
    out = {"mode": mode(), "cpu": cpu_model(), "numpy_loop": _numpy_loop(),
           "blas_core": _blas_core(), "piqp_build": _piqp_build()}
    try:
        import numba
        from llvmlite import binding
        out["numba_cpu"] = numba.config.CPU_NAME or binding.get_host_cpu_name()
    except ImportError:
        out["numba_cpu"] = "absent"
    return out


def missing() -> list[str]:
    """In the portable mode, what is not in effect (empty: all of it, or the
    mode is native)."""
    if mode() != "portable":
        return []
    out = [f"{k} is not {v!r}" for k, v in portable_env().items() if os.environ.get(k) != v]
    if _numpy_loop().startswith(("X86_V4", "AVX512")):
        out.append("numpy's AVX-512 loops are on")
    core = _blas_core()
    if core == "unknown":
        out.append("numpy's BLAS is not the OpenBLAS its wheel bundles, whose kernels the "
                   "mode pins")
    elif core != PORTABLE_ENV["OPENBLAS_CORETYPE"] and \
            os.environ.get("OPENBLAS_CORETYPE") == PORTABLE_ENV["OPENBLAS_CORETYPE"]:
        out.append(f"OpenBLAS runs its {core} kernels")
    if not _has_avx2():
        out.append("this CPU has no AVX2, whose code paths the mode pins")
    elif _piqp_build() != _PIQP_PORTABLE:
        out.append(f"piqp loaded {_piqp_build()} (import mjcbf before piqp)")
    return out


def restart_env() -> dict[str, str] | None:
    """For a command started in the portable mode without :data:`PORTABLE_ENV`:
    the environment to start it again with (``None``: nothing to add, or it
    was restarted once already)."""
    if not _asked() or os.environ.get("MJCBF_NUMERICS_RESTARTED"):
        return None
    env = portable_env()
    if not _has_avx2() or all(os.environ.get(k) == v for k, v in env.items()):
        return None   # (without AVX2 the mode cannot hold: World says so)
    return {**os.environ, **env, "MJCBF_NUMERICS_RESTARTED": "1"}


def require() -> None:
    """One line (:class:`MjcbfError`) if ``MJCBF_NUMERICS=portable`` is asked
    for and not fully in effect (every :class:`mjcbf.World` calls it)."""
    gaps = missing()
    if gaps:
        env = " ".join(f"{k}={shlex.quote(v)}" for k, v in portable_env().items())
        raise MjcbfError(f"MJCBF_NUMERICS=portable: not in effect ({'; '.join(gaps)}); start "
                         f"Python with {env} set (the mjcbf command does this itself)")
