"""Chen 2020 Figs. 4-5 on the region-of-attraction engine (:func:`region_of_attraction`).

Chen 2020 s.IV-A runs, from every initial apex ``(y, v)`` of a grid, ``n`` strides of two
controllers toward one target apex: the flat-QP controller (s.III-C, event-based) on the
actuated SLIP, and the linearised deadbeat baseline (s.IV-A, after Wensing & Orin 2013) on
the lossless SLIP of the same leg. The initial apex is a disturbed one, seen by the
controller ("before" the apex) or not: "after" the apex, the first decision is taken on the
undisturbed target apex while the mass flies from the disturbed one (Fig. 4b,
:class:`~slipoc.closed_loop.PushAfterDecision`). Fig. 4 marks the runs that converge (the
last apex within the tolerances of the target), Fig. 5 the accumulated squared apex error.

:func:`figs45` is one engine run with four variants (controller x side, the criterion
``"target"``; the plants :class:`slipoc.ActuatedSLIP` under
:class:`~.controllers.FlatQPFactory` and :class:`slipoc.SLIP` under
:class:`~.controllers.LinearDeadbeatFactory`), whose :func:`figs45_measure` columns make
Figs. 4-5's table; every run is one
:func:`slipoc.closed_loop.run_closed_loop`, so the grids run on all cores or a Dask
cluster and resume (:func:`slipoc.sim.sweep.sweep`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..actuated_slip import ActuatedSLIP
from ..closed_loop import ClosedLoopRun, FlatQP, LinearDeadbeat, PushAfterDecision
from ..closed_loop.flat_comparison import (
    accumulated_error,
    deadbeat_status,
    flat_closed_loop,
    roa_summary,
)
from ..control.flat import FlatControlOptions, FlatRun
from ..errors import InvalidParameterError
from ..slip import SLIP
from .attraction import RegionOfAttraction, Variant, region_of_attraction
from .controllers import FlatQPFactory, LinearDeadbeatFactory

#: The controllers (the table's ``controller`` code is the index) and the disturbance sides
#: (``after`` 0/1), in the table's order.
CONTROLLERS = ("flat", "deadbeat")
SIDES = ("before", "after")


def figs45_measure(cl: ClosedLoopRun | None, controller: Any) -> dict[str, Any]:
    """Chen 2020 Figs. 4-5's columns of one run (a measure of the engine).

    ``run_status``: the status the controller's own run gives (``FlatController.run``'s,
    ``"moved_backward"`` for an apex with ``dx <= 0``; ``LinearizedDeadbeat.run``'s,
    ``"input_out_of_range"`` for a decision outside the law's domain); ``acc_error``:
    Fig. 5's accumulated squared apex error over the run's targets (inf if it failed
    first); ``n_apex``: apexes reached after the start; the flat QP's ``qp_median_s``
    (median stance re-plan time [s], NaN for the baseline) and ``stance_failed`` (stance
    QPs that failed).
    """
    out: dict[str, Any] = {"run_status": "unreachable", "acc_error": math.inf, "n_apex": 0}
    out.update(qp_median_s=math.nan, stance_failed=0)
    if cl is None:
        return out
    apexes = cl.run.events[1:]
    ys = np.array([e.y for e in apexes])
    vs = np.array([e.dx for e in apexes])
    acc = accumulated_error(ys, vs, cl.targets[0], len(cl.targets))
    out.update(run_status=cl.status, acc_error=acc, n_apex=len(apexes))
    if isinstance(controller, FlatQP) and cl.plant_result is not None:
        run = controller.flat_run(cl.plant_result)
        median = run.solver["stance_replan_time_median"]
        out.update(run_status=run.status, stance_failed=run.solver["stance_failed"])
        out["qp_median_s"] = math.nan if median is None else median
    elif isinstance(controller, LinearDeadbeat):
        out["run_status"] = deadbeat_status(cl)[0]
    return out


@dataclass(frozen=True)
class Figs45:
    """Chen 2020 Figs. 4-5 on a grid.

    ``rows``: one per (controller, side, initial apex), the controller slowest, then the
    side, the height, the speed: ``status`` (the controller's own run's,
    :func:`figs45_measure`), ``acc_error``, ``converged`` (1.0/0.0: the engine's
    criterion), ``n_apex``, ``last_y`` [m], ``last_v`` [m/s], ``qp_median_s`` [s],
    ``stance_failed``, ``controller`` (0.0 flat, 1.0 deadbeat), ``after`` (0.0/1.0),
    ``h`` [m], ``v`` [m/s]. ``region``: the engine's region (its ``variant`` axis
    ``2 controller + after``); ``demo``: the flat controller's run from the demo apex.
    """

    rows: list[dict[str, Any]]
    region: RegionOfAttraction
    heights: np.ndarray
    speeds: np.ndarray
    target: tuple[float, float]
    n_strides: int
    wall_s: float
    demo: FlatRun | None = None

    def columns(self) -> dict[str, np.ndarray]:
        """The rows as columns (the form of :mod:`slipoc.figures.flat`'s Figs. 4-5)."""
        return {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per controller and side: the runs that converged, of how many, and the median
        accumulated error of those that did
        (:func:`~slipoc.closed_loop.flat_comparison.roa_summary`)."""
        return roa_summary(self.columns())


def _row(region: RegionOfAttraction, i: int, controller: int, after: int) -> dict[str, Any]:
    c = region.columns
    return {
        "status": str(c["run_status"][i]),
        "acc_error": float(c["acc_error"][i]),
        "converged": float(region.inside.ravel()[i]),
        "n_apex": int(c["n_apex"][i]),
        "last_y": float(c["final_height"][i]),
        "last_v": float(c["final_speed"][i]),
        "qp_median_s": float(c["qp_median_s"][i]),
        "stance_failed": int(c["stance_failed"][i]),
        "controller": float(controller),
        "after": float(after),
        "h": float(c["apex_height"][i]),
        "v": float(c["apex_speed"][i]),
    }


def figs45(
    leg: ActuatedSLIP,
    heights: ArrayLike,
    speeds: ArrayLike,
    *,
    target: tuple[float, float],
    n_strides: int,
    tolerance: tuple[float, float] = (0.01, 0.05),
    options: FlatControlOptions | None = None,
    demo_start: tuple[float, float] | None = None,
    out: Any = None,
    **sweep_options: Any,
) -> Figs45:
    """Chen 2020 Figs. 4-5: both controllers from every initial apex ``heights`` [m] x
    ``speeds`` [m/s] for ``n_strides`` toward ``target`` (height [m], speed [m/s]), the
    disturbance before and after the apex.

    ``leg``: the actuated SLIP the flat controller runs on (the baseline runs on its
    lossless SLIP ``SLIP(m, k, l0, 0, g)``); ``options``: the flat controller's
    (:class:`~slipoc.control.flat.FlatControlOptions`, default its defaults; the target
    apex is ``target`` and ``w_max`` the leg's); ``tolerance`` (height [m], speed [m/s]):
    convergence, on the last apex. ``demo_start``: the flat controller's run from that
    apex, :attr:`Figs45.demo`. ``out``: the resumable sweep's folder; the other keywords
    (``workers``, ``scheduler``, ``chunk_size``, default 16, ``progress``) go to
    :func:`region_of_attraction`.
    """
    if not isinstance(leg, ActuatedSLIP):
        raise InvalidParameterError("leg", leg, "a slipoc.ActuatedSLIP (Chen 2020's leg)")
    t0 = time.perf_counter()
    o = replace(options or FlatControlOptions(), target_apex=tuple(target), w_max=leg.w_max)
    flat = FlatQPFactory(o)
    plants = (leg, SLIP(leg.m, leg.k, leg.l0, 0.0, leg.g))
    factories = (flat, LinearDeadbeatFactory())
    variants = [
        Variant(plants[c], factories[c], [PushAfterDecision(target)] if a else [])
        for c in range(len(CONTROLLERS))
        for a in range(len(SIDES))
    ]
    sweep_options.setdefault("chunk_size", 16)
    roa = region_of_attraction(
        leg,
        heights,
        speeds,
        n_strides=n_strides,
        criterion="target",
        target=target,
        tolerance=tolerance,
        variants=variants,
        measure=figs45_measure,
        out=out,
        **sweep_options,
    )
    per = roa.inside.size // len(variants)
    rows = [_row(roa, i, *divmod(i // per, len(SIDES))) for i in range(roa.inside.size)]
    demo = None
    if demo_start is not None:
        demo = flat_closed_loop(flat(leg).controller, demo_start, n_strides)
    wall = time.perf_counter() - t0
    t = (float(target[0]), float(target[1]))
    return Figs45(rows, roa, roa.heights, roa.speeds, t, n_strides, wall, demo)


__all__ = ["CONTROLLERS", "SIDES", "Figs45", "figs45", "figs45_measure"]
