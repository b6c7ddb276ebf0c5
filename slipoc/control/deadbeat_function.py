"""The deadbeat apex controller as one casadi Function (generated as allocation-free C).

:class:`~slipoc.control.deadbeat.DeadbeatController` runs its projected Newton
iteration (Ankarali 2010 s.5.2: find ``u`` in the input box with
``F(x, u, h_g) = x*`` on an apex return map ``F``) as a Python loop around calls of
the compiled map. Here the same algorithm is written as an expression graph, so a
control computer without Python can run it from the generated C:

* a fixed number ``max_iter`` of Newton iterations; each iteration is a short-circuit
  ``if_else``, and they are grouped in blocks of six behind one more check
  (:func:`slipoc.ocp.qp_ipm.bounded_loop`), so once the iterate has converged the rest
  cost a branch per block, not a map evaluation;
* inside each iteration, the projected Newton step of the Python controller (inputs
  at a bound that the step pushes outwards are held, three passes), then its
  backtracking line search: the full step is tried first (one map evaluation, usually
  accepted); only a rejected one runs the 19 further halvings, 1/2 down to 2^-19 (the
  Python loop stops below 1e-6), as a second short-circuit loop;
* a guess whose stride fails retreats halfway to the middle of the box;
* before any of it, the inputs are screened: a NaN, an infinity or a value out of
  range returns :data:`STATUS_CODES` ``["bad_input"]`` at once, never NaN.

Status codes (documented integers; the generated header carries them, see
:func:`status_header`) are computed in the graph from the residual and the
active bounds with the rules of :data:`~slipoc.control.deadbeat.STEP_STATUSES`.

The Function's inputs: ``apex`` (y [m], v [m/s]), ``target`` (y*, v*),
``params`` the model (:class:`slipoc.models.running.RunningParams` layout: m, k,
l0, b, g, collapse_length), ``inputs`` the stride's inputs
(:class:`~slipoc.models.running.StrideInputs` layout: its touchdown angle [rad] and
k_d [N/m] are the warm start, the previous decision; its liftoff length and ground
height [m] are kept), ``lower``/``upper`` the input box of (touchdown angle, k_d),
``tol`` the tolerance on ``max |F - x*|``. Outputs: ``u``, ``status``,
``residual``, ``predicted`` (the map's next apex at ``u``), ``iterations``.
"""

from __future__ import annotations

from functools import cache
from typing import TypeVar

import casadi as ca

from ..errors import InvalidParameterError
from ..models import running as M
from ..ocp.qp_ipm import bounded_loop
from ..validation import check_choice

#: An SX or MX expression (the function is checked for each).
_Sym = TypeVar("_Sym", ca.SX, ca.MX)

#: The status code of every generated controller decision (the integers are the ABI).
STATUS_CODES = {
    "ok": 0,
    "saturated": 1,
    "not_converged": 2,
    "infeasible": 3,
    "bad_input": 4,
}

#: What each code means for the deadbeat decision.
STATUS_MEANINGS = {
    "ok": "the map's next apex equals the target to tol",
    "saturated": "the target is out of reach within the input box: the bounded input with "
    "the smallest predicted error found is returned",
    "not_converged": "Newton stopped (max_iter or no descent) away from the target with the "
    "inputs inside the box; the best input found is returned",
    "infeasible": "the map predicts a failed stride at every input tried (the Python "
    'controller\'s "failed")',
    "bad_input": "an input is NaN, infinite or out of range; u, predicted and residual are 0 "
    "and no map is evaluated",
}

#: Halvings of the line search: steps 1, 1/2, ..., 2^-19, as the Python loop
#: (``while step > 1e-6``) tries them.
LINE_SEARCH_STEPS = 20

_BIG = 1.0e300  # "finite" means |value| <= _BIG: NaN fails every comparison


def _finite(v: ca.SX) -> ca.SX:
    """1 where every entry of ``v`` is finite (NaN and +-inf fail ``|v| <= _BIG``)."""
    out = ca.SX(1)
    for i in range(v.numel()):
        out = ca.logic_and(out, ca.fabs(v[i]) <= _BIG)
    return out


