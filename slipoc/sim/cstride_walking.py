"""The whole walking step of the bipedal SLIP in C, for batches of cases (Shahbazi 2017 s.4).

:func:`slipoc.sim.walking.step` chains single stance on the hind leg until the touchdown
(56), double stance with the midpoint and the virtual bottom marked on the way (where
Shahbazi 2017 (63) updates the stiffness) until the hind leg lifts off (57), single stance
on the fore leg until the next VLO, the start checks of every phase
(:func:`slipoc.models.walking.start_failure`) and the invariants
(:func:`slipoc.results.checked`) in Python over the C phase driver. Here that chain is
written once in C (:data:`slipoc.sim.cstride_walking_c.STEP_C`, hand-written) and
compiled into one library with the generated step, record and event-rate Functions and
the phase driver (each phase on its own step, :func:`phase_step`: the full step cut to
the phase's legs and watched events, the same to the last bit wherever the driver reads
it, with about 30 % fewer instructions), as :mod:`slipoc.sim.cstride` does for the
running stride: a batch of steps is one call, :func:`step_batch` (arrays of cases in, a
:class:`StepBatch` of arrays out, no per-case objects), and
:func:`slipoc.sim.cstride_walking_result.step_result` is one step as the
:class:`~slipoc.results.StepResult` of :func:`slipoc.sim.walking.step`, which uses it.

The C follows the Python statement by statement (same Functions, comparisons, tables and
floating-point operation order), so the results agree bit for bit
(tests/test_cstride_walking.py). A callable stiffness update (Shahbazi 2017's energy
regulator, :class:`slipoc.control.walking.EnergyRegulator`) is called back from the C
at the virtual bottom. What the C does not do goes through the Python step: uneven
ground, dense output and the sensitivities' recorded phases.

Cases are rows of :data:`CASE_COLUMNS` (the VLO, :class:`~slipoc.models.walking.
WalkingParams`' vector, :class:`~slipoc.models.walking.StepInputs`' vector, with
``stiffness_update`` NaN for none). Status codes index :data:`STATUS_CODES`, reasons
:data:`REASONS`, failure phases :data:`PHASES`. Code :data:`BAD_INPUT` is a case outside
the domain of :meth:`slipoc.BSLIP.step`: the C screens every case before it integrates;
:func:`step_batch` raises :class:`~slipoc.errors.InvalidParameterError` for it instead.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import os
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any, ClassVar

import casadi as ca
import numpy as np

from ..models import walking as W
from ..models.params import MAX_EXACT_DAMPING_RATIO
from ..results import EventState, StepResult
from . import cbatch as B
from . import walking as S
from .cbatch import _light
from .cdriver import FAILURES
from .cstride_walking_c import STEP_C, dispatch, tables
from .engine import _M, Tolerances

if TYPE_CHECKING:
    from _ctypes import CFuncPtr

#: The columns of a case, in the order of a row of :func:`step_batch`'s ``cases``.
CASE_COLUMNS = (
    "vlo_height",
    "vlo_speed",
    "vlo_vertical_speed",
    *W.WalkingParams.NAMES,
    *W.StepInputs.NAMES,
    "stance_ground_height",
    "ground_height",
)
#: Status names by code (the statuses of :data:`slipoc.results.STATUSES` a step reaches).
STATUS_CODES = (
    "ok",
    "airborne",
    "no_touchdown",
    "fell",
    "leg_collapsed",
    "backward",
    "fore_liftoff",
    "no_vlo",
    "no_liftoff",
    "integration_failed",
    "invalid_result",
    "bad_input",
)
BAD_INPUT = STATUS_CODES.index("bad_input")
#: :attr:`StepResult.failure_phase` by code (-1: none).
PHASES = ("vlo", "single_stance_1", "double_stance", "single_stance_2")
_INVARIANT = "the result broke an invariant (StepResult.violations)"
_NO_TIME_SCALE = "step size out of the float range (walking.no_time_scale_reason)"


class _Placeholder:
    """Stands for a callable's answer in the reason's template (``{update}``)."""

    def __repr__(self) -> str:
        return "{update}"


_BAD_UPDATE = S.bad_update_reason(_Placeholder())
_BELOW_GROUND = "the swing leg's tip starts below the fore foot's ground (its numbers: step_result)"
#: Reasons by code: the Python step's wording, from its own tables (FAILURES' take
#: ``{max_steps}``).
REASONS = tuple(
    dict.fromkeys(
        [
            "",
            *(c.reason for c in (*W.SS1_START, *W.DS_START, *W.SS2_START)),
            *(r for tab in (S._SS1_FAIL, S._DS_FAIL, S._SS2_FAIL) for _, r in tab.values()),
            *(r for _, r in S._TIMEOUTS),
            *FAILURES.values(),
            _BAD_UPDATE,
            _BELOW_GROUND,
            _NO_TIME_SCALE,
            _INVARIANT,
            "a case outside the domain of BSLIP.step",
        ]
    )
)
#: The event records of :attr:`StepBatch.events`, and their values (NaN: a value
#: :func:`slipoc.sim.walking._event` leaves out, a swing leg's; ``c_h``, ``c_f`` are the
#: phase's contact flags).
RECORDS = ("vlo", "touchdown", "virtual_bottom", "midpoint", "liftoff", "vlo_next", "failure_state")
VALUES = ("t", "x", "y", "dx", "dy", "c_h", "c_f", *W.RECORD)
SCALARS = ("x_fore", "stiffness_after_bottom", "E_min", "E_spring_hind_lo", "E_lo_after")
_LAYOUT = "slipoc-cstride-walking/3"  # /2: cbatch.entry_source; /3: a step per phase
_MAX_STEPS = B.MAX_STEPS
_NW = len(VALUES)
#: The reasons with numbers in them, by their start (what _reason_code matches).
_PREFIXES = {
    _NO_TIME_SCALE: "step size out of the float range",
    _BELOW_GROUND: "the swing leg's tip starts",
    _BAD_UPDATE: "stiffness update returned",
}


@dataclass
class StepBatch(B.Batch):
    """The results of ``n`` steps as arrays (NaN where a step did not get).

    ``status``, ``reason``, ``failure_phase`` (codes: :data:`STATUS_CODES`,
    :data:`REASONS`, :data:`PHASES`, -1 none), ``phases`` (integrated phases), ``steps``
    (accepted integrator steps), ``scalars`` ``(n, 5)``: :data:`SCALARS` (x_fore [m],
    the stiffness after the virtual bottom [N/m], E_min, E_spring_hind_lo and E_lo_after
    [J]), ``events`` ``(n, 7, 22)``: the records :data:`RECORDS` of the values
    :data:`VALUES` (SI units, the world frame).
    """

    status: np.ndarray
    reason: np.ndarray
    failure_phase: np.ndarray
    phases: np.ndarray
    steps: np.ndarray
    scalars: np.ndarray
    events: np.ndarray
    STATUS_CODES: ClassVar = STATUS_CODES
    RECORDS: ClassVar = RECORDS
    INTS: ClassVar = {"status": 0, "reason": 0, "failure_phase": -1, "phases": 0, "steps": 0}
    SHAPES: ClassVar = {"scalars": (len(SCALARS),), "events": (len(RECORDS), _NW)}

    def value(self, record: str, name: str) -> np.ndarray:
        """One value of :data:`VALUES` of one record, for every case."""
        return self.events[:, RECORDS.index(record), VALUES.index(name)]

    def reason_text(
        self, i: int, update: object = "<no stiffness>", case: np.ndarray | None = None
    ) -> str:
        """Case ``i``'s reason in words (the Python step's; ``update``: what a callable
        stiffness update returned, ``case`` the case's row, for the reasons with numbers)."""
        text = REASONS[self.reason[i]]
        if text == _BELOW_GROUND and case is not None:
            names = ("vlo_height", "touchdown_angle", "l0", "stance_ground_height", "ground_height")
            y, th, l0, hh, hf = (float(case[CASE_COLUMNS.index(n)]) for n in names)
            y_td = l0 * math.cos(th)
            y_td += hf - hh
            return S.below_ground_reason(y_td, y - hh if hh else y, hf, y, l0, th)
        return text.format(max_steps=_MAX_STEPS, update=repr(update))


