"""Numba's on-disk cache of a kernel that compiles in kernels of other files.

numba keys a cached function on its own source file only: after an edit of a
module whose kernels another kernel inlines (e.g. :mod:`mjcbf.qp.pair_terms`
in :func:`mjcbf.qp.pair_kernel.group_rows`), the cache would keep running the
old code. :func:`refresh` drops such a cache when any of the source files it
depends on has changed, from a stamp (a hash of those sources) kept beside
the cache.
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def refresh(name: str, functions: tuple, depends: tuple[str, ...], module_file: str) -> None:
    """Flush the numba caches of ``functions`` (``numba.njit(cache=True)``
    dispatchers) unless the sources ``depends`` (paths relative to the
    directory of ``module_file``, the caller's ``__file__``, without ``.py``)
    are those the stamp ``name`` was written for."""
    here = Path(module_file).resolve().parent
    cache = getattr(functions[0], "_cache", None)
    where = getattr(cache, "cache_path", None)
    if where is None:
        return
    h = hashlib.sha256()
    for dep in depends:
        h.update((here / f"{dep}.py").read_bytes())
    stamp, path = h.hexdigest(), Path(where) / f"{name}.depends"
    try:
        if path.read_text() == stamp:
            return
    except OSError:
        pass
    for f in functions:
        f._cache.flush()
    try:
        path.write_text(stamp)
    except OSError:
        pass


def kernels(namespace: dict) -> tuple:
    """The cached numba kernels defined in the module of ``namespace`` (its
    ``globals()``), for :func:`refresh`."""
    mod = namespace["__name__"]
    return tuple(f for f in namespace.values()
                 if getattr(f, "_cache", None) is not None
                 and getattr(getattr(f, "py_func", None), "__module__", None) == mod)
