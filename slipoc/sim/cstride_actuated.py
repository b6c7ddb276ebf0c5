"""The actuated SLIP's run in C under sampled laws that are generated Functions (Chen 2020 (2)).

:func:`slipoc.sim.actuated.simulate` in ``mode="zoh"`` with the vertical-force take-off
(Chen 2020 S_TO) is a Python loop over the compiled phase driver: the law is a Python
callable sampled every ``control_period`` (Chen 2020: 1 kHz) and held, each sample an
integration segment, every event a few Python calls. Here that loop is written once in C
(:data:`slipoc.sim.cstride_actuated_c.RUN_C`, hand-written, statement by statement
``_Run``'s: the sampling instants landed on, touchdown on S_TD with the mass descending,
take-off at zero vertical ground force with the mass rising, the apex, the fall and
collapse statuses, the ties and the components ignored for a moment after they fired)
and compiled into one library with the two phases' DOP853 steps and events (one phase
driver of :mod:`slipoc.sim.cdriver` each, its names suffixed) and the laws, so a control
computer runs it without Python.

The laws are casadi Functions (:class:`ZOHLaws`), generated into the same library: per
phase the input ``(t, view, c) -> u`` of the current plan ``c`` (stance: Chen 2020 (8),
u1 [m], u2 [N m]; flight: the swing command w [rad/s]) and the plan's update
``(t, view, c, start) -> (c, status)`` at the phase's first sample and every
``replan_period`` (as :class:`~slipoc.sim.actuated_laws.ScheduledLaw` updates). ``view``
is :class:`~slipoc.sim.actuated_laws.StanceView`'s or ``FlightView``'s fields.
The flat-QP controller's laws (Chen 2020 (14), (18)-(19)) are built in the export layer
(:mod:`slipoc.export.actuated_loop_example`), which configures this module.

:func:`run` runs ``n`` strides, apex to apex, through ``backend="c"`` (the library) or
``"python"`` (:func:`slipoc.sim.actuated.simulate` sampling the same Functions, compiled):
the same apexes (tests/test_cstride_actuated.py); :mod:`slipoc.sim.cstride_actuated_batch`
runs many starts in one call (``slipoc_actuated_batch``).
:func:`write_source` writes the library's C and its header ``slipoc_actuated.h`` for a
build without Python.
"""

from __future__ import annotations

import ctypes
import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import NamedTuple

import casadi as ca
import numpy as np
import numpy.typing as npt

from ..codegen import FastCall
from ..errors import InvalidParameterError
from ..models import actuated as M
from . import actuated as A
from . import actuated_laws as AL
from . import cbatch as B
from .actuated_laws import NP, FlightView, StanceView
from .cdriver import driver_c
from .cstride_actuated_c import HEADER_C, RUN_C
from .engine import Tolerances

__all__ = [
    "APEX_VALUES",
    "STATS",
    "STATUS_CODES",
    "ApexRun",
    "RunSettings",
    "ZOHLaws",
    "header_source",
    "run",
    "write_source",
]

#: The run's statuses in code order (``slipoc_actuated_next_apex``'s return value is the
#: index; "ok": at an apex, or all strides run), each with its meaning: the statuses of
#: :data:`slipoc.sim.actuated.STATUSES` a ZOH run with the vertical-force take-off reaches,
#: "t_final" for its "ok" at ``t_final`` and "bad_input" for ``slipoc_actuated_begin``'s screen.
STATUS_MEANINGS = {
    "ok": "",
    "fell": "the mass or the swing foot reached the ground",
    "leg_collapsed": "the leg reached its collapse length",
    "control_failed": "a law gave a non-finite input or plan",
    "too_many_events": "the run reached settings.max_events",
    "integration_failed": "the integrator failed (settings.max_steps steps in a phase, or a "
    "step too small)",
    "t_final": "settings.t_final was reached before n_strides apexes",
    "bad_input": "a start, foot position or setting outside slipoc_actuated_begin's domain",
}
#: The status names by code.
STATUS_CODES = tuple(STATUS_MEANINGS)
#: An apex row (:attr:`ApexRun.apex`): its time [s], the mass (world frame: x, y [m], dx, dy
#: [m/s]), the swing leg's theta_s [rad] (Chen 2020's, from the horizontal), and the
#: stride's touchdown and take-off times [s] (NaN for the start).
APEX_VALUES = ("t", "x", "y", "dx", "dy", "theta_s", "t_touchdown", "t_takeoff")
#: The run's counters (:attr:`ApexRun.stats`; a failed plan: status not 0).
STATS = (
    "steps",
    "rejected",
    "stance_plans",
    "stance_plans_failed",
    "flight_plans",
    "flight_plans_failed",
    "samples",
    "events",
)
#: The watched (component, direction) pairs of each phase: ``_Run.comps`` with the
#: vertical-force take-off and the swing clearance (touchdown crossing down).
_COMPS = {
    "stance": ((AL.EV_HEIGHT, -1), (AL.EV_COLLAPSE, -1), (AL.EV_VERTICAL, -1)),
    "flight": ((AL.EV_TD, -1), (AL.EV_APEX, -1), (AL.EV_FALL, -1)),
}
_LAYOUT = "slipoc-cstride-actuated/1"
#: The largest step and event limit (``slipoc_actuated_begin`` holds them in a C int).
_INT_MAX = 2**31 - 1
#: The event components the C names (slipoc.sim.actuated_laws' constants).
_EVENTS = ("EV_FALL", "EV_TD", "EV_APEX", "EV_ZDOT", "EV_HEIGHT", "EV_COLLAPSE", "EV_VERTICAL")


