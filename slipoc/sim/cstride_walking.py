"""The whole walking step of the bipedal SLIP in C, for batches of cases (Shahbazi 2017 s.4).

:func:`slipoc.sim.walking.step` chains single stance on the hind leg until the touchdown
(56), double stance with the midpoint and the virtual bottom marked on the way (where
Shahbazi 2017 (63) updates the stiffness) until the hind leg lifts off (57), single stance
on the fore leg until the next VLO, the start checks of every phase
(:func:`slipoc.models.walking.start_failure`) and the invariants
(:func:`slipoc.results.checked`) in Python over the C phase driver. Here that chain is
written once in C (:data:`slipoc.sim.cstride_walking_c.STEP_C`, hand-written) and
compiled into one library with the generated step, record and event-rate Functions and
the phase driver, as :mod:`slipoc.sim.cstride` does for the running stride: a batch of
steps is one call, :func:`step_batch` (arrays of cases in, a :class:`StepBatch` of arrays
out, no per-case objects), and :func:`step_result` is one step as the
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
import hashlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..codegen.compile import cache_key
from ..errors import InvalidParameterError
from ..models import walking as W
from ..models.params import MAX_EXACT_DAMPING_RATIO
from ..results import EventState, StepResult, checked
from ..validation import check_positive
from . import walking as S
from .cdriver import _FLAGS, _M, DRIVER_C, FAILURES, _library
from .cstride import _WORK, _c_list, _light, _with_light_steps, work_checks
from .cstride_walking_c import STEP_C
from .engine import Tolerances, event_spec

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
_LAYOUT = "slipoc-cstride-walking/1"
_MAX_STEPS = 100_000  # the phase step limit of the Python step (Stepper.integrate's)
_NW = len(VALUES)


@dataclass
class StepBatch:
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

    @classmethod
    def empty(cls, n: int) -> StepBatch:
        i = lambda: np.zeros(n, dtype=np.intc)  # noqa: E731
        ev = np.full((n, len(RECORDS), _NW), math.nan)
        return cls(i(), i(), i() - 1, i(), i(), np.full((n, len(SCALARS)), math.nan), ev)

    def status_names(self) -> np.ndarray:
        """The statuses as strings."""
        return np.asarray(STATUS_CODES)[self.status]

    def record(self, name: str) -> np.ndarray:
        """The ``(n, 22)`` values of one record of :data:`RECORDS`."""
        return self.events[:, RECORDS.index(name)]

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


def _spec(name: str, events: list[tuple[int, int]]) -> str:
    comps, rise, fall = event_spec(events, len(W.EVENTS))
    return (
        f"static const int {name}_c[] = {{{_c_list(c for c, _ in comps)}}}, "
        f"{name}_d[] = {{{_c_list(d for _, d in comps)}}};\n"
        f"static const double {name}_rise[] = {{{_c_list(map(float, rise))}}}, "
        f"{name}_fall[] = {{{_c_list(map(float, fall))}}};\n"
    )


def _struct(name: str, n: int) -> str:
    return f"{{{name}_c, {name}_d, {name}_rise, {name}_fall, {n}}}"


def _tables() -> str:
    """The C tables of :data:`~slipoc.sim.cstride_walking_c.STEP_C` from
    :mod:`slipoc.sim.walking`'s: the phases' event specs (double stance with each subset
    of its marks, by bit: 1 the midpoint, 2 the virtual bottom), the start checks, the
    failures by event position and the time limits' statuses."""
    mid, vb = S._DS_MARKS
    ds = {0: S._DS, 1: S._DS + [mid], 2: S._DS + [vb], 3: S._DS + [mid, vb]}
    text = _spec("ss1", S._SS1) + _spec("ss2", S._SS2)
    text += "".join(_spec(f"ds{b}", spec) for b, spec in ds.items())
    text += f"static const slipoc_spec ss1 = {_struct('ss1', len(S._SS1))};\n"
    text += f"static const slipoc_spec ss2 = {_struct('ss2', len(S._SS2))};\n"
    structs = ", ".join(_struct(f"ds{b}", len(spec)) for b, spec in ds.items())
    text += f"static const slipoc_spec ds_specs[4] = {{{structs}}};\n"
    for name, checks in (("ss1", W.SS1_START), ("ds", W.DS_START), ("ss2", W.SS2_START)):
        rows = ", ".join(
            f"{{{W.EVENTS.index(c.event)}, {c.sign}, {int(c.slack)}, "
            f"{STATUS_CODES.index(c.status)}, {REASONS.index(c.reason)}}}"
            for c in checks
        )
        text += f"static const slipoc_check {name}_start[] = {{{rows}}};\n"
    for name, fails, n in (
        ("ss1", S._SS1_FAIL, len(S._SS1)),
        ("ds", S._DS_FAIL, len(S._DS)),
        ("ss2", S._SS2_FAIL, len(S._SS2)),
    ):
        rows = ", ".join(
            "{-1, -1}"
            if k not in fails
            else f"{{{STATUS_CODES.index(fails[k][0])}, {REASONS.index(fails[k][1])}}}"
            for k in range(n)
        )
        text += f"static const int {name}_fail[][2] = {{{rows}}};\n"
    rows = ", ".join(f"{{{STATUS_CODES.index(s)}, {REASONS.index(r)}}}" for s, r in S._TIMEOUTS)
    return text + f"static const int timeouts[3][2] = {{{rows}}};\n"


