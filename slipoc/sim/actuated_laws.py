"""Control laws of the actuated SLIP simulator (:mod:`slipoc.sim.actuated`).

What a law is to the simulator: the views a law sees (:class:`StanceView`,
:class:`FlightView`), the piecewise polynomial it can integrate exactly
(:class:`PiecewisePolynomial`), and per phase and law a cached *kit*: the
compiled :class:`~slipoc.sim.engine.Stepper`, event, view and auxiliary
functions on the simulator's parameter vector. :class:`_Law` picks the kit
for a mode and supplies the law block over time; the hybrid loop itself is
in :mod:`slipoc.sim.actuated`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from functools import cache

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..errors import InvalidParameterError
from ..models import actuated as M
from .engine import Stepper

__all__ = ["FlightView", "PiecewisePolynomial", "ScheduledLaw", "StanceView"]


# Simulator parameter vector: model parameters, then run constants, then the law block.
I_WMAX, I_LMIN, I_FOOT, I_T0, I_TPLAN = 4, 5, 6, 7, 8
NP = 9
# Stance event components (the last is read, never watched).
EV_AXIAL, EV_VERTICAL, EV_HEIGHT, EV_COLLAPSE, EV_ZDOT = range(5)
# Flight event components.
EV_TD, EV_APEX, EV_FALL = range(3)

AUX = {
    "stance": (
        "x",
        "y",
        "dx",
        "dy",
        "l",
        "theta",
        "theta_s",
        "thetadot",
        "ldot",
        "leg_force",
        "grf_x",
        "grf_y",
        "E_stance",
        "u1",
        "u2",
        "zdot",
    ),
    "flight": (
        "x",
        "y",
        "dx",
        "dy",
        "theta",
        "theta_s",
        "w_cmd",
        "w",
        "foot_y",
        "foot_height",
        "E_flight",
    ),
}


StanceView = namedtuple("StanceView", "t_phase theta theta_s thetadot l ldot x y dx dy foot_x")
StanceView.__doc__ = """What a stance law sees: floats (ZOH) or casadi SX (exact), SI units.

