"""Adaptive high-order integration with precise event location.

One mechanism serves every exact model: a Dormand-Prince 8(5,3) step of an
autonomous ODE ``xdot = f(x, p)`` is written once symbolically, fused with the
model's event functions into a single casadi Function, and driven from a short
Python loop through ``Function.buffer()``.

* Step-size control uses the 5th- and 3rd-order error estimates of DOP853
  (Hairer, Norsett & Wanner, *Solving ODEs I*, II.10) in the mixed norm
  ``atol + rtol |x|``.
* Events are sign changes of chosen components of ``g(x, p)`` with a direction
  (-1: + to -, +1: - to +, 0: either). **In-step guarantee**: every monitored
  component is evaluated at the start of each accepted step, at
  ``INNER_POINTS`` evenly spaced interior points of the step (on DOP853's own
  7th-order continuous extension, Hairer et al. II.6) and at its end, all inside
  the fused step Function, so a C driver over that Function inherits the check.
  The first sub-interval ``[j h / M, (j + 1) h / M]`` (``M = INNER_POINTS + 1``)
  that shows a crossing is bracketed with exact partial steps, and after the
  event is located every other monitored component is checked again at the
  located event state (a crossing found there is located too and wins when it
  is earlier). What can still be missed: a double crossing (there and back)
  that lies within one sub-interval, i.e. narrower than ``h / M``, and a
  crossing whose excursion beyond zero is smaller than the continuous
  extension's error (of the order of the step tolerance).
* A crossing is located by safeguarded Newton iteration on the length
  ``delta`` of a *partial* step from the start of the accepted step: the
  partial step is a solution of the same order, so event times are those of
  the discrete solution to ~1e-15 s (well inside 1e-10 s).
* The fused step is compiled to C and cached when a compiler is available
  (:mod:`slipoc.codegen.compile`), else interpreted.
* Dense output uses the same partial steps from the recorded step starts;
  the number of samples of one trajectory is bounded (:class:`DenseSampler`,
  :data:`MAX_DENSE_SAMPLES`).

The DOP853 tableau is taken from scipy (a dependency) rather than retyped.
Why not casadi's integrators with ``dae["zero"]``: they are experimental and
fire on + to - crossings only; why not ``solve_ivp``: its per-step Python
overhead is ~20x ours (benchmarks/exact_grid.py).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop853

from ..codegen import FastCall, compile_function
from ..errors import SlipocError

_A_FULL = _dop853.A
_A = _A_FULL[: _dop853.N_STAGES, : _dop853.N_STAGES]
_B = _dop853.B
_D = _dop853.D
_E3 = _dop853.E3
_E5 = _dop853.E5
_N = _dop853.N_STAGES
_N_EXT = _dop853.N_STAGES_EXTENDED
_ORDER_EXP = -1.0 / 8.0

#: Interior points per step at which the event functions are also evaluated.
INNER_POINTS = 7
_M = INNER_POINTS + 1  # sub-intervals per step


@dataclass(frozen=True)
class Tolerances:
    """Integrator settings: relative/absolute error per step; dense sample spacing [s].

    ``rtol``/``atol`` are :meth:`Stepper.run`'s mixed error norm
    ``atol + rtol |x|``; ``dense_dt`` the spacing of a dense trajectory's
    samples. Every exact simulator takes one (``tolerances=``).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    dense_dt: float = 1e-3


#: The most samples one dense trajectory (one stride or step, all its phases) may hold.
#: At the default spacing of 1e-3 s that is 200 s of motion, a hundred times the
#: longest stride of the seeds' domains; the samples of one trajectory (ten columns)
#: then stay below ~100 MB. A long fall (a terrain kilometres down) or a tiny
#: ``dense_dt`` would otherwise fill the memory of the machine.
MAX_DENSE_SAMPLES = 200_000


class DenseSamplingError(SlipocError):
    """A dense trajectory would need more than its sample budget (:class:`DenseSampler`).

    The running simulator turns it into the status ``"too_many_samples"`` (the
    stride's events are kept); raised to the caller by a simulator that does not.
    """


