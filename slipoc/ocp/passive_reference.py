"""The passive-SLIP reference of the stance QP, Chen 2020 (11): integrated or closed form.

Chen 2020 tracks, from the current stance state, the trajectory the *passive*
SLIP (u = 0) would follow, and takes its stance time T_S as the QP's horizon
(Chen 2020 s.III-A: "the passive SLIP response ... directly returns an
associated stance time"). The reference is needed only at the quadrature
nodes ``t_k = T s_k`` of the QP (normalised nodes ``s_k`` in [0, 1]), as
flat outputs (the foot-to-mass vector) and their first two derivatives.

Two sources:

``"integrate"``
    the exact passive stance of :mod:`slipoc.models.actuated` with u = 0
    (DOP853 at rtol 1e-10 through scipy, right-hand side and take-off residual
    from the model's casadi Functions), liftoff at the first zero of the
    vertical ground force with the mass rising (with u = 0 the axial force and
    the vertical force vanish together, at l = l0). Milliseconds per call.
``"closed_form"``
    the analytic stance map of the maps issue
    (:mod:`slipoc.maps.running_stance`): the radial oscillator(s) r(t) and the
    angle theta(t) of Geyer et al. 2005 (``closed_form_method="geyer"``) or our
    gravity-corrected variant (``"improved"``), compression and decompression
    segments, liftoff at r = l0. From a state already decompressing (rdot >= 0,
    a re-plan after the bottom) a single decompression segment starts at the
    state itself. The accelerations are those of the passive spring at the
    reference position, ``k (l0 - r) e_r / m - g``, so the reference is
    dynamically consistent pointwise. One casadi Function evaluation, a few
    microseconds; benchmarks/flat_qp.py measures its accuracy against
    ``"integrate"``. Its stance time is 0.6-7 % longer than the exact one
    (median 4 %, Geyer's map) on Chen 2020's touchdown states.
``"fixed_step"``
    the exact passive stance of Chen 2020 (1) with u = 0, integrated inside the
    graph by a fixed number of RK4 steps over ``[0, T]``; the stance time T is
    found by Newton on ``l(T) = l0`` (``T <- T - (l(T) - l0) / ldot(T)``, a few
    iterations) started from the closed form's T, and the nodes are the cubic
    Hermite interpolants of the RK4 grid (their grid interval is fixed by
    ``s``, so the graph has no branch). One casadi Function evaluation, tens of
    microseconds; its stance time agrees with ``"integrate"`` to better than
    0.01 % on Chen 2020's states (tests/test_closed_loop_reference.py) where the
    closed form is off by up to 7 %.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from ..codegen import FastCall
from ..models import actuated as M

__all__ = ["PassiveReference", "ReferenceBuilder", "REFERENCE_METHODS"]

REFERENCE_METHODS = ("closed_form", "integrate", "fixed_step")


@dataclass
class PassiveReference:
    """The passive reference at the nodes ``t = T s`` (flat outputs, foot at the origin).

    ``status`` is ``"ok"`` or ``"no_liftoff"`` (the passive leg never returns
    to its rest length, e.g. the mass reaches the ground: the QP has no
    horizon); ``T`` the passive stance time from the given state [s] (the leg
    force's return to zero); ``rising`` whether the mass rises there (if not,
    the passive leg would not take off on Chen 2020's S_TO, but T is still the
    horizon and the QP imposes the take-off conditions itself); ``y, ydot,
    yddot`` arrays ``(len(s), 2)`` [m, m/s, m/s^2]; ``end`` the flat state
    ``(y1, y2, y1dot, y2dot)`` at T.
    """

    status: str
    method: str
    T: float
    s: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    yddot: np.ndarray
    end: np.ndarray
    wall_time: float = 0.0
    rising: bool = True

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _polar_flat(r: ca.SX, th: ca.SX, rd: ca.SX, thd: ca.SX, p: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Flat outputs of a passive polar state (theta from the vertical, foot ahead +)."""
    m, k, l0, g = p[0], p[1], p[2], p[3]
    s, c = ca.sin(th), ca.cos(th)
    y = ca.vertcat(-r * s, r * c)
    yd = ca.vertcat(-rd * s - r * thd * c, rd * c - r * thd * s)
    # u = 0: the spring force along the leg, k (l0 - r) y / r, is the whole ground force.
    ydd = k * (l0 - r) / (m * r) * y - ca.vertcat(0, g)
    return y, yd, ydd


