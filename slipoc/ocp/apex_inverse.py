"""The one-stride inverse of an apex return map: the inputs that reach a target apex.

At an apex ``x = (y, v)`` (height [m], forward speed [m/s]) find the inputs
``u = (theta_td, k_d)`` (touchdown angle [rad], decompression stiffness [N/m])
in the box ``[u_lo, u_hi]`` with ``F(x, u, h_g) = x*``, ``F`` an apex return map
(``"geyer"``, ``"damped"`` (Ankarali 2010), ``"improved"`` or ``"exact"``).
This is the decision of the deadbeat controller of Ankarali 2010 s.5.2
(:class:`~slipoc.control.DeadbeatController`, which runs it in closed loop) and,
stride after stride, the cold-start guess of the running OCP
(:class:`~slipoc.ocp.RunningOCP`): both use :class:`ApexInverse`, so the OCP layer
needs nothing from the controllers above it.

Solver: Newton's method on the 2x2 system with the map's Jacobian ``B = dF/du``
(automatic differentiation of the map's SX graph, evaluated through the fast
single-call path :class:`~slipoc.codegen.FastCall` on the compiled map; central
differences of the exact stride for ``"exact"``), projected onto the input box
with a backtracking line search on ``|F - x*|``. When the target cannot be
reached within the bounds the bounded input with the smallest residual is
returned with ``status = "saturated"``: never a silent wrong answer.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError, SolveError
from ..models.inputs import ChosenInputs
from ..options import Count, Number, documented, param
from ..results import EventState
from ..validation import check_choice

if TYPE_CHECKING:  # (imported where used: slipoc.slip imports this package's users)
    from ..codegen import FastCall
    from ..slip import SLIP

FloatArray = npt.NDArray[np.float64]

METHODS = ("geyer", "damped", "improved", "exact")

#: What each :class:`DeadbeatStep` status means.
STEP_STATUSES = {
    "ok": "the map's next apex equals the target to tol",
    "saturated": "the target is out of reach within the input bounds: the bounded input "
    "with the smallest predicted error is applied",
    "not_converged": "Newton stopped (max_iter or no descent) away from the target with "
    "the inputs inside the bounds; the best input found is applied",
    "failed": "the map predicts a failed stride for every input tried",
}


@documented
@dataclass(frozen=True, kw_only=True)
class DeadbeatOptions(ChosenInputs):
    """Settings of :class:`DeadbeatController` (SI units); the deadbeat study's keys too."""

    tol: float = param(
        "Newton tolerance on the predicted apex error max |F(x, u) - x*|.",
        Number(0.0, low_open=True),
        1e-9,
        unit="m, m/s",
    )
    max_iter: int = param("Newton iterations per apex.", Count(1000), 30)
    fd_step: float = param(
        'Relative central-difference step of the "exact" map\'s Jacobian.',
        Number(0.0, 0.1, low_open=True),
        1e-6,
    )


@dataclass
class DeadbeatStep:
    """One controller decision at one apex.

    ``status`` (see :data:`STEP_STATUSES`), ``reason``; ``inputs``
    (``touchdown_angle`` [rad], ``decompression_stiffness`` [N/m]); ``predicted``
    the map's next apex ``(y, v)``; ``residual`` ``max |predicted - target|``;
    ``iterations``; ``solve_time`` [s]; ``active_bounds`` the inputs at a bound.
    """

    status: str
    reason: str
    inputs: dict[str, float]
    predicted: tuple[float, float]
    target: tuple[float, float]
    residual: float
    iterations: int
    solve_time: float
    active_bounds: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_for_status(self) -> DeadbeatStep:
        if not self.ok:
            raise SolveError(f"deadbeat step {self.status}: {self.reason}")
        return self


@cache
def _map_call(method: str) -> FastCall:
    from ..codegen import FastCall, compile_function
    from ..maps.running import return_map

    return FastCall(compile_function(return_map(method)))