@dataclass(frozen=True)
class ZOHLaws:
    """The laws a ZOH run samples, as casadi Functions (SX or MX) with these signatures:

    * ``stance_law``: ``(t [s], view (11, StanceView's fields), c (nsc)) -> u (2)``;
    * ``stance_update``: ``(t, view, c, start) -> (c', status)``, at the sample that starts
      a stance (``start`` 1) and at the first sample ``replan_period`` [s] (or more) after
      the last update (``start`` 0); ``status`` 0 is counted as a good plan;
    * ``flight_law``: ``(t, view (8, FlightView's fields), c (nfc)) -> w (1)``;
    * ``flight_update``: as ``stance_update``, for the flight plan.

    ``stance_initial`` and ``flight_initial`` are the plans before the first update (the
    ``c`` the first one is given; zeros when empty). A non-finite input or plan ends the
    run with ``"control_failed"``. The Functions' names are C symbols of the library: give
    them names no other Function in it has.
    """

    stance_law: ca.Function
    stance_update: ca.Function
    flight_law: ca.Function
    flight_update: ca.Function
    replan_period: float = math.inf
    stance_initial: tuple[float, ...] = ()
    flight_initial: tuple[float, ...] = ()

    def sizes(self) -> tuple[int, int]:
        """``(nsc, nfc)``, the sizes of the stance and flight plans, after checking the
        signatures (:class:`~slipoc.errors.InvalidParameterError` naming a Function)."""
        nsc, nfc = self.stance_law.nnz_in(2), self.flight_law.nnz_in(2)
        ns, nf = len(StanceView._fields), len(FlightView._fields)
        want = {
            "stance_law": (self.stance_law, [1, ns, nsc], [2]),
            "stance_update": (self.stance_update, [1, ns, nsc, 1], [nsc, 1]),
            "flight_law": (self.flight_law, [1, nf, nfc], [1]),
            "flight_update": (self.flight_update, [1, nf, nfc, 1], [nfc, 1]),
        }
        for name, (f, ins, outs) in want.items():
            got_in = [f.nnz_in(i) for i in range(f.n_in())]
            got_out = [f.nnz_out(i) for i in range(f.n_out())]
            if got_in != ins or got_out != outs:
                raise InvalidParameterError(
                    f"laws.{name}", f.name(), f"a Function of inputs {ins} and outputs {outs}"
                )
        if not self.replan_period > 0.0:
            raise InvalidParameterError("laws.replan_period", self.replan_period, "> 0 s")
        for name, c0, nc in (
            ("stance_initial", self.stance_initial, nsc),
            ("flight_initial", self.flight_initial, nfc),
        ):
            if len(c0) not in (0, nc):
                raise InvalidParameterError(f"laws.{name}", c0, f"{nc} values (or none: zeros)")
        return nsc, nfc

    def initial(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The stance and flight plans before the first updates."""
        nsc, nfc = self.sizes()
        return (
            np.array(self.stance_initial or np.zeros(nsc), dtype=float),
            np.array(self.flight_initial or np.zeros(nfc), dtype=float),
        )


@dataclass(frozen=True)
class RunSettings:
    """The plant and the run's limits: Chen 2020's ``(m, k, l0, g)`` [kg, N/m, m, m/s^2],
    the swing bound ``w_max`` [rad/s], the collapse length [m], the ZOH period [s], the end
    time [s], the integrator's tolerances, its phase step limit and the event limit (those
    of :meth:`slipoc.control.flat.FlatController.simulate` for ``n`` strides:
    ``t_final = 2 n + 2``, ``max_events = 50 n + 50``, :meth:`for_strides`)."""

    params: tuple[float, float, float, float]
    w_max: float
    collapse_length: float
    control_period: float = 1e-3
    t_final: float = 42.0
    tolerances: Tolerances = field(default_factory=Tolerances)
    max_steps: int = B.MAX_STEPS
    max_events: int = 1050

    @classmethod
    def for_strides(
        cls, params: tuple[float, float, float, float], n: int, **kw: float
    ) -> RunSettings:
        """The settings of an ``n``-stride run as FlatController.simulate sets them."""
        return cls(params, t_final=2.0 * n + 2.0, max_events=50 * n + 50, **kw)  # type: ignore[arg-type]

    def vector(self, laws: ZOHLaws) -> npt.NDArray[np.float64]:
        """``slipoc_actuated_begin``'s ``cfg`` (``SLIPOC_ACT_NCFG`` values)."""
        tol = self.tolerances
        return np.array(
            [*self.params, self.w_max, self.collapse_length, self.control_period,
             laws.replan_period, self.t_final, tol.rtol, tol.atol, self.max_steps,
             self.max_events],
            dtype=float,
        )  # fmt: skip