#: The context vector's fixed part: apex 2, target 2, ground height, lower 2, upper 2, tol.
_N_CTX_FIXED = 10


def _split_ctx(c: _Sym) -> tuple[_Sym, _Sym, _Sym, _Sym, _Sym, _Sym, _Sym]:
    """``(apex, target, ground_height, lower, upper, tol, p)`` of a context vector."""
    return c[0:2], c[2:4], c[4], c[5:7], c[7:9], c[9], c[_N_CTX_FIXED:]


def _max_abs(v: _Sym) -> _Sym:
    return ca.mmax(ca.fabs(v))


def _free_step(B: ca.SX, res: ca.SX, free0: ca.SX, free1: ca.SX) -> ca.SX:
    """Least-squares Newton step ``B[:, free] du_free = -res`` with the held inputs at 0.

    Two free inputs: the 2x2 solve (the Python controller's ``lstsq`` with
    rcond 1e-12 gives the same for a regular ``B``; a singular one falls back to
    the minimum-norm gradient direction). One free input: the 1-column least
    squares ``du_j = -B_j . res / |B_j|^2``.
    """
    det = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
    scale = ca.sumsqr(B)
    regular = ca.fabs(det) > 1e-12 * scale
    safe_det = ca.if_else(regular, det, 1.0)
    both = ca.vertcat(
        (-B[1, 1] * res[0] + B[0, 1] * res[1]) / safe_det,
        (B[1, 0] * res[0] - B[0, 0] * res[1]) / safe_det,
    )
    gradient = -(B.T @ res) / ca.fmax(scale, 1e-300)
    both = ca.if_else(regular, both, gradient)
    n0 = ca.fmax(ca.sumsqr(B[:, 0]), 1e-300)
    n1 = ca.fmax(ca.sumsqr(B[:, 1]), 1e-300)
    only0 = ca.vertcat(-ca.dot(B[:, 0], res) / n0, 0)
    only1 = ca.vertcat(0, -ca.dot(B[:, 1], res) / n1)
    return ca.if_else(
        ca.logic_and(free0, free1),
        both,
        ca.if_else(free0, only0, ca.if_else(free1, only1, ca.DM.zeros(2))),
    )


def _projected_step(u: ca.SX, B: ca.SX, res: ca.SX, lo: ca.SX, hi: ca.SX) -> ca.SX:
    """The Python controller's ``_projected_step``: three passes that hold blocked inputs."""
    free0, free1 = ca.SX(1), ca.SX(1)
    done = ca.SX(0)
    du_out = ca.SX.zeros(2)
    for _ in range(3):
        du = _free_step(B, res, free0, free1)
        blocked = [
            ca.logic_or(
                ca.logic_and(u[j] <= lo[j], du[j] < 0), ca.logic_and(u[j] >= hi[j], du[j] > 0)
            )
            for j in range(2)
        ]
        b0, b1 = ca.logic_and(blocked[0], free0), ca.logic_and(blocked[1], free1)
        clean = ca.logic_not(ca.logic_or(b0, b1))
        du_out = ca.if_else(done, du_out, du)
        done_now = ca.logic_or(done, clean)
        free0 = ca.if_else(done_now, free0, ca.logic_and(free0, ca.logic_not(b0)))
        free1 = ca.if_else(done_now, free1, ca.logic_and(free1, ca.logic_not(b1)))
        none_free = ca.logic_not(ca.logic_or(free0, free1))
        du_out = ca.if_else(ca.logic_and(ca.logic_not(done_now), none_free), 0, du_out)
        done = ca.logic_or(done_now, none_free)
    return du_out


