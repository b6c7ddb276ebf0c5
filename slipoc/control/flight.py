"""Flight-phase control of the actuated SLIP: Chen 2020 (15)-(19).

From a flight state ``x_f^0`` the touchdown manifold is one-dimensional,
parameterised by the touchdown angle ``theta_f`` (Chen 2020 Proposition 1):
the flight time solves ``z0 + zdot0 T - g T^2 / 2 = l0 sin(theta_f)`` on the
descending branch, ``T_F = (zdot0 + sqrt(zdot0^2 - 2 g (l0 sin(theta_f) -
z0))) / g``, and the touchdown state is Chen 2020's ``Xi(theta_f; x_f^0)``. The
flight problem (18) becomes a one-dimensional minimisation of

    J(theta_f) = w_weight w^2 T_F + V_S(Gamma_fs(Xi(theta_f)))

with ``V_S`` the optimal value of the stance QP (:class:`~slipoc.ocp.flat_qp.StanceQP`)
from that touchdown with zero inputs (the actuators are idle in flight), and
the swing profile (19), a constant ``w = clip((theta_f - theta_0) / T_F)``.
Admissible angles (all in Chen 2020's ``theta_s`` from the horizontal):

* ``theta_f`` in ``(pi/2, pi)`` (the foot ahead of the mass) and reachable:
  ``|theta_f - theta_0| <= w_max T_F(theta_f)``, so that (19) does not saturate;
* the mass reaches the height ``l0 sin(theta_f)`` (real ``T_F``);
* **no early strike**: the swinging foot ``z(t) - l0 sin(theta_0 + w t)``
  must not cross the ground downward with the mass descending before
  ``T_F`` (Chen 2020's Xi assumes the first contact at T_F; the simulator
  fires touchdown at the first such crossing), and it must cross downward at
  ``T_F`` (a touchdown on S_TD).

The minimisation scans ``n_grid`` admissible angles and refines the best with
a bounded Brent search (scipy) on its bracket.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..codegen import FastCall
from ..errors import SolveError
from ..models import actuated as M

if TYPE_CHECKING:
    from ..ocp.flat_qp import StancePlan, StanceQP

#: A Chen 2020 flight state ``(x, xdot, z, zdot, theta_s)``.
FlightVector = Sequence[float] | np.ndarray
#: :meth:`FlightPlanner.value`: ``(J, w, T_F, touchdown state, stance plan, why)``.
FlightValue = tuple[float, float, float, np.ndarray | None, "StancePlan | None", str]

__all__ = ["FlightPlan", "FlightPlanner", "flight_time", "early_strike"]


def flight_time(xf: FlightVector, theta_f: float, l0: float, g: float) -> float:
    """Chen 2020's T_F to the touchdown height ``l0 sin(theta_f)``; nan if unreachable."""
    z0, zd0 = xf[2], xf[3]
    rad = zd0**2 - 2.0 * g * (l0 * math.sin(theta_f) - z0)
    if rad < 0.0:
        return math.nan
    T = (zd0 + math.sqrt(rad)) / g
    return T if T > 0.0 else math.nan


def early_strike(xf: FlightVector, w: float, T_F: float, l0: float, g: float, n: int = 64) -> bool:
    """True if the swing foot strikes the ground (on S_TD) before ``T_F``, or not at T_F.

    Mirrors the simulator's touchdown event: a downward zero crossing of the
    foot height ``z(t) - l0 sin(theta_0 + w t)`` while the mass descends.
    """
    z0, zd0, th0 = xf[2], xf[3], xf[4]
    t = np.linspace(0.0, T_F, n + 1)[1:-1]
    h = z0 + zd0 * t - 0.5 * g * t**2 - l0 * np.sin(th0 + w * t)
    zd = zd0 - g * t
    h_prev = np.concatenate([[z0 - l0 * math.sin(th0)], h[:-1]])
    down = (h_prev > 0.0) & (h <= 0.0) & (zd < 0.0)
    if np.any(down) or np.any((h <= 0.0) & (zd < 0.0) & (h_prev <= 0.0) & (t > 0.5 * T_F)):
        return True
    # At T_F the foot must be moving down relative to the ground (a real touchdown).
    dh = (zd0 - g * T_F) - l0 * math.cos(th0 + w * T_F) * w
    return not dh < 0.0


