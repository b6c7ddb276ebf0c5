"""The flight touchdown-angle optimisation of Chen 2020 (18)-(19) as one casadi Function.

:class:`~slipoc.control.flight.FlightPlanner` minimises, over the touchdown angle
``theta_f`` (Chen 2020's ``theta_s`` at touchdown, from the horizontal),

    J(theta_f) = w_weight w^2 T_F + V_S(Gamma_fs(Xi(theta_f)))

with a Python scan of ``n_grid`` admissible angles and scipy's bounded Brent search on
the best one's bracket, each evaluation a stance QP solved by clarabel. Here the same
search is an expression graph that generates allocation-free C: the same admissible
interval and scan, every evaluation of ``V_S`` the stance re-plan graph of
:func:`slipoc.ocp.flat_qp_function.flat_qp_function` (its ``objective`` output), the
same admissibility tests (a real ``T_F``, the swing bound ``|w| <= w_max``, no early
strike of the swinging foot on 64 interior points, a downward crossing at ``T_F``),
and the same bounded Brent search on the best scanned angle's bracket (scipy's
algorithm transcribed, at most ``max_refine`` evaluations, stopping at ``xatol``: a
converged search evaluates no further QP). An inadmissible angle costs
:data:`INADMISSIBLE` and skips its QP (a short-circuit ``if_else``).

``(xf, params, target) -> (theta_f, w, T_F, value, status, evaluations)``: ``xf``
Chen 2020's flight state ``(y, ydot, z, zdot, theta_s)`` [m, m/s, m, m/s, rad],
``params`` ``(m, k, l0, g)``, ``target`` the take-off flat state of the stance QP;
``status`` a code of :data:`slipoc.control.deadbeat_function.STATUS_CODES`: ``ok``,
``infeasible`` (no admissible angle, or the QP fails at every one; then ``w``, ``T_F``
and ``value`` are 0 and ``theta_f`` the scan's last best angle) or ``bad_input``
(a non-finite input, a non-positive parameter: screened before anything runs, every
other output 0).
"""

from __future__ import annotations

import math
from typing import TypeVar

import casadi as ca
import numpy as np

from ..models import actuated as M
from ..ocp.flat_qp import StanceQP
from ..ocp.flat_qp_function import flat_qp_function
from ..ocp.qp_ipm import bounded_loop
from .brent_graph import CORE, GOLDEN, brent_converged, brent_initial, brent_step
from .deadbeat_function import STATUS_CODES

__all__ = ["INADMISSIBLE", "flight_function"]

#: The cost of an inadmissible angle inside the graph (the Python path's inf).
INADMISSIBLE = 1.0e30
_Sym = TypeVar("_Sym", ca.SX, ca.MX)


def _value_function(
    qp: StanceQP, w_max: float, w_weight: float, strike_check: bool, n_strike: int
) -> ca.Function:
    """``(xf, theta_f, params, target) -> (J, w, T_F)``, J = INADMISSIBLE where inadmissible."""
    xf, th, p, tg = ca.MX.sym("xf", 5), ca.MX.sym("theta_f"), ca.MX.sym("p", 4), ca.MX.sym("t", 4)
    l0, g = p[2], p[3]
    z0, zd0, th0 = xf[2], xf[3], xf[4]
    T, w, real = _flight_time(xf, th, p)
    Ts = ca.if_else(real, T, 1.0)  # a harmless horizon where the angle is unreachable
    ok = ca.logic_and(real, ca.fabs(w) <= w_max * (1 + 1e-12))
    if strike_check:
        # The swing foot's height on interior points, as control.flight.early_strike.
        t = Ts * ca.DM(np.linspace(0.0, 1.0, n_strike + 1)[1:-1])
        h = z0 + zd0 * t - 0.5 * g * t**2 - l0 * ca.sin(th0 + w * t)
        zd = zd0 - g * t
        h_prev = ca.vertcat(z0 - l0 * ca.sin(th0), h[:-1])
        down = ca.logic_and(ca.logic_and(h_prev > 0.0, h <= 0.0), zd < 0.0)
        late = ca.logic_and(
            ca.logic_and(ca.logic_and(h <= 0.0, zd < 0.0), h_prev <= 0.0), t > 0.5 * Ts
        )
        struck = ca.mmax(ca.fmax(down, late)) > 0.5
        dh = (zd0 - g * Ts) - l0 * ca.cos(th0 + w * Ts) * w
        ok = ca.logic_and(ok, ca.logic_and(ca.logic_not(struck), dh < 0.0))
    # No interior-point retry: most scanned touchdowns' QPs are infeasible (their cost is
    # INADMISSIBLE), and the retry would solve each of them twice.
    stance = flat_qp_function(qp, STATUS_CODES, fallback=False)
    xs_, p_, tg_ = ca.MX.sym("xs", 4), ca.MX.sym("p", 4), ca.MX.sym("t", 4)
    qp_out = stance(xs_, ca.DM.zeros(2), p_, tg_)
    qp_value = ca.Function(
        "flight_stance_value",
        [xs_, p_, tg_],
        [ca.if_else(qp_out[2] == STATUS_CODES["ok"], qp_out[4], INADMISSIBLE)],
    )
    skip = ca.Function(
        "flight_stance_skipped", [xs_, p_, tg_], [ca.MX(INADMISSIBLE)]
    )  # no QP where the angle is inadmissible
    guarded = ca.Function.if_else("flight_stance_guarded", qp_value, skip)
    z_td = l0 * ca.sin(th)
    zd_td = -ca.sqrt(ca.fmax(zd0**2 - 2.0 * g * (z_td - z0), 0.0))
    x_td = ca.vertcat(xf[0] + xf[1] * Ts, xf[1], z_td, zd_td, th)
    foot = x_td[0] - l0 * ca.cos(th)
    xs = M.functions()["to_stance"](x_td, foot)
    v_s = guarded(ok, xs, p, tg)
    J = ca.if_else(v_s >= INADMISSIBLE, INADMISSIBLE, w_weight * w * w * Ts + v_s)
    return ca.Function("flight_value", [xf, th, p, tg], [J, w, ca.if_else(real, T, np.nan)])