@dataclass
class ApexRun:
    """The apexes of a run: ``status`` (:data:`STATUS_CODES`), ``apex`` ``(n + 1, 8)``
    rows of :data:`APEX_VALUES` (the start first, then every apex reached), ``plans`` the
    flight plan in force at each of them (``(rows, nfc)``; the start's: the initial plan),
    ``stats`` the counters :data:`STATS`."""

    status: str
    apex: npt.NDArray[np.float64]
    plans: npt.NDArray[np.float64]
    stats: dict[str, float]


def _kits() -> tuple[dict, dict]:
    """The ZOH kits of the two phases (piecewise-constant inputs), as the simulator's."""
    return AL._poly_kit("stance", 2, 0), AL._poly_kit("flight", 1, 0)


def _functions(laws: ZOHLaws) -> B.Functions:
    """The stance step (the library's main Function) and every other one the run calls."""
    st, fl = _kits()
    f = M.functions()
    others = [
        fl["stepper"].step_function,
        st["stepper"].event_function,
        fl["stepper"].event_function,
        st["view"].function,
        fl["view"].function,
        fl["aux"].function,
        f["to_stance"],
        f["to_flight"],
        laws.stance_law,
        laws.stance_update,
        laws.flight_law,
        laws.flight_update,
    ]
    return st["stepper"].step_function, others


def _c_doubles(values: npt.NDArray[np.float64]) -> str:
    """C initialisers of doubles (NAN and INFINITY for the non-finite)."""

    def one(v: float) -> str:
        if math.isnan(v):
            return "NAN"
        return repr(v) if math.isfinite(v) else ("-INFINITY" if v < 0 else "INFINITY")

    return ", ".join(one(float(v)) for v in values)


def _codes_c() -> str:
    return "\n".join(f"#define SLIPOC_ACT_{s.upper()} {i}" for i, s in enumerate(STATUS_CODES))


def header_source(laws: ZOHLaws) -> str:
    """The text of ``slipoc_actuated.h``: the run's struct and entry points."""
    nsc, nfc = laws.sizes()
    return "#include <stddef.h>\n" + HEADER_C % {
        "NSC": nsc,
        "NFC": nfc,
        "NP": NP,
        "CODES": _codes_c(),
    }