def _functions(feet: bool = False) -> tuple[ca.Function, list[ca.Function]]:
    """The step Function (the library's main one) and the others it calls: level ground,
    or (``feet``) the fore foot on its own ground (:func:`slipoc.models.walking.rhs_feet`)."""
    step = S._kit(feet)["stepper"].step_function
    f = W.functions_feet() if feet else W.functions()
    return step, [f["record"], f["event_rates"], _light(step)]


def source(step: ca.Function, others: list[ca.Function]) -> str:
    """The hand-written C (phase driver and step) for these generated Functions."""
    driver = DRIVER_C % {
        "M": _M,
        "N_ARG": max(step.sz_arg(), 6),
        "N_RES": max(step.sz_res(), 6),
        "STEP": step.name(),
        "NX": step.size1_in(0),
        "NG": step.size1_out(2),
    }
    driver = _with_light_steps(driver, others[2].name())
    iw, w = _WORK
    codes = {f"S_{s.upper()}": i for i, s in enumerate(STATUS_CODES)}
    text = STEP_C % {
        "IW": iw,
        "W": w,
        "WORK_CHECKS": work_checks(step, others[:2], others[2]),
        "TABLES": _tables(),
        "RECORD": others[0].name(),
        "RATES": others[1].name(),
        "NG": len(W.EVENTS),
        "NP": step.size1_in(1),
        "LENGTH_SLACK": repr(W.LENGTH_SLACK),
        "PI": repr(math.pi),
        "HALF_PI": repr(math.pi / 2),
        "MAX_ZETA": repr(MAX_EXACT_DAMPING_RATIO),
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
        **codes,
    }
    return driver + text


def write_source(directory: str | os.PathLike[str], feet: bool = False) -> str:
    """Write the step library's C (level ground; ``feet``: the library of the cases whose
    feet stand on different grounds), as :func:`compiled_step` compiles it, into
    ``directory`` as one file for a build without Python (its entry point:
    ``slipoc_step_batch``); returns the file's name."""
    from ..codegen.compile import generate_source

    step, others = _functions(feet)
    path = generate_source(step, directory, extra=others)
    path.write_text(path.read_text() + source(step, others))
    return path.name


def _entry(lib: ctypes.CDLL) -> ctypes._NamedFuncPointer:
    fn = lib.slipoc_step_batch
    d, i, v = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
    fn.argtypes = [i, v, d, d, d, i, v, v, v, v]
    fn.restype = i
    return fn


