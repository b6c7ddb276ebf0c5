"""The walking controllers of Shahbazi 2017 as casadi Functions (generated as allocation-free C).

:class:`~slipoc.control.walking.TouchdownPolicy` (Shahbazi 2017 (61)) and
:class:`~slipoc.control.walking.EnergyRegulator` (Shahbazi 2017 (62)-(63)) run
Python around compiled maps. Here each decision is one expression graph, so a
control computer without Python runs it from the generated C, with the status
codes of :data:`~slipoc.control.deadbeat_function.STATUS_CODES`.

**Touchdown-angle policy (61)**, :func:`touchdown_policy_function`: the Python
algorithm step for step,

* the scan: the cost ``|W (P(s, theta) - s*)|`` (``FAILED_COST`` where the map
  predicts a failed step) at ``n_scan`` angles spaced as ``numpy.linspace``
  spaces them, as *one* ``map``ped call of the map (one copy in the C, a loop);
* the first smallest scanned cost picks the bracket (the two cells beside it);
* the refinement: scipy's bounded Brent search (``minimize_scalar(method=
  "bounded")``: parabolic steps safeguarded by golden-section steps, the same
  termination test on ``xtol``; the transcription of
  :mod:`slipoc.control.brent_graph`) as a ``fold`` of ``max_refine``
  short-circuit iterations, so once the test holds the remaining ones cost a
  branch and the angles are those the Python search tries;
* the scanned best point is kept if the search ends above it, as in Python.

**Stiffness update (63)**, :func:`energy_regulator_function`:
``k' = k + 2 (E_v0 - E_v) / ((l0 - l_h)^2 + (l0 - l_f)^2)`` with ``E_v`` the
next-VLO energy that Shahbazi 2017's H (62) (:func:`~slipoc.control.walking_maps.
vb_to_vlo_function`) predicts from the virtual bottom, ``iterations`` times,
clipped to the stiffness bounds.

Both screen their inputs first: a NaN, an infinity or a value out of range
returns ``STATUS_CODES["bad_input"]`` with zero outputs and no map evaluated.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import casadi as ca
import numpy as np

from ..errors import InvalidParameterError
from ..validation import check_choice
from . import walking_local as WL
from .brent_graph import CORE, GOLDEN, brent_initial, brent_running, brent_step
from .deadbeat_function import STATUS_CODES, _finite
from .walking import _FLAGS, FAILED_COST, TouchdownPolicyOptions
from .walking_local import _all
from .walking_maps import vb_to_vlo_function

__all__ = [
    "POLICY_MEANINGS",
    "REGULATOR_MEANINGS",
    "touchdown_policy_function",
    "energy_regulator_function",
]

#: What each code means for the touchdown-angle decision (61).
POLICY_MEANINGS = {
    "ok": "interior minimiser of (61): the Python policy's status ok",
    "saturated": "the minimiser is within 2 xtol of an angle bound (Python: at_bound)",
    "not_converged": "the Brent search used its max_refine steps before its tolerance test "
    "held; the best angle found is returned",
    "infeasible": "the map predicts a failed step at every scanned angle (Python: failed): "
    "the angle is the input previous, predicted and residual are 0",
    "bad_input": "an input is NaN, infinite or out of range: every output but status is 0",
}

#: What each code means for the stiffness update (63).
REGULATOR_MEANINGS = {
    "ok": "k' from (63), inside the stiffness bounds",
    "saturated": "k' from (63) clipped to a stiffness bound (Python: clipped)",
    "infeasible": "H finds no liftoff or no next VLO: k' = k (Python: failed)",
    "bad_input": "an input is NaN, infinite or out of range (a leg longer than l0, or "
    "neither compressed: not a double-stance virtual bottom): every output but status is 0",
}

#: The scan starts this far above the open lower bound, as TouchdownPolicy does [rad].
_OPEN = 1e-6


def _all_mx(conds: Sequence[ca.MX]) -> ca.MX:
    out = conds[0]
    for c in conds[1:]:
        out = ca.logic_and(out, c)
    return out


def _cost_function(method: str) -> ca.Function:
    """``(theta, vlo, target, p, w) -> (cost, predicted)``: one map call and (61)'s cost.

    The cost is FAILED_COST where the Python policy's ``predict`` sees a failed
    step (a flag unset, dx <= 0 or a non-finite state); ``predicted`` is then 0.
    """
    from ..maps import walking as MW

    F = MW.return_map_function(method)
    th, vlo, xt = ca.SX.sym("theta"), ca.SX.sym("vlo", 3), ca.SX.sym("target", 3)
    p, w = ca.SX.sym("p", 5), ca.SX.sym("w", 3)
    # The map's params (WalkingParams: the collapse length is not read by the map) and
    # inputs (StepInputs: no stiffness update).
    o = F(vlo=vlo, params=ca.vertcat(p, 0), inputs=ca.vertcat(th, p[1]))
    s = o["s_vlo"]
    # s_vlo is (x, y, dx, dy): the Python policy asks for a forward speed dx > 0.
    ok = _all([_finite(s), s[2] > 0] + [o[n] > 0.5 for n in _FLAGS])
    c = ca.norm_2(w * (s[1:] - xt))
    ok = ca.logic_and(ok, _finite(c))
    # Both branches are finite: a NaN map output must not leak through the 0 weight of
    # the SX if_else, so it is replaced first.
    safe = ca.if_else(ok, s[1:], ca.DM.zeros(3), True)
    return ca.Function(
        f"walking_policy_cost_{method}",
        [th, vlo, xt, p, w],
        [ca.if_else(ok, c, FAILED_COST, True), safe],
        ["theta", "vlo", "target", "p", "w"],
        ["cost", "predicted"],
        {"cse": True},
    )


#: Inputs of the policy decision (name, size).
_POLICY_INPUTS = (
    ("vlo", 3),
    ("target", 3),
    ("params", 6),  # slipoc.models.walking.WalkingParams.NAMES
    ("weights", 3),
    ("bounds", 2),
    ("previous", 1),
    ("xtol", 1),
)

#: The refinement's constants: vlo, target, the map's p, weights, xtol.
_CTX = 3 + 3 + 5 + 3 + 1


def _refinement(cost: ca.Function, max_refine: int) -> ca.Function:
    """``(state, ctx) -> state``: ``max_refine`` short-circuit Brent steps (the state
    :data:`~slipoc.control.brent_graph.CORE` long, then the prediction at the best angle;
    ``ctx`` :data:`_CTX` long)."""

    def evaluate(u: ca.MX, c: ca.MX) -> tuple[ca.MX, ca.MX]:
        fu, pu = cost(u, c[0:3], c[3:6], c[6:11], c[11:14])
        return fu, pu

    move = brent_step("walking_policy_brent", evaluate, _CTX, lambda c: c[14], n_payload=3)
    st, ctx = ca.MX.sym("state", CORE + 3), ca.MX.sym("ctx", _CTX)
    ss, xs = ca.SX.sym("state", CORE + 3), ca.SX.sym("xtol")
    running = ca.Function("walking_policy_brent_running", [ss, xs], [brent_running(xs, ss)])
    keep = ca.Function("walking_policy_brent_keep", [st, ctx], [st])
    switch = ca.Function.if_else("walking_policy_brent", move, keep)
    body = ca.Function(
        "walking_policy_brent_step", [st, ctx], [switch(running(st, ctx[14]), st, ctx)]
    )
    return body.fold(max_refine)


@cache
def touchdown_policy_function(
    method: str = "pb",
    n_scan: int = 26,
    max_refine: int = 60,
    search: str = "scan",
    local_steps: int = 8,
) -> ca.Function:
    """The decision (61) ``(vlo, target, params, weights, bounds, previous, xtol)
    -> (touchdown_angle, status, residual, predicted, evaluations)``.

    :meth:`TouchdownPolicy.decide <slipoc.control.walking.TouchdownPolicy.decide>`
    (Shahbazi 2017 (61)) on the VLO return map ``method`` (``"pb"``, the seed's,
    or ``"um"``) as a graph (module docstring). Inputs: ``vlo`` (y [m], dx, dy
    [m/s]), ``target`` the desired next VLO, ``params`` the
    :class:`~slipoc.models.walking.WalkingParams` vector (m, k, l0, b, g,
    collapse_length; the PB map is lossless, so b is set to 0 as the Python policy
    does; the map is evaluated with no stiffness update, Shahbazi 2017 (63)), ``weights`` W of
    (61), ``bounds`` (theta_lo, theta_hi] [rad from the vertical], ``previous``
    the angle applied when every scanned angle fails (the last decision; the
    middle of the bounds at first) [rad], ``xtol`` the Brent tolerance [rad].
    Outputs: ``touchdown_angle`` [rad], ``status`` (:data:`POLICY_MEANINGS`),
    ``residual`` (the weighted error norm at the angle), ``predicted`` (the
    map's next VLO there), ``evaluations`` (map calls, as the Python count).

    ``n_scan`` is the scan's size (a build-time constant: it fixes the graph);
    ``max_refine`` bounds the Brent steps (bracket of two scan cells over
    ``xtol``: about 20 golden-section steps at worst for 26 angles over 25 deg and
    ``xtol = 1e-6``; Brent's safeguard may double that).

    ``search="local"`` (:class:`~slipoc.control.walking.TouchdownPolicyOptions`'
    ``search``) first runs :mod:`slipoc.control.walking_local`'s secant search from
    ``previous`` (at most ``local_steps + 1`` evaluations of the map with its slope); only
    when it fails (a failed step predicted, a bound reached, no convergence) does the
    graph run the scan above, behind a short-circuit ``if_else``. ``evaluations`` counts
    both. ``previous`` outside ``bounds`` (e.g. -1) says there is no previous decision
    (the first call): the scan decides, and the middle of the bounds is applied if
    every angle fails.
    """
    check_choice("method", method, ("pb", "um"))
    for name, value, lo, hi in (("n_scan", n_scan, 3, 1000), ("max_refine", max_refine, 1, 1000)):
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise InvalidParameterError(name, value, f"an integer in [{lo}, {hi}]")
    # The two search settings are TouchdownPolicyOptions' (declared once there).
    TouchdownPolicyOptions(search=search, local_steps=local_steps)
    cost = _cost_function(method)
    ins = [ca.MX.sym(n, k) for n, k in _POLICY_INPUTS]
    vlo, xt, params, w, bounds, prev, xtol = ins
    # The map's (m, k, l0, b, g); the collapse length is not read (a failed step's flags).
    p = ca.vertcat(params[0:3], 0, params[4]) if method == "pb" else params[0:5]
    lower, upper = bounds[0] + _OPEN, bounds[1]

    # The scan: numpy.linspace's points (start + j * step, the last one exactly upper).
    j = np.arange(n_scan, dtype=float)
    step = (upper - lower) / (n_scan - 1)
    grid = ca.horzcat(lower + ca.DM(j[:-1]).T * step, upper)
    scan = cost.map("walking_policy_scan", "serial", n_scan, [1, 2, 3, 4], [])
    costs, preds = scan(grid, vlo, xt, p, w)

    # The first smallest cost (numpy.argmin), its neighbours and prediction.
    cs, gs, ps = (
        ca.SX.sym("costs", 1, n_scan),
        ca.SX.sym("grid", 1, n_scan),
        ca.SX.sym("pred", 3, n_scan),
    )
    best, i_best, th_best, p_best = cs[0], ca.SX(0), gs[0], ps[:, 0]
    lo_n, hi_n = gs[0], gs[min(1, n_scan - 1)]
    for k in range(1, n_scan):
        smaller = cs[k] < best
        best = ca.if_else(smaller, cs[k], best)
        i_best = ca.if_else(smaller, k, i_best)
        th_best = ca.if_else(smaller, gs[k], th_best)
        p_best = ca.if_else(smaller, ps[:, k], p_best)
        lo_n = ca.if_else(smaller, gs[k - 1], lo_n)
        hi_n = ca.if_else(smaller, gs[min(k + 1, n_scan - 1)], hi_n)
    pick = ca.Function(
        "walking_policy_argmin", [cs, gs, ps], [ca.vertcat(best, th_best, lo_n, hi_n, p_best)]
    )
    sel = pick(costs, grid, preds)

    # The branches after the scan take its result as an input: built on the scan's
    # outputs directly, each would evaluate the scan again.
    br = [
        ca.MX.sym(n, k)
        for n, k in (
            ("scan", 7),
            ("vlo", 3),
            ("target", 3),
            ("p", 5),
            ("w", 3),
            ("xtol", 1),
            ("lower", 1),
            ("upper", 1),
            ("previous", 1),
        )
    ]
    sel_b, vlo_b, xt_b, p_b, w_b, xtol_b, lo_b, hi_b, prev_b = br
    c_best, th_b, a0, b0, pred_b = sel_b[0], sel_b[1], sel_b[2], sel_b[3], sel_b[4:7]
    # The refinement from scipy's start: the golden point of the bracket.
    x0 = a0 + GOLDEN * (b0 - a0)
    f0, p0 = cost(x0, vlo_b, xt_b, p_b, w_b)
    s0 = ca.vertcat(brent_initial(a0, b0, x0, f0), p0)
    ctx = ca.vertcat(vlo_b, xt_b, p_b, w_b, xtol_b)
    s_end = _refinement(cost, max_refine)(s0, ctx)
    xf, fx, nev, pred_f = s_end[2], s_end[3], s_end[10], s_end[CORE : CORE + 3]
    still = brent_running(xtol_b, s_end)  # the budget ran out before scipy's test held
    use_search = fx <= c_best
    th = ca.if_else(use_search, xf, th_b)
    c = ca.if_else(use_search, fx, c_best)
    pred = ca.if_else(use_search, pred_f, pred_b)
    edge = 2.0 * xtol_b
    at = ca.logic_or(th <= lo_b + edge, th >= hi_b - edge)
    code = ca.if_else(
        still,
        STATUS_CODES["not_converged"],
        ca.if_else(at, STATUS_CODES["saturated"], STATUS_CODES["ok"]),
    )
    good_out = ca.vertcat(th, code, c, pred, n_scan + nev)
    fail_out = ca.vertcat(prev_b, STATUS_CODES["infeasible"], 0, 0, 0, 0, n_scan)
    # Short-circuit: a failed scan skips the search (its maps would be evaluated).
    refine_fn = ca.Function("walking_policy_refine", br, [good_out])
    fail_fn = ca.Function("walking_policy_failed", br, [fail_out])
    after_scan = ca.Function.if_else("walking_policy_after_scan", fail_fn, refine_fn)
    decision = after_scan(sel[0] >= FAILED_COST, sel, vlo, xt, p, w, xtol, lower, upper, prev)
    solve = ca.Function(
        "walking_policy_solve", ins, [decision], [n for n, _ in _POLICY_INPUTS], ["decision"]
    )
    if search == "local":
        # A previous angle outside the bounds is no previous decision (the first call): the
        # scan decides from no warm start, and applies the middle if every angle fails, as
        # TouchdownPolicy does before its first decision.
        warm = ca.logic_and(prev >= bounds[0], prev <= bounds[1])
        cold = [*ins[:5], 0.5 * (lower + upper), xtol]
        scan_only = ca.Function("walking_policy_cold", ins, [solve(*cold)])
        first = _local_first(method, solve, ins, p, lower, upper, local_steps)
        pick = ca.Function.if_else("walking_policy_warm_or_cold", first, scan_only)
        solve = ca.Function(
            "walking_policy_solve_local",
            ins,
            [pick(warm, *ins)],
            [n for n, _ in _POLICY_INPUTS],
            ["decision"],
        )
        method = f"{method}_local"
    bad = ca.Function(
        "walking_policy_refuse", ins, [ca.vertcat(0, STATUS_CODES["bad_input"], 0, 0, 0, 0, 0)]
    )

    # The screen: every input finite; a VLO above the ground moving forward; m, k, l0,
    # g > 0, b >= 0; 0 <= theta_lo < theta_hi < pi/2; weights >= 0; xtol > 0.
    sx = [ca.SX.sym(n, k) for n, k in _POLICY_INPUTS]
    v, t, ps_, ws, bs, pv, xs = sx
    conds = [
        _finite(ca.vertcat(*sx)),
        v[0] > 0,
        v[1] >= 0,
        ps_[0] > 0,
        ps_[1] > 0,
        ps_[2] > 0,
        ps_[3] >= 0,
        ps_[4] > 0,
        bs[0] >= 0,
        bs[0] + _OPEN < bs[1],
        bs[1] < ca.pi / 2,
        ws[0] >= 0,
        ws[1] >= 0,
        ws[2] >= 0,
        xs > 0,
    ]
    return _screened(
        f"bslip_touchdown_policy_{method}",
        (sx, conds),
        solve,
        bad,
        (
            ("touchdown_angle", 1),
            ("status", 1),
            ("residual", 1),
            ("predicted", 3),
            ("evaluations", 1),
        ),
    )


def _local_first(
    method: str,
    scan: ca.Function,
    ins: list[ca.MX],
    p: ca.MX,
    lower: ca.MX,
    upper: ca.MX,
    steps: int,
) -> ca.Function:
    """The decision ``ins -> decision``: the local search of
    :mod:`~slipoc.control.walking_local`, and ``scan`` only where it fails."""
    vlo, xt, _, w, _, prev, xtol = ins
    res = WL.residual_function(method)
    start, plan, update = WL.start_function(), WL.plan_function(), WL.update_function()
    n_ctx = 3 + 3 + 5 + 3 + 3  # vlo, target, p, w, lower, upper, xtol

    def move(state: ca.MX, c: ca.MX) -> ca.MX:
        ok, cost, g, hg, pred = res(state[16], c[0:3], c[3:6], c[6:11], c[11:14])
        return plan(update(state, ok, cost, g, hg, pred), c[14], c[15], c[16])

    st, ctx = ca.MX.sym("state", WL.STATE), ca.MX.sym("ctx", n_ctx)
    step = ca.Function("walking_policy_local_move", [st, ctx], [move(st, ctx)])
    keep = ca.Function("walking_policy_local_keep", [st, ctx], [st])
    switch = ca.Function.if_else("walking_policy_local", step, keep)
    body = ca.Function(
        "walking_policy_local_step", [st, ctx], [switch(st[15] == WL.RUNNING, st, ctx)]
    )
    c = ca.vertcat(vlo, xt, p, w, lower, upper, xtol)
    # The start is always evaluated; then at most ``steps`` more, each a short circuit.
    end = body.fold(steps)(move(start(prev, lower, upper), c), c)
    found = ca.Function("walking_policy_local_search", ins, [end])(*ins)

    sx = ca.MX.sym("state", WL.STATE)
    th, edge = sx[0], 2.0 * xtol
    at = ca.logic_or(th <= lower + edge, th >= upper - edge)
    code = ca.if_else(at, STATUS_CODES["saturated"], STATUS_CODES["ok"])
    fast = ca.Function(
        "walking_policy_local_done", [*ins, sx], [ca.vertcat(th, code, sx[1], sx[4:7], sx[14])]
    )
    more = ca.vertcat(ca.DM.zeros(6), sx[14])  # the search's evaluations before the scan's
    slow = ca.Function("walking_policy_local_fallback", [*ins, sx], [scan(*ins) + more])
    pick = ca.Function.if_else("walking_policy_local_or_scan", fast, slow)
    return ca.Function(
        "walking_policy_local_first",
        ins,
        [pick(found[15] == WL.CONVERGED, *ins, found)],
        [n for n, _ in _POLICY_INPUTS],
        ["decision"],
    )


@cache
def energy_regulator_function(iterations: int = 1) -> ca.Function:
    """The stiffness update (63) ``(s_b, x_f, params, target_energy, bounds)
    -> (stiffness, status, residual, predicted_energy)``.

    :class:`EnergyRegulator.__call__ <slipoc.control.walking.EnergyRegulator>`
    (Shahbazi 2017 (63), ``E_v`` from H (62)) as a graph: ``iterations`` updates
    ``k <- k + 2 (E_v0 - E_v(k)) / ((l0 - l_h)^2 + (l0 - l_f)^2)``, H run at the
    current ``k`` and ``E_v`` measured at the step's ``k``, then clipped to
    ``bounds``. Inputs: ``s_b`` the virtual bottom (x, y [m], dx, dy [m/s];
    hind foot at x = 0), ``x_f`` the fore foot [m] (``x + y tan(theta_f)``),
    ``params`` the :class:`~slipoc.models.walking.WalkingParams` vector (m, k, l0, b,
    g, collapse_length; k is the k of (63), the step's stiffness; the collapse length
    is not read),
    ``target_energy`` E_v0 [J], ``bounds`` (k_lo, k_hi) [N/m]. The leg lengths
    ``l_h, l_f`` are the distances from the feet. Outputs: ``stiffness`` k'
    [N/m], ``status`` (:data:`REGULATOR_MEANINGS`), ``residual``
    ``|E_v0 - E_v|`` [J] and ``predicted_energy`` E_v [J] of the first
    prediction (0 when H fails).
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int) or not 1 <= iterations <= 20:
        raise InvalidParameterError("iterations", iterations, "an integer in [1, 20]")
    H = vb_to_vlo_function()
    ins = [
        ca.MX.sym(n, k)
        for n, k in (("s_b", 4), ("x_f", 1), ("params", 6), ("target_energy", 1), ("bounds", 2))
    ]
    sb, xf, p, e0, bounds = ins
    base, l0 = p[1], p[2]
    den = (l0 - ca.norm_2(sb[0:2])) ** 2 + (l0 - ca.norm_2(ca.vertcat(xf - sb[0], sb[1]))) ** 2
    k, ok, e_first = base, ca.MX(1), ca.MX(0)
    for it in range(iterations):
        h = H(s_b=sb, x_f=xf, params=ca.vertcat(p[0], k, p[2:6]), k_e=base)
        ok_j = _all_mx(
            [
                h["liftoff_found"] > 0.5,
                h["vlo_found"] > 0.5,
                _finite_mx(h["s_v"]),
                _finite_mx(h["E_v"]),
            ]
        )
        ok = ca.logic_and(ok, ok_j)
        # A failed prediction leaves k where it is: no NaN reaches the next iteration.
        e_v = ca.if_else(ok, h["E_v"], e0, True)
        if it == 0:
            e_first = e_v
        k = k + 2.0 * (e0 - e_v) / den
    clipped = ca.fmin(ca.fmax(k, bounds[0]), bounds[1])
    code = ca.if_else(
        ca.logic_not(ok),
        STATUS_CODES["infeasible"],
        ca.if_else(clipped != k, STATUS_CODES["saturated"], STATUS_CODES["ok"]),
    )
    good = ca.Function(
        "walking_regulator_solve",
        ins,
        [
            ca.vertcat(
                ca.if_else(ok, clipped, base),
                code,
                ca.if_else(ok, ca.fabs(e0 - e_first), 0),
                ca.if_else(ok, e_first, 0),
            )
        ],
        ["s_b", "x_f", "params", "target_energy", "bounds"],
        ["decision"],
    )
    bad = ca.Function(
        "walking_regulator_refuse", ins, [ca.vertcat(0, STATUS_CODES["bad_input"], 0, 0)]
    )
    # The screen: finite inputs; the mass above the ground; m, k, l0, g > 0, b >= 0;
    # E_v0 > 0; 0 < k_lo <= k_hi; both legs no longer than l0 (double stance) and one
    # compressed (den > 0, else (63) divides by 0).
    sx = [ca.SX.sym(a.name(), a.sparsity()) for a in ins]
    s_, x_, p_, e_, b_ = sx
    l_h, l_f = ca.norm_2(s_[0:2]), ca.norm_2(ca.vertcat(x_ - s_[0], s_[1]))
    den_s = (p_[2] - l_h) ** 2 + (p_[2] - l_f) ** 2
    conds = [
        _finite(ca.vertcat(*sx)),
        s_[1] > 0,
        p_[0] > 0,
        p_[1] > 0,
        p_[2] > 0,
        p_[3] >= 0,
        p_[4] > 0,
        e_ > 0,
        b_[0] > 0,
        b_[0] <= b_[1],
        l_h <= p_[2],
        l_f <= p_[2],
        den_s > 0,
    ]
    return _screened(
        f"bslip_energy_regulator_{iterations}",
        (sx, conds),
        good,
        bad,
        (("stiffness", 1), ("status", 1), ("residual", 1), ("predicted_energy", 1)),
    )


def _screened(
    name: str,
    screen_spec: tuple[list[ca.SX], list[ca.SX]],
    solve: ca.Function,
    bad: ca.Function,
    outs: Sequence[tuple[str, int]],
) -> ca.Function:
    """The decision ``name``: ``solve`` behind the screen ``(sx inputs, conditions)`` (a
    short-circuit ``if_else``: a refused input evaluates ``bad``, no map), its stacked
    output split into the named ``outs`` (name, size)."""
    sx, conds = screen_spec
    screen = ca.Function(f"{name}_screen", sx, [_all(conds)])
    decide = ca.Function.if_else(f"{name}_decide", solve, bad)
    outer = solve.mx_in()
    out = decide(screen(*outer), *outer)
    offsets = np.cumsum([0] + [k for _, k in outs])
    return ca.Function(
        name,
        outer,
        [out[int(a) : int(b)] for a, b in zip(offsets[:-1], offsets[1:], strict=True)],
        solve.name_in(),
        [n for n, _ in outs],
    )


def _finite_mx(v: ca.MX) -> ca.MX:
    out = ca.MX(1)
    for i in range(v.numel()):
        out = ca.logic_and(out, ca.fabs(v[i]) <= 1.0e300)
    return out
