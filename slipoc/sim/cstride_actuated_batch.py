"""Batches of the actuated SLIP's ZOH run (Chen 2020 (2)): arrays of starts in, arrays of
apexes out, one C call for the whole batch.

:func:`slipoc.sim.cstride_actuated.run` runs one start (an :class:`~slipoc.sim.
cstride_actuated.ApexRun`, one C call per apex). :func:`run_batch` runs ``n`` starts of
``n_strides`` strides each under the same laws and settings: ``backend="c"`` is one call of
the library's ``slipoc_actuated_batch`` (a C loop over ``slipoc_actuated_begin`` and
``slipoc_actuated_next_apex``, the laws' work arrays in one buffer the caller passes instead
of on the stack), ``"python"`` the same loop over the Python simulator on the same
Functions (:func:`slipoc.sim.actuated.simulate`, as ``run(backend="python")``). Each case
is the one-start run of that start to the last bit (tests/test_cstride_actuated_batch.py):
every case begins afresh, its plans the laws' initial ones, so no case depends on the
ones before it. The results are arrays (:class:`ActuatedBatch`), no per-case objects.

A start outside the domain (a NaN, z <= 0) is refused with an
:class:`~slipoc.errors.InvalidParameterError` naming its row and column, as
:func:`slipoc.sim.cstride.stride_batch` refuses a case; from C the entry point gives such a
case the code ``SLIPOC_ACT_BAD_INPUT`` and runs the others.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from . import cbatch as B
from . import cstride_actuated as CA

__all__ = ["REASONS", "START_COLUMNS", "ActuatedBatch", "run_batch"]

#: A start's columns: Chen 2020's flight state at an apex, y [m] (horizontal), ydot [m/s],
#: z [m] (height), zdot [m/s] (0 at an apex), theta_s [rad] (the swing leg, from the
#: horizontal).
START_COLUMNS = ("y", "ydot", "z", "zdot", "theta_s")
#: The reason of each status code, in words (:data:`~slipoc.sim.cstride_actuated.
#: STATUS_MEANINGS`, declared once beside the codes).
REASONS = tuple(CA.STATUS_MEANINGS.values())


@dataclass
class ActuatedBatch:
    """The runs of ``n`` starts as arrays: ``status`` ``(n,)`` (codes of
    :data:`~slipoc.sim.cstride_actuated.STATUS_CODES`: 0 when all ``n_strides`` apexes were
    reached), ``n_apex`` ``(n,)`` (the apexes reached), ``apex`` ``(n, n_strides, 8)`` (rows
    of :data:`~slipoc.sim.cstride_actuated.APEX_VALUES`, NaN past the last apex reached; the
    start is not a row), ``plans`` ``(n, n_strides, nfc)`` (the flight plan in force at each
    apex, NaN likewise) and ``stats`` ``(n, 8)`` (the counters
    :data:`~slipoc.sim.cstride_actuated.STATS`)."""

    status: npt.NDArray[np.intc]
    n_apex: npt.NDArray[np.intc]
    apex: npt.NDArray[np.float64]
    plans: npt.NDArray[np.float64]
    stats: npt.NDArray[np.float64]

    def status_names(self) -> npt.NDArray[np.str_]:
        """The statuses as strings."""
        names: npt.NDArray[np.str_] = np.asarray(CA.STATUS_CODES)[self.status]
        return names

    def reason_text(self, i: int) -> str:
        """Case ``i``'s reason in words ("" when it ran all its strides)."""
        return REASONS[int(self.status[i])]

    def stat(self, name: str) -> npt.NDArray[np.float64]:
        """One counter of :data:`~slipoc.sim.cstride_actuated.STATS`, a value a case."""
        return self.stats[:, CA.STATS.index(name)]


def _starts(starts: npt.ArrayLike | Mapping[str, npt.ArrayLike]) -> npt.NDArray[np.float64]:
    """The ``(n, 5)`` start array of an array or of the columns :data:`START_COLUMNS`."""
    if isinstance(starts, Mapping):
        if set(starts) != set(START_COLUMNS):
            raise InvalidParameterError("starts", sorted(starts), f"the columns {START_COLUMNS}")
        starts = np.column_stack([np.asarray(starts[c], dtype=float) for c in START_COLUMNS])
    return np.asarray(starts, dtype=float)