#: The phases of the C step (Shahbazi 2017 s.4): name, the events always watched, the
#: marks watched until they are seen (their masks stay inputs), the contact flags
#: ``(c_h, c_f)`` that also choose the phase's step in C (``slipoc_wphase_of``).
_PHASES: tuple[
    tuple[str, list[tuple[int, int]], list[tuple[int, int]], tuple[float, float]], ...
] = (
    ("ss1", S._SS1, [], (1.0, 0.0)),
    ("ds", S._DS, S._DS_MARKS, (1.0, 1.0)),
    ("ss2", S._SS2, [], (0.0, 1.0)),
)


def phase_step(
    step: ca.Function,
    name: str,
    always: list[tuple[int, int]],
    marks: list[tuple[int, int]],
    contacts: tuple[float, float],
) -> ca.Function:
    """The fused step ``step`` (:class:`~slipoc.sim.engine.Stepper`'s, same inputs and
    outputs) of one phase: its graph replayed with the phase's contact flags, the hind
    foot at 0 and the masks of ``always`` (``(component, direction)``) as constants, the
    components the phase does not watch left out (0 in ``g_next``, ``g_dot_next`` and
    ``g_start``, no crossing in ``first``), then casadi's common-subexpression
    elimination (the legs at the step's ends are shared by the right-hand side
    Shahbazi 2017 (1) and the events).

    Every operation left is the full step's on the same operands, so every output the
    phase driver reads is the full step's, bit for bit (tests/test_cstride_walking.py):
    a flag of 1 or 0 only drops ``1 *`` and the swing leg's ``0 *`` terms, and the
    driver reads the watched components alone. About 30 % fewer operations: the swing
    leg in single stance, and 5 (single stance) or 9 (double stance) of the 10 events at
    the step's nine points."""
    x, p, h, tol, rise, fall = step.sx_in()
    q, r, f = ca.SX(p), ca.SX(rise), ca.SX(fall)
    q[W.I_XH] = 0.0  # the step's frame is the hind foot's
    q[W.I_CH], q[W.I_CF] = contacts
    watched = {c for c, _ in (*always, *marks)}
    ng = len(W.EVENTS)
    for c in range(ng):  # a mask of a component always watched, or never, is a constant
        if c not in watched:
            r[c] = f[c] = 0.0
    for c, d in always:
        r[c], f[c] = float(d >= 0), float(d <= 0)
    x_new, err, g, g_dot, first, g0 = step.call([x, q, h, tol, r, f])

    def watched_only(v: ca.SX, other: float) -> ca.SX:
        return ca.vertcat(*(v[c] if c in watched else ca.SX(other) for c in range(ng)))

    outs = [
        x_new,
        err,
        watched_only(g, 0.0),
        watched_only(g_dot, 0.0),
        ca.vertcat(watched_only(first, float(_M)), first[ng]),
        watched_only(g0, 0.0),
    ]
    return ca.Function(name, step.sx_in(), ca.cse(outs), step.name_in(), step.name_out())


