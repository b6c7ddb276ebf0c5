"""First event roots inside an expression graph: fixed scan + Hermite start + Newton.

The walking maps (Shahbazi 2017) solve every event without a closed form (the
hind-leg liftoff (57), the touchdown (56), the VLO) as the first ``+ to -``
root after the previous event, with a fixed number of operations so that the
maps stay casadi expression graphs (code-generatable, differentiable).
"""

from __future__ import annotations

import casadi as ca

#: Scan points and Newton steps of :func:`first_root`; the first momentum iteration
#: only feeds the corrections and takes fewer. benchmarks/accuracy_walking.py measures
#: the final liftoff against the first root of the same residual (dense scan +
#: brentq) on 300 Shahbazi 2017-domain runs: from the Hermite start 1 step leaves up to
#: 2e-7 s, 2 steps 1e-12 s, 3 round-off (2e-15 s). Grazing events (a residual that
#: barely crosses zero, found by the hypothesis test of tests/test_walking_maps.py)
#: take bisection steps and need up to 5 for 1e-7 s: hence 5.
N_SCAN = 16
N_NEWTON = 5
N_NEWTON_FIRST = 2
N_SCAN_FIRST = 12


def _hermite(lo, hi, f0, f1, d0, d1):
    """Coefficients (in ``s = (t - lo)/h``) of the cubic Hermite interpolant of a cell."""
    h = hi - lo
    return (f0, h * d0, 3 * (f1 - f0) - h * (2 * d0 + d1), 2 * (f0 - f1) + h * (d0 + d1))


def _cubic(c, s):
    return c[0] + s * (c[1] + s * (c[2] + s * c[3])), c[1] + s * (2 * c[2] + 3 * s * c[3])


def _hermite_root(lo, hi, f0, f1, d0, d1, steps=3):
    """Root of the cubic Hermite interpolant of a bracketing cell (the Newton start).

    Values and slopes at both ends come from the scan; a few Newton steps on
    the cubic, from the secant point, cost no residual evaluation and start the
    real iteration within O(h^4) of the root.
    """
    c = _hermite(lo, hi, f0, f1, d0, d1)
    s = f0 / (f0 - f1)
    for _ in range(steps):
        p, dp = _cubic(c, s)
        s = ca.fmin(ca.fmax(s - ca.if_else(dp != 0, p / dp, 0), 0), 1)
    return lo + (hi - lo) * s


def _hermite_min(lo, hi, f0, f1, d0, d1):
    """``(t_min, p_min)``: the interior minimum of the cell's Hermite cubic.

    For a cell whose ends are both positive but whose slopes go from - to +
    the cubic has one minimum inside, where ``p' = a1 + 2 a2 s + 3 a3 s^2 = 0``
    and ``p'' > 0``: ``s = -a1 / (a2 + sqrt(a2^2 - 3 a1 a3))`` (the conjugate
    form, finite as ``a3 -> 0``). ``p_min < 0`` flags a dip below zero
    narrower than the scan cell (a grazing event the scan alone would miss).
    """
    c = _hermite(lo, hi, f0, f1, d0, d1)
    den = c[2] + ca.sqrt(ca.fmax(c[2] ** 2 - 3 * c[1] * c[3], 0))
    s = ca.fmin(ca.fmax(ca.if_else(den > 0, -c[1] / den, 0.5), 0), 1)
    return lo + (hi - lo) * s, _cubic(c, s)[0]