_CF_CACHE: dict[tuple[int, str], ca.Function] = {}


def closed_form_function(n_nodes: int, method: str = "geyer") -> ca.Function:
    """``(xs, p, s) -> (T, y, ydot, yddot, end, found)`` of the closed-form reference.

    ``xs`` is Chen 2020's stance state ``(theta_s, thetadot, l, ldot)``, ``p =
    (m, k, l0, g)``, ``s`` the ``n_nodes`` normalised nodes; outputs are
    ``2 x n_nodes`` matrices (rows y1, y2).
    """
    key = (n_nodes, method)
    if key in _CF_CACHE:
        return _CF_CACHE[key]
    from ..maps import running_stance as RS

    xs, p, s = ca.SX.sym("xs", 4), ca.SX.sym("p", 4), ca.SX.sym("s", n_nodes)
    m, k, l0, g = p[0], p[1], p[2], p[3]
    th, thd, r, rd = M.theta_to_slipoc(xs[0]), xs[1], xs[2], xs[3]
    prun = ca.vertcat(m, k, l0, 0, g, l0, 0.05 * l0)
    # Compressing: the maps issue's two-segment stance from this state.
    out = RS.stance(ca.vertcat(r, th, rd, thd), prun, k, method)
    c1, c2 = out["segments"]
    t_b, T_c = out["t_b"], out["t_lo"]
    # Decompressing already: one segment from here to r = l0 (first root after t = 0).
    seg = RS._Segment(r, rd, th, m * r**2 * thd, m, k, l0, 0, g)
    T_d = RS._liftoff_seed(seg, k, 0, l0, l0, 0)[1]
    comp = rd < 0
    T = ca.if_else(comp, T_c, T_d)
    cols: dict[str, list[ca.SX]] = {"y": [], "yd": [], "ydd": []}

    def state(sg: RS._Segment, t: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        rr = sg.osc.r(t)
        return rr, sg.theta(t), sg.osc.rdot(t), sg.thetadot(rr)

    for i in range(n_nodes):
        t = T * s[i]
        a = state(c1, t)
        b = state(c2, t - t_b)
        d = state(seg, t)
        first = t < t_b
        pol = [ca.if_else(comp, ca.if_else(first, a[j], b[j]), d[j]) for j in range(4)]
        y, yd, ydd = _polar_flat(pol[0], pol[1], pol[2], pol[3], p)
        cols["y"].append(y)
        cols["yd"].append(yd)
        cols["ydd"].append(ydd)
    e1, e2 = state(c2, T_c - t_b), state(seg, T_d)
    end_pol = [ca.if_else(comp, e1[j], e2[j]) for j in range(4)]
    ye, yde, _ = _polar_flat(end_pol[0], end_pol[1], end_pol[2], end_pol[3], p)
    found = ca.logic_and(T == T, T < 1e5)
    f = ca.Function(
        f"passive_reference_cf_{method}_{n_nodes}",
        [xs, p, s],
        [
            T,
            ca.horzcat(*cols["y"]),
            ca.horzcat(*cols["yd"]),
            ca.horzcat(*cols["ydd"]),
            ca.vertcat(ye, yde),
            found,
        ],
        ["xs", "p", "s"],
        ["T", "y", "ydot", "yddot", "end", "found"],
    )
    _CF_CACHE[key] = f
    return f


_FS_CACHE: dict[tuple[tuple[float, ...], str, int, int], ca.Function] = {}
#: RK4 steps over the stance and Newton iterations of the fixed-step reference.
FIXED_STEPS, NEWTON_ITERATIONS = 16, 3


def fixed_step_function(
    s_nodes: npt.ArrayLike,
    method: str = "geyer",
    steps: int = FIXED_STEPS,
    newton: int = NEWTON_ITERATIONS,
) -> ca.Function:
    """``(xs, p) -> (T, y, ydot, yddot, end, found)``: the passive stance by fixed-step RK4.

    Chen 2020 (1) with u = 0 (:func:`slipoc.models.actuated.stance_drift`) from
    ``xs = (theta_s, thetadot, l, ldot)``, ``p = (m, k, l0, g)``, over ``steps``
    RK4 steps of ``T / steps``; T by ``newton`` Newton iterations on
    ``l(T) = l0`` from the closed form's (``method``) T. ``s_nodes`` (numbers in
    [0, 1]) are part of the graph: node ``t = T s`` lies in RK4 interval
    ``floor(s steps)`` whatever T is, and is the cubic Hermite interpolant there
    (state and drift at both ends). ``found``: the closed form found a liftoff,
    Newton converged (|l(T) - l0| < 1e-9 l0), T > 0, the leg extends at T and
    the mass stays above the ground along the grid.
    """
    s_nodes = np.asarray(s_nodes, float).ravel()
    key = (tuple(s_nodes.tolist()), method, steps, newton)
    if key in _FS_CACHE:
        return _FS_CACHE[key]
    n = s_nodes.size
    cf = closed_form_function(n, method)
    xs, p = ca.SX.sym("xs", 4), ca.SX.sym("p", 4)
    l0 = p[2]

    def drift(x: ca.SX) -> ca.SX:
        return M.stance_drift(x, p)

    def grid(T: ca.SX) -> tuple[list[ca.SX], list[ca.SX], ca.SX]:
        h = T / steps
        X, F = [xs], [drift(xs)]
        for _ in range(steps):
            x = X[-1]
            k1 = F[-1]
            k2 = drift(x + h / 2 * k1)
            k3 = drift(x + h / 2 * k2)
            k4 = drift(x + h * k3)
            X.append(x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            F.append(drift(X[-1]))
        return X, F, h

    T0, _, _, _, _, cf_found = cf(xs, p, ca.DM(s_nodes))
    T = T0
    for _ in range(newton):
        X, _, _ = grid(T)
        T = T - (X[-1][2] - l0) / X[-1][3]
    X, F, h = grid(T)
    zero = ca.SX.zeros(2)
    cols: dict[str, list[ca.SX]] = {"y": [], "yd": [], "ydd": []}
    for sk in s_nodes:
        u = float(sk) * steps
        j = min(int(math.floor(u)), steps - 1)
        tau = u - j
        h00, h10 = 2 * tau**3 - 3 * tau**2 + 1, tau**3 - 2 * tau**2 + tau
        h01, h11 = -2 * tau**3 + 3 * tau**2, tau**3 - tau**2
        x = h00 * X[j] + h10 * h * F[j] + h01 * X[j + 1] + h11 * h * F[j + 1]
        y, yd, ydd = M.flat_from_state(x, zero, p)
        cols["y"].append(y)
        cols["yd"].append(yd)
        cols["ydd"].append(ydd)
    ye, yde, _ = M.flat_from_state(X[-1], zero, p)
    height = ca.mmin(ca.vertcat(*(x[2] * ca.sin(x[0]) for x in X)))
    found = ca.logic_and(
        ca.logic_and(cf_found, T > 1e-6),
        ca.logic_and(ca.logic_and(ca.fabs(X[-1][2] - l0) < 1e-9 * l0, X[-1][3] > 0), height > 0),
    )
    f = ca.Function(
        f"passive_reference_fs_{method}_{n}_{len(_FS_CACHE)}",
        [xs, p],
        [
            T,
            ca.horzcat(*cols["y"]),
            ca.horzcat(*cols["yd"]),
            ca.horzcat(*cols["ydd"]),
            ca.vertcat(ye, yde),
            found,
        ],
        ["xs", "p"],
        ["T", "y", "ydot", "yddot", "end", "found"],
    )
    _FS_CACHE[key] = f
    return f


class ReferenceBuilder:
    """Passive references at fixed normalised nodes, for one leg.

    Parameters
    ----------
    params : sequence
        ``(m, k, l0, g)``.
    s : array
        Normalised nodes in [0, 1] (the QP's quadrature and collocation nodes).
    method : {"closed_form", "integrate", "fixed_step"}
    closed_form_method : {"geyer", "improved"}
        The analytic stance map behind ``"closed_form"`` (and the first guess of
        the stance time of ``"fixed_step"``).

    Examples
    --------
    >>> import numpy as np
    >>> rb = ReferenceBuilder((80.0, 11000.0, 1.0, 9.81), np.linspace(0, 1, 5))
    >>> ref = rb(np.array([np.pi / 2 + 0.523, -3.031, 1.0, -3.752]))
    >>> ref.status, round(ref.T, 3)   # Geyer's map; the exact passive stance lasts 0.239 s
    ('ok', 0.247)
    """

    def __init__(
        self,
        params: Sequence[float] | np.ndarray,
        s: npt.ArrayLike,
        method: str = "closed_form",
        closed_form_method: str = "geyer",
        rtol: float = 1e-10,
    ) -> None:
        self.p = np.asarray(params, float)
        self.s = np.asarray(s, float)
        self.method, self.cf_method, self.rtol = method, closed_form_method, rtol
        if method == "closed_form":
            self._fc = FastCall(closed_form_function(self.s.size, closed_form_method))
        elif method == "fixed_step":
            self._fs = FastCall(fixed_step_function(self.s, closed_form_method))
        else:
            f = M.functions()
            self._rhs = FastCall(f["stance_rhs"])
            self._to = FastCall(f["takeoff"])
            self._flat = FastCall(f["flat_from_state"])

    def __call__(self, xs: npt.ArrayLike) -> PassiveReference:
        """The passive reference from the stance state ``xs = (theta_s, thetadot, l, ldot)``."""
        t0 = time.perf_counter()
        xs = np.asarray(xs, float)
        if self.method in ("closed_form", "fixed_step"):
            if self.method == "closed_form":
                Ts, y, yd, ydd, end, found = self._fc(xs, self.p, self.s)
            else:
                Ts, y, yd, ydd, end, found = self._fs(xs, self.p)
            T = float(Ts[0])
            ok = bool(found[0]) and T > 1e-6 and math.isfinite(T)
            n = self.s.size
            ref = PassiveReference(
                "ok" if ok else "no_liftoff",
                self.method,
                T,
                self.s,
                y.reshape(n, 2).copy(),
                yd.reshape(n, 2).copy(),
                ydd.reshape(n, 2).copy(),
                end.copy(),
                rising=bool(end[3] > 0),
            )
        else:
            ref = self._integrate(xs)
        ref.wall_time = time.perf_counter() - t0
        return ref

    def _integrate(self, xs: np.ndarray) -> PassiveReference:
        from scipy.integrate import solve_ivp

        p, zero = self.p, np.zeros(2)

        def rhs(_: float, x: np.ndarray) -> np.ndarray:
            return self._rhs(x, zero, p)[0].copy()

        def liftoff(
            _: float, x: np.ndarray
        ) -> float:  # the leg force returns to zero (u = 0: l = l0), rising or not
            return float(self._to(x, zero, p)[0][0])

        # solve_ivp's event protocol: attributes on the function (mypy cannot type them).
        liftoff.terminal, liftoff.direction = True, -1.0  # type: ignore[attr-defined]

        def ground(_: float, x: np.ndarray) -> float:
            return x[2] * math.sin(x[0])

        ground.terminal, ground.direction = True, -1.0  # type: ignore[attr-defined]

        n = self.s.size
        nan = np.full((n, 2), np.nan)
        T_max = 20.0 * math.pi * math.sqrt(p[0] / p[1])
        sol = solve_ivp(
            rhs,
            (0.0, T_max),
            xs,
            method="DOP853",
            rtol=self.rtol,
            atol=self.rtol * 1e-2,
            events=(liftoff, ground),
            dense_output=True,
        )
        ev = sol.t_events[0]
        # The vertical force of a state just touching down is zero too: skip t ~ 0.
        ev = ev[ev > 1e-9]
        if ev.size == 0 or sol.t_events[1].size:
            return PassiveReference(
                "no_liftoff", "integrate", math.nan, self.s, nan, nan, nan, np.full(4, np.nan)
            )
        T = float(ev[0])
        xe = sol.sol(T)
        rising = float(self._to(xe, zero, p)[1][0]) > 0.0
        X = sol.sol(T * self.s)
        y, yd, ydd = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
        for i in range(n):
            a, b, c = self._flat(X[:, i], zero, p)
            y[i], yd[i], ydd[i] = a, b, c
        a, b, _ = self._flat(xe, zero, p)
        return PassiveReference(
            "ok", "integrate", T, self.s, y, yd, ydd, np.concatenate([a, b]), rising=rising
        )
