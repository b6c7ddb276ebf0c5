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
and, instead of Brent, ``n_refine`` golden-section steps on the bracket (a fixed
count, so the graph has no loop; each keeps the best point seen). An inadmissible
angle costs :data:`INADMISSIBLE` and skips its QP (a short-circuit ``if_else``).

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

import casadi as ca
import numpy as np

from ..models import actuated as M
from ..ocp.flat_qp import StanceQP
from ..ocp.flat_qp_function import flat_qp_function
from .deadbeat_function import STATUS_CODES

__all__ = ["INADMISSIBLE", "flight_function"]

#: The cost of an inadmissible angle inside the graph (the Python path's inf).
INADMISSIBLE = 1.0e30
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def _value_function(
    qp: StanceQP, w_max: float, w_weight: float, strike_check: bool, n_strike: int
) -> ca.Function:
    """``(xf, theta_f, params, target) -> (J, w, T_F)``, J = INADMISSIBLE where inadmissible."""
    xf, th, p, tg = ca.MX.sym("xf", 5), ca.MX.sym("theta_f"), ca.MX.sym("p", 4), ca.MX.sym("t", 4)
    l0, g = p[2], p[3]
    z0, zd0, th0 = xf[2], xf[3], xf[4]
    rad = zd0**2 - 2.0 * g * (l0 * ca.sin(th) - z0)
    T = (zd0 + ca.sqrt(ca.fmax(rad, 0.0))) / g
    real = ca.logic_and(rad >= 0.0, T > 0.0)
    Ts = ca.if_else(real, T, 1.0)  # a harmless horizon where the angle is unreachable
    w = (th - th0) / Ts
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
    stance = flat_qp_function(qp, STATUS_CODES)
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


def flight_function(
    qp: StanceQP,
    *,
    w_max: float = 2 * math.pi,
    w_weight: float = 0.0,
    n_grid: int = 10,
    n_refine: int = 12,
    strike_check: bool = True,
    n_strike: int = 64,
) -> ca.Function:
    """Chen 2020 (18)-(19) as a Function (module docstring); the arguments as
    :class:`~slipoc.control.flight.FlightPlanner`'s, with ``n_refine`` golden-section
    steps [each one stance QP] in place of its bounded Brent search."""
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
    best_v, best_t, i_best = vals[0], thetas[0], ca.MX(0)
    for j in range(1, n_grid):
        better = vals[j] < best_v
        best_v = ca.if_else(better, vals[j], best_v)
        best_t = ca.if_else(better, thetas[j], best_t)
        i_best = ca.if_else(better, j, i_best)
    step = (hi - lo) / (n_grid - 1)
    a = ca.fmax(lo, best_t - step)
    b = ca.fmin(hi, best_t + step)
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = value(xf, c, p, tg)[0], value(xf, d, p, tg)[0]
    for _ in range(n_refine - 2):
        for th_k, f_k in ((c, fc), (d, fd)):
            better = f_k < best_v
            best_v = ca.if_else(better, f_k, best_v)
            best_t = ca.if_else(better, th_k, best_t)
        left = fc <= fd  # the minimum is in [a, d]
        a, b = ca.if_else(left, a, c), ca.if_else(left, d, b)
        c_new = ca.if_else(left, b - _GOLDEN * (b - a), d)
        d_new = ca.if_else(left, c, a + _GOLDEN * (b - a))
        probe = ca.if_else(left, c_new, d_new)  # the one new point of this step
        f_new = value(xf, probe, p, tg)[0]
        fc, fd = ca.if_else(left, f_new, fd), ca.if_else(left, fc, f_new)
        c, d = c_new, d_new
    for th_k, f_k in ((c, fc), (d, fd)):
        better = f_k < best_v
        best_v = ca.if_else(better, f_k, best_v)
        best_t = ca.if_else(better, th_k, best_t)
    J, w, T = value(xf, best_t, p, tg)
    found = ca.logic_and(reach, best_v < INADMISSIBLE)
    status = ca.if_else(found, STATUS_CODES["ok"], STATUS_CODES["infeasible"])
    # no admissible angle: w, T_F and the value are 0, not the inadmissible cost or NaN
    w, T, best_v = (ca.if_else(found, v, 0.0) for v in (w, T, best_v))
    solve = ca.Function(
        "flight_search",
        [xf, p, tg],
        [ca.vertcat(best_t, w, T, best_v, status, n_grid + n_refine)],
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