@cache
def deadbeat_function(method: str = "damped", max_iter: int = 30) -> ca.Function:
    """The deadbeat decision ``(apex, target, ground_height, p, guess, lower, upper, tol)
    -> (u, status, residual, predicted, iterations)`` on the return map ``method``.

    The algorithm of :meth:`DeadbeatController.step` (Ankarali 2010 s.5.2), as a
    graph with ``max_iter`` Newton iterations (module docstring). ``method`` is one of
    the analytic maps (``"geyer"``, ``"damped"``, ``"improved"``); ``"exact"`` has no
    map graph (the exact stride's C driver is a separate piece).
    """
    from ..maps.running import return_map

    check_choice("method", method, ("geyer", "damped", "improved"))
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or not 1 <= max_iter <= 1000:
        raise InvalidParameterError("max_iter", max_iter, "an integer in [1, 1000]")
    F = return_map(method)
    # Inside, the graph carries the map's stance vector p (models.running.stance_vector:
    # params with the liftoff length) and the ground height apart, as it always did; the
    # Function's boundary is (params, inputs).
    n_p = len(M.PARAMS)

    # The map is evaluated through one SX Function that every branch *calls*: the
    # generated C holds one copy of the map (the improved map alone is ~20,000
    # instructions; inlined copies made gcc need 15 GB). Every piece reads the decision's
    # constants from one context vector, so a call copies one argument, not nine.
    ctx = ca.SX.sym("ctx", _N_CTX_FIXED + n_p)
    x, xt, hg, lo, hi, tol, p = _split_ctx(ctx)
    u = ca.SX.sym("u", 2)
    params_sx = ca.vertcat(p[0], p[1], p[2], p[3], p[4], p[6])  # RunningParams.NAMES
    nxt_sx, _, B_sx = F(x, params_sx, ca.vertcat(u, p[5], hg))
    ev = ca.Function(
        f"deadbeat_map_{method}",
        [u, ctx],
        [nxt_sx, B_sx, ca.logic_and(_finite(nxt_sx), _finite(ca.vec(B_sx)))],
    )
    ctx_mx = ca.MX.sym("ctx", ctx.numel())
    lom, him = _split_ctx(ctx_mx)[3:5]
    xtm = _split_ctx(ctx_mx)[1]

    # -- the backtracking after a rejected full step: state (u 2, accepted, step, nxt 2,
    # B 4, du 2, norm0); the accepted trial's map values are carried out, so no map is
    # evaluated twice. Rarely run: the full Newton step is usually accepted.
    ls = ca.MX.sym("ls", 13)
    trial = ca.fmin(ca.fmax(ls[0:2] + ls[3] * ls[10:12], lom), him)
    n2, B2, ok2 = ev(trial, ctx_mx)
    accept = ca.logic_and(ok2, ca.norm_2(n2 - xtm) < ls[12])
    ls_try = ca.Function(
        "deadbeat_line_search_try",
        [ls, ctx_mx],
        [
            ca.vertcat(
                ca.if_else(accept, trial, ls[0:2]),
                accept,
                ls[3] * 0.5,
                ca.if_else(accept, ca.vertcat(n2, ca.vec(B2)), ls[4:10]),
                ls[10:13],
            )
        ],
    )
    ls_sx = ca.SX.sym("ls", 13)
    ls_done = ca.Function("deadbeat_line_search_done", [ls_sx, ctx], [ls_sx[2]])
    backtrack = bounded_loop("deadbeat_line_search", ls_try, ls_done, LINE_SEARCH_STEPS - 1)

    # -- one Newton iteration: state (u 2, nxt 2, B 4, ok, done, it, stalled) ----------------
    st_sx = ca.SX.sym("state", 12)
    u_s, nxt_s, B_s, ok_s = st_sx[0:2], st_sx[2:4], ca.reshape(st_sx[4:8], 2, 2), st_sx[8]
    res_s = nxt_s - xt
    du_s = _projected_step(u_s, B_s, res_s, lo, hi)
    # the projected step, the residual norm it must beat and the full step's trial point
    prep = ca.Function(
        "deadbeat_newton_prepare",
        [st_sx, ctx],
        [ca.vertcat(du_s, ca.norm_2(res_s), ca.fmin(ca.fmax(u_s + du_s, lo), hi))],
    )
    st = ca.MX.sym("state", 12)
    um, okm, itm = st[0:2], st[8], st[10]
    pr = prep(st, ctx_mx)
    norm0, trial1 = pr[2], pr[3:5]
    n1, B1, ok1 = ev(trial1, ctx_mx)
    accept1 = ca.logic_and(ok1, ca.norm_2(n1 - xtm) < norm0)
    # The two outcomes as Functions of the values already computed (an expression
    # if_else would re-evaluate the trial's map inside its branch).
    tr, nb = ca.MX.sym("trial", 5), ca.MX.sym("map", 6)
    taken = ca.Function(
        "deadbeat_step_taken",
        [st, tr, nb, ctx_mx],
        [ca.vertcat(tr[3:5], nb, st[8], 0, st[10] + 1, 0)],
    )
    # rejected: the halvings 1/2, ..., 2^-19; no descent at all stops Newton (done, stalled)
    ls_out = backtrack(ca.vertcat(st[0:2], 0, 0.5, st[2:8], tr[0:3]), ctx_mx)
    stalled = ca.logic_not(ls_out[2])
    backtracked = ca.Function(
        "deadbeat_step_backtracked",
        [st, tr, nb, ctx_mx],
        [ca.vertcat(ls_out[0:2], ls_out[4:10], st[8], stalled, st[10] + 1, stalled)],
    )
    outcome = ca.Function.if_else("deadbeat_step_outcome", taken, backtracked)
    newton = ca.Function(
        "deadbeat_newton",
        [st, ctx_mx],
        [outcome(accept1, st, pr, ca.vertcat(n1, ca.vec(B1)), ctx_mx)],
    )

    # A guess whose stride fails: retreat halfway to the middle of the box.
    u_retreat = 0.5 * (um + 0.5 * (lom + him))
    n_r, B_r, ok_r = ev(u_retreat, ctx_mx)
    retreat = ca.Function(
        "deadbeat_retreat",
        [st, ctx_mx],
        [ca.vertcat(u_retreat, n_r, ca.vec(B_r), ok_r, 0, itm + 1, 0)],
    )
    move = ca.Function.if_else("deadbeat_move", newton, retreat)
    move_step = ca.Function("deadbeat_iteration_move", [st, ctx_mx], [move(okm, st, ctx_mx)])
    converged = ca.logic_and(ok_s, _max_abs(res_s) < tol)
    done = ca.Function("deadbeat_done", [st_sx, ctx], [ca.logic_or(st_sx[9], converged)])
    newton_loop = bounded_loop("deadbeat_newton_loop", move_step, done, max_iter)

    # -- the decision, behind the input screen -------------------------------------------------
    xm, hgm, pm, tolm = (
        ca.MX.sym(n, k) for n, k in (("apex", 2), ("h", 1), ("p", n_p), ("tol", 1))
    )
    xtm, lom, him, g0 = (ca.MX.sym(n, 2) for n in ("target", "lower", "upper", "guess"))
    cm = ca.vertcat(xm, xtm, hgm, lom, him, tolm, pm)
    u0 = ca.fmin(ca.fmax(g0, lom), him)
    n0, B0, ok0 = ev(u0, cm)
    s_end = newton_loop(ca.vertcat(u0, n0, ca.vec(B0), ok0, 0, 0, 0), cm)
    uf, nf, okf, itf = s_end[0:2], s_end[2:4], s_end[8], s_end[10]
    resid = _max_abs(nf - xtm)
    tiny = 1e-12
    at_bound = ca.logic_or(
        ca.logic_or(
            uf[0] <= lom[0] + tiny * ca.fmax(1, ca.fabs(lom[0])),
            uf[0] >= him[0] - tiny * ca.fmax(1, ca.fabs(him[0])),
        ),
        ca.logic_or(
            uf[1] <= lom[1] + tiny * ca.fmax(1, ca.fabs(lom[1])),
            uf[1] >= him[1] - tiny * ca.fmax(1, ca.fabs(him[1])),
        ),
    )
    code = ca.if_else(
        ca.logic_not(okf),
        STATUS_CODES["infeasible"],
        ca.if_else(
            resid < tolm,
            STATUS_CODES["ok"],
            ca.if_else(at_bound, STATUS_CODES["saturated"], STATUS_CODES["not_converged"]),
        ),
    )
    good = ca.Function(
        "deadbeat_solve",
        [xm, xtm, hgm, pm, g0, lom, him, tolm],
        [ca.vertcat(uf, code, ca.if_else(okf, resid, 0), ca.if_else(okf, nf, 0), itf)],
    )
    bad = ca.Function(
        "deadbeat_refuse",
        [xm, xtm, hgm, pm, g0, lom, him, tolm],
        [ca.vertcat(0, 0, STATUS_CODES["bad_input"], 0, 0, 0, 0)],
    )

    # the screen: every input finite; apex height > 0, speed >= 0; a non-empty box of
    # positive stiffnesses with angles in (-pi/2, pi/2); m, k, l0, g > 0, b >= 0; tol > 0.
    xs, xts, hgs, ps = (
        ca.SX.sym("apex", 2),
        ca.SX.sym("target", 2),
        ca.SX.sym("h"),
        ca.SX.sym("p", n_p),
    )
    gs, los, his, tols = (
        ca.SX.sym("guess", 2),
        ca.SX.sym("lower", 2),
        ca.SX.sym("upper", 2),
        ca.SX.sym("tol"),
    )
    allin = ca.vertcat(xs, xts, hgs, ps, gs, los, his, tols)
    conds = [
        _finite(allin),
        xs[0] > 0,
        xs[1] >= 0,
        los[0] <= his[0],
        los[1] <= his[1],
        los[0] > -ca.pi / 2,
        his[0] < ca.pi / 2,
        los[1] > 0,
        ps[0] > 0,
        ps[1] > 0,
        ps[2] > 0,
        ps[3] >= 0,
        ps[4] > 0,
        tols > 0,
    ]
    ok_in = conds[0]
    for c in conds[1:]:
        ok_in = ca.logic_and(ok_in, c)
    screen = ca.Function("deadbeat_screen", [xs, xts, hgs, ps, gs, los, his, tols], [ok_in])
    decide = ca.Function.if_else("deadbeat_decide", good, bad)

    names = ("apex", "target", "params", "inputs", "lower", "upper", "tol")
    sizes = (2, 2, len(M.RunningParams.NAMES), len(M.StrideInputs.NAMES), 2, 2, 1)
    ins = [ca.MX.sym(n, k) for n, k in zip(names, sizes, strict=True)]
    apex_in, target_in, params_in, inputs_in, lower_in, upper_in, tol_in = ins
    inner = [
        apex_in,
        target_in,
        inputs_in[M.IN_GROUND_HEIGHT],
        ca.vertcat(*M.stance_vector(ca.vertsplit(params_in), inputs_in[M.IN_LIFTOFF_LENGTH])),
        inputs_in[M.IN_TOUCHDOWN_ANGLE : M.IN_DECOMPRESSION_STIFFNESS + 1],  # the warm start
        lower_in,
        upper_in,
        tol_in,
    ]
    out = decide(screen(*inner), *inner)
    return ca.Function(
        f"slip_deadbeat_{method}",
        ins,
        [out[0:2], out[2], out[3], out[4:6], out[6]],
        list(names),
        ["u", "status", "residual", "predicted", "iterations"],
    )


def status_header(prefix: str = "SLIPOC") -> str:
    """C ``#define`` lines of :data:`STATUS_CODES`, with their meanings as comments."""
    lines = ["/* status codes of the generated slipoc controllers */"]
    for name, code in STATUS_CODES.items():
        lines.append(f"/* {STATUS_MEANINGS[name]} */")
        lines.append(f"#define {prefix}_STATUS_{name.upper()} {code}")
    return "\n".join(lines) + "\n"


__all__ = ["STATUS_CODES", "STATUS_MEANINGS", "deadbeat_function", "status_header"]