def _flight_time(xf: _Sym, th: _Sym, p: _Sym) -> tuple[_Sym, _Sym, _Sym]:
    """``(T_F, w, real)``: the flight time to touchdown at ``th`` and the swing speed (the
    ballistic closed form of Chen 2020 (18), one source for :func:`_value_function` and the
    search's result; ``w`` uses a unit horizon where the angle is unreachable)."""
    l0, g = p[2], p[3]
    z0, zd0, th0 = xf[2], xf[3], xf[4]
    rad = zd0**2 - 2.0 * g * (l0 * ca.sin(th) - z0)
    T = (zd0 + ca.sqrt(ca.fmax(rad, 0.0))) / g
    real = ca.logic_and(rad >= 0.0, T > 0.0)
    return T, (th - th0) / ca.if_else(real, T, 1.0), real


def _brent_function(value: ca.Function, xatol: float, max_refine: int) -> ca.Function:
    """scipy's bounded Brent search (``minimize_scalar(method="bounded")``, the Python
    planner's refinement; :mod:`slipoc.control.brent_graph`): ``(bracket, ctx) -> state``
    with ``ctx`` = ``(xf, params, target)``; the state is the search's
    :data:`~slipoc.control.brent_graph.CORE` entries, ``x`` the best point, then ``done``
    (scipy's stopping test, or ``max_refine`` evaluations). Each step is one stance QP,
    run in a :func:`~slipoc.ocp.qp_ipm.bounded_loop` so that a converged search
    evaluates no more."""

    def evaluate(u: ca.MX, c: ca.MX) -> tuple[ca.MX, None]:
        return value(c[0:5], u, c[5:9], c[9:13])[0], None

    def with_done(core: ca.MX) -> ca.MX:
        return ca.vertcat(
            core, ca.logic_or(brent_converged(xatol, core), core[CORE - 1] >= max_refine)
        )

    move = brent_step("flight_brent", evaluate, 13, xatol)
    st, ctx = ca.MX.sym("state", CORE + 1), ca.MX.sym("ctx", 13)
    step = ca.Function("flight_brent_step", [st, ctx], [with_done(move(st[0:CORE], ctx))])
    done = ca.Function("flight_brent_done", [st, ctx], [st[CORE]])
    loop = bounded_loop("flight_brent", step, done, max_refine - 1)  # the first is below
    bracket = ca.MX.sym("bracket", 2)
    a0, b0 = bracket[0], bracket[1]
    x0 = a0 + GOLDEN * (b0 - a0)
    init = with_done(brent_initial(a0, b0, x0, evaluate(x0, ctx)[0]))
    return ca.Function("flight_brent_search", [bracket, ctx], [loop(init, ctx)])


