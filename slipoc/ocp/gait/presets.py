"""Today's OCPs as presets on the builder: RunningOCP and WalkingOCP.

:class:`RunningPreset` states the problem of :mod:`slipoc.ocp.multiple_shooting`'s
docstring with :class:`~.builder.GaitOCP`'s handles: one map stride per stride
(Geyer 2005; Ankarali 2010 (3)-(17); ours) or the exact phases of Ankarali 2010
(1)-(2) with free durations and guards, the ground of each stride a
:class:`~.terrain.StrideHeights` parameter, the targets, weights and the angle
before stride 0 parameters, and the input box the variables' bounds, so a new
solve with new data reuses the built solver. :func:`solve_running` solves it from
RunningOCP's own cold start (on a map the map's inverse, stride after stride; on
the exact phases the damped map's solution) or warm from the last solution, and
returns RunningOCP's :class:`~slipoc.ocp.OCPSolution`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import casadi as ca
import numpy as np
import numpy.typing as npt

from ..multiple_shooting import OCPSolution, _status
from .builder import GaitOCP
from .terrain import StrideHeights

if TYPE_CHECKING:
    from ...models.inputs import InputBounds
    from ..multiple_shooting import OCPWeights, RunningOCP, TrackingWeights
    from ..walking import WalkingOCP
    from .solution import GaitSolution

#: RunningOCP's input names and the bound (InputBounds field) of each.
_INPUTS = (
    ("touchdown_angle", "touchdown_angle"),
    ("decompression_stiffness", "stiffness"),
    ("liftoff_length", "liftoff_length"),
)


class RunningPreset:
    """RunningOCP's problem as a :class:`GaitOCP`, on a map or the exact phases.

    Parameters of the NLP: ``target`` (2N), ``weights`` (5: height, speed, stiffness,
    angle rate, liftoff length) and ``theta_prev`` (the angle before stride 0, and 1 if
    it is given).
    """

    def __init__(self, owner: RunningOCP) -> None:
        leg, N, free = owner.leg, owner.N, owner.free_liftoff_length
        self.free = free
        ocp = GaitOCP(leg, [owner.dynamics] * N, terrain=StrideHeights(np.zeros(N)),
                      free_liftoff_length=free, max_iter=owner.ipopt["max_iter"],
                      steps_per_phase=owner.steps_per_phase)  # fmt: skip
        self.ocp = ocp
        self.target = ocp.parameter(2 * N, name="target")
        self.weights = ocp.parameter(5, name="weights")
        self.prev = ocp.parameter(2, name="theta_prev")
        tgt, w, prev = self.target, self.weights, self.prev
        k, l0 = leg.k, leg.l0
        for i in range(N):
            a, u = ocp.apex[i + 1], ocp.inputs[i]
            th = u.touchdown_angle
            # the angle rate of stride 0 only if the angle before it is given (prev[1] = 1)
            before = ocp.inputs[i - 1].touchdown_angle if i else prev[0]
            rate = prev[1] * (th - before) ** 2 if i == 0 else (th - before) ** 2
            e = w[0] * (a.y - tgt[2 * i]) ** 2 + w[1] * (a.dx - tgt[2 * i + 1]) ** 2
            e += w[2] * ((u.decompression_stiffness - k) / k) ** 2 + w[3] * rate
            if free:
                e += w[4] * ((l0 - u.liftoff_length) / l0) ** 2
            ocp.add_objective(e, name=f"stride[{i}]")
        if owner.terminal == "hard":
            end = ocp.apex[N]
            ocp.subject_to(ca.vertcat(end.y, end.dx) == tgt[2 * N - 2 :], name="terminal")

    def set_data(
        self,
        apex: Sequence[float] | np.ndarray,
        target: npt.ArrayLike,
        terrain: npt.ArrayLike,
        bounds: InputBounds,
        weights: TrackingWeights,
        previous_angle: float | None,
    ) -> None:
        """The solve's data: parameter values and the input box (no rebuild)."""
        ocp = self.ocp
        ocp.set_start(y=float(apex[0]), dx=float(apex[1]))
        ocp.set_value(ocp.terrain.symbols["h"], terrain)
        ocp.set_value(self.target, np.ravel(target))
        ocp.set_value(self.weights, weights.vector())
        ocp.set_value(self.prev, [0.0, 0.0] if previous_angle is None else [previous_angle, 1.0])
        names = _INPUTS if self.free else _INPUTS[:2]
        for u in ocp.inputs:
            for key, bound in names:
                _set_bounds(ocp, u[key], getattr(bounds, bound))

    def set_guess(self, X: np.ndarray, U: np.ndarray) -> None:
        """Apex nodes ``X[1:]`` and inputs ``U`` as the initial guess (a cold start)."""
        ocp, keys = self.ocp, [k for k, _ in (_INPUTS if self.free else _INPUTS[:2])]
        for i, (x, u) in enumerate(zip(X[1:], U, strict=True)):
            ocp.set_initial(ocp.apex[i + 1].y, x[0])
            ocp.set_initial(ocp.apex[i + 1].dx, x[1])
            for key, v in zip(keys, u, strict=True):
                ocp.set_initial(ocp.inputs[i][key], v)


