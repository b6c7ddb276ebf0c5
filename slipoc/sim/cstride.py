"""The whole running-SLIP stride in C, for batches of cases (Ankarali 2010 (1)-(2)).

:func:`slipoc.sim.running.stride` chains the closed-form descent, the compression and
decompression phases (the C phase driver, :mod:`slipoc.sim.cdriver`), the closed-form
ascent and the status ladder (:func:`slipoc.models.running.stride_status`) in Python:
a few tens of microseconds of Python per stride around a few of C. Here that chain is
written once in C (:data:`slipoc.sim.cstride_c.STRIDE_C`, hand-written) and compiled
into one library with the generated step, touchdown, event-state, events and apex
Functions and the phase driver, so a whole batch of strides is one call:
:func:`stride_batch`, arrays of cases in, arrays of results out (a
:class:`StrideBatch`), no per-case objects.

The C follows the Python statement by statement (same Functions, comparisons and
floating-point operation order), so the results agree to round-off
(tests/test_cstride.py). ``backend="python"`` runs
:func:`slipoc.sim.running.stride` (``backend="python"``) per case and fills the same arrays: the
reference, and the path without a compiler. :func:`stride_result` is one stride as the
:class:`~slipoc.results.StrideResult` of :func:`slipoc.sim.running.stride`, which uses it.

Cases are rows of :data:`CASE_COLUMNS` (the apex, :class:`~slipoc.models.running.
RunningParams`' vector, :class:`~slipoc.models.running.StrideInputs`' vector).
Status codes (``StrideBatch.status``) index :data:`STATUS_CODES`; reason codes index
:data:`REASONS`. Code :data:`BAD_INPUT` is a case outside the domain of
:meth:`slipoc.SLIP.stride` (a NaN, a bound broken): the C screens every case before it
integrates; :func:`stride_batch` raises :class:`~slipoc.errors.InvalidParameterError`
for it instead.
"""

from __future__ import annotations

import ctypes
import math
import os
from dataclasses import dataclass
from functools import cache
from typing import ClassVar

import casadi as ca
import numpy as np

from ..models import running as M
from ..models.params import MAX_EXACT_DAMPING_RATIO
from ..results import EventState, StrideResult
from . import cbatch as B
from .cbatch import _LIGHT_CALLS as _LIGHT_CALLS  # (tests/test_cstride.py reads them here)
from .cbatch import _c_list, _light
from .cbatch import _with_light_steps as _with_light_steps
from .cdriver import FAILURES
from .cstride_c import STRIDE_C
from .engine import Tolerances, event_spec

#: The columns of a case, in the order of a row of :func:`stride_batch`'s ``cases``.
CASE_COLUMNS = ("apex_height", "apex_speed", *M.RunningParams.NAMES, *M.StrideInputs.NAMES)
#: Status names by code (the statuses of :data:`slipoc.results.STATUSES` a stride reaches).
STATUS_CODES = (
    "ok",
    "no_touchdown",
    "backward",
    "fell",
    "leg_collapsed",
    "no_liftoff",
    "no_flight",
    "integration_failed",
    "invalid_result",
    "bad_input",
)
BAD_INPUT = STATUS_CODES.index("bad_input")
#: Reasons by code (the Python stride's wording; ``{}`` takes the number it names).
REASONS = (
    "",
    "the apex is {gap} m below the touchdown height",
    "the mass moves away from the foot at touchdown (rdot >= 0): the leg cannot load",
    "no forward speed at touchdown with the foot ahead: the leg pushes the mass back",
    "the mass reached the ground during compression",
    "the leg collapsed during compression",
    "the mass moved backward during compression",
    "the leg recompressed before lifting off",
    "the mass reached the ground during decompression",
    "the leg collapsed during decompression",
    "the mass moved backward during decompression",
    "the stance time limit was reached",
    FAILURES[1],
    FAILURES[2],
    FAILURES[3],
    "vertical velocity at liftoff is {dy} m/s <= 0: no apex follows",
    "the result broke an invariant (StrideResult.violations)",
    "a case outside the domain of SLIP.stride",
)
#: The event records of :attr:`StrideBatch.events`, and their values.
RECORDS = ("touchdown", "bottom", "liftoff", "apex", "failure_state")
VALUES = ("t", "x", "y", "dx", "dy", "r", "theta", "rdot", "thetadot", "E", "E_spring", "leg_force")
_LAYOUT = "slipoc-cstride/2"  # /2: the batch entry point from cbatch.entry_source
_MAX_STEPS = B.MAX_STEPS
#: The reasons with numbers in them, by their start (what _reason_code matches).
_PREFIXES = {r: r.split("{")[0] for r in REASONS if "{gap}" in r or "{dy}" in r}


