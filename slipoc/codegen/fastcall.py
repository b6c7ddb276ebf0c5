"""Single-call evaluation of a casadi Function through ``Function.buffer()``.

A plain call of a casadi Function from Python costs 20-60 us, mostly argument
conversion; the buffer path reuses preallocated numpy arrays and costs well
under a microsecond plus the evaluation itself (benchmarks/codegen.py).
Simulation loops and controllers call small Functions hundreds of times per
stride, so they go through this class.

A ``FastCall`` owns its buffers: it is not thread-safe; give each thread (or
process) its own (:meth:`FastCall.clone`), as crocoddyl gives each loop its
own ``Data``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
import numpy.typing as npt

#: A float64 buffer (an input or output of the Function).
FloatArray = npt.NDArray[np.float64]


class FastCall:
    """Wrap ``f`` so that ``fc(a, b, ...)`` evaluates it with no allocation.

    Inputs are copied into preallocated float64 arrays (dense, column-major as
    casadi stores them); outputs are preallocated arrays returned *by
    reference*: copy them if you keep them across calls.

    Parameters
    ----------
    f : casadi.Function
    compiled : bool, default False
        Compile ``f`` to C first (:func:`slipoc.codegen.compile_function`,
        cached; the interpreted ``f`` with a warning when there is no compiler).

    For the fastest loop, write into :meth:`input` views and call
    :meth:`call_inplace`: no argument conversion at all.

    >>> import casadi as ca
    >>> x = ca.SX.sym("x", 2)
    >>> fc = FastCall(ca.Function("f", [x], [ca.sumsqr(x), 2 * x], ["x"], ["s", "d"]))
    >>> float(fc([3.0, 4.0])[0][0])
    25.0
    >>> fc.input("x")[:] = (1.0, 2.0)
    >>> fc.call_inplace()[1].tolist()
    [2.0, 4.0]
    """

    __slots__ = ("function", "_buf", "_trigger", "inputs", "outputs", "_in_ix", "_out_ix")

    def __init__(self, f: ca.Function, *, compiled: bool = False) -> None:
        if compiled:
            from .compile import compile_function

            f = compile_function(f)
        self.function = f
        self._buf, self._trigger = f.buffer()
        self.inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        # casadi 3.8's stub gives set_arg/set_res a third argument (the size in bytes)
        # that its wrapper refuses: the documented two-argument call, read untyped.
        buf: Any = self._buf
        for i, a in enumerate(self.inputs):
            buf.set_arg(i, a.data)  # a.data: the memoryview of the array
        for i, a in enumerate(self.outputs):
            buf.set_res(i, a.data)
        self._in_ix = {n: i for i, n in enumerate(f.name_in())}
        self._out_ix = {n: i for i, n in enumerate(f.name_out())}

    def __call__(self, *args: npt.ArrayLike) -> list[FloatArray]:
        for dst, src in zip(self.inputs, args, strict=False):
            dst[:] = src
        self._trigger()
        return self.outputs

    def call_inplace(self) -> list[FloatArray]:
        """Evaluate with whatever is in ``self.inputs`` (filled by the caller)."""
        self._trigger()
        return self.outputs

    def _view(self, arrays: Sequence[FloatArray], i: int, rows: int, cols: int) -> FloatArray:
        a = arrays[i]
        # Dense arguments reshape to their matrix as a view (casadi is column-major).
        return a.reshape((rows, cols), order="F") if cols > 1 and a.size == rows * cols else a

    def input(self, name: str) -> FloatArray:
        """The preallocated input array ``name`` (a view: write into it)."""
        i = self._in_ix[name]
        f = self.function
        return self._view(self.inputs, i, f.size1_in(i), f.size2_in(i))

    def output(self, name: str) -> FloatArray:
        """The output array ``name`` of the last call, matrix-shaped when dense (a view)."""
        i = self._out_ix[name]
        f = self.function
        return self._view(self.outputs, i, f.size1_out(i), f.size2_out(i))

    def clone(self) -> FastCall:
        """A FastCall of the same Function with its own buffers (one per thread)."""
        return FastCall(self.function)
