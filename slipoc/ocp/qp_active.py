"""A dense dual active-set QP solver written as a casadi expression graph (generated as C).

``min 1/2 x' H x + g' x  s.t.  A x <= b`` (``H`` positive definite) by Goldfarb and
Idnani's dual method (Goldfarb and Idnani 1983, "A numerically stable dual method for
solving strictly convex quadratic programs", Math. Programming 27). With ``H = L L'`` and
``y = L' x`` the problem is the projection of ``-L^-1 g`` onto ``{y : A L^-T y <= b}``;
the method starts from that unconstrained minimiser and adds one violated constraint at a
time (the farthest in the y metric: violation over the row's norm), stepping along the
primal direction in the null space of the active normals and moving the active
multipliers so that they stay >= 0; a multiplier that reaches 0 drops its constraint
first (a partial step), and the same constraint is tried again. Every iterate is dual
feasible; the first primal feasible one is the optimum. The active normals
``N = Q [R; 0]`` are kept as an orthogonal ``Q`` and an upper triangular ``R``, updated
by Givens rotations when a constraint is added or dropped (no refactorisation).

In a fixed-structure graph the active set is a fixed set of ``n`` slots (at most ``n``
constraints can be active with independent normals): slot ``j < q`` holds the ``j``-th
active constraint's index and multiplier, and ``R``'s ``j``-th column; the rotations run
over every position and are the identity outside the active block. One iteration adds or
drops one constraint: the choice of the constraint, its row looked up by index (casadi's
``get_nz``: two loads in C), the directions and the step in one SX Function, then the add
or the drop in a short-circuit branch (only the one taken runs). The iterations run in
:func:`~slipoc.ocp.qp_ipm.bounded_loop`, so after the optimum the rest of the budget costs
a branch per block. On the flat stance QP (Chen 2020 (14): 11 unknowns, 56 inequalities)
a handful of constraints are active at the optimum: 5.4 iterations on average over the
realtime benchmark's re-plans (17 at the p99; the hardest flight QPs, all 11 active,
take 41), against the interior-point method's ~12 factorisations of the whole reduced
Newton system.
"""

from __future__ import annotations

import casadi as ca

from ..errors import InvalidParameterError
from .qp_ipm import all_finite, bounded_loop, cholesky_lower, mirrored_products

__all__ = ["ACTIVE_SET_BUDGET", "active_set_qp_function"]

#: The default iteration budget (the hardest flight QPs of Chen 2020 take 41).
ACTIVE_SET_BUDGET = 80

#: Iterations of the first tier of the loop (the rest run only where these did not finish).
FIRST_TIER = 18


