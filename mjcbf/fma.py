"""A fused multiply-add for compiled code: ``fma(a, b, c) = a b + c`` rounded once.

numba does not contract ``a * b + c`` into one instruction unless asked to
(``fastmath``), and then it decides where. Code that needs a definite
rounding calls :func:`fma` (LLVM's ``llvm.fma.f64``: the hardware
instruction where the CPU has it, a correctly rounded library call where it
does not), so its result is the same on every machine.

Why the double integrator's speed rows use it: their offsets ``h0 - v . n``
were numpy's ``V @ N.T``, and OpenBLAS's ``dgemm`` kernels on this machine
(Haswell) compute a two-term dot product as ``fma(v1, n1, v0 n0)``; with it
the compiled whole step (:mod:`mjcbf.controllers.cbfvo.whole`) and the
vehicle's Python method give the same bits, which ``@`` cannot promise
across BLAS kernels.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.core import types
from numba.core.extending import intrinsic


@intrinsic
def _fma(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


@numba.njit(cache=True, inline="always")
def fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` with one rounding (float64; compiled callers only)."""
    return _fma(float(a), float(b), float(c))


@numba.njit(cache=True)
def speed_offsets(h0, V, N):
    """``h0 - V @ N.T`` with each dot product ``fma(v1, n1, v0 n0)``.

    Args:
        h0: Offsets at rest (k, r).
        V: Velocities (k, 2) (any strides).
        N: Row normals (r, 2).

    Returns:
        (k, r) C-contiguous.
    """
    k = V.shape[0]
    r = N.shape[0]
    out = np.empty((k, r))
    for n in range(k):
        v0 = V[n, 0]
        v1 = V[n, 1]
        for j in range(r):
            out[n, j] = h0[n, j] - fma(v1, N[j, 1], v0 * N[j, 0])
    return out
