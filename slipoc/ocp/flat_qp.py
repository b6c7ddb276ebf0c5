"""The stance flat-output QP of Chen 2020 (14), built once and re-solved per plan.

From a stance state ``x_s^0`` with inputs ``u^0`` (Chen 2020 (10)), the flat
outputs ``y = (y1, y2)`` (the foot-to-mass vector) are polynomials of degree
N on the horizon ``[0, T]``, ``T`` the stance time of the passive reference::

    min_c  int_0^T sum_i q_i |y^(i)(t) - y_ref^(i)(t)|^2 dt      i = 0, 1, 2
           + sum_j Q_j (z_j(T) - z_j^d)^2          z = (y1, y1dot, y2, y2dot)
    s.t.   y^(i)(0) = y^(i)_0,  i = 0, 1, 2   (u continuous at touchdown)
           y2dot(T) >= eps,  y2ddot(T) = -g    (Chen 2020 S_TO: zero vertical force)
           d^3 y2/dt^3 (T) <= -takeoff_jerk    (the force crosses zero downward at T)
           [ground]  y2ddot(s_c T) >= -g       (unilateral ground force, linear)
           [limits]  |u1| <= u1_max, |u2| <= u2_max  (linearised, see below)

Basis: :class:`~slipoc.ocp.basis.LegendreBasis` on ``s = t / T`` by default
(the monomials of Chen 2020 (12) give a Gram matrix with condition ~1e14 at
N = 6); :meth:`StancePlan.monomial` reports the seed's ``alpha, beta``.

Cost integration: Gauss-Legendre with ``n_quadrature >= N + 1`` nodes
integrates the polynomial part exactly (degree 2N); the reference enters
through its values at the nodes, i.e. exactly through its interpolant of
degree ``n_quadrature - 1`` (spectrally close to the smooth passive
trajectory; tests compare with adaptive quadrature). The cost is kept as a
least-squares stack ``|W c - b|^2``. The seven equalities are eliminated
(``c = c_p + Z xi``, Z computed once: the equality rows only scale with T),
and the stack is reduced by a QR factorisation to ``|R xi - h|^2``; clarabel
then sees ``min |r|^2, R xi - r = h, G xi <= g`` (``form="least_squares"``),
which keeps the conditioning of R rather than squaring it as the plain
``P = 2 R^T R`` form does (``form="normal"``, kept for comparison; measured on
disturbed touchdowns at N = 8-12 its "Solved" optimum is 1e-4 off in the
objective and 0.3-0.5 mm off in the trajectory, the least-squares form 1e-11
and 2e-8 m, against cvxpy).

Input limits: (8) gives ``u = psi(y, yddot)`` (velocities do not enter). It
is linearised about the passive reference at each node,
``u ~ psi(y_r, a_r) + J_y (y - y_r) + J_a (yddot - a_r)``, exact to first
order in the deviation from the reference; with ``limits="constraints"``
``|u_lin| <= u_max`` at the collocation nodes, with ``limits="penalty"`` the
seed's soft term ``limit_weight int (u1/u1_max)^2 + (u2/u2_max)^2 dt`` (its
``|nu - nu_ref|_R^2`` with ``nu_ref = 0``, the passive inputs) joins the
least-squares stack. Collocation nodes are Chebyshev-Lobatto in ``(0, 1]``
(``s = 0`` is fixed by the initial state; they cluster at the ends, where
the polynomial overshoots most between nodes). ``u2`` is bilinear in
``(y, yddot)``: ``linearization_iterations = 2`` re-linearises about the
first solution.

Solvers: ``solver="clarabel"`` builds the clarabel problem once and updates
its values per plan (``DefaultSolver.update``); ``solver="cvxpy"`` is the same
problem with cvxpy Parameters (``is_dpp()`` asserted) and any of its QP
solvers. A "Solved" status is checked against the constraints
(:attr:`StancePlan.violation`); beyond ``check_tol`` the plan is
``"inaccurate"``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypedDict

import casadi as ca
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from ..codegen import FastCall
from ..errors import SolveError
from ..models import actuated as M
from ..options import Array, Count, Flag, Number, Refusals, Schema, Text, documented, param
from .basis import BasisFamily, LegendreBasis, MonomialBasis, gauss_nodes
from .passive_reference import PassiveReference, ReferenceBuilder

if TYPE_CHECKING:
    import clarabel
    import cvxpy as cp

#: One plan's QP data (:meth:`StanceQP.data`): arrays by name and the float ``"const"``.
QPData = dict[str, Any]
#: A linearisation point of the inputs: the flat outputs and their accelerations at the nodes.
LinearisationPoint = tuple[np.ndarray, np.ndarray]


class SolverInfo(TypedDict, total=False):
    """What a solver reports: its status, iterations, own time [s], why it failed."""

    status: str
    iterations: int
    solve_time: float
    reason: str


#: A solver's answer: the reduced unknowns (None on failure), the plan status, its report.
Solved = tuple[np.ndarray | None, str, SolverInfo]

__all__ = ["FlatQPOptions", "StanceQP", "StancePlan"]


_NONNEG = Number(0.0)
_POS = Number(0.0, low_open=True)


@documented
@dataclass(frozen=True, kw_only=True)
class FlatQPOptions(Schema):
    """Options of the stance QP (Chen 2020 (14)); the flat studies take theirs from here."""

    degree: int = param(
        "Polynomial degree N of each flat output (Legendre basis by default).",
        Number(4, 16, integer=True),
        8,
    )
    basis: str = param("Polynomial basis.", Text(("legendre", "monomial")), "legendre")
    weights_running: tuple = param(
        "Running-cost weights q on (y, ydot, yddot) (three numbers).",
        Array(_NONNEG),
        (1e3, 10.0, 1e-2),
        unit="1/(m^2 s), s/m^2, s^3/m^2",
    )
    weights_terminal: tuple = param(
        "Terminal-cost weights Q on (y1, y1dot, y2, y2dot) at T (four numbers).",
        Array(_NONNEG),
        (1e2, 1e4, 1e4, 1e4),
    )
    eps: float = param(
        "Lower bound on the take-off vertical velocity y2dot(T).", _NONNEG, 0.01, unit="m/s"
    )
    n_quadrature: int | None = param(
        "Gauss nodes of the running cost, at least degree + 1 (none: degree + 5).",
        Count(1000),
        None,
    )
    n_collocation: int = param(
        "Interior collocation nodes of the ground-force and limit constraints.", Count(1000), 11
    )
    reference: str = param(
        'Passive reference of the stance QP: "closed_form" (the analytic stance map, '
        'microseconds; its stance time up to 7 % long), "fixed_step" (the exact passive stance '
        "by fixed-step RK4 in the graph, T by Newton from the closed form: microseconds, "
        '0.01 %) or "integrate" (exact, milliseconds); slipoc.ocp.passive_reference.',
        Text(("closed_form", "integrate", "fixed_step")),
        "closed_form",
    )
    ground_force: bool = param(
        "Impose yddot_2 >= -g (the foot pushes) at the collocation nodes.", Flag(), True
    )
    limits: str = param(
        'Actuator limits |u1| <= u1_max, |u2| <= u2_max: "constraints" (linearised, at '
        'collocation nodes), "penalty" (soft) or "none".',
        Text(("none", "penalty", "constraints")),
        "constraints",
    )
    u1_max: float = param("Leg-length actuator limit.", _POS, 0.1, unit="m")
    u2_max: float = param("Hip torque limit.", _POS, 400.0, unit="N m")
    limit_weight: float = param("Weight of the soft limit penalty.", _NONNEG, 1.0, unit="1/s")
    solver: str = param("QP solver.", Text(("clarabel", "cvxpy")), "clarabel")
    codegen_qp: str = param(
        "QP method inside the generated-C stance QP (slipoc.ocp.flat_qp_function; the Python "
        'plan uses solver): "active_set" (Goldfarb-Idnani dual method, slipoc.ocp.qp_active: '
        "a few cheap iterations, as few constraints are active; where it does not reach ok, "
        'the interior point in a short-circuit branch) or "interior_point" '
        "(Mehrotra's method, slipoc.ocp.qp_ipm: about 12 full Newton steps).",
        Text(("active_set", "interior_point")),
        "active_set",
    )
    cvxpy_solver: str = param(
        'cvxpy\'s solver name ("CLARABEL", "OSQP", "SCS") when solver = "cvxpy".',
        Text(),
        "CLARABEL",
    )
    form: str = param(
        "How the cost reaches the solver.", Text(("least_squares", "normal")), "least_squares"
    )
    tol: float = param("Solver tolerance (gap and feasibility).", _POS, 1e-9)
    static_regularization: float | None = param(
        "Clarabel's static regularisation constant (none: clarabel's 1e-8).", _POS, None
    )
    check_tol: float = param(
        'Constraint violation above which a "Solved" plan is "inaccurate".', _POS, 1e-6
    )
    takeoff_jerk: float | None = param(
        "d^3 y2 / dt^3 (T) <= -takeoff_jerk: the vertical force crosses zero downward at T, so "
        "the simulator's take-off event (a + to - crossing) fires there (none: no such "
        "constraint).",
        _NONNEG,
        1.0,
        unit="m/s^3",
    )
    linearization_iterations: int = param(
        "Solves per plan with input limits: the first linearises (8) about the passive "
        "reference, each further one about the previous solution (the bilinear terms of u2 "
        "make the first linearisation off by ~100 N m on large corrections).",
        Count(20),
        1,
    )

    def _cross(self) -> Refusals:
        for name, n in (("weights_running", 3), ("weights_terminal", 4)):
            if len(getattr(self, name)) != n:
                yield (name,), f"must be {n} numbers; got {len(getattr(self, name))}"
        if self.n_quadrature is not None and self.n_quadrature < self.degree + 1:
            yield (
                ("n_quadrature",),
                f"must be >= degree + 1 = {self.degree + 1}; got {self.n_quadrature}",
            )

    @property
    def quadrature_nodes(self) -> int:
        return self.n_quadrature or self.degree + 5


@dataclass
class StancePlan:
    """A solved stance QP: flat-output polynomials on ``[0, T]`` from the planning instant.

    ``status``: ``"ok"``, ``"infeasible"``, ``"inaccurate"`` (the solver said
    Solved but a constraint is violated by more than ``check_tol``),
    ``"no_reference"`` (the passive leg does not lift off from this state) or
    ``"solver_failed"``. ``coefs`` is ``(2, N + 1)`` in ``basis``;
    ``timings`` [s]: ``reference``, ``build``, ``solve`` (wall, around the
    solver call), ``solver`` (the solver's own), ``total``.
    """

    status: str
    reason: str
    T: float
    coefs: np.ndarray
    basis: BasisFamily
    objective: float = math.nan
    violation: float = math.nan
    iterations: int = 0
    solver_status: str = ""
    timings: dict[str, float] = field(default_factory=dict)
    reference: PassiveReference | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> StancePlan:
        if not self.ok:
            raise SolveError(f"stance QP {self.status}: {self.reason}")
        return self

    def flat(self, t: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """The order-th derivative of (y1, y2) at times t from the plan start: ``(len(t), 2)``."""
        return self.basis.matrix(t, order, self.T) @ self.coefs.T

    def monomial(self) -> tuple[np.ndarray, np.ndarray]:
        """Chen 2020 (12)'s ``alpha, beta``: ascending coefficients in t [s] of y1, y2."""
        return (
            self.basis.to_monomial(self.coefs[0], self.T),
            self.basis.to_monomial(self.coefs[1], self.T),
        )

    def takeoff(self) -> np.ndarray:
        """The planned take-off flat state ``(y1, y1dot, y2, y2dot)``."""
        y, yd = self.flat([self.T], 0)[0], self.flat([self.T], 1)[0]
        return np.array([y[0], yd[0], y[1], yd[1]])


def _linearised_inputs() -> ca.Function:
    """casadi ``(y, a, p) -> (u, J)`` with J = du/d(y, a), from Chen 2020 (8)."""
    y, a, p = ca.SX.sym("y", 2), ca.SX.sym("a", 2), ca.SX.sym("p", 4)
    _, u = M.state_from_flat(y, ca.SX(2, 1), a, p)
    return ca.Function(
        "flat_input_linearisation",
        [y, a, p],
        [u, ca.jacobian(u, ca.vertcat(y, a))],
        ["y", "yddot", "p"],
        ["u", "J"],
    )


class StanceQP:
    """Chen 2020 (14) for one leg: structure built once, values updated per :meth:`plan`.

    Parameters
    ----------
    params : sequence
        ``(m, k, l0, g)``.
    target : sequence of 4
        Desired take-off flat state ``(y1, y1dot, y2, y2dot)`` [m, m/s].
    options : FlatQPOptions

    Examples
    --------
    >>> import numpy as np
    >>> qp = StanceQP((80.0, 11000.0, 1.0, 9.81), (0.4995, 4.5, 0.8663, 1.7365))
    >>> xs = np.array([np.pi / 2 + 0.523, -3.031, 1.0, -3.752])  # a touchdown
    >>> plan = qp.plan(xs, (0.0, 0.0))
    >>> plan.status, bool(abs(plan.flat([plan.T], 2)[0, 1] + 9.81) < 1e-7)
    ('ok', True)
    """

    def __init__(
        self,
        params: Sequence[float] | np.ndarray,
        target: Sequence[float] | np.ndarray,
        options: FlatQPOptions | None = None,
    ) -> None:
        self.o = o = options or FlatQPOptions()
        self.p = np.asarray(params, float)
        self.g = float(self.p[3])
        self.target = np.asarray(target, float)
        self.basis = (LegendreBasis if o.basis == "legendre" else MonomialBasis)(o.degree)
        self.n = n = self.basis.size
        self.sq, self.wq = gauss_nodes(o.quadrature_nodes)
        # Chebyshev-Lobatto nodes without s = 0 (fixed by the initial state): they cluster
        # at the ends, where a polynomial between equispaced nodes overshoots most.
        k = np.arange(1, o.n_collocation + 1)
        self.sc = 0.5 * (1.0 - np.cos(np.pi * k / o.n_collocation))
        self.refb = ReferenceBuilder(self.p, np.concatenate([self.sq, self.sc]), o.reference)
        self._flat0 = FastCall(M.functions()["flat_from_state"])
        # p is shared by every node (a non-repeated input of the map).
        self._lin = FastCall(
            _linearised_inputs().map(
                "flat_input_linearisation_map", "serial", self.sq.size + self.sc.size, [2], []
            )
        )
        # Normalised basis matrices (divided by T^i per plan for the time derivatives).
        self.Bq = [self.basis.normalised(self.sq, i) for i in range(3)]
        self.Bc = [self.basis.normalised(self.sc, i) for i in range(3)]
        self.B0 = [self.basis.normalised([0.0], i)[0] for i in range(3)]
        self.B1 = [self.basis.normalised([1.0], i)[0] for i in range(3)]
        self.m_eq = 7
        q, Q = o.weights_running, o.weights_terminal
        self._sq = [math.sqrt(v) for v in q]
        self._Wq = [self.Bq[i] * self._sq[i] for i in range(3)]
        self._sQ = np.sqrt(np.asarray(Q, float))
        Wt = np.zeros((4, 2 * n))
        for r, (j, i) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            Wt[r, j * n : (j + 1) * n] = self._sQ[r] * self.B1[i]
        self._Wt = Wt
        self._it = np.array([0, 1, 0, 1])
        # Equalities E_0 c = e / d_T: the flat state at s = 0, then y2ddot at s = 1.
        E0 = np.zeros((7, 2 * n))
        for i in range(3):
            for j in range(2):
                E0[2 * i + j, j * n : (j + 1) * n] = self.B0[i]
        E0[6, n:] = self.B1[2]
        self._E0, self._ie = E0, np.array([0, 0, 1, 1, 2, 2, 2])
        self._E0pinv = np.linalg.pinv(E0)
        vt = np.linalg.svd(E0)[2]
        self._Z = vt[7:].T  # orthonormal null space of the equalities
        nc = o.n_collocation
        self._lim = np.concatenate([np.full(nc, o.u1_max), np.full(nc, o.u2_max)])
        self.m_in = (
            1
            + (o.takeoff_jerk is not None)
            + (o.n_collocation - 1 if o.ground_force else 0)
            + (4 * o.n_collocation if o.limits == "constraints" else 0)
        )
        self.B1_3 = self.basis.normalised([1.0], 3)[0]
        self._B0all = np.vstack([self.Bq[0], self.Bc[0]])
        self._B2all = np.vstack([self.Bq[2], self.Bc[2]])
        self._solver: clarabel.DefaultSolver | None = None
        self._cvx: tuple[cp.Problem, cp.Variable, dict[str, cp.Parameter]] | None = None
        self.solves = 0

    # -- the problem data ------------------------------------------------------
    def data(
        self,
        xs: np.ndarray,
        u0: np.ndarray,
        ref: PassiveReference | None = None,
        lin_point: LinearisationPoint | None = None,
    ) -> tuple[QPData | None, PassiveReference]:
        """The plan's QP data from ``xs`` (Chen 2020 x_s) and ``u0``, or None without reference.

        Returns ``(d, ref)`` with ``d`` a dict: the full problem ``|W c - b|^2``
        (as ``R, h, const``), ``E c = e``, ``G c <= hh`` (c stacks the
        coefficients of y1, then y2), and its reduction to the null space of
        the equalities, ``c = c_p + Z xi``: ``Rz xi - hz``, ``Gz xi <= gz``.
        E is ``D_T E_0`` with ``D_T`` a diagonal of powers of 1/T, so Z is
        computed once and only ``c_p`` changes with T.
        """
        o, n, g = self.o, self.n, self.g
        ref = self.refb(xs) if ref is None else ref
        if not ref.ok:
            return None, ref
        T, nq = ref.T, self.sq.size
        sw = np.sqrt(T * self.wq)
        W1 = np.vstack([self._Wq[i] * (sw / T**i)[:, None] for i in range(3)])
        b1 = np.concatenate(
            [self._sq[i] * sw[:, None] * r[:nq] for i, r in enumerate((ref.y, ref.ydot, ref.yddot))]
        )  # (3 nq, 2)
        k = W1.shape[0]
        W = np.zeros((2 * k + 4, 2 * n))
        W[:k, :n], W[k : 2 * k, n:] = W1, W1
        W[2 * k :] = self._Wt / self._Tpow_t(T)[:, None]
        b = np.concatenate([b1[:, 0], b1[:, 1], self._sQ * self.target])
        lin = None if o.limits == "none" else self._linear_inputs(ref, T, lin_point)
        if o.limits == "penalty" and lin is not None:  # (lin is None only for "none")
            Aq, bq = lin[0][: 2 * nq], lin[1][: 2 * nq]  # u1 at the nodes, then u2
            w = math.sqrt(o.limit_weight) * np.concatenate([sw / o.u1_max, sw / o.u2_max])
            W = np.vstack([W, Aq * w[:, None]])
            b = np.concatenate([b, -bq * w])
        y0, yd0, ydd0 = self._flat0(xs, u0, self.p)
        e = np.concatenate([y0, yd0, ydd0, [-g]])
        dT = self._Tpow_e(T)
        E = self._E0 * dT[:, None]
        c_p = self._E0pinv @ (e / dT)
        G = np.zeros((self.m_in, 2 * n))
        hh = np.zeros(self.m_in)
        G[0, n:], hh[0] = -self.B1[1] / T, -o.eps
        r = 1
        if o.takeoff_jerk is not None:
            G[1, n:], hh[1] = self.B1_3 / T**3, -o.takeoff_jerk
            r = 2
        # Inequality rows are scaled to O(1) (per g, per limit): u2 rows are otherwise
        # ~1e4 times the u1 rows, which first-order solvers (OSQP) do not survive.
        if o.ground_force:
            nc = self.sc.size - 1  # at s = 1 the take-off equality holds it
            G[r : r + nc, n:], hh[r : r + nc] = -self.Bc[2][:nc] / (g * T**2), 1.0
            r += nc
        if o.limits == "constraints" and lin is not None:
            Ac, bc = lin[0][2 * nq :], lin[1][2 * nq :]
            lim = self._lim
            G[r : r + len(lim)], hh[r : r + len(lim)] = Ac / lim[:, None], 1.0 - bc / lim
            G[r + len(lim) :], hh[r + len(lim) :] = -Ac / lim[:, None], 1.0 + bc / lim
        WZ = W @ self._Z
        Qm, Rz = np.linalg.qr(WZ)
        bz = b - W @ c_p
        hz = Qm.T @ bz
        d = {
            "W": W,
            "b": b,
            "Rz": Rz,
            "hz": hz,
            "const": float(bz @ bz - hz @ hz),
            "E": E,
            "e": e,
            "G": G,
            "hh": hh,
            "Gz": G @ self._Z,
            "gz": hh - G @ c_p,
            "c_p": c_p,
        }
        return d, ref

    def _Tpow_t(self, T: float) -> np.ndarray:
        return T ** self._it.astype(float)

    def _Tpow_e(self, T: float) -> np.ndarray:
        return T ** -self._ie.astype(float)

    def _linear_inputs(
        self, ref: PassiveReference, T: float, lin_point: LinearisationPoint | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``A`` and offsets ``b`` of ``u_lin = A c + b``: u1 at all nodes, then u2.

        Node order: quadrature nodes then collocation nodes, each block
        ``[u1 at quadrature, u2 at quadrature, u1 at collocation, u2 at collocation]``.
        """
        n, nq = self.n, self.sq.size
        ya, aa = (ref.y, ref.yddot) if lin_point is None else lin_point
        u, J = self._lin(ya.ravel(), aa.ravel(), self.p)
        u = u.reshape(-1, 2)  # (nodes, 2)
        J = J.reshape(len(u), 4, 2).transpose(0, 2, 1)
        B0 = self._B0all
        B2 = self._B2all / T**2
        Y = np.concatenate([ya, aa], axis=1)  # (nodes, 4): the linearisation point
        # rows[k, m] = d u_m / d c at node k: (nodes, 2, 2n), the y1 block then the y2 block
        rows = np.concatenate(
            [
                J[:, :, 0, None] * B0[:, None] + J[:, :, 2, None] * B2[:, None],
                J[:, :, 1, None] * B0[:, None] + J[:, :, 3, None] * B2[:, None],
            ],
            axis=2,
        )
        off = u - np.einsum("kmj,kj->km", J, Y)
        A = np.concatenate(
            [
                rows[:nq].transpose(1, 0, 2).reshape(2 * nq, 2 * n),
                rows[nq:].transpose(1, 0, 2).reshape(-1, 2 * n),
            ]
        )
        b = np.concatenate([off[:nq].T.ravel(), off[nq:].T.ravel()])
        return A, b

    # -- solving -------------------------------------------------------------
    def reset(self) -> None:
        """Forget the solver's state: the next plan sets its solver up afresh.

        Clarabel scales the problem (equilibration) when it is set up and keeps that scaling
        through :meth:`clarabel.DefaultSolver.update`, and cvxpy's solvers warm-start from
        the last solution, so a plan's last digits (1e-9 to 1e-7 relative) would depend on
        which plans came before. A run that resets first gives the same plans whatever ran
        before it in the process (a sweep's worker, a cached controller).
        """
        self._solver = None
        self._cvx = None

    def plan(
        self,
        xs: npt.ArrayLike,
        u0: npt.ArrayLike = (0.0, 0.0),
        ref: PassiveReference | None = None,
    ) -> StancePlan:
        """Solve Chen 2020 (14) from stance state ``xs`` (its x_s) with current inputs ``u0``."""
        t0 = time.perf_counter()
        xs, u0 = np.asarray(xs, float), np.asarray(u0, float)
        d, ref = self.data(xs, u0, ref)
        t1 = time.perf_counter()
        empty = np.full((2, self.n), np.nan)
        if d is None:
            return StancePlan(
                "no_reference",
                "the passive leg does not lift off with the mass rising from this state",
                ref.T,
                empty,
                self.basis,
                timings={"reference": ref.wall_time, "total": t1 - t0},
                reference=ref,
            )
        solve = self._solve_clarabel if self.o.solver == "clarabel" else self._solve_cvxpy
        xi, status, info = solve(d)
        n_lin = self.o.linearization_iterations if self.o.limits != "none" else 1
        for _ in range(n_lin - 1):
            if xi is None:
                break
            c = (d["c_p"] + self._Z @ xi).reshape(2, self.n)
            s_all = self.refb.s * ref.T
            pt = (
                self.basis.matrix(s_all, 0, ref.T) @ c.T,
                self.basis.matrix(s_all, 2, ref.T) @ c.T,
            )
            d2, _ = self.data(xs, u0, ref, pt)
            if d2 is None:  # not reached: data() has a reference (ref is ok)
                break
            xi2, status2, info2 = solve(d2)
            if xi2 is None:  # keep the previous linearisation's answer
                break
            d, xi, status = d2, xi2, status2
            info = {**info2, "iterations": info["iterations"] + info2["iterations"]}
        t2 = time.perf_counter()
        self.solves += 1
        timings = {
            "reference": ref.wall_time,
            "build": t1 - t0 - ref.wall_time,
            "solve": t2 - t1,
            "solver": info.get("solve_time", math.nan),
            "total": t2 - t0,
        }
        if xi is None:
            return StancePlan(
                status,
                info.get("reason", ""),
                ref.T,
                empty,
                self.basis,
                timings=timings,
                iterations=info.get("iterations", 0),
                solver_status=info.get("status", ""),
                reference=ref,
            )
        c = d["c_p"] + self._Z @ xi
        viol = max(
            float(np.max(np.abs(d["E"] @ c - d["e"]))),
            float(np.max(d["G"] @ c - d["hh"], initial=0.0)),
        )
        scale = max(1.0, float(np.max(np.abs(d["e"]))))
        status, reason = "ok", ""
        if viol > self.o.check_tol * scale:
            status, reason = (
                "inaccurate",
                f"the solver's solution violates a constraint by {viol:.3g}",
            )
        obj = float(np.sum((d["W"] @ c - d["b"]) ** 2))
        return StancePlan(
            status,
            reason,
            ref.T,
            c.reshape(2, self.n),
            self.basis,
            obj,
            viol,
            info.get("iterations", 0),
            info.get("status", ""),
            timings,
            ref,
        )

    @property
    def n_free(self) -> int:
        """Unknowns left after the 7 equalities: ``2 (N + 1) - 7``."""
        return self._Z.shape[1]

    def _assemble(self, d: QPData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """Clarabel's ``P, q, A, b`` (dense) of the reduced problem in the chosen form."""
        nf, Rz, hz = self.n_free, d["Rz"], d["hz"]
        if self.o.form == "least_squares":
            # z = (xi, r): min |r|^2 s.t. Rz xi - r = hz, Gz xi <= gz.
            A = np.zeros((nf + self.m_in, 2 * nf))
            A[:nf, :nf], A[:nf, nf:] = Rz, -np.eye(nf)
            A[nf:, :nf] = d["Gz"]
            P = np.zeros((2 * nf, 2 * nf))
            P[nf:, nf:] = 2 * np.eye(nf)
            return P, np.zeros(2 * nf), A, np.concatenate([hz, d["gz"]]), nf
        return 2 * Rz.T @ Rz, -2 * Rz.T @ hz, d["Gz"], d["gz"], 0

    def _solve_clarabel(self, d: QPData) -> Solved:
        import clarabel

        P, q, A, b, n_zero = self._assemble(d)
        if self._solver is None:
            nf = self.n_free
            self._Apat = np.ones(A.shape, bool)
            if self.o.form == "least_squares":
                self._Apat[:nf, nf:] = np.eye(nf, dtype=bool)
                self._Apat[nf:, nf:] = False
                self._Ppat = P != 0
            else:
                self._Ppat = np.triu(np.ones(P.shape, bool))
            s = clarabel.DefaultSettings()
            s.verbose = False
            s.presolve_enable = False  # keeps the structure fixed for update()
            s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = self.o.tol
            s.tol_ktratio = 1e-8
            if self.o.static_regularization is not None:
                s.static_regularization_constant = self.o.static_regularization
            cones = ([clarabel.ZeroConeT(n_zero)] if n_zero else []) + [
                clarabel.NonnegativeConeT(self.m_in)
            ]
            self._solver = clarabel.DefaultSolver(
                _csc(self._Ppat, P.T[self._Ppat.T]),
                q,
                _csc(self._Apat, A.T[self._Apat.T]),
                b,
                cones,
                s,
            )
        elif self.o.form == "normal":
            self._solver.update(P=P.T[self._Ppat.T], q=q, A=A.T[self._Apat.T], b=b)
        else:
            self._solver.update(A=A.T[self._Apat.T], b=b)
        sol = self._solver.solve()
        st = str(sol.status)
        info: SolverInfo = {
            "status": st,
            "iterations": int(sol.iterations),
            "solve_time": float(sol.solve_time),
        }
        if st not in ("Solved", "AlmostSolved"):
            info["reason"] = f"clarabel: {st}"
            return None, ("infeasible" if "Infeasible" in st else "solver_failed"), info
        return np.asarray(sol.x)[: self.n_free], "ok", info

    def _solve_cvxpy(self, d: QPData) -> Solved:
        import cvxpy as cp

        keys = ("Rz", "hz", "Gz", "gz")
        if self._cvx is None:
            xi = cp.Variable(self.n_free)
            par = {k: cp.Parameter(d[k].shape) for k in keys}
            prob = cp.Problem(
                cp.Minimize(cp.sum_squares(par["Rz"] @ xi - par["hz"])),
                [par["Gz"] @ xi <= par["gz"]],
            )
            assert prob.is_dpp(), "the stance QP must be DPP (parameters enter affinely)"
            self._cvx = (prob, xi, par)
        prob, xi, par = self._cvx
        for k in keys:
            par[k].value = d[k]
        name = self.o.cvxpy_solver.upper()
        kw: dict[str, float] = {}
        if name == "CLARABEL":
            kw = dict(tol_gap_abs=self.o.tol, tol_gap_rel=self.o.tol, tol_feas=self.o.tol)
            if self.o.static_regularization is not None:
                kw["static_regularization_constant"] = self.o.static_regularization
        elif name == "OSQP":
            kw = dict(eps_abs=self.o.tol, eps_rel=self.o.tol, max_iter=200000, polish=True)
        elif name == "SCS":
            kw = dict(eps_abs=self.o.tol, eps_rel=self.o.tol, max_iters=200000)
        try:
            prob.solve(solver=name, warm_start=True, **kw)
        except Exception as exc:  # cvxpy raises SolverError on a solver failure
            return None, "solver_failed", {"status": "error", "reason": f"cvxpy: {exc}"}
        st = str(prob.status)
        stats = prob.solver_stats
        info: SolverInfo = {
            "status": st,
            "iterations": int(stats.num_iters or 0),
            "solve_time": float(stats.solve_time or math.nan),
        }
        if st not in ("optimal", "optimal_inaccurate") or xi.value is None:
            info["reason"] = f"cvxpy/{name}: {st}"
            return None, ("infeasible" if "infeasible" in st else "solver_failed"), info
        return np.asarray(xi.value, float), "ok", info


def _csc(pattern: np.ndarray, values: np.ndarray) -> sp.csc_matrix:
    """A CSC matrix with the given (explicit) pattern and values in column-major order."""
    rows, cols = np.nonzero(pattern.T)  # column-major enumeration: (col, row) pairs
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=pattern.shape[1]))])
    return sp.csc_matrix((values, cols, indptr), shape=pattern.shape)
