"""FROZEN COPY (2026-12-21) of slipoc/ocp/multiple_shooting.py, for benchmarks/ocp.py only.

Issue 11 rebuilds RunningOCP on the composable GaitOCP builder; its benchmark measures the new
exact-phase OCP against this copy of the hand-packed formulation it replaces. Relative imports
were made absolute; nothing else changed. Not part of the package; do not edit.
"""

# ruff: noqa
from __future__ import annotations

"""Multiple-shooting hybrid OCP of the running SLIP over N strides (IPOPT through CasADi).

The problem, as :class:`RunningOCP` states it::

    minimise    sum_i  w_y (y_{i+1} - y*_i)^2 + w_v (v_{i+1} - v*_i)^2          (tracking)
                     + w_k ((k_d,i - k) / k)^2 + w_th (theta_i - theta_{i-1})^2   (effort)
                     + w_r ((l0 - r_lo,i) / l0)^2
    over        apex nodes X_i = (y_i, v_i), i = 0..N, and inputs
                U_i = (theta_i, k_d,i [, r_lo,i]), i = 0..N-1
    subject to  X_0 = given apex,    U_i in bounds,
                X_{i+1} = F(X_i, U_i, h_i)             (the stride over ground height h_i)
                y_i - h_i >= l0 cos(theta_i) + 0.01 l0 (the leg can touch down)
                ydot at liftoff >= 0                   (a flight phase follows)
                [X_N = (y*_N-1, v*_N-1)                (terminal="hard")]

``F`` is either an analytic apex return map (``dynamics = "geyer" | "damped" |
"improved"``; the map's SX graph is inlined, so the NLP is one SX graph with
exact derivatives) or the exact dynamics written as phases
(``dynamics = "exact"``): closed-form flight to touchdown, then compression
(stiffness k) and decompression (k_d) of Ankarali 2010 (1)-(2) in polar coordinates,
each a free duration ``T_c,i``, ``T_d,i`` integrated by ``steps_per_phase``
fixed DOP853 steps, joined at a shooting node at the bottom ``S_b,i`` with the
guard constraints::

    S_b,i = Phi_k(touchdown state, T_c,i),      rdot(S_b,i) = 0             (bottom)
    S_lo,i = Phi_kd(S_b,i, T_d,i),              k_d (l0 - r) - b rdot = 0   (liftoff, Ankarali 2010 (14))
                        [or r = r_lo,i with the leg force >= 0, Ankarali 2010 (15)]
    X_{i+1} = apex after the closed-form ballistic ascent from S_lo,i.

The exact OCP is initialised from the solution of the same OCP on the
``"damped"`` map (``"geyer"`` for a lossless leg is the same map).

Problem data (initial apex, targets, terrain, weights) are NLP parameters and
input bounds are variable bounds, so re-solving with new data reuses the
built solver; the last solution is the next initial guess (warm start).
A solve returns an :class:`OCPSolution` with IPOPT's status: a failed or
infeasible solve says so (``status``, ``reason``, ``raise_for_status()``).
"""


import dataclasses
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from slipoc.errors import InvalidParameterError, SolveError
from slipoc.maps import running as R
from slipoc.models import running as M
from slipoc.models.inputs import InputBounds
from slipoc.options import Count, Flag, Number, Schema, Table, Text, documented, param
from slipoc.results import EventState
from slipoc.sim.engine import fixed_steps

DYNAMICS = ("geyer", "damped", "improved", "exact")
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = (
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Converged_To_Local_Infeasibility",
)


#: The input box of the OCP: the one declaration shared with the deadbeat controller.
OCPBounds = InputBounds


@documented
@dataclass(frozen=True, kw_only=True)
class OCPWeights(Schema):
    """``[study.weights]``: cost weights of :class:`RunningOCP` (errors in m and m/s)."""

    height: float = param("Weight of (apex height - target)^2.", Number(0.0), 1.0)
    speed: float = param("Weight of (apex speed - target)^2.", Number(0.0), 1.0)
    stiffness: float = param("Effort weight of ((k_d - k)/k)^2 per stride.", Number(0.0), 1e-4)
    angle_rate: float = param(
        "Effort weight of (theta_i - theta_(i-1))^2 between strides.", Number(0.0), 1e-4
    )
    liftoff_length: float = param(
        "Effort weight of ((l0 - r_lo)/l0)^2 per stride.", Number(0.0), 1e-4
    )

    def vector(self) -> list[float]:
        return [self.height, self.speed, self.stiffness, self.angle_rate, self.liftoff_length]