def _check(starts: npt.NDArray[np.float64], foot: npt.NDArray[np.float64]) -> None:
    """The named error of a start row or foot position the C calls bad input."""
    col = B.columns(starts, START_COLUMNS, "starts")
    if len(starts) == 0:
        raise InvalidParameterError("starts", starts.shape, "at least one start")
    ok = {c: np.isfinite(v) for c, v in col.items()}
    ok["z"] &= col["z"] > 0.0  # (NaN compares false: a NaN height is caught first)
    B.check_columns(col, ok, START_COLUMNS, "slipoc_actuated_begin", "starts")
    bad = np.flatnonzero(~np.isfinite(foot))
    if len(bad):
        i = int(bad[0])
        raise InvalidParameterError(f"foot_x[{i}]", foot[i], "a finite position [m]")


def _empty(n: int, n_strides: int, nfc: int) -> ActuatedBatch:
    nan = np.nan
    return ActuatedBatch(
        np.zeros(n, np.intc), np.zeros(n, np.intc), np.full((n, n_strides, 8), nan),
        np.full((n, n_strides, nfc), nan), np.zeros((n, len(CA.STATS))),
    )  # fmt: skip


def run_batch(
    laws: CA.ZOHLaws,
    settings: CA.RunSettings,
    starts: npt.ArrayLike | Mapping[str, npt.ArrayLike],
    n_strides: int,
    *,
    foot_x: float | npt.ArrayLike | None = None,
    backend: str = "c",
) -> ActuatedBatch:
    """``n_strides`` strides from each start: ``starts`` an ``(n, 5)`` array of Chen 2020's
    flight states at an apex (:data:`START_COLUMNS`: y, ydot, z, zdot, theta_s [m, m/s, m,
    m/s, rad]) or a mapping of those columns, each case's stance foot so far at ``foot_x``
    (``n`` values or one [m]; None: 0), under ``laws`` and ``settings`` (as
    :func:`~slipoc.sim.cstride_actuated.run` takes them), through ``backend`` ``"c"`` (one
    call of ``slipoc_actuated_batch``; ``"python"`` without a compiler) or ``"python"``
    (the Python simulator per case). An empty batch, a start or foot position outside the
    domain (named by its row) or a bad setting is an
    :class:`~slipoc.errors.InvalidParameterError`."""
    CA.check_settings(settings, n_strides, laws)
    x0 = _starts(starts)
    n = len(x0) if x0.ndim == 2 else 0
    foot = np.asarray(0.0 if foot_x is None else foot_x, dtype=float)
    if foot.ndim == 0:  # (one position for every start)
        foot = np.full(n, float(foot))
    if foot.shape != (n,):
        raise InvalidParameterError("foot_x", foot.shape, f"one value or {n} (one a start)")
    foot = np.ascontiguousarray(foot)
    nfc = laws.sizes()[1]

    def in_c(lib: CA._CompiledRun, c: npt.NDArray[np.float64]) -> ActuatedBatch:
        out = _empty(len(c), n_strides, nfc)
        rows = np.empty((len(c), n_strides, 8 + nfc))
        cfg = settings.vector(laws)
        work = np.empty(lib.work_size // 8 + 1)  # (doubles: aligned as the C wants)
        ptr = [a.ctypes.data for a in (cfg, c, foot)]
        res = [a.ctypes.data for a in (out.status, out.n_apex, rows, out.stats)]
        if lib.batch(len(c), *ptr, n_strides, work.ctypes.data, *res) != 0:
            raise InvalidParameterError("n_strides", n_strides, "an integer >= 1")
        out.apex[...], out.plans[...] = rows[..., :8], rows[..., 8:]
        return out

    def in_python(c: npt.NDArray[np.float64]) -> ActuatedBatch:
        CA.check_python(settings)
        out = _empty(len(c), n_strides, nfc)
        for i, row in enumerate(c):
            r = CA._python_run(CA._Job(laws, settings, row.copy(), n_strides, float(foot[i])))
            k = len(r.apex) - 1  # (the start is row 0)
            out.status[i], out.n_apex[i] = CA.STATUS_CODES.index(r.status), k
            out.apex[i, :k], out.plans[i, :k] = r.apex[1:], r.plans[1:]
            out.stats[i] = [r.stats[s] for s in CA.STATS]
        return out

    return B.run(x0, backend, lambda c: _check(c, foot), lambda: CA.compiled(laws), in_c, in_python)
