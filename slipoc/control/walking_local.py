"""A local search for the touchdown-angle policy (61): a safeguarded secant on the cost's slope.

The scan policy (:class:`~slipoc.control.walking.TouchdownPolicy`, ``search="scan"``)
costs ~42 map evaluations per decision: 26 scanned angles, then scipy's bounded Brent.
This search (``search="local"``) makes the same decision of Shahbazi 2017 (61),
``theta* = argmin |W (P(s, theta) - s*)|`` on ``(theta_lo, theta_hi]``, from a warm
start (the previous decision: the controller is called every step on nearby states)
with a few evaluations of the map *and its derivative in theta* (casadi's forward AD
through the map's closed forms and fixed Newton iterations, in the same graph).

With ``r = W (P - s*)`` and ``J = dr/dtheta`` at one angle, the search minimises
``c^2 = r.r`` (the same minimiser as ``c = |r|``, and smooth where ``r = 0``) through
its slope ``g = 2 r.J``:

* the curvature is the secant ``(g_k - g_{k-1}) / (theta_k - theta_{k-1})`` where it
  is positive, else the Gauss-Newton ``2 J.J`` (exact where the target is reachable,
  ``r = 0``; the first step's only curvature);
* the step ``-g / h`` is limited to :data:`TRUST` rad and kept inside the bracket the
  slopes' signs have found (bisection when it leaves it) and inside the bounds;
* converged: the secant step ``|g / h_sec|`` is below ``xtol / 4`` with a positive
  secant curvature (a minimiser, not a maximum: the last two slopes increase), the
  last evaluated angle returned with its exact prediction; a minimiser whose cost is
  above an angle the search evaluated before (by more than :data:`_CLIMB` relative) is
  a failure instead: the search climbed out of a lower basin, whose minimum the scan
  finds;
* failed: a map evaluation predicts a failed step (the scan's minimiser is often at the
  edge of the angles that fail, where the cost jumps to FAILED_COST: no slope vanishes
  there, and bisecting towards the edge would cost as much as the scan), a bound with
  the slope pointing out
  of the interval (a bound minimiser: over 25 deg the cost has local minima at the
  bounds, and the scan's best is often inside, so the scan decides those), or
  ``steps`` steps end unconverged.

A failed search is followed by the scan (the caller's fallback), so no decision is
worse than the scan's except where the search converges to a local minimiser other
than the scan's best: none on the VLOs of controlled walks, 5 % of random unrelated
VLOs each warm from the last (docs/codegen.md "The local search"), so it is for a
control loop, whose consecutive states are close.

The rule is one SX Function (:func:`plan_function`, :func:`update_function`) that the
Python path (:meth:`TouchdownPolicy.decide <slipoc.control.walking.TouchdownPolicy.decide>`)
calls and the generated graph (:func:`~slipoc.control.walking_function.
touchdown_policy_function` with ``search="local"``) inlines, so the two agree to
rounding.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cache

import casadi as ca
import numpy as np
import numpy.typing as npt

from .deadbeat_function import _finite
from .walking import _FLAGS  # what the scan policy's predict calls a step (one definition)

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "TRUST",
    "STATE",
    "residual_function",
    "start_function",
    "plan_function",
    "update_function",
    "search",
]

#: The largest step of the search [rad] (~2.9 deg: the cost is multimodal over 25 deg).
TRUST = 0.05
#: The stop test's fraction of xtol: the returned angle is within ~xtol/4 of the
#: minimiser, so it equals the scan's (itself within ~xtol) to the scan's tolerance.
_TOL_FRACTION = 0.25
#: A converged cost above the lowest cost evaluated before it by more than this
#: (relative, plus as much absolute) is no decision: rounding, not a climb, below it.
_CLIMB = 1e-12
#: The state: th, c, g, hg, pred (3), th_p, g_p, has_p, a, ea, b, eb, n, flag, th_new,
#: best (the lowest cost of the evaluations before the last; +inf before the second).
STATE = 18
#: Flags of the state's entry 15.
RUNNING, CONVERGED, FAILED = 0, 1, 2


def _all(conds: Sequence[ca.SX]) -> ca.SX:
    """The conjunction of the conditions ``conds`` (SX)."""
    out = conds[0]
    for c in conds[1:]:
        out = ca.logic_and(out, c)
    return out


@cache
def residual_function(method: str = "pb") -> ca.Function:
    """``(theta, vlo, target, p, w) -> (ok, cost, slope, gauss_newton, predicted)``.

    The cost of (61) ``c = |W (P(s, theta) - s*)|`` on the VLO return map ``method``
    (inputs as the scan's cost: theta [rad], vlo and target (y [m], dx, dy [m/s]),
    ``p`` the map's (m, k, l0, b, g), ``w`` the weights), the slope
    ``d(c^2)/dtheta = 2 r.J`` and the Gauss-Newton curvature ``2 J.J`` [1/rad^2 in the
    cost's units squared], by forward AD through the map. ``ok`` is 0 where the scan
    policy sees a failed step (a flag unset, dx <= 0, a non-finite value); the other
    outputs are then 0.
    """
    from ..maps import walking as MW

    F = MW.return_map_function(method)
    th, vlo, xt = ca.SX.sym("theta"), ca.SX.sym("vlo", 3), ca.SX.sym("target", 3)
    p, w = ca.SX.sym("p", 5), ca.SX.sym("w", 3)
    o = F(vlo=vlo, params=ca.vertcat(p, 0), inputs=ca.vertcat(th, p[1]))
    s = o["s_vlo"]
    r = w * (s[1:] - xt)
    J = ca.jacobian(r, th)
    vals = ca.vertcat(ca.norm_2(r), 2.0 * ca.dot(r, J), 2.0 * ca.dot(J, J), s[1:])
    ok = _all([_finite(vals), s[2] > 0] + [o[n] > 0.5 for n in _FLAGS])
    # A NaN must not leak through the 0 weight of an SX if_else: replaced first.
    safe = ca.if_else(ok, vals, ca.DM.zeros(vals.numel()), True)
    return ca.Function(
        f"walking_policy_residual_{method}",
        [th, vlo, xt, p, w],
        [ok, safe[0], safe[1], safe[2], safe[3:6]],
        ["theta", "vlo", "target", "p", "w"],
        ["ok", "cost", "slope", "gauss_newton", "predicted"],
        {"cse": True},
    )


@cache
def update_function() -> ca.Function:
    """``(state, ok, cost, slope, gauss_newton, predicted) -> state``: the evaluation at
    the state's planned angle (entry 16) recorded (the first one too: the state from
    :func:`start_function`); a failed step predicted there ends the search."""
    s = ca.SX.sym("state", STATE)
    ok, c, g, hg = (ca.SX.sym(n) for n in ("ok", "cost", "slope", "gauss_newton"))
    pred = ca.SX.sym("predicted", 3)
    flag = ca.if_else(ok > 0.5, s[15], FAILED)
    best = ca.if_else(s[14] > 0, ca.fmin(s[17], s[1]), s[17])  # the evaluations before
    new = ca.vertcat(
        s[16], c, g, hg, pred, s[0], s[2], s[14] > 0, s[10:14], s[14] + 1, flag, s[16], best
    )
    return ca.Function(
        "walking_policy_local_update",
        [s, ok, c, g, hg, pred],
        [new],
        ["state", "ok", "cost", "slope", "gauss_newton", "predicted"],
        ["evaluated"],
    )


@cache
def start_function() -> ca.Function:
    """``(previous, lower, upper) -> state``: the state before the first evaluation, planned
    at the warm start ``previous`` clipped to the bounds, the bracket the bounds [rad]."""
    prev, lo, hi = ca.SX.sym("previous"), ca.SX.sym("lower"), ca.SX.sym("upper")
    z = ca.SX.zeros(1)
    th0 = ca.fmin(ca.fmax(prev, lo), hi)
    state = ca.vertcat(z, z, z, z, ca.SX.zeros(3), z, z, z, lo, z, hi, z, z, RUNNING, th0, ca.inf)
    return ca.Function(
        "walking_policy_local_start",
        [prev, lo, hi],
        [state],
        ["previous", "lower", "upper"],
        ["state"],
    )


@cache
def plan_function() -> ca.Function:
    """``(state, lower, upper, xtol) -> state``: the stop tests and the next angle
    (entry 16) from the last evaluation (module docstring; angles in rad)."""
    s = ca.SX.sym("state", STATE)
    lower, upper, xtol = ca.SX.sym("lower"), ca.SX.sym("upper"), ca.SX.sym("xtol")
    th, g, hg, th_p, g_p, has_p = s[0], s[2], s[3], s[7], s[8], s[9]
    a, ea, b, eb = s[10], s[11], s[12], s[13]
    d = th - th_p
    secant = ca.if_else(ca.logic_and(has_p > 0.5, d != 0), (g - g_p) / ca.if_else(d == 0, 1, d), 0)
    # The slope's sign brackets the (local) minimiser: below th where g > 0, above where g < 0.
    a, ea = ca.if_else(g < 0, ca.fmax(a, th), a), ca.if_else(g < 0, 1, ea)
    b, eb = ca.if_else(g > 0, ca.fmin(b, th), b), ca.if_else(g > 0, 1, eb)
    h = ca.if_else(secant > 0, secant, hg)
    newton = -g / ca.if_else(h > 0, h, 1)
    step = ca.if_else(h > 0, newton, -ca.sign(g) * TRUST)
    step = ca.fmin(ca.fmax(step, -TRUST), TRUST)
    new = th + step
    # Beyond an evaluated bracket end: bisect towards it; beyond a bound: the bound.
    new = ca.if_else(new > b, ca.if_else(eb > 0.5, 0.5 * (th + b), b), new)
    new = ca.if_else(new < a, ca.if_else(ea > 0.5, 0.5 * (th + a), a), new)
    new = ca.fmin(ca.fmax(new, lower), upper)
    tol = _TOL_FRACTION * xtol
    interior = ca.logic_or(
        g == 0, ca.logic_and(secant > 0, ca.fabs(g) <= tol * ca.if_else(secant > 0, secant, 0))
    )
    at_lower = ca.logic_and(th <= lower, g >= 0)
    at_upper = ca.logic_and(th >= upper, g <= 0)
    # A bound minimiser is left to the scan: over 25 deg the cost has local minima at the
    # bounds that a warm start from far away stops at (the scan's best is often inside).
    bound = ca.logic_or(at_lower, at_upper)
    # A minimiser above an earlier iterate's cost is another basin's: the scan decides.
    climbed = s[1] > s[17] + _CLIMB * (1 + s[17])
    found = ca.if_else(climbed, FAILED, CONVERGED)
    verdict = ca.if_else(interior, found, ca.if_else(bound, FAILED, RUNNING))
    flag = ca.if_else(s[15] == RUNNING, verdict, s[15])
    out = ca.vertcat(s[0:10], a, ea, b, eb, s[14], flag, new, s[17])
    return ca.Function(
        "walking_policy_local_plan",
        [s, lower, upper, xtol],
        [out],
        ["state", "lower", "upper", "xtol"],
        ["planned"],
    )


class _Rule:
    """The rule's three Functions as single-call paths (one set per process)."""

    def __init__(self) -> None:
        from ..codegen import FastCall

        self.start = FastCall(start_function())
        self.plan = FastCall(plan_function())
        self.update = FastCall(update_function())


@cache
def _rule() -> _Rule:
    return _Rule()


def search(
    evaluate: Callable[[float], tuple[float, float, float, float, FloatArray]],
    previous: float,
    lower: float,
    upper: float,
    xtol: float,
    steps: int,
) -> FloatArray:
    """The search in Python: the final state (:data:`STATE` long; entry 15 the flag,
    :data:`CONVERGED` with the angle in entry 0, its cost in 1, its prediction in 4:7,
    the evaluations in 14). ``evaluate(theta)`` returns :func:`residual_function`'s
    outputs; at most ``steps + 1`` evaluations (the start, then ``steps``)."""
    rule = _rule()
    state = rule.start(previous, lower, upper)[0].copy()
    for _ in range(steps + 1):
        ok, c, g, hg, pred = evaluate(float(state[16]))
        state = rule.update(state, ok, c, g, hg, pred)[0].copy()
        if state[15] != RUNNING:
            break
        state = rule.plan(state, lower, upper, xtol)[0].copy()
        if state[15] != RUNNING:
            break
    return state
