"""Updated-Momentum (UM) double-stance map of the lossy bipedal SLIP, Shahbazi 2017 (12)-(38).

The double stance is solved on the AT-SLIP equivalent (:mod:`slipoc.maps.at_slip`)
in polar coordinates about the feet's midpoint (slipoc angle: from the
vertical, positive while the mass is behind the midpoint).

Radial motion, Shahbazi 2017 (17)-(21): with ``p`` conserved and ``1/r^3`` linearised
about ``r_rest`` (18) the radius obeys ``rddot + 2 xi wn rdot + wn^2 r = F``
(19), ``w = p/(m r_rest^2)``, ``wn^2 = k_a/m + 3 w^2``, ``xi = b_a/(2 m wn)``,
``F = -g + r_rest k_a/m + 4 r_rest w^2`` (Table A.3); its solution is
:class:`slipoc.maps.oscillator.Oscillator` (written in the ``A cos + B sin``
form, which needs no phase quadrants).

Angular motion (22)-(28): ``ln(thetadot r^2)' = -b_t / (m r^2)`` with
``1/r^2 ~ (3 r_rest - 2 r) / r_rest^3`` (24) integrates exactly to
``thetadot = (p/m) / r^2 exp(-(b_t/(m r_rest^3)) (K t - 2 I(t)))`` with
``K = 3 r_rest - 2 F/wn^2`` and ``I(t) = int_0^t (r - F/wn^2)`` (our (25); the
printed ``z_2`` has the opposite sign of what this integral gives). (26)
linearises ``I(t) ~ (r_0 - F/wn^2) t`` in the exponent, so that
``thetadot ~ (p/(m r_rest^3)) e^{-z_5 t} (3 r_rest - 2 r(t))`` (27) with
``z_5 = b_t (3 r_rest - 2 r_0) / (m r_rest^3)``; its integral is theta(t) (28).
Both branches of (28) are one expression here: ``b_t = 0`` is ``z_5 = 0``,
where ``(1 - e^{-z_5 t})/z_5`` is evaluated by its series (footnote 6's
``xi_0 < 1e-6`` threshold becomes ``|z_5 t| < 1e-8``, where the series is exact
to round-off).

Corrections (29)-(38): the momentum is updated once and the solution
recomputed (the two-iteration form). Shahbazi 2017 (29) uses ``p_hat = p + p_g + p_t``,
the gravity (30)-(31) and torsional-spring ``p_t = -k_t int_0^{t_e} theta`` (32)
impulses over the whole interval, i.e. the momentum at its *end*, as the
constant momentum of the whole motion. The default here is the *mean*
momentum under the same torque taken linear in time between its end values
(:meth:`UMPolar.mean_momentum_change`); on Shahbazi 2017's domain it halves the
lossless-UM velocity error (benchmarks/accuracy_walking.py reports both, the
literal (29) as ``momentum=1``). At the end the angular rate is set from the energy
balance (36) with the losses ``E_br`` (33)-(34) and ``E_bt`` (35) in closed
form and ``E_0``, ``V_e`` from the B-SLIP (37)-(38). ``E_br`` is the
oscillator's closed-form dissipation (it is (34) with README's slip fixed:
the ``cos^2`` term at ``t_e``); ``E_bt`` here integrates the square of (27)
exactly (the printed (35) further linearises it and lacks a minus sign).

Event times without a closed form (the hind-leg liftoff (57), the touchdown
(56) and the VLO of the walking step) are the first root after the previous
event: a fixed scan brackets the first ``+ to -`` sign change (grazing dips
between scan points included), then a fixed number of safeguarded Newton
steps refine it (:func:`slipoc.maps.event_roots.first_root`), so every map
stays a code-generatable expression graph.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..models import walking as MW
from . import at_slip
from .event_roots import N_NEWTON, N_NEWTON_FIRST, N_SCAN, N_SCAN_FIRST, first_root
from .oscillator import Oscillator

#: Default momentum update of the second UM iteration (see :func:`segment`).
MOMENTUM = "mean"


def _series_switch(x, small, series, direct):
    return ca.if_else(ca.fabs(x) < small, series, direct)


def exp_integrals(beta, w, t):
    """``int_0^t`` of ``e^{-beta s}`` times ``1``, ``cos(w s)``, ``sin(w s)``; ``beta`` may be 0."""
    x = beta * t
    safe = ca.if_else(ca.fabs(x) < 1e-8, 1.0, beta)
    i0 = _series_switch(x, 1e-8, t * (1 - 0.5 * x), -ca.expm1(-x) / safe)
    e = ca.exp(-x)
    c, s = ca.cos(w * t), ca.sin(w * t)
    d = beta**2 + w**2
    ic = (e * (-beta * c + w * s) + beta) / d
    is_ = (e * (-beta * s - w * c) + w) / d
    return i0, ic, is_


def exp_double_integrals(beta, w, t):
    """``int_0^t`` of each of :func:`exp_integrals`' three integrals."""
    i0, ic, is_ = exp_integrals(beta, w, t)
    x = beta * t
    safe = ca.if_else(ca.fabs(x) < 1e-3, 1.0, beta)
    j0 = _series_switch(x, 1e-3, t**2 * (0.5 - x / 6 + x**2 / 24), (t - i0) / safe)
    d = beta**2 + w**2
    return j0, (-beta * ic + w * is_ + beta * t) / d, (-beta * is_ - w * ic + w * t) / d


