"""The per-agent QP of CBF-VO as data: compiled barrier rows
(:mod:`~mjcbf.qp.pair_kernel`), owner-sorted row blocks
(:mod:`~mjcbf.qp.rows`), one problem builder (:mod:`~mjcbf.qp.problem`),
the exact shortcuts (:mod:`~mjcbf.qp.shortcuts`), the exact solvers
(:mod:`~mjcbf.qp.exact` in 2-D, :mod:`~mjcbf.qp.exact3` in 3-D) and the PIQP
solver pool (:mod:`~mjcbf.qp.solver`)."""

from __future__ import annotations

import time

from .problem import Problem, build, build_problem, variable_bounds
from .rows import RowBlock
from .solver import Solution, SolverPool


def warm_up(inputs: tuple[int, ...] = (2, 3)) -> float:
    """Compile (or load from numba's cache) the package's kernels for
    vehicles with ``inputs`` inputs each (2: the planar solvers; 3: the
    spatial solvers), so no control step pays for it; returns the time it
    took, in [s]. A cold cache takes a minute or more: a controller of planar
    vehicles alone does not compile the 3-D solvers, nor the reverse. The
    compiled group step is the controller's
    (:func:`mjcbf.controllers.cbfvo.kernel.warm_up`), not compiled here."""
    from ..shapes import closest
    from . import exact, exact3, pair_kernel, problem, rows, shortcuts, static_kernel

    t0 = time.perf_counter()
    # (The kernels of every controller first, then each dimension's own:
    # tests/_warm_kernels.py runs the 3-D half beside the planar one.)
    pair_kernel.warm_up()
    static_kernel.warm_up()
    closest.warm_up()
    rows.warm_up()
    problem.warm_up()
    shortcuts.warm_up(inputs)
    if 3 in inputs:
        exact3.warm_up()
    if 2 in inputs:
        exact.warm_up()
    return time.perf_counter() - t0


def kernels_cached(inputs: tuple[int, ...] = (2, 3)) -> bool:
    """Whether numba's cache holds every kernel of the controller already (else
    the first controller compiles them, which takes seconds)."""
    import os
    from pathlib import Path

    here = Path(__file__).resolve().parent
    names = ["pair_kernel", "rows", "shortcuts", "problem", "static_kernel", "candidates"]
    names += ["exact"] if 2 in inputs else []
    names += ["exact3", "kkt3"] if 3 in inputs else []
    stems = [(here, m) for m in names]
    if 2 in inputs:   # (the planar controller's compiled group step: a file check, no import)
        stems.append((here.parent / "controllers" / "cbfvo", "kernel"))
    stems.append((here.parent / "vehicles", "double_integrator"))
    stems.append((here.parent / "shapes", "closest"))
    root = os.environ.get("NUMBA_CACHE_DIR")
    for folder, stem in stems:
        where = Path(root) if root else folder / "__pycache__"
        pattern = f"**/{stem}.*.nbi" if root else f"{stem}.*.nbi"
        if not any(where.glob(pattern)):
            return False
    return True


__all__ = ["kernels_cached", "Problem", "RowBlock", "Solution", "SolverPool", "build", "build_problem",
           "variable_bounds", "warm_up"]