class CompiledStep:
    """``slipoc_step_batch`` of the compiled libraries (built by :func:`compiled_step`):
    the level-ground one, and the one of the feet on different grounds (built when a
    case needs it)."""

    def __init__(self, fn: ctypes._NamedFuncPointer):
        self._fn = fn
        self._feet: ctypes._NamedFuncPointer | None = None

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
        outside the domain gets status :data:`BAD_INPUT`. ``update`` (a ctypes callback of
        :data:`_UPDATE_FN`) replaces the ``stiffness_update`` column."""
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
                    for name in ("status", "reason", "failure_phase", "phases", "steps",
                                 "scalars", "events"):  # fmt: skip
                        getattr(out, name)[mask] = getattr(sub, name)
            return out
        return self._call(self._fn, c, max_phase_time=max_phase_time, tolerances=tolerances,
                          max_steps=max_steps, update=update)  # fmt: skip

    @staticmethod
    def _call(
        fn: ctypes._NamedFuncPointer,
        c: np.ndarray,
        *,
        max_phase_time: float | None,
        tolerances: Tolerances,
        max_steps: int,
        update: CFuncPtr | None,
    ) -> StepBatch:
        c = np.ascontiguousarray(c)
        n = len(c)
        ints = np.empty((n, 5), dtype=np.intc)
        scal = np.empty((n, len(SCALARS)))
        ev = np.empty((n, len(RECORDS), _NW))
        code = fn(
            n, c.ctypes.data, math.nan if max_phase_time is None else float(max_phase_time),
            tolerances.rtol, tolerances.atol, max_steps,
            None if update is None else ctypes.cast(update, ctypes.c_void_p), ints.ctypes.data,
            scal.ctypes.data, ev.ctypes.data,
        )  # fmt: skip
        if code:
            raise RuntimeError("slipoc_step_batch: a generated Function outgrew its work arrays")
        i = ints.T.copy()
        return StepBatch(i[0], i[1], i[2], i[3], i[4], scal, ev)


@cache
def _build(feet: bool) -> ctypes._NamedFuncPointer | None:
    """One step library's entry point, built once per machine (cache of
    :mod:`slipoc.codegen`); None when the build fails."""
    step, others = _functions(feet)
    src = source(step, others)
    h = hashlib.sha256(cache_key(step, _FLAGS).encode())
    for g in others:
        h.update(g.serialize().encode())
    h.update((src + _LAYOUT).encode())
    lib = _library(step, "walkstep", src, h.hexdigest(), others)
    return None if lib is None else _entry(lib)


@cache
def compiled_step() -> CompiledStep | None:
    """The step libraries (the feet's built at its first case); None without a compiler,
    with ``SLIPOC_NO_COMPILE=1`` or when the build fails."""
    if os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes"):
        return None
    fn = _build(False)
    return None if fn is None else CompiledStep(fn)


def check_cases(cases: np.ndarray) -> None:
    """Raise :class:`~slipoc.errors.InvalidParameterError` naming the first column and
    case outside the domain of :meth:`slipoc.BSLIP.step` (what the C calls bad input)."""
    c = np.asarray(cases, dtype=float)
    if c.ndim != 2 or c.shape[1] != len(CASE_COLUMNS):
        raise InvalidParameterError("cases", c.shape, f"an (n, {len(CASE_COLUMNS)}) array")
    col = {n: c[:, j] for j, n in enumerate(CASE_COLUMNS)}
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
    for name in (*first, *CASE_COLUMNS, "damping ratio"):
        bad: np.ndarray = np.flatnonzero(~ok[name]) if name in ok else np.zeros(0, int)
        if len(bad):
            i = int(bad[0])
            value = col[name][i] if name in col else col["b"][i]
            raise InvalidParameterError(
                f"cases[{i}].{name}", value, "inside the domain of BSLIP.step (its docstring)"
            )


def _reason_code(s: StepResult) -> int:
    """The code of :data:`REASONS` of the Python step's reason."""
    if s.status == "invalid_result":
        return REASONS.index(_INVARIANT)
    for code, text in FAILURES.items():
        if s.reason == text.format(max_steps=_MAX_STEPS):
            return REASONS.index(FAILURES[code])
    if s.reason.startswith("step size out of the float range"):
        return REASONS.index(_NO_TIME_SCALE)
    if s.reason.startswith("the swing leg's tip starts"):
        return REASONS.index(_BELOW_GROUND)
    if s.reason.startswith("stiffness update returned"):
        return REASONS.index(_BAD_UPDATE)
    return REASONS.index(s.reason)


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
    for j, name in enumerate(RECORDS):
        ev: EventState | None = getattr(s, name)
        if ev is not None:
            out.events[i, j] = _values(ev)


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
    if backend not in ("c", "python"):
        raise InvalidParameterError("backend", backend, "'c' or 'python'")
    c = np.ascontiguousarray(cases, dtype=float)
    check_cases(c)
    lib = compiled_step() if backend == "c" else None
    if lib is not None:
        return lib.run(c, max_phase_time=max_phase_time, tolerances=tolerances)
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


def _extras(hind: bool, fore: bool) -> tuple[tuple[str, int], ...]:
    """The extras :func:`slipoc.sim.walking._event` keeps under these contacts, in its
    order (E, the legs in contact, the AT-SLIP state in double stance, the GRF), with
    their positions in a record of :data:`VALUES`."""
    names = ["E"]
    if hind:
        names += ["l_h", "ldot_h", "theta_h", "F_h"]
    if fore:
        names += ["l_f", "ldot_f", "theta_f", "F_f"]
    if hind and fore:
        names += ["r_mid", "rdot_mid", "theta_mid"]
    return tuple((n, VALUES.index(n)) for n in [*names, "grf_x", "grf_y"])


_EXTRAS = {(h, f): _extras(h, f) for h in (False, True) for f in (False, True)}


def _event(v: list[float]) -> EventState:
    """A record (a list of :data:`VALUES`) as :func:`slipoc.sim.walking._event` builds it."""
    return EventState(
        v[0], v[1], v[2], v[3], v[4], {n: v[j] for n, j in _EXTRAS[bool(v[5]), bool(v[6])]}
    )


#: The C type of a stiffness update: ``double (*)(const double *record)``.
_UPDATE_FN = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.POINTER(ctypes.c_double))


