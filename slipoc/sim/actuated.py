"""Hybrid simulation of the actuated SLIP, Chen 2020 (2), under a control law.

Both phases are integrated by :class:`slipoc.sim.engine.Stepper` on the
Chen 2020 state augmented with time (``tau' = 1``). The parameter vector holds
the model parameters, the foot position, the phase start and planned take-off
times, and a *law block*: the inputs held over a control interval (ZOH), or
the coefficients of the current polynomial piece. ``mode``:

* ``"exact"``: the law is part of the vector field, honoured to integration
  accuracy at every Runge-Kutta stage. A callable is traced once per run with
  casadi SX symbols (write it with casadi operations, which work on floats
  too); a piecewise polynomial (:class:`PolynomialLaw`) puts its current
  piece's coefficients in the law block, and every breakpoint is landed on.
* ``"zoh"``: any Python law is evaluated at each phase start and then every
  ``control_period`` on the phase's clock (Chen 2020: 1 kHz) and held; each
  sampling instant is landed on, and an input jump that crosses a take-off
  condition fires it at that instant.

Events are first crossings located on the discrete solution. The event
semantics (S_TD with ``zdot < 0``, the three take-off conditions with
``zdot > 0``, crossings off those sets recorded in ``warnings``) are
documented in :mod:`slipoc.actuated_slip`. The laws (views, piecewise
polynomials, compiled kits) are in :mod:`slipoc.sim.actuated_laws`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np

from ..codegen import FastCall
from ..errors import SolveError
from ..models import actuated as M
from ..results import EventState, Trajectory

# The laws, their views and compiled kits live in actuated_laws; FlightView,
# PiecewisePolynomial and StanceView are re-exported as this module's public API.
from .actuated_laws import (
    AUX,
    EV_APEX,
    EV_AXIAL,
    EV_COLLAPSE,
    EV_FALL,
    EV_HEIGHT,
    EV_TD,
    EV_VERTICAL,
    EV_ZDOT,
    I_FOOT,
    I_LMIN,
    I_T0,
    I_TPLAN,
    I_WMAX,
    NP,
    FlightView,
    PiecewisePolynomial,
    StanceView,
    _Law,
)
from .engine import DenseSampler, DenseSamplingError, Tolerances

__all__ = [
    "ActuatedEvent",
    "ActuatedRunResult",
    "FlightView",
    "PiecewisePolynomial",
    "StanceView",
    "Tolerances",
    "MAX_CONTROL_SAMPLES",
    "STATUSES",
    "ApexStop",
    "simulate",
]

#: Every status a run can end with.
STATUSES = {
    "ok": "the run reached t_final or the requested stop event",
    "fell": "the mass reached the ground",
    "leg_collapsed": "the stance leg became shorter than the collapse length",
    "no_liftoff": "the planned take-off time came with a non-positive vertical velocity",
    "control_failed": "the control law returned a non-finite input or stance time, or a "
    "piecewise polynomial is not defined at the current time",
    "too_many_events": "more events than max_events (a chattering law?)",
    "integration_failed": "the integrator's step size underflowed",
    "too_many_samples": "the dense trajectory would need more samples than the budget "
    "(slipoc.sim.engine.MAX_DENSE_SAMPLES); the events are kept, the trajectory is not",
}

_HOP = 1e-7  # [s] an event just handled is ignored this long, so it cannot re-fire

#: At most this many ZOH control samples per run (``t_final / control_period``): each
#: sample is an integration segment (about 40 us), so the bound is about a minute of work.
MAX_CONTROL_SAMPLES = 1_000_000


class ApexStop(Exception):
    """Raised by an ``on_apex`` hook to end the run there with ``"control_failed"``."""


@dataclass(frozen=True)
class ActuatedEvent(EventState):
    """An event of an actuated run: an :class:`EventState` (world frame) plus its kind.

    ``kind``: "start", "touchdown", "takeoff", "apex", or the final "t_final",
    "stop", "fell", ...; ``mode``: the phase after the event ("stance" or
    "flight"; for a final event the phase it ended). ``extra`` holds ``eta``
    (Chen 2020's mode, 1 stance, 0 flight), ``E`` [J] and the phase quantities:
    stance ``l, ldot, theta, theta_s, thetadot, u1, u2, leg_force, grf_x,
    grf_y, zdot, E_stance, foot_x``; flight ``theta, theta_s, w, w_cmd,
    foot_y, foot_height, E_flight`` (both sets at touchdown and take-off).
    """

    kind: str = ""
    mode: str = ""


@dataclass
class ActuatedRunResult:
    """A run of the actuated SLIP (Chen 2020 (2)) under a control law.

    Attributes
    ----------
    status, reason : str
        ``"ok"`` or a failure from :data:`STATUSES`, with details.
    events : list of ActuatedEvent
        In time order, from "start" to the final event.
    foot_positions : list of float
        x of each stance foot [m] (the ground is y = 0), in order.
    trajectory : Trajectory or None
        Dense samples on request: ``t, x, y, dx, dy, phase`` and ``theta,
        theta_s, thetadot, leg_length, ldot, u1, u2, w, leg_force, grf_x,
        grf_y, foot_x, foot_height, E`` (NaN where a column does not apply).
    warnings : list of str
        Crossings off S_TD/S_TO, negative vertical ground force in stance.
    settings, stats : dict
        The run's options; step counts, segments, control samples, wall time [s].
    error : Exception or None
        What a law or stance-time callable raised, for a ``"control_failed"`` run.
    """

    status: str
    reason: str = ""
    events: list[ActuatedEvent] = field(default_factory=list)
    foot_positions: list[float] = field(default_factory=list)
    trajectory: Trajectory | None = None
    warnings: list[str] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    error: Exception | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def final(self) -> ActuatedEvent:
        return self.events[-1]

    def of_kind(self, kind: str) -> list[ActuatedEvent]:
        """The events of one kind ("touchdown", "takeoff", "apex", ...)."""
        return [e for e in self.events if e.kind == kind]

    touchdowns = property(lambda self: self.of_kind("touchdown"))
    takeoffs = property(lambda self: self.of_kind("takeoff"))
    apexes = property(lambda self: self.of_kind("apex"))

    def raise_for_status(self) -> ActuatedRunResult:
        """Return self if ok, else raise :class:`slipoc.SolveError` with the reason."""
        if not self.ok:
            raise SolveError(
                f"actuated run ended with status {self.status!r}: {self.reason}"
            ) from self.error
        return self


class _Run:
    """The hybrid loop of one run; ``run()`` returns the result."""

    def __init__(
        self,
        params,
        stance,
        flight,
        t_final,
        *,
        takeoff,
        mode,
        control_period,
        stance_time,
        collapse_length,
        w_max,
        tolerances,
        dense,
        stop_at,
        stop_count,
        max_events,
        swing_clearance=True,
        segments=None,
        on_apex=None,
    ):
        #: ``on_apex(event) -> dv``, called at every apex the run continues from (a closed
        #: loop decides there, slipoc.closed_loop): the mass's horizontal speed changes by
        #: ``dv`` [m/s] (a push) and the run goes on in the same integration, so its
        #: schedules (ZOH samples, re-plans) are those of an uninterrupted run.
        self.on_apex = on_apex
        #: The exact Jacobian's record (slipoc.sim.actuated_jacobian), None by default:
        #: per integrated segment ``(phase, kind, t_start, outcome, p, active, ends)`` with
        #: the accepted steps kept and ``ends`` the fixed end times it was given
        #: ``(t_final, t_plan, t_next, hop_end)``. Off, a run keeps no steps (its cost).
        self.segments = segments
        self.laws = {
            "stance": _Law("stance", stance, mode, control_period),
            "flight": _Law("flight", flight, mode, control_period),
        }
        self.P = np.zeros(NP)
        self.P[:4] = params
        self.P[I_WMAX], self.P[I_LMIN] = w_max, collapse_length
        self.t_final, self.takeoff, self.stance_time = t_final, takeoff, stance_time
        self.tol, self.dense = tolerances, dense
        self.stop_at, self.stop_count, self.max_events = stop_at, stop_count, max_events
        omega = math.sqrt(params[1] / params[0])
        self.h0, self.h_max = 0.02 / omega, 0.5 / omega
        f = M.functions()
        self.gamma = {"to_stance": FastCall(f["to_stance"]), "to_flight": FastCall(f["to_flight"])}
        self.records = []  # (phase index, kind, t0, t_a, t_b, steps, p)
        self.res = ActuatedRunResult(
            "ok",
            settings={
                "mode": mode,
                "control_period": control_period if mode == "zoh" else None,
                "takeoff": takeoff,
                "t_final": t_final,
            },
        )
        self.res.stats.update(steps=0, rejected=0, segments=0, control_samples=0)
        self.end = False
        watch = [(EV_HEIGHT, -1), (EV_COLLAPSE, -1), (EV_VERTICAL, -1)]
        if takeoff == "axial_force":
            watch.append((EV_AXIAL, -1))
        # swing_clearance=False: Chen 2020's Xi, the foot may pass through the ground and
        # touchdown is any zero of its height with the mass descending.
        self.comps = {
            "stance": watch,
            "flight": [(EV_TD, -1 if swing_clearance else 0), (EV_APEX, -1), (EV_FALL, -1)],
        }

    # -- events ------------------------------------------------------------
    def _extras(self, kind, x, p):
        aux = self.laws[kind].kit["aux"](x, p)[0]
        d = {n: float(v) for n, v in zip(AUX[kind], aux, strict=False)}
        if kind == "stance":
            d["foot_x"] = float(p[I_FOOT])
        return d

    def _record(self, name, kind, t, x, p, before=None):
        ex = dict(before or {})
        ex.update(self._extras(kind, x, p))
        ex["eta"] = 1.0 if kind == "stance" else 0.0
        ex["E"] = ex["E_stance" if kind == "stance" else "E_flight"]
        pos = {k: ex.pop(k) for k in ("x", "y", "dx", "dy")}
        self.res.events.append(
            ActuatedEvent(
                float(t), pos["x"], pos["y"], pos["dx"], pos["dy"], ex, kind=name, mode=kind
            )
        )
        if len(self.res.events) > self.max_events:
            self._finish("too_many_events", f"more than {self.max_events} events")
        elif name == self.stop_at and len(self.res.of_kind(name)) >= self.stop_count:
            self._finish("ok", f"stopped at {name} {self.stop_count}")

    def _finish(self, status, reason):
        if not self.end:
            self.res.status, self.res.reason, self.end = status, reason, True

    def _fail(self, status, reason, kind, t, x, p):
        self._finish(status, reason)
        self._record(status if status != "ok" else "t_final", kind, t, x, p)

    def _warn(self, msg):
        if len(self.res.warnings) < 200:
            self.res.warnings.append(msg)

    # -- phases ------------------------------------------------------------
    def run(self, kind, x0, foot):
        t0 = time.perf_counter()
        x, t, pending, phase = np.append(x0, 0.0), 0.0, ("start", None), 0
        while not self.end:
            out = self._phase(phase, kind, x, t, foot, pending)
            if out is None:
                break
            t, x, p, before = out
            if kind == "flight":
                foot = before["foot_y"]
                xs = self.gamma["to_stance"](x[:5], foot)[0]
                kind, x, pending = "stance", np.append(xs, t), ("touchdown", before)
                self.res.foot_positions.append(float(foot))
            else:
                xf = self.gamma["to_flight"](x[:4], foot)[0]
                kind, x, pending = "flight", np.append(xf, t), ("takeoff", before)
            phase += 1
        self.res.stats["wall_time"] = time.perf_counter() - t0
        if self.dense:
            try:
                self.res.trajectory = self._trajectory()
            except DenseSamplingError as exc:  # one budget per run, as the other simulators
                self.res.trajectory = None
                if self.res.status == "ok":
                    self.res.status, self.res.reason = "too_many_samples", str(exc)
                else:
                    self.res.reason = f"{self.res.reason} (no dense samples: {exc})"
        return self.res

    def _phase(self, phase, kind, x, t, foot, pending):
        """Integrate one phase; returns ``(t, x, p, extras)`` at its transition, or None."""
        law, st = self.laws[kind], self.laws[kind].kit["stepper"]
        p = np.concatenate([self.P, np.zeros(law.kit["n_block"])])
        p[I_FOOT], p[I_T0], p[I_TPLAN] = foot, t, math.inf
        t_phase0 = t
        block, t_next = law.block(t, t_phase0, x, p)
        self.res.stats["control_samples"] += 1
        failure = law.failure if block is None else None
        if block is not None:
            p[NP:] = block
            if kind == "stance" and self.takeoff == "planned":
                ts, failure = self._stance_time(t, law, x, p)
                if failure is None:
                    p[I_TPLAN] = t + ts
        self._record(pending[0], kind, t, x, p, pending[1])
        depth = -self.res.events[-1].foot_height if kind == "flight" else 0.0
        if depth > 1e-12:
            self._warn(
                f"t = {t:.9g} s: the swing foot starts {depth:.3g} m below the ground; "
                "touchdown needs it to rise and cross down"
            )
        if failure is not None:
            return self._control_failed(failure, kind, t, x, p)
        if self.end:
            return None
        comps, excluded, hop_end = self.comps[kind], (), -math.inf
        while True:
            t_end = min(self.t_final, p[I_TPLAN], t_next, hop_end if excluded else math.inf)
            active = [cd for cd in comps if cd[0] not in excluded]
            out = st.integrate(
                x,
                p,
                t,
                t_end,
                active,
                h0=min(self.h0, max(t_end - t, 1e-12)),
                h_max=self.h_max,
                rtol=self.tol.rtol,
                atol=self.tol.atol,
                record=self.dense,
                keep_steps=self.segments is not None,
            )
            if self.segments is not None:
                hop = hop_end if excluded else math.inf
                ends = (self.t_final, p[I_TPLAN], t_next, hop)
                self.segments.append((phase, kind, t, out, p.copy(), tuple(active), ends))
            s = self.res.stats
            s["steps"] += out.n_steps
            s["rejected"] += out.n_rejected
            s["segments"] += 1
            if self.dense:
                self.records.append(
                    (
                        phase,
                        kind,
                        t_phase0,
                        t,
                        out.t if out.event is not None else t_end,
                        out.steps,
                        p.copy(),
                    )
                )
            if out.failed:
                return self._fail("integration_failed", out.failure, kind, out.t, out.x, p)
            x = out.x
            if out.event is not None:
                t = out.t
                # Other components crossing at the same instant (ties, e.g. both forces
                # at once when u = 0) are found over a short backward step.
                g_before = st.events_at(st.partial_step(x, p, -_HOP * 1e-2), p)
                verdict = self._handle(
                    kind,
                    _crossed(active, g_before, st.events_at(x, p), active[out.event][0]),
                    t,
                    x,
                    p,
                )
            else:
                t = t_end
                verdict = None
                if t >= self.t_final:
                    return self._fail("ok", "t_final reached", kind, t, x, p)
                if t >= p[I_TPLAN]:
                    if st.events_at(x, p)[EV_ZDOT] > 0.0:
                        return t, x, p, self._extras(kind, x, p)
                    return self._fail(
                        "no_liftoff",
                        "the vertical velocity is <= 0 at the planned take-off time",
                        kind,
                        t,
                        x,
                        p,
                    )
                if excluded and t >= hop_end:
                    excluded = ()
                if t >= t_next:
                    g_old = st.events_at(x, p)
                    block, t_next = law.block(t, t_phase0, x, p)
                    s["control_samples"] += 1
                    if block is None:
                        return self._control_failed(law.failure, kind, t, x, p)
                    p[NP:] = block
                    # Inputs that jump across a condition fire it at the sampling instant.
                    hit = _crossed(active, g_old, st.events_at(x, p), None)
                    verdict = self._handle(kind, hit, t, x, p) if hit else None
            if self.end:
                return None
            if verdict == "transition":
                return t, x, p, self._extras(kind, x, p)
            if verdict:
                excluded, hop_end = verdict, t + _HOP

    def _stance_time(self, t, law, x, p):
        """``(T_S, None)`` for this touchdown, or ``(nan, failure)`` (see _Law.failure).

        A callable is the user's code: whatever it raises or returns other than a
        positive finite real number ends the run with "control_failed".
        """
        ts = self.stance_time
        if callable(ts):
            try:
                ts = ts(t, StanceView(*map(float, law.kit["view"](x, p)[0])))
            except Exception as exc:  # noqa: BLE001 - the user's code: a status, not a crash
                return math.nan, (f"stance_time raised {type(exc).__name__}: {exc}", exc)
        if isinstance(ts, np.ndarray) and ts.shape == ():
            ts = ts.item()
        if isinstance(ts, (bool, np.bool_)) or not isinstance(ts, Real):
            return math.nan, (f"stance_time returned {ts!r}, not a number", None)
        ts = float(ts)
        if not (math.isfinite(ts) and ts > 0.0):
            return math.nan, (f"stance_time returned {ts!r}, not a positive finite time", None)
        return ts, None

    def _control_failed(self, failure, kind, t, x, p):
        reason, exc = failure
        self.res.error = exc
        return self._fail("control_failed", reason, kind, t, x, p)

    def _handle(self, kind, crossed, t, x, p):
        """Events at one instant: "transition", "end", or the components to ignore a moment."""
        zdot = self.laws[kind].kit["stepper"].events_at(x, p)[EV_ZDOT] if kind == "stance" else x[3]
        if kind == "flight":
            if EV_FALL in crossed:
                self._fail("fell", "the mass reached the ground in flight", kind, t, x, p)
                return "end"
            if EV_TD in crossed and zdot < 0.0:  # Chen 2020 S_TD: foot on the ground, moving down
                return "transition"
            if EV_TD in crossed:
                self._warn(
                    f"t = {t:.9g} s: the swing foot crossed the ground while the mass "
                    "rose (not on Chen 2020 S_TD); flight continues"
                )
            if EV_APEX in crossed:
                self._record("apex", kind, t, x, p)
                if self.on_apex is not None and not self.end:
                    try:
                        dv = float(self.on_apex(self.res.events[-1]))
                        if not math.isfinite(dv):  # a NaN push must not become the state
                            raise ApexStop(f"the apex hook gave a speed change of {dv}")
                        x[1] += dv  # x_f[1]: ydot
                    except ApexStop as exc:
                        self.res.error = exc
                        self._fail("control_failed", str(exc), kind, t, x, p)
                        return "end"
            return tuple(crossed)
        for c, status, why in (
            (EV_HEIGHT, "fell", "the mass reached the ground in stance"),
            (EV_COLLAPSE, "leg_collapsed", "the leg became shorter than the collapse length"),
        ):
            if c in crossed:
                self._fail(status, why, kind, t, x, p)
                return "end"
        selected = {"axial_force": EV_AXIAL, "vertical_force": EV_VERTICAL}.get(self.takeoff)
        if selected in crossed and zdot > 0.0:
            return "transition"
        for c in crossed:
            what = "axial leg force" if c == EV_AXIAL else "vertical ground force"
            if c == selected:
                self._warn(
                    f"t = {t:.9g} s: the {what} reached zero with vertical velocity "
                    f"{zdot:.3g} m/s <= 0 (not on S_TO); stance continues"
                )
            elif c == EV_VERTICAL:
                self._warn(
                    f"t = {t:.9g} s: the {what} became negative in stance (the foot "
                    "would pull on the ground)"
                )
        return tuple(crossed)

    # -- dense output ------------------------------------------------------
    def _trajectory(self) -> Trajectory:
        names = (
            "t",
            "x",
            "y",
            "dx",
            "dy",
            "theta",
            "theta_s",
            "thetadot",
            "leg_length",
            "ldot",
            "u1",
            "u2",
            "w",
            "leg_force",
            "grf_x",
            "grf_y",
            "foot_x",
            "foot_height",
            "E",
        )
        cols: dict[str, list[float]] = {n: [] for n in names}
        phases = []
        dt = self.tol.dense_dt
        recs = [r for r in self.records if r[5]]  # zero-length segments have no steps
        if recs:  # the whole run's samples, counted before any is computed
            DenseSampler(dt).count(recs[-1][4] - recs[0][2])
        for i, (ph, kind, t0, ta, tb, steps, p) in enumerate(recs):
            last = i + 1 == len(recs) or recs[i + 1][0] != ph
            n0, n1 = math.floor((ta - t0) / dt) + 1, math.ceil((tb - t0) / dt)
            grid = [t0 + j * dt for j in range(n0, n1)]
            times = [ta] + [g for g in grid if ta + 1e-12 < g < tb - 1e-12] + ([tb] if last else [])
            kit = self.laws[kind].kit
            for tau, x in zip(times, kit["stepper"].sample(steps, p, times), strict=False):
                d = self._extras(kind, x, p)
                d["t"], d["E"] = tau, d.get("E_stance", d.get("E_flight"))
                d["leg_length"] = d.get("l", math.nan)
                for n in names:
                    cols[n].append(d.get(n, math.nan))
                phases.append(kind)
        out = {n: np.asarray(v, float) for n, v in cols.items()}
        out["phase"] = np.asarray(phases, dtype=object)
        return Trajectory(out)


def _crossed(active, g_a, g_b, fired):
    """The active components that crossed zero (in their direction) from g_a to g_b."""
    out = [] if fired is None else [fired]
    for c, d in active:
        down, up = g_a[c] > 0.0 >= g_b[c], g_a[c] < 0.0 <= g_b[c]
        if c != fired and ((d <= 0 and down) or (d >= 0 and up)):
            out.append(c)
    return out


def simulate(
    params,
    initial_kind,
    initial_state,
    stance_law,
    flight_law,
    t_final,
    *,
    foot_x=0.0,
    takeoff="vertical_force",
    mode="exact",
    control_period=1e-3,
    stance_time=None,
    collapse_length,
    w_max,
    tolerances=Tolerances(),
    dense=False,
    stop_at=None,
    stop_count=1,
    max_events=10_000,
    swing_clearance=True,
    segments=None,
    on_apex=None,
) -> ActuatedRunResult:
    """Run the hybrid actuated SLIP from ``t = 0`` (inputs already validated).

    ``params = (m, k, l0, g)``; ``initial_state`` is the Chen 2020 vector of
    ``initial_kind`` ("stance": x_s with the foot at ``foot_x``; "flight":
    x_f); the laws are :class:`PiecewisePolynomial` objects or callables
    ``law(t, view)``. See :meth:`slipoc.ActuatedSLIP.simulate`. ``segments``, a list,
    receives every integrated segment with its steps (for
    :mod:`slipoc.sim.actuated_jacobian`; see ``_Run.segments``). ``on_apex``: see
    ``_Run.on_apex`` (an :class:`ApexStop` it raises ends the run, ``"control_failed"``).
    """
    run = _Run(
        np.asarray(params, float),
        stance_law,
        flight_law,
        t_final,
        takeoff=takeoff,
        mode=mode,
        control_period=control_period,
        stance_time=stance_time,
        collapse_length=collapse_length,
        w_max=w_max,
        tolerances=tolerances,
        dense=dense,
        stop_at=stop_at,
        stop_count=stop_count,
        max_events=max_events,
        swing_clearance=swing_clearance,
        segments=segments,
        on_apex=on_apex,
    )
    if initial_kind == "stance":
        run.res.foot_positions.append(float(foot_x))
    return run.run(initial_kind, np.asarray(initial_state, float), float(foot_x))
