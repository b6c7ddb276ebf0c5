"""Analytic stance maps of the running SLIP: Geyer 2005, Ankarali 2010's damped map, and ours.

All three share one pipeline, written once as SX expressions:

1. angular momentum held constant (gravity torque neglected) and 1/r^3
   linearised about l0, so that the radial motion is the linear oscillator
   Ankarali 2010 (5) (:class:`~slipoc.maps.oscillator.Oscillator`) with
   ``wn^2 = k/m + 3 w^2``, ``F = -g + l0 k/m + 4 l0 w^2``,
   ``zeta = b / (2 m wn)``, ``w = p / (m l0^2)``;
2. ``thetadot = w (3 - 2 r / l0)`` from 1/r^2 linearised about l0
   (Ankarali 2010 (10)-(11)), integrated in closed form (Ankarali 2010 (12));
3. bottom at the first ``rdot = 0`` (Ankarali 2010 (13));
4. decompression as a *second* oscillator from the bottom state with the
   decompression stiffness ``k_d`` (the same oscillator when ``k_d = k``);
5. liftoff at the first of leg force zero (Ankarali 2010 (14)) and ``r = r_lo``
   (Ankarali 2010 (15)).

The variants differ only in the options of :func:`stance`:

``"geyer"`` (Geyer, Seyfarth & Blickhan 2005, Ankarali 2010 ref. 10)
    damping ignored (the lossless approximation, as Ankarali 2010 compares it);
    liftoff when ``r`` returns to ``r_lo`` (l0 by default), solved exactly.
``"damped"`` (Ankarali 2010 (3)-(17))
    liftoff times from (16)-(17): the exponential frozen at
    ``exp(-zeta wn gamma t_b)`` with ``gamma = 1 + (r_lo - r_b)/(l0 - r_b)``;
    then the liftoff energy correction (our reading, see below).
``"improved"`` (beyond the seeds)
    liftoff from (16)-(17) refined by ``newton_steps`` safeguarded Newton
    iterations on the closed-form force and length conditions (no frozen
    exponential); gravity corrections in two passes per oscillator segment
    (the updated-momentum idea of Shahbazi 2017 (29)-(31)): the torque
    ``m g r sin(theta)`` integrated in closed form along the first pass with
    ``sin(theta) ~ theta``, ``r ~ mean r``, and the radial gravity
    ``g cos(theta)`` at the pass's mean angle; the second pass uses the
    segment's mean momentum, liftoff ``thetadot`` the end momentum. The energy
    correction only for a lossless leg, where the balance is exact (energy is
    then conserved to round-off); with damping the closed-form loss along the
    approximate ``rdot`` measured worse than no correction
    (benchmarks/accuracy_running.py).

Liftoff energy correction (Ankarali 2010 s.4, "a small correction on the liftoff
angular velocity to account for the energy difference"): our reading is the
energy balance of the exact model, ``E_lo = E_td - E_damping + E_switch``,
with the damping loss ``int b rdot^2`` in closed form along the approximate
``rdot(t)`` (both segments) and the stiffness-switch energy
``(k_d - k)(l0 - r_b)^2/2``; ``thetadot_lo`` is rescaled (sign kept) so that
the liftoff state has that energy. Where no real ``thetadot`` exists (the
radicand is negative: soft legs, large angles, ~1% of Ankarali 2010's grid) the
uncorrected ``thetadot`` is kept and the flag ``energy_corrected`` is 0.
"""

from __future__ import annotations

import casadi as ca

from ..models import running as M
from .oscillator import Oscillator, first_phase_root

METHODS = ("geyer", "damped", "improved")
_BIG = 1e6  # "no root" time for an impossible liftoff condition [s]


