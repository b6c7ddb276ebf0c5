"""Periodic gaits of the running return maps: fixed points and their stability.

A periodic gait is an apex ``(y*, v*)`` that the return map sends to itself.
Two questions are asked of it:

* which inputs ``u`` (touchdown angle, decompression stiffness) make a target
  apex periodic (:func:`periodic_inputs`); and
* given inputs, which apex is periodic (:func:`fixed_point`).

Both are solved by Newton's method with the return map's Jacobian (automatic
differentiation of the analytic maps; on the exact model its exact sensitivities
through the events, :func:`slipoc.analysis.returnmap.exact_jacobian`, or central
finite differences of the exact stride with ``finite_differences``), with a
backtracking line search.
Stability is read from the eigenvalues of ``A = d apex_next / d apex`` at the
fixed point: inside the unit circle means asymptotically stable. For a
lossless leg one eigenvalue is 1 (energy is conserved), as it must be.

The searches drive a facade object (:class:`slipoc.SLIP`: its ``parameters``,
and its validated ``stride`` for the exact map and the admissibility checks),
so this module is part of the facade layer, above ``maps/`` (README.md,
"Architecture"); :meth:`slipoc.SLIP.periodic_gait` is its public entry point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .codegen import FastCall
from .errors import SolveError
from .maps import running as R
from .validation import MAX_MAGNITUDE, MIN_PARAMETER

if TYPE_CHECKING:  # (slip imports this module where used)
    from .slip import SLIP

FloatArray = npt.NDArray[np.float64]

_INPUTS = ("touchdown_angle", "decompression_stiffness")


@dataclass
class PeriodicGait:
    """Result of a periodic-gait search (all SI units).

    ``status`` is ``"ok"`` (converged to ``tol``), ``"not_converged"`` or
    ``"failed"`` (a stride failed along the way), with ``reason``;
    ``apex`` the periodic apex (height, speed); ``inputs`` the touchdown angle
    [rad] and decompression stiffness [N/m]; ``A``/``B`` the return map's
    Jacobians there; ``eigenvalues`` of ``A``; ``residual`` the final
    ``|apex_next - apex|``.
    """

    status: str
    reason: str
    method: str
    apex: tuple[float, float]
    inputs: dict[str, float]
    residual: float
    iterations: int
    A: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    B: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A) if np.all(np.isfinite(self.A)) else np.full(2, np.nan)

    @property
    def stable(self) -> bool:
        """All eigenvalues strictly inside the unit circle."""
        return bool(np.all(np.abs(self.eigenvalues) < 1 - 1e-9))

    def raise_for_status(self) -> PeriodicGait:
        if not self.ok:
            raise SolveError(f"periodic gait search {self.status}: {self.reason}")
        return self


class _Evaluator:
    """``next(apex, u)`` and its Jacobians for one leg and method; on ``"exact"`` the
    exact sensitivities, or central differences with ``finite_differences``."""

    def __init__(self, leg: SLIP, method: str, finite_differences: bool = False) -> None:
        self.leg, self.method = leg, method
        self.finite_differences = finite_differences
        self.params = leg.parameters.vector()
        if method != "exact":
            self.fc = FastCall(R.return_map(method))

    def __call__(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self.method != "exact":
            # The stride's inputs: the decision u, the default liftoff length l0, flat ground.
            nxt, A, B = self.fc(x, self.params, np.array([u[0], u[1], self.leg.l0, 0.0]))
            return nxt.copy(), A.reshape(2, 2, order="F").copy(), B.reshape(2, 2, order="F").copy()
        if self.finite_differences:
            return self._exact(x, u, jac=True)
        return self._sensitivities(x, u)

    def _in_domain(self, x: FloatArray, u: FloatArray) -> bool:
        # A trial or finite-difference point outside what stride() accepts is no stride.
        return (
            _inputs_ok(self.leg, "exact", u)
            and 0.0 < x[0] <= MAX_MAGNITUDE
            and 0.0 <= x[1] <= MAX_MAGNITUDE
        )

    def _sensitivities(
        self, x: FloatArray, u: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The exact stride with its exact ``A`` and ``B`` (one recorded stride)."""
        from .analysis.returnmap import exact_jacobian

        nan = np.full((2, 2), np.nan)
        if not self._in_domain(x, u):
            return np.full(2, np.nan), nan, nan.copy()
        sj = exact_jacobian(self.leg, x[0], x[1], u[0], decompression_stiffness=u[1])
        s = sj.result
        if not s.ok or s.apex is None:  # (an ok stride has its apex)
            return np.full(2, np.nan), nan, nan.copy()
        rows = ("apex_height", "apex_speed")
        return (
            np.array([s.apex.y, s.apex.dx]),
            sj.block(rows, rows),
            sj.block(rows, _INPUTS),
        )

    def _next_exact(self, x: FloatArray, u: FloatArray) -> FloatArray:
        if not self._in_domain(x, u):
            return np.full(2, np.nan)
        s = self.leg.stride(x[0], x[1], u[0], decompression_stiffness=u[1])
        if not s.ok or s.apex is None:  # (an ok stride has its apex)
            return np.full(2, np.nan)
        return np.array([s.apex.y, s.apex.dx])

    def _exact(
        self, x: FloatArray, u: FloatArray, jac: bool
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        nxt = self._next_exact(x, u)
        A = np.empty((2, 2))
        B = np.empty((2, 2))
        for j, h in enumerate((1e-6, 1e-6)):
            e = np.zeros(2)
            e[j] = h
            A[:, j] = (self._next_exact(x + e, u) - self._next_exact(x - e, u)) / (2 * h)
        for j, h in enumerate((1e-7, 1e-3 * max(1.0, abs(u[1])) * 1e-3)):
            e = np.zeros(2)
            e[j] = h
            B[:, j] = (self._next_exact(x, u + e) - self._next_exact(x, u - e)) / (2 * h)
        return nxt, A, B


def _inputs_ok(leg: SLIP, method: str, u: FloatArray) -> bool:
    """Inputs ``(touchdown_angle, k_d)`` that :meth:`slipoc.SLIP.stride` accepts."""
    th, kd = float(u[0]), float(u[1])
    if not (abs(th) < math.pi / 2 - 1e-3 and MIN_PARAMETER <= kd <= MAX_MAGNITUDE):
        return False
    if method == "exact":
        return leg.b / (2 * math.sqrt(leg.m * kd)) <= leg.MAX_EXACT_DAMPING_RATIO
    return leg.b < 2 * math.sqrt(leg.m * kd)


def _admissible(
    leg: SLIP, method: str, x: FloatArray, u: FloatArray, check_stride: bool = True
) -> bool:
    """Inputs the facade accepts, and a stride that really completes with them.

    The return map is a smooth formula beyond its physical domain (touchdown
    below the ground, a leg pulling at liftoff): Newton must not stop there.
    """
    if not _inputs_ok(leg, method, u):
        return False
    th, kd = float(u[0]), float(u[1])
    return not check_stride or leg.stride(x[0], x[1], th, method, decompression_stiffness=kd).ok


def periodic_inputs(
    leg: SLIP,
    apex_height: float,
    apex_speed: float,
    method: str,
    touchdown_angle: float,
    k_d: float,
    solve_for: Sequence[str],
    tol: float = 1e-10,
    max_iter: int = 50,
    finite_differences: bool = False,
) -> PeriodicGait:
    """Inputs in ``solve_for`` that make ``(apex_height, apex_speed)`` periodic.

    On ``"exact"`` the Jacobians are the exact sensitivities, or with
    ``finite_differences`` central differences of the strides at the leg's tolerance.

    Every Newton trial must be admissible (:func:`_admissible`); the line
    search shortens steps that leave the physical domain.
    """
    idx = [_INPUTS.index(n) for n in solve_for]
    rows = [0] if len(idx) == 1 else [0, 1]  # one input: match the height (energy fixes v)
    ev = _Evaluator(leg, method, finite_differences)
    x = np.array([apex_height, apex_speed])
    u = np.array([touchdown_angle, k_d], dtype=float)
    nxt, A, B = ev(x, u)
    res = (nxt - x)[rows]
    it = 0
    for it in range(1, max_iter + 1):
        if not np.all(np.isfinite(res)):
            return PeriodicGait(
                "failed",
                "a stride failed during the search",
                method,
                (apex_height, apex_speed),
                dict(zip(_INPUTS, u, strict=False)),
                np.inf,
                it,
            )
        if np.max(np.abs(res)) < tol:
            break
        J = B[np.ix_(rows, idx)]
        try:
            du = np.linalg.solve(J, -res)
        except np.linalg.LinAlgError:
            du = np.linalg.lstsq(J, -res, rcond=None)[0]
        step = 1.0
        while step > 1e-4:
            trial = u.copy()
            trial[idx] += step * du
            # The exact map already returns NaN for a failed stride: no second stride.
            if not _admissible(leg, method, x, trial, check_stride=method != "exact"):
                step *= 0.5
                continue
            n2, A2, B2 = ev(x, trial)
            r2 = (n2 - x)[rows]
            if np.all(np.isfinite(r2)) and np.linalg.norm(r2) < np.linalg.norm(res):
                u, nxt, A, B, res = trial, n2, A2, B2, r2
                break
            step *= 0.5
        else:
            return PeriodicGait(
                "not_converged",
                "line search failed",
                method,
                tuple(x),
                dict(zip(_INPUTS, u, strict=False)),
                float(np.max(np.abs(res))),
                it,
                A,
                B,
            )
    resid = float(np.max(np.abs(nxt - x)))
    status = "ok" if resid < max(tol, 1e-8) else "not_converged"
    reason = "" if status == "ok" else f"residual {resid:.3g} after {it} iterations"
    if not _admissible(leg, method, x, u):
        status, reason = "failed", "the inputs found give no complete stride"
    return PeriodicGait(
        status,
        reason,
        method,
        tuple(x),
        dict(zip(_INPUTS, map(float, u), strict=False)),
        resid,
        it,
        A,
        B,
    )


def fixed_point(
    leg: SLIP,
    touchdown_angle: float,
    k_d: float,
    guess: npt.ArrayLike,
    method: str = "damped",
    tol: float = 1e-10,
    max_iter: int = 50,
) -> PeriodicGait:
    """The apex ``(y, v)`` that the map sends to itself for fixed inputs.

    Newton on ``next(x) - x = 0`` with ``I - A`` solved in the least-squares
    sense (for a lossless leg ``I - A`` is singular along the energy level:
    the result is then the periodic apex nearest the guess's energy path).
    """
    ev = _Evaluator(leg, method)
    u = np.array([touchdown_angle, k_d], dtype=float)
    x = np.array(guess, dtype=float)
    nxt, A, B = ev(x, u)
    it = 0
    for it in range(1, max_iter + 1):
        res = nxt - x
        if not np.all(np.isfinite(res)):
            return PeriodicGait(
                "failed",
                "a stride failed",
                method,
                tuple(x),
                dict(zip(_INPUTS, u, strict=False)),
                np.inf,
                it,
            )
        if np.max(np.abs(res)) < tol:
            break
        dx = np.linalg.lstsq(A - np.eye(2), -res, rcond=1e-10)[0]
        step = 1.0
        while step > 1e-4:
            xt = x + step * dx
            n2, A2, B2 = ev(xt, u)
            if np.all(np.isfinite(n2)) and np.linalg.norm(n2 - xt) < np.linalg.norm(res):
                x, nxt, A, B = xt, n2, A2, B2
                break
            step *= 0.5
        else:
            break
    resid = float(np.max(np.abs(nxt - x)))
    status = "ok" if resid < max(tol, 1e-8) else "not_converged"
    return PeriodicGait(
        status,
        "" if status == "ok" else f"residual {resid:.3g}",
        method,
        (float(x[0]), float(x[1])),  # (y, v)
        dict(zip(_INPUTS, map(float, u), strict=False)),
        resid,
        it,
        A,
        B,
    )
