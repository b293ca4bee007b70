"""The C library's elementary functions, element by element, for the numpy
reference forms that compiled kernels are checked against to the bit.

numba compiles ``math.tan``, ``math.atan2`` and the like to calls of the C
library (libm). numpy does too on most CPUs, but on CPUs with AVX-512 it
takes its own vectorised loops (SVML) for ``tan``, ``arctan``, ``arctan2``,
``arccos``, ``exp`` and others, which differ from libm in the last bit. A
reference form written with numpy's functions then equals the kernel on an
AMD EPYC without AVX-512 and not on an Intel Xeon with it. These wrappers
call Python's ``math`` module (libm) on each element, so the reference does
the same arithmetic as the kernel on every CPU. ``sin``, ``cos`` and ``sqrt``
agree with libm in numpy everywhere we have looked and are not wrapped.
"""

from __future__ import annotations

import math

import numpy as np


def _elementwise(f, nin: int):
    uf = np.frompyfunc(f, nin, 1)

    def call(*args):
        return np.asarray(uf(*(np.asarray(a, dtype=float) for a in args)), dtype=float)

    call.__name__ = f.__name__
    return call


tan = _elementwise(math.tan, 1)
arctan = _elementwise(math.atan, 1)
arctan2 = _elementwise(math.atan2, 2)
arccos = _elementwise(math.acos, 1)