def _source(laws: ZOHLaws, step: ca.Function, others: list[ca.Function]) -> str:
    """The hand-written C (header, the two phase drivers, the run) for these Functions."""
    fl_step, ev_st, ev_fl, view_st, view_fl, aux_fl, to_st, to_fl = others[:8]
    law_s, upd_s, law_f, upd_f = others[8:]
    c0 = laws.initial()
    called = [step, *others]
    # RUN_C's fixed local arrays (view[16], aux[16], the events' g[8] and first[9]) must hold
    # what these Functions return: a model with more would overflow them silently.
    sizes = {
        "view": (max(view_st.nnz_out(0), view_fl.nnz_out(0)), 16),
        "aux": (aux_fl.nnz_out(0), 16),
        "events": (max(ev_st.size1_out(0), ev_fl.size1_out(0)), 8),
    }
    for what, (n, room) in sizes.items():
        if n > room:
            raise ValueError(f"the actuated run's C holds {room} {what} values, not {n}")
    comps = {k: ([c for c, _ in v], [d for _, d in v]) for k, v in _COMPS.items()}
    run_c = RUN_C % {
        "NP": NP,
        "IW": max(max(g.sz_iw() for g in called), 1),
        "W": max(max(g.sz_w() for g in called), 1),
        "N_ARG": max(max(g.sz_arg() for g in called), 6),
        "N_RES": max(max(g.sz_res() for g in called), 6),
        "NG_ST": ev_st.size1_out(0),
        "NG_FL": ev_fl.size1_out(0),
        "ST_C": B._c_list(comps["stance"][0]),
        "ST_D": B._c_list(comps["stance"][1]),
        "FL_C": B._c_list(comps["flight"][0]),
        "FL_D": B._c_list(comps["flight"][1]),
        "EV_ST": ev_st.name(),
        "EV_FL": ev_fl.name(),
        "VIEW_ST": view_st.name(),
        "VIEW_FL": view_fl.name(),
        "STEP_ST": step.name(),
        "STEP_FL": fl_step.name(),
        "STANCE_UPDATE": upd_s.name(),
        "FLIGHT_UPDATE": upd_f.name(),
        "STANCE_LAW": law_s.name(),
        "FLIGHT_LAW": law_f.name(),
        "NC_MAX": max(c0[0].size, c0[1].size),
        "STANCE_C0": _c_doubles(c0[0]),
        "FLIGHT_C0": _c_doubles(c0[1]),
        "AUX_FL": aux_fl.name(),
        "I_FOOT_Y": AL.AUX["flight"].index("foot_y"),
        "TO_STANCE": to_st.name(),
        "TO_FLIGHT": to_fl.name(),
        **{n: getattr(AL, n) for n in ("I_FOOT", "I_T0", "I_TPLAN", *_EVENTS)},
        **{f"S_{s.upper()}": i for i, s in enumerate(STATUS_CODES)},
    }
    drivers = driver_c(step, 5, ev_st.size1_out(0), "st") + driver_c(
        fl_step, 6, ev_fl.size1_out(0), "fl"
    )
    return header_source(laws) + drivers + run_c


def write_source(directory: str | os.PathLike[str], laws: ZOHLaws) -> tuple[str, str]:
    """Write the run's library C (the generated Functions, then the hand-written C) and
    ``slipoc_actuated.h`` into ``directory`` for a build without Python; returns the two
    file names (entry points: ``slipoc_actuated_begin``, ``slipoc_actuated_next_apex``)."""
    name = B.write_source(directory, _functions(laws), lambda s, o: _source(laws, s, o))
    header = pathlib.Path(directory) / "slipoc_actuated.h"
    header.write_text(header_source(laws))
    return name, header.name