class ApexInverse:
    """Inputs for the next apex by inverting an apex return map (Ankarali 2010 s.5.2).

    Parameters
    ----------
    leg : slipoc.SLIP
        The model the map describes (its m, k, l0, b, g are the map's).
    method : {"geyer", "damped", "improved", "exact"}
        The return map inverted at every apex.
    options : DeadbeatOptions, optional
    """

    def __init__(
        self, leg: SLIP, method: str = "damped", options: DeadbeatOptions | None = None
    ) -> None:
        self.leg = leg
        self.method = check_choice("method", method, METHODS)
        if options is not None and not isinstance(options, DeadbeatOptions):
            raise InvalidParameterError("options", options, "a DeadbeatOptions")
        o = (DeadbeatOptions() if options is None else options).resolved(leg)
        (lo, hi), (klo, khi) = o.bounds.touchdown_angle, o.bounds.stiffness
        kb = o.bounds.stiffness
        if method != "exact" and leg.b >= 2 * math.sqrt(leg.m * leg.k):
            raise InvalidParameterError(
                "zeta0",
                leg.damping_ratio,
                f"< 1 for method {method!r} (the maps assume an underdamped leg in compression)",
            )
        if method != "exact" and leg.b >= 2 * math.sqrt(leg.m * klo):
            raise InvalidParameterError(
                "stiffness_bounds", kb, "a lower bound that keeps the leg underdamped"
            )
        self.options = o
        self.lower = np.array([lo, klo])
        self.upper = np.array([hi, khi])
        self.params = leg.parameters.vector()
        self._fc = None if method == "exact" else _map_call(method)
        self._last_u: np.ndarray | None = None

    # -- the map and its Jacobian -----------------------------------------------------
    def predict(
        self, apex: npt.ArrayLike, u: npt.ArrayLike, ground_height: float = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        """``(next apex (y, v), B = d next / d u)``; NaN where the stride fails."""
        x = np.asarray(apex, dtype=float)
        u = np.asarray(u, dtype=float)
        if self._fc is not None:
            # The stride's inputs: the decision u, the default liftoff length l0, the ground.
            inputs = np.array([u[0], u[1], self.leg.l0, ground_height])
            nxt, _, B = self._fc(x, self.params, inputs)
            nxt, B = nxt.copy(), B.reshape(2, 2, order="F").copy()
            if not np.all(np.isfinite(B)):  # a branch edge of the map: no usable slope
                nxt[:] = np.nan
            return nxt, B
        nxt = self._exact_next(x, u, ground_height)
        B = np.full((2, 2), np.nan)
        if not np.all(np.isfinite(nxt)):
            return nxt, B
        for j in range(2):
            h = self.options.fd_step * max(1.0, abs(u[j]))
            e = np.zeros(2)
            e[j] = h
            B[:, j] = (
                self._exact_next(x, u + e, ground_height)
                - self._exact_next(x, u - e, ground_height)
            ) / (2 * h)
        if not np.all(np.isfinite(B)):
            nxt[:] = np.nan
        return nxt, B

    def _exact_next(self, x: FloatArray, u: FloatArray, hg: float) -> FloatArray:
        s = self.leg.stride(x[0], x[1], u[0], decompression_stiffness=u[1], ground_height=hg)
        if not s.ok or s.apex is None:  # (an ok stride has its apex)
            return np.full(2, np.nan)
        return np.array([s.apex.y, s.apex.dx])

    def _initial_guess(self, x: FloatArray, hg: float) -> FloatArray:
        if self._last_u is not None:
            return self._last_u.copy()
        th = self.leg.neutral_angle(x[0], x[1], hg)
        if not math.isfinite(th):
            th = 0.5 * (self.lower[0] + self.upper[0])
        return np.clip(np.array([th, self.leg.k]), self.lower, self.upper)

    # -- one decision -------------------------------------------------------------------
    def step(
        self,
        apex: EventState | npt.ArrayLike,
        target: npt.ArrayLike,
        ground_height: float = 0.0,
        guess: npt.ArrayLike | None = None,
    ) -> DeadbeatStep:
        """Inputs at the apex ``(y, v)`` (or an :class:`EventState`) for the next apex ``target``.

        Newton with the map's Jacobian, projected onto the bounds, with a
        backtracking line search on ``|F(x, u) - x*|``. The previous decision
        is the initial guess (warm start); the first uses the neutral angle
        and ``k_d = k``.
        """
        t0 = time.perf_counter()
        x = np.array([apex.y, apex.dx] if isinstance(apex, EventState) else apex, dtype=float)
        xt = np.asarray(target, dtype=float)
        o = self.options
        u = np.clip(
            self._initial_guess(x, ground_height)
            if guess is None
            else np.asarray(guess, dtype=float),
            self.lower,
            self.upper,
        )
        nxt, B = self.predict(x, u, ground_height)
        res = nxt - xt
        it = 0
        stalled = False
        while it < o.max_iter and not (np.all(np.isfinite(res)) and np.max(np.abs(res)) < o.tol):
            it += 1
            if not np.all(np.isfinite(res)):
                # The guess fails: retreat towards the middle of the box.
                u = 0.5 * (u + 0.5 * (self.lower + self.upper))
                nxt, B = self.predict(x, u, ground_height)
                res = nxt - xt
                continue
            du = self._projected_step(u, B, res)
            norm0 = np.linalg.norm(res)
            step, accepted = 1.0, False
            while step > 1e-6:
                trial = np.clip(u + step * du, self.lower, self.upper)
                n2, B2 = self.predict(x, trial, ground_height)
                r2 = n2 - xt
                if np.all(np.isfinite(r2)) and np.linalg.norm(r2) < norm0:
                    u, nxt, B, res, accepted = trial, n2, B2, r2, True
                    break
                step *= 0.5
            if not accepted:
                stalled = True
                break
        finite = np.all(np.isfinite(res))
        resid = float(np.max(np.abs(res))) if finite else math.inf
        at = tuple(
            n
            for n, a, lo, hi in zip(
                ("touchdown_angle", "decompression_stiffness"),
                u,
                self.lower,
                self.upper,
                strict=False,
            )
            if a <= lo + 1e-12 * max(1, abs(lo)) or a >= hi - 1e-12 * max(1, abs(hi))
        )
        if not finite:
            status, reason = "failed", "the map predicts a failed stride at every input tried"
        elif resid < o.tol:
            status, reason = "ok", ""
        elif at:
            status, reason = (
                "saturated",
                (
                    f"target out of reach: {' and '.join(at)} at "
                    f"{'its bound' if len(at) == 1 else 'their bounds'}"
                    f", predicted error {resid:.3g}"
                ),
            )
        else:
            status, reason = (
                "not_converged",
                (
                    f"{'no descent' if stalled else 'max_iter'} "
                    f"after {it} iterations, error {resid:.3g}"
                ),
            )
        if finite:
            self._last_u = u.copy()
        return DeadbeatStep(
            status,
            reason,
            {"touchdown_angle": float(u[0]), "decompression_stiffness": float(u[1])},
            (float(nxt[0]), float(nxt[1])),
            (float(xt[0]), float(xt[1])),
            resid,
            it,
            time.perf_counter() - t0,
            at,
        )

    def _projected_step(self, u: FloatArray, B: FloatArray, res: FloatArray) -> FloatArray:
        """Newton step on the free inputs; inputs at a bound pushing outwards are held."""
        free = np.ones(2, dtype=bool)
        for _ in range(3):
            du = np.zeros(2)
            J = B[:, free]
            du[free] = np.linalg.lstsq(J, -res, rcond=1e-12)[0]
            blocked = ((u <= self.lower) & (du < 0)) | ((u >= self.upper) & (du > 0))
            if not np.any(blocked & free):
                return du
            free &= ~blocked
            if not free.any():
                return np.zeros(2)
        return du

    def reset(self) -> None:
        """Forget the warm start."""
        self._last_u = None


__all__ = [
    "ApexInverse",
    "DeadbeatOptions",
    "DeadbeatStep",
    "METHODS",
    "STEP_STATUSES",
]