class _Segment:
    """One oscillator segment (compression or decompression) with its angular motion."""

    def __init__(self, r0, rdot0, theta0, momentum, m, k, l0, b, g, cos_mean=1.0):
        self.theta0, self.l0 = theta0, l0
        self.w = momentum / (m * l0**2)
        wn2 = k / m + 3 * self.w**2
        self.wn = ca.sqrt(wn2)
        self.zeta = b / (2 * m * self.wn)
        self.F = -g * cos_mean + l0 * k / m + 4 * l0 * self.w**2
        self.osc = Oscillator(r0, rdot0, self.wn, self.zeta, self.F)
        self.X = self.w * (3 - 2 * self.osc.r_eq / l0)
        self.m, self.k, self.b, self.g = m, k, b, g

    def theta(self, t):
        """Ankarali 2010 (12): theta_0 + X t - (2 w / l0) int (r - r_eq)."""
        return self.theta0 + self.X * t - 2 * self.w / self.l0 * self.osc.r_integral(t)

    def thetadot(self, r):
        """Ankarali 2010 (11): w (3 - 2 r / l0)."""
        return self.w * (3 - 2 * r / self.l0)

    def theta_integral(self, t):
        """``int_0^t theta`` in closed form (for the gravity correction)."""
        return (
            self.theta0 * t
            + 0.5 * self.X * t**2
            - 2 * self.w / self.l0 * self.osc.r_double_integral(t)
        )

    def mean_r(self, t):
        return self.osc.r_eq + self.osc.r_integral(t) / t

    def gravity_impulse(self, t):
        """Angular impulse of gravity ``int m g r sin(theta)`` ~ m g r_mean int theta."""
        return self.m * self.g * self.mean_r(t) * self.theta_integral(t)


def _segment(r0, rdot0, theta0, momentum, p, k, b, t_end_fn, gravity):
    """A segment, optionally re-solved with its mean momentum (gravity correction)."""
    m, l0, g = p[0], p[2], p[4]
    seg = _Segment(r0, rdot0, theta0, momentum, m, k, l0, b, g)
    if not gravity:
        return seg, momentum
    t_end = t_end_fn(seg)
    dp = seg.gravity_impulse(t_end)
    # Gravity along the leg is g cos(theta), not g: use the first pass's mean angle.
    cm = ca.cos(seg.theta_integral(t_end) / t_end)
    seg2 = _Segment(r0, rdot0, theta0, momentum + 0.5 * dp, m, k, l0, b, g, cm)
    dp2 = seg2.gravity_impulse(t_end_fn(seg2))
    return seg2, momentum + dp2


def _liftoff_seed(seg: _Segment, k_d, b, r_lo, l0, gamma_tb):
    """Ankarali 2010 (16)-(17) in the decompression segment's time (from bottom).

    The exponential is frozen at ``exp(-a gamma_tb)``; phases come from the A/B
    form with atan2 and the first root after the bottom is taken. Returns
    (tau_force, tau_length) with ``_BIG`` where a condition has no real root.
    """
    osc = seg.osc
    Mamp, phi = osc.phase()
    E = ca.exp(-osc.a * gamma_tb)
    # k_d cos(u) - b wn cos(u + phi2) = Mbar cos(u + phi4), phi2 = -acos(zeta)
    phi2 = -ca.acos(seg.zeta)
    ca_ = k_d - b * seg.wn * ca.cos(phi2)
    sa_ = b * seg.wn * ca.sin(phi2)
    Mbar = ca.sqrt(ca_**2 + sa_**2)
    phi4 = ca.atan2(-sa_, ca_)
    c1 = k_d * (l0 - osc.r_eq) / (Mbar * Mamp * E)
    # force = k_d (l0 - r_eq) - M E Mbar cos(u + phi4): + to - where cos rises through c1
    # if_else evaluates both branches (and their derivatives): give acos a harmless
    # argument in the discarded one, or the Jacobian turns NaN at the clip.
    ok1 = ca.fabs(c1) <= 1
    tau1 = ca.if_else(
        ok1, first_phase_root(-ca.acos(ca.if_else(ok1, c1, 0)) - phi4, phi, osc.wd), _BIG
    )
    c2 = (r_lo - osc.r_eq) / (Mamp * E)  # Ankarali 2010 (17) with r_lo (README slip)
    ok2 = ca.fabs(c2) <= 1
    tau2 = ca.if_else(ok2, first_phase_root(-ca.acos(ca.if_else(ok2, c2, 0)), phi, osc.wd), _BIG)
    return tau1, tau2


