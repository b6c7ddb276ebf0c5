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
    S_lo,i = Phi_kd(S_b,i, T_d,i),              k_d (l0 - r) - b rdot = 0   (liftoff, Ankarali (14))
                        [or r = r_lo,i with the leg force >= 0, Ankarali 2010 (15)]
    X_{i+1} = apex after the closed-form ballistic ascent from S_lo,i.

The exact OCP is initialised from the solution of the same OCP on the
``"damped"`` map (``"geyer"`` for a lossless leg is the same map).

:class:`RunningOCP` is a preset on the composable builder
(:class:`slipoc.ocp.gait.GaitOCP`, docs/gait-ocp.md): this problem stated with
its handles (:class:`slipoc.ocp.gait.presets.RunningPreset`), the targets,
weights and terrain as its parameters and the input box as its variable
bounds, from the same cold starts (on a map the map's inverse, stride after
stride; on the exact phases the damped map's solution). Its solutions are the
former implementation's to 1e-9 (tests/test_results_regression.py).

Problem data (initial apex, targets, terrain, weights) are NLP parameters and
input bounds are variable bounds, so re-solving with new data reuses the
built solver; the last solution is the next initial guess (warm start).
A solve returns an :class:`OCPSolution` with IPOPT's status: a failed or
infeasible solve says so (``status``, ``reason``, ``raise_for_status()``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError, SolveError
from ..models.inputs import ChosenInputs, InputBounds
from ..options import Count, Flag, Number, Schema, Table, Text, documented, param

if TYPE_CHECKING:  # (imported where used: gait.presets imports this module)
    from ..results import Run
    from ..slip import SLIP
    from .gait.presets import RunningPreset
    from .gait.solution import GaitSolution

FloatArray = npt.NDArray[np.float64]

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
class TrackingWeights(Schema):
    """Cost weights of the running and the walking OCP (errors in m and m/s): the tracking
    of the apex (or VLO) sequence and the effort of the inputs, per stride or step."""

    height: float = param("Weight of (apex or VLO height - target)^2.", Number(0.0), 1.0)
    speed: float = param("Weight of (apex or VLO speed - target)^2.", Number(0.0), 1.0)
    stiffness: float = param(
        "Effort weight of ((k' - k)/k)^2, k' the decompression (running) or updated "
        "(walking) stiffness.",
        Number(0.0),
        1e-4,
    )
    angle_rate: float = param(
        "Effort weight of (theta_i - theta_(i-1))^2 between strides or steps.", Number(0.0), 1e-4
    )

    def vector(self) -> list[float]:
        """The weights in the order of the NLP's weight parameters."""
        return [getattr(self, f.name) for f in dataclasses.fields(self)]


@documented
@dataclass(frozen=True, kw_only=True)
class OCPWeights(TrackingWeights):
    """``[study.weights]``: cost weights of :class:`RunningOCP` (errors in m and m/s)."""

    liftoff_length: float = param(
        "Effort weight of ((l0 - r_lo)/l0)^2 per stride.", Number(0.0), 1e-4
    )


@documented
@dataclass(frozen=True, kw_only=True)
class RunningOCPOptions(ChosenInputs):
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
    #: The builder's solution behind a map solve (the preset), the next warm start.
    gait: GaitSolution | None = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> OCPSolution:
        """Raise :class:`~slipoc.SolveError` unless the solve succeeded."""
        if not self.ok:
            raise SolveError(f"running OCP ({self.dynamics}) {self.status}: {self.reason}")
        return self


def _status(stats: dict[str, Any], w: npt.ArrayLike) -> tuple[str, str]:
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
        leg: SLIP,
        N: int | None = None,
        dynamics: str | None = None,
        *,
        options: RunningOCPOptions | None = None,
        ipopt: dict[str, Any] | None = None,
        **settings: Any,
    ) -> None:
        # One declaration (RunningOCPOptions): the keywords given here override it.
        given: dict[str, Any] = {  # (user keywords: checked against the fields below)
            k: v for k, v in dict(settings, N=N, dynamics=dynamics).items() if v is not None
        }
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
        self._last: OCPSolution | None = None
        self._seed_ocp: RunningOCP | None = None
        self._gait: RunningPreset | None = (
            None  # the map transcription: a preset on GaitOCP (gait.presets)
        )
        self.build_time = 0.0

    # -- solving ---------------------------------------------------------------------------
    def solve(
        self,
        apex: npt.ArrayLike,
        target: npt.ArrayLike,
        *,
        terrain: npt.ArrayLike | None = None,
        bounds: OCPBounds | None = None,
        weights: OCPWeights | None = None,
        guess: OCPSolution | None = None,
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
        from .gait.presets import RunningPreset, solve_running

        if self._gait is None:
            self._gait = RunningPreset(self)
        res = solve_running(self, self._gait, apex, tg, hg, bounds, weights, guess, warm_start,
                            previous_angle, t0)  # fmt: skip
        self.build_time = max(self.build_time, res.timings["build_s"])
        self._last = res
        return res

    def _seed(
        self,
        apex: FloatArray,
        tg: FloatArray,
        hg: FloatArray,
        bounds: InputBounds,
        weights: OCPWeights,
    ) -> OCPSolution:
        """The same OCP solved on the damped map: the exact phases' cold start."""
        if self._seed_ocp is None:
            self._seed_ocp = RunningOCP(
                self.leg,
                self.N,
                "damped",
                ipopt=self.ipopt,
                free_liftoff_length=self.free_liftoff_length,
                terminal=self.terminal,
            )
        return self._seed_ocp.solve(
            apex, tg, terrain=hg, bounds=bounds, weights=weights, warm_start=False
        )

    def _cold_start(
        self,
        apex: FloatArray,
        tg: FloatArray,
        hg: FloatArray,
        bounds: InputBounds,
        weights: OCPWeights,
    ) -> FloatArray:
        """The cold start as one vector: on a map the apex nodes X_0..X_N then the inputs,
        each stride's in turn; on the exact phases every variable of the builder's NLP."""
        N, leg = self.N, self.leg
        if self.dynamics == "exact":
            return self.initial_from_map(self._seed(apex, tg, hg, bounds, weights), hg)
        # A dynamically consistent guess: the map's inverse (the deadbeat decision) on
        # the same map, stride after stride within the bounds (single shooting).
        from .apex_inverse import ApexInverse, DeadbeatOptions

        ctl = ApexInverse(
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
            rb = bounds.resolved(leg).liftoff_length
            U.append(u + ([rb[1] - 0.02 * (rb[1] - rb[0])] if self.free_liftoff_length else []))
        return np.r_[np.ravel(X), np.ravel(U)]

    def initial_from_map(self, seed: OCPSolution, terrain: npt.ArrayLike) -> FloatArray:
        """The exact NLP's variables seeded from a map solution (the map-to-exact
        continuation, :meth:`slipoc.ocp.gait.GaitOCP.set_initial_from`): the seed's apex
        nodes and inputs, each stride's durations and bottom state from its own forward
        pass over the ground heights ``terrain`` [m]."""
        from .gait.presets import RunningPreset

        if self.dynamics != "exact" or seed.gait is None:
            raise InvalidParameterError("seed", seed.dynamics, "a map solution for an exact OCP")
        if self._gait is None:
            self._gait = RunningPreset(self)
        ocp = self._gait.ocp
        ocp.set_value(ocp.terrain.symbols["h"], np.asarray(terrain, dtype=float))
        ocp.set_initial_from(seed.gait)
        return ocp.guess()

    def replay(self, sol: OCPSolution, *, plant: SLIP | None = None, dense: bool = False) -> Run:
        """The solution's inputs applied to the exact model: a :class:`~slipoc._common.Run`."""
        plant = self.leg if plant is None else plant
        a = sol.apex[0]
        terrain = [u["ground_height"] for u in sol.inputs]
        ctl = [
            {k: u[k] for k in ("touchdown_angle", "decompression_stiffness", "liftoff_length")}
            for u in sol.inputs
        ]
        return plant.simulate(self.N, a.y, a.dx, ctl, terrain=terrain, dense=dense)


__all__ = [
    "RunningOCP",
    "OCPSolution",
    "OCPBounds",
    "OCPWeights",
    "TrackingWeights",
    "DYNAMICS",
]