``theta`` from the vertical, foot ahead positive (slipoc); ``theta_s``
Chen 2020's (from the horizontal, CCW); ``x, y, dx, dy`` the mass (world
frame); ``t_phase`` the time since touchdown [s]."""
FlightView = namedtuple("FlightView", "t_phase x y dx dy theta theta_s foot_height")
FlightView.__doc__ = "What a flight law sees; ``theta`` is the swing-leg angle (slipoc)."
_VIEWS = {"stance": StanceView, "flight": FlightView}


def _view_exprs(kind, x, p):
    pm = p[:4]
    if kind == "stance":
        xf = M.to_flight(x[:4], p[I_FOOT])
        return [
            x[4] - p[I_T0],
            M.theta_to_slipoc(x[0]),
            x[0],
            x[1],
            x[2],
            x[3],
            xf[0],
            xf[2],
            xf[1],
            xf[3],
            p[I_FOOT],
        ]
    return [
        x[5] - p[I_T0],
        x[0],
        x[2],
        x[1],
        x[3],
        M.theta_to_slipoc(x[4]),
        x[4],
        M.foot_height(x[:5], pm),
    ]


def _piece(breaks: np.ndarray, t_local: float) -> int:
    """The index of the piece that holds ``t_local``: the last break at or before it.

    A time within round-off of a break counts as past it: the simulator asks for
    the next block at ``t0 + break``, and ``(t0 + break) - t0`` can fall a few ulps
    short of ``break``. :meth:`PiecewisePolynomial.block` and ``next_break`` use
    this one rule, so the block they switch to is the piece that starts there
    (before, the block stayed one piece behind its own next break).
    """
    return int(np.searchsorted(breaks, t_local + 1e-13 * max(1.0, abs(t_local)), side="right")) - 1


class PiecewisePolynomial:
    """Inputs piecewise polynomial in time: the form the simulator integrates exactly.

    ``outputs``: per input, ``(breaks, coefs, extrapolate)`` with ``coefs[i]``
    the ascending coefficients of piece i about ``breaks[i]`` (0 when that is
    -inf); ``time``: "absolute" (simulation time) or "phase" (time since the
    phase began). Users build it as :class:`slipoc.actuated_slip.PolynomialLaw`.
    """

    def __init__(self, outputs, time: str = "absolute"):
        if time not in ("absolute", "phase"):
            raise InvalidParameterError("time", time, "'absolute' or 'phase'")
        self.outputs, self.time = list(outputs), time
        self.degree = max(len(c) - 1 for o in self.outputs for c in o[1])
        self.breaks = np.unique(np.concatenate([o[0][np.isfinite(o[0])] for o in self.outputs]))

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    def block(self, t_local: float, shift: float):
        """Law block ``[t_ref, c_0..c_D]`` per input at local time; None if undefined."""
        out = []
        for x, coefs, extrap in self.outputs:
            i = _piece(x, t_local)
            if not extrap and (i < 0 or i >= len(coefs)):  # outside [x_0, x_n)
                return None
            i = min(max(i, 0), len(coefs) - 1)
            t_ref = x[i] if math.isfinite(x[i]) else 0.0
            c = np.zeros(self.degree + 1)
            c[: len(coefs[i])] = coefs[i]
            out.extend([t_ref + shift, *c])
        return np.array(out)

    def next_break(self, t_local: float) -> float:
        """The first breakpoint after ``t_local`` (local time), or inf."""
        j = _piece(self.breaks, t_local) + 1
        return float(self.breaks[j]) if j < self.breaks.size else math.inf

    def __call__(self, t_local: float) -> np.ndarray:
        """Values of the inputs at local time (NaN where undefined)."""
        b = self.block(t_local, 0.0)
        if b is None:
            return np.full(self.n_out, np.nan)
        b = b.reshape(self.n_out, self.degree + 2)
        return np.array([np.polynomial.polynomial.polyval(t_local - r[0], r[1:]) for r in b])


class ScheduledLaw:
    """A law with a parameter block re-chosen at each phase start and at scheduled times.

    The hook for planners (Chen 2020's event-based and receding-horizon use):
    the simulator calls :meth:`update` ``(t, view) -> (c, t_next)`` with the
    numeric view of the state at each phase start and again at ``t_next``
    (absolute time, ``inf`` for none); ``c`` (``n_params`` floats, None or
    non-finite for a failure) is the law's parameter block until the next
    update. :meth:`expression` ``(t, view, c)`` gives the inputs with casadi
    operations. In ``mode="exact"`` the expression is traced once (with
    symbolic ``c``) and honoured to integration accuracy between updates; in
    ``mode="zoh"`` the law is sampled every ``control_period`` through
    :meth:`__call__`, which updates when due and evaluates the expression
    numerically. Subclasses set ``kind`` ("stance" or "flight") and ``n_params``.
    """

    kind = "stance"
    n_params = 0

    def expression(self, t, view, c):
        raise NotImplementedError

    def update(self, t, view):
        raise NotImplementedError

    def __call__(self, t, view):
        if view.t_phase == 0.0 or t >= getattr(self, "_t_next", -math.inf) - 1e-12:
            self._c, self._t_next = self.update(t, view)
        if self._c is None or not np.all(np.isfinite(self._c)):
            return [math.nan] * (2 if self.kind == "stance" else 1)
        f = getattr(self, "_numeric", None)
        if f is None:
            t_s, c = ca.SX.sym("t"), ca.SX.sym("c", self.n_params)
            v = ca.SX.sym("v", len(_VIEWS[self.kind]._fields))
            out = self.expression(t_s, _VIEWS[self.kind](*[v[i] for i in range(v.numel())]), c)
            out = ca.vertcat(*_as_column(out, 2 if self.kind == "stance" else 1, self.kind))
            f = self._numeric = FastCall(
                ca.Function(f"{self.kind}_scheduled_numeric", [t_s, v, c], [out])
            )
        return f(t, np.asarray(view, float), self._c)[0].copy()

    def _kit(self, kind):
        kits = self.__dict__.setdefault("_kits", {})
        if kind not in kits:
            n = self.n_params

            def law(tau, x, p):
                view = _VIEWS[kind](*_view_exprs(kind, x, p))
                out = self.expression(tau, view, p[NP : NP + n])
                return ca.vertcat(*_as_column(out, 2 if kind == "stance" else 1, kind))

            kits[kind] = _build_kit(kind, law, n, f"actuated_{kind}_scheduled")
        return kits[kind]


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
        raise InvalidParameterError(
            f"control.{kind}", f"<{len(out)} values>", f"a law returning {n} value(s)"
        )
    return out


def _numbers(out, n, kind) -> np.ndarray:
    """A law's value as ``n`` floats (NaN allowed: the caller checks finiteness)."""
    vals = _as_column(out, n, kind)
    if any(isinstance(a, (bool, np.bool_, str, bytes)) or a is None for a in vals):
        raise InvalidParameterError(f"control.{kind}", out, f"a law returning {n} number(s)")
    return np.array([float(a) for a in vals])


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
        aux = [
            xf[0],
            xf[2],
            xf[1],
            xf[3],
            xs[2],
            M.theta_to_slipoc(xs[0]),
            xs[0],
            xs[1],
            xs[3],
            fa,
            grf[0],
            grf[1],
            M.stance_energy(xs, u, pm),
            u[0],
            u[1],
            zdot,
        ]
    else:
        xf = x[:5]
        w = M.swing_rate(u[0], p[I_WMAX])
        rhs = ca.vertcat(M.flight_rhs(xf, w, pm), 1)
        ev = ca.vertcat(M.foot_height(xf, pm), xf[3], xf[2])
        aux = [
            xf[0],
            xf[2],
            xf[1],
            xf[3],
            M.theta_to_slipoc(xf[4]),
            xf[4],
            u[0],
            w,
            M.foot_position(xf, pm),
            M.foot_height(xf, pm),
            M.flight_energy(xf, pm),
        ]
    F = ca.Function
    return {
        "stepper": Stepper(
            F(f"{name}_rhs", [x, p], [rhs], ["x", "p"], ["xdot"]),
            F(f"{name}_events", [x, p], [ev], ["x", "p"], ["g"]),
            name,
        ),
        "aux": FastCall(F(f"{name}_aux", [x, p], [ca.vertcat(*aux)], ["x", "p"], ["aux"])),
        "view": FastCall(
            F(f"{name}_view", [x, p], [ca.vertcat(*_view_exprs(kind, x, p))], ["x", "p"], ["view"])
        ),
        "n_block": n_block,
    }


@cache
def _poly_kit(kind, n_out, degree):
    return _build_kit(
        kind,
        lambda tau, x, p: _horner(tau, p, n_out, degree),
        n_out * (degree + 2),
        f"actuated_{kind}_poly{degree}",
    )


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
                f"control.{kind}",
                fn,
                "a law written with casadi operations for "
                "mode='exact' (ca.sin, ca.fmin, ca.if_else; no Python branching on the state), "
                f"or use mode='zoh' [{type(exc).__name__}: {exc}]",
            ) from exc

    return _build_kit(kind, law, 0, f"actuated_{kind}_traced")