@documented
@dataclass(frozen=True, kw_only=True)
class RunningOCPOptions(Schema):
    """Settings of :class:`RunningOCP`; the ``running_ocp`` study's keys too."""

    dynamics: str = param(
        '"geyer", "damped", "improved" (an analytic return map links the '
        'apex nodes) or "exact" (the exact phases with free durations and '
        "guards).",
        Text(DYNAMICS),
        "damped",
    )
    N: int = param("Number of strides of the horizon (apex nodes 0..N).", Count(200))
    free_liftoff_length: bool = param(
        "Make the liftoff length a per-stride decision.", Flag(), False
    )
    terminal: str = param(
        '"soft" (tracking cost only) or "hard" (the last apex must equal the last target).',
        Text(("soft", "hard")),
        "soft",
    )
    steps_per_phase: int = param("DOP853 steps per stance phase (exact dynamics).", Count(200), 16)
    max_iter: int = param("IPOPT iteration limit.", Count(10000), 300)
    bounds: InputBounds = param("Input bounds.", Table(InputBounds), InputBounds())
    weights: OCPWeights = param("Cost weights.", Table(OCPWeights), OCPWeights())


@dataclass
class OCPSolution:
    """Result of :meth:`RunningOCP.solve`.

    Attributes
    ----------
    status : str
        ``"ok"``, ``"infeasible"``, ``"max_iter"`` or ``"solver_failed"``.
    reason : str
        IPOPT's return status and message ("" when ok).
    apex : list of EventState
        The OCP's apex sequence (world frame, the initial apex first); for a
        failed solve the last iterate's.
    inputs : list of dict
        Per stride ``touchdown_angle`` [rad], ``decompression_stiffness`` [N/m],
        ``liftoff_length`` [m], ``ground_height`` [m].
    target : list of (float, float)
    cost : float
    iterations : int
    timings : dict
        ``build_s`` (the solver's construction, first solve only), ``solve_s``
        (wall time of the IPOPT call), ``total_s`` (with the set-up and any
        cold-start seed solve), ``ipopt_nlp_eval_s`` (time in the NLP functions).
    stats : dict
        IPOPT's ``return_status``, ``unified_return_status``, ``success``, ``iter_count``.
    stance : list of dict
        ``compression_time``, ``decompression_time`` [s] per stride (exact dynamics).
    iterate : dict
        The last iterate: ``w`` (the NLP variables), ``lam_g``, ``lam_x``.
    """

    status: str
    reason: str
    dynamics: str
    apex: list
    inputs: list
    target: list
    cost: float
    iterations: int
    timings: dict
    stats: dict
    stance: list = field(default_factory=list)
    iterate: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> OCPSolution:
        """Raise :class:`~slipoc.SolveError` unless the solve succeeded."""
        if not self.ok:
            raise SolveError(f"running OCP ({self.dynamics}) {self.status}: {self.reason}")
        return self


def _status(stats: dict, w) -> tuple[str, str]:
    """``(status, reason)`` from IPOPT's statistics: nlpsol returns normally on failure."""
    rs = stats.get("return_status", "unknown")
    if stats.get("success", False) and rs in _SUCCESS:
        status, reason = "ok", "" if rs == "Solve_Succeeded" else rs
    elif rs in _INFEASIBLE:
        status, reason = "infeasible", f"IPOPT: {rs}"
    elif rs == "Maximum_Iterations_Exceeded":
        status, reason = "max_iter", f"IPOPT: {rs}"
    else:
        status, reason = "solver_failed", f"IPOPT: {rs}"
    if status == "ok" and not np.all(np.isfinite(w)):
        status, reason = "solver_failed", "non-finite solution"
    return status, reason


def _phase(xs, p, T, n):
    """``n`` fixed DOP853 steps of the stance dynamics over the duration ``T``."""
    return fixed_steps(M.stance_rhs, xs, p, T, n)


