"""Ankarali 2010 Fig. 3 and the deadbeat study: deadbeat apex control in the one closed loop.

:func:`run_deadbeat` runs :class:`~slipoc.closed_loop.Deadbeat` (the one-stride inverse of
an apex return map, Ankarali 2010 s.5.2) on the exact SLIP through
:func:`~slipoc.closed_loop.run_closed_loop`, the ground under each touchdown known in
advance (:class:`~slipoc.closed_loop.GroundHeights`); the run is
:meth:`slipoc.control.DeadbeatController.run`'s stride for stride, bit for bit
(tests/test_closed_loop_deadbeat.py). :func:`damping_row` is one such run for one case of
Ankarali 2010 s.5.2's grid (initial and target apexes, stiffness, damping ratio, the map the
controller inverts) and returns its steady-state errors; it is a
:func:`slipoc.sim.sweep.sweep` row (a dict of numbers in, a dict out), so the grid runs on
all cores. :func:`summarise_damping` reduces the sweep's columns to Fig. 3's points: the
mean and spread per map and damping ratio. :func:`decision_rows`,
:func:`decision_statistics` and :func:`tracking_summary` report one run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..control.deadbeat import METHODS, ControlRun, DeadbeatOptions
from ..models.inputs import InputBounds
from ..options import Scaled, rule_of
from ..slip import SLIP
from .adapters import Deadbeat
from .api import Decision
from .disturbances import Disturbance, GroundHeights
from .loop import ClosedLoopRun, run_closed_loop

__all__ = [
    "run_deadbeat",
    "damping_row",
    "summarise_damping",
    "decision_rows",
    "decision_statistics",
    "tracking_summary",
]


def run_deadbeat(
    leg: SLIP,
    method: str,
    options: DeadbeatOptions | None,
    start: Sequence[float],
    targets: Any,
    n: int,
    *,
    terrain: Sequence[float] | None = None,
    dense: bool = False,
) -> ClosedLoopRun:
    """``n`` strides of deadbeat control (Ankarali 2010 s.5.2) on the exact ``leg``.

    The controller inverts the apex return map ``method`` (:data:`slipoc.control.METHODS`)
    with ``options`` (bounds, Newton settings; :class:`~slipoc.control.DeadbeatOptions`)
    at every apex, from ``start = (height [m], speed [m/s])``, for ``targets`` (one apex
    ``(height [m], speed [m/s])`` or one per stride: the apex that ends it). ``terrain``:
    the ground height [m] at each touchdown, at least ``n`` of them, known to the
    controller (as :meth:`slipoc.SLIP.simulate`'s ``terrain``); ``dense`` records each
    stride's trajectory. The same run as :meth:`DeadbeatController.run
    <slipoc.control.DeadbeatController.run>` with these arguments; its decisions carry the
    controller's step in ``info`` (``predicted``, ``residual``, ``iterations``,
    ``solve_time_s``).
    """
    dist: list[Disturbance] = [] if terrain is None else [GroundHeights(terrain)]
    ctl = Deadbeat(leg, method, options)
    return run_closed_loop(leg, ctl, start, targets, n, disturbances=dist, dense=dense)


def damping_row(case: Mapping[str, Any]) -> dict[str, Any]:
    """One closed-loop run of Ankarali 2010 Fig. 3's grid.

    ``case`` holds the leg (``m, k, l0, g`` and the damping ratio ``zeta0``), the
    controller's map (``map``, an index into :data:`slipoc.control.METHODS`) and its
    stiffness bound (``stiffness_max``, a multiple of k above ``InputBounds``' lower
    rule), the apexes (``apex_height, apex_speed, target_height, target_speed``) and the
    run's length (``n_strides``, of which the last ``steady_strides`` are the steady
    state). The row: the run's status, the mean steady-state errors (absolute and in
    percent of the target), the saturated steady strides and the median decision time
    (the controller's own, [s]).
    """
    k = case["k"]
    leg = SLIP(case["m"], k, case["l0"], 2 * case["zeta0"] * math.sqrt(case["m"] * k), case["g"])
    low = rule_of(InputBounds, "stiffness").factors[0]  # the declared lower multiple of k
    rule = Scaled("k", low, case["stiffness_max"])
    # InputBounds.stiffness is annotated as the resolved pair; a model rule is accepted too.
    bounds = InputBounds(stiffness=rule)  # type: ignore[arg-type]
    n, last = int(case["n_strides"]), int(case["steady_strides"])
    cl = run_deadbeat(
        leg,
        METHODS[int(case["map"])],
        DeadbeatOptions(bounds=bounds),
        (case["apex_height"], case["apex_speed"]),
        (case["target_height"], case["target_speed"]),
        n,
    )
    ey, ev = cl.steady_state_error(last)
    return {
        "status": cl.status,
        "err_height": ey,
        "err_speed": ev,
        "rel_err_height": 100 * ey / case["target_height"],
        "rel_err_speed": 100 * ev / case["target_speed"],
        "saturated_steady": sum(d.status != "ok" for d in cl.decisions[-last:]),
        "step_time_median": float(np.median([d.info["solve_time_s"] for d in cl.decisions])),
    }


def summarise_damping(cols: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    """Fig. 3's points from the columns of a sweep of :func:`damping_row`: per map and
    damping ratio, the runs, those that ended ``"ok"`` with a finite error, and the mean
    and standard deviation of each error over them (NaN where none did)."""
    rows = []
    for mi in sorted(set(cols["map"].astype(int))):
        for z in np.unique(cols["zeta0"]):
            sel = (cols["map"] == mi) & (cols["zeta0"] == z)
            ok = sel & (cols["status"] == "ok") & np.isfinite(cols["err_speed"])
            row: dict[str, Any] = {
                "map": METHODS[mi],
                "zeta0": float(z),
                "n_runs": int(sel.sum()),
                "n_ok": int(ok.sum()),
            }
            for key in ("err_speed", "err_height", "rel_err_speed", "rel_err_height"):
                v = cols[key][ok]
                row[f"mean_{key}"] = float(np.mean(v)) if v.size else math.nan
                row[f"std_{key}"] = float(np.std(v)) if v.size else math.nan
            row["saturated_share"] = (
                float(np.mean(cols["saturated_steady"][ok] > 0)) if ok.any() else math.nan
            )
            rows.append(row)
    return rows


def _steps(cr: ControlRun) -> list[dict[str, Any]]:
    """Each decision of a deadbeat run as the controller's step: a closed-loop run's
    :class:`~.api.Decision` (the step in its ``info``) or a
    :class:`~slipoc.control.DeadbeatStep` of :meth:`DeadbeatController.run`."""
    out = []
    for s in cr.steps:
        if isinstance(s, Decision):
            i = s.info
            fields = (i["iterations"], i["predicted"], i["residual"], i["solve_time_s"])
        else:
            fields = (s.iterations, s.predicted, s.residual, s.solve_time)
        keys = ("iterations", "predicted", "residual", "solve_time")
        out.append({"status": s.status, "reason": s.reason, **dict(zip(keys, fields, strict=True))})
    return out


def decision_rows(cr: ControlRun) -> list[dict[str, Any]]:
    """One row per stride of a deadbeat run (:func:`run_deadbeat`'s, or a
    :class:`~slipoc.control.ControlRun`): the decision's status, reason and Newton
    iterations, the apex it predicted on its map, that prediction's error and its time [s]."""
    return [
        {
            "stride": i,
            "status": s["status"],
            "reason": s["reason"],
            "iterations": s["iterations"],
            "predicted_y": s["predicted"][0],
            "predicted_dx": s["predicted"][1],
            "predicted_error": s["residual"],
            "solve_time_s": s["solve_time"],
        }
        for i, s in enumerate(_steps(cr))
    ]


def decision_statistics(cr: ControlRun) -> dict[str, Any]:
    """A deadbeat run's decisions in numbers: how many had each status
    (``step_statuses``), the Newton ``iterations`` of each, and the median (of the finite
    ones) and largest decision time [s] (the controller's own; None without any)."""
    steps = _steps(cr)
    statuses: dict[str, int] = {}
    for s in steps:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    times = [s["solve_time"] for s in steps]
    finite = [t for t in times if math.isfinite(t)]
    return {
        "step_statuses": statuses,
        "iterations": [s["iterations"] for s in steps],
        "step_time_median_s": float(np.median(finite)) if finite else None,
        "step_time_max_s": max(times, default=None),
    }


def tracking_summary(cr: ControlRun, last: int = 3) -> dict[str, Any]:
    """A deadbeat run's apex tracking error (height, speed) after every completed stride,
    and its mean magnitude over the ``last`` of them (fewer if fewer completed; None if none
    did), as ``tracking_error`` and ``mean_abs_error_last<last>``."""
    err = cr.errors()
    n = min(last, len(err))
    mean = [float(m) for m in np.mean(np.abs(err[-n:]), axis=0)] if n else [None, None]
    return {
        "tracking_error": [{"y": float(a), "dx": float(b)} for a, b in err],
        f"mean_abs_error_last{last}": {"y": mean[0], "dx": mean[1]},
    }
