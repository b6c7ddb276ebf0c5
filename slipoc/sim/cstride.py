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
import hashlib
import math
import os
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from ..codegen.compile import cache_key
from ..errors import InvalidParameterError
from ..models import running as M
from ..models.params import MAX_EXACT_DAMPING_RATIO
from ..results import EventState, StrideResult
from .cdriver import _FLAGS, _M, DRIVER_C, FAILURES, _library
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
_LAYOUT = "slipoc-cstride/1"
_MAX_STEPS = 100_000  # the phase step limit of the Python stride (Stepper.integrate's)
_WORK = (64, 4096)  # the fixed iw / w arrays of STRIDE_C: checked against every Function


@dataclass
class StrideBatch:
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

    @classmethod
    def empty(cls, n: int) -> StrideBatch:
        i = lambda: np.zeros(n, dtype=np.intc)  # noqa: E731
        f = lambda: np.full(n, math.nan)  # noqa: E731
        return cls(i(), i(), i() - 1, i(), f(), f(), f(), f(), np.full((n, 5, 12), math.nan))

    def status_names(self) -> np.ndarray:
        """The statuses as strings."""
        return np.asarray(STATUS_CODES)[self.status]

    def record(self, name: str) -> np.ndarray:
        """The ``(n, 12)`` values of one record of :data:`RECORDS`."""
        return self.events[:, RECORDS.index(name)]

    def reason_text(self, i: int) -> str:
        """Case ``i``'s reason in words (the Python stride's, numbers formatted alike)."""
        lo_dy = self.events[i, 2, 4]
        return REASONS[self.reason[i]].format(
            gap=f"{-self.gap[i]:.6g}", dy=f"{lo_dy:.6g}", max_steps=_MAX_STEPS
        )


def _c_list(values) -> str:
    return ", ".join(repr(float(v)) if isinstance(v, float) else str(int(v)) for v in values)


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


def _light(step: ca.Function) -> ca.Function:
    """The step's ``x_next, g_next, g_dot_next`` alone, from ``x, p, h``: what the event
    location's partial steps read. The same operations as in the step (its graph
    replayed), about 28 % of its instructions: the error estimate, the interior events
    and the crossing flags are left out. Identical results (tests/test_cstride.py)."""
    sx = step.sx_in()
    out = step.call(sx)
    return ca.Function(f"{step.name()}_light", sx[:3], [out[0], out[2], out[3]])


#: The partial steps of the event location (in ``slipoc_locate`` and the bracketing of
#: ``slipoc_first_event``) through the light step: the calls of DRIVER_C they replace.
_LIGHT_CALLS = (
    ("    slipoc_step(c, x, delta);\n  } else {", "    slipoc_light(c, x, delta);\n  } else {"),
    ("      slipoc_step(c, x, delta);", "      slipoc_light(c, x, delta);"),
    ("else { slipoc_step(c, x, lo_t);", "else { slipoc_light(c, x, lo_t);"),
    ("else { slipoc_step(c, x, hi_t);", "else { slipoc_light(c, x, hi_t);"),
)
_LIGHT_C = """
/* The light step (cstride._light) on the step's work arrays (its sizes are checked). */
static int slipoc_light(slipoc_ctx *c, const double *x, double h) {
  const casadi_real *arg[3];
  casadi_real *res[3];
  c->h = h;
  arg[0] = x; arg[1] = c->p; arg[2] = &c->h;
  res[0] = c->x_new; res[1] = c->g_new; res[2] = c->g_dot;
  return %s(arg, res, c->iw, c->w, 0);
}

static int slipoc_crosses("""


def _with_light_steps(driver: str, light: str) -> str:
    """DRIVER_C with the location's partial steps through the light step.

    A RuntimeError (at the first build, so every test of the C stride fails) if
    DRIVER_C's text has changed so that one of the calls is not found once: a silent
    fallback to the full step would keep the results and lose a third of the speed."""
    marker = "\nstatic int slipoc_crosses("
    missing = [a for a, _ in _LIGHT_CALLS if driver.count(a) != 1]
    if marker not in driver or missing:  # a slipoc bug, not a user error
        raise RuntimeError(f"DRIVER_C changed: update cstride._LIGHT_CALLS ({missing})")
    for a, b in _LIGHT_CALLS:
        driver = driver.replace(a, b)
    return driver.replace(marker, "\n" + _LIGHT_C % light)


