"""Ankarali 2010 Fig. 3: the steady-state apex tracking error of deadbeat control.

:func:`damping_row` runs :class:`~slipoc.control.DeadbeatController` in closed loop on
the exact damped SLIP for one case of Ankarali 2010 s.5.2's grid (initial and target
apexes, stiffness, damping ratio, the map the controller inverts) and returns its
steady-state errors; it is a :func:`slipoc.sim.sweep.sweep` row (a dict of numbers in,
a dict out), so the grid runs on all cores. :func:`summarise_damping` reduces the
sweep's columns to Fig. 3's points: the mean and spread per map and damping ratio.
:func:`decision_rows` and :func:`tracking_summary` report one closed-loop run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..models.inputs import InputBounds
from ..options import Scaled, rule_of
from ..slip import SLIP
from .deadbeat import METHODS, ControlRun, DeadbeatController, DeadbeatOptions

__all__ = ["damping_row", "summarise_damping", "decision_rows", "tracking_summary"]


def damping_row(case: Mapping[str, Any]) -> dict[str, Any]:
    """One closed-loop run of Ankarali 2010 Fig. 3's grid.

    ``case`` holds the leg (``m, k, l0, g`` and the damping ratio ``zeta0``), the
    controller's map (``map``, an index into :data:`slipoc.control.METHODS`) and its
    stiffness bound (``stiffness_max``, a multiple of k above ``InputBounds``' lower
    rule), the apexes (``apex_height, apex_speed, target_height, target_speed``) and the
    run's length (``n_strides``, of which the last ``steady_strides`` are the steady
    state). The row: the run's status, the mean steady-state errors (absolute and in
    percent of the target), the saturated steady strides and the median decision time.
    """
    k = case["k"]
    leg = SLIP(case["m"], k, case["l0"], 2 * case["zeta0"] * math.sqrt(case["m"] * k), case["g"])
    low = rule_of(InputBounds, "stiffness").factors[0]  # the declared lower multiple of k
    rule = Scaled("k", low, case["stiffness_max"])
    # InputBounds.stiffness is annotated as the resolved pair; a model rule is accepted too.
    bounds = InputBounds(stiffness=rule)  # type: ignore[arg-type]
    c = DeadbeatController(leg, METHODS[int(case["map"])], DeadbeatOptions(bounds=bounds))
    n, last = int(case["n_strides"]), int(case["steady_strides"])
    cr = c.run(
        n, case["apex_height"], case["apex_speed"], (case["target_height"], case["target_speed"])
    )
    ey, ev = cr.steady_state_error(last)
    return {
        "status": cr.status,
        "err_height": ey,
        "err_speed": ev,
        "rel_err_height": 100 * ey / case["target_height"],
        "rel_err_speed": 100 * ev / case["target_speed"],
        "saturated_steady": sum(s.status != "ok" for s in cr.steps[-last:]),
        "step_time_median": float(np.median([s.solve_time for s in cr.steps])),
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


def decision_rows(cr: ControlRun) -> list[dict[str, Any]]:
    """One row per stride of a deadbeat run: the decision's status, reason and Newton
    iterations, the apex it predicted on its map, that prediction's error and its time."""
    return [
        {
            "stride": i,
            "status": s.status,
            "reason": s.reason,
            "iterations": s.iterations,
            "predicted_y": s.predicted[0],
            "predicted_dx": s.predicted[1],
            "predicted_error": s.residual,
            "solve_time_s": s.solve_time,
        }
        for i, s in enumerate(cr.steps)
    ]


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
