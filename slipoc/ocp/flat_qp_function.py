"""The stance flat-output QP re-plan of Chen 2020 (14) as one casadi Function (C, no Python).

:class:`~slipoc.ocp.flat_qp.StanceQP` assembles Chen 2020's QP in numpy and hands it
to clarabel. Here the same problem, from the same :class:`StanceQP` (its basis,
nodes, null space ``Z`` of the seven equalities and weights are the graph's
constants), is an expression graph from the measured stance state to the plan:

* the passive reference at the quadrature and collocation nodes
  (:func:`~slipoc.ocp.passive_reference.closed_form_function`, the closed-form
  stance map) gives the horizon ``T`` and ``y_ref``;
* the least-squares stack ``|W c - b|^2``, the equalities (eliminated,
  ``c = c_p + Z xi``) and the inequalities ``G c <= h`` (take-off speed and jerk,
  ground force, the input limits linearised about the reference, Chen 2020 (8)) as
  StanceQP.data builds them, with ``T`` symbolic;
* the reduced QP ``min |W Z xi - b_z|^2 s.t. G Z xi <= g_z`` solved in the graph,
  a fixed budget of short-circuit iterations: by default (``FlatQPOptions.codegen_qp
  = "active_set"``) Goldfarb and Idnani's dual active-set method of
  :mod:`slipoc.ocp.qp_active` (it starts from the unconstrained optimum and adds the
  few constraints active at Chen 2020's plans one at a time: about 5 iterations of a
  few thousand instructions; a re-plan it does not solve to "ok", such as the
  ill-conditioned ones just before take-off, goes to the interior point in a
  short-circuit branch), or (``"interior_point"``) Mehrotra's predictor-corrector
  of :mod:`slipoc.ocp.qp_ipm` (about 12 iterations, each a factorisation of the whole
  reduced Newton system: 3x the instructions per re-plan). casadi's ``qrqp`` solves the
  same problem to the same answer, but its active-set iterations on the 67 x 67 KKT
  system cost milliseconds, as much as clarabel's whole plan;
* the status from the KKT conditions of the reduced QP, whichever method solved it.

Status codes are the integers of :data:`slipoc.control.deadbeat_function.STATUS_CODES`
(see :data:`QP_MEANINGS`; the control layer's module is above this one, so the
codes are passed in by :func:`flat_qp_function`'s caller, the catalog and
``slipoc.control``).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..errors import InvalidParameterError
from ..models import actuated as M
from .flat_qp import StanceQP
from .passive_reference import closed_form_function
from .qp_active import ACTIVE_SET_BUDGET, active_set_qp_function
from .qp_ipm import all_finite, ipm_qp_function

__all__ = ["QP_MEANINGS", "flat_qp_function"]

#: What each status means for the stance re-plan.
QP_MEANINGS = {
    "ok": "the QP's KKT conditions hold to kkt_tol: the plan is the optimum (Python: ok)",
    "not_converged": "the QP iteration budget ran out with a KKT residual above kkt_tol, or "
    "(active set) before the constraints held (Python: inaccurate)",
    "infeasible": "no passive reference from this state, or the constraints are violated at "
    "the solver's answer (Python: no_reference, infeasible)",
    "bad_input": "an input is NaN, infinite or out of range (also: so large that the plan "
    "overflows, Python: solver_failed): every output but status is 0",
}

#: Relative round-off [-] by which the stance QP Function's input screen lets the leg length
#: exceed l0 (a touchdown state computed from a flight state: l = l0 up to an ulp or two).
L0_ROUND_OFF = 1e-12


def _lin_function(n_nodes: int) -> ca.Function:
    """``(y, a, p) -> (u, J)`` at ``n_nodes`` nodes: Chen 2020 (8) and its Jacobian."""
    y, a, p = ca.SX.sym("y", 2), ca.SX.sym("a", 2), ca.SX.sym("p", 4)
    _, u = M.state_from_flat(y, ca.SX(2, 1), a, p)
    f = ca.Function("flat_qp_lin", [y, a, p], [u, ca.jacobian(u, ca.vertcat(y, a))])
    return f.map("flat_qp_lin_map", "serial", n_nodes, [2], [])


def _powers(T: ca.SX, exponents: np.ndarray) -> ca.SX:
    """``T ** exponents`` elementwise, each distinct power formed once."""
    cache = {float(a): T ** float(a) for a in np.unique(exponents)}
    return ca.vertcat(*[cache[float(a)] for a in exponents])


def _data_function(qp: StanceQP) -> ca.Function:
    """StanceQP.data's reduced problem as one SX Function, T symbolic:
    ``(T, ref_y, ref_yd, ref_ydd, e, target, p) -> (H, g_q, G Z, g_z, c_p)`` with
    ``H = 2 (W Z)' W Z``, ``g_q = -2 (W Z)' (b - W c_p)`` the QP in the null-space
    coordinates ``xi`` (``c = c_p + Z xi``) and ``G Z xi <= g_z`` its inequalities.

    ``ref_*`` are 2 x nodes (quadrature then collocation nodes), ``e`` the equality
    right-hand side (flat state at 0, then -g). Every row of StanceQP's ``W`` and ``G``
    is a constant row times a power of T (and, for the input limits, the reference's
    linearisation at a node, Chen 2020 (8)): ``W = diag(T^a) W_c``. So
    ``H = sum_e T^(2e) H_e`` over the few distinct exponents, and every product with
    ``Z`` is a constant matrix formed here once (a generic product with T inside cost
    the generated C more than the interior-point iterations).
    """
    o, n, nq, nc = qp.o, qp.n, qp.sq.size, qp.sc.size
    Z = np.asarray(qp._Z, float)
    Z1, Z2 = Z[:n], Z[n:]
    T = ca.SX.sym("T")
    ry, ryd, rydd = (ca.SX.sym(k, 2, nq + nc) for k in ("y", "yd", "ydd"))
    e, target, p = ca.SX.sym("e", 7), ca.SX.sym("target", 4), ca.SX.sym("p", 4)
    g = p[3]
    # W = diag(T^a) W_c: the running rows of block i scale as sqrt(T wq) / T^i, the
    # terminal rows as T^-it (StanceQP.data).
    sqw = np.sqrt(np.asarray(qp.wq, float))
    W1 = np.vstack([sqw[:, None] * qp._Wq[i] for i in range(3)])
    a1 = np.concatenate([np.full(nq, 0.5 - i) for i in range(3)])
    k = W1.shape[0]
    Wc = np.zeros((2 * k + 4, 2 * n))
    Wc[:k, :n], Wc[k : 2 * k, n:] = W1, W1
    Wc[2 * k :] = qp._Wt
    a = np.concatenate([a1, a1, -qp._it.astype(float)])
    WcZ = Wc @ Z
    # b: the running rows scale as sqrt(T wq), the terminal ones are the target's.
    beta = [
        ca.vertcat(*[qp._sq[i] * sqw * r[j, :nq].T for i, r in enumerate((ry, ryd, rydd))])
        for j in range(2)
    ]
    b = ca.vertcat(ca.sqrt(T) * beta[0], ca.sqrt(T) * beta[1], ca.DM(qp._sQ) * target)
    sc = _powers(T, a)
    c_p = ca.DM(qp._E0pinv) @ (e * _powers(T, qp._ie.astype(float)))
    H = ca.SX(WcZ.shape[1], WcZ.shape[1])
    for ex in np.unique(a):
        rows = a == ex
        H += T ** (2.0 * float(ex)) * ca.DM(2.0 * WcZ[rows].T @ WcZ[rows])
    bz = b - sc * (ca.DM(Wc) @ c_p)
    gq = -2.0 * (ca.DM(WcZ.T) @ (sc * bz))
    # G c <= h, row groups as StanceQP.data builds them; G Z from constant products.
    cp1, cp2 = c_p[:n], c_p[n:]
    GZ: list[ca.SX] = [-ca.DM(qp.B1[1] @ Z2).T / T]
    Gc: list[ca.SX] = [-ca.dot(ca.DM(qp.B1[1]), cp2) / T]
    hh: list[ca.SX | ca.DM] = [ca.DM(-o.eps)]
    if o.takeoff_jerk is not None:
        GZ.append(ca.DM(qp.B1_3 @ Z2).T / T**3)
        Gc.append(ca.dot(ca.DM(qp.B1_3), cp2) / T**3)
        hh.append(ca.DM(-o.takeoff_jerk))
    if o.ground_force:
        m = nc - 1  # at s = 1 the take-off equality holds it
        Bg = -np.asarray(qp.Bc[2][:m], float)
        GZ.append(ca.DM(Bg @ Z2) / (g * T**2))
        Gc.append(ca.DM(Bg) @ cp2 / (g * T**2))
        hh.append(ca.DM.ones(m))
    if o.limits == "constraints":
        yc, ac = ry[:, nq:], rydd[:, nq:]
        u, J = _lin_function(nc)(yc, ac, p)  # u 2 x nc, J 2 x 4 nc (node blocks)
        B0, B2 = np.asarray(qp.Bc[0], float), np.asarray(qp.Bc[2], float)
        lim = [o.u1_max, o.u2_max]
        AZ, Ac, offs = [], [], []
        for mm in range(2):
            Jm = [J[mm, j::4].T for j in range(4)]  # d u_m / d (y1, y2, a1, a2) per node
            j2, j3 = Jm[2] / T**2, Jm[3] / T**2
            AZ.append(
                (
                    ca.diag(Jm[0]) @ ca.DM(B0 @ Z1)
                    + ca.diag(j2) @ ca.DM(B2 @ Z1)
                    + ca.diag(Jm[1]) @ ca.DM(B0 @ Z2)
                    + ca.diag(j3) @ ca.DM(B2 @ Z2)
                )
                / lim[mm]
            )
            Ac.append(
                (
                    Jm[0] * (ca.DM(B0) @ cp1)
                    + j2 * (ca.DM(B2) @ cp1)
                    + Jm[1] * (ca.DM(B0) @ cp2)
                    + j3 * (ca.DM(B2) @ cp2)
                )
                / lim[mm]
            )
            Y = [yc[0, :].T, yc[1, :].T, ac[0, :].T, ac[1, :].T]
            off = u[mm, :].T - sum((Jm[j] * Y[j] for j in range(4)), ca.SX.zeros(nc))
            offs.append(off / lim[mm])
        Az, A_cp, off_all = ca.vertcat(*AZ), ca.vertcat(*Ac), ca.vertcat(*offs)
        GZ += [Az, -Az]
        Gc += [A_cp, -A_cp]
        hh += [1.0 - off_all, 1.0 + off_all]
    Gz = ca.vertcat(*GZ)
    gz = ca.vertcat(*hh) - ca.vertcat(*Gc)
    return ca.Function(
        "flat_qp_data",
        [T, ry, ryd, rydd, e, target, p],
        [H, gq, Gz, gz, c_p],
        {"cse": True},
    )


def _objective_function(qp: StanceQP) -> ca.Function:
    """``(c, T, ref_y, ref_yd, ref_ydd, target) -> |W c - b|^2`` (StanceQP.data's W, b)."""
    n, nq, nc = qp.n, qp.sq.size, qp.sc.size
    c, T = ca.SX.sym("c", 2 * n), ca.SX.sym("T")
    ry, ryd, rydd = (ca.SX.sym(k, 2, nq + nc) for k in ("y", "yd", "ydd"))
    target = ca.SX.sym("target", 4)
    sqw = np.sqrt(np.asarray(qp.wq, float))
    W1 = np.vstack([sqw[:, None] * qp._Wq[i] for i in range(3)])
    a1 = np.concatenate([np.full(nq, 0.5 - i) for i in range(3)])
    refs = (ry, ryd, rydd)
    res = []
    for j in range(2):
        beta = ca.vertcat(*[qp._sq[i] * sqw * r[j, :nq].T for i, r in enumerate(refs)])
        res.append(_powers(T, a1) * (ca.DM(W1) @ c[j * n : (j + 1) * n]) - ca.sqrt(T) * beta)
    res.append(_powers(T, -qp._it.astype(float)) * (ca.DM(qp._Wt) @ c) - ca.DM(qp._sQ) * target)
    return ca.Function(
        "flat_qp_objective", [c, T, ry, ryd, rydd, target], [ca.sumsqr(ca.vertcat(*res))]
    )


def _check_function(qp: StanceQP, nf: int, m: int, codes: dict, kkt_tol: float) -> ca.Function:
    """``(xi, lam, H, g_q, G Z, g_z, c_p, e, cut) -> (c, status, residual)``: the
    coefficients ``c = c_p + Z xi`` and the status from the reduced QP's KKT conditions at
    the solver's answer (max of the scaled stationarity, complementarity and dual
    infeasibility against ``kkt_tol``; a constraint violation above ``check_tol`` is
    infeasible, or not converged where ``cut``: the solver's budget ran out), as one SX
    Function (scalar code, no matrix loops)."""
    xi, lam = ca.SX.sym("xi", nf), ca.SX.sym("lam", m)
    H, gq, Gz, gz = (
        ca.SX.sym("H", nf, nf),
        ca.SX.sym("gq", nf),
        ca.SX.sym("Gz", m, nf),
        ca.SX.sym("gz", m),
    )
    c_p, e, cut = ca.SX.sym("c_p", 2 * qp.n), ca.SX.sym("e", 7), ca.SX.sym("cut")
    c = c_p + ca.DM(qp._Z) @ xi
    slack = Gz @ xi - gz
    scale_g = ca.fmax(1.0, ca.mmax(ca.fabs(gq)))
    stat = ca.mmax(ca.fabs(H @ xi + gq + Gz.T @ lam)) / scale_g
    viol = ca.fmax(0.0, ca.mmax(slack))
    comp = ca.mmax(ca.fabs(lam * slack)) / scale_g
    dual = ca.fmax(0.0, -ca.mmin(lam)) / scale_g
    kkt = ca.fmax(ca.fmax(stat, comp), dual)
    scale_e = ca.fmax(1.0, ca.mmax(ca.fabs(e)))
    status = ca.if_else(
        viol > qp.o.check_tol * scale_e,
        ca.if_else(cut, codes["not_converged"], codes["infeasible"]),
        ca.if_else(kkt > kkt_tol, codes["not_converged"], codes["ok"]),
    )
    return ca.Function(
        "flat_qp_check",
        [xi, lam, H, gq, Gz, gz, c_p, e, cut],
        [c, status, ca.fmax(kkt, viol)],
        {"cse": True},
    )


def flat_qp_function(
    qp: StanceQP, codes: dict, *, kkt_tol: float = 1e-6, fallback: bool = True
) -> ca.Function:
    """The re-plan ``(xs, u0, p, target) -> (coefs, T, status, residual, objective)``.

    Chen 2020 (14) as :meth:`StanceQP.plan` poses it (``qp`` fixes the degree,
    basis, nodes, weights and constraint set; ``reference="closed_form"``,
    ``limits`` "constraints" or "none", one linearisation), solved by the QP method
    ``qp.o.codegen_qp`` names (module docstring).
    Inputs: ``xs`` Chen 2020's stance state (theta_s [rad], thetadot [rad/s],
    l [m], ldot [m/s]), ``u0`` the inputs applied now (u1 [m], u2 [N m]),
    ``p`` (m, k, l0, g), ``target`` the take-off flat state (y1, y1dot, y2,
    y2dot). Outputs: ``coefs`` the 2 (N + 1) coefficients (y1's then y2's, as
    ``StancePlan.coefs.ravel()``) in ``qp.basis`` on ``[0, T]``, ``T`` [s],
    ``status`` (``codes``, :data:`QP_MEANINGS`), ``residual`` the KKT residual
    (max of the scaled stationarity, constraint violation and complementarity),
    ``objective`` ``|W c - b|^2``. ``codes`` is the status-code table
    (:data:`slipoc.control.deadbeat_function.STATUS_CODES`). ``fallback``: with the
    active set, hand a re-plan it does not bring to ``ok`` to the interior point (a
    control decision wants that; a search that scores many candidate touchdowns, most of
    them infeasible, does not: it would solve each infeasible one twice).
    """
    o = qp.o
    if o.reference != "closed_form" or o.limits == "penalty" or o.linearization_iterations != 1:
        raise InvalidParameterError(
            "qp",
            qp,
            'a StanceQP with reference "closed_form", limits "constraints" or "none" and one '
            "linearisation",
        )
    n2, nf = 2 * qp.n, qp.n_free
    xs, u0, p, target = (
        ca.MX.sym(n, k) for n, k in (("xs", 4), ("u0", 2), ("p", 4), ("target", 4))
    )
    s_all = np.concatenate([qp.sq, qp.sc])
    n_ref = s_all.size
    # The passive reference once: the branch on its success passes it to the solve.
    T, ry, ryd, rydd, _, found = closed_form_function(n_ref, qp.refb.cf_method)(xs, p, s_all)
    ref_ok = ca.logic_and(found, ca.logic_and(T > 1e-6, T < 1e5))
    reference = ca.Function(
        "flat_qp_reference",
        [xs, p],
        [ref_ok, ca.vertcat(T, ca.vec(ry), ca.vec(ryd), ca.vec(rydd))],
    )
    ref = ca.MX.sym("reference", 1 + 6 * n_ref)
    T = ref[0]
    ry, ryd, rydd = (
        ca.reshape(ref[1 + 2 * n_ref * i : 1 + 2 * n_ref * (i + 1)], 2, n_ref) for i in range(3)
    )
    y0, yd0, ydd0 = M.functions()["flat_from_state"](xs, u0, p)
    e = ca.vertcat(y0, yd0, ydd0, -p[3])
    H, gq, Gz, gz, c_p = _data_function(qp)(T, ry, ryd, rydd, e, target, p)
    m = Gz.shape[0]
    # the input limits are two-sided: their rows come as [A; -A] (_data_function)
    mirrored = 2 * qp.sc.size if o.limits == "constraints" else 0
    check = _check_function(qp, nf, m, codes, kkt_tol)
    data = [ca.MX.sym(n, *a.shape) for n, a in (("H", H), ("gq", gq), ("Gz", Gz), ("gz", gz))]
    data += [ca.MX.sym("c_p", c_p.shape[0]), ca.MX.sym("e", e.shape[0])]

    def solved(solver: Any, name: str) -> ca.Function:
        # (H, g_q, G Z, g_z, c_p, e) -> [c; status; residual] with this QP method
        xi, lam, iters, conv = solver(nf, m, mirrored=mirrored)(*data[:4])
        # The active set's iterates are primal infeasible until the optimum: one that ran
        # out of budget is not converged, not infeasible (the interior point's last iterate
        # is near feasible, and its budget overrun is told by the KKT residual).
        cut = (
            0 if solver is ipm_qp_function else ca.logic_and(conv == 0, iters >= ACTIVE_SET_BUDGET)
        )
        c, st, res = check(xi, lam, *data[:4], *data[4:], cut)
        return ca.Function(name, data, [ca.vertcat(c, st, res)])

    interior = method = solved(ipm_qp_function, "flat_qp_interior_point")
    if o.codegen_qp == "active_set" and not fallback:
        method = solved(active_set_qp_function, "flat_qp_active_set")
    elif o.codegen_qp == "active_set":
        # The active set where it reaches "ok" (nearly always), else the interior point in
        # a short-circuit branch: on the ill-conditioned re-plans just before take-off
        # (T of a few ms) the dual method can declare a feasible QP infeasible, where the
        # interior point and clarabel solve it (Chen 2020's hopper from 5 m/s starts).
        first_sym = ca.MX.sym("first", n2 + 2)
        keep = ca.Function("flat_qp_keep", [first_sym, *data], [first_sym])
        retry = ca.Function("flat_qp_retry", [first_sym, *data], [interior(*data)])
        branch = ca.Function.if_else("flat_qp_fallback", keep, retry)
        first = solved(active_set_qp_function, "flat_qp_active_set")(*data)
        out = branch(first[n2] == codes["ok"], first, *data)
        method = ca.Function("flat_qp_active_then_interior", data, [out])
    sol = method(H, gq, Gz, gz, c_p, e)
    c, status, residual = sol[:n2], sol[n2], sol[n2 + 1]
    obj = _objective_function(qp)(c, T, ry, ryd, rydd, target)
    core = ca.Function(
        "flat_qp_solve",
        [xs, u0, p, target, ref],
        [ca.vertcat(c, T, status, residual, obj)],
    )
    xs_, u_, p_, t_ = (ca.MX.sym(n, k) for n, k in (("xs", 4), ("u0", 2), ("p", 4), ("target", 4)))
    ref_ = ca.MX.sym("reference", 1 + 6 * n_ref)
    no_ref = ca.Function(
        "flat_qp_no_reference",
        [xs_, u_, p_, t_, ref_],
        [ca.vertcat(ca.DM.zeros(n2), 0, codes["infeasible"], 0, 0)],
    )
    after_ref = ca.Function.if_else("flat_qp_after_reference", core, no_ref)
    ok_ref, ref_v = reference(xs_, p_)
    solve = ca.Function(
        "flat_qp_decision",
        [xs_, u_, p_, t_],
        [after_ref(ok_ref, xs_, u_, p_, t_, ref_v)],
    )
    bad = ca.Function(
        "flat_qp_refuse",
        [xs_, u_, p_, t_],
        [ca.vertcat(ca.DM.zeros(n2 + 1), codes["bad_input"], 0, 0)],
    )
    # The screen: finite inputs; m, k, l0, g > 0; a stance state with the leg above the
    # ground (0 < theta_s < pi) and 0 < l <= l0 (the passive reference needs l <= l0) up to
    # round-off: a touchdown state converted from flight has l = l0 to the last bit or two,
    # which StanceQP.plan solves; refusing it made the flight optimisation score such
    # angles inadmissible where the Python planner does not.
    sx = [ca.SX.sym(n, k) for n, k in (("xs", 4), ("u0", 2), ("p", 4), ("target", 4))]
    conds = [all_finite(ca.vertcat(*sx))] + [sx[2][i] > 0 for i in range(4)]
    conds += [
        sx[0][0] > 0,
        sx[0][0] < ca.pi,
        sx[0][2] > 0,
        sx[0][2] <= sx[2][2] * (1 + L0_ROUND_OFF),
    ]
    ok_in = conds[0]
    for cnd in conds[1:]:
        ok_in = ca.logic_and(ok_in, cnd)
    screen = ca.Function("flat_qp_screen", sx, [ok_in])
    decide = ca.Function.if_else("flat_qp_decide", solve, bad)
    outer = [ca.MX.sym(n, k) for n, k in (("xs", 4), ("u0", 2), ("p", 4), ("target", 4))]
    out = decide(screen(*outer), *outer)
    # Finite inputs can still overflow the plan (ldot = 1e155 m/s, g = 1e300 m/s^2): NaN
    # fails every comparison of the KKT status, which read "ok" with NaN coefficients. A
    # plan that is not finite is refused as out-of-range input (StanceQP.plan: solver_failed).
    v = ca.SX.sym("out", n2 + 4)
    refused = ca.vertcat(ca.DM.zeros(n2 + 1), codes["bad_input"], 0, 0)
    guard = ca.Function("flat_qp_finite", [v], [ca.if_else(all_finite(v), v, refused)])
    out = guard(out)
    return ca.Function(
        f"actuated_stance_qp_{o.degree}",
        outer,
        [out[0:n2], out[n2], out[n2 + 1], out[n2 + 2], out[n2 + 3]],
        ["xs", "u0", "p", "target"],
        ["coefs", "T", "status", "residual", "objective"],
    )