def _rotation(a: ca.SX, b: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``(c, s, h)`` with ``[c s; -s c] [a; b] = [h; 0]``; the identity where ``b = 0``."""
    h = ca.sqrt(a * a + b * b)
    zero = b == 0
    safe = ca.if_else(zero, 1.0, h)
    return ca.if_else(zero, 1.0, a / safe), ca.if_else(zero, 0.0, b / safe), ca.if_else(zero, a, h)


def active_set_qp_function(
    n: int,
    m: int,
    max_iter: int = ACTIVE_SET_BUDGET,
    tol: float = 1e-10,
    *,
    mirrored: int = 0,
) -> ca.Function:
    """``(H, g, A, b) -> (x, z, iterations, converged)``: Goldfarb-Idnani (module docstring).

    The same inputs and outputs as :func:`~slipoc.ocp.qp_ipm.ipm_qp_function` (``z`` the
    multipliers of ``A x <= b``, ``mirrored = k``: the last ``k`` rows of ``A`` are minus
    the ``k`` before them and are not read). A constraint counts as violated where
    ``a_i' x - b_i > tol (1 + |b_i|)``; ``converged`` is 1 when no constraint is violated
    at the returned point, 0 when the budget ran out or the constraints proved
    inconsistent (no step can reduce the violation: the problem is infeasible). ``H``
    must be positive definite (the flat stance QP's is: its least-squares stack has full
    column rank). ``iterations`` counts the adds and drops (``max_iter`` where the budget
    ran out).
    """
    k = mirrored
    if not 0 <= 2 * k <= m:
        raise InvalidParameterError("mirrored", k, f"an integer in [0, {m // 2}]")
    mu = m - k
    H, g, A = ca.SX.sym("H", n, n), ca.SX.sym("g", n), ca.SX.sym("A", m, n)
    L = cholesky_lower(H)

    def forward(r: ca.SX) -> list:
        """``L^-1 r`` (a column of n SX)."""
        y: list = [ca.SX(0)] * n
        for i in range(n):
            y[i] = (r[i] - sum((L[i][j] * y[j] for j in range(i)), ca.SX(0))) / L[i][i]
        return y

    # The distinct rows in the y coordinates: rows of A L^-T, i.e. (L^-1 a_i)'.
    Ah = ca.vertcat(*[ca.horzcat(*forward(A[i, :].T)) for i in range(mu)])
    y0 = -ca.vertcat(*forward(g))
    setup = ca.Function(
        "qp_as_setup",
        [H, g, A],
        [
            ca.vertcat(ca.vec(Ah), 1.0 / ca.sqrt(ca.sum2(Ah * Ah))),
            ca.vec(ca.vertcat(Ah, -Ah[mu - k :, :]).T),  # all m rows, row-major (lookups)
            y0,
            ca.vertcat(*[L[i][j] for i in range(n) for j in range(i + 1)]),
        ],
        {"cse": True},
    )

    # -- one iteration ---------------------------------------------------------------
    # state: y, Q (n x n, column-major), R (n x n), u (slot multipliers), idx (slot
    # constraint indices, -1 unused), q (active count), p (constraint
    # being added, -1 none), u_p (its multiplier so far), iterations, done, failed.
    # R is stored packed (its upper triangle by columns). No mask of the active set: an
    # active constraint holds with equality to rounding, far below the violation threshold.
    o_y, o_Q, o_R = 0, n, n + n * n
    o_u = o_R + n * (n + 1) // 2
    o_idx = o_u + n
    o_q = o_idx + n
    o_p = o_q + 1
    n_st = o_p + 5
    st = ca.SX.sym("state", n_st)
    ctx = ca.SX.sym("ctx", mu * n + mu + 2 * m + m * n)
    Ahs = ca.reshape(ctx[: mu * n], mu, n)
    inv_norm = ctx[mu * n : mu * n + mu]
    inv_norm = ca.vertcat(inv_norm, inv_norm[mu - k :]) if k else inv_norm
    bs = ctx[mu * n + mu : mu * n + mu + m]
    thr = ctx[mu * n + mu + m : mu * n + mu + 2 * m]  # violated: a_i' y - b_i > tol (1 + |b_i|)
    y = st[o_y:o_Q]
    Q = [[st[o_Q + c * n + r] for c in range(n)] for r in range(n)]  # Q[row][col]
    R = [
        [st[o_R + c * (c + 1) // 2 + r] if r <= c else ca.SX(0) for c in range(n)] for r in range(n)
    ]
    u = [st[o_u + j] for j in range(n)]
    idx = [st[o_idx + j] for j in range(n)]
    q = st[o_q]
    p_in, up, it = st[o_p], st[o_p + 1], st[o_p + 2]

    rows_times = mirrored_products(Ahs, k)[0]  # A_hat v

    # The common part: the constraint to add (where none is pending: of the violated ones,
    # a_i' y - b_i > tol (1 + |b_i|), the farthest, the violation over |a_i| in the y metric:
    # fewer constraints added and dropped than the largest violation), the primal direction
    # z in the null space of the active normals, the multipliers' direction r, the step
    # (full: p becomes active; partial: slot kk drops).
    viol = rows_times(y) - bs
    violated = viol > thr
    dist = viol * inv_norm
    best, best_i = ca.SX(0), ca.SX(-1)
    for i in range(m):
        worse = ca.logic_and(violated[i], dist[i] > best)
        best = ca.if_else(worse, dist[i], best)
        best_i = ca.if_else(worse, i, best_i)
    fresh = p_in < 0
    chosen = ca.vertcat(ca.if_else(fresh, best_i, p_in), ca.if_else(fresh, 0.0, up))
    choose = ca.Function("qp_as_choose", [st, ctx], [chosen], {"cse": True})
    # The chosen row a_p and b_p are looked up by index (MX get_nz: two loads, not a one-hot
    # product over all rows), then the direction and the step.
    p, up, b_p, n_p = ca.SX.sym("p"), ca.SX.sym("u_p"), ca.SX.sym("b_p"), ca.SX.sym("a_p", n)
    finished = p < 0  # nothing violated: the optimum
    v_p = ca.dot(n_p, y) - b_p  # a_p' y - b_p > 0
    d = [sum((Q[r][c] * n_p[r] for r in range(n)), ca.SX(0)) for c in range(n)]  # Q' n_p
    act = [q > j for j in range(n)]  # 1 for slot / column j in the active block
    d_free = [(1 - act[c]) * d[c] for c in range(n)]
    z = [sum((Q[r][c] * d_free[c] for c in range(n)), ca.SX(0)) for r in range(n)]
    # r = R^-1 d over the active block (0 outside it; R's diagonal is nonzero inside).
    rr: list = [ca.SX(0)] * n
    for i in reversed(range(n)):
        acc = d[i] - sum((R[i][j] * rr[j] for j in range(i + 1, n)), ca.SX(0))
        rr[i] = act[i] * acc / (R[i][i] + 1 - act[i])
    t1, kk = ca.SX(ca.inf), ca.SX(-1)
    for j in range(n):
        cand = ca.logic_and(act[j], rr[j] > 0)
        ratio = u[j] / ca.if_else(cand, rr[j], 1.0)
        smaller = ca.logic_and(cand, ratio < t1)
        t1 = ca.if_else(smaller, ratio, t1)
        kk = ca.if_else(smaller, j, kk)
    zz = sum((z[i] * n_p[i] for i in range(n)), ca.SX(0))
    moves = zz > 1e-14 * ca.dot(n_p, n_p)  # n_p not in the span of the active normals
    t2 = ca.if_else(moves, v_p / ca.if_else(moves, zz, 1.0), ca.inf)
    full = ca.logic_and(moves, t2 <= t1)
    failed = ca.logic_and(ca.logic_not(finished), ca.logic_and(ca.logic_not(moves), kk < 0))
    t = ca.if_else(full, t2, t1)
    t = ca.if_else(ca.logic_or(finished, failed), 0.0, t)
    tz = moves * t
    y1 = [y[i] - tz * z[i] for i in range(n)]  # reduces v_p
    u1 = [u[j] - t * rr[j] for j in range(n)]
    branch = ca.if_else(ca.logic_or(finished, failed), 0, ca.if_else(full, 1, 2))
    mid = ca.vertcat(*y1, *u1, up + t, p, kk, *d, branch, failed)
    n_mid = mid.numel()
    common = ca.Function("qp_as_direction", [st, p, up, n_p, b_p], [mid], {"cse": True})

    ms = ca.SX.sym("mid", n_mid)
    y_new, u1 = ms[:n], [ms[n + j] for j in range(n)]
    up1, p, kk = ms[2 * n], ms[2 * n + 1], ms[2 * n + 2]
    d = [ms[2 * n + 3 + j] for j in range(n)]
    failed = ms[n_mid - 1]
    act = [q > j for j in range(n)]

    def flat(M: list) -> list:  # column-major
        return [M[r][c] for c in range(n) for r in range(n)]

    def state(
        Qn: list,
        Rn: list,
        un: list,
        idn: list,
        qn: ca.SX,
        pn: float | ca.SX,
        upn: float | ca.SX,
    ) -> ca.SX:
        """The next state from the branch's factors, slots and pending constraint."""
        packed = [Rn[r][c] for c in range(n) for r in range(c + 1)]
        return ca.vertcat(y_new, *flat(Qn), *packed, *un, *idn, qn, pn, upn, it + 1, 0, 0)

    # Add p (full step): rotate d[q:] onto d[q] (columns q.. of Q), R's column q = d[:q+1].
    Qa = [row[:] for row in Q]
    da = d[:]
    for j in range(n - 1, 0, -1):
        free = 1 - act[j - 1]
        c, s, h = _rotation(da[j - 1], free * da[j])
        for r in range(n):
            qa, qb = Qa[r][j - 1], Qa[r][j]
            Qa[r][j - 1], Qa[r][j] = c * qa + s * qb, -s * qa + c * qb
        da[j - 1], da[j] = h, act[j - 1] * da[j]
    at_q = [q == c for c in range(n)]
    Ra = [[R[r][c] + at_q[c] * (r <= q) * da[r] for c in range(n)] for r in range(n)]
    ua = [u1[j] + at_q[j] * (up1 - u1[j]) for j in range(n)]
    ia = [idx[j] + at_q[j] * (p - idx[j]) for j in range(n)]
    add = ca.Function("qp_as_add", [st, ms], [state(Qa, Ra, ua, ia, q + 1, -1, 0)], {"cse": True})

    # Drop slot kk (partial step): shift the slots and R's columns after it left, then
    # rotate rows (and Q's columns) j, j + 1 to clear the subdiagonal it leaves (the
    # rotations are the identity where that entry is 0: before kk and after the block).
    after = [kk <= j for j in range(n)]
    last = n - 1
    Rd = [
        [ca.if_else(after[c], R[r][c + 1] if c < last else 0.0, R[r][c]) for c in range(n)]
        for r in range(n)
    ]
    Qd = [row[:] for row in Q]
    for j in range(n - 1):
        c, s, h = _rotation(Rd[j][j], Rd[j + 1][j])
        for cc in range(j + 1, n):
            ra, rb = Rd[j][cc], Rd[j + 1][cc]
            Rd[j][cc], Rd[j + 1][cc] = c * ra + s * rb, -s * ra + c * rb
        Rd[j][j], Rd[j + 1][j] = h, ca.SX(0)
        for r in range(n):
            qa, qb = Qd[r][j], Qd[r][j + 1]
            Qd[r][j], Qd[r][j + 1] = c * qa + s * qb, -s * qa + c * qb
    ud = [ca.if_else(after[j], u1[j + 1] if j < last else 0.0, u1[j]) for j in range(n)]
    idd = [ca.if_else(after[j], idx[j + 1] if j < last else -1.0, idx[j]) for j in range(n)]
    drop = ca.Function(
        "qp_as_drop", [st, ms], [state(Qd, Rd, ud, idd, q - 1, p, up1)], {"cse": True}
    )
    still = ca.Function(
        "qp_as_still", [st, ms], [ca.vertcat(st[: o_p + 3], 1, failed)]
    )  # nothing moves once stopped
    switch = ca.Function.conditional("qp_as_branch", [still, add], drop)
    sm, cm = ca.MX.sym("state", n_st), ca.MX.sym("ctx", mu * n + mu + 2 * m + m * n)
    pick_p = choose(sm, cm)
    row = ca.fmax(pick_p[0], 0)  # p = -1 (none violated): any row, unused
    off_b, off_rows = mu * n + mu, mu * n + mu + 2 * m
    a_p = cm.get_nz(False, off_rows + row * n + ca.DM(list(range(n))))
    mm = common(sm, pick_p[0], pick_p[1], a_p, cm.get_nz(False, off_b + row))
    step = ca.Function("qp_as_step", [sm, cm], [switch(mm[n_mid - 2], sm, mm)])
    done = ca.Function("qp_as_done", [st, ctx], [st[n_st - 2]])
    # Two tiers: the first FIRST_TIER iterations (most solves need fewer than 10, the
    # hardest flight QPs ~40), the rest behind one more check, so a solve that is done early
    # skips the rest in a branch per block of the first tier and one for the second.
    loop = bounded_loop("qp_as_loop", step, done, min(max_iter, FIRST_TIER))
    if max_iter > FIRST_TIER:
        more = bounded_loop("qp_as_more", step, done, max_iter - FIRST_TIER)
        keep = ca.Function("qp_as_keep", [sm, cm], [sm])
        tier = ca.Function.if_else("qp_as_tier", keep, more)
        first = loop(sm, cm)  # one call node: evaluated once
        loop = ca.Function("qp_as_tiers", [sm, cm], [tier(done(first, cm), first, cm)])

    # -- start, loop and answer ----------------------------------------------------------
    Hm, gm, Am, bm = (
        ca.MX.sym("H", n, n),
        ca.MX.sym("g", n),
        ca.MX.sym("A", m, n),
        ca.MX.sym("b", m),
    )
    ah, rows, y_start, l_low = setup(Hm, gm, Am)
    eye = ca.DM.eye(n)
    start = ca.vertcat(
        y_start,
        ca.vec(eye),
        ca.DM.zeros(n * (n + 1) // 2 + n),
        -ca.DM.ones(n),
        0,
        -1,
        0,
        0,
        0,
        0,
    )
    end = loop(start, ca.vertcat(ah, bm, tol * (1 + ca.fabs(bm)), rows))
    # x = L^-T y and the multipliers on the m constraints, from the slots.
    ys, ls = ca.SX.sym("y", n), ca.SX.sym("L", n * (n + 1) // 2)
    Lf: list = [[ca.SX(0)] * n for _ in range(n)]
    pos = 0
    for i in range(n):
        for j in range(i + 1):
            Lf[i][j] = ls[pos]
            pos += 1
    xs: list = [ca.SX(0)] * n
    for i in reversed(range(n)):
        xs[i] = (ys[i] - sum((Lf[j][i] * xs[j] for j in range(i + 1, n)), ca.SX(0))) / Lf[i][i]
    us, ids, qs = ca.SX.sym("u", n), ca.SX.sym("idx", n), ca.SX.sym("q")
    zs = ca.vertcat(
        *[
            sum(
                (ca.if_else(ca.logic_and(ids[j] == i, j < qs), us[j], 0.0) for j in range(n)),
                ca.SX(0),
            )
            for i in range(m)
        ]
    )
    answer = ca.Function(
        "qp_as_answer", [ys, ls, us, ids, qs], [ca.vertcat(*xs), zs], {"cse": True}
    )
    x_out, z_out = answer(end[o_y:o_Q], l_low, end[o_u:o_idx], end[o_idx:o_q], end[o_q])
    # NaN data compare false: a NaN row or bound is never "violated", a NaN H or g ends at
    # once. So converged also needs x and A x - b finite (the distinct rows; the mirrored
    # rows' bounds too), one product at the end.
    xa, Aa, ba = ca.SX.sym("x", n), ca.SX.sym("A", m, n), ca.SX.sym("b", m)
    finite = ca.Function(
        "qp_as_finite",
        [xa, Aa, ba],
        [all_finite(ca.vertcat(xa, Aa[:mu, :] @ xa - ba[:mu], ba[mu:]))],
        {"cse": True},
    )
    converged = ca.logic_and(
        ca.logic_and(end[n_st - 2], ca.logic_not(end[n_st - 1])), finite(x_out, Am, bm)
    )
    return ca.Function(
        f"qp_as_{n}_{m}",
        [Hm, gm, Am, bm],
        [x_out, z_out, end[o_p + 2], converged],
        ["H", "g", "A", "b"],
        ["x", "z", "iterations", "converged"],
    )