def _set_bounds(ocp: GaitOCP, var: ca.SX, box: Sequence[float]) -> None:
    """``box[0] <= var <= box[1]`` for a decision variable of ``ocp`` (its NLP blocks)."""
    idx = ocp.nlp.indices(var, "bounds")
    for blk in ocp.nlp.variables:
        sel = (idx >= blk.start) & (idx < blk.start + blk.size)
        if np.any(sel):
            blk.lower, blk.upper = blk.lower.copy(), blk.upper.copy()
            blk.lower[idx[sel] - blk.start], blk.upper[idx[sel] - blk.start] = box


def solve_running(owner: RunningOCP, preset: RunningPreset, apex: np.ndarray,
                  target: np.ndarray, terrain: np.ndarray, bounds: InputBounds,
                  weights: OCPWeights, guess: OCPSolution | None, warm_start: bool,
                  previous_angle: float | None, t0: float) -> OCPSolution:  # fmt: skip
    """One :meth:`RunningOCP.solve`: RunningOCP's statuses, timings and iterate.

    The start is warm from ``guess`` (or the last solution) when it comes from this
    builder's NLP; otherwise cold: on a map from RunningOCP's single-shooting guess,
    on the exact phases from the same OCP's solution on the damped map.
    """
    ocp = preset.ocp
    preset.set_data(apex, target, terrain, bounds, weights, previous_angle)
    src = guess if guess is not None else (owner._last if warm_start else None)
    last = getattr(src, "gait", None)
    if last is not None and last.x.size == ocp.nlp.x.numel():
        ocp._last = last  # primal-dual when it converged (GaitOCP's warm start)
    elif owner.dynamics == "exact":  # the map-to-exact continuation
        # OCPSolution.gait is declared object; a RunningOCP's seed holds its GaitSolution.
        seed = cast("GaitSolution", owner._seed(apex, target, terrain, bounds, weights).gait)
        ocp.set_initial_from(seed)
    else:  # the map's inverse, stride after stride: (X_0..X_N, U_0..U_(N-1))
        v, n = owner._cold_start(apex, target, terrain, bounds, weights), 2 * (owner.N + 1)
        preset.set_guess(v[:n].reshape(-1, 2), v[n:].reshape(owner.N, -1))
    sol = ocp.solve(solver="ipopt", warm_start=True, solver_options=owner.ipopt)
    stats = dict(sol.solver_stats, warm_start=sol.stats["warm_start"])
    status, reason = _checked(sol)
    keep = ("return_status", "unified_return_status", "success", "iter_count", "warm_start")
    timings = {
        "build_s": sol.timings["build_s"],
        "solve_s": sol.timings["solve_s"],
        "total_s": time.perf_counter() - t0,
        "ipopt_nlp_eval_s": sum(v for k, v in stats.items() if k.startswith("t_wall_nlp")),
    }
    l0 = owner.leg.l0
    inputs = [{**u, "liftoff_length": u["liftoff_length"] if preset.free else l0}
              for u in sol.inputs]  # fmt: skip
    return OCPSolution(
        status,
        reason,
        owner.dynamics,
        sol.apex,
        inputs,
        [tuple(map(float, r)) for r in target],
        sol.cost,
        sol.iterations,
        timings,
        {k: stats.get(k) for k in keep},
        _stance(sol) if owner.dynamics == "exact" else [],
        {"w": sol.x.tolist(), "lam_g": sol.lam_g.tolist(), "lam_x": sol.lam_x.tolist()},
        sol,
    )