class UMPolar:
    """The UM solution from a polar state ``(r0, rdot0, theta0)`` with momentum ``P``.

    ``P`` is ``m r0^2 thetadot0`` in the first iteration and the corrected
    ``p_hat`` (29) in the second. The AT-SLIP parameters are those of
    :func:`slipoc.maps.at_slip.equivalent` (a single leg is ``k_t = b_t = 0``).
    """

    ARGS = ("r0", "rdot0", "theta0", "P", "m", "g", "r_rest", "k_a", "b_a", "k_t", "b_t")
    CORRECTS_MOMENTUM = True

    @staticmethod
    def make_args(r0, rdot0, theta0, thetadot0, P, m, g, eq):
        return [
            r0,
            rdot0,
            theta0,
            P,
            m,
            g,
            eq["r_rest"],
            eq["k_a"],
            eq["b_a"],
            eq["k_t"],
            eq["b_t"],
        ]

    def __init__(self, r0, rdot0, theta0, P, m, g, r_rest, k_a, b_a, k_t, b_t):
        self.theta0, self.P, self.m, self.g = theta0, P, m, g
        self.r_rest, self.k_t, self.b_a, self.b_t = r_rest, k_t, b_a, b_t
        w = P / (m * r_rest**2)
        wn = ca.sqrt(k_a / m + 3 * w**2)
        self.osc = Oscillator(
            r0, rdot0, wn, b_a / (2 * m * wn), -g + r_rest * k_a / m + 4 * r_rest * w**2
        )
        self.K = 3 * r_rest - 2 * self.osc.r_eq
        self.z5 = b_t * (3 * r_rest - 2 * r0) / (m * r_rest**3)
        self.c_th = P / (m * r_rest**3)

    def r(self, t):
        return self.osc.r(t)

    def rdot(self, t):
        return self.osc.rdot(t)

    def thetadot(self, t):
        """Angular rate (25) (exponent integrated exactly)."""
        o = self.osc
        expo = self.b_t / (self.m * self.r_rest**3) * (self.K * t - 2 * o.r_integral(t))
        return self.P / self.m / o.r(t) ** 2 * ca.exp(-expo)

    def thetadot_27(self, t):
        """The simplified rate (27) with (24), whose integral is :meth:`theta`."""
        return self.c_th * ca.exp(-self.z5 * t) * (3 * self.r_rest - 2 * self.osc.r(t))

    def theta(self, t):
        """Shahbazi 2017 (28), both branches (``b_t = 0`` is ``z_5 = 0``)."""
        o = self.osc
        i0, _, _ = exp_integrals(self.z5, o.wd, t)
        _, ic, is_ = exp_integrals(self.z5 + o.a, o.wd, t)
        return self.theta0 + self.c_th * (self.K * i0 - 2 * (o.A * ic + o.B * is_))

    def theta_integral(self, t):
        """``int_0^t theta``, for the torsional correction (32)."""
        o = self.osc
        j0, _, _ = exp_double_integrals(self.z5, o.wd, t)
        _, jc, js = exp_double_integrals(self.z5 + o.a, o.wd, t)
        return self.theta0 * t + self.c_th * (self.K * j0 - 2 * (o.A * jc + o.B * js))

    def momentum_corrections(self, t_e):
        """``(p_g, p_t)`` of Shahbazi 2017 (30)-(32) over ``[0, t_e]``."""
        o = self.osc
        th_e = self.theta(t_e)
        p_g = (
            self.m
            * self.g
            * (o.r_eq * t_e + o.r_integral(t_e))
            * (ca.sin(self.theta0) + ca.sin(th_e))
            / 2
        )
        return p_g, -self.k_t * self.theta_integral(t_e)

    def mean_momentum_change(self, t_e):
        """Mean of ``p(t) - p(0)`` over ``[0, t_e]`` under (13)'s torque, linear in time.

        With the torque ``tau = m g r_bar sin(theta) - k_t theta`` (r_bar of (31))
        going linearly from ``tau_0`` to ``tau_e``, ``p(t) - p_0 = tau_0 t +
        (tau_e - tau_0) t^2 / (2 t_e)``, whose mean is ``t_e (tau_0/3 + tau_e/6)``.
        This replaces Shahbazi 2017 (29)'s end momentum ``p + p_g + p_t`` (the same
        impulse, all of it applied from the start) by the momentum the motion
        has on average; benchmarks/accuracy_walking.py measures both.
        """
        o = self.osc
        r_bar = o.r_eq + o.r_integral(t_e) / t_e
        th_e = self.theta(t_e)
        tau_0 = self.m * self.g * r_bar * ca.sin(self.theta0) - self.k_t * self.theta0
        tau_e = self.m * self.g * r_bar * ca.sin(th_e) - self.k_t * th_e
        return t_e * (tau_0 / 3 + tau_e / 6)

    def losses(self, t):
        """``(E_br, E_bt)``: ``int b_a rdot^2`` (33)-(34) and ``int b_t thetadot_27^2`` (35)."""
        o = self.osc
        a, w = o.a, o.wd
        e_br = o.dissipation(self.b_a, t)
        i0, _, _ = exp_integrals(2 * self.z5, w, t)
        _, ic, is_ = exp_integrals(2 * self.z5 + a, w, t)
        q0, qc, qs = exp_integrals(2 * self.z5 + 2 * a, 2 * w, t)
        A, B = o.A, o.B
        square = 0.5 * (A**2 + B**2) * q0 + 0.5 * (A**2 - B**2) * qc + A * B * qs
        e_bt = (
            self.b_t
            * self.c_th**2
            * (self.K**2 * i0 - 4 * self.K * (A * ic + B * is_) + 4 * square)
        )
        return e_br, e_bt


