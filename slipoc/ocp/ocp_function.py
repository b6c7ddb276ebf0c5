"""The N-stride running OCP on an analytic apex map as one casadi Function (C, no Python).

:class:`~slipoc.ocp.RunningOCP` solves its multiple-shooting problem (the module
docstring of :mod:`slipoc.ocp.multiple_shooting`: apex nodes linked by one of
Ankarali 2010's analytic return maps, the tracking and effort cost, the touchdown
and liftoff guards) with IPOPT from Python. Here the same NLP, built by the same
preset on :class:`~slipoc.ocp.gait.GaitOCP`, is the parametric solver Function of
:meth:`GaitOCP.to_function <slipoc.ocp.gait.GaitOCP.to_function>`: casadi's
``sqpmethod`` with ``qrqp`` (exact Hessian, eigenvalues reflected for the convex
QP), which casadi generates as plain C with no allocation after the work arrays.
Around it, in the same graph:

* the input screen (a short-circuit ``if_else`` before the solver): a non-finite
  entry or an out-of-range apex, target or ground height returns the bad-input code
  with every other output 0, and the solver does not run;
* warm starting: the primal-dual point ``(x0, lam_x0, lam_g0)`` goes in and the
  solution's ``(x, lam_x, lam_g)`` comes out, so a control loop passes the last
  solution (shifted by one stride, as :mod:`slipoc.closed_loop.receding` does) to
  the next solve;
* the status, from the KKT conditions at the returned point (generated solvers
  report only success or failure): the stationarity of the Lagrangian (the
  solver's own ``nlp_grad``), the complementarity of the bound and constraint
  multipliers, and the constraint violation.

The status codes are passed in (``codes``: the integers of
:data:`slipoc.control.deadbeat_function.STATUS_CODES`, defined in the control layer
above this one), their meanings here are :data:`OCP_MEANINGS`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..errors import InvalidParameterError
from .multiple_shooting import RunningOCP, RunningOCPOptions

if TYPE_CHECKING:
    from ..slip import SLIP
    from .multiple_shooting import OCPSolution

__all__ = ["OCP_MEANINGS", "RunningOCPFunction"]

#: What each status code means for the OCP solve.
OCP_MEANINGS = {
    "ok": "the KKT conditions hold to kkt_tol at a feasible point, no input at its bound",
    "saturated": "as ok, with an input of the plan at a bound of its box",
    "not_converged": "the SQP iteration budget ran out: the point is feasible but its KKT "
    "residual is above kkt_tol",
    "infeasible": "a constraint is violated by more than feasibility_tol at the returned "
    "point (the constraints cannot be met, or the budget ran out before they were), or the "
    "solver returned a non-finite point (then the outputs are 0 and x, lam_x, lam_g the warm "
    "start)",
    "bad_input": "an input is NaN or infinite, or out of range (an apex or target height "
    "outside (h[0], 100 l0], a speed outside [0, 100] m/s, a ground height beyond 10 l0): "
    "every output but status is 0 and the solver does not run",
}

#: Options of the generated solver over GaitOCP's SQP defaults (settings.nlpsol_options),
#: with the iteration budget added by :class:`RunningOCPFunction`: no convexification.
#: qrqp takes the exact Hessian as it is (positive semidefinite on the analytic maps'
#: OCPs near their optima); casadi 3.8's eigen-reflect returns no status on this
#: problem, and "regularize" shifts the Hessian so far that 30 iterations do not converge.
SQP_OPTIONS = {"convexify_strategy": "none"}

#: Warm-start multipliers of inequalities and bounds below this magnitude are set to 0
#: before the solve: qrqp starts from the active set their signs give, and an interior
#: point solution (IPOPT's) has tiny nonzero multipliers on every inactive constraint,
#: so qrqp would start with all of them active and drop them one per iteration.
MULTIPLIER_TOL = 1e-8

#: Default largest KKT residual of an ``ok`` solve.
KKT_TOL = 1e-6

_BIG = 1.0e300  # "finite" means |value| <= _BIG: NaN fails every comparison


def _all_finite(v: ca.MX) -> ca.MX:
    return ca.mmin(ca.fabs(v) <= _BIG) if v.numel() else ca.MX(1)


class RunningOCPFunction:
    """The running OCP ``(apex, target, terrain, x0, lam_x0, lam_g0) -> (u, plan, status, ...)``.

    Parameters
    ----------
    leg : slipoc.SLIP
        The model the maps are built for (underdamped in decompression).
    options : RunningOCPOptions
        The OCP (``dynamics`` an analytic map, ``N``, bounds, weights, terminal);
        the running_ocp study's keys.
    codes : dict of str to int
        The status codes (:data:`slipoc.control.deadbeat_function.STATUS_CODES`).
    max_iter : int
        SQP iterations per solve (the bound of the generated loop; ``options.max_iter``
        is the IPOPT limit of :attr:`ocp`'s solves).
    kkt_tol : float
        Largest KKT residual of an ``ok`` solve.
    apex, target : nominal initial apex (y [m], v [m/s]) and N targets (y*, v*)
        The data of the nominal IPOPT solve that sets the parameters' values and gives
        :attr:`nominal`, the default warm start.

    The cost has no angle-rate term on stride 0 (RunningOCP without ``previous_angle``),
    the weights and bounds are ``options``'. The Function (:attr:`function`), dense:

    * inputs ``apex`` (y [m], v [m/s]), ``target`` (2N: entries 2i, 2i + 1 the target
      apex of stride i, y* [m], v* [m/s]), ``terrain`` (N ground heights under the
      touchdowns [m]), ``x0`` / ``lam_x0`` / ``lam_g0`` the warm start (:attr:`nx`,
      :attr:`nx`, :attr:`ng` entries, the NLP's layout);
    * outputs ``u`` (2N: entries 2i, 2i + 1 the touchdown angle [rad] from the vertical
      and the decompression stiffness k_d [N/m] of stride i), ``plan`` (2N: the planned
      apex after stride i, y [m], v [m/s]), ``status`` (``codes``,
      :data:`OCP_MEANINGS`), ``residual`` the KKT residual, ``violation`` the largest
      bound or constraint violation, and ``x``, ``lam_x``, ``lam_g`` the solution (the
      next solve's warm start).
    """

    def __init__(
        self,
        leg: SLIP,
        options: RunningOCPOptions,
        codes: dict[str, int],
        *,
        max_iter: int = 30,
        kkt_tol: float = KKT_TOL,
        apex: tuple[float, float] = (1.6, 3.0),
        target: np.ndarray | None = None,
        name: str | None = None,
    ) -> None:
        if options.dynamics == "exact" or options.free_liftoff_length:
            raise InvalidParameterError(
                "options",
                (options.dynamics, options.free_liftoff_length),
                "an analytic map (geyer, damped, improved) and a fixed liftoff length",
            )
        N = options.N
        self.leg, self.N, self.codes = leg, N, dict(codes)
        self.kkt_tol = kkt_tol
        # One preset for both paths: the IPOPT solves of self.ocp and the generated SQP
        # solve the same NLP (same variables, constraints, parameter values and bounds).
        self.ocp = RunningOCP(leg, options=options)
        tg = np.array([apex] * N, dtype=float) if target is None else np.asarray(target, float)
        self.nominal: OCPSolution = self.ocp.solve(apex, tg)
        preset = self.ocp._gait  # (set by the solve: the GaitOCP this owner solves)
        assert preset is not None
        gait = preset.ocp
        nlp = gait.nlp
        self.nx, self.ng = int(nlp.x.numel()), int(nlp.g.numel())
        self.variables, self.constraints = nlp.variables, nlp.constraints
        self.feasibility_tol = gait.options.feasibility_tol
        # 2N vectors: stride i's (theta_i, k_d,i) and the apex after it (y, v) at 2i, 2i + 1
        u = ca.vertcat(
            *(ca.vertcat(s.touchdown_angle, s.decompression_stiffness) for s in gait.inputs)
        )
        plan = ca.vertcat(*(ca.vertcat(a.y, a.dx) for a in gait.apex[1:]))
        h = gait.terrain.symbols["h"]
        sqp = {**SQP_OPTIONS, "max_iter": max_iter}
        solver = gait.to_function(
            "running_ocp_sqp",
            [gait.start, preset.target, h],
            [u, plan, nlp.p],
            solver="sqp",
            solver_options=sqp,
        )
        from .gait.solution import nlpsol  # the same (cached) solver: its nlp_grad

        grad = nlpsol(gait, "sqp", False, sqp)[0].get_function("nlp_grad")
        lbx, ubx = nlp.stacked(nlp.variables, "lower"), nlp.stacked(nlp.variables, "upper")
        lbg, ubg = nlp.stacked(nlp.constraints, "lower"), nlp.stacked(nlp.constraints, "upper")
        self.lbx, self.ubx = lbx, ubx
        ui = nlp.indices(u, "inputs")  # the inputs' positions in x
        self.name = name or f"slip_ocp_{options.dynamics}_{N}"
        self.function = self._assemble(solver, grad, (lbx, ubx, lbg, ubg), ui)

    # -- the graph ---------------------------------------------------------------------
    def _assemble(
        self,
        solver: ca.Function,
        grad: ca.Function,
        box: tuple[np.ndarray, ...],
        ui: np.ndarray,
    ) -> ca.Function:
        N, nx, ng, codes = self.N, self.nx, self.ng, self.codes
        lbx, ubx, lbg, ubg = box
        syms = [
            ca.MX.sym("apex", 2),
            ca.MX.sym("target", 2 * N),
            ca.MX.sym("terrain", N),
            ca.MX.sym("x0", nx),
            ca.MX.sym("lam_x0", nx),
            ca.MX.sym("lam_g0", ng),
        ]
        apex, target, terrain, x0, lx0, lg0 = syms
        start = ca.vertcat(0.0, apex)
        lx_in = _active(lx0, lbx != ubx)
        lg_in = _active(lg0, lbg != ubg)
        u, plan, p, x, lam_x, lam_g, _ = solver(start, target, terrain, x0, lx_in, lg_in)
        _, g, grad_x, _ = grad(x, p, 1.0, lam_g)
        stat = ca.mmax(ca.fabs(grad_x + lam_x))
        comp = ca.fmax(_complementarity(x, lam_x, lbx, ubx), _complementarity(g, lam_g, lbg, ubg))
        resid = ca.fmax(stat, comp)
        viol = ca.fmax(
            0.0,
            ca.fmax(
                ca.mmax(ca.vertcat(ca.DM(lbx) - x, x - ca.DM(ubx))),
                ca.mmax(ca.vertcat(ca.DM(lbg) - g, g - ca.DM(ubg))) if ng else 0.0,
            ),
        )
        finite = ca.logic_and(_all_finite(ca.vertcat(x, lam_x, lam_g)), _all_finite(resid))
        width = ubx[ui] - lbx[ui]
        xu = x[ui.tolist()]
        margin = ca.fmin(xu - ca.DM(lbx[ui]), ca.DM(ubx[ui]) - xu) / ca.DM(width)
        at_bound = ca.mmin(margin) <= 1e-9
        status = ca.if_else(
            ca.logic_or(ca.logic_not(finite), viol > self.feasibility_tol),
            codes["infeasible"],
            ca.if_else(
                resid > self.kkt_tol,
                codes["not_converged"],
                ca.if_else(at_bound, codes["saturated"], codes["ok"]),
            ),
        )

        def kept(v: ca.MX, fallback: ca.MX | float) -> ca.MX:
            return ca.if_else(finite, v, fallback)

        packed = ca.vertcat(
            kept(u, 0.0),
            kept(plan, 0.0),
            status,
            kept(resid, 0.0),
            kept(viol, 0.0),
            kept(x, x0),
            kept(lam_x, lx0),
            kept(lam_g, lg0),
        )
        solve = ca.Function("running_ocp_solve", syms, [packed])
        fresh = [ca.MX.sym(s.name(), s.size1(), s.size2()) for s in syms]
        refuse = ca.Function(
            "running_ocp_refuse",
            fresh,
            [ca.vertcat(ca.DM.zeros(4 * N), codes["bad_input"], ca.DM.zeros(2 + 2 * nx + ng))],
        )
        decide = ca.Function.if_else("running_ocp_decide", solve, refuse)
        outer = [ca.MX.sym(s.name(), s.size1(), s.size2()) for s in syms]
        out = decide(self._screen(syms)(*outer), *outer)
        sizes = [2 * N, 2 * N, 1, 1, 1, nx, nx, ng]
        outs = ca.vertsplit(out, np.cumsum([0, *sizes]).tolist())
        return ca.Function(
            self.name,
            outer,
            outs,
            [s.name() for s in syms],
            ["u", "plan", "status", "residual", "violation", "x", "lam_x", "lam_g"],
        )

    def _screen(self, syms: list[ca.MX]) -> ca.Function:
        """1 where every input is finite and in range: apex and target heights in
        (h, 100 l0] above the first ground height h, speeds in [0, 100] m/s, ground
        heights within 10 l0 of 0."""
        l0 = self.leg.l0
        sx = [ca.SX.sym(s.name(), s.size1(), s.size2()) for s in syms]
        apex, target, terrain = sx[0], sx[1], sx[2]
        everything = ca.vertcat(*(ca.vec(s) for s in sx))
        conds = [ca.fabs(everything[i]) <= _BIG for i in range(everything.numel())]
        h0 = terrain[0]
        heights = ca.vertcat(apex[0], target[0::2])
        speeds = ca.vertcat(apex[1], target[1::2])
        for i in range(heights.numel()):
            conds += [heights[i] > h0, heights[i] <= 100.0 * l0]
        for i in range(speeds.numel()):
            conds += [speeds[i] >= 0.0, speeds[i] <= 100.0]
        conds += [ca.fabs(terrain[i]) <= 10.0 * l0 for i in range(terrain.numel())]
        ok = conds[0]
        for c in conds[1:]:
            ok = ca.logic_and(ok, c)
        return ca.Function("running_ocp_screen", sx, [ok])

    # -- warm starts -------------------------------------------------------------------
    def warm_start(self, sol: OCPSolution | None = None) -> tuple[np.ndarray, ...]:
        """``(x0, lam_x0, lam_g0)`` of an IPOPT solution of :attr:`ocp` (default the nominal)."""
        g = (sol or self.nominal).gait
        if g is None:
            raise InvalidParameterError("sol", sol, "a solution of this OCP")
        return (np.asarray(g.x, float), np.asarray(g.lam_x, float), np.asarray(g.lam_g, float))


def _active(lam: ca.MX, inequality: np.ndarray) -> ca.MX:
    """``lam`` with the inequality entries below :data:`MULTIPLIER_TOL` set to 0."""
    keep = ca.fabs(lam) > MULTIPLIER_TOL
    return ca.if_else(ca.logic_or(keep, ca.DM(1.0 - inequality.astype(float))), lam, 0.0)


def _complementarity(v: ca.MX, lam: ca.MX, lo: np.ndarray, hi: np.ndarray) -> ca.MX:
    """Largest ``|lam| * distance to its bound`` (casadi's sign convention: a positive
    multiplier is on the upper bound); an infinite bound takes ``|lam|`` itself, since
    its multiplier must vanish."""
    if not v.numel():
        return ca.MX(0)
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    m_lo, m_hi = fin_lo.astype(float), fin_hi.astype(float)
    d_lo = (v - ca.DM(np.where(fin_lo, lo, 0.0))) * ca.DM(m_lo) + ca.DM(1.0 - m_lo)
    d_hi = (ca.DM(np.where(fin_hi, hi, 0.0)) - v) * ca.DM(m_hi) + ca.DM(1.0 - m_hi)
    return ca.mmax(ca.vertcat(ca.fabs(ca.fmin(lam, 0.0) * d_lo), ca.fabs(ca.fmax(lam, 0.0) * d_hi)))