def work_checks(step: ca.Function, called: list[ca.Function], light: ca.Function) -> str:
    """The C of ``slipoc_fits`` (:data:`~slipoc.sim.cstride_c.WORK_C`): every Function the
    stride calls fits the fixed work arrays :data:`_WORK` (at most 4 arguments, 5 results),
    and the light step fits the step's own (slipoc_integrate's, which it runs on)."""
    iw, w = _WORK
    checks = " ".join(
        f"{g.name()}_work(&a, &r, &iw, &w); if (a > 4 || r > 5 || iw > {iw} || w > {w}) return 0;"
        for g in [*called, light]
    )
    return checks + (
        f" {step.name()}_work(&a, &r, &iw, &w); {{ casadi_int iw2 = iw, w2 = w; "
        f"{light.name()}_work(&a, &r, &iw, &w); if (iw > iw2 || w > w2) return 0; }}"
    )


def source(step: ca.Function, others: list[ca.Function]) -> str:
    """The hand-written C (phase driver and stride) for these generated Functions."""
    from . import running as R

    driver = DRIVER_C % {
        "M": _M,
        "N_ARG": max(step.sz_arg(), 6),
        "N_RES": max(step.sz_res(), 6),
        "STEP": step.name(),
        "NX": step.size1_in(0),
        "NG": step.size1_out(2),
    }
    driver = _with_light_steps(driver, others[4].name())
    iw, w = _WORK
    checks = work_checks(step, others[:4], others[4])
    codes = {f"S_{s.upper()}": i for i, s in enumerate(STATUS_CODES)}
    stride = STRIDE_C % {
        "IW": iw,
        "W": w,
        "PI": repr(math.pi),
        "HALF_PI": repr(math.pi / 2),
        "MAX_ZETA": repr(MAX_EXACT_DAMPING_RATIO),
        "EV_DX": M.EV_DX,
        "TOUCHDOWN": others[0].name(),
        "EVENT_STATE": others[1].name(),
        "EVENTS": others[2].name(),
        "APEX": others[3].name(),
        "WORK_CHECKS": checks,
        **_phase_fields("COMP", R._COMPRESSION),
        **_phase_fields("DEC", R._DECOMPRESSION),
        **codes,
    }
    return driver + stride


def write_source(directory: str | os.PathLike[str]) -> str:
    """Write the stride library's C, as :func:`compiled_stride` compiles it (the generated
    Functions, then :func:`source`), into ``directory`` as one file for a build without
    Python (its entry point: ``slipoc_stride_batch``); returns the file's name."""
    from ..codegen.compile import generate_source

    step, others = _functions()
    path = generate_source(step, directory, extra=others)
    path.write_text(path.read_text() + source(step, others))
    return path.name


class CompiledStride:
    """``slipoc_stride_batch`` of the compiled library (built by :func:`compiled_stride`)."""

    def __init__(self, lib: ctypes.CDLL):
        self._fn = lib.slipoc_stride_batch
        d, i, v = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
        self._fn.argtypes = [i, v, d, d, d, i, v, v, v]
        self._fn.restype = i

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
        c = np.ascontiguousarray(cases, dtype=float)
        n = len(c)
        ints = np.empty((n, 4), dtype=np.intc)
        scal = np.empty((n, 4))
        ev = np.empty((n, 5, 12))
        code = self._fn(
            n, c.ctypes.data, math.nan if max_stance_time is None else float(max_stance_time),
            tolerances.rtol, tolerances.atol, max_steps, ints.ctypes.data, scal.ctypes.data,
            ev.ctypes.data,
        )  # fmt: skip
        if code:
            raise RuntimeError("slipoc_stride_batch: a generated Function outgrew its work arrays")
        i, s = ints.T.copy(), scal.T.copy()
        return StrideBatch(i[0], i[1], i[2], i[3], s[0], s[1], s[2], s[3], ev)


