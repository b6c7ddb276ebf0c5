"""scipy's bounded Brent search as a casadi graph, shared by the generated decisions.

``scipy.optimize.minimize_scalar(method="bounded")`` (Brent's parabolic steps
safeguarded by golden-section steps) is the refinement of two Python planners: the
walking touchdown-angle policy, Shahbazi 2017 (61)
(:func:`slipoc.control.walking_function.touchdown_policy_function`), and the flight
touchdown-angle optimisation, Chen 2020 (18)-(19)
(:func:`slipoc.control.flight_function.flight_function`). Their graphs transcribe it
step for step so that the generated C tries the angles the Python search tries; this
module is that transcription, once.

The search's state is the vector :data:`CORE` long ``(a, b, x, f_x, w, f_w, v, f_v, e,
rat, evaluations)`` (scipy's ``a, b, xf, fx, nfc, fnfc, fulc, ffulc, e, rat, num``:
``x`` the best point, ``w`` and ``v`` the previous ones), optionally followed by a
*payload* the caller keeps for the best point (the walking policy's predicted VLO).
:func:`brent_step` builds one step (a proposal, one evaluation, the bookkeeping); the
caller runs it in the loop it needs (a ``fold`` or
:func:`~slipoc.ocp.qp_ipm.bounded_loop`) behind :func:`brent_running`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import casadi as ca

__all__ = ["CORE", "GOLDEN", "brent_initial", "brent_running", "brent_converged", "brent_step"]

#: An SX or MX expression.
_Sym = TypeVar("_Sym", ca.SX, ca.MX)

#: scipy's golden_mean: the first point is ``a + GOLDEN (b - a)``.
GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))
#: scipy's sqrt_eps, in the tolerance ``tol1 = sqrt_eps |x| + xatol / 3``.
_SQRT_EPS = math.sqrt(2.2e-16)
#: The length of the search's own state (module docstring).
CORE = 11


def _tolerances(xatol: _Sym | float, x: _Sym) -> tuple[_Sym, _Sym]:
    """scipy's ``tol1 = sqrt_eps |x| + xatol / 3`` and ``tol2 = 2 tol1``."""
    tol1 = _SQRT_EPS * ca.fabs(x) + xatol / 3.0
    return tol1, 2.0 * tol1


def _gap(xatol: _Sym | float, s: _Sym) -> tuple[_Sym, _Sym]:
    """The two sides of scipy's loop test ``|x - m| > tol2 - (b - a) / 2``."""
    a, b, x = s[0], s[1], s[2]
    _, tol2 = _tolerances(xatol, x)
    return ca.fabs(x - 0.5 * (a + b)), tol2 - 0.5 * (b - a)


def brent_running(xatol: _Sym | float, s: _Sym) -> _Sym:
    """scipy's loop test on the state ``s``: true while the search goes on."""
    lhs, rhs = _gap(xatol, s)
    return lhs > rhs


def brent_converged(xatol: _Sym | float, s: _Sym) -> _Sym:
    """scipy's stopping test on the state ``s`` (the loop test's complement)."""
    lhs, rhs = _gap(xatol, s)
    return lhs <= rhs


def brent_initial(a: _Sym, b: _Sym, x: _Sym, fx: _Sym) -> _Sym:
    """The state after scipy's first evaluation ``fx`` at ``x = a + GOLDEN (b - a)``."""
    return ca.vertcat(a, b, x, fx, x, fx, x, fx, 0.0, 0.0, 1)