class _Law:
    """One phase's law in one mode: its kit and its law block over time."""

    def __init__(self, kind, spec, mode, period):
        self.kind, self.mode, self.period = kind, mode, period
        self.failure: tuple[str, Exception | None] = ("", None)  # see block()
        self.n = 2 if kind == "stance" else 1
        self.poly = spec if isinstance(spec, PiecewisePolynomial) else None
        self.fn = None if self.poly is not None else spec
        # A ScheduledLaw is honoured exactly with its parameter block; under ZOH it is
        # sampled like any callable (its __call__ updates when due).
        self.sched = spec if isinstance(spec, ScheduledLaw) and mode == "exact" else None
        if self.poly is not None and self.poly.n_out != self.n:
            raise InvalidParameterError(
                f"control.{kind}", f"<{self.poly.n_out} inputs>", f"a law with {self.n} input(s)"
            )
        if mode == "zoh":
            self.kit = _poly_kit(kind, self.n, 0)
        elif self.sched is not None:
            self.kit = spec._kit(kind)
        elif self.poly is not None:
            self.kit = _poly_kit(kind, self.n, self.poly.degree)
        else:
            self.kit = _traced_kit(kind, self.fn, self.n)

    def block(self, t, t0, x, p):
        """``(block, t_next)`` for the control interval starting at ``t``; block None: failed.

        A failure's reason (and the exception a user's law raised, if any) is left in
        :attr:`failure`: a law that raises or returns no usable numbers ends the run
        with ``"control_failed"``, it does not propagate (as in ``SLIP.simulate``).
        Only the user's code is guarded: slipoc's own errors still propagate.
        """
        shift = t0 if self.poly is not None and self.poly.time == "phase" else 0.0
        if self.sched is not None:
            view = _VIEWS[self.kind](*map(float, self.kit["view"](x, p)[0]))
            try:
                c, t_next = self.sched.update(t, view)
                c, t_next = np.asarray(c, float).ravel(), float(t_next)
            except Exception as exc:  # noqa: BLE001 - the user's planner: a status, not a crash
                return self._failed(t, exc)
            if c.size != self.sched.n_params or not np.all(np.isfinite(c)):
                return self._failed(t)
            return c, t_next
        if self.mode == "exact":
            if self.poly is None:
                return np.zeros(0), math.inf
            b = self.poly.block(t - shift, shift)
            if b is None:  # outside a PPoly built with extrapolate=False
                return self._failed(t)
            return b, self.poly.next_break(t - shift) + shift
        k = round((t - t0) / self.period)
        if self.poly is not None:
            u = self.poly(t - shift)
        else:
            view = _VIEWS[self.kind](*map(float, self.kit["view"](x, p)[0]))
            try:
                u = _numbers(self.fn(t, view), self.n, self.kind)
            except Exception as exc:  # noqa: BLE001 - the user's law: a status, not a crash
                return self._failed(t, exc)
        if not np.isfinite(u).all():
            return self._failed(t)
        return np.ravel(np.column_stack([np.zeros(self.n), u])), t0 + (k + 1) * self.period

    def _failed(self, t, exc: Exception | None = None):
        """Record why the law gave no block at ``t``; returns ``(None, inf)``."""
        if exc is None:
            why = f"the {self.kind} law is undefined or non-finite at t = {t:.9g} s"
        else:
            why = f"the {self.kind} law failed at t = {t:.9g} s ({type(exc).__name__}: {exc})"
        self.failure = (why, exc)
        return None, math.inf
