"""Regions of attraction: a closed loop run from every point of a grid of apex states.

The loop is the running SLIP with either a deadbeat controller on an apex
return map (:class:`slipoc.control.DeadbeatController`, Ankarali 2010 s.5.2;
the plant is always the exact model) or fixed inputs (one touchdown angle and
decompression stiffness every stride, on the exact model or a map). From each
grid apex it runs ``n_strides`` strides and applies a criterion:

``"target"``
    every stride completes and the last apex is within ``tolerance`` of the
    target, ``|y - y*| <= tol_y`` and ``|v - v*| <= tol_v``;
``"survive"``
    every stride completes (the gait does not fail for ``n_strides`` strides).

The grid runs through :func:`slipoc.sim.sweep.sweep` (local cores or a Dask
cluster, resumable), one case per grid apex.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import DeadbeatController
from ..errors import InvalidParameterError
from ..sim.sweep import grid, read_case
from ..slip import SLIP
from .transition import _axis, _leg, leg_case, run_grid

CRITERIA = ("target", "survive")
_KEYS = ("m", "k", "l0", "b", "g", "apex_height", "apex_speed")


@functools.lru_cache(maxsize=8)
def _controller(
    m: float, k: float, l0: float, b: float, g: float, method: str
) -> DeadbeatController:
    # One controller per process and parameter set: building it compiles its map.
    return DeadbeatController(_leg(m, k, l0, b, g), method)


def roa_row(
    case: Mapping[str, float],
    *,
    n_strides: int,
    controller: str = "",
    plant: str = "exact",
    touchdown_angle: float = math.nan,
    decompression_stiffness: float = math.nan,
    target: tuple[float, float] = (math.nan, math.nan),
) -> dict:
    """``n_strides`` strides of the closed loop from one grid apex, as a row.

    ``controller`` names the return map a deadbeat controller inverts
    (``"damped"``...) or is empty for fixed inputs (``touchdown_angle`` [rad],
    ``decompression_stiffness`` [N/m], NaN for k) on ``plant``. The row:
    ``status`` (the first failure's, or ``"ok"``), ``strides`` completed, the
    last apex ``final_height`` [m], ``final_speed`` [m/s], and ``error_height``,
    ``error_speed`` from ``target`` (NaN without one).
    """
    c = read_case(case, _KEYS)
    p = (c["m"], c["k"], c["l0"], c["b"], c["g"])
    if controller:
        run = (
            _controller(*p, controller)
            .run(n_strides, c["apex_height"], c["apex_speed"], target)
            .run
        )
    else:
        kd = None if math.isnan(decompression_stiffness) else decompression_stiffness
        u = {"touchdown_angle": touchdown_angle, "decompression_stiffness": kd}
        run = _leg(*p).simulate(
            n_strides, c["apex_height"], c["apex_speed"], lambda i, apex: u, method=plant
        )
    last = run.events[-1]
    return {
        "status": run.status,
        "strides": run.n_completed,
        "final_height": last.y,
        "final_speed": last.dx,
        "error_height": last.y - target[0],
        "error_speed": last.dx - target[1],
    }


@dataclass(frozen=True)
class RegionOfAttraction:
    """The grid, each run's outcome and the criterion's verdict.

    ``inside`` (shape ``(n_heights, n_speeds)``) marks the grid apexes that meet
    the criterion; ``columns`` holds the sweep's rows (``roa_row``) in grid
    order (heights slowest).
    """

    heights: np.ndarray
    speeds: np.ndarray
    inside: np.ndarray
    columns: dict
    criterion: str
    n_strides: int

    @property
    def fraction(self) -> float:
        """The share of grid apexes inside the region."""
        return float(self.inside.mean())


def region_of_attraction(
    leg: SLIP,
    heights: Any,
    speeds: Any,
    *,
    n_strides: int,
    criterion: str = "target",
    target: tuple[float, float] | None = None,
    tolerance: tuple[float, float] = (0.01, 0.01),
    controller: str | None = None,
    touchdown_angle: float | None = None,
    decompression_stiffness: float | None = None,
    plant: str = "exact",
    **sweep_options: Any,
) -> RegionOfAttraction:
    """Run the closed loop from every apex of ``heights x speeds`` and apply the criterion.

    Give ``controller`` (a map name: deadbeat control to ``target``) or
    ``touchdown_angle`` (fixed inputs on ``plant``). ``tolerance`` is
    ``(height [m], speed [m/s])``. The other keywords (``out``,
    ``workers``, ``scheduler``, ``chunk_size`` (default 50), ``progress``)
    go to :func:`slipoc.sim.sweep.sweep`.
    """
    if not isinstance(leg, SLIP):
        raise InvalidParameterError("leg", leg, "a slipoc.SLIP")
    if isinstance(n_strides, bool) or not isinstance(n_strides, int) or n_strides < 1:
        raise InvalidParameterError("n_strides", n_strides, "an integer >= 1")
    if criterion not in CRITERIA:
        raise InvalidParameterError("criterion", criterion, "one of " + ", ".join(CRITERIA))
    if (controller is None) == (touchdown_angle is None):
        raise InvalidParameterError(
            "controller", controller, "either a controller or a fixed touchdown_angle, not both"
        )
    if criterion == "target" and target is None:
        raise InvalidParameterError("target", target, "a target apex (y*, v*) for 'target'")
    if controller is not None and target is None:
        raise InvalidParameterError("target", target, "a target apex for the controller")
    tg = (math.nan, math.nan) if target is None else (float(target[0]), float(target[1]))
    tol = (float(tolerance[0]), float(tolerance[1]))
    if not all(t > 0 for t in tol):
        raise InvalidParameterError("tolerance", tolerance, "two positive numbers")
    ys, vs = _axis("heights", heights), _axis("speeds", speeds)
    row = functools.partial(
        roa_row,
        n_strides=n_strides,
        controller=controller or "",
        plant=plant,
        touchdown_angle=math.nan if touchdown_angle is None else float(touchdown_angle),
        decompression_stiffness=math.nan
        if decompression_stiffness is None
        else float(decompression_stiffness),
        target=tg,
    )
    cases = grid(apex_height=ys, apex_speed=vs)
    n = len(cases["apex_height"])
    cases.update({k: np.full(n, v) for k, v in leg_case(leg).items()})
    cols = run_grid(row, cases, 50, {"unit": "runs", **sweep_options})
    ok = (cols["status"] == "ok") & (cols["strides"] == n_strides)
    if criterion == "target":
        ok &= (np.abs(cols["error_height"]) <= tol[0]) & (np.abs(cols["error_speed"]) <= tol[1])
    return RegionOfAttraction(ys, vs, ok.reshape(len(ys), len(vs)), cols, criterion, n_strides)


__all__ = ["RegionOfAttraction", "region_of_attraction", "roa_row", "CRITERIA"]