def _propose(xatol: ca.SX, s: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """scipy's next trial point ``u`` with the new ``e`` and ``rat``."""
    a, b, x, fx, w, fw, v, fv, e, rat = (s[i] for i in range(10))
    xm = 0.5 * (a + b)
    tol1, tol2 = _tolerances(xatol, x)
    # the parabola through (x, w, v)
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    pp = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    pp = ca.if_else(q > 0.0, -pp, pp)
    q = ca.fabs(q)
    try_parabola = ca.fabs(e) > tol1
    accept = ca.logic_and(
        ca.logic_and(
            ca.logic_and(try_parabola, ca.fabs(pp) < ca.fabs(0.5 * q * e)), pp > q * (a - x)
        ),
        pp < q * (b - x),
    )
    rat_p = pp / ca.if_else(q == 0.0, 1.0, q)  # (q = 0 fails the test above)
    u_p = x + rat_p
    si_m = ca.sign(xm - x) + (xm - x == 0)
    rat_p = ca.if_else(ca.logic_or(u_p - a < tol2, b - u_p < tol2), tol1 * si_m, rat_p)
    e_g = ca.if_else(x >= xm, a - x, b - x)
    # A tried parabola moves e to the previous rat whether it is accepted or not.
    e_new = ca.if_else(accept, rat, e_g)
    rat_new = ca.if_else(accept, rat_p, GOLDEN * e_g)
    si = ca.sign(rat_new) + (rat_new == 0)
    u = x + si * ca.fmax(ca.fabs(rat_new), tol1)
    return u, e_new, rat_new


def _update(s: ca.SX, u: ca.SX, fu: ca.SX, e_new: ca.SX, rat_new: ca.SX) -> tuple[ca.SX, ca.SX]:
    """scipy's bookkeeping after evaluating ``fu`` at ``u``: the new state and whether
    ``u`` is the new best point."""
    a, b, x, fx, w, fw, v, fv = (s[i] for i in range(8))
    better = fu <= fx
    a_b, b_b = ca.if_else(u >= x, x, a), ca.if_else(u >= x, b, x)
    a_w, b_w = ca.if_else(u < x, u, a), ca.if_else(u < x, b, u)
    first = ca.logic_or(fu <= fw, w == x)
    second = ca.logic_and(ca.logic_not(first), ca.logic_or(ca.logic_or(fu <= fv, v == x), v == w))
    w_v = ca.if_else(first, w, ca.if_else(second, u, v))
    w_fv = ca.if_else(first, fw, ca.if_else(second, fu, fv))
    w_w, w_fw = ca.if_else(first, u, w), ca.if_else(first, fu, fw)
    pick = lambda yes, no: ca.if_else(better, yes, no)  # noqa: E731
    state = ca.vertcat(
        pick(a_b, a_w),
        pick(b_b, b_w),
        pick(u, x),
        pick(fu, fx),
        pick(x, w_w),
        pick(fx, w_fw),
        pick(w, w_v),
        pick(fw, w_fv),
        e_new,
        rat_new,
        s[10] + 1,
    )
    return state, better


def brent_step(
    name: str,
    evaluate: Callable[[ca.MX, ca.MX], tuple[ca.MX, ca.MX | None]],
    n_ctx: int,
    xatol: Callable[[ca.MX], ca.MX] | float,
    n_payload: int = 0,
) -> ca.Function:
    """``(state, ctx) -> state``, named ``{name}_move``: one step of scipy's bounded Brent search.

    ``evaluate(u, ctx) -> (f(u), payload at u)`` is the objective (``payload`` ``None``
    when ``n_payload`` is 0); ``ctx`` the ``n_ctx`` constants of the search; ``xatol``
    the absolute tolerance [the unit of the argument], a number or read from ``ctx``.
    The state is :data:`CORE` + ``n_payload`` long; the payload follows the best point.
    The proposal and the bookkeeping are SX functions (scalar work, no MX nodes).
    """
    st, ctx = ca.MX.sym("state", CORE + n_payload), ca.MX.sym("ctx", n_ctx)
    ss, xs = ca.SX.sym("state", CORE), ca.SX.sym("xatol")
    propose = ca.Function(f"{name}_propose", [ss, xs], list(_propose(xs, ss)))
    u_s, fu_s, e_s, r_s = (ca.SX.sym(n) for n in ("u", "fu", "e", "rat"))
    update = ca.Function(
        f"{name}_update", [ss, u_s, fu_s, e_s, r_s], list(_update(ss, u_s, fu_s, e_s, r_s))
    )
    tol = xatol(ctx) if callable(xatol) else xatol
    core = st[0:CORE]
    u, e_new, rat_new = propose(core, tol)
    fu, pu = evaluate(u, ctx)
    new, better = update(core, u, fu, e_new, rat_new)
    if n_payload:
        assert pu is not None, "a payload needs evaluate's second output"
        new = ca.vertcat(new, ca.if_else(better, pu, st[CORE:]))
    return ca.Function(f"{name}_move", [st, ctx], [new])
