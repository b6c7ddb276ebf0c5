"""Hybrid simulation of the actuated SLIP, seed003 (2), under a control law.

Both phases are integrated by :class:`slipoc.sim.engine.Stepper` on an
augmented state (the seed003 state plus time ``tau``, ``tau' = 1``). The
stepper's parameter vector carries the model parameters, the current foot
position, the phase start and planned take-off times and a *law block*: the
inputs, held constant over a control interval (ZOH) or the coefficients of the
current polynomial piece. How the control law is honoured (``mode``):

* ``"exact"``: the law is part of the integrated vector field, so it is
  honoured to integration accuracy at every Runge-Kutta stage. A callable
  law is traced once per run with casadi SX symbols (write it with casadi
  operations: ``ca.sin``, ``ca.fmin``, ``ca.if_else``; they work on floats
  too); a piecewise polynomial in time (:class:`PolynomialLaw`, or a
  numpy/scipy polynomial passed directly) puts each piece's coefficients in
  the law block and the integration stops exactly on every breakpoint.
* ``"zoh"``: any Python law is evaluated at the start of each phase and then
  every ``control_period`` seconds on the phase's clock (seed003 applies its
  controls at 1 kHz: ``control_period = 1e-3``); the inputs are constant in
  between, and each sampling instant is landed on exactly.

Events (first crossing within each phase, located on the discrete solution):
flight ends at touchdown, the first + to - crossing of the foot height
``z - l0 sin(theta_s)`` with ``zdot < 0`` (seed003 S_TD); this may come before
the time seed003's Xi assumes, when a swinging leg strikes the ground early.
A crossing with ``zdot >= 0`` is not on S_TD: it is recorded in ``warnings``
and the flight continues. Apexes (``zdot`` + to -) are recorded. Stance ends
at take-off by the selected condition (``"vertical_force"``: seed003's S_TO
formula, zero vertical ground force; ``"axial_force"``: zero leg force;
``"planned"``: the end of the planned stance time T_S), each with upward
vertical velocity; a force crossing with ``zdot <= 0`` is not on S_TO and is
only recorded. Either phase fails when the mass reaches the ground, a stance
when the leg collapses. At take-off the massless swing leg takes length l0 and
the stance angle (Gamma_sf), so a foot below the ground right after take-off
must rise and come back down to touch down. A vertical ground force turning
negative in stance (the foot would pull on the ground; seed003's model keeps
it in contact) is recorded in ``warnings``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from functools import lru_cache
from numbers import Real
from typing import Any

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..errors import InvalidParameterError, SolveError
from ..models import actuated as M
from ..results import EventState, Trajectory
from .engine import Stepper
from .running import Tolerances

__all__ = ["ActuatedEvent", "ActuatedRunResult", "FlightView", "PolynomialLaw", "StanceView",
           "Tolerances", "STATUSES", "simulate"]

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
}

# Simulator parameter vector: model parameters, then run constants, then the law block.
I_WMAX, I_LMIN, I_FOOT, I_T0, I_TPLAN = 4, 5, 6, 7, 8
NP = 9
# Stance event components (the last is read, never watched).
EV_AXIAL, EV_VERTICAL, EV_HEIGHT, EV_COLLAPSE, EV_ZDOT = range(5)
# Flight event components.
EV_TD, EV_APEX, EV_FALL = range(3)
_HOP = 1e-7  # [s] an event just handled is ignored this long, so it cannot re-fire

AUX = {"stance": ("x", "y", "dx", "dy", "l", "theta", "theta_s", "thetadot", "ldot",
                  "leg_force", "grf_x", "grf_y", "E_stance", "u1", "u2", "zdot"),
       "flight": ("x", "y", "dx", "dy", "theta", "theta_s", "w_cmd", "w", "foot_y",
                  "foot_height", "E_flight")}


@dataclass(frozen=True)
class StanceView:
    """What a stance law sees: floats (ZOH) or casadi SX (exact). SI units.

    ``theta`` from the vertical, foot ahead positive (slipoc); ``theta_s`` is
    seed003's (from the horizontal, CCW). ``x, y, dx, dy``: the mass in the
    world frame; ``t_phase``: time since touchdown [s].
    """

    t_phase: Any
    theta: Any
    theta_s: Any
    thetadot: Any
    l: Any
    ldot: Any
    x: Any
    y: Any
    dx: Any
    dy: Any
    foot_x: Any


@dataclass(frozen=True)
class FlightView:
    """What a flight law sees; ``theta`` is the swing-leg angle (slipoc convention)."""

    t_phase: Any
    x: Any
    y: Any
    dx: Any
    dy: Any
    theta: Any
    theta_s: Any
    foot_height: Any


_VIEWS = {"stance": StanceView, "flight": FlightView}


def _view_exprs(kind, x, p):
    pm = p[:4]
    if kind == "stance":
        xf = M.to_flight(x[:4], p[I_FOOT])
        return [x[4] - p[I_T0], M.theta_to_slipoc(x[0]), x[0], x[1], x[2], x[3],
                xf[0], xf[2], xf[1], xf[3], p[I_FOOT]]
    return [x[5] - p[I_T0], x[0], x[2], x[1], x[3], M.theta_to_slipoc(x[4]), x[4],
            M.foot_height(x[:5], pm)]


class PolynomialLaw:
    """A control law piecewise polynomial in time, honoured exactly in ``"exact"`` mode.

    Parameters
    ----------
    parts : sequence or polynomial
        One entry per input (stance ``(u1, u2)``, flight ``w``): a number, a
        ``numpy.polynomial`` series, a ``numpy.poly1d`` or a scalar scipy
        ``PPoly``/``BPoly`` (``CubicSpline`` included); or one vector-valued
        ``PPoly`` with the inputs on its last axis. A PPoly built with
        ``extrapolate=False`` is undefined outside its breakpoints (the run
        then ends with ``"control_failed"``).
    time : {"absolute", "phase"}
        The polynomial's variable: simulation time t [s], or time since the
        current phase began.
    """

    def __init__(self, parts, time: str = "absolute"):
        from scipy.interpolate import BPoly, PPoly
        if time not in ("absolute", "phase"):
            raise InvalidParameterError("time", time, "'absolute' or 'phase'")
        self.time = time
        if isinstance(parts, BPoly):
            parts = PPoly.from_bernstein_basis(parts)
        if isinstance(parts, PPoly) and parts.c.ndim == 3:
            parts = [PPoly(parts.c[..., j], parts.x, parts.extrapolate)
                     for j in range(parts.c.shape[2])]
        elif not isinstance(parts, (list, tuple)):
            parts = [parts]
        self.outputs = [self._convert(q, BPoly, PPoly) for q in parts]
        self.degree = max(len(c) - 1 for o in self.outputs for c in o[1])
        finite = np.concatenate([o[0][np.isfinite(o[0])] for o in self.outputs])
        self.breaks = np.unique(finite)

    @staticmethod
    def _convert(q, BPoly, PPoly):
        """``(breaks, ascending coefficient arrays per piece, extrapolate)``."""
        if isinstance(q, BPoly):
            q = PPoly.from_bernstein_basis(q)
        if isinstance(q, PPoly):
            if q.c.ndim != 2:
                raise InvalidParameterError("control", q, "a scalar-valued PPoly per input")
            return (np.asarray(q.x, float), [np.asarray(q.c[::-1, i], float)
                                             for i in range(q.c.shape[1])], bool(q.extrapolate))
        if isinstance(q, np.poly1d):
            c = np.asarray(q.coeffs, float)[::-1]
        elif hasattr(q, "convert") and hasattr(q, "coef"):
            c = np.asarray(np.polynomial.Polynomial.cast(q).coef, float)
        elif isinstance(q, Real) and not isinstance(q, bool):
            c = np.array([float(q)])
        else:
            raise InvalidParameterError("control", q, "a number or a numpy/scipy polynomial")
        return np.array([-math.inf, math.inf]), [c], True

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    def block(self, t_local: float, shift: float):
        """Law block ``[t_ref, c_0..c_D]`` per input at local time; None if undefined."""
        out = []
        for x, coefs, extrap in self.outputs:
            i = int(np.searchsorted(x, t_local, side="right")) - 1
            if not extrap and (i < 0 or (i >= len(coefs) and t_local > x[-1])):
                return None
            i = min(max(i, 0), len(coefs) - 1)
            t_ref = x[i] if math.isfinite(x[i]) else 0.0
            c = np.zeros(self.degree + 1)
            c[:len(coefs[i])] = coefs[i]
            out.extend([t_ref + shift, *c])
        return np.array(out)

    def next_break(self, t_local: float) -> float:
        """The first breakpoint after ``t_local`` (local time), or inf."""
        j = int(np.searchsorted(self.breaks, t_local + 1e-13 * max(1.0, abs(t_local)),
                                side="right"))
        return float(self.breaks[j]) if j < self.breaks.size else math.inf

    def __call__(self, t_local: float) -> np.ndarray:
        """Values of the inputs at local time (NaN where undefined)."""
        b = self.block(t_local, 0.0)
        if b is None:
            return np.full(self.n_out, np.nan)
        b = b.reshape(self.n_out, self.degree + 2)
        return np.array([np.polynomial.polynomial.polyval(t_local - r[0], r[1:]) for r in b])


def _horner(tau, p, n_out, degree):
    us = []
    for j in range(n_out):
        base = NP + j * (degree + 2)
        s, acc = tau - p[base], 0
        for i in range(degree, -1, -1):
            acc = acc * s + p[base + 1 + i]
        us.append(acc)
    return ca.vertcat(*us)


def _as_column(out, n, kind):
    if isinstance(out, (ca.SX, ca.DM, ca.MX)):
        out = [out[i] for i in range(out.numel())]
    elif isinstance(out, np.ndarray):
        out = list(out.ravel())
    elif not isinstance(out, (list, tuple)):
        out = [out]
    if len(out) != n:
        raise InvalidParameterError(f"control.{kind}", f"<{len(out)} values>",
                                    f"a law returning {n} value(s)")
    return out


def _build_kit(kind, law, n_block, name):
    """Stepper, events, views and auxiliary outputs of one phase under one law."""
    nx = 5 if kind == "stance" else 6
    x, p = ca.SX.sym("x", nx), ca.SX.sym("p", NP + n_block)
    pm = p[:4]
    u = law(x[nx - 1], x, p)
    if kind == "stance":
        xs = x[:4]
        rhs = ca.vertcat(M.stance_rhs(xs, u, pm), 1)
        res = M.takeoff_residuals(xs, u, pm)
        zdot = M.vertical_velocity(xs)
        ev = ca.vertcat(res[0], res[1], xs[2] * ca.sin(xs[0]), xs[2] - p[I_LMIN], zdot)
        xf = M.to_flight(xs, p[I_FOOT])
        fa, grf = M.axial_force(xs, u, pm), M.ground_reaction(xs, u, pm)
        aux = [xf[0], xf[2], xf[1], xf[3], xs[2], M.theta_to_slipoc(xs[0]), xs[0], xs[1], xs[3],
               fa, grf[0], grf[1], M.stance_energy(xs, u, pm), u[0], u[1], zdot]
    else:
        xf = x[:5]
        w = M.swing_rate(u[0], p[I_WMAX])
        rhs = ca.vertcat(M.flight_rhs(xf, w, pm), 1)
        ev = ca.vertcat(M.foot_height(xf, pm), xf[3], xf[2])
        aux = [xf[0], xf[2], xf[1], xf[3], M.theta_to_slipoc(xf[4]), xf[4], u[0], w,
               M.foot_position(xf, pm), M.foot_height(xf, pm), M.flight_energy(xf, pm)]
    F = ca.Function
    return {
        "stepper": Stepper(F(f"{name}_rhs", [x, p], [rhs], ["x", "p"], ["xdot"]),
                           F(f"{name}_events", [x, p], [ev], ["x", "p"], ["g"]), name),
        "aux": FastCall(F(f"{name}_aux", [x, p], [ca.vertcat(*aux)], ["x", "p"], ["aux"])),
        "view": FastCall(F(f"{name}_view", [x, p], [ca.vertcat(*_view_exprs(kind, x, p))],
                           ["x", "p"], ["view"])),
        "n_block": n_block,
    }


@lru_cache(maxsize=None)
def _poly_kit(kind, n_out, degree):
    return _build_kit(kind, lambda tau, x, p: _horner(tau, p, n_out, degree),
                      n_out * (degree + 2), f"actuated_{kind}_poly{degree}")


def _traced_kit(kind, fn, n_out):
    def law(tau, x, p):
        view = _VIEWS[kind](*_view_exprs(kind, x, p))
        try:
            out = fn(tau, view)
            return ca.vertcat(*[ca.SX(v) for v in _as_column(out, n_out, kind)])
        except InvalidParameterError:
            raise
        except Exception as exc:
            raise InvalidParameterError(
                f"control.{kind}", fn, "a law written with casadi operations for "
                "mode='exact' (ca.sin, ca.fmin, ca.if_else; no Python branching on the state), "
                f"or use mode='zoh' [{type(exc).__name__}: {exc}]") from exc
    return _build_kit(kind, law, 0, f"actuated_{kind}_traced")


class _Law:
    """One phase's law in one mode: its kit and its law block over time."""

    def __init__(self, kind, spec, mode, period):
        self.kind, self.mode, self.period = kind, mode, period
        self.n = 2 if kind == "stance" else 1
        self.poly = spec if isinstance(spec, PolynomialLaw) else None
        self.fn = None if self.poly is not None else spec
        if self.poly is not None and self.poly.n_out != self.n:
            raise InvalidParameterError(f"control.{kind}", f"<{self.poly.n_out} inputs>",
                                        f"a law with {self.n} input(s)")
        if mode == "zoh":
            self.kit = _poly_kit(kind, self.n, 0)
        elif self.poly is not None:
            self.kit = _poly_kit(kind, self.n, self.poly.degree)
        else:
            self.kit = _traced_kit(kind, self.fn, self.n)

    def block(self, t, t0, x, p):
        """``(block, t_next)`` for the control interval starting at ``t``; block None: failed."""
        shift = t0 if self.poly is not None and self.poly.time == "phase" else 0.0
        if self.mode == "exact":
            if self.poly is None:
                return np.zeros(0), math.inf
            return self.poly.block(t - shift, shift), self.poly.next_break(t - shift) + shift
        k = round((t - t0) / self.period)
        if self.poly is not None:
            u = self.poly(t - shift)
        else:
            v = self.kit["view"](x, p)[0]
            u = _as_column(self.fn(t, _VIEWS[self.kind](*map(float, v))), self.n, self.kind)
            u = np.array([float(a) for a in u])
        if not np.isfinite(u).all():
            return None, math.inf
        return np.ravel(np.column_stack([np.zeros(self.n), u])), t0 + (k + 1) * self.period