class _CompiledRun:
    """The entry points of a built run library."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        v = ctypes.c_void_p
        size = lib.slipoc_actuated_size
        size.restype = ctypes.c_size_t
        self.size = int(size())
        self.begin = lib.slipoc_actuated_begin
        self.begin.argtypes = [v, v, v, ctypes.c_double]
        self.begin.restype = ctypes.c_int
        self.next_apex = lib.slipoc_actuated_next_apex
        self.next_apex.argtypes = [v, v]
        self.next_apex.restype = ctypes.c_int
        self.stats = lib.slipoc_actuated_stats
        self.stats.argtypes = [v, v]
        self.stats.restype = None
        # (n, cfg, starts, foot_x, n_strides, work, status, n_apex, apex, stats)
        self.batch = lib.slipoc_actuated_batch
        self.batch.argtypes = [ctypes.c_int, v, v, v, ctypes.c_int, v, v, v, v, v]
        self.batch.restype = ctypes.c_int
        work = lib.slipoc_actuated_work_size
        work.restype = ctypes.c_size_t
        self.work_size = int(work())


_built: dict[int, tuple[ZOHLaws, _CompiledRun | None]] = {}


def compiled(laws: ZOHLaws) -> _CompiledRun | None:
    """The run library of ``laws``, built once per machine (cache of :mod:`slipoc.codegen`)
    and loaded once per process; None without a compiler or with ``SLIPOC_NO_COMPILE=1``."""
    hit = _built.get(id(laws))
    if hit is None or hit[0] is not laws:
        lib = B.build(lambda: _functions(laws), lambda s, o: _source(laws, s, o), "actuated",
                      _LAYOUT)  # fmt: skip
        hit = _built[id(laws)] = (laws, None if lib is None else _CompiledRun(lib))
    return hit[1]


def _check(
    settings: RunSettings, xf0: npt.NDArray[np.float64], n: int, laws: ZOHLaws, foot_x: float
) -> None:
    """The named error of what ``slipoc_actuated_begin`` calls bad input."""
    check_settings(settings, n, laws)
    if xf0.shape != (5,) or not np.all(np.isfinite(xf0)) or not xf0[2] > 0.0:
        raise InvalidParameterError(
            "xf0", xf0, "Chen 2020's flight state (y, ydot, z, zdot, theta_s), finite, z > 0"
        )
    if not math.isfinite(foot_x):  # (the C refuses it; the Python run ignored it from flight)
        raise InvalidParameterError("foot_x", foot_x, "a finite position [m]")


def check_settings(settings: RunSettings, n: int, laws: ZOHLaws) -> None:
    """The named error of a setting (or stride count ``n``) ``slipoc_actuated_begin``
    calls bad input, whatever the start."""
    cfg = settings.vector(laws)
    names = ("m", "k", "l0", "g", "w_max", "collapse_length", "control_period",
             "replan_period", "t_final", "rtol", "atol", "max_steps", "max_events")  # fmt: skip
    for i, (name, v) in enumerate(zip(names, cfg, strict=True)):
        if not (v > 0.0 and (i == 7 or math.isfinite(v))):
            raise InvalidParameterError(f"settings.{name}", v, "a positive finite number")
        if i >= 11 and not (v <= _INT_MAX and v == math.floor(v)):  # C's int limits
            raise InvalidParameterError(f"settings.{name}", v, f"an integer in [1, {_INT_MAX}]")
    if not settings.collapse_length < settings.params[2]:
        raise InvalidParameterError(
            "settings.collapse_length", settings.collapse_length, "below l0"
        )
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidParameterError("n_strides", n, "an integer >= 1")


def run(
    laws: ZOHLaws,
    settings: RunSettings,
    xf0: npt.ArrayLike,
    n_strides: int,
    *,
    foot_x: float = 0.0,
    backend: str = "c",
) -> ApexRun:
    """``n_strides`` strides from the apex ``xf0`` (Chen 2020's flight state ``(y, ydot, z,
    zdot, theta_s)`` [m, m/s, m, m/s, rad], zdot = 0 at an apex; the stance foot so far at
    ``foot_x`` [m]) through ``backend`` ``"c"`` (the library; ``"python"`` without a
    compiler) or ``"python"`` (:func:`slipoc.sim.actuated.simulate`, the same Functions
    compiled). A setting or state outside the domain is an
    :class:`~slipoc.errors.InvalidParameterError`."""
    if backend not in ("c", "python"):
        raise InvalidParameterError("backend", backend, "'c' or 'python'")
    x0 = np.asarray(xf0, dtype=float).ravel()
    _check(settings, x0, n_strides, laws, foot_x)
    lib = compiled(laws) if backend == "c" else None
    if lib is None:
        check_python(settings)
    job = _Job(laws, settings, x0, n_strides, foot_x)
    return _python_run(job) if lib is None else _c_run(lib, job)


def check_python(settings: RunSettings) -> None:
    """The named error of a setting the Python backend cannot honour."""
    if settings.max_steps != B.MAX_STEPS:
        # The Python simulator's phase step limit is fixed: a run must not silently ignore it.
        raise InvalidParameterError(
            "settings.max_steps",
            settings.max_steps,
            f"{B.MAX_STEPS} on the Python backend (its phase step limit; only C takes another)",
        )


class _Job(NamedTuple):
    """A run's arguments (checked)."""

    laws: ZOHLaws
    settings: RunSettings
    x0: npt.NDArray[np.float64]
    n: int
    foot_x: float


def _start_row(x0: npt.NDArray[np.float64]) -> list[float]:
    return [0.0, x0[0], x0[2], x0[1], x0[3], x0[4], math.nan, math.nan]


