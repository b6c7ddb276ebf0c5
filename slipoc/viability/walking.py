"""The state-action transition map of the walking B-SLIP at the VLO, and its viability kernel.

Heim and Sproewitz 2019's formulation (sheim/vibly, :mod:`.transition`) for the
bipedal SLIP of Shahbazi 2017: the section is the VLO (vertical leg
orientation: the mass above the stance foot), the state the VLO height ``y``
[m], forward speed ``dx`` and vertical speed ``dy`` [m/s], the action the
touchdown angle of the swing leg [rad from the vertical] (Shahbazi 2017's
alpha is ``pi/2 - theta``). One step (:meth:`slipoc.BSLIP.step`) goes from a VLO
to the next.

Unlike the running apex, the VLO has a vertical speed (the next VLO of a
step from ``dy = 0`` generally has ``dy != 0``), so the state has three
coordinates. For a lossless walker the VLO energy ``E_v = m (dx^2 + dy^2)/2 +
k (l0 - y)^2/2 + m g y`` (Shahbazi 2017 s.6.2) is conserved, and, as vibly
reduces the running state to the apex height, the state reduces to ``(y,
dy)`` on one energy level: ``dx = sqrt(2 (E_v - k (l0 - y)^2/2 - m g y)/m -
dy^2)`` (walking forward, ``dx > 0``). A damped walker keeps the full grid
``(y, dx, dy)``. The kernel itself is :func:`.transition.viability_kernel`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..bslip import BSLIP
from ..errors import InvalidParameterError
from ..sim.sweep import read_case
from .transition import PairGrid, _axis, cell_index, check_grid, run_pairs

#: Case keys of :func:`walking_transition_row` (the walker, one VLO and one action).
CASE_KEYS = (
    "m",
    "k",
    "l0",
    "b",
    "g",
    "vlo_height",
    "vlo_speed",
    "vlo_vertical_speed",
    "touchdown_angle",
)
_NEXT = ("next_height", "next_speed", "next_vertical_speed")


@functools.lru_cache(maxsize=16)
def _walker(m: float, k: float, l0: float, b: float, g: float) -> BSLIP:
    # One facade per parameter set and process: a sweep's rows share their walker.
    return BSLIP(m, k, l0, b, g)


def walking_transition_row(case: Mapping[str, float], method: str = "exact") -> dict:
    """One step of :class:`slipoc.BSLIP` from a grid VLO with a grid touchdown angle, as a row.

    ``case`` holds :data:`CASE_KEYS` (SI units); ``method`` is ``"exact"`` or
    one of Shahbazi 2017's maps (``"um"``, ``"pb"``). The row: ``status`` and
    the next VLO ``next_height`` [m], ``next_speed``, ``next_vertical_speed``
    [m/s] (NaN unless the step is ``"ok"``).
    """
    c = read_case(case, CASE_KEYS)
    w = _walker(c["m"], c["k"], c["l0"], c["b"], c["g"])
    s = w.step(
        c["vlo_height"], c["vlo_speed"], c["touchdown_angle"], c["vlo_vertical_speed"], method
    )
    v = s.vlo_next if s.status == "ok" else None
    return {
        "status": s.status,
        "next_height": v.y if v is not None else math.nan,
        "next_speed": v.dx if v is not None else math.nan,
        "next_vertical_speed": v.dy if v is not None else math.nan,
    }


@dataclass(frozen=True)
class WalkingTransitionMap(PairGrid):
    """``Q_map`` and ``Q_F`` of the walking B-SLIP on a VLO-state x touchdown-angle grid.

    Attributes
    ----------
    heights, vertical_speeds : ndarray
        VLO heights [m] and vertical speeds [m/s] of the state grid.
    speeds : ndarray or None
        VLO forward speeds [m/s]; None with the fixed-energy reduction
        (``energy`` [J] set), where the state is ``(height, vertical_speed)``.
    angles : ndarray
        Touchdown angles [rad from the vertical] (the actions).
    status : ndarray of str, shape ``state_shape + (n_actions,)``
        Each step's status (``"infeasible_state"`` where the energy level holds
        no VLO with ``dx > 0``).
    next_state : ndarray, shape ``state_shape + (n_actions, 3)``
        The next VLO ``(y, dx, dy)``; NaN where the step failed.
    next_index : ndarray of int, shape ``state_shape + (n_actions,)``
        Flat index of the next VLO's grid cell; -1 after a failure or off the grid.
    method : str
        ``"exact"`` or the map that computed it.
    state_speeds : ndarray, shape ``state_shape``
        The forward speed of each grid state (the reduction's, or its axis value).

    The state grid's axes, in order: ``(heights, vertical_speeds)`` reduced,
    ``(heights, speeds, vertical_speeds)`` otherwise.
    """

    heights: np.ndarray
    vertical_speeds: np.ndarray
    speeds: np.ndarray | None
    angles: np.ndarray
    energy: float | None
    status: np.ndarray
    next_state: np.ndarray
    next_index: np.ndarray
    method: str
    state_speeds: np.ndarray

    def state(self, flat: int) -> tuple[float, float, float]:
        """The VLO ``(y [m], dx [m/s], dy [m/s])`` of the grid cell with flat index ``flat``."""
        idx = np.unravel_index(flat, self.state_shape)
        dy = self.vertical_speeds[idx[-1]]
        return float(self.heights[idx[0]]), float(self.state_speeds[idx]), float(dy)


def walking_transition_map(
    walker: BSLIP,
    heights: Any,
    angles: Any,
    *,
    vertical_speeds: Any,
    speeds: Any = None,
    energy: float | None = None,
    method: str = "exact",
    **sweep_options: Any,
) -> WalkingTransitionMap:
    """Compute ``Q_map`` and ``Q_F`` of the walking B-SLIP on ``VLO states x angles``.

    ``heights`` [m] in (0, l0], ``vertical_speeds`` [m/s] and ``angles`` [rad]
    in (0, pi/2): increasing axes. Give either ``energy`` [J] (the reduction
    to ``(y, dy)`` on that VLO energy level; lossless walkers only) or
    ``speeds`` [m/s] > 0 (the full state). The other keywords (``out``,
    ``workers``, ``scheduler``, ``chunk_size`` (default 500), ``progress``
    (default off), ``force``) go to :func:`slipoc.sim.sweep.sweep`.

    Examples
    --------
    >>> import numpy as np, slipoc
    >>> from slipoc.viability import viability_kernel
    >>> w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    >>> tm = walking_transition_map(w, np.linspace(0.94, 1.0, 4), np.linspace(0.2, 0.35, 4),
    ...                             vertical_speeds=[-0.2, 0.0, 0.2],
    ...                             energy=w.vlo_energy(0.98, 1.0), workers=1)
    >>> tm.state_shape, int(tm.non_failing.sum()), int(viability_kernel(tm).states.sum())
    ((4, 3), 10, 6)
    """
    if not isinstance(walker, BSLIP):
        raise InvalidParameterError("walker", walker, "a slipoc.BSLIP")
    p = check_grid(walker, method, BSLIP.METHODS, speeds, energy, "VLO", "walker")
    ys = _axis("heights", heights)
    if ys[0] <= 0 or ys[-1] > p["l0"]:
        # A VLO height is the stance leg's length: within (0, l0].
        raise InvalidParameterError("heights", heights, f"VLO heights in (0, l0 = {p['l0']:g}] m")
    dys = _axis("vertical_speeds", vertical_speeds)
    th = _axis("angles", angles)
    if th[0] <= 0 or th[-1] >= math.pi / 2:
        raise InvalidParameterError("angles", angles, "touchdown angles in (0, pi/2) rad")
    if energy is not None:
        vs = None
        yy, dd = np.meshgrid(ys, dys, indexing="ij")
        xx = np.vectorize(lambda y, dy: walker.level_speed(float(energy), y, dy))(yy, dd)
        axes = [ys, dys]
    else:
        vs = _axis("speeds", speeds)
        if vs[0] <= 0:
            raise InvalidParameterError("speeds", speeds, "VLO speeds > 0 (walking forward)")
        yy, xx, dd = np.meshgrid(ys, vs, dys, indexing="ij")
        axes = [ys, vs, dys]
    if not np.isfinite(xx).any():
        raise InvalidParameterError(
            "energy", energy, "an energy level that holds a forward VLO at some grid state"
        )
    shape = yy.shape
    status, nxt = run_pairs(
        functools.partial(walking_transition_row, method=method),
        p,
        {"vlo_height": yy.ravel(), "vlo_speed": xx.ravel(), "vlo_vertical_speed": dd.ravel()},
        th,
        _NEXT,
        sweep_options,
    )
    # The reduced state's coordinates of the next VLO are (y, dy); dx is implied.
    index = cell_index(axes, nxt if vs is not None else nxt[..., [0, 2]])
    index[status != "ok"] = -1
    n_a = len(th)
    return WalkingTransitionMap(
        ys,
        dys,
        vs,
        th,
        None if energy is None else float(energy),
        status.reshape(*shape, n_a),
        nxt.reshape(*shape, n_a, 3),
        index.reshape(*shape, n_a),
        method,
        xx,
    )


__all__ = [
    "CASE_KEYS",
    "WalkingTransitionMap",
    "walking_transition_map",
    "walking_transition_row",
]