@dataclass
class FlightPlan:
    """Result of the flight optimisation (angles are Chen 2020's theta_s [rad]).

    ``status``: ``"ok"`` or ``"infeasible"`` (no admissible angle, or the
    stance QP fails at every one); ``theta_f`` the touchdown angle, ``w`` the
    swing speed [rad/s] of (19), ``T_F`` [s], ``value`` J(theta_f),
    ``touchdown`` the Chen 2020 flight state at touchdown (Xi), ``evaluations``
    the number of stance QPs solved, ``rejected_early_strike`` how many scanned
    angles were rejected for an early strike, ``wall_time`` [s].
    """

    status: str
    reason: str = ""
    theta_f: float = math.nan
    w: float = 0.0
    T_F: float = math.nan
    value: float = math.inf
    touchdown: np.ndarray | None = None
    evaluations: int = 0
    rejected_early_strike: int = 0
    wall_time: float = 0.0
    grid: dict[str, list[float] | list[str]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def touchdown_angle(self) -> float:
        """The touchdown angle in slipoc's convention (from the vertical, foot ahead +)."""
        return float(M.theta_to_slipoc(self.theta_f))

    def raise_for_status(self) -> FlightPlan:
        if not self.ok:
            raise SolveError(f"flight plan {self.status}: {self.reason}")
        return self


class FlightPlanner:
    """Chen 2020 (18)-(19) on top of a stance QP.

    Parameters
    ----------
    qp : StanceQP
        The stance problem whose optimal value is V_S.
    w_max : float
        Swing-speed bound ``|w| <= w_max`` [rad/s] (Chen 2020 leaves it open; 2 pi).
    w_weight : float
        Running flight cost ``w_weight w^2`` [1/(rad^2 s)] (Chen 2020's c(x_f, w)).
    n_grid : int
        Angles scanned before the Brent refinement.
    xatol : float
        Brent's tolerance on theta_f [rad].
    strike_check : bool
        Reject angles at which the swinging foot strikes the ground early
        (False for a model without swing clearance, Chen 2020's Xi).
    """

    def __init__(
        self,
        qp: StanceQP,
        w_max: float = 2 * math.pi,
        w_weight: float = 0.0,
        n_grid: int = 10,
        xatol: float = 2e-4,
        max_refine: int = 10,
        strike_check: bool = True,
    ) -> None:
        self.strike_check = bool(strike_check)
        self.qp, self.w_max, self.w_weight = qp, float(w_max), float(w_weight)
        self.n_grid, self.xatol, self.max_refine = int(n_grid), float(xatol), int(max_refine)
        m, k, l0, g = qp.p
        self.l0, self.g = float(l0), float(g)
        self._to_stance = FastCall(M.functions()["to_stance"])

    def admissible_interval(self, xf: FlightVector) -> tuple[float, float]:
        """The angles in (pi/2, pi) at which the mass can touch down (real, positive T_F)."""
        z_top = xf[2] + max(xf[3], 0.0) ** 2 / (2 * self.g)
        lo, hi = math.pi / 2 + 1e-3, math.pi - 1e-3
        s_max = z_top / self.l0
        if s_max < 1.0:
            # sin(theta_f) <= s_max with theta_f in (pi/2, pi): theta_f >= pi - asin(s_max).
            if s_max <= 0.0:
                return math.nan, math.nan
            lo = max(lo, math.pi - math.asin(s_max) + 1e-9)
        return lo, hi

    def value(self, xf: FlightVector, theta_f: float, strike_check: bool = True) -> FlightValue:
        """``(J, w, T_F, touchdown state, stance plan, why)``; J = inf where inadmissible."""
        T = flight_time(xf, theta_f, self.l0, self.g)
        if not math.isfinite(T):
            return math.inf, 0.0, T, None, None, "unreachable"
        w = (theta_f - xf[4]) / T
        if abs(w) > self.w_max * (1 + 1e-12):
            return math.inf, w, T, None, None, "unreachable"
        if strike_check and early_strike(xf, w, T, self.l0, self.g):
            return math.inf, w, T, None, None, "early_strike"
        z_td = self.l0 * math.sin(theta_f)
        zd_td = -math.sqrt(max(xf[3] ** 2 - 2 * self.g * (z_td - xf[2]), 0.0))
        x_td = np.array([xf[0] + xf[1] * T, xf[1], z_td, zd_td, theta_f])
        foot = x_td[0] - self.l0 * math.cos(theta_f)
        xs = self._to_stance(x_td, foot)[0].copy()
        plan = self.qp.plan(xs, (0.0, 0.0))
        if not plan.ok:
            return math.inf, w, T, x_td, plan, "stance_" + plan.status
        return self.w_weight * w * w * T + plan.objective, w, T, x_td, plan, ""

    def plan(self, xf: FlightVector, strike_check: bool | None = None) -> FlightPlan:
        """Optimal touchdown angle and swing speed from Chen 2020 flight state ``xf``.

        ``strike_check=False`` drops the early-strike rejection (the
        controller's last resort when every angle strikes early).
        """
        from scipy.optimize import minimize_scalar

        t0 = time.perf_counter()
        strike_check = self.strike_check if strike_check is None else strike_check
        xf = np.asarray(xf, float)
        lo, hi = self.admissible_interval(xf)
        if not math.isfinite(lo) or lo >= hi:
            return FlightPlan(
                "infeasible",
                "the mass cannot reach touchdown height",
                wall_time=time.perf_counter() - t0,
            )
        thetas = np.linspace(lo, hi, self.n_grid)
        scanned: list[float] = []
        why: list[str] = []
        seen: dict[float, FlightValue] = {}  # every evaluation, so none is repeated
        for th in thetas:
            v = seen[float(th)] = self.value(xf, th, strike_check)
            scanned.append(v[0])
            why.append(v[5])
        evals = len(thetas)
        vals = np.asarray(scanned)
        n_strike = sum(w == "early_strike" for w in why)
        grid: dict[str, list[float] | list[str]] = {
            "theta_f": thetas.tolist(),
            "value": vals.tolist(),
            "why": why,
        }
        if not np.any(np.isfinite(vals)):
            return FlightPlan(
                "infeasible",
                "no admissible touchdown angle (reasons: " + ", ".join(sorted(set(why))) + ")",
                evaluations=evals,
                rejected_early_strike=n_strike,
                grid=grid,
                wall_time=time.perf_counter() - t0,
            )
        i = int(np.argmin(vals))
        a, b = thetas[max(i - 1, 0)], thetas[min(i + 1, len(thetas) - 1)]
        best = (vals[i], thetas[i])
        if b > a:

            def J(th: float) -> float:
                th = float(th)
                if th not in seen:
                    seen[th] = self.value(xf, th, strike_check)
                v = seen[th][0]
                return v if math.isfinite(v) else 1e30

            n0 = len(seen)
            res = minimize_scalar(
                J,
                bounds=(a, b),
                method="bounded",
                options={"xatol": self.xatol, "maxiter": self.max_refine},
            )
            evals += len(seen) - n0
            if math.isfinite(seen[float(res.x)][0]) and res.fun < best[0]:
                best = (res.fun, float(res.x))
        J_best, w, T, x_td, plan, _ = seen[float(best[1])]
        return FlightPlan(
            "ok",
            "",
            best[1],
            float(w),
            float(T),
            float(J_best),
            x_td,
            evals,
            n_strike,
            time.perf_counter() - t0,
            grid,
        )