def _functions(feet: bool = False) -> tuple[ca.Function, list[ca.Function]]:
    """The library's Functions: the first phase's step (the library's main one), then the
    record and event rates of level ground, or (``feet``) of the fore foot on its own
    ground (:func:`slipoc.models.walking.rhs_feet`), the other phases' steps and the
    three light steps (:func:`phase_step`, :func:`slipoc.sim.cbatch._light`)."""
    full = S._kit(feet)["stepper"].step_function
    f = W.functions_feet() if feet else W.functions()
    steps = [phase_step(full, f"{full.name()}_{n}", a, mk, c) for n, a, mk, c in _PHASES]
    return steps[0], [f["record"], f["event_rates"], *steps[1:], *map(_light, steps)]


def source(step: ca.Function, others: list[ca.Function]) -> str:
    """The hand-written C (the phases' dispatcher, the phase driver, the step and its
    batch entry point: a NULL ``update`` leaves every case its ``stiffness_update``
    column) for these Functions (:func:`_functions`)."""
    text_dispatch, one, light = dispatch(step, others)
    text = STEP_C % {
        **B.common_fields(one, others[:2], light, STATUS_CODES),
        "TABLES": tables(STATUS_CODES, REASONS),
        "RECORD": others[0].name(),
        "RATES": others[1].name(),
        "NG": len(W.EVENTS),
        "NP": step.size1_in(1),
        "LENGTH_SLACK": repr(W.LENGTH_SLACK),
        "I_XH": W.I_XH,
        "I_XF": W.I_XF,
        "I_CH": W.I_CH,
        "I_CF": W.I_CF,
        "I_YTD": W.I_YTD,
        "EV_MID": W.EV_MID,
        "EV_VBOTTOM": W.EV_VBOTTOM,
        "R_FAIL": REASONS.index(FAILURES[1]),
        "R_NO_TIME_SCALE": REASONS.index(_NO_TIME_SCALE),
        "R_BAD_UPDATE": REASONS.index(_BAD_UPDATE),
        "R_BELOW_GROUND": REASONS.index(_BELOW_GROUND),
        "FEET": int(step.size1_in(1) == len(W.PARAMS_FEET)),
        "R_INVARIANT": REASONS.index(_INVARIANT),
        "R_BAD_INPUT": len(REASONS) - 1,
        "N_SS1_START": len(W.SS1_START),
        "N_DS_START": len(W.DS_START),
        "N_SS2_START": len(W.SS2_START),
    }
    entry = B.entry_source("step", "wstep", "cstride_walking", ("NCW", 5, 5, "NEW * NW"),
                           "max_phase_time", "slipoc_update_fn update")  # fmt: skip
    driver = B.driver_source(one, light)
    return text_dispatch + driver + text + entry