@dataclass
class StrideBatch(B.Batch):
    """The results of ``n`` strides as arrays (NaN where a stride did not get).

    ``status``, ``reason`` (codes: :data:`STATUS_CODES`, :data:`REASONS`),
    ``liftoff_by`` (0 force zero, 1 commanded length, -1 no liftoff), ``steps``
    (accepted integrator steps), ``stance_time`` [s], ``foot_x`` [m], ``E_apex0`` [J]
    (the start apex's energy), ``gap`` [m] (apex above the touchdown height), and
    ``events`` of shape ``(n, 5, 12)``: the records :data:`RECORDS` of the values
    :data:`VALUES` (SI units; the apex has t, x, y, dx, dy and E).
    """

    status: np.ndarray
    reason: np.ndarray
    liftoff_by: np.ndarray
    steps: np.ndarray
    stance_time: np.ndarray
    foot_x: np.ndarray
    E_apex0: np.ndarray
    gap: np.ndarray
    events: np.ndarray
    STATUS_CODES: ClassVar = STATUS_CODES
    RECORDS: ClassVar = RECORDS
    INTS: ClassVar = {"status": 0, "reason": 0, "liftoff_by": -1, "steps": 0}
    SHAPES: ClassVar = {"events": (len(RECORDS), len(VALUES))}

    def reason_text(self, i: int) -> str:
        """Case ``i``'s reason in words (the Python stride's, numbers formatted alike)."""
        lo_dy = self.events[i, 2, 4]
        return REASONS[self.reason[i]].format(
            gap=f"{-self.gap[i]:.6g}", dy=f"{lo_dy:.6g}", max_steps=_MAX_STEPS
        )


def _phase_fields(prefix: str, events: list[tuple[int, int]]) -> dict[str, str]:
    """The C arrays of one phase's event spec (:func:`~slipoc.sim.engine.event_spec`),
    with and without the forward-speed event (a vertical hop does not watch it)."""
    ng = len(M.EVENTS)
    comps, rise, fall = event_spec(events, ng)
    _, _, fall_hop = event_spec(events[:-1], ng)
    return {
        f"{prefix}_C": _c_list(c for c, _ in comps),
        f"{prefix}_D": _c_list(d for _, d in comps),
        f"{prefix}_RISE": _c_list(map(float, rise)),
        f"{prefix}_FALL": _c_list(map(float, fall)),
        f"{prefix}_FALL_HOP": _c_list(map(float, fall_hop)),
    }


def _functions() -> tuple[ca.Function, list[ca.Function]]:
    """The step Function (the library's main one) and the others it calls."""
    from . import running as R

    f = M.functions()
    step = R._kit()["stepper"].step_function
    return step, [f["touchdown"], f["event_state"], f["events"], f["apex"], _light(step)]


def source(step: ca.Function, others: list[ca.Function]) -> str:
    """The hand-written C (phase driver, stride and its batch entry point) for these
    generated Functions."""
    from . import running as R

    stride = STRIDE_C % {
        **B.common_fields(step, others[:4], others[4], STATUS_CODES),
        "EV_DX": M.EV_DX,
        "TOUCHDOWN": others[0].name(),
        "EVENT_STATE": others[1].name(),
        "EVENTS": others[2].name(),
        "APEX": others[3].name(),
        **_phase_fields("COMP", R._COMPRESSION),
        **_phase_fields("DEC", R._DECOMPRESSION),
    }
    entry = B.entry_source(
        "stride", "stride", "cstride", ("NC", 4, 4, "NEV * NV"), "max_stance_time"
    )
    return B.driver_source(step, others[4]) + stride + entry


def write_source(directory: str | os.PathLike[str]) -> str:
    """Write the stride library's C, as :func:`compiled_stride` compiles it (the generated
    Functions, then :func:`source`), into ``directory`` as one file for a build without
    Python (its entry point: ``slipoc_stride_batch``); returns the file's name."""
    return B.write_source(directory, _functions(), source)


class CompiledStride:
    """``slipoc_stride_batch`` of the compiled library (built by :func:`compiled_stride`)."""

    def __init__(self, lib: ctypes.CDLL):
        self._fn = B.bind(lib, "slipoc_stride_batch", 3)

    def run(
        self,
        cases: np.ndarray,
        *,
        max_stance_time: float | None = None,
        tolerances: Tolerances = Tolerances(),
        max_steps: int = _MAX_STEPS,
    ) -> StrideBatch:
        """The strides of ``cases`` (``(n, 12)``, :data:`CASE_COLUMNS`), unchecked: a case
        outside the domain gets status :data:`BAD_INPUT`."""
        shapes = (4, 4, (len(RECORDS), len(VALUES)))
        i, s, ev = B.call(self._fn, cases, shapes, max_stance_time, tolerances, max_steps)
        s = s.T.copy()
        return StrideBatch(i[0], i[1], i[2], i[3], s[0], s[1], s[2], s[3], ev)


