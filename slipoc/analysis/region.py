"""The self-stable region of the lossless running SLIP (Seyfarth 2002).

Seyfarth 2002 runs the lossless spring-mass model with a fixed angle of
attack ``alpha0`` (the leg's angle to the ground at touchdown, from the
horizontal: ``alpha0 = pi/2 - touchdown_angle`` in slipoc's convention) and
maps apex height to apex height at a fixed system energy; a gait is
self-stable where that one-dimensional map has a fixed point with
``|f'(y*)| < 1``. :func:`stable_region` evaluates this on a grid of
(angle of attack, stiffness) from the multipliers of :mod:`.floquet`;
:func:`brute_force_stable` checks a cell the slow way, by running perturbed
apexes for many strides on the exact model.

The default setting is the paper's human-sized runner (m = 80 kg,
l0 = 1 m, g = 9.81 m/s^2) at the energy of an apex 1 m high at 5 m/s
(:data:`SEYFARTH_ENERGY`), the reference run of the same group's later
studies; docs/analysis.md says which of the paper's figures this can be
compared with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidParameterError
from ..slip import SLIP
from ..validation import check_positive, check_real
from .floquet import FixedPoint, fixed_points_at_energy, height_window, speed_at
from .returnmap import ReturnMap

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Mass [kg], rest length [m], gravity [m/s^2] of Seyfarth 2002's runner.
SEYFARTH_MODEL = {"m": 80.0, "l0": 1.0, "g": 9.81}
#: System energy [J] of an apex 1 m high at 5 m/s for that runner: m g y + m v^2 / 2.
SEYFARTH_ENERGY = 80.0 * 9.81 * 1.0 + 0.5 * 80.0 * 5.0**2


def _touchdown_angle(angle_of_attack_deg: float) -> float:
    a = check_real("angle_of_attack", angle_of_attack_deg, 0.0, 90.0, low_open=True, high_open=True)
    return math.radians(90.0 - a)


def most_stable(points: Sequence[FixedPoint]) -> FixedPoint | None:
    """The converged fixed point with the smallest multiplier modulus (None if there is none)."""
    ok = [p for p in points if p.ok]
    return min(ok, key=lambda p: float(np.max(np.abs(p.multipliers)))) if ok else None


@dataclass
class StableRegion:
    """Multipliers on a grid: rows are stiffnesses, columns angles of attack.

    ``angle_of_attack`` [deg, from the horizontal]; ``stiffness`` [N/m];
    ``multiplier`` is the non-trivial multiplier of the most stable fixed
    point of each cell (NaN where there is none); ``n_fixed`` the number of
    fixed points found; ``height`` the most stable fixed point's apex height.
    """

    angle_of_attack: np.ndarray
    stiffness: np.ndarray
    energy: float
    method: str
    multiplier: np.ndarray
    n_fixed: np.ndarray
    height: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return np.abs(self.multiplier) < 1.0

    def plot(self) -> Figure:
        """Heat map of |multiplier| with the stability boundary |multiplier| = 1 (a Figure)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 5), layout="constrained")
        ax = fig.subplots()
        kk = self.stiffness / 1e3
        mesh = ax.pcolormesh(
            self.angle_of_attack, kk, np.clip(np.abs(self.multiplier), 0, 2),
            shading="nearest", cmap="viridis_r", vmin=0, vmax=2,
        )  # fmt: skip
        fig.colorbar(mesh, ax=ax, label="|multiplier| of the most stable gait (clipped at 2)")
        if len(self.angle_of_attack) > 1 and len(kk) > 1 and np.any(self.stable):
            ax.contour(
                self.angle_of_attack, kk, self.stable.astype(float), levels=[0.5], colors="w"
            )
        none = np.where(self.n_fixed == 0, 1.0, np.nan)
        ax.pcolormesh(
            self.angle_of_attack, kk, none, shading="nearest", cmap="Greys", vmin=0, vmax=2
        )
        ax.set_xlabel("angle of attack alpha0 [deg from the horizontal]")
        ax.set_ylabel("leg stiffness k [kN/m]")
        ax.set_title(
            f"self-stable region ({self.method}, E = {self.energy:.1f} J): white line "
            "|multiplier| = 1, grey no periodic gait",
            fontsize=9,
        )
        return fig


