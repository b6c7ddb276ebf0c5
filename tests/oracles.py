"""Independent oracles for the exact models (written separately on purpose).

DESIGN.md: tests are the exception to "one symbolic source". These are plain
numpy/scipy re-derivations in Cartesian coordinates, integrated with
``solve_ivp`` (DOP853) at tight tolerances, sharing no code with slipoc.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp



def cartesian_stride(m, k, l0, b, g, ya, va, theta, *, k_d=None, r_lo=None, ground=0.0,
                     rtol=1e-12, atol=1e-13):
    """Apex -> apex of the damped SLIP with the stance in Cartesian coordinates.

    Returns a dict of event states (t, x, y, dx, dy), the foot position and
    the integrated dissipation (quadrature of b ldot^2 carried as a state).
    Assumes the stride succeeds (a test oracle, not a simulator).
    """
    tight = dict(method="DOP853", rtol=rtol, atol=atol)
    k_d = k if k_d is None else k_d
    r_lo = l0 if r_lo is None else r_lo
    y_td = ground + l0 * math.cos(theta)
    t_td = math.sqrt(2 * (ya - y_td) / g)
    x_td = va * t_td
    foot = x_td + l0 * math.sin(theta)
    s0 = np.array([x_td - foot, y_td - ground, va, -g * t_td, 0.0])

    def field(kk):
        def f(t, s):
            X, Y, dx, dy, _ = s
            ln = math.hypot(X, Y)
            ld = (X * dx + Y * dy) / ln
            F = kk * (l0 - ln) - b * ld
            return [dx, dy, F * X / ln / m, F * Y / ln / m - g, b * ld * ld]
        return f

    def ldot(t, s):
        return s[0] * s[2] + s[1] * s[3]
    ldot.terminal, ldot.direction = True, 1

    comp = solve_ivp(field(k), (t_td, t_td + 50), s0, events=ldot, **tight)
    t_b, s_b = comp.t_events[0][0], comp.y_events[0][0]

    def force(t, s):
        ln = math.hypot(s[0], s[1])
        return k_d * (l0 - ln) - b * (s[0] * s[2] + s[1] * s[3]) / ln
    force.terminal, force.direction = True, -1

    def length(t, s):
        return math.hypot(s[0], s[1]) - r_lo
    length.terminal, length.direction = True, 1

    dec = solve_ivp(field(k_d), (t_b, t_b + 50), s_b, events=[force, length], **tight)
    hits = [(te[0], ye[0]) for te, ye in zip(dec.t_events, dec.y_events) if len(te)]
    t_lo, s_lo = min(hits, key=lambda h: h[0])
    x_lo, y_lo = s_lo[0] + foot, s_lo[1] + ground
    t_up = s_lo[3] / g

    def ev(t, s):
        return {"t": t, "x": s[0] + foot, "y": s[1] + ground, "dx": s[2], "dy": s[3]}

    return {
        "touchdown": ev(t_td, s0), "bottom": ev(t_b, s_b), "liftoff": ev(t_lo, s_lo),
        "apex": {"t": t_lo + t_up, "x": x_lo + s_lo[2] * t_up,
                 "y": y_lo + s_lo[3] ** 2 / (2 * g), "dx": s_lo[2], "dy": 0.0},
        "foot_x": foot, "dissipated": s_lo[4],
        "r_b": math.hypot(s_b[0], s_b[1]), "r_lo": math.hypot(s_lo[0], s_lo[1]),
    }