class RunningOCP:
    """N-stride optimal control of the running SLIP by multiple shooting.

    Parameters
    ----------
    leg : slipoc.SLIP
    N : int
        Number of strides (apex nodes 0..N).
    dynamics : {"geyer", "damped", "improved", "exact"}
        An analytic return map, or the exact dynamics as phases.
    free_liftoff_length : bool
        Make the commanded liftoff length r_lo a per-stride decision.
    terminal : {"soft", "hard"}
        ``"hard"`` also requires the last apex to equal the last target.
    steps_per_phase : int
        DOP853 steps per stance phase (exact dynamics).
    ipopt : dict, optional
        Extra IPOPT options (``{"max_iter": 200}``; prefixed with ``ipopt.``).

    Examples
    --------
    >>> import slipoc
    >>> from slipoc.ocp import RunningOCP
    >>> leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0 ** 0.5)
    >>> ocp = RunningOCP(leg, N=4, dynamics="damped")
    >>> sol = ocp.solve(apex=(1.6, 3.0), target=[(1.6, 3.0 + 0.25 * i) for i in (1, 2, 3, 4)])
    >>> sol.status, round(sol.apex[-1].dx, 3)
    ('ok', 4.0)
    """

    def __init__(
        self,
        leg,
        N: int | None = None,
        dynamics: str | None = None,
        *,
        options: RunningOCPOptions | None = None,
        ipopt: dict | None = None,
        **settings,
    ):
        # One declaration (RunningOCPOptions): the keywords given here override it.
        given = {k: v for k, v in dict(settings, N=N, dynamics=dynamics).items() if v is not None}
        unknown = sorted(set(given) - {f for f in RunningOCPOptions.__dataclass_fields__})
        if unknown:
            raise InvalidParameterError(
                unknown[0], given[unknown[0]], "a field of RunningOCPOptions"
            )
        if options is None:
            if "N" not in given:
                raise InvalidParameterError("N", None, "an integer >= 1")
            options = RunningOCPOptions(**given)
        elif given:
            options = dataclasses.replace(options, **given)
        self.options = options
        self.leg, self.N = leg, options.N
        self.dynamics = options.dynamics
        self.free_liftoff_length = options.free_liftoff_length
        self.terminal = options.terminal
        self.steps_per_phase = options.steps_per_phase
        self.ipopt = {"max_iter": options.max_iter, **dict(ipopt or {})}
        self.nu = 3 if self.free_liftoff_length else 2
        # The fall height before touchdown enters as sqrt(2 gap / g), whose slope is
        # unbounded at gap = 0: keep a small clearance so derivatives stay finite.
        self.clearance = 0.01 * leg.l0
        self._solver = None
        self._last = None
        self._seed_ocp = None
        self.build_time = 0.0

    # -- the NLP -------------------------------------------------------------------------
    def _build(self):
        t0 = time.perf_counter()
        leg, N, nu, exact = self.leg, self.N, self.nu, self.dynamics == "exact"
        X = ca.SX.sym("X", 2, N + 1)
        U = ca.SX.sym("U", nu, N)
        Tc, Td = ca.SX.sym("Tc", N), ca.SX.sym("Td", N)
        XB = ca.SX.sym("XB", 4, N)
        x0, tgt = ca.SX.sym("x0", 2), ca.SX.sym("target", 2, N)
        hg, wts = ca.SX.sym("terrain", N), ca.SX.sym("weights", 5)
        th_prev = ca.SX.sym("theta_prev", 2)  # (angle before stride 0, 1 if given else 0)
        m, k, l0, b, g, rmin = leg.m, leg.k, leg.l0, leg.b, leg.g, leg.collapse_length
        a2a = None if exact else R.apex_to_apex(self.dynamics)
        g_eq, g_in, dts, dxs = [], [], [], []
        cost = 0
        for i in range(N):
            y, v, th, kd = X[0, i], X[1, i], U[0, i], U[1, i]
            rlo = U[2, i] if self.free_liftoff_length else l0
            p = ca.vertcat(m, k, l0, b, g, rlo, rmin)
            if exact:
                gap, t_td, _, _, _, _, foot_x, xs_td = M.touchdown_from_apex(y, v, th, hg[i], p)
                xb = _phase(xs_td, p, Tc[i], self.steps_per_phase)
                p_d = ca.vertcat(m, kd, l0, b, g, rlo, rmin)
                xlo = _phase(XB[:, i], p_d, Td[i], self.steps_per_phase)
                cl = M.polar_to_cartesian(xlo, foot_x, hg[i])
                t_up, xa, ya, dxa = M.apex_from_liftoff(cl[0], cl[1], cl[2], cl[3], g)
                g_eq += [XB[:, i] - xb, XB[2, i]]
                force = M.leg_force(xlo, p_d)
                if self.free_liftoff_length:
                    g_eq.append(xlo[0] - rlo)
                    g_in.append(force)
                else:
                    g_eq.append(force)
                g_in += [gap - self.clearance, cl[3], -xs_td[2], XB[0, i] - rmin]
                g_eq.append(X[:, i + 1] - ca.vertcat(ya, dxa))
                dts.append(t_td + Tc[i] + Td[i] + t_up)
                dxs.append(xa)
            else:
                out = a2a(y, v, th, hg[i], p, kd)
                td, bt, lo, ap, _, gap = out[:6]
                g_eq.append(X[:, i + 1] - ca.vertcat(ap[2], ap[3]))
                g_in += [gap - self.clearance, lo[4], bt[2] - hg[i] - rmin]
                dts.append(ap[0])
                dxs.append(ap[1])
            cost += (
                wts[0] * (X[0, i + 1] - tgt[0, i]) ** 2 + wts[1] * (X[1, i + 1] - tgt[1, i]) ** 2
            )
            rate = th_prev[1] * (th - th_prev[0]) ** 2 if i == 0 else (th - U[0, i - 1]) ** 2
            cost += wts[2] * ((kd - k) / k) ** 2 + wts[3] * rate
            if self.free_liftoff_length:
                cost += wts[4] * ((l0 - rlo) / l0) ** 2
        if self.terminal == "hard":
            g_eq.append(X[:, N] - tgt[:, N - 1])
        parts = [ca.vec(X), ca.vec(U)] + ([Tc, Td, ca.vec(XB)] if exact else [])
        w = ca.vertcat(*parts)
        P = ca.vertcat(x0, ca.vec(tgt), hg, wts, th_prev)
        ge, gi = ca.vertcat(*g_eq), ca.vertcat(*g_in)
        self._n_eq, self._n_in = ge.numel(), gi.numel()
        self._nlp = {"x": w, "p": P, "f": cost, "g": ca.vertcat(ge, gi)}
        self._info = ca.Function("info", [w, P], [ca.vertcat(*dts), ca.vertcat(*dxs)])
        self._nw = w.numel()
        self._solvers = {}
        self._solver = self._nlpsol("cold")
        self.build_time = time.perf_counter() - t0

    def _nlpsol(self, mode):
        """The IPOPT solver for a cold start, or (``"warm"``) one that trusts the given point.

        A warm solve starts from the last primal-dual solution with a small barrier
        parameter; IPOPT options are fixed when a solver is built, hence two.
        """
        if mode not in self._solvers:
            opts = {
                "print_time": False,
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "ipopt.tol": 1e-10,
                "ipopt.constr_viol_tol": 1e-10,
                "ipopt.max_iter": 300,
            }
            if mode == "warm":
                opts.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.mu_init": 1e-6,
                        "ipopt.warm_start_bound_push": 1e-9,
                        "ipopt.warm_start_mult_bound_push": 1e-9,
                        "ipopt.warm_start_slack_bound_push": 1e-9,
                    }
                )
            opts.update(
                {
                    ("ipopt." + key if "." not in key else key): val
                    for key, val in self.ipopt.items()
                }
            )
            self._solvers[mode] = ca.nlpsol(
                f"slip_ocp_{self.dynamics}_N{self.N}_{mode}", "ipopt", self._nlp, opts
            )
        return self._solvers[mode]

    def _layout(self, w):
        N, nu = self.N, self.nu
        X = w[: 2 * (N + 1)].reshape(N + 1, 2)
        o = 2 * (N + 1)
        U = w[o : o + nu * N].reshape(N, nu)
        o += nu * N
        if self.dynamics == "exact":
            return X, U, w[o : o + N], w[o + N : o + 2 * N], w[o + 2 * N :].reshape(N, 4)
        return X, U, None, None, None

    def _bounds(self, bounds: OCPBounds, apex):
        N = self.N
        th, kb, rb = bounds.touchdown_angle, bounds.stiffness, bounds.liftoff_length
        lo_u = [th[0], kb[0]] + ([rb[0]] if self.free_liftoff_length else [])
        hi_u = [th[1], kb[1]] + ([rb[1]] if self.free_liftoff_length else [])
        lbx = [apex[0], apex[1]] + [1e-6, 0.0] * N + lo_u * N
        ubx = [apex[0], apex[1]] + [np.inf, np.inf] * N + hi_u * N
        if self.dynamics == "exact":
            lbx += [1e-4] * (2 * N) + [-np.inf] * (4 * N)
            ubx += [2.0] * (2 * N) + [np.inf] * (4 * N)
        return np.array(lbx), np.array(ubx)

    # -- solving ---------------------------------------------------------------------------
    def solve(
        self,
        apex,
        target,
        *,
        terrain=None,
        bounds: OCPBounds | None = None,
        weights: OCPWeights | None = None,
        guess=None,
        warm_start: bool = True,
        previous_angle: float | None = None,
    ) -> OCPSolution:
        """Solve for the initial apex ``(y0, v0)`` and the targets.

        Parameters
        ----------
        apex : (float, float)
            Initial apex height [m] (world frame) and speed [m/s].
        target : (y*, v*) or sequence of N of them
            Target of the apex that ends each stride.
        terrain : sequence of N floats, optional
            Ground height under each touchdown [m].
        bounds, weights : OCPBounds, OCPWeights, optional
        guess : OCPSolution, optional
            Initial guess (default: the last solution when ``warm_start``, else
            a cold start from the analytic map).
        previous_angle : float, optional
            The touchdown angle before stride 0 (for the angle-rate cost;
            default: no such cost on stride 0).
        """
        t0 = time.perf_counter()
        N = self.N
        if self._solver is None:
            self._build()
        build_time = self.build_time if self._last is None else 0.0
        tg = np.asarray(target, dtype=float)
        tg = np.tile(tg, (N, 1)) if tg.ndim == 1 else tg
        if tg.shape != (N, 2):
            raise InvalidParameterError("target", tg.shape, f"one (y, v) pair or {N} of them")
        hg = np.zeros(N) if terrain is None else np.asarray(terrain, dtype=float)
        if hg.shape != (N,):
            raise InvalidParameterError("terrain", hg.shape, f"{N} ground heights")
        bounds = (bounds or self.options.bounds).resolved(self.leg)
        weights = weights or self.options.weights
        apex = np.asarray(apex, dtype=float)
        # vec() of the 2 x N target matrix is column-major: (y*_0, v*_0, y*_1, ...).
        P = np.concatenate(
            [
                apex,
                tg.ravel(),
                hg,
                weights.vector(),
                [0.0, 0.0] if previous_angle is None else [previous_angle, 1.0],
            ]
        )
        lbx, ubx = self._bounds(bounds, apex)
        args = {
            "p": P,
            "lbx": lbx,
            "ubx": ubx,
            "lbg": np.r_[np.zeros(self._n_eq), np.zeros(self._n_in)],
            "ubg": np.r_[np.zeros(self._n_eq), np.full(self._n_in, np.inf)],
        }
        src = guess if guess is not None else (self._last if warm_start else None)
        mode = "cold"
        if src is not None and len(src.iterate.get("w", ())) == self._nw:
            args["x0"] = np.array(src.iterate["w"])
            args["x0"][:2] = apex
            if src.ok:  # a converged primal-dual point: let IPOPT trust it
                mode = "warm"
                args["lam_g0"] = np.array(src.iterate["lam_g"])
                args["lam_x0"] = np.array(src.iterate["lam_x"])
        else:
            args["x0"] = self._cold_start(apex, tg, hg, bounds, weights)
        args["x0"] = np.clip(args["x0"], lbx, ubx)
        solver = self._nlpsol(mode)
        t1 = time.perf_counter()
        sol = solver(**args)
        stats = solver.stats()
        stats["warm_start"] = mode == "warm"
        t_solve = time.perf_counter() - t1
        w = np.array(sol["x"]).ravel()
        res = self._solution(
            w,
            P,
            apex,
            tg,
            hg,
            sol,
            stats,
            {
                "build_s": build_time,
                "solve_s": t_solve,
                "total_s": time.perf_counter() - t0,
                "ipopt_nlp_eval_s": sum(v for k, v in stats.items() if k.startswith("t_wall_nlp")),
            },
        )
        self._last = res
        return res

    def _cold_start(self, apex, tg, hg, bounds, weights):
        N, leg = self.N, self.leg
        if self.dynamics == "exact":
            if self._seed_ocp is None:
                self._seed_ocp = RunningOCP(
                    leg,
                    N,
                    "damped",
                    ipopt=self.ipopt,
                    free_liftoff_length=self.free_liftoff_length,
                    terminal=self.terminal,
                )
            seed = self._seed_ocp.solve(
                apex, tg, terrain=hg, bounds=bounds, weights=weights, warm_start=False
            )
            return self.initial_from_map(seed, hg)
        # A dynamically consistent guess: the deadbeat controller on the same map,
        # stride after stride within the bounds (single shooting through the map).
        from slipoc.control.deadbeat import DeadbeatController, DeadbeatOptions

        ctl = DeadbeatController(
            leg, self.dynamics, DeadbeatOptions(bounds=bounds.resolved(leg), max_iter=15, tol=1e-6)
        )
        X, U = [np.asarray(apex, dtype=float)], []
        for i in range(N):
            step = ctl.step(X[-1], tg[i], hg[i])
            u = [step.inputs["touchdown_angle"], step.inputs["decompression_stiffness"]]
            nxt = np.array(step.predicted)
            if step.status == "failed" or not np.all(np.isfinite(nxt)):
                nxt = tg[i].copy()
            X.append(nxt)
            # r_lo = l0 sits on the map's branch edge (the length condition has no root
            # there, and its arccos has an unbounded slope): start just inside the box,
            # near the r_lo = l0 the deadbeat guess was computed with.
            rb = bounds.liftoff_length or (0.8 * leg.l0, leg.l0)
            U.append(u + ([rb[1] - 0.02 * (rb[1] - rb[0])] if self.free_liftoff_length else []))
        return np.r_[np.ravel(X), np.ravel(U)]

    def initial_from_map(self, seed: OCPSolution, terrain) -> np.ndarray:
        """Exact-phase variables from an analytic-map solution (times and bottom states)."""
        leg, N = self.leg, self.N
        X = np.array([[a.y, a.dx] for a in seed.apex])
        U = np.array(
            [
                [u["touchdown_angle"], u["decompression_stiffness"]]
                + ([u["liftoff_length"]] if self.free_liftoff_length else [])
                for u in seed.inputs
            ]
        )
        f = R.apex_to_apex("damped")
        tc, td, xb = np.zeros(N), np.zeros(N), np.zeros((N, 4))
        for i in range(N):
            rlo = U[i, 2] if self.free_liftoff_length else leg.l0
            out = f(X[i, 0], X[i, 1], U[i, 0], terrain[i], leg.params(rlo), U[i, 1])
            t_td, t_b, t_lo = float(out[0][0]), float(out[1][0]), float(out[2][0])
            tc[i], td[i] = t_b - t_td, t_lo - t_b
            xb[i] = np.array(out[7]).ravel()
            xb[i, 2] = 0.0
        return np.r_[X.ravel(), U.ravel(), tc, td, xb.ravel()]

    def _solution(self, w, P, apex, tg, hg, sol, stats, timings) -> OCPSolution:
        X, U, Tc, Td, _ = self._layout(w)
        dts, dxs = (np.array(v).ravel() for v in self._info(w, P))
        status, reason = _status(stats, w)
        events, t, x = [], 0.0, 0.0
        for i in range(self.N + 1):
            events.append(EventState(t, x, float(X[i, 0]), float(X[i, 1]), 0.0))
            if i < self.N:
                t, x = t + float(dts[i]), x + float(dxs[i])
        inputs = [
            {
                "touchdown_angle": float(U[i, 0]),
                "decompression_stiffness": float(U[i, 1]),
                "liftoff_length": float(U[i, 2]) if self.free_liftoff_length else self.leg.l0,
                "ground_height": float(hg[i]),
            }
            for i in range(self.N)
        ]
        stance = (
            [
                {"compression_time": float(a), "decompression_time": float(b)}
                for a, b in zip(Tc, Td, strict=False)
            ]
            if Tc is not None
            else []
        )
        keep = ("return_status", "unified_return_status", "success", "iter_count", "warm_start")
        return OCPSolution(
            status,
            reason,
            self.dynamics,
            events,
            inputs,
            [tuple(map(float, r)) for r in tg],
            float(sol["f"]),
            int(stats.get("iter_count", -1)),
            timings,
            {k: stats.get(k) for k in keep},
            stance,
            {
                "w": w.tolist(),
                "lam_g": np.array(sol["lam_g"]).ravel().tolist(),
                "lam_x": np.array(sol["lam_x"]).ravel().tolist(),
            },
        )

    def replay(self, sol: OCPSolution, *, plant=None, dense: bool = False):
        """The solution's inputs applied to the exact model: a :class:`~slipoc._common.Run`."""
        plant = self.leg if plant is None else plant
        a = sol.apex[0]
        terrain = [u["ground_height"] for u in sol.inputs]
        ctl = [
            {k: u[k] for k in ("touchdown_angle", "decompression_stiffness", "liftoff_length")}
            for u in sol.inputs
        ]
        return plant.simulate(self.N, a.y, a.dx, ctl, terrain=terrain, dense=dense)


__all__ = ["RunningOCP", "OCPSolution", "OCPBounds", "OCPWeights", "DYNAMICS"]