def flight_function(
    qp: StanceQP,
    *,
    w_max: float = 2 * math.pi,
    w_weight: float = 0.0,
    n_grid: int = 10,
    xatol: float = 2e-4,
    max_refine: int = 10,
    strike_check: bool = True,
    n_strike: int = 64,
) -> ca.Function:
    """Chen 2020 (18)-(19) as a Function (module docstring); the arguments as
    :class:`~slipoc.control.flight.FlightPlanner`'s, whose bounded Brent search [each
    evaluation one stance QP, at most ``max_refine``, to ``xatol`` rad] the graph
    transcribes."""
    value = _value_function(qp, w_max, w_weight, strike_check, n_strike)
    xf, p, tg = ca.MX.sym("xf", 5), ca.MX.sym("params", 4), ca.MX.sym("target", 4)
    l0, g = p[2], p[3]
    z_top = xf[2] + ca.fmax(xf[3], 0.0) ** 2 / (2.0 * g)
    s_max = z_top / l0
    lo0, hi = math.pi / 2 + 1e-3, math.pi - 1e-3
    lo = ca.if_else(s_max < 1.0, ca.fmax(lo0, ca.pi - ca.asin(ca.fmin(s_max, 1.0)) + 1e-9), lo0)
    reach = ca.logic_and(s_max > 0.0, lo < hi)
    thetas = [lo + (hi - lo) * j / (n_grid - 1) for j in range(n_grid)]
    vals = [value(xf, th, p, tg)[0] for th in thetas]
    best_v, best_t = vals[0], thetas[0]
    for j in range(1, n_grid):
        better = vals[j] < best_v  # the first of equal values, as numpy's argmin
        best_v = ca.if_else(better, vals[j], best_v)
        best_t = ca.if_else(better, thetas[j], best_t)
    step = (hi - lo) / (n_grid - 1)
    # the bracket of the best scanned angle (its neighbours), as the Python planner's
    a = ca.fmax(lo, best_t - step)
    b = ca.fmin(hi, best_t + step)
    # No admissible scanned angle: no search (the Python planner returns at once).
    search = _brent_function(value, xatol, max_refine)
    br, cx = ca.MX.sym("bracket", 2), ca.MX.sym("ctx", 13)
    none = ca.Function("flight_no_search", [br, cx], [ca.DM([0, 0, 0, INADMISSIBLE] + [0] * 8)])
    guarded = ca.Function.if_else("flight_search_guarded", search, none)
    brent = guarded(best_v < INADMISSIBLE, ca.vertcat(a, b), ca.vertcat(xf, p, tg))
    x_b, f_b, n_b = brent[2], brent[3], brent[10]
    improved = ca.logic_and(f_b < INADMISSIBLE, f_b < best_v)
    best_t = ca.if_else(improved, x_b, best_t)
    best_v = ca.if_else(improved, f_b, best_v)
    T, w, _ = _flight_time(xf, best_t, p)
    found = ca.logic_and(reach, best_v < INADMISSIBLE)
    status = ca.if_else(found, STATUS_CODES["ok"], STATUS_CODES["infeasible"])
    # no admissible angle: w, T_F and the value are 0, not the inadmissible cost or NaN
    w, T, best_v = (ca.if_else(found, v, 0.0) for v in (w, T, best_v))
    solve = ca.Function(
        "flight_search",
        [xf, p, tg],
        [ca.vertcat(best_t, w, T, best_v, status, n_grid + n_b)],
    )
    xs_, ps_, ts_ = (ca.MX.sym(n, k) for n, k in (("xf", 5), ("p", 4), ("t", 4)))
    bad = ca.Function(
        "flight_refuse", [xs_, ps_, ts_], [ca.vertcat(0, 0, 0, 0, STATUS_CODES["bad_input"], 0)]
    )
    sx = [ca.SX.sym(n, k) for n, k in (("xf", 5), ("p", 4), ("t", 4))]
    finite = ca.SX(1)
    for v in sx:
        for i in range(v.numel()):
            finite = ca.logic_and(finite, ca.fabs(v[i]) <= 1.0e300)
    ok_in = finite
    for i in range(4):
        ok_in = ca.logic_and(ok_in, sx[1][i] > 0)
    screen = ca.Function("flight_screen", sx, [ok_in])
    decide = ca.Function.if_else("flight_decide", solve, bad)
    out = decide(screen(xs_, ps_, ts_), xs_, ps_, ts_)
    return ca.Function(
        "actuated_flight_plan",
        [xs_, ps_, ts_],
        [out[0], out[1], out[2], out[3], out[4], out[5]],
        ["xf", "params", "target"],
        ["theta_f", "w", "T_F", "value", "status", "evaluations"],
    )
