"""The flat QP's stance problem as the full NLP on the exact dynamics (Chen 2020 (14) vs (1)).

The stance QP (:class:`~slipoc.ocp.flat_qp.StanceQP`) makes Chen 2020's stance
problem a QP by two approximations: the flat outputs are polynomials of degree N
on the passive reference's horizon ``[0, T]``, and the input limits are
linearised about the reference (Chen 2020 (8)). Here the same problem is solved
without either: the exact stance dynamics Chen 2020 (1) from the same state, with
the inputs ``u = (u1, u2)`` piecewise linear on a grid of ``[0, T]`` (continuous,
``u(0) = u0`` as the QP's ``y''(0)`` requires), the limits imposed exactly (a
piecewise-linear input is largest at the grid nodes), and the same cost
functional, ``int_0^T sum_i q_i |y^(i) - y_ref^(i)|^2 dt`` plus the terminal cost on
``(y1, y1dot, y2, y2dot)(T)``, integrated by the trapezoid rule on the grid with the
same passive reference there. (Not by the QP's Gauss nodes: a trajectory that is not
a polynomial can follow the reference at those nodes and leave it between them; an
early version did, with a cost three times the QP's when measured densely.)
The take-off conditions are the QP's: ``y2dot(T) >= eps``, ``y2ddot(T) = -g``
and the jerk bound. :func:`compare_with_qp` reports how far the QP's optimum is
from this one (docs/flat-qp.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..models import actuated as M
from ..sim.engine import dop853_step
from .flat_qp import StancePlan, StanceQP
from .passive_reference import ReferenceBuilder

__all__ = ["StanceNLPResult", "solve_stance_nlp", "compare_with_qp", "trapezoid_cost"]


@dataclass
class StanceNLPResult:
    """The full stance NLP's optimum: ``status`` (IPOPT's success or its return status),
    ``cost`` (the QP's cost formula), ``t`` the grid [s], ``u`` its inputs ``(len(t), 2)``
    [m, N m], ``x`` the stance states there (Chen 2020 x_s), ``takeoff`` the flat state
    ``(y1, y1dot, y2, y2dot)`` at T, ``iterations``, ``solve_time`` [s]."""

    status: str
    cost: float
    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    takeoff: np.ndarray
    iterations: int = 0
    solve_time: float = math.nan
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _grid(n: int) -> np.ndarray:
    """``n`` equal intervals of [0, 1] (fractions of T)."""
    return np.linspace(0.0, 1.0, n + 1)


def _flat(x: Any, u: Any, p: Any) -> tuple[Any, Any, Any]:
    return M.functions()["flat_from_state"](x, u, p)


def solve_stance_nlp(
    qp: StanceQP,
    xs: Any,
    u0: Any = (0.0, 0.0),
    *,
    n_intervals: int = 80,
    guess: StancePlan | None = None,
    ipopt: dict | None = None,
) -> StanceNLPResult:
    """Chen 2020's stance problem from ``xs`` on the exact dynamics (module docstring).

    ``n_intervals``: equal input intervals of ``[0, T]``; ``guess``: a QP plan whose
    trajectory (through flatness, Chen 2020 (7)-(8)) starts IPOPT (default: the QP's own
    plan from ``xs``).
    """
    o, p = qp.o, ca.DM(qp.p)
    xs = np.asarray(xs, float)
    ref = qp.refb(xs)
    if not ref.ok:
        return StanceNLPResult("no_reference", math.nan, *(np.zeros(0),) * 3, np.zeros(4))
    T, g = float(ref.T), qp.g
    s = _grid(n_intervals)
    t = T * s
    n = s.size - 1
    ref_g = ReferenceBuilder(qp.p, s, o.reference)(xs)
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n + 1)
    opti.subject_to(X[:, 0] == xs)
    opti.subject_to(U[:, 0] == np.asarray(u0, float))
    z, pu = ca.SX.sym("z", 5), ca.SX.sym("pu", 9)

    def f(zz: ca.SX, pp: ca.SX) -> ca.SX:
        ua, ub, h = pp[4:6], pp[6:8], pp[8]
        return ca.vertcat(M.stance_rhs(zz[:4], ua + (ub - ua) * zz[4] / h, pp[:4]), 1)

    step = ca.Function("flat_nlp_step", [z, pu], [dop853_step(f, z, pu, pu[8])[0][:4]])
    for j in range(n):
        h = t[j + 1] - t[j]
        nxt = step(ca.vertcat(X[:, j], 0), ca.vertcat(p, U[:, j], U[:, j + 1], h))
        opti.subject_to(X[:, j + 1] == nxt)
    flats = [_flat(X[:, j], U[:, j], p) for j in range(n + 1)]
    ys = [ca.horzcat(*[flats[j][i] for j in range(n + 1)]).T for i in range(3)]
    yT, ydT, yddT = flats[n]
    z_T = ca.vertcat(yT[0], ydT[0], yT[1], ydT[1])
    opti.minimize(trapezoid_cost(qp, T, ref_g, ys, z_T))
    opti.subject_to(ydT[1] >= o.eps)
    opti.subject_to(yddT[1] == -g)
    if o.takeoff_jerk is not None:
        xsym, usym = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
        a2 = _flat(xsym, usym, p)[2][1]
        udot = ca.SX.sym("udot", 2)
        jerk = ca.jacobian(a2, xsym) @ M.stance_rhs(xsym, usym, p) + ca.jacobian(a2, usym) @ udot
        jf = ca.Function("flat_nlp_jerk", [xsym, usym, udot], [jerk])
        opti.subject_to(
            jf(X[:, n], U[:, n], (U[:, n] - U[:, n - 1]) / (t[n] - t[n - 1])) <= -o.takeoff_jerk
        )
    if o.ground_force:
        opti.subject_to(ca.vertcat(*[flats[j][2][1] for j in range(1, n)]) >= -g)
    if o.limits != "none":
        opti.subject_to(opti.bounded(-o.u1_max, U[0, :], o.u1_max))
        opti.subject_to(opti.bounded(-o.u2_max, U[1, :], o.u2_max))
    plan = qp.plan(xs, u0, ref) if guess is None else guess
    if plan.ok:
        xg, ug = _flat_states(plan, t, qp.p)
        opti.set_initial(X, xg.T)
        opti.set_initial(U, np.clip(ug, [-o.u1_max, -o.u2_max], [o.u1_max, o.u2_max]).T)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-10, **(ipopt or {})})
    t0 = time.perf_counter()
    sol: ca.OptiSol | ca.OptiAdvanced  # (the failed solve's iterate: opti.debug)
    try:
        sol = opti.solve()
        status = "ok"
    except RuntimeError:
        sol = opti.debug
        status = str(sol.stats().get("return_status", "failed"))
    wall = time.perf_counter() - t0
    stats = sol.stats()
    return StanceNLPResult(
        status,
        float(sol.value(opti.f)),
        t,
        np.asarray(sol.value(U), float).T,
        np.asarray(sol.value(X), float).T,
        np.asarray(sol.value(z_T), float).ravel(),
        int(stats.get("iter_count", 0)),
        wall,
        {"return_status": stats.get("return_status", "")},
    )


def _flat_states(plan: StancePlan, t: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plan's stance states and inputs at times ``t``, by flatness (Chen 2020 (7)-(8))."""
    F = M.functions()["state_from_flat"]
    y, yd, ydd = (plan.flat(t, i) for i in range(3))
    xs, us = [], []
    for k in range(t.size):
        x, u = F(y[k], yd[k], ydd[k], p)
        xs.append(np.asarray(x, float).ravel())
        us.append(np.asarray(u, float).ravel())
    return np.array(xs), np.array(us)


def _nlp_flat(nlp: StanceNLPResult, t: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
    """The NLP's flat outputs at times ``t``: its piecewise-linear inputs integrated there."""
    F = M.functions()["flat_from_state"]
    rhs = M.functions()["stance_rhs"]
    from scipy.integrate import solve_ivp

    def u_at(tt: float) -> np.ndarray:
        return np.array([np.interp(tt, nlp.t, nlp.u[:, 0]), np.interp(tt, nlp.t, nlp.u[:, 1])])

    def f(tt: float, x: np.ndarray) -> np.ndarray:
        return np.asarray(rhs(x, u_at(tt), p), float).ravel()

    sol = solve_ivp(
        f,
        (t[0], t[-1]),
        nlp.x[0],
        t_eval=t,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        max_step=float(np.min(np.diff(nlp.t))),
    )
    out: list[list[np.ndarray]] = [[], [], []]
    for k in range(t.size):
        for i, v in enumerate(F(sol.y[:, k], u_at(t[k]), p)):
            out[i].append(np.asarray(v, float).ravel())
    return [np.array(o) for o in out]


def trapezoid_cost(qp: StanceQP, T: float, ref: Any, y: list, z_T: Any) -> Any:
    """The QP's cost functional by the trapezoid rule on equal intervals of ``[0, T]``.

    ``ref`` the passive reference at those nodes, ``y = [y, ydot, yddot]`` the flat
    outputs there (each ``(nodes, 2)``), ``z_T`` the take-off flat state
    ``(y1, y1dot, y2, y2dot)``; numbers or casadi expressions.
    """
    q, Q = qp.o.weights_running, qp.o.weights_terminal
    refs = (ref.y, ref.ydot, ref.yddot)
    nodes = len(ref.s)
    w = np.full(nodes, T / (nodes - 1))
    w[[0, -1]] *= 0.5
    run = 0
    for i in range(3):
        d = y[i] - refs[i]
        sq = d[:, 0] ** 2 + d[:, 1] ** 2
        run += q[i] * (ca.dot(ca.DM(w), sq) if isinstance(sq, (ca.SX, ca.MX)) else w @ sq)
    return run + sum(Q[r] * (z_T[r] - qp.target[r]) ** 2 for r in range(4))


def compare_with_qp(qp: StanceQP, xs: Any, u0: Any = (0.0, 0.0), *, n_intervals: int = 80) -> dict:
    """The QP's optimum against the full NLP's from the same state (docs/flat-qp.md).

    ``cost_qp`` is the QP plan's own objective, ``cost_nlp`` the NLP's (each on its own
    quadrature); ``cost_*_dense`` both by one dense rule; ``takeoff_*`` the planned
    take-off flat states; ``peak_*`` the largest ``|u1|`` [m] and ``|u2|`` [N m] along
    stance (the QP's inputs from its flat outputs by Chen 2020 (8) on a fine grid, so a
    linearised limit that the true input exceeds shows); ``limits`` the bounds.
    """
    xs = np.asarray(xs, float)
    ref = qp.refb(xs)
    plan = qp.plan(xs, u0, ref)
    nlp = solve_stance_nlp(qp, xs, u0, n_intervals=n_intervals, guess=plan)
    T = float(ref.T)
    fine = np.linspace(0.0, T, 801)
    _, u_qp = _flat_states(plan, fine, qp.p)
    # Both optima measured alike, on a grid finer than the NLP's: the trapezoid over 400
    # equal intervals, the reference there from the same builder, the NLP's flat outputs
    # from its inputs integrated independently (scipy) on that grid.
    dense = np.linspace(0.0, 1.0, 401)
    ref_d = ReferenceBuilder(qp.p, dense, qp.o.reference)(xs)
    y_qp = [plan.flat(T * dense, i) for i in range(3)]
    y_nlp = _nlp_flat(nlp, T * dense, qp.p)
    return {
        "T": T,
        "status_qp": plan.status,
        "status_nlp": nlp.status,
        "cost_qp": float(plan.objective),
        "cost_nlp": nlp.cost,
        "takeoff_qp": plan.takeoff().tolist(),
        "takeoff_nlp": nlp.takeoff.tolist(),
        "takeoff_target": qp.target.tolist(),
        "cost_qp_dense": float(trapezoid_cost(qp, T, ref_d, y_qp, plan.takeoff())),
        "cost_nlp_dense": float(trapezoid_cost(qp, T, ref_d, y_nlp, nlp.takeoff)),
        "peak_u1_qp": float(np.max(np.abs(u_qp[:, 0]))),
        "peak_u2_qp": float(np.max(np.abs(u_qp[:, 1]))),
        "peak_u1_nlp": float(np.max(np.abs(nlp.u[:, 0]))),
        "peak_u2_nlp": float(np.max(np.abs(nlp.u[:, 1]))),
        "limits": [qp.o.u1_max, qp.o.u2_max],
        "nlp_intervals": int(nlp.t.size - 1),
        "nlp_iterations": nlp.iterations,
        "nlp_solve_time_s": nlp.solve_time,
        "qp_solve_time_s": float(plan.timings.get("total", math.nan)),
    }