def _c_run(lib: _CompiledRun, job: _Job) -> ApexRun:
    """The run through the library."""
    laws, settings, x0, n, foot_x = job
    nsc, nfc = laws.sizes()
    r = ctypes.create_string_buffer(lib.size)
    cfg = settings.vector(laws)
    if lib.begin(r, cfg.ctypes.data, x0.ctypes.data, float(foot_x)) != 0:  # (checked above)
        raise InvalidParameterError("settings", settings, "inside slipoc_actuated_begin's domain")
    rows, plans = [_start_row(x0)], [laws.initial()[1]]
    out, status = np.empty(len(APEX_VALUES) + nfc), "ok"
    for _ in range(n):
        code = lib.next_apex(r, out.ctypes.data)
        if code != 0:
            status = STATUS_CODES[code]
            break
        rows.append(out[: len(APEX_VALUES)].tolist())
        plans.append(out[len(APEX_VALUES) :].copy())
    stats = np.empty(len(STATS))
    lib.stats(r, stats.ctypes.data)
    return ApexRun(status, np.array(rows), np.array(plans).reshape(-1, nfc),
                   dict(zip(STATS, stats.tolist(), strict=True)))  # fmt: skip


class _Sampled:
    """A phase's law as the C samples it: its update at the phase's first sample and once
    ``replan_period`` has passed (``ScheduledLaw.__call__``'s rule), then the law of the
    plan (NaN inputs for a non-finite plan)."""

    def __init__(
        self, law: ca.Function, update: ca.Function, period: float, c0: npt.NDArray[np.float64]
    ) -> None:
        self.law = FastCall(law, compiled=True)
        self.update = FastCall(update, compiled=True)
        self.period = period
        self.c, self.t_upd = c0.copy(), -math.inf
        self.n_u = law.nnz_out(0)
        self.plans = self.failed = 0

    def __call__(self, t: float, view: StanceView | FlightView) -> npt.NDArray[np.float64]:
        v = np.asarray(view, dtype=float)
        if v[0] == 0.0 or t >= self.t_upd - 1e-12:
            out = self.update(t, v, self.c, 1.0 if v[0] == 0.0 else 0.0)
            self.c = out[0].copy()
            self.t_upd = t + self.period
            self.plans += 1
            self.failed += int(out[1][0] != 0.0)
        if not np.all(np.isfinite(self.c)):
            return np.full(self.n_u, math.nan)
        u: npt.NDArray[np.float64] = self.law(t, v, self.c)[0].copy()
        return u


def _python_run(job: _Job) -> ApexRun:
    """The run through :func:`slipoc.sim.actuated.simulate` (the reference)."""
    laws, settings, x0, n, foot_x = job
    nsc, nfc = laws.sizes()
    c0 = laws.initial()
    stance = _Sampled(laws.stance_law, laws.stance_update, laws.replan_period, c0[0])
    flight = _Sampled(laws.flight_law, laws.flight_update, laws.replan_period, c0[1])
    plans = [c0[1]]

    def on_apex(ev: A.ActuatedEvent) -> float:
        plans.append(flight.c.copy())  # the plan in force at the apex; no push
        return 0.0

    tol = settings.tolerances
    res = A.simulate(
        settings.params, "flight", x0, stance, flight, settings.t_final, foot_x=foot_x,
        takeoff="vertical_force", mode="zoh", control_period=settings.control_period,
        collapse_length=settings.collapse_length, w_max=settings.w_max,
        tolerances=Tolerances(tol.rtol, tol.atol, tol.dense_dt), stop_at="apex",
        stop_count=n, max_events=settings.max_events, on_apex=on_apex,
    )  # fmt: skip
    rows, t_td, t_to = [_start_row(x0)], math.nan, math.nan
    for e in res.events:
        if e.kind == "touchdown":
            t_td = e.t
        elif e.kind == "takeoff":
            t_to = e.t
        elif e.kind == "apex":
            rows.append([e.t, e.x, e.y, e.dx, e.dy, e.extra["theta_s"], t_td, t_to])
    if res.status == "too_many_events" and res.events[-1].kind == "apex":
        rows.pop()  # the apex that overran the limit ends the run: the C gives no row for it
    if len(rows) == n + 1:  # (the last apex ends the run: no hook there)
        plans.append(flight.c.copy())
    status = res.status
    if status == "ok" and len(rows) < n + 1:
        status = "t_final"
    s = res.stats
    stats = {
        "steps": float(s["steps"]),
        "rejected": float(s["rejected"]),
        "stance_plans": float(stance.plans),
        "stance_plans_failed": float(stance.failed),
        "flight_plans": float(flight.plans),
        "flight_plans_failed": float(flight.failed),
        "samples": float(s["control_samples"]),
        "events": float(len(res.events)),
    }
    return ApexRun(status, np.array(rows), np.array(plans[: len(rows)]).reshape(-1, nfc), stats)