def write_source(directory: str | os.PathLike[str], feet: bool = False) -> str:
    """Write the step library's C (level ground; ``feet``: the library of the cases whose
    feet stand on different grounds), as :func:`compiled_step` compiles it, into
    ``directory`` as one file for a build without Python (its entry point:
    ``slipoc_step_batch``); returns the file's name."""
    return B.write_source(directory, _functions(feet), source)


class CompiledStep:
    """``slipoc_step_batch`` of the compiled libraries (built by :func:`compiled_step`):
    the level-ground one, and the one of the feet on different grounds (built when a
    case needs it)."""

    def __init__(self, fn: Any):
        self._fn = fn
        self._feet: Any = None

    def run(
        self,
        cases: np.ndarray,
        *,
        max_phase_time: float | None = None,
        tolerances: Tolerances = Tolerances(),
        max_steps: int = _MAX_STEPS,
        update: CFuncPtr | None = None,
    ) -> StepBatch:
        """The steps of ``cases`` (``(n, 13)``, :data:`CASE_COLUMNS`), unchecked: a case
        outside the domain gets status :data:`BAD_INPUT`. ``update`` (a ctypes callback,
        ``double (*)(const double *record)``) replaces the ``stiffness_update`` column."""
        c = np.ascontiguousarray(cases, dtype=float)
        uneven = c[:, -2] != c[:, -1]
        if uneven.any():  # those cases through the feet's library, the others as they are
            feet = self._feet or _build(True)
            if feet is None:
                raise RuntimeError("slipoc_step_batch: the feet's library did not build")
            self._feet = feet
            parts = [(~uneven, self._fn), (uneven, feet)]
            out = StepBatch.empty(len(c))
            for mask, fn in parts:
                if mask.any():
                    sub = self._call(fn, c[mask], max_phase_time=max_phase_time,
                                     tolerances=tolerances, max_steps=max_steps,
                                     update=update)  # fmt: skip
                    for f in dataclasses.fields(out):
                        getattr(out, f.name)[mask] = getattr(sub, f.name)
            return out
        return self._call(self._fn, c, max_phase_time=max_phase_time, tolerances=tolerances,
                          max_steps=max_steps, update=update)  # fmt: skip

    @staticmethod
    def _call(
        fn: Any,
        c: np.ndarray,
        *,
        max_phase_time: float | None,
        tolerances: Tolerances,
        max_steps: int,
        update: CFuncPtr | None,
    ) -> StepBatch:
        shapes = (5, len(SCALARS), (len(RECORDS), _NW))
        fn_update = None if update is None else ctypes.cast(update, ctypes.c_void_p)
        i, scal, ev = B.call(fn, c, shapes, max_phase_time, tolerances, max_steps, fn_update)
        return StepBatch(i[0], i[1], i[2], i[3], i[4], scal, ev)


