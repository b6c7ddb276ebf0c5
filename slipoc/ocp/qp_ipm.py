"""A dense interior-point QP solver written as a casadi expression graph (generated as C).

``min 1/2 x' H x + g' x  s.t.  A x <= b`` by Mehrotra's predictor-corrector
primal-dual method (slack ``s = b - A x >= 0``, multipliers ``z >= 0``; Nocedal
and Wright 2006, Algorithm 16.4 adapted to inequality QPs). Each iteration
solves the reduced Newton system ``(H + A' (Z/S) A) dx = r`` by an unrolled
Cholesky factorisation (one factorisation for the predictor and the corrector)
and takes the step with the fraction-to-boundary rule ``0.99``. A ``fold`` runs
``max_iter`` iterations; each is a short-circuit ``if_else``, so once the
residuals are below ``tol`` the remaining ones cost a branch. For the small dense
problems of the flat stance QP (Chen 2020 (14): 11 unknowns, 56 inequalities)
the graph is a few thousand instructions per iteration and allocation-free.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["ipm_qp_function"]


def _cholesky(M: ca.SX) -> list:
    """The lower factor ``L`` (rows of SX scalars) of ``M = L L'``, unrolled; only the lower
    triangle of ``M`` is read."""
    n = M.shape[0]
    L = [[ca.SX(0)] * n for _ in range(n)]
    for j in range(n):
        d = M[j, j] - sum((L[j][k] ** 2 for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(ca.fmax(d, 1e-300))
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))) / L[j][j]
    return L


def _solve(L: list, r: ca.SX) -> ca.SX:
    """``(L L')^-1 r`` by forward and back substitution."""
    n = len(L)
    y = [ca.SX(0)] * n
    for i in range(n):
        y[i] = (r[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))) / L[i][i]
    x = [ca.SX(0)] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i][i]
    return ca.vertcat(*x)


def _max_step(v: ca.SX, dv: ca.SX) -> ca.SX:
    """The largest ``alpha`` in (0, 1] with ``v + alpha dv >= 0`` (v > 0)."""
    a = ca.SX(1)
    for i in range(v.numel()):
        a = ca.if_else(dv[i] < 0, ca.fmin(a, -v[i] / dv[i]), a)
    return a


def ipm_qp_function(n: int, m: int, max_iter: int = 40, tol: float = 1e-11) -> ca.Function:
    """``(H, g, A, b) -> (x, z, iterations, converged)``: Mehrotra's method (module docstring).

    ``tol`` bounds the scaled residuals at which the iteration stops:
    ``|H x + g + A' z|_inf / (1 + |g|_inf)``, ``|A x + s - b|_inf / (1 + |b|_inf)``
    and ``s' z / m``. ``z`` are the multipliers of ``A x <= b``.
    """
    H, g, A, b = ca.SX.sym("H", n, n), ca.SX.sym("g", n), ca.SX.sym("A", m, n), ca.SX.sym("b", m)
    st = ca.SX.sym("state", n + 2 * m + 1)
    x, s, z, it = st[:n], st[n : n + m], st[n + m : n + 2 * m], st[n + 2 * m]
    r_d = H @ x + g + A.T @ z
    r_p = A @ x + s - b
    mu = ca.dot(s, z) / m
    D = z / s
    # Only the lower triangle of H + A' D A is formed (the factorisation reads no more).
    K = ca.SX(n, n)
    for i in range(n):
        for j in range(i + 1):
            K[i, j] = H[i, j] + ca.dot(A[:, i] * D, A[:, j])
    L = _cholesky(K)  # one factorisation for the predictor and the corrector

    def direction(r_c: ca.SX) -> ca.SX:
        """The right-hand side of the reduced Newton system for complementarity target r_c."""
        return -r_d - A.T @ (D * r_p - r_c / s)

    rhs_aff = direction(s * z)
    dx_aff = _solve(L, rhs_aff)
    dz_aff = D * (A @ dx_aff + r_p) - z
    ds_aff = -(s * z + s * dz_aff) / z
    a_aff = ca.fmin(_max_step(s, ds_aff), _max_step(z, dz_aff))
    mu_aff = ca.dot(s + a_aff * ds_aff, z + a_aff * dz_aff) / m
    sigma = (mu_aff / mu) ** 3
    r_c = s * z + ds_aff * dz_aff - sigma * mu
    dx = _solve(L, direction(r_c))
    dz = D * (A @ dx + r_p) - r_c / s
    ds = -(r_c + s * dz) / z
    alpha = 0.99 * ca.fmin(_max_step(s, ds), _max_step(z, dz))
    moved = ca.vertcat(x + alpha * dx, s + alpha * ds, z + alpha * dz, it + 1)
    done = ca.logic_and(
        ca.logic_and(
            ca.mmax(ca.fabs(r_d)) <= tol * (1 + ca.mmax(ca.fabs(g))),
            ca.mmax(ca.fabs(r_p)) <= tol * (1 + ca.mmax(ca.fabs(b))),
        ),
        mu <= tol,
    )
    step = ca.Function("qp_ipm_step", [st, H, g, A, b], [moved], {"cse": True})
    keep = ca.Function("qp_ipm_keep", [st, H, g, A, b], [st])
    check = ca.Function("qp_ipm_done", [st, H, g, A, b], [done])
    switch = ca.Function.if_else("qp_ipm_iteration", keep, step)
    args = step.mx_in()
    body = ca.Function("qp_ipm_body", args, [switch(check(*args), *args)])
    loop = body.fold(max_iter)

    Hm, gm, Am, bm = (
        ca.MX.sym("H", n, n),
        ca.MX.sym("g", n),
        ca.MX.sym("A", m, n),
        ca.MX.sym("b", m),
    )
    # Start: x minimises 1/2 x' H x + g' x + 1/2 |A x - b|^2 (the Newton step from x = 0
    # with s = z = 1 and no slack term), slacks |b - A x| moved to at least 1, z = 1:
    # on the stance QP 2 iterations fewer than x = 0.
    K0 = ca.SX(n, n)
    for i in range(n):
        for j in range(i + 1):
            K0[i, j] = H[i, j] + ca.dot(A[:, i], A[:, j])
    x_start = _solve(_cholesky(K0), -g + A.T @ b)
    s_start = ca.fmax(ca.fabs(b - A @ x_start), 1.0)
    start = ca.Function("qp_ipm_start", [H, g, A, b], [ca.vertcat(x_start, s_start)])
    xs0 = start(Hm, gm, Am, bm)
    st0 = ca.vertcat(xs0, ca.MX.ones(m), 0)
    end = loop(st0, Hm, gm, Am, bm)
    conv = check(end, Hm, gm, Am, bm)
    return ca.Function(
        f"qp_ipm_{n}_{m}",
        [Hm, gm, Am, bm],
        [end[:n], end[n + m : n + 2 * m], end[n + 2 * m], conv],
        ["H", "g", "A", "b"],
        ["x", "z", "iterations", "converged"],
    )