@cache
def state_function(cls) -> ca.Function:
    """``(tau, x_c, args) -> (x, y, dx, dy)`` on the solution ``cls(*args)`` at time ``tau``."""
    tau, x_c = ca.SX.sym("tau"), ca.SX.sym("x_c")
    args = ca.SX.sym("args", len(cls.ARGS))
    sol = cls(*ca.vertsplit(args))
    s = at_slip.to_cartesian(sol.r(tau), sol.theta(tau), sol.rdot(tau), sol.thetadot(tau), x_c)
    return ca.Function(
        f"{cls.__name__}_state", [tau, x_c, args], [s], ["tau", "x_c", "args"], ["s"]
    )


@cache
def residual_function(cls, residual, n_par) -> ca.Function:
    """``(tau, x_c, args, par) -> (residual, d residual / d tau)`` of an event on ``cls``.

    ``residual(s, par)`` is an event function of the Cartesian state (SX);
    building it on placeholders keeps each scan or Newton evaluation to the
    few dozen operations that depend on time.
    """
    tau, x_c = ca.SX.sym("tau"), ca.SX.sym("x_c")
    args = ca.SX.sym("args", len(cls.ARGS))
    par = ca.SX.sym("par", n_par)
    val = residual(state_function(cls)(tau, x_c, args), par)
    return ca.Function(
        f"{cls.__name__}_{residual.__name__.strip('_')}",
        [tau, x_c, args, par],
        [val, ca.jacobian(val, tau)],
    )


