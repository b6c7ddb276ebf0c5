"""Single-call evaluation of a casadi Function through ``Function.buffer()``.

A plain call of a casadi Function from Python costs 20-60 us, mostly argument
conversion; the buffer path reuses preallocated numpy arrays and costs well
under a microsecond plus the evaluation itself. Simulation loops call small
Functions hundreds of times per stride, so they go through this class.

A ``FastCall`` owns its buffers: it is not thread-safe; give each thread (or
process) its own, as crocoddyl gives each loop its own ``Data``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class FastCall:
    """Wrap ``f`` so that ``fc(a, b, ...)`` evaluates it with no allocation.

    Inputs are copied into preallocated float64 arrays (dense, column-major as
    casadi stores them); outputs are preallocated arrays returned *by
    reference*: copy them if you keep them across calls.

    >>> import casadi as ca
    >>> x = ca.SX.sym("x", 2)
    >>> fc = FastCall(ca.Function("f", [x], [ca.sumsqr(x)]))
    >>> float(fc([3.0, 4.0])[0][0])
    25.0
    """

    __slots__ = ("function", "_buf", "_trigger", "inputs", "outputs")

    def __init__(self, f: ca.Function):
        self.function = f
        self._buf, self._trigger = f.buffer()
        self.inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self.inputs):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self.outputs):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args):
        for dst, src in zip(self.inputs, args):
            dst[:] = src
        self._trigger()
        return self.outputs

    def call_inplace(self):
        """Evaluate with whatever is in ``self.inputs`` (filled by the caller)."""
        self._trigger()
        return self.outputs
