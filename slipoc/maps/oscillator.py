"""Closed forms of the underdamped linear oscillator that every stance map uses.

All the seeds' radial approximations reduce to

    rddot + 2 zeta wn rdot + wn^2 r = F            (Ankarali 2010 (5), Shahbazi 2017 (19))

from an initial state ``(r0, rdot0)`` at ``t = 0``. With ``a = zeta wn``,
``wd = wn sqrt(1 - zeta^2)`` and ``r_eq = F / wn^2``:

    r(t)    = r_eq + e^{-a t} (A cos(wd t) + B sin(wd t)),
    A = r0 - r_eq,  B = (rdot0 + a A) / wd                    (Ankarali 2010 (6))
    rdot(t) = e^{-a t} (C cos(wd t) + D sin(wd t)),
    C = rdot0,      D = -a B - wd A.

Writing the solutions in this ``A, B`` form instead of the seeds' amplitude
and phase (``M``, ``phi``, ``phi_2``, ...) removes every quadrant question:
phases appear only where an event time is solved, and there through
``atan2`` with the "first root after the previous event" rule made explicit.

Every function takes and returns casadi SX (or numbers) and builds no
Function: the maps compose them into their own expression graphs.
"""

from __future__ import annotations

import math

import casadi as ca

TWO_PI = 2.0 * math.pi


class Oscillator:
    """Symbolic solution of ``rddot + 2 zeta wn rdot + wn^2 r = F`` from ``(r0, rdot0)``.

    ``zeta < 1`` is required (underdamped); the maps check it numerically and
    raise a clear error before evaluating (:func:`check_underdamped`).
    """

    def __init__(self, r0: ca.SX, rdot0: ca.SX, wn: ca.SX, zeta: ca.SX, F: ca.SX) -> None:
        self.r0, self.rdot0, self.wn, self.zeta, self.F = r0, rdot0, wn, zeta, F
        self.a = zeta * wn
        self.wd = wn * ca.sqrt(1 - zeta**2)
        self.r_eq = F / wn**2
        self.A = r0 - self.r_eq
        self.B = (rdot0 + self.a * self.A) / self.wd
        self.C = rdot0
        self.D = -self.a * self.B - self.wd * self.A

    def r(self, t: ca.SX) -> ca.SX:
        """Radial position at ``t``."""
        e = ca.exp(-self.a * t)
        return self.r_eq + e * (self.A * ca.cos(self.wd * t) + self.B * ca.sin(self.wd * t))

    def rdot(self, t: ca.SX) -> ca.SX:
        """Radial velocity at ``t``."""
        e = ca.exp(-self.a * t)
        return e * (self.C * ca.cos(self.wd * t) + self.D * ca.sin(self.wd * t))

    def r_integral(self, t: ca.SX) -> ca.SX:
        """``int_0^t (r(s) - r_eq) ds`` in closed form."""
        a, w = self.a, self.wd
        e = ca.exp(-a * t)
        c, s = ca.cos(w * t), ca.sin(w * t)
        wn2 = a**2 + w**2
        ic = (e * (-a * c + w * s) + a) / wn2  # int e^{-as} cos(ws)
        is_ = (e * (-a * s - w * c) + w) / wn2  # int e^{-as} sin(ws)
        return self.A * ic + self.B * is_

    def r_double_integral(self, t: ca.SX) -> ca.SX:
        """``int_0^t int_0^s (r(u) - r_eq) du ds`` in closed form."""
        a, w = self.a, self.wd
        wn2 = a**2 + w**2
        e = ca.exp(-a * t)
        c, s = ca.cos(w * t), ca.sin(w * t)
        # int_0^t of the antiderivatives used in r_integral.
        icc = (a * t + ((a**2 - w**2) * (e * c - 1) - 2 * a * w * e * s) / wn2) / wn2
        iss = (w * t + (2 * a * w * (e * c - 1) + (a**2 - w**2) * e * s) / wn2) / wn2
        return self.A * icc + self.B * iss

    def dissipation(self, b: ca.SX, t: ca.SX) -> ca.SX:
        """``int_0^t b rdot(s)^2 ds`` in closed form: the loss of Shahbazi 2017 (33)-(34)."""
        a, w = self.a, self.wd
        C, D = self.C, self.D
        # rdot^2 = e^{-2as} (P + Q cos(2ws) + S sin(2ws))
        P = 0.5 * (C**2 + D**2)
        Q = 0.5 * (C**2 - D**2)
        S = C * D
        e = ca.exp(-2 * a * t)
        c2, s2 = ca.cos(2 * w * t), ca.sin(2 * w * t)
        den = 4 * a**2 + 4 * w**2
        # (1 - e^{-2at}) / (2a), stable down to a = 0 (lossless legs).
        x = 2 * a * t
        i0 = ca.if_else(x > 1e-8, -ca.expm1(-x) / (2 * a + 1e-300), t * (1 - 0.5 * x))
        ic = (e * (-2 * a * c2 + 2 * w * s2) + 2 * a) / den
        is_ = (e * (-2 * a * s2 - 2 * w * c2) + 2 * w) / den
        return b * (P * i0 + Q * ic + S * is_)

    def first_rdot_zero(self) -> ca.SX:
        """First ``t > 0`` with ``rdot = 0`` crossing - to + (the bottom), for ``rdot0 < 0``.

        ``rdot ~ cos(wd t - psi)`` with ``psi = atan2(D, C)``: the zeros are at
        ``wd t = psi - pi/2 + n pi``; the first positive one is the bottom when
        the oscillator starts compressing. This is Ankarali 2010 (13) with its phase
        quadrant resolved.
        """
        psi = ca.atan2(self.D, self.C)
        u = ca.fmod(psi - math.pi / 2 + 2 * TWO_PI, math.pi)
        u = ca.if_else(u <= 0, u + math.pi, u)
        return u / self.wd

    def phase(self) -> tuple[ca.SX, ca.SX]:
        """``(M, phi)`` with ``r - r_eq = M e^{-a t} cos(wd t + phi)`` (Ankarali 2010 (8))."""
        return ca.sqrt(self.A**2 + self.B**2), ca.atan2(-self.B, self.A)


def first_phase_root(u_target: ca.SX, u_now: ca.SX | float, w: ca.SX) -> ca.SX:
    """Smallest ``dt >= 0`` with ``u_now + w dt = u_target (mod 2 pi)``.

    The rule "every event time is the first root after the previous event"
    for an event written as a phase condition.
    """
    d = ca.fmod(u_target - u_now, TWO_PI)
    d = ca.if_else(d < 0, d + TWO_PI, d)
    return d / w


def check_underdamped(name: str, zeta_value: float) -> None:
    """Raise the InvalidParameterError subclass when a map's zeta is not < 1."""
    from ..errors import InvalidParameterError

    if not zeta_value < 1.0:
        raise InvalidParameterError(
            name, zeta_value, "< 1 (the stance maps assume an underdamped leg)"
        )