def polar_state(s, x_c):
    """Polar state about ``x_c`` (see :func:`slipoc.maps.at_slip.to_polar`)."""
    return at_slip.to_polar(s, x_c)


def energy_corrected_rate(sol_rdot, r_e, thetadot_e, kinetic, m):
    """Shahbazi 2017 (36): the end rate from ``kinetic = E_0 - V_e - E_b``; returns ``(rate, ok)``.

    The absolute value of (36) keeps a real number when the predicted kinetic
    energy is below ``m rdot^2 / 2``; ``ok`` (0/1) reports that case.
    """
    arg = 2 * kinetic / m - sol_rdot**2
    return ca.sign(thetadot_e) * ca.sqrt(ca.fabs(arg)) / r_e, arg >= 0


def segment(cls, s0, x_c, eq, m, g, end, potential, momentum=MOMENTUM, n_newton=N_NEWTON):
    """One analytic solution from ``s0`` to an end event, then the energy correction (36).

    Parameters
    ----------
    cls : class
        :class:`UMPolar`, or the PB solution of :mod:`slipoc.maps.walking_pb`.
    s0 : SX (4)
        Cartesian start state ``(x, y, dx, dy)``.
    x_c : SX
        Centre of the polar coordinates (feet's midpoint, or the stance foot).
    eq : dict
        ``r_rest, k_a, k_t, b_a, b_t`` (:func:`slipoc.maps.at_slip.equivalent`).
    end : tuple
        ``("bottom",)``: the radial bottom (closed form), or
        ``("root", residual, par, t_max)``: the first ``+ to -`` root of
        ``residual(s, par)`` within ``t_max(solution)``.
    potential : callable
        ``V(s)`` of the B-SLIP phase (springs in contact plus ``m g y``), (37)-(38).
    momentum : "mean" or float
        The momentum of the UM's second iteration (the two-iteration form;
        ignored by PB): ``"mean"`` (default) ``p + mean(p(t) - p)`` under a
        linearly varying torque (:meth:`UMPolar.mean_momentum_change`); a
        number ``w`` gives ``p + w (p_g + p_t)`` with Shahbazi 2017's corrections
        (30)-(32), ``w = 1`` being (29) as printed; 0 skips the update.
    n_newton : int
        Newton steps of the final root (:data:`N_NEWTON`).

    Returns
    -------
    dict
        ``t``, ``s`` (corrected end state), ``found``, ``residual``, ``E_loss``,
        ``energy_ok``, ``r_min`` (smallest radius on the way, Shahbazi 2017 Fig. 8),
        ``args`` (the final solution's arguments, for :func:`state_function`),
        ``solution`` (that solution object) and ``horizon`` (the scanned time).
    """
    r0, th0, rd0, thd0 = polar_state(s0, x_c)
    p0 = m * r0**2 * thd0

    def solve(P, n_newton, n_scan=N_SCAN, grazing=True):
        args = cls.make_args(r0, rd0, th0, thd0, P, m, g, eq)
        sol = cls(*args)
        if end[0] == "bottom":
            return sol, sol.osc.first_rdot_zero(), 1, 0 * r0, args
        fun = residual_function(cls, end[1], end[2].numel())
        t, found, val, _ = first_root(
            fun,
            [x_c, ca.vertcat(*args), end[2]],
            end[3](sol),
            n_scan=n_scan,
            n_newton=n_newton,
            grazing=grazing,
        )
        return sol, t, found, val, args

    corrects = momentum != 0 and cls.CORRECTS_MOMENTUM
    # The first iteration only feeds the corrections (30)-(32): fewer Newton steps.
    if corrects:
        sol, t, found, val, args = solve(
            p0, min(N_NEWTON_FIRST, n_newton), N_SCAN_FIRST, grazing=False
        )
    else:
        sol, t, found, val, args = solve(p0, n_newton)
    if corrects:
        if isinstance(momentum, str):
            dp = sol.mean_momentum_change(t)
        else:
            p_g, p_t = sol.momentum_corrections(t)
            dp = momentum * (p_g + p_t)
        sol, t, found, val, args = solve(p0 + dp, n_newton)
    r_e, rd_e, th_e, thd_e = sol.r(t), sol.rdot(t), sol.theta(t), sol.thetadot(t)
    e_loss = sum(sol.losses(t))
    e0 = 0.5 * m * (s0[2] ** 2 + s0[3] ** 2) + potential(s0)
    s_raw = at_slip.to_cartesian(r_e, th_e, rd_e, thd_e, x_c)
    rate, ok = energy_corrected_rate(rd_e, r_e, thd_e, e0 - potential(s_raw) - e_loss, m)
    s_e = at_slip.to_cartesian(r_e, th_e, rd_e, rate, x_c)
    t_b = sol.osc.first_rdot_zero()
    r_min = ca.if_else(t_b < t, sol.r(t_b), ca.fmin(r0, r_e))
    return {
        "t": t,
        "s": s_e,
        "found": found,
        "residual": val,
        "E_loss": e_loss,
        "energy_ok": ok,
        "r_min": r_min,
        "args": ca.vertcat(*args),
        "solution": sol,
        "horizon": end[3](sol) if end[0] == "root" else t,
    }