@cache
def _build(feet: bool) -> Any:
    """One step library's entry point, built once per machine (cache of
    :mod:`slipoc.codegen`); None when compiling is off or the build fails."""
    lib = B.build(lambda: _functions(feet), source, "walkstep", _LAYOUT)
    return None if lib is None else B.bind(lib, "slipoc_step_batch", 4)


@cache
def compiled_step() -> CompiledStep | None:
    """The step libraries (the feet's built at its first case); None without a compiler,
    with ``SLIPOC_NO_COMPILE=1`` or when the build fails."""
    fn = _build(False)
    return None if fn is None else CompiledStep(fn)


def check_cases(cases: np.ndarray) -> None:
    """Raise :class:`~slipoc.errors.InvalidParameterError` naming the first column and
    case outside the domain of :meth:`slipoc.BSLIP.step` (what the C calls bad input)."""
    col = B.columns(cases, CASE_COLUMNS)
    lim, lmin, l0, ku = 1e9, col["collapse_length"], col["l0"], col["stiffness_update"]
    inside = lambda v, lo, hi: (v >= lo) & (v <= hi)  # noqa: E731
    above = col["vlo_height"] - col["stance_ground_height"]  # the stance leg's length
    ok = {
        "stance_ground_height": inside(col["stance_ground_height"], -lim, lim),
        "ground_height": inside(col["ground_height"], -lim, lim),
        "vlo_height": inside(col["vlo_height"], -lim, lim) & (above > lmin) & (above <= l0),
        "vlo_speed": (col["vlo_speed"] > 0) & (col["vlo_speed"] <= lim),
        "vlo_vertical_speed": inside(col["vlo_vertical_speed"], -lim, lim),
        "b": (col["b"] >= 0) & np.isfinite(col["b"]),
        "collapse_length": (lmin > 0) & (lmin < l0),
        "touchdown_angle": (col["touchdown_angle"] > 0) & (col["touchdown_angle"] < math.pi / 2),
        "stiffness_update": np.isnan(ku) | inside(ku, 1e-9, lim),
    }
    for name in ("m", "k", "l0", "g"):
        ok[name] = inside(col[name], 1e-9, lim)
    with np.errstate(all="ignore"):
        root_m = np.sqrt(col["m"])
        ok["damping ratio"] = (col["b"] / (2.0 * root_m * np.sqrt(col["k"]))) <= (
            MAX_EXACT_DAMPING_RATIO
        )
        ok["damping ratio"] &= np.isnan(ku) | (
            col["b"] / (2.0 * root_m * np.sqrt(ku)) <= MAX_EXACT_DAMPING_RATIO
        )
    first = ("m", "k", "l0", "b", "g", "collapse_length", "stance_ground_height", "ground_height")
    B.check_columns(col, ok, (*first, *CASE_COLUMNS, "damping ratio"), "BSLIP.step")


