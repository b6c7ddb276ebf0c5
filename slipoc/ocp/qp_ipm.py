"""A dense interior-point QP solver written as a casadi expression graph (generated as C).

``min 1/2 x' H x + g' x  s.t.  A x <= b`` by Mehrotra's predictor-corrector
primal-dual method (slack ``s = b - A x >= 0``, multipliers ``z >= 0``; Nocedal
and Wright 2006, Algorithm 16.4 adapted to inequality QPs). Each iteration
solves the reduced Newton system ``(H + A' (Z/S) A) dx = r`` by an unrolled
Cholesky factorisation (one factorisation for the predictor and the corrector)
and takes the step with the fraction-to-boundary rule ``0.99``. A
:func:`bounded_loop` runs ``max_iter`` iterations; each is a short-circuit
``if_else`` on a flag the previous step computed with the residuals it carries to
the next, so the residuals are formed once per step and, once they are below
``tol``, the remaining iterations cost a branch per block. For the small dense
problems of the flat stance QP (Chen 2020 (14): 11 unknowns, 56 inequalities)
the graph is a few thousand instructions per iteration and allocation-free.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca

from ..errors import InvalidParameterError

__all__ = ["all_finite", "bounded_loop", "cholesky_lower", "ipm_qp_function", "mirrored_products"]

#: Iterations per block of :func:`bounded_loop`.
LOOP_BLOCK = 6


def bounded_loop(name: str, step: ca.Function, done: ca.Function, n: int) -> ca.Function:
    """``(state, ctx) -> state``: ``step`` applied up to ``n`` times, stopping once ``done``.

    ``step`` and ``done`` take ``(state, ctx)`` (``ctx`` the loop's constants: one
    argument, so a call copies one vector). Each application is a short-circuit
    ``if_else`` on ``done(state, ctx)``, and the applications are grouped in blocks of
    :data:`LOOP_BLOCK` behind one more such check, so once the loop has finished the rest
    costs a branch per block. (A ``fold`` copies its repeated arguments for every
    iteration and calls the check in each: in the generated deadbeat decision and QP that
    bookkeeping cost as much as the work.)
    """
    s = ca.MX.sym("state", step.size1_in(0))
    c = ca.MX.sym("ctx", step.size1_in(1))
    keep = ca.Function(f"{name}_keep", [s, c], [s])
    one = ca.Function.if_else(f"{name}_switch", keep, step)
    once = ca.Function(f"{name}_once", [s, c], [one(done(s, c), s, c)])
    out = s
    left = n
    while left > 0:
        k = min(LOOP_BLOCK, left)
        inner = s
        for _ in range(k):
            inner = once(inner, c)
        block = ca.Function(f"{name}_block{k}", [s, c], [inner])
        if k == n:
            out = block(out, c)  # a single block: its first check is the loop's
        else:
            skip = ca.Function.if_else(f"{name}_block{k}_switch", keep, block)
            out = skip(done(out, c), out, c)
        left -= k
    return ca.Function(name, [s, c], [out])


def all_finite(v: ca.SX) -> int | ca.SX:
    """1 where every entry of ``v`` is finite (NaN and +-inf fail ``|v| <= 1e300``); 1 for
    an empty ``v``."""
    out: int | ca.SX = 1
    for i in range(v.numel()):
        out = ca.logic_and(out, ca.fabs(v[i]) <= 1.0e300)
    return out


def mirrored_products(
    Au: ca.SX, k: int
) -> tuple[Callable[[ca.SX], ca.SX], Callable[[ca.SX], ca.SX]]:
    """``(v -> A v, y -> A' y)`` for ``A = [Au; -Au[-k:]]`` (a two-sided bound
    ``l <= a' x <= u`` as the rows ``a' x <= u`` and ``-a' x <= -l``): every product runs
    over the distinct rows ``Au`` only."""
    mu = Au.shape[0]

    def A_x(v: ca.SX) -> ca.SX:
        w = Au @ v
        return ca.vertcat(w, -w[mu - k : mu]) if k else w

    def A_t(y: ca.SX) -> ca.SX:
        if not k:
            return Au.T @ y
        return Au.T @ ca.vertcat(y[: mu - k], y[mu - k : mu] - y[mu:])

    return A_x, A_t


def cholesky_lower(M: ca.SX) -> list:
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


def ipm_qp_function(
    n: int, m: int, max_iter: int = 40, tol: float = 1e-11, *, mirrored: int = 0
) -> ca.Function:
    """``(H, g, A, b) -> (x, z, iterations, converged)``: Mehrotra's method (module docstring).

    ``tol`` bounds the scaled residuals at which the iteration stops:
    ``|H x + g + A' z|_inf / (1 + |g|_inf)``, ``|A x + s - b|_inf / (1 + |b|_inf)``
    and ``s' z / m``. ``z`` are the multipliers of ``A x <= b``. The outputs are the
    iterate with the smallest of these residuals (their maximum) seen: on an
    ill-conditioned problem the iterates can pass the optimum just short of ``tol`` and
    then degrade (multipliers at 1e-22, s/z overflowing), and the last one would be
    the worst (``converged`` is 0 then, as the budget ran out). ``mirrored = k``
    declares the last ``k`` rows of ``A`` minus the ``k`` before them (two-sided bounds;
    those rows of ``A`` are then not read, ``b`` is read whole).
    """
    H, g, A, b = ca.SX.sym("H", n, n), ca.SX.sym("g", n), ca.SX.sym("A", m, n), ca.SX.sym("b", m)
    # Mirrored rows (a two-sided bound l <= a' x <= u as a' x <= u, -a' x <= -l): the
    # last `mirrored` rows of A are minus the `mirrored` before them and are not read;
    # every product with A runs over the distinct rows only (on the stance QP 34 of 56).
    k = mirrored
    if not 0 <= 2 * k <= m:
        raise InvalidParameterError("mirrored", k, f"an integer in [0, {m // 2}]")
    mu_rows = m - k
    Au = A[:mu_rows, :]
    A_x, A_t = mirrored_products(Au, k)

    def fold_weights(d: ca.SX) -> ca.SX:
        """Row weights ``d`` (m) on the distinct rows: ``A' diag(d) A = Au' diag(.) Au``."""
        if not k:
            return d
        return ca.vertcat(d[: mu_rows - k], d[mu_rows - k : mu_rows] + d[mu_rows:])

    # The loop's constants in one vector (H, g, A, b, column-major); its state carries the
    # residuals of its point, the stopping flag computed from them and the best iterate
    # (x, z and its merit, the largest scaled residual).
    ctx = ca.vertcat(ca.vec(H), g, ca.vec(A), b)
    n_st = n + 2 * m + n + m + 2
    n_all = n_st + n + m + 1
    st = ca.SX.sym("state", n_all)
    x, s, z = st[:n], st[n : n + m], st[n + m : n + 2 * m]
    r_d, r_p = st[n + 2 * m : 2 * n + 2 * m], st[2 * n + 2 * m : 2 * n + 3 * m]
    it = st[n_st - 2]
    best = st[n_st : n_all - 1]
    best_merit = st[n_all - 1]

    def residuals(x: ca.SX, s: ca.SX, z: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """The KKT residuals (dual, primal) at ``(x, s, z)`` and their scaled maximum with
        the complementarity (the merit: the iteration stops when it is <= tol)."""
        r_d = H @ x + g + A_t(z)
        r_p = A_x(x) + s - b
        merit = ca.fmax(
            ca.fmax(
                ca.mmax(ca.fabs(r_d)) / (1 + ca.mmax(ca.fabs(g))),
                ca.mmax(ca.fabs(r_p)) / (1 + ca.mmax(ca.fabs(b))),
            ),
            ca.dot(s, z) / m,
        )
        return r_d, r_p, merit

    mu = ca.dot(s, z) / m
    D = z / s
    # Only the lower triangle of H + A' D A is formed (the factorisation reads no more).
    K = ca.SX(n, n)
    Dw = fold_weights(D)
    for i in range(n):
        for j in range(i + 1):
            K[i, j] = H[i, j] + ca.dot(Au[:, i] * Dw, Au[:, j])
    L = cholesky_lower(K)  # one factorisation for the predictor and the corrector

    def direction(r_c: ca.SX) -> ca.SX:
        """The right-hand side of the reduced Newton system for complementarity target r_c."""
        return -r_d - A_t(D * r_p - r_c / s)

    rhs_aff = direction(s * z)
    dx_aff = _solve(L, rhs_aff)
    dz_aff = D * (A_x(dx_aff) + r_p) - z
    ds_aff = -(s * z + s * dz_aff) / z
    a_aff = ca.fmin(_max_step(s, ds_aff), _max_step(z, dz_aff))
    mu_aff = ca.dot(s + a_aff * ds_aff, z + a_aff * dz_aff) / m
    sigma = (mu_aff / mu) ** 3
    r_c = s * z + ds_aff * dz_aff - sigma * mu
    dx = _solve(L, direction(r_c))
    dz = D * (A_x(dx) + r_p) - r_c / s
    ds = -(r_c + s * dz) / z
    alpha = 0.99 * ca.fmin(_max_step(s, ds), _max_step(z, dz))
    x1, s1, z1 = x + alpha * dx, s + alpha * ds, z + alpha * dz
    r_d1, r_p1, merit1 = residuals(x1, s1, z1)
    better = merit1 < best_merit
    moved = ca.vertcat(
        x1,
        s1,
        z1,
        r_d1,
        r_p1,
        it + 1,
        merit1 <= tol,
        ca.if_else(better, ca.vertcat(x1, z1), best),
        ca.fmin(merit1, best_merit),
    )
    step = ca.Function("qp_ipm_step", [st, ctx], [moved], {"cse": True})
    done = ca.Function("qp_ipm_done", [st, ctx], [st[n_st - 1]])
    loop = bounded_loop("qp_ipm_loop", step, done, max_iter)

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
    W0 = fold_weights(ca.SX.ones(m))
    for i in range(n):
        for j in range(i + 1):
            K0[i, j] = H[i, j] + ca.dot(Au[:, i] * W0, Au[:, j])
    x_start = _solve(cholesky_lower(K0), -g + A_t(b))
    s_start = ca.fmax(ca.fabs(b - A_x(x_start)), 1.0)
    z_start = ca.SX.ones(m)
    r_d0, r_p0, merit0 = residuals(x_start, s_start, z_start)
    start = ca.Function(
        "qp_ipm_start",
        [H, g, A, b],
        [
            ca.vertcat(
                x_start, s_start, z_start, r_d0, r_p0, 0, merit0 <= tol, x_start, z_start, merit0
            )
        ],
        {"cse": True},
    )
    end = loop(start(Hm, gm, Am, bm), ca.vertcat(ca.vec(Hm), gm, ca.vec(Am), bm))
    return ca.Function(
        f"qp_ipm_{n}_{m}",
        [Hm, gm, Am, bm],
        [end[n_st : n_st + n], end[n_st + n : n_all - 1], end[n_st - 2], end[n_all - 1] <= tol],
        ["H", "g", "A", "b"],
        ["x", "z", "iterations", "converged"],
    )