# Event residuals (module level so that their Functions are cached), each
# crossing + to - at its event.
def hind_force(s, par):
    """Shahbazi 2017 (57): hind-leg force ``k (l0 - l_h) - b ldot_h``, ``par = (x_h, k, l0, b)``."""
    X = s[0] - par[0]
    l_h = ca.sqrt(X**2 + s[1] ** 2)
    return par[1] * (par[2] - l_h) - par[3] * (X * s[2] + s[1] * s[3]) / l_h


def ds_potential(p, k, feet):
    """``V(s)`` of the double stance with stiffness ``k``, Shahbazi 2017 (38)."""
    m, l0, g = p[0], p[2], p[4]

    def V(s):
        l_h = ca.sqrt((s[0] - feet[0]) ** 2 + s[1] ** 2)
        l_f = ca.sqrt((s[0] - feet[1]) ** 2 + s[1] ** 2)
        return 0.5 * k * ((l0 - l_h) ** 2 + (l0 - l_f) ** 2) + m * g * s[1]

    return V


#: Scan horizon of the liftoff search, in radial periods ``2 pi / w_d`` (the
#: exact double stance lasts up to ~1.6 of them on Shahbazi 2017's domain).
DS_HORIZON = 2.0

#: Argument names of the double-stance maps, in order.
DS_IN = ("s_td", "feet", "params", "stiffness_update")

#: Output names of the double-stance maps, in order.
DS_OUT = (
    "s_lo",
    "t_lo",
    "s_vb",
    "t_vb",
    "E_td",
    "E_lo",
    "E_loss",
    "r_min",
    "r_rest",
    "liftoff_found",
    "vb_in_ds",
    "energy_ok",
    "fore_loaded",
    "residual",
)


