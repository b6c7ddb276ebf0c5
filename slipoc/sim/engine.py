"""Adaptive high-order integration with precise event location.

One mechanism serves every exact model: a Dormand-Prince 8(5,3) step of an
autonomous ODE ``xdot = f(x, p)`` is written once symbolically, fused with the
model's event functions evaluated at the new state into a single casadi
Function, and driven from a short Python loop through ``Function.buffer()``.

* Step-size control uses the 5th- and 3rd-order error estimates of DOP853
  (Hairer, Norsett & Wanner, *Solving ODEs I*, II.10) in the mixed norm
  ``atol + rtol |x|``.
* Events are sign changes of chosen components of ``g(x, p)`` between the
  start and end of an accepted step, with a direction (-1: + to -, +1: - to +,
  0: either). A crossing is located by safeguarded Newton iteration on the
  length ``delta`` of a *partial* step from the start of the accepted step:
  the partial step is a solution of the same order, so event times are those
  of the discrete solution to ~1e-15 s (well inside 1e-10 s).
* The fused step is compiled to C and cached when a compiler is available
  (:mod:`slipoc.codegen.compile`), else interpreted.
* Dense output uses the same partial steps from the recorded step starts.

The DOP853 tableau is taken from scipy (a dependency) rather than retyped.
Why not casadi's integrators with ``dae["zero"]``: they are experimental and
fire on + to - crossings only (STYLE.md); why not ``solve_ivp``: its per-step
Python overhead is ~20x ours (benchmarks/exact_grid.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop853

from ..codegen import FastCall, compile_function

_A = _dop853.A[: _dop853.N_STAGES, : _dop853.N_STAGES]
_B = _dop853.B
_E3 = _dop853.E3
_E5 = _dop853.E5
_N = _dop853.N_STAGES
_ORDER_EXP = -1.0 / 8.0


def dop853_step(f, x, p, h):
    """Symbolic DOP853 step: ``(x_new, e5, e3, f(x_new))`` (error vectors / h).

    ``f(x, p)`` may be a casadi Function or a Python function on SX/MX.
    """
    ks = []
    for s in range(_N):
        dx = 0
        for j in range(s):
            if _A[s, j] != 0.0:
                dx = dx + _A[s, j] * ks[j]
        ks.append(f(x + h * dx, p) if s else f(x, p))
    incr = 0
    for j in range(_N):
        if _B[j] != 0.0:
            incr = incr + _B[j] * ks[j]
    x_new = x + h * incr
    ks.append(f(x_new, p))  # FSAL stage: also the slope at x_new
    e5 = 0
    e3 = 0
    for j in range(_N + 1):
        if _E5[j] != 0.0:
            e5 = e5 + _E5[j] * ks[j]
        if _E3[j] != 0.0:
            e3 = e3 + _E3[j] * ks[j]
    return x_new, e5, e3, ks[-1]


def fixed_steps(f, x, p, duration, n: int):
    """``n`` equal DOP853 steps of ``xdot = f(x, p)`` over ``duration`` (symbolic or numeric).

    For transcriptions with a free phase duration (multiple-shooting OCPs),
    where the step count must be fixed; the error is controlled by ``n``.
    """
    h = duration / n
    for _ in range(n):
        x = dop853_step(f, x, p, h)[0]
    return x


@dataclass
class PhaseOutcome:
    """Result of integrating one phase until its first event (or ``t_max``).

    ``event`` is the position in the phase's event list of the event that ended
    it, or ``None`` when ``t_max`` was reached (or, with ``failed``, when the
    step size underflowed or the state became non-finite).
    """

    t: float
    x: np.ndarray
    event: int | None
    n_steps: int = 0
    n_rejected: int = 0
    failed: bool = False
    steps: list = field(default_factory=list)  # (t_i, x_i, h_i) when recorded


class Stepper:
    """Fused DOP853 step + event functions of one model, with the driving loop.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x, p) -> xdot`` (autonomous; time enters through ``p`` if at all).
    events : casadi.Function
        ``(x, p) -> g`` (a column); components are selected per phase.
    """

    def __init__(self, rhs: ca.Function, events: ca.Function, name: str = "model"):
        nx = rhs.size1_in(0)
        npar = rhs.size1_in(1)
        x = ca.SX.sym("x", nx)
        p = ca.SX.sym("p", npar)
        h = ca.SX.sym("h")
        tol = ca.SX.sym("tol", 2)
        x_new, e5, e3, f_new = dop853_step(rhs, x, p, h)
        scale = tol[1] + tol[0] * ca.fmax(ca.fabs(x), ca.fabs(x_new))
        e5n = ca.sumsqr(e5 / scale)
        e3n = ca.sumsqr(e3 / scale)
        # Hairer's combined 5th/3rd-order estimate, as a ratio to the tolerance.
        err = ca.fabs(h) * e5n / ca.sqrt((e5n + 0.01 * e3n) * nx + 1e-300)
        g_new = events(x_new, p)
        # Time derivative of the events along the flow, for Newton event location.
        xe = ca.SX.sym("xe", nx)
        gdot = ca.substitute(ca.jtimes(events(xe, p), xe, rhs(xe, p)), xe, x_new)
        self.step_function = ca.Function(
            f"{name}_dop853_step", [x, p, h, tol], [x_new, err, g_new, gdot],
            ["x", "p", "h", "tol"], ["x_next", "err_ratio", "g_next", "g_dot_next"])
        self.event_function = events
        self.rhs_function = rhs
        self.nx = nx
        self.ng = events.size1_out(0)
        self._step = FastCall(compile_function(self.step_function))
        self._g = FastCall(events)

    # -- numeric helpers -------------------------------------------------
    def events_at(self, x, p) -> np.ndarray:
        """Event function values at ``x`` (a copy)."""
        return self._g(x, p)[0].copy()

    def partial_step(self, x, p, delta: float) -> np.ndarray:
        """State after one step of length ``delta`` from ``x`` (a copy)."""
        fc = self._step
        fc.inputs[0][:] = x
        fc.inputs[1][:] = p
        fc.inputs[2][0] = delta
        fc.call_inplace()
        return fc.outputs[0].copy()

    def integrate(self, x0, p, t0: float, t_max: float, events, *, h0: float,
                  h_max: float, rtol: float = 1e-10, atol: float = 1e-12,
                  record: bool = False, max_steps: int = 100_000) -> PhaseOutcome:
        """Integrate from ``(t0, x0)`` until the first of ``events`` or ``t_max``.

        ``events`` is a sequence of ``(component, direction)`` pairs.
        """
        fc = self._step
        xin, pin, hin, tin = fc.inputs
        xout, errout, gout, _ = fc.outputs
        pin[:] = p
        tin[0] = rtol
        tin[1] = atol
        x = np.array(x0, dtype=float)
        g_prev = self._g(x, p)[0].tolist()
        comps = [(int(c), int(d)) for c, d in events]
        t = float(t0)
        h = min(float(h0), h_max)
        n_acc = n_rej = 0
        steps = [] if record else None
        trig = fc.call_inplace
        while True:
            last = False
            if t + h >= t_max:
                h = t_max - t
                last = True
            if h <= 1e-15 * max(1.0, abs(t)):
                return PhaseOutcome(t, x, None, n_acc, n_rej, failed=not last, steps=steps or [])
            xin[:] = x
            hin[0] = h
            trig()
            e = errout[0]
            if not e <= 1.0:  # also catches NaN
                n_rej += 1
                if e != e or e == np.inf:
                    h *= 0.25
                else:
                    h *= max(0.2, 0.9 * e ** _ORDER_EXP)
                if n_rej > max_steps:
                    return PhaseOutcome(t, x, None, n_acc, n_rej, failed=True, steps=steps or [])
                continue
            n_acc += 1
            g_new = gout.tolist()
            hit = None
            for k, (c, d) in enumerate(comps):
                a = g_prev[c]
                b = g_new[c]
                if (d >= 0 and a < 0.0 <= b) or (d <= 0 and a > 0.0 >= b):
                    delta = self._locate(x, p, h, c, a, b)
                    if hit is None or delta < hit[1]:
                        hit = (k, delta)
            if hit is not None:
                k, delta = hit
                x_ev = self.partial_step(x, p, delta)
                if record:
                    steps.append((t, x.copy(), delta))
                return PhaseOutcome(t + delta, x_ev, k, n_acc, n_rej, steps=steps or [])
            if record:
                steps.append((t, x.copy(), h))
            x[:] = xout
            t += h
            g_prev = g_new
            # A non-finite state gives a NaN error ratio, so it is rejected above.
            if last or n_acc >= max_steps:
                return PhaseOutcome(t, x, None, n_acc, n_rej, failed=not last, steps=steps or [])
            h = min(h_max, h * min(5.0, max(0.2, 0.9 * max(e, 1e-30) ** _ORDER_EXP)))

    def _locate(self, x, p, h, comp, g_a, g_b) -> float:
        """Length of the partial step at which event ``comp`` crosses zero.

        Safeguarded Newton on ``delta``: the slope is ``dg/dt`` along the flow
        at the partial step's end (it differs from d/d(delta) of the discrete
        solution only at the method's order), the bracket ``[lo, hi]`` keeps
        every iterate honest, and a bisection replaces any step leaving it.
        Typically three or four partial steps reach round-off.
        """
        if g_b == 0.0:
            return h
        fc = self._step
        xin, _, hin, _ = fc.inputs
        gout, gdout = fc.outputs[2], fc.outputs[3]
        lo, hi, g_lo = 0.0, h, g_a
        delta = h * g_a / (g_a - g_b)  # secant guess
        tol = 4e-16 * max(1.0, h) + 1e-17
        for _ in range(60):
            xin[:] = x
            hin[0] = delta
            fc.call_inplace()
            g, gd = gout[comp], gdout[comp]
            if g == 0.0:
                return delta
            if (g < 0.0) == (g_lo < 0.0):
                lo, g_lo = delta, g
            else:
                hi = delta
            new = delta - g / gd if gd != 0.0 else 0.5 * (lo + hi)
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            if abs(new - delta) <= tol or hi - lo <= tol:
                return new if lo <= new <= hi else delta
            delta = new
        return delta

    def dense(self, outcome: PhaseOutcome, p, dt: float):
        """Evenly spaced samples of a recorded phase: ``(times, states)``.

        At least two samples (the phase's ends), spacing at most ``dt``; an
        unrecorded phase gives empty arrays.
        """
        if not outcome.steps:
            return np.empty(0), np.empty((0, self.nx))
        t0 = outcome.steps[0][0]
        n = max(2, int(np.ceil((outcome.t - t0) / dt)) + 1)
        times = np.linspace(t0, outcome.t, n)
        return times, self.sample(outcome.steps, p, times)

    def sample(self, steps, p, times) -> np.ndarray:
        """Dense output: states at ``times`` from recorded ``steps`` (sorted)."""
        times = np.asarray(times, dtype=float)
        out = np.empty((times.size, self.nx))
        if not steps:
            return out * np.nan
        starts = np.array([s[0] for s in steps])
        fc = self._step
        fc.inputs[1][:] = p
        for i, tau in enumerate(times):
            j = max(0, min(len(steps) - 1, int(np.searchsorted(starts, tau, side="right")) - 1))
            t_j, x_j, _ = steps[j]
            fc.inputs[0][:] = x_j
            fc.inputs[2][0] = tau - t_j
            fc.call_inplace()
            out[i] = fc.outputs[0]
        return out
