"""Solving a :class:`~.builder.GaitOCP`: the NLP solvers, the solution and the parametric Function.

A solve never fails silently: the status comes from the solver's statistics
*and* from the constraint violation measured here (``"ok"`` needs both, and
finite numbers); a failed solve's reason names the most violated constraints.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, overload

import casadi as ca
import numpy as np

from ...errors import InvalidParameterError, SolveError
from ...results import EventState
from .quantities import EVENT_FIELDS, UnknownQuantityError
from .settings import nlpsol_options

if TYPE_CHECKING:
    from ...bslip import BSLIP
    from ...results import Run
    from ...slip import SLIP
    from .builder import GaitOCP
    from .quantities import Handle

_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = (
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Converged_To_Local_Infeasibility",
)


@dataclass(frozen=True)
class ConstraintReport:
    """One named constraint group at the solution: values, bounds, multipliers, violation."""

    name: str
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    multiplier: np.ndarray
    violation: float


def _nlp(ocp: GaitOCP) -> dict[str, Any]:
    nlp = ocp.nlp
    f = ca.SX(0)
    for _, e, ls in ocp._objective:
        f = f + (ca.sumsqr(e) if ls else e)
    if not nlp.calls:
        return {"x": nlp.x, "p": nlp.p, "f": f, "g": nlp.g}
    X, P = ca.MX.sym("x", nlp.x.numel()), ca.MX.sym("p", nlp.p.numel())
    f_mx, g_mx = nlp.function("nlp", [f, nlp.g]).call([X, P])
    return {"x": X, "p": P, "f": f_mx, "g": g_mx}


def _gauss_newton(ocp: GaitOCP, problem: dict) -> ca.Function:
    """The Gauss-Newton Hessian ``2 J^T J`` of the least-squares terms (constraint curvature 0)."""
    if any(not ls for _, _, ls in ocp._objective):
        raise InvalidParameterError(
            "hessian", "gauss-newton", "used with least-squares objective terms only"
        )
    x, p = problem["x"], problem["p"]
    r = ca.vertcat(*(e for _, e, _ in ocp._objective)) if ocp._objective else ca.SX(0)
    if ocp.nlp.calls:  # residuals through kept calls: an MX graph over the same x, p
        r = ocp.nlp.function("residuals", [r]).call([x, p])[0]
    sym = type(x).sym
    J = ca.jacobian(r, x)
    lam_f, lam_g = sym("lam_f"), sym("lam_g", problem["g"].numel())
    H = lam_f * 2 * ca.mtimes(J.T, J) + type(x)(x.numel(), x.numel())
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [ca.triu(H)],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )


def nlpsol(
    ocp: GaitOCP,
    solver: str,
    warm: bool,
    extra: dict[str, Any] | None,
    sensitivities: bool = False,
) -> tuple[ca.Function, float]:
    """The casadi solver of the OCP's NLP, built once per problem version and options.

    A solve reads ``x``, ``f``, ``g``, ``lam_x`` and ``lam_g`` only, so an IPOPT
    solver is built without ``nlp_grad`` (the Lagrangian's gradient in x and p,
    for ``lam_p``): the same iterates to the bit, about a fifth less build time
    (benchmarks/ocp.py). ``sensitivities`` (a parametric Function, which may be
    differentiated) keeps it.
    """
    options = repr(sorted((extra or {}).items()))
    key = (solver, warm, ocp._version, ocp.options, options, sensitivities)
    if key in ocp._solvers:
        return ocp._solvers[key][0], 0.0
    else:
        t0 = time.perf_counter()
        problem = _nlp(ocp)
        opts = nlpsol_options(ocp.options, solver, warm, extra)
        if solver == "ipopt" and not sensitivities:
            opts.setdefault("calc_lam_p", False)
            opts.setdefault("no_nlp_grad", True)
        if solver == "sqp" and ocp.options.hessian == "gauss-newton":
            opts["hess_lag"] = _gauss_newton(ocp, problem)
        plugin = "ipopt" if solver == "ipopt" else "sqpmethod"
        s = ca.nlpsol(f"gait_ocp_{solver}", plugin, problem, opts)
        ocp._solvers[key] = (s, time.perf_counter() - t0)
    return ocp._solvers[key]


def _status(stats: dict[str, Any], finite: bool, violation: float, tol: float) -> tuple[str, str]:
    rs = str(stats.get("return_status", "unknown"))
    if not finite:
        return "solver_failed", f"non-finite solution ({rs})"
    if stats.get("success", False) and (rs in _SUCCESS or "ipopt" not in stats.get("_plugin", "")):
        if violation <= tol:
            return "ok", "" if rs in ("Solve_Succeeded", "SOLVED") else rs
        return "solver_failed", f"{rs} but a constraint is violated by {violation:.3g}"
    if rs in _INFEASIBLE:
        return "infeasible", rs
    if rs.startswith("Maximum_Iterations"):
        return "max_iter", rs
    return "solver_failed", rs


def solve_nlp(ocp: GaitOCP, solver: str, warm_start: bool, extra: dict | None) -> GaitSolution:
    t0 = time.perf_counter()
    nlp = ocp.nlp
    lbx, ubx = nlp.stacked(nlp.variables, "lower"), nlp.stacked(nlp.variables, "upper")
    lbg, ubg = nlp.stacked(nlp.constraints, "lower"), nlp.stacked(nlp.constraints, "upper")
    p = nlp.stacked(nlp.parameters, "value")
    last = ocp._last if warm_start else None
    warm = last is not None and last.ok and last.version == ocp._version
    if last is not None and last.version == ocp._version and np.all(np.isfinite(last.x)):
        x0 = last.x.copy()
    else:
        x0 = ocp.guess()
    s, build = nlpsol(ocp, solver, warm and solver == "ipopt", extra)
    args = {"x0": np.clip(x0, lbx, ubx), "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if warm and last is not None:  # (warm implies a last solution)
        args.update(lam_x0=last.lam_x, lam_g0=last.lam_g)
    t1 = time.perf_counter()
    out = s(**args)
    t_solve = time.perf_counter() - t1
    stats = dict(s.stats())
    stats["_plugin"] = solver
    sol = GaitSolution.make(ocp, out, p, stats, warm, lbx, ubx)
    sol.solver_stats = stats
    sol.timings = {
        "build_s": build if not warm else 0.0,
        "solve_s": t_solve,
        "total_s": time.perf_counter() - t0,
    }
    if ocp._assignment is not None and ocp._stones is not None:  # (set together)
        sol.stones = list(ocp._stones)
    ocp._last = sol
    return sol


@dataclass
class GaitSolution:
    """The result of :meth:`GaitOCP.solve`.

    ``status``: ``"ok"``, ``"infeasible"``, ``"max_iter"`` or ``"solver_failed"``;
    ``reason`` (empty when ok) names the most violated constraints of a failed
    solve. ``x``, ``lam_x``, ``lam_g``: the last primal-dual iterate.
    :meth:`value` evaluates any expression of the OCP's handles,
    :meth:`sample` a named quantity over the strides, :attr:`constraints`
    each named constraint group's value and multiplier.
    """

    status: str
    reason: str
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    p: np.ndarray
    cost: float
    iterations: int
    stats: dict[str, Any]
    ocp: Any = field(repr=False)
    version: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    constraints: dict[str, ConstraintReport] = field(default_factory=dict, repr=False)
    stones: list[int] | None = None  # the stone of each stride's foot (stepping stones)
    solver_stats: dict[str, Any] = field(
        default_factory=dict, repr=False
    )  # the solver's own, all of it

    @classmethod
    def make(
        cls,
        ocp: GaitOCP,
        out: dict[str, ca.DM],
        p: np.ndarray,
        stats: dict[str, Any],
        warm: bool,
        lbx: np.ndarray,
        ubx: np.ndarray,
    ) -> GaitSolution:
        x = np.array(out["x"]).ravel()
        lam_g = np.array(out["lam_g"]).ravel()
        gval = np.array(ocp.nlp.function("g", [ocp.nlp.g])(x, p)).ravel()
        reports = {}
        for b in ocp.nlp.constraints:
            sl = slice(b.start, b.start + b.size)
            v = gval[sl]
            viol = np.maximum(np.maximum(b.lower - v, v - b.upper), 0.0)
            worst = float(np.max(viol)) if viol.size else 0.0
            reports[b.name] = ConstraintReport(
                b.name, v, b.lower, b.upper, lam_g[sl], worst if np.all(np.isfinite(v)) else np.inf
            )
        xviol = float(np.max(np.maximum(np.maximum(lbx - x, x - ubx), 0.0), initial=0.0))
        worst = max([r.violation for r in reports.values()] + [xviol])
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(gval)))
        status, reason = _status(stats, finite, worst, ocp.options.feasibility_tol)
        checks = [(n, e) for nodes in ocp._nodes for n, e in nodes.extra.get("checks", {}).items()]
        if checks and status == "ok":  # a map's own validity flags (events found) at the optimum
            f = ocp.nlp.function("checks", [ca.vertcat(*(e for _, e in checks))])
            bad = [
                n for (n, _), v in zip(checks, np.array(f(x, p)).ravel(), strict=True) if v < 0.5
            ]
            if bad:
                status, reason = "solver_failed", "the map's event is not found: " + ", ".join(bad)
        sol = cls(
            status,
            reason,
            x,
            np.array(out["lam_x"]).ravel(),
            lam_g,
            p,
            float(out["f"]),
            int(stats.get("iter_count", -1)),
            {k: stats.get(k) for k in ("return_status", "success", "iter_count")}
            | {"warm_start": warm},
            ocp,
            ocp._version,
            constraints=reports,
        )
        if status != "ok":
            top = sol.most_violated(3)
            if top:
                sol.reason += "; most violated: " + ", ".join(f"{n} ({v:.3g})" for n, v in top)
        return sol

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> GaitSolution:
        """Raise :class:`~slipoc.SolveError` unless the solve succeeded; else ``self``."""
        if not self.ok:
            raise SolveError(f"gait OCP {self.status}: {self.reason}")
        return self

    def most_violated(self, n: int = 5) -> list[tuple[str, float]]:
        """The ``n`` named constraint groups with the largest violation (> 0), worst first."""
        bad = [(r.name, r.violation) for r in self.constraints.values() if r.violation > 0]
        return sorted(bad, key=lambda t: -t[1])[:n]

    def value(self, expr: ca.SX | float) -> np.ndarray:
        """The numeric value of an expression of the OCP's handles (a numpy array)."""
        try:
            f = self.ocp.nlp.function("value", [ca.SX(expr)])
        except (RuntimeError, NotImplementedError, TypeError):
            raise UnknownQuantityError(
                "value", str(expr)[:80], "an expression of this OCP's handles"
            ) from None
        v = np.array(f(self.x, self.p))
        if v.size == 1:  # a scalar: a 0-d array (float() and arithmetic work)
            return v.reshape(())
        return v.ravel() if 1 in v.shape else v

    # The two names are strs too: mypy calls that an unsafe overlap, but a call with one of
    # these literals picks the first signature, any other str the second (what the body does).
    @overload
    def sample(  # type: ignore[overload-overlap]
        self,
        name: Literal[
            "leg_force",
            "stance_times",
            "leg_force.hind",
            "leg_force.fore",
            "stance_times.hind",
            "stance_times.fore",
        ],  # fmt: skip
        stride: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray]: ...
    @overload
    def sample(self, name: str | Sequence[Handle], stride: int | None = None) -> np.ndarray: ...
    def sample(
        self, name: str | Sequence[Handle], stride: int | None = None
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """A named quantity over the strides as numpy arrays.

        ``"apex.<f>"`` (N + 1 values), ``"touchdown.<f>"``, ``"bottom.<f>"``,
        ``"liftoff.<f>"``, ``"foot.x"``, ``"foot.y"``, ``"ground"``,
        ``"inputs.<key>"``, ``"duration.<phase>"`` (N values), and
        ``"leg_force"``: ``(t, F)`` along every exact stance (or ``stride``'s); a
        walker's ``"leg_force.hind"``, ``"leg_force.fore"`` (one leg's, as
        :meth:`GaitOCP.leg_force`; ``"leg_force"`` stacks hind then fore).
        A handle list (``ocp.apex``, ``ocp.touchdown``) gives one row per handle
        and one column per field (in ``handle.fields`` order).
        """
        ocp = self.ocp
        if isinstance(name, Sequence) and not isinstance(name, str):
            rows = [self.value(h.vector) for h in name]
            return np.array([np.atleast_1d(r) for r in rows])
        head, _, tail = name.partition(".")
        if head in ("leg_force", "stance_times"):
            leg = tail or None  # a walker's "leg_force.hind" / "leg_force.fore"
            idx = range(ocp.N) if stride is None else [ocp._stride(stride)]
            t = [np.atleast_1d(self.value(ocp.stance_times(i, leg))) for i in idx]
            F = [np.atleast_1d(self.value(ocp.leg_force(i, leg))) for i in idx]
            return np.concatenate(t), np.concatenate(F)
        seqs = {
            "apex": ocp.apex,
            "touchdown": ocp.touchdown,
            "bottom": ocp.bottom,
            "liftoff": ocp.liftoff,
            "foot": ocp.foot,
            "inputs": ocp.inputs,
        }
        if head == "ground" and not tail:
            return np.atleast_1d(self.value(ca.vertcat(*ocp.ground[:])))
        if head == "duration":
            return np.atleast_1d(
                self.value(ca.vertcat(*(ocp.duration(i, tail) for i in range(ocp.N))))
            )
        if head not in seqs or not tail:
            raise UnknownQuantityError(
                name,
                name,
                "apex.<field>, touchdown/bottom/liftoff.<field>, foot.x, foot.y, "
                "ground, inputs.<key>, duration.<phase> or leg_force",
            )
        return np.atleast_1d(self.value(ca.vertcat(*(h[tail] for h in seqs[head][:]))))

    @property
    def apex(self) -> list[EventState]:
        """The planned apex sequence (world frame, the start first)."""
        cols = [self.sample(f"apex.{f}") for f in EVENT_FIELDS]

        def at(i: int) -> EventState:
            t, x, y, dx, dy = (float(c[i]) for c in cols)  # EVENT_FIELDS
            return EventState(t, x, y, dx, dy)

        return [at(i) for i in range(self.ocp.N + 1)]

    @property
    def inputs(self) -> list[dict[str, float]]:
        """Per stride its inputs (running: touchdown angle [rad], k_d [N/m], r_lo [m]) and
        the ground height under the foot [m]."""
        keys = self.ocp.inputs[0].fields
        hg = self.sample("ground")
        N = self.ocp.N
        cols = {k: self.sample(f"inputs.{k}") for k in keys}
        # A scalar input gives N values, a trajectory (the actuated stance inputs) N rows.
        rows = {k: c.reshape(N, -1) for k, c in cols.items()}
        return [
            {
                **{k: float(r[i, 0]) if r.shape[1] == 1 else r[i].copy() for k, r in rows.items()},
                "ground_height": float(hg[i]),
            }
            for i in range(N)
        ]

    def replay(self, *, plant: SLIP | BSLIP | None = None, dense: bool = False) -> Run:
        """The planned inputs applied open loop on the exact model: a :class:`~slipoc.Run`."""
        return self.ocp.family.replay(self, plant, dense)


def parametric_function(
    ocp: GaitOCP,
    name: str,
    inputs: Sequence[ca.SX],
    outputs: Sequence[ca.SX],
    solver: str,
    extra: dict[str, Any] | None = None,
) -> ca.Function:
    """A casadi Function ``(inputs..., x0, lam_x0, lam_g0) -> (outputs..., x, lam_x, lam_g, viol)``.

    ``inputs`` are parameters of the OCP (:meth:`GaitOCP.parameter`,
    ``ocp.start``, a terrain's symbols), fixed-size; the others keep their
    current values. ``viol`` is the largest constraint violation of the
    returned point, so a caller (a receding-horizon loop, generated C) checks
    the solve without the solver's statistics. Built once: no rebuild per call.
    """
    nlp = ocp.nlp
    s, _ = nlpsol(ocp, solver, False, extra, sensitivities=True)
    p_num = nlp.stacked(nlp.parameters, "value")
    ins = list(inputs)
    p_mx = ca.MX(ca.DM(p_num))
    syms = []
    for k, sym in enumerate(ins):
        idx = nlp.parameter_indices(sym, f"to_function inputs[{k}]")
        m = ca.MX.sym(f"in{k}", idx.size)
        p_mx[idx.tolist()] = m
        syms.append(m)
    nx, ng = int(nlp.x.numel()), int(nlp.g.numel())
    X0, LX, LG = ca.MX.sym("x0", nx), ca.MX.sym("lam_x0", nx), ca.MX.sym("lam_g0", ng)
    lbg, ubg = nlp.stacked(nlp.constraints, "lower"), nlp.stacked(nlp.constraints, "upper")
    res = s(
        x0=X0,
        p=p_mx,
        lbx=nlp.stacked(nlp.variables, "lower"),
        ubx=nlp.stacked(nlp.variables, "upper"),
        lbg=lbg,
        ubg=ubg,
        lam_x0=LX,
        lam_g0=LG,
    )
    outs = [ca.SX(o) for o in outputs]
    try:
        f_out = nlp.function("outputs", [*outs, nlp.g])
    except RuntimeError:
        raise UnknownQuantityError("to_function outputs", "?", "expressions of this OCP") from None
    vals = f_out(res["x"], p_mx)
    g = vals[-1]
    viol = ca.mmax(ca.fmax(ca.fmax(ca.DM(lbg) - g, g - ca.DM(ubg)), 0)) if ng else ca.MX(0)
    names_in = [f"in{k}" for k in range(len(ins))] + ["x0", "lam_x0", "lam_g0"]
    names_out = [f"out{k}" for k in range(len(outs))] + ["x", "lam_x", "lam_g", "violation"]
    return ca.Function(
        name,
        [*syms, X0, LX, LG],
        [*vals[:-1], res["x"], res["lam_x"], res["lam_g"], viol],
        names_in,
        names_out,
    )