@dataclass(frozen=True)
class ActuatedEvent(EventState):
    """An event of an actuated run: an :class:`EventState` (world frame) plus its kind.

    ``kind``: "start", "touchdown", "takeoff", "apex", or the final "t_final",
    "stop", "fell", ...; ``mode``: the phase after the event ("stance" or
    "flight"; for a final event the phase it ended). ``extra`` holds ``eta``
    (seed003's mode, 1 stance, 0 flight), ``E`` [J] and the phase quantities:
    stance ``l, ldot, theta, theta_s, thetadot, u1, u2, leg_force, grf_x,
    grf_y, zdot, E_stance, foot_x``; flight ``theta, theta_s, w, w_cmd,
    foot_y, foot_height, E_flight`` (both sets at touchdown and take-off).
    """

    kind: str = ""
    mode: str = ""


@dataclass
class ActuatedRunResult:
    """A run of the actuated SLIP (seed003 (2)) under a control law.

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
    """

    status: str
    reason: str = ""
    events: list[ActuatedEvent] = field(default_factory=list)
    foot_positions: list[float] = field(default_factory=list)
    trajectory: Trajectory | None = None
    warnings: list[str] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def final(self) -> ActuatedEvent:
        return self.events[-1]

    def of_kind(self, kind: str) -> list[ActuatedEvent]:
        """The events of one kind ("touchdown", "takeoff", "apex", ...)."""
        return [e for e in self.events if e.kind == kind]

    @property
    def touchdowns(self):
        return self.of_kind("touchdown")

    @property
    def takeoffs(self):
        return self.of_kind("takeoff")

    @property
    def apexes(self):
        return self.of_kind("apex")

    def raise_for_status(self) -> "ActuatedRunResult":
        """Return self if ok, else raise :class:`slipoc.SolveError` with the reason."""
        if not self.ok:
            raise SolveError(f"actuated run ended with status {self.status!r}: {self.reason}")
        return self