def _reason_code(s: StepResult) -> int:
    """The code of :data:`REASONS` of the Python step's reason."""
    return B.reason_code(REASONS, s.status, s.reason, _INVARIANT, _PREFIXES)


def _values(ev: EventState) -> list[float]:
    """An event state as a record of :data:`VALUES` (flags from the extras it has)."""
    x = ev.extra
    flags = [1.0 if "l_h" in x else 0.0, 1.0 if "l_f" in x else 0.0]
    return [ev.t, ev.x, ev.y, ev.dx, ev.dy, *flags, *(x.get(n, math.nan) for n in W.RECORD)]


def _fill(out: StepBatch, i: int, s: StepResult) -> None:
    """Row ``i`` of ``out`` from the Python step's result."""
    out.status[i] = STATUS_CODES.index(s.status)
    out.reason[i] = _reason_code(s)
    out.failure_phase[i] = -1 if s.failure_phase is None else PHASES.index(s.failure_phase)
    out.phases[i], out.steps[i] = s.stats.get("phases", 0), s.stats.get("steps", 0)
    out.scalars[i] = [
        s.x_fore,
        s.stiffness_after_bottom,
        *(s.energy.get(k, math.nan) for k in SCALARS[2:]),
    ]
    B.fill_records(out, i, s, _values)


def step_batch(
    cases: np.ndarray,
    *,
    max_phase_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
    backend: str = "c",
) -> StepBatch:
    """Exact walking steps of a batch of cases: ``cases`` ``(n, 13)`` in
    the order of :data:`CASE_COLUMNS` (VLO height [m], VLO speed [m/s], VLO vertical
    speed [m/s], m [kg], k [N/m], l0 [m], b [N s/m], g [m/s^2], collapse length [m],
    touchdown angle [rad], stiffness update [N/m] or NaN for none, the world heights of
    the stance foot's ground and of the ground the fore foot lands on [m]; no defaults
    left).

    ``backend="c"`` runs them in the compiled step (one call), falling back to
    ``"python"`` (:func:`slipoc.sim.walking.step` through the Python chain, per case)
    without a compiler. A case outside the domain of :meth:`slipoc.BSLIP.step` raises
    :class:`~slipoc.errors.InvalidParameterError` naming it.
    """
    return B.run(
        cases, backend, check_cases, compiled_step,
        lambda lib, c: lib.run(c, max_phase_time=max_phase_time, tolerances=tolerances),
        lambda c: _python_batch(c, max_phase_time, tolerances),
    )  # fmt: skip


def _python_batch(c: np.ndarray, max_phase_time: float | None, tolerances: Tolerances) -> StepBatch:
    """The steps of checked cases through :func:`slipoc.sim.walking.step` (Python)."""
    out = StepBatch.empty(len(c))
    for i, row in enumerate(c.tolist()):
        ku = None if math.isnan(row[10]) else row[10]
        m, k, l0, b, g = row[3:8]
        s = S.step(m, k, l0, b, g, row[0], row[1], row[9], vlo_vertical_speed=row[2],
                   stiffness_update=ku, collapse_length=row[8], max_phase_time=max_phase_time,
                   tolerances=tolerances, ground_heights=(row[11], row[12]),
                   backend="python")  # fmt: skip
        _fill(out, i, s)
    return out


__all__ = [
    "BAD_INPUT",
    "CASE_COLUMNS",
    "PHASES",
    "REASONS",
    "RECORDS",
    "SCALARS",
    "STATUS_CODES",
    "VALUES",
    "CompiledStep",
    "StepBatch",
    "check_cases",
    "compiled_step",
    "phase_step",
    "source",
    "step_batch",
    "write_source",
]