class DenseSampler:
    """Sample counts for the phases of one dense trajectory, within one budget.

    A phase of ``duration`` seconds gets ``max(2, ceil(duration / dt) + 1)``
    evenly spaced samples, both ends included (spacing at most ``dt`` [s]); the
    phases of one trajectory share ``max_samples`` (default
    :data:`MAX_DENSE_SAMPLES`). A phase that would exceed it raises
    :class:`DenseSamplingError` before anything is allocated. Use one sampler
    per trajectory::

        sampler = DenseSampler(tolerances.dense_dt)
        times = sampler.times(t0, t1)              # a flight phase
        times, states = stepper.dense(outcome, p, sampler)   # an integrated one
    """

    def __init__(self, dt: float, max_samples: int = MAX_DENSE_SAMPLES):
        if not (dt > 0.0 and math.isfinite(dt)):
            raise DenseSamplingError(f"the dense sample spacing must be > 0 s; got {dt!r}")
        self.dt = float(dt)
        self.max_samples = int(max_samples)
        self.used = 0

    def count(self, duration: float) -> int:
        """Samples of a phase of ``duration`` [s], charged to the budget."""
        left = self.max_samples - self.used
        steps = duration / self.dt
        if not steps + 1.0 <= left:  # also a NaN or infinite duration
            raise DenseSamplingError(
                f"{duration:.6g} s of motion at dense_dt = {self.dt:g} s needs more than the "
                f"{self.max_samples} dense samples one trajectory may hold "
                "(slipoc.sim.engine.MAX_DENSE_SAMPLES): use a larger dense_dt or dense=False"
            )
        n = max(2, int(math.ceil(steps)) + 1)
        if n > left:
            raise DenseSamplingError(
                f"the trajectory needs more than its {self.max_samples} dense samples"
            )
        self.used += n
        return n

    def times(self, t0: float, t1: float) -> np.ndarray:
        """Evenly spaced times from ``t0`` to ``t1`` (both included), charged to the budget."""
        return np.linspace(t0, t1, self.count(t1 - t0))


def _combine(coeffs, ks):
    acc = 0
    for c, k in zip(coeffs, ks, strict=False):
        if c != 0.0:
            acc = acc + c * k
    return acc


def dop853_step(f, x, p, h, *, continuous: bool = False):
    """Symbolic DOP853 step: ``(x_new, e5, e3, f(x_new))`` (error vectors / h).

    ``f(x, p)`` may be a casadi Function or a Python function on SX/MX. With
    ``continuous``, a fifth output is the continuous extension
    ``theta -> x(t + theta h)`` for ``0 <= theta <= 1`` (7th order, three
    extra stages; Hairer et al., Solving ODEs I, II.6), as a Python callable.
    """
    ks: list[Any] = []  # f's values: SX, MX or DM as x is
    for s in range(_N):
        dx = _combine(_A[s, :s], ks[:s])
        ks.append(f(x + h * dx, p) if s else f(x, p))
    x_new = x + h * _combine(_B, ks)
    ks.append(f(x_new, p))  # FSAL stage: also the slope at x_new
    e5 = _combine(_E5, ks)
    e3 = _combine(_E3, ks)
    if not continuous:
        return x_new, e5, e3, ks[-1]
    for s in range(_N + 1, _N_EXT):
        ks.append(f(x + h * _combine(_A_FULL[s, :s], ks[:s]), p))
    delta = x_new - x
    coef = [delta, h * ks[0] - delta, 2 * delta - h * (ks[_N] + ks[0])]
    coef += [h * _combine(_D[i], ks) for i in range(_D.shape[0])]

    def at(theta):
        # Horner-like evaluation in theta and (1 - theta), as Hairer's CONTD8.
        y = 0
        for i, c in enumerate(reversed(coef)):
            y = (y + c) * (theta if i % 2 == 0 else 1 - theta)
        return x + y

    return x_new, e5, e3, ks[_N], at


def fixed_steps(f, x, p, duration, n: int):
    """``n`` equal DOP853 steps of ``xdot = f(x, p)`` over ``duration`` (symbolic or numeric).

    For transcriptions with a free phase duration (multiple-shooting OCPs),
    where the step count must be fixed; the error is controlled by ``n``.
    """
    h = duration / n
    for _ in range(n):
        x = dop853_step(f, x, p, h)[0]
    return x


def _crosses(a: float, b: float, direction: int) -> bool:
    """Whether a component going from ``a`` to ``b`` crosses zero in ``direction``."""
    return (direction >= 0 and a < 0.0 <= b) or (direction <= 0 and a > 0.0 >= b)


