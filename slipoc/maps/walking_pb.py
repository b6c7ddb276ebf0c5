"""Perturbation-Based (PB) double-stance map of the lossless bipedal SLIP, Shahbazi 2017 (39)-(55).

Lossless only: :func:`check_lossless` raises for ``b > 0`` (Shahbazi 2017 s.3.2
derives no lossy PB solution).

Radial motion (39): the lossless oscillator of the UM method with the
touchdown momentum. Angular motion: with ``theta = u / r`` (40)-(42) the
angle equation (13) (``sin theta ~ theta``, ``b_t = 0``) becomes exactly
``uddot = (rddot/r + g/r - k_t/(m r^2)) u``, and with (39)'s ``rddot = F - wn^2 r``
it is (43). Expanding ``1/r`` and ``1/r^2`` about ``R = F/wn^2`` (44)-(45)
gives Mathieu's form (46) ``uddot - (mu - eps delta cos(wn t + phi)) u = 0``
with ``mu`` (47), ``delta`` (48), ``eps = M/R``; first order in ``eps`` (49)-(51).

One closed form covers every ``mu`` (Shahbazi 2017's four cases): with
``ch = cosh(sqrt(mu) t)`` and ``sh = sinh(sqrt(mu) t)/sqrt(mu)`` (entire in ``mu``:
``cos``/``sin`` for ``mu < 0``, ``1``/``t`` at ``mu = 0``, series near 0),

    u0 = u(0) ch + udot(0) sh                                       (50), (52), (54)
    u1_p = delta/D [u(0) (ch C - 2 mu/wn sh S) + udot(0) (sh C - 2/wn ch S)],
    u1 = u1_p - u1_p(0) ch - u1_p'(0) sh                            (51), (53), (54)

with ``C = cos(wn t + phi)``, ``S = sin(wn t + phi)``, ``D = wn^2 + 4 mu``. This
reproduces (53) for ``mu > 0``, (54) for ``mu < 0`` and Appendix B's ``mu = 0``
case term by term. ``eps C`` and ``eps S`` are written with the oscillator's
``A, B`` (``eps C = (A cos wn t + B sin wn t)/R``), so no phase or quadrant
appears. At the resonance ``mu = -wn^2/4`` (``D = 0``, Appendix B's first case)
``u1`` stays finite but the expression is 0/0: within ``|D| < 1e-4 wn^2`` the
map interpolates linearly in ``mu`` between the expression at
``D = +-1e-4 wn^2``, which is second-order accurate in the window's width
(error ~1e-8 relative) and stays a closed form.

The angle is then (55) ``theta = (u0 + eps u1) / r`` and its rate the exact
time derivative of that expression. The liftoff (57) and the energy
correction (36) (with no losses) are those of :mod:`slipoc.maps.walking_um`.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..errors import InvalidParameterError
from .oscillator import Oscillator
from .walking_um import N_NEWTON, build_double_stance

#: Relative half-width ``|D| / wn^2`` of the resonance window (see module docstring).
RESONANCE_WINDOW = 1e-4


def ch_sh(mu, t):
    """``(cosh(sqrt(mu) t), sinh(sqrt(mu) t)/sqrt(mu))`` for any real ``mu``, smooth through 0."""
    x = mu * t**2
    q = ca.sqrt(ca.fabs(x))
    small = ca.fabs(x) < 1e-4
    qs = ca.if_else(small, 1.0, q)
    ch = ca.if_else(
        small, 1 + x / 2 + x**2 / 24 + x**3 / 720, ca.if_else(x > 0, ca.cosh(qs), ca.cos(qs))
    )
    sh = t * ca.if_else(
        small, 1 + x / 6 + x**2 / 120 + x**3 / 5040, ca.if_else(x > 0, ca.sinh(qs), ca.sin(qs)) / qs
    )
    return ch, sh


class PBPolar:
    """The PB solution from a polar state ``(r0, rdot0, theta0, thetadot0)``."""

    ARGS = ("r0", "rdot0", "theta0", "thetadot0", "m", "g", "r_rest", "k_a", "k_t")
    CORRECTS_MOMENTUM = False

    @staticmethod
    def make_args(r0, rdot0, theta0, thetadot0, P, m, g, eq):
        return [r0, rdot0, theta0, thetadot0, m, g, eq["r_rest"], eq["k_a"], eq["k_t"]]

    def __init__(self, r0, rdot0, theta0, thetadot0, m, g, r_rest, k_a, k_t):
        w = r0**2 * thetadot0 / r_rest**2
        wn = ca.sqrt(k_a / m + 3 * w**2)
        F = -g + r_rest * k_a / m + 4 * r_rest * w**2
        self.osc = Oscillator(r0, rdot0, wn, 0 * wn, F)  # (39)
        R = F / wn**2
        self.R, self.wn = R, wn
        self.mu = (g - k_t / m / R) / R  # (47)
        self.delta = self.mu + (F - k_t / m / R) / R  # (48)
        self.u0 = r0 * theta0
        self.v0 = rdot0 * theta0 + r0 * thetadot0

    def _u(self, mu, t):
        """``(u, udot)`` of the first-order solution at ``mu`` (see module docstring)."""
        wn, o = self.wn, self.osc
        ch, sh = ch_sh(mu, t)
        c, s = ca.cos(wn * t), ca.sin(wn * t)
        eC = (o.A * c + o.B * s) / self.R  # eps cos(wn t + phi)
        eS = (o.A * s - o.B * c) / self.R  # eps sin(wn t + phi)
        eC0, eS0 = o.A / self.R, -o.B / self.R
        u0, v0 = self.u0, self.v0
        k = 2 * mu / wn
        G = u0 * (ch * eC - k * sh * eS) + v0 * (sh * eC - 2 / wn * ch * eS)
        dG = u0 * (-mu * sh * eC - (wn + k) * ch * eS) + v0 * (-ch * eC - (wn + k) * sh * eS)
        G0 = u0 * eC0 - v0 * 2 / wn * eS0
        dG0 = -u0 * (wn + k) * eS0 - v0 * eC0
        scale = self.delta / (wn**2 + 4 * mu)
        u = u0 * ch + v0 * sh + scale * (G - G0 * ch - dG0 * sh)
        udot = u0 * mu * sh + v0 * ch + scale * (dG - G0 * mu * sh - dG0 * ch)
        return u, udot

    def _u_robust(self, t):
        wn2 = self.wn**2
        D = wn2 + 4 * self.mu
        h = RESONANCE_WINDOW * wn2
        near = ca.fabs(D) < h
        # Inside the window: linear interpolation in mu between its edges; outside,
        # both evaluations are at mu itself (two evaluations instead of three).
        up, udp = self._u(ca.if_else(near, (-wn2 + h) / 4, self.mu), t)
        um, udm = self._u(ca.if_else(near, (-wn2 - h) / 4, self.mu), t)
        lam = ca.if_else(near, (D + h) / (2 * h), 0.5)
        return um + lam * (up - um), udm + lam * (udp - udm)

    def r(self, t):
        return self.osc.r(t)

    def rdot(self, t):
        return self.osc.rdot(t)

    def theta(self, t):
        """Shahbazi 2017 (55)."""
        return self._u_robust(t)[0] / self.osc.r(t)

    def thetadot(self, t):
        u, ud = self._u_robust(t)
        r = self.osc.r(t)
        return (ud - u * self.osc.rdot(t) / r) / r

    def losses(self, t):
        return 0 * t, 0 * t


def check_lossless(b: float) -> None:
    """The PB map is lossless only (Shahbazi 2017 s.3.2): raise for ``b > 0``."""
    if b != 0.0:
        raise InvalidParameterError(
            "b",
            b,
            "0 for method 'pb' (Shahbazi 2017's perturbation-based map is lossless only; "
            "use method 'um' for a damped walker)",
        )


@cache
def double_stance_function(restart: bool = True, n_newton: int = N_NEWTON) -> ca.Function:
    """The PB touchdown-to-liftoff map as a casadi Function.

    Same inputs and outputs as :func:`slipoc.maps.walking_um.double_stance_function`
    (``params[3] = b`` must be 0: the Function does not check it, the facade does).
    """
    return build_double_stance(
        PBPolar, "pb_double_stance" + ("" if restart else "_direct"), restart, n_newton=n_newton
    )