class WalkingPreset:
    """:class:`~slipoc.ocp.walking.WalkingOCP`'s problem (its module docstring, Shahbazi
    2017) as a :class:`GaitOCP` of exact walking steps: parameters ``target`` (2N) and
    ``weights`` (5: height, speed, stiffness effort, angle rate, VLO vertical speed)."""

    def __init__(self, owner: WalkingOCP) -> None:
        w, N = owner.walker, owner.N
        ocp = GaitOCP(w, N, transcription="exact", steps_per_phase=owner.steps_per_phase,
                      phase_time=(1e-4, 3.0), max_iter=owner.ipopt["max_iter"])  # fmt: skip
        self.ocp, self.N = ocp, N
        self.target = ocp.parameter(2 * N, name="target")
        self.weights = ocp.parameter(5, name="weights")
        tgt, wt, k = self.target, self.weights, w.k
        for i in range(N):
            a, u = ocp.apex[i + 1], ocp.inputs[i]
            e = wt[0] * (a.y - tgt[2 * i]) ** 2 + wt[1] * (a.dx - tgt[2 * i + 1]) ** 2
            e += wt[2] * ((u.stiffness_update - k) / k) ** 2 + wt[4] * a.dy**2
            if i > 0:
                e += wt[3] * (u.touchdown_angle - ocp.inputs[i - 1].touchdown_angle) ** 2
            ocp.add_objective(e, name=f"step[{i}]")

    def solve(
        self,
        owner: WalkingOCP,
        vlo: np.ndarray,
        target: np.ndarray,
        angle_box: Sequence[float],
        stiffness_box: Sequence[float],
        weights: Sequence[float],
        warm: bool,
    ) -> OCPSolution:
        """One :meth:`WalkingOCP.solve` (its statuses, timings and iterate)."""
        t0, ocp = time.perf_counter(), self.ocp
        ocp.set_start(y=float(vlo[0]), dx=float(vlo[1]), dy=float(vlo[2]))
        ocp.set_value(self.target, np.ravel(target))
        ocp.set_value(self.weights, weights)
        for u in ocp.inputs:  # the input box is the variables' bounds: no rebuild
            _set_bounds(ocp, u.touchdown_angle, angle_box)
            _set_bounds(ocp, u.stiffness_update, stiffness_box)
        sol = ocp.solve(solver="ipopt", warm_start=warm, solver_options=owner.ipopt)
        keep = ("return_status", "unified_return_status", "success", "iter_count")
        status, reason = _checked(sol)
        return OCPSolution(
            status,
            reason,
            "exact_bslip",
            sol.apex,
            [{k: u[k] for k in ("touchdown_angle", "stiffness_update")} for u in sol.inputs],
            [tuple(map(float, r)) for r in target],
            sol.cost,
            sol.iterations,
            {k: sol.timings[k] for k in ("build_s", "solve_s")}
            | {"total_s": time.perf_counter() - t0},
            {k: sol.solver_stats.get(k) for k in keep},
            [],
            {"w": sol.x.tolist(), "lam_g": sol.lam_g.tolist(), "lam_x": sol.lam_x.tolist()},
            sol,
        )


def _checked(sol: GaitSolution) -> tuple[str, str]:
    """Today's OCPs' ``(status, reason)`` from the solver's statistics, unless the builder
    measured a violated constraint (then its own)."""
    status, reason = _status(sol.solver_stats, sol.x)
    if status == "ok" and not sol.ok:
        return sol.status, sol.reason
    return status, reason


def _stance(sol: GaitSolution) -> list[dict[str, float]]:
    """Compression and decompression times [s] per exact stride."""
    c, d = sol.sample("duration.compression"), sol.sample("duration.decompression")
    return [{"compression_time": float(a), "decompression_time": float(b)}
            for a, b in zip(c, d, strict=True)]  # fmt: skip


__all__ = ["RunningPreset", "WalkingPreset", "solve_running"]
