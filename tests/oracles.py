"""Independent oracles for the exact models (written separately on purpose).

DESIGN.md: tests are the exception to "one symbolic source". These are plain
numpy/scipy re-derivations in Cartesian coordinates, integrated with
``solve_ivp`` (DOP853) at tight tolerances, sharing no code with slipoc.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def cartesian_stride(
    m, k, l0, b, g, ya, va, theta, *, k_d=None, r_lo=None, ground=0.0, rtol=1e-12, atol=1e-13
):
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
    hits = [(te[0], ye[0]) for te, ye in zip(dec.t_events, dec.y_events, strict=True) if len(te)]
    t_lo, s_lo = min(hits, key=lambda h: h[0])
    x_lo, y_lo = s_lo[0] + foot, s_lo[1] + ground
    t_up = s_lo[3] / g

    def ev(t, s):
        return {"t": t, "x": s[0] + foot, "y": s[1] + ground, "dx": s[2], "dy": s[3]}

    return {
        "touchdown": ev(t_td, s0),
        "bottom": ev(t_b, s_b),
        "liftoff": ev(t_lo, s_lo),
        "apex": {
            "t": t_lo + t_up,
            "x": x_lo + s_lo[2] * t_up,
            "y": y_lo + s_lo[3] ** 2 / (2 * g),
            "dx": s_lo[2],
            "dy": 0.0,
        },
        "foot_x": foot,
        "dissipated": s_lo[4],
        "r_b": math.hypot(s_b[0], s_b[1]),
        "r_lo": math.hypot(s_lo[0], s_lo[1]),
    }


def cartesian_step(m, k, l0, b, g, y_v, v, theta, *, k_after=None, rtol=1e-12, atol=1e-13):
    """VLO -> VLO of the bipedal SLIP (Shahbazi 2017 (1)) on level ground, Cartesian.

    Single stance on the hind foot at x = 0 until ``y`` falls through ``l0 cos(theta)``
    (56), double stance with stiffness k until the virtual bottom (the closest approach
    to the feet's midpoint, s.6.2) and ``k_after`` from there (63) until the hind leg's
    force falls through zero (57), single stance on the fore foot until ``x`` passes it.
    Each leg in contact pushes with ``k (l0 - l) - b ldot`` along itself. Returns the
    event states (t, x, y, dx, dy) of touchdown, virtual bottom, liftoff and the next
    VLO. Assumes the step succeeds with the virtual bottom before the liftoff (a test
    oracle, not a simulator).
    """
    opts = dict(method="DOP853", rtol=rtol, atol=atol)
    k_after = k if k_after is None else k_after

    def force(s, foot, kk):
        X = s[0] - foot
        ln = math.hypot(X, s[1])
        return kk * (l0 - ln) - b * (X * s[2] + s[1] * s[3]) / ln, X / ln, s[1] / ln

    def field(feet, kk):
        def f(t, s):
            ax, ay = 0.0, -g
            for foot in feet:
                F, cx, cy = force(s, foot, kk)
                ax, ay = ax + F * cx / m, ay + F * cy / m
            return [s[2], s[3], ax, ay]

        return f

    def run(f, s, t, ev, direction):
        ev.terminal, ev.direction = True, direction
        r = solve_ivp(f, (t, t + 5.0), s, events=ev, **opts)
        return r.t_events[0][0], r.y_events[0][0]

    def state(t, s):
        return {"t": t, "x": s[0], "y": s[1], "dx": s[2], "dy": s[3]}

    y_td = l0 * math.cos(theta)
    t1, s1 = run(field([0.0], k), [0.0, y_v, v, 0.0], 0.0, lambda _t, s: s[1] - y_td, -1)
    x_f = s1[0] + l0 * math.sin(theta)
    x_mid = 0.5 * x_f
    t2, s2 = run(field([0.0, x_f], k), s1, t1, lambda _t, s: (s[0] - x_mid) * s[2] + s[1] * s[3], 1)
    hind = lambda _t, s: force(s, 0.0, k_after)[0]  # noqa: E731
    t3, s3 = run(field([0.0, x_f], k_after), s2, t2, hind, -1)
    t4, s4 = run(field([x_f], k_after), s3, t3, lambda _t, s: s[0] - x_f, 1)
    return {
        "touchdown": state(t1, s1),
        "virtual_bottom": state(t2, s2),
        "liftoff": state(t3, s3),
        "vlo_next": state(t4, s4),
        "x_fore": x_f,
    }


def stance_statuses_batch(
    m, k, b, g, l0, ya, va, theta, *, r_min_frac=0.05, steps_per_period=4000, periods=2.0
):
    """Statuses of many running strides from a fixed-step RK4 of the Cartesian stance.

    Vectorised over cases (arrays of equal length; ``k_d = k`` and the liftoff
    length ``l0``, so the stiffness switch at bottom changes nothing and the
    bottom is only a marker). Each case takes ``steps_per_period`` steps per
    undamped period ``2 pi sqrt(m / k)``, about 50x finer than the adaptive
    simulator's steps, and every criterion is tested at every step, so the
    oracle sees crossings that come and go within one simulator step.
    Returns a dict of arrays: ``status`` (the pinned definitions of
    docs/conventions.md: "backward" when dx falls to zero or below before
    liftoff), ``borderline`` (a decision within the oracle's resolution: two
    first crossings within 2 steps of each other, a forward-speed minimum
    within 1e-6 m/s of zero, a liftoff vertical speed within 1e-6 m/s of zero,
    or no end within the horizon) and ``min_dx``.
    """
    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (m, k, b, ya, va, theta)))
    m, k, b, ya, va, theta = (a.copy() for a in arrs)
    n = m.size
    h = 2 * np.pi * np.sqrt(m / k) / steps_per_period
    t_td = np.sqrt(2 * (ya - l0 * np.cos(theta)) / g)
    s = np.stack([-l0 * np.sin(theta), l0 * np.cos(theta), va, -g * t_td], axis=1)
    r_min = r_min_frac * l0

    def rhs(s):
        X, Y, dX, dY = s.T
        r = np.hypot(X, Y)
        F = k * (l0 - r) - b * (X * dX + Y * dY) / r
        return np.stack([dX, dY, F * X / (m * r), F * Y / (m * r) - g], axis=1)

    def monitors(s):
        X, Y, dX, dY = s.T
        r = np.hypot(X, Y)
        rd = (X * dX + Y * dY) / r
        return {
            "rdot": rd,
            "force": k * (l0 - r) - b * rd,
            "length": r - l0,
            "height": Y,
            "collapse": r - r_min,
            "dx": dX,
        }

    inf = np.full(n, np.inf)
    first = {
        name: inf.copy()
        for name in ("bottom", "liftoff", "recompress", "fell", "collapse", "backward")
    }
    decompressing = np.zeros(n, dtype=bool)
    done = np.zeros(n, dtype=bool)
    min_dx = va.copy()
    dy_lo = np.full(n, np.nan)
    t_end = np.full(n, np.inf)
    g_old = monitors(s)
    hh = h[:, None]
    for i in range(int(steps_per_period * periods)):
        k1 = rhs(s)
        k2 = rhs(s + 0.5 * hh * k1)
        k3 = rhs(s + 0.5 * hh * k2)
        k4 = rhs(s + hh * k3)
        s_new = s + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        g_new = monitors(s_new)
        live = ~done
        t_new = (i + 1) * h

        def mark(name, cond, live=live, t_new=t_new):  # called in this iteration only
            hit = live & cond & np.isinf(first[name])
            first[name][hit] = t_new[hit]
            return hit

        mark("bottom", ~decompressing & (g_old["rdot"] < 0) & (g_new["rdot"] >= 0))
        decompressing |= np.isfinite(first["bottom"])
        lo = mark(
            "liftoff",
            decompressing
            & (
                ((g_old["force"] > 0) & (g_new["force"] <= 0))
                | ((g_old["length"] < 0) & (g_new["length"] >= 0))
            ),
        )
        rc = mark("recompress", decompressing & ~lo & (g_old["rdot"] > 0) & (g_new["rdot"] <= 0))
        fl = mark("fell", (g_old["height"] > 0) & (g_new["height"] <= 0))
        cl = mark("collapse", (g_old["collapse"] > 0) & (g_new["collapse"] <= 0))
        mark("backward", (g_old["dx"] > 0) & (g_new["dx"] <= 0))
        min_dx = np.where(live, np.minimum(min_dx, g_new["dx"]), min_dx)
        dy_lo = np.where(lo, s_new[:, 3], dy_lo)
        ended = live & (lo | rc | fl | cl)
        t_end[ended] = t_new[ended]
        done |= ended
        s = np.where(live[:, None], s_new, s)
        g_old = g_new
        if done.all():
            break

    status = np.full(n, "ok", dtype=object)
    order = ("backward", "fell", "collapse", "recompress", "liftoff")
    names = {
        "backward": "backward",
        "fell": "fell",
        "collapse": "leg_collapsed",
        "recompress": "no_liftoff",
        "liftoff": "ok",
    }
    times = np.stack([first[o] for o in order], axis=1)
    which = np.argmin(times, axis=1)
    for j, o in enumerate(order):
        status[which == j] = names[o]
    status[(status == "ok") & (dy_lo <= 0)] = "no_flight"
    srt = np.sort(times, axis=1)
    borderline = ((srt[:, 1] - srt[:, 0]) <= 2 * h) | ~done
    borderline |= np.abs(min_dx) < 1e-6
    borderline |= (status == "ok") & (np.abs(dy_lo) < 1e-6)
    return {"status": status, "borderline": borderline, "min_dx": min_dx, "t_end": t_end}


def walking_statuses_batch(
    m, k, b, g, l0, y0, v0, theta, *, l_min_frac=0.05, steps_per_period=3000, periods=6.0
):
    """Statuses of many walking steps (VLO to VLO) from a fixed-step RK4, vectorised.

    Cartesian mass with two massless spring-damper legs (force
    ``k (l0 - l) - b ldot`` along each leg in contact, feet on the ground at
    y = 0): single stance on the hind foot at x = 0 until ``y`` falls through
    ``l0 cos(theta)`` (the swing leg touches down stretched), double stance
    until the hind leg's force falls through zero, single stance on the fore
    foot until ``x`` passes it (the next VLO). Phase switches are located by
    secant corrections of a partial RK4 step; failure criteria are tested at
    every step. Returns ``status`` and ``borderline`` (two crossings within 2
    steps of each other, a forward-speed minimum within 1e-6 m/s of zero, or no
    end within the horizon) as arrays.
    """
    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (m, k, b, y0, v0, theta)))
    m, k, b, y0, v0, theta = (a.copy() for a in arrs)
    n = m.size
    h = 2 * np.pi * np.sqrt(m / k) / steps_per_period
    y_td = l0 * np.cos(theta)
    l_min = l_min_frac * l0
    s = np.stack([np.zeros(n), y0, v0, np.zeros(n)], axis=1)
    x_f = np.zeros(n)
    phase = np.zeros(n, dtype=int)  # 0 SS hind, 1 DS, 2 SS fore, 3 ended
    every = np.ones(n, dtype=bool)

    def legs(s, foot, sel):
        X = s[:, 0] - foot
        length = np.hypot(X, s[:, 1])
        rate = (X * s[:, 2] + s[:, 1] * s[:, 3]) / length
        return length, k[sel] * (l0 - length) - b[sel] * rate, X

    def rhs(s, sel):
        ph = phase[sel]
        lh, fh, Xh = legs(s, 0.0, sel)
        lf, ff, Xf = legs(s, x_f[sel], sel)
        wh = np.where(ph <= 1, fh / lh, 0.0)
        wf = np.where(ph >= 1, ff / lf, 0.0)
        return np.stack(
            [s[:, 2], s[:, 3], (wh * Xh + wf * Xf) / m[sel], (wh + wf) * s[:, 1] / m[sel] - g],
            axis=1,
        )

    def rk4(s, sel, dt):
        dt = dt[:, None]
        k1 = rhs(s, sel)
        k2 = rhs(s + 0.5 * dt * k1, sel)
        k3 = rhs(s + 0.5 * dt * k2, sel)
        k4 = rhs(s + dt * k3, sel)
        return s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def monitors(s, sel):
        lh, fh, _ = legs(s, 0.0, sel)
        lf, ff, _ = legs(s, x_f[sel], sel)
        return {
            "td": s[:, 1] - y_td[sel],
            "fh": fh,
            "ff": ff,
            "over": s[:, 0] - x_f[sel],
            "height": s[:, 1],
            "ch": lh - l_min,
            "cf": lf - l_min,
            "dx": s[:, 2],
        }

    # failure criteria per phase, all crossing from + to -
    fails = {
        0: [("fh", "airborne"), ("height", "fell"), ("ch", "leg_collapsed"), ("dx", "backward")],
        1: [
            ("ff", "fore_liftoff"),
            ("height", "fell"),
            ("ch", "leg_collapsed"),
            ("cf", "leg_collapsed"),
            ("dx", "backward"),
        ],
        2: [("ff", "airborne"), ("height", "fell"), ("cf", "leg_collapsed"), ("dx", "backward")],
    }
    status = np.full(n, "", dtype=object)
    near = np.zeros(n, dtype=bool)
    last_cross = np.full(n, -10)
    min_dx = v0.copy()
    g_old = monitors(s, every)
    for i in range(int(steps_per_period * periods)):
        live = phase < 3
        if not live.any():
            break
        s_new = rk4(s, every, h)
        g_new = monitors(s_new, every)
        crossings = []
        for ph, crits in fails.items():
            for name, st in crits:
                crossings.append(
                    (live & (phase == ph) & (g_old[name] > 0) & (g_new[name] <= 0), st)
                )
        over = (g_old["over"] < 0) & (g_new["over"] >= 0)
        crossings.append((live & (phase == 1) & over, "no_vlo"))
        crossings.append((live & (phase == 2) & over, "ok"))
        td = live & (phase == 0) & (g_old["td"] > 0) & (g_new["td"] <= 0)
        lo = live & (phase == 1) & (g_old["fh"] > 0) & (g_new["fh"] <= 0)
        n_cross = td.astype(int) + lo
        for mask, _ in crossings:
            n_cross = n_cross + mask
        any_cross = n_cross > 0
        near |= (n_cross > 1) | (any_cross & (i - last_cross <= 2))
        last_cross = np.where(any_cross, i, last_cross)
        for mask, st in crossings:
            status[mask & (status == "")] = st
        ended = live & (status != "")
        min_dx = np.where(live, np.minimum(min_dx, g_new["dx"]), min_dx)
        for sw, key in ((td & ~ended, "td"), (lo & ~ended, "fh")):
            if not sw.any():
                continue
            lo_f, hi_f = np.zeros(sw.sum()), np.ones(sw.sum())
            g_lo, g_hi = g_old[key][sw], g_new[key][sw]
            for _ in range(30):  # regula falsi (Illinois) on the partial step's fraction
                frac = lo_f + (hi_f - lo_f) * g_lo / (g_lo - g_hi)
                gp = monitors(rk4(s[sw], sw, frac * h[sw]), sw)[key]
                pos = gp > 0
                lo_f, g_lo = np.where(pos, frac, lo_f), np.where(pos, gp, g_lo * 0.5)
                hi_f, g_hi = np.where(pos, hi_f, frac), np.where(pos, g_hi * 0.5, gp)
            s_new[sw] = rk4(s[sw], sw, frac * h[sw])
            if key == "td":
                x_f[sw] = s_new[sw, 0] + l0 * np.sin(theta[sw])
            phase[sw] += 1
        phase[ended] = 3
        s = np.where(live[:, None], s_new, s)
        g_old = monitors(s, every)
    near |= phase < 3
    near |= np.abs(min_dx) < 1e-6
    return {"status": status, "borderline": near, "min_dx": min_dx}