@cache
def compiled_stride() -> CompiledStride | None:
    """The stride library, built once per machine (cache of :mod:`slipoc.codegen`); None
    without a compiler, with ``SLIPOC_NO_COMPILE=1`` or when the build fails."""
    lib = B.build(_functions, source, "stride", _LAYOUT)
    return None if lib is None else CompiledStride(lib)


def check_cases(cases: np.ndarray) -> None:
    """Raise :class:`~slipoc.errors.InvalidParameterError` naming the first column and
    case outside the domain of :meth:`slipoc.SLIP.stride` (what the C calls bad input)."""
    col = B.columns(cases, CASE_COLUMNS)
    lim = 1e9
    rmin, l0 = col["collapse_length"], col["l0"]
    ok = {
        "apex_height": (col["apex_height"] > 0) & (col["apex_height"] <= lim),
        "apex_speed": (col["apex_speed"] >= 0) & (col["apex_speed"] <= lim),
        "b": (col["b"] >= 0) & np.isfinite(col["b"]),
        "collapse_length": (rmin > 0) & (rmin < l0),
        "touchdown_angle": np.abs(col["touchdown_angle"]) < math.pi / 2,
        "liftoff_length": (col["liftoff_length"] > rmin) & (col["liftoff_length"] <= l0),
        "ground_height": np.abs(col["ground_height"]) <= lim,
    }
    for name in ("m", "k", "l0", "g", "decompression_stiffness"):
        ok[name] = (col[name] >= 1e-9) & (col[name] <= lim)
    ok["damping ratio"] = np.ones(len(rmin), bool)
    with np.errstate(all="ignore"):
        for kk in ("k", "decompression_stiffness"):
            zeta = col["b"] / (2.0 * np.sqrt(col["m"] * col[kk]))
            ok["damping ratio"] &= ~(zeta > MAX_EXACT_DAMPING_RATIO)
    B.check_columns(col, ok, (*CASE_COLUMNS, "damping ratio"), "SLIP.stride")


def _reason_code(s: StrideResult) -> int:
    """The code of :data:`REASONS` of the Python stride's reason."""
    invariant = "the result broke an invariant (StrideResult.violations)"
    return B.reason_code(REASONS, s.status, s.reason, invariant, _PREFIXES)


def _values(ev: EventState) -> list[float]:
    """An event state as a record of :data:`VALUES` (NaN for a value it has not)."""
    vals = {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy, **ev.extra}
    return [vals.get(v, math.nan) for v in VALUES]


def _fill(out: StrideBatch, i: int, s: StrideResult) -> None:
    """Row ``i`` of ``out`` from the Python stride's result."""
    out.status[i] = STATUS_CODES.index(s.status)
    out.reason[i] = _reason_code(s)
    out.liftoff_by[i] = {"force_zero": 0, "length": 1}.get(s.liftoff_reason, -1)
    out.steps[i] = s.stats.get("steps", 0)
    out.stance_time[i], out.foot_x[i] = s.stance_time, s.foot_x
    out.E_apex0[i] = s.energy.get("E_apex0", math.nan)
    B.fill_records(out, i, s, _values)


def _python_batch(
    c: np.ndarray, max_stance_time: float | None, tolerances: Tolerances
) -> StrideBatch:
    """The strides of checked cases through :func:`slipoc.sim.running.stride` (Python)."""
    from ..results import checked
    from . import running as R

    touchdown = R._kit()["touchdown"]
    out = StrideBatch.empty(len(c))
    for i, row in enumerate(c):
        params, inputs = M.RunningParams(*row[2:8]), M.StrideInputs(*row[8:])
        # Python floats, as SLIP.stride passes them (float ** 2 is not numpy's square).
        s = R.stride(params, inputs, float(row[0]), float(row[1]),
                     max_stance_time=max_stance_time, tolerances=tolerances,
                     backend="python")  # fmt: skip
        s = checked(s, params.l0)
        _fill(out, i, s)
        # The gap of the descent's own Function (models.running.touchdown_from_apex).
        out.gap[i] = touchdown(row[0], row[1], row[2:8], row[8:])[0][0]
    return out