@cache
def compiled_stride() -> CompiledStride | None:
    """The stride library, built once per machine (cache of :mod:`slipoc.codegen`); None
    without a compiler, with ``SLIPOC_NO_COMPILE=1`` or when the build fails."""
    if os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes"):
        return None
    step, others = _functions()
    src = source(step, others)
    h = hashlib.sha256(cache_key(step, _FLAGS).encode())
    for g in others:
        h.update(g.serialize().encode())
    h.update((src + _LAYOUT).encode())
    lib = _library(step, "stride", src, h.hexdigest(), others)
    return None if lib is None else CompiledStride(lib)


def check_cases(cases: np.ndarray) -> None:
    """Raise :class:`~slipoc.errors.InvalidParameterError` naming the first column and
    case outside the domain of :meth:`slipoc.SLIP.stride` (what the C calls bad input)."""
    c = np.asarray(cases, dtype=float)
    if c.ndim != 2 or c.shape[1] != len(CASE_COLUMNS):
        raise InvalidParameterError("cases", c.shape, f"an (n, {len(CASE_COLUMNS)}) array")
    col = {n: c[:, j] for j, n in enumerate(CASE_COLUMNS)}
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
    ok["damping ratio"] = np.ones(len(c), bool)
    with np.errstate(all="ignore"):
        for kk in ("k", "decompression_stiffness"):
            zeta = col["b"] / (2.0 * np.sqrt(col["m"] * col[kk]))
            ok["damping ratio"] &= ~(zeta > MAX_EXACT_DAMPING_RATIO)
    for name in (*CASE_COLUMNS, "damping ratio"):
        bad: np.ndarray = np.flatnonzero(~ok[name]) if name in ok else np.zeros(0, int)
        if len(bad):
            i = int(bad[0])
            value = col[name][i] if name in col else col["b"][i]
            raise InvalidParameterError(
                f"cases[{i}].{name}", value, "inside the domain of SLIP.stride (its docstring)"
            )


def _reason_code(s: StrideResult) -> int:
    """The code of :data:`REASONS` of the Python stride's reason."""
    if s.status == "invalid_result":
        return REASONS.index("the result broke an invariant (StrideResult.violations)")
    for code, text in enumerate(REASONS):
        if "{gap}" in text or "{dy}" in text:
            if s.reason.startswith(text.split("{")[0]):
                return code
        elif s.reason == text.format(max_steps=_MAX_STEPS):
            return code
    return 0


def _fill(out: StrideBatch, i: int, s: StrideResult) -> None:
    """Row ``i`` of ``out`` from the Python stride's result."""
    out.status[i] = STATUS_CODES.index(s.status)
    out.reason[i] = _reason_code(s)
    out.liftoff_by[i] = {"force_zero": 0, "length": 1}.get(s.liftoff_reason, -1)
    out.steps[i] = s.stats.get("steps", 0)
    out.stance_time[i], out.foot_x[i] = s.stance_time, s.foot_x
    out.E_apex0[i] = s.energy.get("E_apex0", math.nan)
    for j, name in enumerate(RECORDS):
        ev: EventState | None = getattr(s, name)
        if ev is not None:
            vals = {"t": ev.t, "x": ev.x, "y": ev.y, "dx": ev.dx, "dy": ev.dy, **ev.extra}
            out.events[i, j] = [vals.get(v, math.nan) for v in VALUES]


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
    if backend not in ("c", "python"):
        raise InvalidParameterError("backend", backend, "'c' or 'python'")
    c = np.ascontiguousarray(cases, dtype=float)
    check_cases(c)
    lib = compiled_stride() if backend == "c" else None
    if lib is not None:
        return lib.run(c, max_stance_time=max_stance_time, tolerances=tolerances)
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
