"""Experiments: sweeps of methods x agent counts x seeds, one process per
run, cached per run, and their comparison tables.

* :mod:`.spec`: :class:`RunSpec` (one run) and :func:`grid`;
* :mod:`.runner`: :func:`run_sweep`, :func:`execute`, the cache
  (:func:`cached`), :func:`run_tasks` (the pool loop the result scripts use
  too), :func:`local_pool` and :func:`open_executor` (local or Dask);
* :mod:`.tables`: :func:`aggregate`, :func:`write_csv`, :func:`format_markdown`;
* :mod:`.checks`: the output paths, checked before the first run;
* :mod:`.paper`: the paper's Table II (``paper_table2.json``).

Example::

    from mjcbf.experiments import grid, run_sweep, aggregate, format_markdown
    specs = grid(["cbfvo", "vo"], [2, 4], range(3), scene="scenes/circle{n}.toml")
    res = run_sweep(specs, "runs/sweep")
    print(format_markdown(aggregate(res.records)))
"""

from __future__ import annotations

from .checks import check_out_dir, check_output_path
from .paper import paper_names, paper_overrides, paper_table2
from .runner import (TIMING_KEYS, LocalPool, SweepResult, cached, check_executor, execute,
                     local_pool, open_executor, run_sweep, run_tasks)
from .spec import RunSpec, default_tag, grid
from .tables import (CSV_COLUMNS, aggregate, format_markdown, method_order, ordered_methods,
                     write_csv)

__all__ = ["RunSpec", "grid", "default_tag", "execute", "cached", "run_sweep", "run_tasks",
           "SweepResult", "LocalPool", "local_pool", "open_executor", "check_executor",
           "check_out_dir", "check_output_path", "TIMING_KEYS", "aggregate", "write_csv",
           "format_markdown", "method_order", "ordered_methods", "CSV_COLUMNS", "paper_names", "paper_table2",
           "paper_overrides"]