def stride_batch(
    cases: np.ndarray,
    *,
    max_stance_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
    backend: str = "c",
) -> StrideBatch:
    """Exact strides of a batch of cases: ``cases`` ``(n, 12)`` in the order of
    :data:`CASE_COLUMNS` (apex height [m], apex speed [m/s], m [kg], k [N/m], l0 [m],
    b [N s/m], g [m/s^2], collapse length [m], touchdown angle [rad], decompression
    stiffness [N/m], liftoff length [m], ground height [m]; no defaults left).

    ``backend="c"`` runs them in the compiled stride (one call), falling back to
    ``"python"`` (:func:`slipoc.sim.running.stride` with ``backend="python"``, per case)
    without a compiler.
    A case outside the domain of :meth:`slipoc.SLIP.stride` raises
    :class:`~slipoc.errors.InvalidParameterError` naming it.
    """
    return B.run(
        cases, backend, check_cases, compiled_stride,
        lambda lib, c: lib.run(c, max_stance_time=max_stance_time, tolerances=tolerances),
        lambda c: _python_batch(c, max_stance_time, tolerances),
    )  # fmt: skip


_EXTRA = ("r", "theta", "rdot", "thetadot", "E", "E_spring", "leg_force")


def _state(rec: np.ndarray) -> EventState:
    """A stance event record as :func:`slipoc.sim.running._event` builds it."""
    v = rec.tolist()
    return EventState(v[0], v[1], v[2], v[3], v[4], dict(zip(_EXTRA, v[5:], strict=True)))


def stride_result(
    params: M.RunningParams,
    inputs: M.StrideInputs,
    apex: tuple[float, float],
    *,
    max_stance_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
) -> StrideResult | None:
    """:func:`slipoc.sim.running.stride` (without dense output or sensitivities) through the
    compiled stride: the same :class:`~slipoc.results.StrideResult`, field by field
    (tests/test_cstride.py). None without a compiler or for a case the C screens out (the
    caller then runs the Python stride). An invariant the C finds broken is left to
    :func:`slipoc.results.checked`, as the Python stride leaves it."""
    lib = compiled_stride()
    if lib is None:
        return None
    apex_height, apex_speed = apex
    case = np.array([[apex_height, apex_speed, *params.vector(), *inputs.vector()]])
    out = lib.run(case, max_stance_time=max_stance_time, tolerances=tolerances)
    status = STATUS_CODES[out.status[0]]
    if status == "bad_input":
        return None
    e0 = out.E_apex0[0]  # (np.float64, as mechanical_energy gives it in the Python stride)
    start = EventState(0.0, 0.0, apex_height, apex_speed, 0.0, {"E": e0})
    res = StrideResult(
        status="ok" if status == "invalid_result" else status,
        reason="" if status in ("ok", "invalid_result") else out.reason_text(0),
        inputs=inputs.record(apex_height, apex_speed),
        start=start,
        foot_y=inputs.ground_height,
    )
    res.energy["E_apex0"] = e0
    ev = out.events[0]
    if not out.gap[0] < 0.0:
        res.foot_x = float(out.foot_x[0])
        res.touchdown = _state(ev[0])
        res.energy["E_td"] = res.touchdown.E
    if not np.isnan(ev[1, 0]):
        res.bottom = _state(ev[1])
    if out.reason[0] >= 4 or status in ("ok", "invalid_result"):  # compression ran
        res.stats["steps"] = int(out.steps[0])
    if out.liftoff_by[0] >= 0:
        lo = res.liftoff = _state(ev[2])
        res.liftoff_reason = ("force_zero", "length")[out.liftoff_by[0]]
        res.stance_time = float(out.stance_time[0])
        res.energy.update(E_lo=lo.E, E_spring_lo=lo.E_spring, E_lo_body=lo.E - lo.E_spring)
    if not np.isnan(ev[3, 0]):
        a = ev[3].tolist()
        res.apex = EventState(a[0], a[1], a[2], a[3], a[4], {"E": ev[3, 9]})
        res.energy["E_apex"] = ev[3, 9]
    if res.status != "ok":
        reason = out.reason[0]
        res.failure_state = (
            start if reason == 1 else res.touchdown if reason in (2, 3) else
            res.liftoff if reason == 15 else _state(ev[4])
        )  # fmt: skip
    return res


__all__ = [
    "BAD_INPUT",
    "CASE_COLUMNS",
    "REASONS",
    "RECORDS",
    "STATUS_CODES",
    "VALUES",
    "CompiledStride",
    "StrideBatch",
    "check_cases",
    "compiled_stride",
    "source",
    "stride_batch",
    "stride_result",
    "write_source",
]