def double_stance_expressions(
    cls, s_td, feet, p, k_update, restart=True, momentum=MOMENTUM, n_newton=N_NEWTON
):
    """The touchdown-to-liftoff map on solution class ``cls`` as SX, by :data:`DS_OUT`.

    With ``restart`` the solution stops at the virtual bottom (the AT-SLIP's
    radial bottom, Shahbazi 2017 s.6.2), the stiffness becomes ``k_update`` (63) and
    a new solution starts from the virtual-bottom state (both momentum and
    energy re-read there); if the liftoff comes first, no update happens (as
    in the exact simulator). Without ``restart`` one solution runs from
    touchdown to liftoff (the paper's DS map; ``k_update`` is then unused).
    """
    m, k, l0, b, g = (p[i] for i in range(5))
    x_h, x_f = feet[0], feet[1]
    x_mid = 0.5 * (x_h + x_f)
    c = x_f - x_h
    eq = at_slip.equivalent(c, k, l0, b)

    def horizon(sol):
        return DS_HORIZON * 2 * ca.pi / sol.osc.wd

    def lift(kk):
        return ("root", hind_force, ca.vertcat(x_h, kk, l0, b), horizon)

    V = ds_potential(p, k, feet)
    w = momentum
    bottom = segment(cls, s_td, x_mid, eq, m, g, ("bottom",), V, w)
    # The virtual bottom lies in double stance while the hind leg still pushes there.
    vb_in_ds = hind_force(bottom["s"], ca.vertcat(x_h, k, l0, b)) > 0
    if restart:
        # One liftoff search: from the virtual bottom with k_update, or from
        # touchdown with k when the liftoff comes first.
        k_lo = ca.if_else(vb_in_ds, k_update, k)
        start = ca.if_else(vb_in_ds, bottom["s"], s_td)
        t0 = ca.if_else(vb_in_ds, bottom["t"], 0)
        e0 = ca.if_else(vb_in_ds, bottom["E_loss"], 0)
    else:
        k_lo, start, t0, e0 = k, s_td, 0, 0
    eq_lo = at_slip.equivalent(c, k_lo, l0, b)
    V_lo = ds_potential(p, k_lo, feet)
    last = segment(cls, start, x_mid, eq_lo, m, g, lift(k_lo), V_lo, w, n_newton)
    s_lo, t_lo, found = last["s"], t0 + last["t"], last["found"]
    e_loss, resid = e0 + last["E_loss"], last["residual"]
    e_ok = ca.logic_and(ca.logic_or(bottom["energy_ok"], 1 - vb_in_ds), last["energy_ok"])
    r_min = ca.if_else(vb_in_ds, ca.fmin(bottom["r_min"], last["r_min"]), last["r_min"])
    kinetic = 0.5 * m * (s_lo[2] ** 2 + s_lo[3] ** 2)
    f_fore = hind_force(s_lo, ca.vertcat(x_f, k_lo, l0, b))
    return {
        "s_lo": s_lo,
        "t_lo": t_lo,
        "s_vb": bottom["s"],
        "t_vb": bottom["t"],
        "E_td": 0.5 * m * (s_td[2] ** 2 + s_td[3] ** 2) + V(s_td),
        "E_lo": kinetic + V_lo(s_lo),
        "E_loss": e_loss,
        "r_min": r_min,
        "r_rest": eq["r_rest"],
        "liftoff_found": found,
        "vb_in_ds": vb_in_ds,
        "energy_ok": e_ok,
        "fore_loaded": f_fore > 0,
        "residual": resid,
        # internals for tests (the liftoff search's trajectory, start time, scan horizon)
        "_lo_args": last["args"],
        "_lo_t0": t0,
        "_lo_horizon": last["horizon"],
        "_lo_par": ca.vertcat(x_h, k_lo, l0, b),
        "_x_mid": x_mid,
    }


def build_double_stance(cls, name, restart, momentum=MOMENTUM, n_newton=N_NEWTON):
    """The map as a named casadi Function ``(s_td, feet, params, stiffness_update) -> DS_OUT``
    (``params`` the :class:`~slipoc.models.walking.WalkingParams` vector)."""
    s_td = ca.SX.sym("s_td", 4)
    feet = ca.SX.sym("feet", 2)
    params = MW.WalkingParams.symbols()
    p = params[0:5]  # (m, k, l0, b, g): the collapse length is checked on the result
    k_update = ca.SX.sym("stiffness_update")
    out = double_stance_expressions(cls, s_td, feet, p, k_update, restart, momentum, n_newton)
    return ca.Function(
        name,
        [s_td, feet, params, k_update],
        [out[n] for n in DS_OUT],
        list(DS_IN),
        list(DS_OUT),
        {"cse": True},
    )


@cache
def double_stance_function(
    restart: bool = True, momentum=MOMENTUM, n_newton: int = N_NEWTON
) -> ca.Function:
    """The UM touchdown-to-liftoff map, Shahbazi 2017 (12)-(38), as a casadi Function.

    Inputs :data:`DS_IN`: ``s_td`` (x, y, dx, dy at touchdown, absolute), ``feet``
    (x_h, x_f), ``params`` (:class:`slipoc.models.walking.WalkingParams` layout: m, k,
    l0, b, g, collapse_length), ``stiffness_update`` (stiffness after the virtual
    bottom [N/m], Shahbazi 2017 (63), as in :class:`~slipoc.models.walking.StepInputs`;
    pass ``k`` for none). Outputs :data:`DS_OUT`: liftoff and
    virtual-bottom states and times (from touchdown), the B-SLIP energies at
    touchdown and liftoff (hind spring included), the predicted loss, the
    smallest AT-SLIP radius and its rest length, and validity flags.
    """
    name = "um_double_stance" + ("" if restart else "_direct")
    return build_double_stance(UMPolar, name, restart, momentum, n_newton)