def first_root(fun, args, t_max, n_scan=N_SCAN, n_newton=N_NEWTON, grazing=True):
    """First ``+ to -`` sign change of a residual in ``(0, t_max]``, as SX.

    ``fun(t, *args)`` returns the residual and its time derivative
    (:func:`residual_function`). A uniform scan of ``n_scan + 1`` points
    brackets the first change. A cell whose ends are positive but whose
    slopes turn from - to + is checked for a dip below zero between the scan
    points (a grazing event): the minimum of the cell's cubic Hermite
    interpolant is evaluated, and if the residual is negative there the dip's
    descending half is the bracket. The root of the bracket's Hermite cubic
    starts ``n_newton`` safeguarded Newton steps (bisection when Newton would
    leave the shrinking bracket). A dip the cubic does not show can still be
    missed; benchmarks/accuracy_walking.py counts such later roots. ``grazing``
    False skips the dip check (the UM's first iteration, which only feeds the
    momentum update).

    Returns
    -------
    t, found, value, (lo, hi) : SX
        The root, 1 if a sign change was bracketed (else 0 and ``t = t_max``),
        the residual at ``t`` (the convergence measure) and the bracket.
    """

    def f(t):
        return fun(t, *args)

    ts = [t_max * i / n_scan for i in range(n_scan + 1)]
    evals = [f(t) for t in ts]
    vals, ders = [e[0] for e in evals], [e[1] for e in evals]
    # Backwards, so that the first event wins: the first crossing ...
    lo, hi, flo, fhi, dlo, dhi, found = t_max, t_max, 1.0, -1.0, 0.0, 0.0, 0
    # ... and the first cell that crosses or may dip.
    dip, d_lo, d_hi, d_flo, d_fhi, d_dlo, d_dhi = 0, t_max, t_max, 1.0, 1.0, 0.0, 0.0
    for i in range(n_scan - 1, -1, -1):
        cross = ca.logic_and(vals[i] > 0, vals[i + 1] <= 0)
        lo, hi = ca.if_else(cross, ts[i], lo), ca.if_else(cross, ts[i + 1], hi)
        flo, fhi = ca.if_else(cross, vals[i], flo), ca.if_else(cross, vals[i + 1], fhi)
        dlo, dhi = ca.if_else(cross, ders[i], dlo), ca.if_else(cross, ders[i + 1], dhi)
        found = ca.if_else(cross, 1, found)
        if not grazing:
            continue
        turn = ca.logic_and(
            ca.logic_and(vals[i] > 0, vals[i + 1] > 0), ca.logic_and(ders[i] < 0, ders[i + 1] > 0)
        )
        _, p_min = _hermite_min(ts[i], ts[i + 1], vals[i], vals[i + 1], ders[i], ders[i + 1])
        cand = ca.logic_and(turn, p_min < 0)
        ev = ca.logic_or(cross, cand)
        dip = ca.if_else(ev, cand, dip)
        d_lo, d_hi = ca.if_else(ev, ts[i], d_lo), ca.if_else(ev, ts[i + 1], d_hi)
        d_flo, d_fhi = ca.if_else(ev, vals[i], d_flo), ca.if_else(ev, vals[i + 1], d_fhi)
        d_dlo, d_dhi = ca.if_else(ev, ders[i], d_dlo), ca.if_else(ev, ders[i + 1], d_dhi)
    if grazing:
        # A candidate dip before the first crossing: the residual at the cubic's minimum.
        t_m, _ = _hermite_min(d_lo, d_hi, d_flo, d_fhi, d_dlo, d_dhi)
        f_m, df_m = f(t_m)
        use = ca.logic_and(dip, f_m <= 0)
        lo, hi = ca.if_else(use, d_lo, lo), ca.if_else(use, t_m, hi)
        flo, fhi = ca.if_else(use, d_flo, flo), ca.if_else(use, f_m, fhi)
        dlo, dhi = ca.if_else(use, d_dlo, dlo), ca.if_else(use, df_m, dhi)
        found = ca.if_else(use, 1, found)
    t = _hermite_root(lo, hi, flo, fhi, dlo, dhi)
    for _ in range(n_newton):
        # Safeguarded: the sign at t shrinks the bracket; a Newton point outside it
        # (a flat residual near a tangency) is replaced by the bisection point.
        v, dv = f(t)
        lo = ca.if_else(v > 0, t, lo)
        hi = ca.if_else(v > 0, hi, t)
        t_new = t - ca.if_else(dv != 0, v / dv, 0)
        t = ca.if_else(ca.logic_and(t_new >= lo, t_new <= hi), t_new, 0.5 * (lo + hi))
    return t, found, f(t)[0], (lo, hi)