class _Update:
    """A callable stiffness update (63) as the C step calls it: the virtual-bottom record
    becomes the :class:`~slipoc.results.EventState` the Python step passes, and the
    answer is checked as the Python step checks it (NaN to the C for one that is no
    stiffness, kept for the reason; an exception is kept and raised after the call)."""

    def __init__(self, fn: Callable[[EventState], object]) -> None:
        self.fn = fn
        self.vb: EventState | None = None
        self.answer: object = None
        self.error: BaseException | None = None
        self.c = _UPDATE_FN(self)

    def __call__(self, rec: Any) -> float:
        try:
            self.vb = vb = _event([rec[i] for i in range(_NW)])
            self.answer = k = self.fn(vb)
            try:
                return check_positive("stiffness update", k)
            except InvalidParameterError:
                return math.nan
        except BaseException as exc:  # (a ctypes callback cannot raise: kept, raised after)
            self.error = exc
            return math.nan


def step_result(
    params: W.WalkingParams,
    inputs: W.StepInputs | tuple[float, float | Callable[[EventState], object] | None],
    vlo: tuple[float, float, float],
    *,
    max_phase_time: float | None = None,
    tolerances: Tolerances = Tolerances(),
    ground_heights: tuple[float, float] = (0.0, 0.0),
) -> StepResult | None:
    """:func:`slipoc.sim.walking.step` (without dense output or recorded phases; the
    grounds ``ground_heights`` = (hind, fore) [m] as it takes them) through the compiled
    step: the same :class:`~slipoc.results.StepResult`,
    field by field (tests/test_cstride_walking.py). ``inputs`` is the touchdown angle
    [rad] and the stiffness update [N/m] (None: none; a callable of the virtual-bottom
    state, as :meth:`slipoc.BSLIP.step` takes it, is called back from the C at the
    virtual bottom); ``vlo`` the VLO height [m], speed and vertical speed [m/s]. None
    without a compiler or for a case the C screens out (the caller then runs the Python
    step); an exception of the callable is raised, as from the Python step."""
    lib = compiled_step()
    hh, hf = ground_heights
    if lib is None or (hh != hf and _build(True) is None):  # (no feet's library: Python)
        return None
    th, ku = (inputs.touchdown_angle, inputs.stiffness_update) if isinstance(
        inputs, W.StepInputs
    ) else inputs  # fmt: skip
    y, v, vy = vlo
    update = _Update(ku) if callable(ku) else None
    k_col = math.nan if ku is None or update is not None else ku
    case = np.array([[y, v, vy, *params.vector(), th, k_col, hh, hf]])
    out = lib.run(
        case,
        max_phase_time=max_phase_time,
        tolerances=tolerances,
        update=None if update is None else update.c,
    )
    if update is not None and update.error is not None:
        raise update.error  # as the Python step lets the callable's exception through
    status, reason = STATUS_CODES[out.status[0]], REASONS[out.reason[0]]
    if status == "bad_input" or reason == _NO_TIME_SCALE:
        return None
    sc = out.scalars[0].tolist()
    res = StepResult(
        status="ok" if status == "invalid_result" else status,
        reason=""
        if status == "invalid_result"
        else out.reason_text(0, update and update.answer, case[0]),
        touchdown_angle=th,
        inputs={
            "vlo_height": y,
            "vlo_speed": v,
            "vlo_vertical_speed": vy,
            "touchdown_angle": th,
            **({"ground_height": hf, "stance_ground_height": hh} if hf or hh else {}),
        },
        stiffness_after_bottom=sc[1],
        y_hind=hh,
        y_fore=hf,
    )
    ev = out.events[0].tolist()
    have = [not math.isnan(r[0]) for r in ev]
    res.vlo = _event(ev[0])
    res.energy["E_v"] = res.vlo.E
    res.energy["E_min"] = sc[2]
    if have[1]:
        res.x_fore = sc[0]
        res.touchdown = _event(ev[1])
        res.energy["E_td"] = res.touchdown.E
    vb = None if update is None else update.vb  # the state the callable was given
    for j, name in ((2, "virtual_bottom"), (3, "midpoint")):
        if have[j]:
            setattr(res, name, vb if vb is not None and ev[j] == ev[2] else _event(ev[j]))
    if have[4]:
        res.liftoff = _event(ev[4])
        res.energy.update(E_lo=res.liftoff.E, E_spring_hind_lo=sc[3], E_lo_after=sc[4])
    if have[5]:
        res.vlo_next = _event(ev[5])
        res.energy["E_v_next"] = res.vlo_next.E
    if out.failure_phase[0] >= 0:
        res.failure_phase = PHASES[out.failure_phase[0]]
        res.failure_state = vb if vb is not None and ev[6] == ev[2] else _event(ev[6])
    res.stats["phases"] = int(out.phases[0])
    res.stats["steps"] = int(out.steps[0])
    return checked(res, params.l0)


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
    "source",
    "step_batch",
    "step_result",
    "write_source",
]