def stable_region(
    angles_of_attack: Sequence[float],
    stiffness: Sequence[float],
    *,
    energy: float = SEYFARTH_ENERGY,
    m: float = SEYFARTH_MODEL["m"],
    l0: float = SEYFARTH_MODEL["l0"],
    g: float = SEYFARTH_MODEL["g"],
    method: str = "exact",
    n_scan: int = 40,
) -> StableRegion:
    """The multipliers of the lossless SLIP on the grid ``stiffness x angles_of_attack``.

    ``angles_of_attack`` in degrees from the horizontal (Seyfarth 2002's
    alpha0), ``stiffness`` in N/m, ``energy`` the system energy [J].
    """
    angles = np.array([check_real("angle_of_attack", a, 0.0, 90.0) for a in angles_of_attack])
    ks = np.array([check_positive("stiffness", k) for k in stiffness])
    if angles.size == 0 or ks.size == 0:
        raise InvalidParameterError("grid", (angles.size, ks.size), "at least one angle and k")
    energy = check_positive("energy", energy)
    mult = np.full((ks.size, angles.size), np.nan)
    height = np.full_like(mult, np.nan)
    n_fixed = np.zeros(mult.shape, dtype=int)
    for i, k in enumerate(ks):
        leg = SLIP(m, k, l0, 0.0, g)
        for j, a in enumerate(angles):
            rm = ReturnMap(leg, method, touchdown_angle=_touchdown_angle(a))
            points = fixed_points_at_energy(rm, energy, n_scan=n_scan)
            n_fixed[i, j] = len(points)
            best = most_stable(points)
            if best is not None:
                mult[i, j] = best.multipliers[0]
                height[i, j] = best.apex[0]
    return StableRegion(angles, ks, energy, method, mult, n_fixed, height)


def brute_force_stable(
    angle_of_attack: float,
    stiffness: float,
    *,
    energy: float = SEYFARTH_ENERGY,
    m: float = SEYFARTH_MODEL["m"],
    l0: float = SEYFARTH_MODEL["l0"],
    g: float = SEYFARTH_MODEL["g"],
    starts: Sequence[float] | None = None,
    perturbation: float = 0.01,
    n_strides: int = 100,
    settle_tol: float = 1e-6,
) -> bool:
    """Does a perturbed apex run on, on the exact model, and settle to a periodic gait?

    From every start height (default: each fixed point of the exact map
    ``+- perturbation`` [m], or the middle of the height window when there is
    none) at the system energy ``energy``, ``n_strides`` exact strides are run
    with the fixed angle of attack. True when one of the runs completes them
    and its last two apex heights differ by less than ``settle_tol`` [m]: the
    survival criterion of Seyfarth 2002 plus convergence, so that a stable
    period-2 gait past a flip does not count as a stable fixed point.
    """
    leg = SLIP(m, check_positive("stiffness", stiffness), l0, 0.0, g)
    th = _touchdown_angle(angle_of_attack)
    rm = ReturnMap(leg, "exact", touchdown_angle=th)
    if starts is None:
        low, high = height_window(rm, energy)
        fps = fixed_points_at_energy(rm, energy)
        starts = [p.apex[0] + s * perturbation for p in fps for s in (-1, 1)] or [
            0.5 * (low + high)
        ]
        starts = [y for y in starts if low < y < high]
    for y0 in starts:
        y, v, prev = float(y0), speed_at(rm, energy, float(y0)), math.nan
        for _ in range(int(n_strides)):
            s = leg.stride(y, v, th)
            if not s.ok or s.apex is None:
                break
            prev, y, v = y, s.apex.y, s.apex.dx
        else:
            if abs(y - prev) < settle_tol:
                return True
    return False


__all__ = [
    "SEYFARTH_ENERGY",
    "SEYFARTH_MODEL",
    "StableRegion",
    "brute_force_stable",
    "most_stable",
    "stable_region",
]