def _refine(fn, dfn, t0, steps):
    """Safeguarded fixed-count Newton refinement of a root estimate ``t0``.

    Each step is limited to 25% of ``t0`` and the iterate kept in
    ``[t0/2, 2 t0]``; if the final residual is not smaller than the estimate's,
    the estimate is kept. Near-flat residuals (heavy damping) would otherwise
    send plain Newton to another root.
    """
    t = t0
    for _ in range(steps):
        dt = -fn(t) / dfn(t)
        dt = ca.fmin(ca.fmax(dt, -0.25 * t0), 0.25 * t0)
        t = ca.fmin(ca.fmax(t + dt, 0.5 * t0), 2.0 * t0)
    better = ca.logic_and(ca.fabs(fn(t)) < ca.fabs(fn(t0)), t == t)
    return ca.if_else(better, t, t0)


def stance(
    xs_td,
    p,
    k_d,
    method: str = "damped",
    newton_steps: int = 4,
    *,
    gravity: bool | None = None,
    energy_correction: bool | None = None,
):
    """Touchdown -> bottom -> liftoff of one approximate stance, as SX.

    Parameters
    ----------
    xs_td : SX (4)
        ``(r, theta, rdot, thetadot)`` at touchdown (theta from the vertical,
        foot ahead positive).
    p : SX (7)
        ``(m, k, l0, b, g, r_lo, r_min)`` as in :mod:`slipoc.models.running`.
    k_d : SX
        Decompression stiffness [N/m].
    method : {"geyer", "damped", "improved"}
    newton_steps : int
        Newton iterations on the liftoff conditions ("improved" only).
    gravity, energy_correction : bool, optional
        Override the method's defaults (for measuring each ingredient's gain).

    Returns
    -------
    dict of SX
        ``t_b``, ``xs_b`` (4), ``t_lo`` (from touchdown), ``xs_lo`` (4),
        ``by_force`` (1 if the force condition ends stance), ``liftoff_found``,
        ``energy_corrected``, ``E_damping`` [J], ``zeta_c``, ``zeta_d``.
    """
    if method not in METHODS:
        raise ValueError(method)
    m, k, l0, b, g, r_lo = p[0], p[1], p[2], p[3], p[4], p[5]
    r0, th0, rd0, thd0 = xs_td[0], xs_td[1], xs_td[2], xs_td[3]
    b_eff = 0 if method == "geyer" else b
    gravity = (method == "improved") if gravity is None else gravity
    if energy_correction is None:
        energy_correction = method in ("damped", "improved")
    # "improved" corrects only where the energy balance is exact (b = 0): with
    # damping the closed-form loss along the approximate rdot measured worse.
    exact_balance_only = method == "improved"
    mom0 = m * r0**2 * thd0

    c1, mom_b = _segment(
        r0, rd0, th0, mom0, p, k, b_eff, lambda s: s.osc.first_rdot_zero(), gravity
    )
    t_b = c1.osc.first_rdot_zero()
    r_b = c1.osc.r(t_b)
    th_b = c1.theta(t_b)
    xs_b = ca.vertcat(
        r_b, th_b, c1.osc.rdot(t_b), mom_b / (m * r_b**2) if gravity else c1.thetadot(r_b)
    )

    gamma_tb = (r_lo - r_b) / (l0 - r_b) * t_b  # (gamma - 1) t_b, Ankarali 2010 s.4

    def liftoff_time(seg):
        if method == "geyer":
            t1, t2 = _liftoff_seed(seg, k_d, 0, r_lo, l0, 0)
            return t2, t2 * 0 + 0.0, t2
        t1, t2 = _liftoff_seed(seg, k_d, b_eff, r_lo, l0, gamma_tb)
        if method == "improved":
            osc = seg.osc

            def force(t):
                return k_d * (l0 - osc.r(t)) - b_eff * osc.rdot(t)

            def dforce(t):
                rdd = osc.F - 2 * osc.a * osc.rdot(t) - osc.wn**2 * osc.r(t)
                return -k_d * osc.rdot(t) - b_eff * rdd

            t1 = ca.if_else(t1 < _BIG, _refine(force, dforce, t1, newton_steps), _BIG)
            t2 = ca.if_else(
                t2 < _BIG, _refine(lambda t: osc.r(t) - r_lo, osc.rdot, t2, newton_steps), _BIG
            )
        tau = ca.fmin(t1, t2)
        return tau, t1 <= t2, t1

    def seg_end(seg):
        return liftoff_time(seg)[0]

    c2, mom_lo = _segment(r_b, 0, th_b, mom_b, p, k_d, b_eff, seg_end, gravity)
    tau, by_force, _ = liftoff_time(c2)
    # A commanded liftoff length already exceeded at bottom: liftoff at bottom, as the
    # exact simulator does (the length condition has no root after the bottom then).
    at_bottom = r_b >= r_lo
    tau = ca.if_else(at_bottom, 0, tau)
    by_force = ca.if_else(at_bottom, 0, by_force)
    found = tau < _BIG
    tau = ca.if_else(found, tau, float("nan"))
    r_lo_hat = c2.osc.r(tau)
    rd_lo = c2.osc.rdot(tau)
    th_lo = c2.theta(tau)
    thd_lo = mom_lo / (m * r_lo_hat**2) if gravity else c2.thetadot(r_lo_hat)
    e_damp = c1.osc.dissipation(b_eff, t_b) + c2.osc.dissipation(b_eff, tau)
    corrected = 0
    if energy_correction:
        e_td = (
            0.5 * m * (rd0**2 + (r0 * thd0) ** 2)
            + m * g * r0 * ca.cos(th0)
            + 0.5 * k * (l0 - r0) ** 2
        )
        e_switch = 0.5 * (k_d - k) * (l0 - r_b) ** 2
        v_lo = m * g * r_lo_hat * ca.cos(th_lo) + 0.5 * k_d * (l0 - r_lo_hat) ** 2
        rad = 2 * (e_td - e_damp + e_switch - v_lo) / m - rd_lo**2
        corrected = rad >= 0
        if exact_balance_only:
            corrected = ca.logic_and(corrected, b_eff == 0)
        thd_lo = ca.if_else(
            corrected, ca.sign(thd_lo) * ca.sqrt(ca.fmax(rad, 0)) / r_lo_hat, thd_lo
        )
    return {
        "t_b": t_b,
        "xs_b": xs_b,
        "t_lo": t_b + tau,
        "xs_lo": ca.vertcat(r_lo_hat, th_lo, rd_lo, thd_lo),
        "by_force": by_force if method != "geyer" else 0 * tau,
        "liftoff_found": found,
        "energy_corrected": corrected + 0 * tau,
        "E_damping": e_damp,
        "zeta_c": c1.zeta,
        "zeta_d": c2.zeta,
        "segments": (c1, c2),  # the oscillators themselves, for tests and plots
    }


def stance_function(method: str, newton_steps: int = 4) -> ca.Function:
    """The stance map as a casadi Function (touchdown state -> bottom, liftoff).

    Inputs ``xs_td`` (polar touchdown state), ``params`` (the model,
    :class:`slipoc.models.running.RunningParams` layout) and ``inputs`` (the
    stride's, :class:`~slipoc.models.running.StrideInputs` layout; the stance
    uses its decompression stiffness and liftoff length).
    """
    xs = ca.SX.sym("xs_td", 4)
    params, inputs = M.RunningParams.symbols(), M.StrideInputs.symbols()
    p = ca.vertcat(*M.stance_vector(params, inputs[M.IN_LIFTOFF_LENGTH]))
    out = stance(xs, p, inputs[M.IN_DECOMPRESSION_STIFFNESS], method, newton_steps)
    names = [
        "t_b",
        "xs_b",
        "t_lo",
        "xs_lo",
        "by_force",
        "liftoff_found",
        "energy_corrected",
        "E_damping",
        "zeta_c",
        "zeta_d",
    ]
    return ca.Function(
        f"slip_stance_{method}",
        [xs, params, inputs],
        [out[n] for n in names],
        ["xs_td", "params", "inputs"],
        names,
    )
