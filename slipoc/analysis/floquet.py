"""Fixed points of the apex return map and their Floquet multipliers.

A periodic running gait is an apex ``x*`` with ``F(x*; q) = x*``; its Floquet
multipliers are the eigenvalues of ``A = dF/dx`` at ``x*`` (the Poincare map's
linearisation: the gait is asymptotically stable when all lie inside the unit
circle).

A lossless leg (``b = 0`` and ``k_d = k``) conserves the system energy
``E = m g y + m v^2 / 2``: its fixed points are not isolated (a curve of them,
one per energy), ``I - A`` is singular and one multiplier is exactly 1 (the
energy gradient is a left eigenvector of ``A`` with eigenvalue 1). The map is
then reduced to the apex height at fixed energy, Seyfarth 2002's
one-dimensional stride-to-stride map ``y_{i+1} = f(y_i)``, with
``v(y) = sqrt(2 (E - m g y) / m)``; its derivative

    f'(y) = A_yy + A_yv dv/dy,   dv/dy = -g / v,

is the non-trivial multiplier (the other eigenvalue of ``A``). With damping
and the stiffness switch at bottom (Ankarali 2010's energy input) the fixed
points are isolated and both eigenvalues of the 2-D map count.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from ..errors import InvalidParameterError
from ..models.running import level_speed
from ..periodic import PeriodicGait
from ..periodic import fixed_point as _newton_fixed_point
from ..slip import SLIP
from ..validation import check_real
from .returnmap import MapValue, ReturnMap

#: A multiplier counts as on the unit circle within this margin (the trivial 1 of a lossless leg).
UNIT_MARGIN = 1e-9
#: Largest |F(x) - x| [m, m/s] a fixed point may have to be reported ``"ok"``.
FIXED_TOL = 1e-8

#: Parameter changes for one evaluation (:meth:`ReturnMap.values`; None: k_d tied to k).
Changes = Mapping[str, float | None]
#: An apex ``(height, speed)``.
Apex = Sequence[float] | npt.NDArray[np.float64]


@dataclass
class FixedPoint(PeriodicGait):
    """A periodic apex and its Floquet multipliers (SI units).

    A :class:`slipoc.periodic.PeriodicGait` (``status`` ``"ok"``,
    ``"not_converged"`` or ``"failed"`` with ``reason``; ``apex`` = (height,
    speed); ``A`` = dF/dx; ``eigenvalues`` its two eigenvalues) with
    ``parameters``, the values of :data:`slipoc.analysis.PARAMETERS`;
    ``reduced``, the lossless fixed-energy map was used (``multipliers`` then
    holds its single non-trivial multiplier); ``energy`` the system energy [J].
    """

    parameters: dict[str, float | None] = field(default_factory=dict)
    reduced: bool = False
    energy: float = math.nan
    multipliers: np.ndarray = field(default_factory=lambda: np.full(1, np.nan))

    @property
    def stable(self) -> bool:
        """Every (non-trivial) multiplier strictly inside the unit circle; False unless ok."""
        return self.ok and bool(np.all(np.abs(self.multipliers) < 1 - UNIT_MARGIN))


def _point(
    status: str,
    reason: str,
    rm: ReturnMap,
    x: Apex,
    values: dict[str, Any],
    reduced: bool,
    energy: float,
    resid: float = np.inf,
    A: np.ndarray | None = None,
    mult: np.ndarray | None = None,
) -> FixedPoint:
    kd = values["decompression_stiffness"]
    inputs = {
        "touchdown_angle": values["touchdown_angle"],
        "decompression_stiffness": values["k"] if kd is None else kd,
    }
    return FixedPoint(
        status, reason, rm.method, (float(x[0]), float(x[1])), inputs, resid, 0,
        np.full((2, 2), np.nan) if A is None else A, np.full((2, 2), np.nan),
        parameters=values, reduced=reduced, energy=energy,
        multipliers=np.full(1, np.nan) if mult is None else mult,
    )  # fmt: skip


def no_gait(rm: ReturnMap, status: str, reason: str, apex: Apex, energy: float) -> FixedPoint:
    """A :class:`FixedPoint` that records why there is none (``status`` is not ``"ok"``)."""
    if status == "ok":
        raise InvalidParameterError("status", status, "a failure status, not 'ok'")
    return _point(status, reason, rm, apex, rm.values(), is_lossless(rm), energy)


def is_lossless(rm: ReturnMap, changes: Changes | None = None) -> bool:
    """No damping and no stiffness switch: the system energy is conserved."""
    v = rm.values(changes)
    kd = v["decompression_stiffness"]
    return v["b"] == 0 and (kd is None or kd == v["k"])


def speed_at(rm: ReturnMap, energy: float, height: float) -> float:
    """Apex speed [m/s] of an apex at ``height`` [m] with system energy ``energy`` [J]."""
    return level_speed(energy, height, rm.leg.m, rm.leg.g)


@overload
def reduced_derivative(
    rm: ReturnMap, x: Apex, A: np.ndarray, P: np.ndarray
) -> tuple[float, np.ndarray]: ...
@overload
def reduced_derivative(
    rm: ReturnMap, x: Apex, A: np.ndarray, P: None = None
) -> tuple[float, None]: ...
def reduced_derivative(
    rm: ReturnMap, x: Apex, A: np.ndarray, P: np.ndarray | None = None
) -> tuple[float, np.ndarray | None]:
    """``(df/dy, df/dq)`` of the fixed-energy height map from the 2-D Jacobians."""
    dv_dy = -rm.leg.g / x[1]
    d_dy = A[0, 0] + A[0, 1] * dv_dy
    return d_dy, (None if P is None else P[0])


def _result(
    rm: ReturnMap,
    val: MapValue,
    x: np.ndarray,
    changes: Changes | None,
    reduced: bool,
    energy: float,
) -> FixedPoint:
    values = rm.values(changes)
    if not val.ok:
        return _point("failed", val.reason, rm, x, values, reduced, energy)
    resid = float(np.max(np.abs(val.next - x)))
    if reduced:
        mult = np.array([reduced_derivative(rm, x, val.A)[0]])
    else:
        mult = np.linalg.eigvals(val.A)
    status = "ok" if resid < FIXED_TOL else "not_converged"
    reason = "" if status == "ok" else f"|F(x) - x| = {resid:.3g}"
    return _point(status, reason, rm, x, values, reduced, energy, resid, val.A, mult)


def height_window(
    rm: ReturnMap, energy: float, changes: Changes | None = None
) -> tuple[float, float]:
    """Apex heights [m] that can start a stride at ``energy``: above touchdown, with speed > 0."""
    leg, th = rm.leg, rm.values(changes)["touchdown_angle"]
    low = leg.l0 * math.cos(th)
    high = energy / (leg.m * leg.g)
    return low, high


def fixed_points_at_energy(
    rm: ReturnMap, energy: float, changes: Changes | None = None, *, n_scan: int = 40
) -> list[FixedPoint]:
    """Every fixed point of the lossless fixed-energy height map that a scan brackets.

    ``f(y) - y`` is sampled at ``n_scan`` heights of :func:`height_window`
    (quadratically clustered towards the touchdown height, plus geometric
    offsets from it down to 1e-7 of the window);
    each sign change between completed strides is refined by Brent's method
    and differentiated there. Sorted by height; empty when no gait exists.
    """
    if not is_lossless(rm, changes):
        raise InvalidParameterError(
            "model", rm.values(changes), "lossless (b = 0, no stiffness switch) for the energy map"
        )
    energy = check_real("energy", energy, 0.0, low_open=True)
    low, high = height_window(rm, energy, changes)
    if not high > low:
        return []
    # Clustered at the low end: the stable gaits of Seyfarth 2002 fly little, their
    # apex just above the touchdown height (a uniform scan misses the root there).
    # At high energies the stable gait's apex sits within 1e-3 of the window's width above
    # the touchdown height: geometric offsets there bracket it too.
    s = np.concatenate([np.logspace(-7, -3, 9), np.linspace(0.0, 1.0, n_scan + 2)[1:-1] ** 2])
    ys = low + (high - low) * np.unique(s)

    def g(y: float) -> float:
        v = speed_at(rm, energy, y)
        val = rm.next_apex((y, v), changes)
        return val.next[0] - y if val.ok else math.nan

    gs = np.array([g(y) for y in ys])
    found = []
    for i in range(len(ys) - 1):
        if np.isfinite(gs[i]) and np.isfinite(gs[i + 1]) and gs[i] * gs[i + 1] <= 0:
            y = ys[i] if gs[i] == 0 else brentq(g, ys[i], ys[i + 1], xtol=1e-14, rtol=1e-14)
            found.append(reduced_fixed_point(rm, energy, y, changes))
    return found


def reduced_fixed_point(
    rm: ReturnMap, energy: float, height: float, changes: Changes | None = None
) -> FixedPoint:
    """The fixed-energy map's fixed point at ``height`` (a root finder's), with its multiplier."""
    x = np.array([height, speed_at(rm, energy, height)])
    return _result(rm, rm(x, changes), x, changes, True, energy)


def fixed_point(rm: ReturnMap, guess: Apex, changes: Changes | None = None) -> FixedPoint:
    """The isolated fixed point of the 2-D map near ``guess`` = (height, speed).

    Newton's method of :func:`slipoc.periodic.fixed_point` on the leg with the
    parameter values, then the multipliers from :class:`ReturnMap`'s Jacobian
    (finite differences at rtol 1e-13 on ``"exact"``).
    """
    v = rm.values(changes)
    try:
        leg = rm.leg.replace(k=v["k"], b=v["b"])
    except InvalidParameterError as err:
        return _point("failed", str(err), rm, guess, v, False, math.nan)
    kd = v["k"] if v["decompression_stiffness"] is None else v["decompression_stiffness"]
    gait = _newton_fixed_point(leg, v["touchdown_angle"], kd, guess, rm.method, tol=1e-11)
    if gait.status == "failed":
        return _point("failed", gait.reason, rm, guess, v, False, math.nan)
    x = np.array(gait.apex)
    energy = leg.energy(x[0], x[1]) if x[0] > 0 and x[1] >= 0 else math.nan
    return _result(rm, rm(x, changes), x, changes, False, energy)


def periodic_gait(
    leg: SLIP, apex_height: float, apex_speed: float, method: str = "exact", **kwargs: Any
) -> tuple[ReturnMap, FixedPoint]:
    """The inputs that make the apex ``(apex_height, apex_speed)`` periodic, as a family's start.

    :meth:`slipoc.SLIP.periodic_gait` solves for the touchdown angle (and,
    with damping, the decompression stiffness that restores the lost energy,
    Ankarali 2010 s.5.2); ``kwargs`` go to it. Returns the :class:`ReturnMap`
    with those inputs and the fixed point with its multipliers (reduced to the
    fixed-energy map for a lossless leg). A search that fails gives a
    ``"failed"`` fixed point with the search's reason.
    """
    gait = leg.periodic_gait(apex_height, apex_speed, method, **kwargs)
    kd = gait.inputs["decompression_stiffness"]
    rm = ReturnMap(
        leg,
        method,
        touchdown_angle=gait.inputs["touchdown_angle"],
        decompression_stiffness=None if kd == leg.k else kd,
    )
    x = np.array(gait.apex, dtype=float)
    reduced = is_lossless(rm)
    energy = leg.energy(x[0], x[1])
    if not gait.ok:
        return rm, _point("failed", gait.reason, rm, x, rm.values(), reduced, energy)
    return rm, _result(rm, rm(x), x, None, reduced, energy)


__all__ = [
    "FixedPoint",
    "no_gait",
    "periodic_gait",
    "fixed_point",
    "fixed_points_at_energy",
    "reduced_fixed_point",
    "is_lossless",
    "speed_at",
    "height_window",
]
