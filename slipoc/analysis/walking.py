"""Periodic walking gaits of the bipedal SLIP and their Floquet multipliers (issue 14).

Shahbazi 2017's step (s.4, Fig. 3) maps a VLO ``x = (y, dx, dy)`` (the mass above
the stance foot) to the next one, ``x' = F(x; theta, k')`` for a touchdown angle
``theta`` (56) and a stiffness update ``k'`` (63). A periodic walk is a fixed point
``F(x*) = x*``; its Floquet multipliers are the eigenvalues of ``A = dF/dx`` there,
stable when all lie strictly inside the unit circle.

A lossless walker (``b = 0``, no stiffness update) conserves the VLO energy
``E_v = m (dx^2 + dy^2)/2 + k (l0 - y)^2/2 + m g y`` (Shahbazi 2017 s.6.2; the
stance leg is vertical and compressed at a VLO): one multiplier of ``A`` is 1 (the
energy gradient is a left eigenvector) and the fixed points form one family per
energy. The map is reduced to ``f(y, dy) = (y', dy')`` at fixed ``E_v`` with
``dx = v(y, dy) = sqrt(2 (E_v - k (l0 - y)^2/2 - m g y) / m - dy^2)``; its Jacobian

    Df = A_[y,dy],[y,dy] + A_[y,dy],dx  (dv/dy, dv/ddy),
    dv/dy = (k (l0 - y) - m g) / (m v),   dv/ddy = -dy / v,

holds the two non-trivial multipliers (the other eigenvalues of ``A``). With damping
or a stiffness update the fixed points are isolated and the three eigenvalues count.

Jacobians: on ``"exact"`` the sensitivities through the events
(:func:`slipoc.analysis.exact_vlo_jacobian`); on Shahbazi 2017's UM and PB maps
automatic differentiation of the closed forms (:func:`slipoc.maps.walking.
return_map_jacobian`), the step itself being :meth:`slipoc.BSLIP.step` with ``method=``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..bslip import BSLIP
from ..errors import InvalidParameterError
from ..maps import walking as _maps
from ..models.walking import StepInputs, vlo_energy
from ..validation import check_bounded, check_choice, check_real
from .continuation import Branch, march
from .floquet import FIXED_TOL, UNIT_MARGIN
from .vlo import exact_vlo_jacobian

#: A VLO ``(height [m], forward speed [m/s], vertical speed [m/s])``.
VLO = Sequence[float] | npt.NDArray[np.float64]


@dataclass
class VLOValue:
    """One step of the walker from a VLO: ``next`` = (y, dx, dy), ``A`` = dF/dx (3 x 3),
    ``B`` = dF/d(theta, k') (3 x 2); NaN and ``ok`` False (``reason`` says why) when the
    step fails."""

    ok: bool
    reason: str
    next: np.ndarray
    A: np.ndarray
    B: np.ndarray


def _failed(reason: str) -> VLOValue:
    return VLOValue(
        False, reason, np.full(3, np.nan), np.full((3, 3), np.nan), np.full((3, 2), np.nan)
    )


def check_walker(walker: object) -> BSLIP:
    """``walker`` itself if it is a :class:`slipoc.BSLIP`; else InvalidParameterError."""
    if not isinstance(walker, BSLIP):
        raise InvalidParameterError("walker", walker, "a slipoc.BSLIP (the walking SLIP)")
    return walker


def vlo_map(
    walker: BSLIP,
    vlo: VLO,
    touchdown_angle: float,
    stiffness_update: float | None = None,
    method: str = "exact",
) -> VLOValue:
    """One VLO-to-VLO step and its Jacobians; a failed step (or a VLO outside the step's
    domain, e.g. above ``l0``) is a :class:`VLOValue` with ``ok`` False, not an error."""
    y, v, vy = (float(c) for c in vlo)
    try:
        if method == "exact":
            sj = exact_vlo_jacobian(
                walker, y, v, touchdown_angle, vlo_vertical_speed=vy,
                stiffness_update=stiffness_update,
            )  # fmt: skip
            res, J = sj.result, sj.J
            if res.ok and not np.all(np.isfinite(J[:3, :5])):
                return _failed("the step skips single stance (VLO at the touchdown height)")
            A, B = J[:3, :3], J[:3, 3:5]
        else:
            res = walker.step(y, v, touchdown_angle, vy, method, stiffness_update=stiffness_update)
            k_up = walker.k if stiffness_update is None else stiffness_update
            inputs = StepInputs(touchdown_angle, k_up).vector()
            _, Jm = _maps.return_map_jacobian(method)(
                [y, v, vy], walker.parameters.vector(), inputs
            )
            Jm = np.array(Jm)
            A, B = Jm[:, :3], Jm[:, 3:5]
    except InvalidParameterError as err:
        return _failed(str(err))
    if not res.ok or res.vlo_next is None:
        return _failed(f"{res.status}: {res.reason}")
    n = res.vlo_next
    return VLOValue(True, "", np.array([n.y, n.dx, n.dy]), A, B)


def is_lossless(walker: BSLIP, stiffness_update: float | None = None) -> bool:
    """No damping and no stiffness update (or one to ``k``): ``E_v`` is conserved."""
    return walker.b == 0 and (stiffness_update is None or stiffness_update == walker.k)


def speed_at(walker: BSLIP, energy: float, height: float, vertical_speed: float) -> float:
    """Forward VLO speed [m/s] at ``energy`` [J] (E_v, Shahbazi 2017 s.6.2); NaN if none."""
    m = walker.m
    kinetic = energy - vlo_energy(height, 0.0, 0.0, m, walker.k, walker.l0, walker.g)
    sq = 2 * kinetic / m - vertical_speed**2
    return math.sqrt(sq) if sq > 0 else math.nan


def reduced_jacobian(walker: BSLIP, vlo: VLO, A: np.ndarray) -> np.ndarray:
    """``Df`` (2 x 2) of the fixed-energy map ``(y, dy) -> (y', dy')`` from ``A`` (3 x 3)."""
    y, v, vy = (float(c) for c in vlo)
    dv = np.array([(walker.k * (walker.l0 - y) - walker.m * walker.g) / (walker.m * v), -vy / v])
    rows = [0, 2]
    return A[np.ix_(rows, rows)] + np.outer(A[rows, 1], dv)


@dataclass
class WalkingGait:
    """A periodic VLO of the walker and its Floquet multipliers (SI units, angles in rad).

    ``status`` ``"ok"`` (``|F(x) - x| < FIXED_TOL``), ``"not_converged"`` or ``"failed"``
    with ``reason``; ``vlo`` = (height, speed, vertical speed); ``inputs`` the touchdown
    angle and stiffness update (None: none); ``A`` = dF/dx and ``eigenvalues`` its three
    eigenvalues; ``reduced``: the lossless fixed-energy map was used, and
    ``multipliers`` holds its two (non-trivial) multipliers, else the three of ``A``;
    ``energy`` E_v [J].
    """

    status: str
    reason: str
    method: str
    vlo: tuple[float, float, float]
    inputs: dict[str, float | None]
    residual: float = math.inf
    iterations: int = 0
    reduced: bool = False
    energy: float = math.nan
    A: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    multipliers: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A) if np.all(np.isfinite(self.A)) else np.full(3, np.nan)

    @property
    def stable(self) -> bool:
        """Every (non-trivial) multiplier strictly inside the unit circle; False unless ok."""
        return self.ok and bool(np.all(np.abs(self.multipliers) < 1 - UNIT_MARGIN))


def _gait(
    walker: BSLIP,
    method: str,
    x: np.ndarray,
    theta: float,
    k_up: float | None,
    reduced: bool,
    energy: float,
    iterations: int,
    status: str = "",
    reason: str = "",
) -> WalkingGait:
    """The gait at ``x`` with its multipliers (status from the residual unless given)."""
    inputs: dict[str, float | None] = {"touchdown_angle": theta, "stiffness_update": k_up}
    vlo = (float(x[0]), float(x[1]), float(x[2]))
    if status:
        return WalkingGait(status, reason, method, vlo, inputs, iterations=iterations,
                           reduced=reduced, energy=energy)  # fmt: skip
    val = vlo_map(walker, x, theta, k_up, method)
    if not val.ok:
        return WalkingGait("failed", val.reason, method, vlo, inputs, iterations=iterations,
                           reduced=reduced, energy=energy)  # fmt: skip
    resid = float(np.max(np.abs(val.next - x)))
    mult = np.linalg.eigvals(reduced_jacobian(walker, x, val.A) if reduced else val.A)
    status = "ok" if resid < FIXED_TOL else "not_converged"
    reason = "" if status == "ok" else f"|F(x) - x| = {resid:.3g}"
    return WalkingGait(status, reason, method, vlo, inputs, resid, iterations, reduced,
                       energy, val.A, mult)  # fmt: skip


def _newton(
    residual_jac, z0: np.ndarray, tol: float, max_iter: int
) -> tuple[np.ndarray | None, int, str]:
    """Newton with step halving on a failed step: ``(z, iterations, reason)``.

    ``residual_jac(z)`` is ``(G, dG/dz)`` or the reason (a str) why ``z`` has no step.
    """
    z = np.array(z0, dtype=float)
    ev = residual_jac(z)
    if isinstance(ev, str):
        return None, 0, f"the start does not complete a step ({ev})"
    for it in range(1, max_iter + 1):
        G, J = ev
        try:
            dz = np.linalg.solve(J, -G)
        except np.linalg.LinAlgError:
            return None, it, "singular Jacobian (I - DF)"
        lam = 1.0
        while True:
            ev_new = residual_jac(z + lam * dz)
            if not isinstance(ev_new, str) or lam < 1e-3:
                break
            lam *= 0.5
        if isinstance(ev_new, str):
            return None, it, f"every Newton step leaves the walking domain ({ev_new})"
        z, ev = z + lam * dz, ev_new
        if np.max(np.abs(lam * dz)) < tol and np.max(np.abs(ev[0])) < 1e2 * tol:
            return z, it, ""
    return z, max_iter, f"Newton did not converge in {max_iter} iterations"


def _triple(guess: VLO) -> tuple[float, float, float]:
    try:
        y, v, vy = (float(c) for c in guess)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            "guess", guess, "a VLO (height [m], speed [m/s], vertical speed [m/s])"
        ) from None
    return y, v, vy


def _check_method(walker: BSLIP, method: str) -> str:
    return str(check_choice("method", method, walker.METHODS))


def _check_vlo(walker: BSLIP, y: float, v: float, vy: float) -> tuple[float, float, float]:
    """A start VLO checked as :meth:`slipoc.BSLIP.step` checks it."""
    return (
        check_real("vlo_height", y, walker.collapse_length, walker.l0, low_open=True),
        check_bounded("vlo_speed", v, 0.0, low_open=True),
        check_bounded("vlo_vertical_speed", vy),
    )


def walking_fixed_point(
    walker: BSLIP,
    touchdown_angle: float,
    guess: VLO,
    *,
    stiffness_update: float | None = None,
    energy: float | None = None,
    method: str = "exact",
    tol: float = 1e-12,
    max_iter: int = 30,
) -> WalkingGait:
    """The periodic VLO near ``guess`` = (height, speed, vertical speed) for fixed inputs.

    Lossless walker (:func:`is_lossless`): Newton on the fixed-energy map
    ``f(y, dy) = (y, dy)`` at ``energy`` E_v [J] (default: the guess's), multipliers
    the eigenvalues of ``Df``. Otherwise Newton on ``F(x) = x`` in 3-D. A guess above
    ``l0`` or not in the step's domain, an unknown method or a non-walker raise
    :class:`~slipoc.InvalidParameterError`; no gait found is a ``"failed"`` or
    ``"not_converged"`` result with its reason.
    """
    walker = check_walker(walker)
    method = _check_method(walker, method)
    theta = walker.step_inputs(touchdown_angle, stiffness_update).touchdown_angle
    y0, v0, vy0 = _check_vlo(walker, *_triple(guess))
    reduced = is_lossless(walker, stiffness_update)
    if reduced:
        E = walker.vlo_energy(y0, v0, vy0) if energy is None else float(energy)
        E = check_real("energy", E, 0.0, low_open=True)

        def x_of(z: np.ndarray) -> np.ndarray:
            return np.array([z[0], speed_at(walker, E, z[0], z[1]), z[1]])

        def rj(z: np.ndarray):
            x = x_of(z)
            if not np.all(np.isfinite(x)):
                return f"no forward speed at E_v = {E:g} J"
            val = vlo_map(walker, x, theta, stiffness_update, method)
            if not val.ok:
                return val.reason
            return val.next[[0, 2]] - z, reduced_jacobian(walker, x, val.A) - np.eye(2)

        z, it, why = _newton(rj, np.array([y0, vy0]), tol, max_iter)
        x = None if z is None else x_of(z)
    else:
        E = walker.vlo_energy(y0, v0, vy0)

        def rj(z: np.ndarray):
            val = vlo_map(walker, z, theta, stiffness_update, method)
            return val.reason if not val.ok else (val.next - z, val.A - np.eye(3))

        x, it, why = _newton(rj, np.array([y0, v0, vy0]), tol, max_iter)
    if x is None:
        return _gait(walker, method, np.array([y0, v0, vy0]), theta, stiffness_update,
                     reduced, E, it, "failed", why)  # fmt: skip
    gait = _gait(walker, method, x, theta, stiffness_update, reduced, E, it)
    if not reduced:
        gait.energy = walker.vlo_energy(*gait.vlo)
    if why and gait.ok:
        gait.status, gait.reason = "not_converged", why
    return gait


def walking_periodic_gait(
    walker: BSLIP,
    vlo_height: float,
    vlo_speed: float,
    *,
    method: str = "exact",
    touchdown_angle: float | None = None,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> WalkingGait:
    """The touchdown angle that makes the VLO (``vlo_height`` [m], ``vlo_speed`` [m/s])
    periodic on the *lossless* walker, with the gait's multipliers.

    Unknowns ``(theta, dy)``: Newton on ``(y', dy') = (y, dy)`` at the VLO's height
    and speed (``dx' = dx`` then follows from the conserved energy), started from
    ``touchdown_angle`` or the symmetric step's :meth:`slipoc.BSLIP.neutral_angle`
    (where ``dy = 0``, exact for ``"exact"``; the UM and PB maps are not exactly
    symmetric and land on a small ``dy``). A walker with damping raises
    :class:`~slipoc.InvalidParameterError` (use :func:`walking_fixed_point` with a
    stiffness update); no gait is a ``"failed"`` result with its reason.

    >>> import slipoc
    >>> g = walking_periodic_gait(slipoc.BSLIP(80.0, 16500.0, 1.0), 0.99, 1.2)
    >>> round(g.inputs["touchdown_angle"], 4), g.stable, round(float(abs(g.multipliers[0])), 3)
    (0.3706, True, 0.883)
    """
    walker = check_walker(walker)
    method = _check_method(walker, method)
    y, v, _ = _check_vlo(walker, vlo_height, vlo_speed, 0.0)
    if not is_lossless(walker):
        raise InvalidParameterError(
            "walker", walker, "lossless (b = 0) for a periodic target VLO (damping loses energy)"
        )
    inputs: dict[str, float | None] = {"touchdown_angle": math.nan, "stiffness_update": None}
    E = walker.vlo_energy(y, v)
    if touchdown_angle is None:
        theta0 = walker.neutral_angle(y, v)
        if not math.isfinite(theta0):
            return WalkingGait("failed", f"no symmetric step from the VLO ({y:g} m, {v:g} m/s)",
                               method, (y, v, 0.0), inputs, reduced=True, energy=E)  # fmt: skip
    else:
        theta0 = walker.step_inputs(touchdown_angle).touchdown_angle

    def rj(z: np.ndarray):
        th, vy = float(z[0]), float(z[1])
        if not 0 < th < math.pi / 2:
            return f"touchdown angle {th:g} rad outside (0, pi/2)"
        val = vlo_map(walker, (y, v, vy), th, None, method)
        if not val.ok:
            return val.reason
        G = val.next[[0, 2]] - np.array([y, vy])
        J = np.column_stack([val.B[[0, 2], 0], val.A[[0, 2], 2] - np.array([0.0, 1.0])])
        return G, J

    z, it, why = _newton(rj, np.array([theta0, 0.0]), tol, max_iter)
    if z is None:
        return WalkingGait("failed", why, method, (y, v, 0.0), inputs, iterations=it,
                           reduced=True, energy=E)  # fmt: skip
    x = np.array([y, v, z[1]])
    gait = _gait(walker, method, x, float(z[0]), None, True, walker.vlo_energy(*x), it)
    if why and gait.ok:
        gait.status, gait.reason = "not_converged", why
    return gait


class _WalkingProblem:
    """``(G, J, multipliers)`` of the branch ``G(x, theta) = F(x; theta) - x`` in scaled
    variables (:func:`slipoc.analysis.continuation`'s corrector reads ``evaluate`` and
    ``reason``): heights by ``l0``, speeds by ``sqrt(g l0)``, the angle by 0.1 rad."""

    def __init__(self, walker: BSLIP, start: WalkingGait) -> None:
        self.walker, self.start, self.reduced = walker, start, start.reduced
        u = math.sqrt(walker.g * walker.l0)
        self.S = np.array([walker.l0, u, 0.1] if self.reduced else [walker.l0, u, u, 0.1])
        self.n = len(self.S) - 1
        self.rows = [0, 2] if self.reduced else [0, 1, 2]
        self.evaluations = 0
        self.reason = ""

    def vlo(self, z: np.ndarray) -> np.ndarray:
        zp = z * self.S
        if self.reduced:
            return np.array([zp[0], speed_at(self.walker, self.start.energy, *zp[:2]), zp[1]])
        return zp[:3]

    def evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        self.evaluations += 1
        x, theta = self.vlo(z), float(z[-1] * self.S[-1])
        if not np.all(np.isfinite(x)):
            self.reason = f"no forward speed at E_v = {self.start.energy:g} J"
            return None
        if not 0 < theta < math.pi / 2:
            self.reason = f"touchdown angle {theta:g} rad outside (0, pi/2)"
            return None
        val = vlo_map(self.walker, x, theta, self.start.inputs["stiffness_update"],
                      self.start.method)  # fmt: skip
        if not val.ok:
            self.reason = val.reason
            return None
        D = reduced_jacobian(self.walker, x, val.A) if self.reduced else val.A
        G = val.next[self.rows] - x[self.rows]
        J = np.hstack([D - np.eye(self.n), val.B[self.rows, :1]])
        Ss = self.S[: self.n]
        return G / Ss, J * self.S[None, :] / Ss[:, None], np.linalg.eigvals(D)


def walking_branch(
    walker: BSLIP,
    start: WalkingGait,
    *,
    bounds: tuple[float, float] = (0.0, math.pi / 2),
    direction: int = 1,
    step: float = 0.05,
    min_step: float = 1e-4,
    max_step: float = 0.3,
    max_points: int = 60,
    tol: float = 1e-10,
) -> Branch:
    """The family of periodic walks through ``start`` along the touchdown angle [rad].

    Pseudo-arclength continuation (Keller's predictor-corrector, the corrector of
    :func:`slipoc.analysis.continue_branch`) of ``G(x, theta) = F(x; theta) - x = 0``:
    for a lossless walker ``x = (y, dy)`` on the fixed-energy map at ``start.energy``,
    else the VLO ``(y, dx, dy)`` with the stiffness update held. ``step``,
    ``min_step``, ``max_step`` are scaled arclengths (0.1 rad of angle, ``l0`` of
    height, ``sqrt(g l0)`` of speed); ``direction`` +1 or -1 the angle's initial
    direction. Returns a :class:`~slipoc.analysis.Branch` with ``parameter``
    ``"touchdown_angle"``, ``apex`` the VLOs (y, dx, dy), ``multipliers`` the
    non-trivial ones, ``stable``, ``folds`` and ``stability_changes``.
    """
    walker = check_walker(walker)
    if not isinstance(start, WalkingGait) or not start.ok:
        raise InvalidParameterError("start", getattr(start, "status", start),
                                    "a converged WalkingGait ('ok')")  # fmt: skip
    if direction not in (1, -1) or isinstance(direction, bool):
        raise InvalidParameterError("direction", direction, "1 or -1")
    step = check_real("step", step, 0.0, low_open=True)
    min_step = check_real("min_step", min_step, 0.0, step, low_open=True)
    max_step = check_real("max_step", max_step, step)
    lo, hi = (check_real("bounds", b, 0.0, math.pi / 2) for b in bounds)
    theta0 = float(start.inputs["touchdown_angle"] or math.nan)
    if not lo <= theta0 <= hi:
        raise InvalidParameterError("bounds", bounds, f"an interval containing {theta0}")
    prob = _WalkingProblem(walker, start)
    x0 = np.array(start.vlo)
    z = np.array([*(x0[prob.rows]), theta0]) / prob.S
    first = prob.evaluate(z)
    if first is None:
        raise InvalidParameterError("start", start.vlo, f"a completed step ({prob.reason})")
    zs, ts, ms, iters, status, reason = march(
        prob, z, first[1], first[2], bounds, "touchdown_angle", direction, step, min_step,
        max_step, max_points, tol,
    )  # fmt: skip
    vlos = np.array([prob.vlo(zz) for zz in zs])
    thetas = np.array([zz[-1] * prob.S[-1] for zz in zs])
    return Branch("touchdown_angle", start.method, start.reduced, start.energy, thetas, vlos,
                  np.array(ms), np.array(ts), status, reason, iters, prob.evaluations)  # fmt: skip


__all__ = [
    "VLOValue",
    "WalkingGait",
    "check_walker",
    "is_lossless",
    "reduced_jacobian",
    "speed_at",
    "vlo_map",
    "walking_branch",
    "walking_fixed_point",
    "walking_periodic_gait",
]