def event_spec(events, ng: int) -> tuple[list[tuple[int, int]], np.ndarray, np.ndarray]:
    """``(components, rise, fall)`` of a phase's ``(component, direction)`` events: the
    0/1 masks of the fused step's ``rise``/``fall`` inputs (used by the Python loop and the
    C driver alike). A component listed twice is a ValueError."""
    comps = [(int(c), int(d)) for c, d in events]
    if len({c for c, _ in comps}) != len(comps):
        raise ValueError(f"an event component is listed twice: {comps}")
    rise, fall = np.zeros(ng), np.zeros(ng)
    for c, d in comps:
        rise[c] = d >= 0
        fall[c] = d <= 0
    return comps, rise, fall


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
    failure: str = ""  # why, when ``failed``
    #: Positions (in the phase's event list) of other events that crossed at the same
    #: instant as ``event`` (within round-off), e.g. a symmetric step's midpoint and
    #: virtual bottom: the state is past their zeros too, so a caller that must see
    #: each of them handles them here.
    ties: tuple = ()
    #: The accepted steps as the C driver recorded them, one row ``(t_i, h_i, x_i)`` a
    #: step (``keep_steps``; None from the Python loop): the tangent pass's input.
    record: np.ndarray | None = None


class Stepper:
    """Fused DOP853 step + event functions of one model, with the driving loop.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x, p) -> xdot`` (autonomous; time enters through ``p`` if at all).
    events : casadi.Function
        ``(x, p) -> g`` (a column); components are selected per phase.

    The fused Function ``step_function`` has inputs ``x, p, h, tol`` (rtol,
    atol) and ``rise, fall`` (0/1 per event component: which crossings are
    monitored) and outputs ``x_next, err_ratio, g_next, g_dot_next`` and
    ``first``: per component, the index ``j`` of the first sub-interval
    ``[j h / M, (j + 1) h / M]`` showing a monitored crossing, or ``M`` when
    there is none, plus, as its last entry, the minimum over components; and
    ``g_start``, the events at ``x``.
    """

    def __init__(self, rhs: ca.Function, events: ca.Function, name: str = "model"):
        nx = rhs.size1_in(0)
        npar = rhs.size1_in(1)
        ng = events.size1_out(0)
        x = ca.SX.sym("x", nx)
        p = ca.SX.sym("p", npar)
        h = ca.SX.sym("h")
        tol = ca.SX.sym("tol", 2)
        rise = ca.SX.sym("rise", ng)
        fall = ca.SX.sym("fall", ng)
        x_new, e5, e3, f_new, at = dop853_step(rhs, x, p, h, continuous=True)
        scale = tol[1] + tol[0] * ca.fmax(ca.fabs(x), ca.fabs(x_new))
        e5n = ca.sumsqr(e5 / scale)
        e3n = ca.sumsqr(e3 / scale)
        # Hairer's combined 5th/3rd-order estimate, as a ratio to the tolerance.
        err = ca.fabs(h) * e5n / ca.sqrt((e5n + 0.01 * e3n) * nx + 1e-300)
        g_new = events(x_new, p)
        # Monitored functions at the step's start, interior points and end.
        gs = [events(x, p)] + [events(at(j / _M), p) for j in range(1, _M)] + [g_new]
        first = ca.SX.ones(ng) * _M
        for j in reversed(range(_M)):  # reversed: the earliest crossing is written last
            a, b = gs[j], gs[j + 1]
            hit = ca.logic_or(
                rise * ca.logic_and(a < 0, b >= 0) > 0, fall * ca.logic_and(a > 0, b <= 0) > 0
            )
            first = ca.if_else(hit, j, first)
        earliest = first[0]
        for c in range(1, ng):
            earliest = ca.fmin(earliest, first[c])
        # Time derivative of the events along the flow, for Newton event location.
        xe = ca.SX.sym("xe", nx)
        gdot = ca.substitute(ca.jtimes(events(xe, p), xe, rhs(xe, p)), xe, x_new)
        self.step_function = ca.Function(
            f"{name}_dop853_step",
            [x, p, h, tol, rise, fall],
            [x_new, err, g_new, gdot, ca.vertcat(first, earliest), gs[0]],
            ["x", "p", "h", "tol", "rise", "fall"],
            ["x_next", "err_ratio", "g_next", "g_dot_next", "first", "g_start"],
        )
        self.event_function = events
        self.rhs_function = rhs
        self.nx = nx
        self.ng = ng
        self._step = FastCall(compile_function(self.step_function))
        self._g = FastCall(events)
        self._specs: dict = {}  # event list -> (components, rise mask, fall mask)
        #: ``"c"``: unrecorded phases run in the compiled C driver (slipoc.sim.cdriver, the
        #: same loop, identical results, one call per phase) when a compiler is available;
        #: ``"python"``: this module's loop. ``SLIPOC_SIM_BACKEND=python`` sets the default.
        self.backend = "python" if os.environ.get("SLIPOC_SIM_BACKEND") == "python" else "c"
        self._driver: object = None  # built on first use; False when unavailable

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

    def _events_after(self, x, delta: float) -> np.ndarray:
        """Events at the end of a partial step of length ``delta`` (p set by the caller)."""
        fc = self._step
        fc.inputs[0][:] = x
        fc.inputs[2][0] = delta
        fc.call_inplace()
        return fc.outputs[2].copy()

    def integrate(
        self,
        x0,
        p,
        t0: float,
        t_max: float,
        events,
        *,
        h0: float,
        h_max: float,
        rtol: float = 1e-10,
        atol: float = 1e-12,
        record: bool = False,
        max_steps: int = 100_000,
        keep_steps: bool = False,
    ) -> PhaseOutcome:
        """Integrate from ``(t0, x0)`` until the first of ``events`` or ``t_max``.

        ``events`` is a sequence of ``(component, direction)`` pairs; a
        component may appear once. See the module docstring for what is
        guaranteed to be found. ``record`` keeps the accepted steps for dense
        output (this loop); ``keep_steps`` keeps them for the sensitivities
        (:mod:`slipoc.sim.variational`), through the C driver when it is available.
        """
        if not record and self.backend == "c":
            if self._driver is None:
                from .cdriver import compiled_phase

                self._driver = compiled_phase(self.step_function, self.nx, self.ng) or False
            if self._driver:
                out = self._driver.integrate(  # type: ignore[attr-defined]
                    x0, p, t0, t_max, events, h0=h0, h_max=h_max, rtol=rtol, atol=atol,
                    max_steps=max_steps, keep_steps=keep_steps,
                )  # fmt: skip
                if out is not None:  # (None: more steps than the driver records)
                    return out
        record = record or keep_steps
        fc = self._step
        xin, pin, hin, tin, rin, fin = fc.inputs
        xout, errout, gout, _, firstout, g0out = fc.outputs
        pin[:] = p
        tin[0] = rtol
        tin[1] = atol
        key = tuple(events)
        spec = self._specs.get(key)
        if spec is None:
            spec = self._specs[key] = event_spec(events, self.ng)
        comps, rin[:], fin[:] = spec
        x = np.array(x0, dtype=float)
        t = float(t0)
        h = min(float(h0), h_max)
        n_acc = n_rej = 0
        steps: list[tuple[float, np.ndarray, float]] | None = [] if record else None
        trig = fc.call_inplace
        none = float(_M)
        while True:
            last = False
            if t + h >= t_max:
                h = t_max - t
                last = True
            if h <= 1e-15 * max(1.0, abs(t)):
                return PhaseOutcome(
                    t,
                    x,
                    None,
                    n_acc,
                    n_rej,
                    failed=not last,
                    steps=steps or [],
                    failure="" if last else "step size underflow",
                )
            xin[:] = x
            hin[0] = h
            trig()
            e = errout[0]
            if not e <= 1.0:  # also catches NaN
                n_rej += 1
                if e != e or e == np.inf:
                    h *= 0.25
                else:
                    h *= max(0.2, 0.9 * e**_ORDER_EXP)
                if n_rej > max_steps:
                    return PhaseOutcome(
                        t,
                        x,
                        None,
                        n_acc,
                        n_rej,
                        failed=True,
                        steps=steps or [],
                        failure=f"more than {max_steps} rejected steps "
                        "(a non-finite or stiff right-hand side)",
                    )
                continue
            n_acc += 1
            if firstout[-1] < none:
                hit = self._first_event(x, p, h, comps, firstout.copy(), g0out.copy(), gout.copy())
                if hit is not None:
                    k, delta, x_ev, ties = hit
                    if steps is not None:  # (record)
                        steps.append((t, x.copy(), delta))
                    return PhaseOutcome(
                        t + delta, x_ev, k, n_acc, n_rej, steps=steps or [], ties=ties
                    )
                # An unconfirmed crossing (below the continuous extension's error):
                # the step stands; restore the buffers the search overwrote.
                xin[:] = x
                hin[0] = h
                trig()
            if steps is not None:  # (record)
                steps.append((t, x.copy(), h))
            x[:] = xout
            t += h
            # A non-finite state gives a NaN error ratio, so it is rejected above.
            if last or n_acc >= max_steps:
                return PhaseOutcome(
                    t,
                    x,
                    None,
                    n_acc,
                    n_rej,
                    failed=not last,
                    steps=steps or [],
                    failure=""
                    if last
                    else f"step limit ({max_steps} steps) "
                    "reached: the dynamics are too stiff for the explicit "
                    "integrator",
                )
            h = min(h_max, h * min(5.0, max(0.2, 0.9 * max(e, 1e-30) ** _ORDER_EXP)))

    def _first_event(self, x, p, h, comps, first, g0, g_end):
        """Earliest monitored crossing in the accepted step from ``x`` of length ``h``.

        ``first`` is the step Function's ``first`` output, ``g0`` and ``g_end``
        the events at the step's start and end. Returns ``(position in comps,
        delta, state)``, or None when exact partial steps confirm no crossing.
        """
        j = int(first[-1])
        lo_t, hi_t = j * h / _M, (j + 1) * h / _M
        g_lo_all = g0 if j == 0 else self._events_after(x, lo_t)
        g_hi_all = g_end if j + 1 == _M else self._events_after(x, hi_t)
        best = None
        for k, (c, d) in enumerate(comps):
            if int(first[c]) != j:
                continue
            a, b = g_lo_all[c], g_hi_all[c]
            if _crosses(a, b, d):
                bracket = (lo_t, hi_t, a, b)
            elif _crosses(g0[c], b, d):  # the interior sample was off by its error
                bracket = (0.0, hi_t, g0[c], b)
            elif _crosses(a, g_end[c], d):
                bracket = (lo_t, h, a, g_end[c])
            else:
                continue
            hit = self._locate(x, p, *bracket, comp=c)
            if best is None or hit[0] < best[0]:
                best = (*hit, k)
        if best is None:
            return None
        delta, g_ev, x_ev, k = best
        # The located event state is checked for every other monitored crossing:
        # one that happened before it (between sample points) is located and wins.
        # A tie (two components crossing at the same instant, e.g. force and length
        # at liftoff with b = 0) locates at the same delta and keeps the first.
        ties: list = []
        for _ in range(len(comps)):
            earlier, ties = None, []
            for kk, (c, d) in enumerate(comps):
                if kk != k and _crosses(g0[c], g_ev[c], d):
                    hit = self._locate(x, p, 0.0, delta, g0[c], g_ev[c], comp=c)
                    if not hit[0] < delta * (1.0 - 1e-12):
                        ties.append(kk)  # the same instant: reported beside the event
                    elif earlier is None or hit[0] < earlier[0]:
                        earlier = (*hit, kk)
            if earlier is None:
                break
            delta, g_ev, x_ev, k = earlier
        return k, delta, x_ev, tuple(ties)

    def _locate(self, x, p, lo, hi, g_a, g_b, *, comp):
        """Partial-step length in ``[lo, hi]`` at which event ``comp`` crosses zero.

        Returns ``(delta, g, x_delta)``: the events and the state at the end of
        the partial step of length ``delta``. Safeguarded Newton on ``delta``:
        the slope is ``dg/dt`` along the flow at the partial step's end (it
        differs from d/d(delta) of the discrete solution only at the method's
        order), the bracket ``[lo, hi]`` keeps every iterate honest, and a
        bisection replaces any step leaving it. Typically three partial steps
        reach round-off; the last evaluated ``delta`` is returned, within
        ~4e-16 s of the converged one, so that the state is exactly its own.
        """
        fc = self._step
        xin, pin, hin = fc.inputs[:3]
        pin[:] = p
        xout, gout, gdout = fc.outputs[0], fc.outputs[2], fc.outputs[3]
        if g_b == 0.0 or g_a == 0.0:
            delta = hi if g_b == 0.0 else lo
            xin[:] = x
            hin[0] = delta
            fc.call_inplace()
            return delta, gout.copy(), xout.copy()
        g_lo = g_a
        delta = lo + (hi - lo) * g_a / (g_a - g_b)  # secant guess
        tol = 4e-16 * max(1.0, hi) + 1e-17
        for _ in range(60):
            xin[:] = x
            hin[0] = delta
            fc.call_inplace()
            g, gd = gout[comp], gdout[comp]
            if g == 0.0:
                break
            if (g < 0.0) == (g_lo < 0.0):
                lo, g_lo = delta, g
            else:
                hi = delta
            new = delta - g / gd if gd != 0.0 else 0.5 * (lo + hi)
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            if abs(new - delta) <= tol or hi - lo <= tol:
                break
            delta = new
        return delta, gout.copy(), xout.copy()

    def dense(self, outcome: PhaseOutcome, p, dt: float | DenseSampler):
        """Evenly spaced samples of a recorded phase: ``(times, states)``.

        At least two samples (the phase's ends), spacing at most ``dt`` [s]; an
        unrecorded phase gives empty arrays. ``dt`` is a spacing (the phase gets
        its own :class:`DenseSampler`) or the sampler of the whole trajectory;
        :class:`DenseSamplingError` when the budget would be exceeded.
        """
        if not outcome.steps:
            return np.empty(0), np.empty((0, self.nx))
        sampler = dt if isinstance(dt, DenseSampler) else DenseSampler(dt)
        times = sampler.times(outcome.steps[0][0], outcome.t)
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
