"""Viability kernels and regions of attraction as registered studies on ``[model] type = "slip"``.

* ``viability_kernel``: the state-action transition map of the running SLIP on
  a grid (apex height, and apex speed or the fixed-energy reduction) x touchdown
  angle, on the exact model or a map, and its viability kernel (Heim 2019's
  definition, as in sheim/vibly; :mod:`slipoc.viability`).
* ``walking_viability_kernel``: the same for the walking B-SLIP of Shahbazi
  2017 on ``[model] type = "bslip"``: the VLO state (height and vertical
  speed on one energy level, or with the forward speed) x touchdown angle
  (:func:`slipoc.viability.walking_transition_map`).
* ``region_of_attraction``: a deadbeat controller on a return map (Ankarali
  2010 s.5.2) or fixed inputs, run from every apex of a grid for
  ``n_strides`` strides through :func:`slipoc.closed_loop.run_closed_loop`
  (:func:`slipoc.viability.region_of_attraction`, the engine), with the
  criterion "on target within tolerance" or "survived".

Both run their grid through :func:`slipoc.sim.sweep.sweep`: all local cores,
or the Dask cluster at ``scheduler``; resumable in the output folder.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..bslip import BSLIP
from ..options import Axis, AxisOf, Count, Number, Text, documented, field_of, param
from ..results import EventState
from ..slip import SLIP
from ..viability import (
    CRITERIA,
    kernel_figure,
    region_of_attraction,
    roa_figure,
    transition_map,
    viability_kernel,
    walking_transition_map,
)
from . import StudyContext, StudyOutput, StudyType, Sweeping, SweepSpec, axis, register
from .flat import FlatRoAOptions
from .periodic import PeriodicGaitStudy

_POS = Number(0.0, low_open=True)
_METHODS = SLIP.METHODS  # the running facade's stride methods


@dataclass(frozen=True, kw_only=True)
class _Distributed(Sweeping):
    """The sweep settings of a viability study."""

    scheduler: str | None = field_of(SweepSpec, "scheduler")  # or in [sweep]
    chunk_size: int = param("Runs per chunk (the unit of work and of loss).", Count(100000), 200)


@documented
@dataclass(frozen=True, kw_only=True)
class ViabilityKernelOptions(_Distributed):
    """``[study] type = "viability_kernel"``: a state-action grid and its viability kernel."""

    method: str = field_of(PeriodicGaitStudy, "method")  # declared once
    heights: Axis = axis(_POS, 0.3, 2.3, 81, "Apex heights of the state grid.", "m")
    speeds: Axis | None = param(
        "Apex speeds of the state grid; absent: the fixed-energy reduction to the apex "
        "height at the energy of (apex_height, apex_speed) (a lossless leg only).",
        AxisOf(Number(0.0)),
        None,
        unit="m/s",
    )
    angles: Axis = axis(Number(-1.5, 1.5), 0.0, 1.22, 36, "Touchdown angles (actions).", "rad")
    apex_height: float = param("Apex height that fixes the energy level.", _POS, 1.0, unit="m")
    apex_speed: float = param("Apex speed that fixes the energy level.", _POS, 5.0, unit="m/s")

    def check_model(self, model: Any) -> Any:
        damped = bool(getattr(model, "b", None)) or bool(getattr(model, "zeta0", None))
        if self.speeds is None and damped:
            # A damped leg loses energy every stride: one energy level is not invariant.
            yield ("speeds",), "is needed for a damped leg (the energy reduction is lossless only)"


@documented
@dataclass(frozen=True, kw_only=True)
class WalkingViabilityKernelOptions(_Distributed):
    """``[study] type = "walking_viability_kernel"``: the walking B-SLIP's VLO kernel."""

    method: str = param(
        "The step: exact, or Shahbazi 2017's maps um or pb.", Text(BSLIP.METHODS), "exact"
    )
    heights: Axis = axis(_POS, 0.9, 1.0, 11, "VLO heights of the state grid (<= l0).", "m")
    vertical_speeds: Axis = axis(
        Number(-1e9, 1e9), -0.6, 0.6, 13, "VLO vertical speeds of the state grid.", "m/s"
    )
    speeds: Axis | None = param(
        "VLO forward speeds of the state grid; absent: the fixed-energy reduction to "
        "(height, vertical speed) at the VLO energy of (vlo_height, vlo_speed, dy = 0) "
        "(a lossless walker only).",
        AxisOf(_POS),
        None,
        unit="m/s",
    )
    angles: Axis = axis(
        Number(0.0, 1.5707963267948966, low_open=True, high_open=True),
        0.1,
        0.45,
        15,
        "Touchdown angles from the vertical (actions).",
        "rad",
    )
    energy_height: float = param("VLO height that fixes the energy level.", _POS, 0.98, unit="m")
    energy_speed: float = param("VLO speed that fixes the energy level.", _POS, 1.0, unit="m/s")

    def check_model(self, model: Any) -> Any:
        if self.speeds is None and model.damping != 0:
            # A damped walker loses energy every step: one energy level is not invariant.
            yield (
                ("speeds",),
                "is needed for a damped walker (the energy reduction is lossless only)",
            )


@documented
@dataclass(frozen=True, kw_only=True)
class RegionOfAttractionOptions(_Distributed):
    """``[study] type = "region_of_attraction"``: a closed loop from every grid apex."""

    heights: Axis = axis(_POS, 0.8, 2.5, 18, "Initial apex heights.", "m")
    speeds: Axis = axis(Number(0.0), 0.2, 8.0, 14, "Initial apex speeds.", "m/s")
    n_strides: int = param("Strides per run.", Count(1000), 8)
    criterion: str = param(
        "target: on target within tolerance after n_strides; survive: n_strides completed.",
        Text(CRITERIA),
        "target",
    )
    controller: str = param(
        "The return map a deadbeat controller inverts, or none for the fixed touchdown_angle.",
        Text(("geyer", "damped", "improved", "none")),
        "damped",
    )
    touchdown_angle: float = param(
        "Fixed touchdown angle (controller = none).", Number(-1.5, 1.5), 0.3, unit="rad"
    )
    plant: str = param("The plant with fixed inputs.", Text(_METHODS), "exact")
    target_height: float = param("Target apex height.", _POS, 1.7, unit="m")
    target_speed: float = param("Target apex speed.", _POS, 3.5, unit="m/s")
    # The convergence tolerances of Chen 2020's regions of attraction, declared once there.
    tol_height: float = field_of(FlatRoAOptions, "tol_height")
    tol_speed: float = field_of(FlatRoAOptions, "tol_speed")


def _sweep_options(ctx: StudyContext, name: str) -> dict[str, Any]:
    # The context's sweep keywords plus the engine's scheduler and chunk size.
    o = ctx.options
    return {**ctx.sweep_keywords(name), "scheduler": o.scheduler, "chunk_size": o.chunk_size}


def _apex(y: float, v: float) -> EventState:
    return EventState(0.0, 0.0, float(y), float(v), 0.0)


def _kernel_output(
    tm: Any,
    k: Any,
    names: tuple[str, ...],
    kind: str,
    event: EventState,
    unit: str,
    extra: dict[str, Any],
) -> StudyOutput:
    """A kernel study's output: a row per grid state (its coordinates under ``names``),
    the summary in results.json and on the summary line (``unit`` run per pair), the heat map."""
    n_states = int(np.prod(tm.state_shape))
    states = []
    for s in range(n_states):
        flat = np.unravel_index(s, tm.state_shape)
        states.append(
            {
                **dict(zip(names, tm.state(s), strict=True)),
                "non_failing": bool(tm.non_failing[flat]),
                "viable": bool(k.states[flat]),
                "viable_actions": int(k.pairs[flat].sum()),
            }
        )
    counts = Counter(str(x) for x in tm.status.ravel())
    summary = {
        "states": n_states,
        "actions": len(tm.angles),
        "non_failing_states": int(tm.non_failing.sum()),
        "kernel_states": int(k.states.sum()),
        "kernel_fraction": k.fraction,
        "iterations": k.iterations,
        "statuses": dict(sorted(counts.items())),
        **extra.pop("summary", {}),
    }
    return StudyOutput(
        "ok",
        "",
        kind,
        [event],
        [],
        None,
        [],
        {  # printed by slipoc solve as the summary line
            unit: int(sum(v for s, v in counts.items() if s != "infeasible_state")),
            "kernel_states": summary["kernel_states"],
            "non_failing_states": summary["non_failing_states"],
            "states": n_states,
            "iterations": k.iterations,
        },
        tables={"kernel": states},
        figures={"kernel": kernel_figure(tm, k)},
        extra={"summary": summary, **extra},
    )


def run_kernel(ctx: StudyContext) -> StudyOutput:
    """The transition map, its kernel, a table per state and per pair, the heat map."""
    o, leg = ctx.options, ctx.model
    small = 21 if ctx.small else None
    ys, th = o.heights.values(small), o.angles.values(12 if ctx.small else None)
    reduced = o.speeds is None
    tm = transition_map(
        leg,
        ys,
        th,
        speeds=None if reduced else o.speeds.values(6 if ctx.small else None),
        energy=leg.energy(o.apex_height, o.apex_speed) if reduced else None,
        method=o.method,
        **_sweep_options(ctx, "sweep_transitions"),
    )
    return _kernel_output(
        tm,
        viability_kernel(tm),
        ("apex_height", "apex_speed"),
        "apex",
        _apex(o.apex_height, o.apex_speed),
        "strides",
        {"heights": ys.tolist(), "angles": th.tolist()},
    )


def run_walking_kernel(ctx: StudyContext) -> StudyOutput:
    """The walking transition map, its kernel, a table per VLO state, the heat map."""
    o, w = ctx.options, ctx.model
    ys = o.heights.values(6 if ctx.small else None)
    dys = o.vertical_speeds.values(7 if ctx.small else None)
    th = o.angles.values(8 if ctx.small else None)
    reduced = o.speeds is None
    tm = walking_transition_map(
        w,
        ys,
        th,
        vertical_speeds=dys,
        speeds=None if reduced else o.speeds.values(4 if ctx.small else None),
        energy=w.vlo_energy(o.energy_height, o.energy_speed) if reduced else None,
        method=o.method,
        **_sweep_options(ctx, "sweep_transitions"),
    )
    return _kernel_output(
        tm,
        viability_kernel(tm),
        ("vlo_height", "vlo_speed", "vlo_vertical_speed"),
        "vlo",
        EventState(0.0, 0.0, float(o.energy_height), float(o.energy_speed), 0.0),
        "steps",
        {
            "summary": {"energy": tm.energy},
            "heights": ys.tolist(),
            "vertical_speeds": dys.tolist(),
            "angles": th.tolist(),
        },
    )


def run_roa(ctx: StudyContext) -> StudyOutput:
    """The region of attraction over the grid, a table per run, the heat map."""
    o, leg = ctx.options, ctx.model
    ys = o.heights.values(5 if ctx.small else None)
    vs = o.speeds.values(5 if ctx.small else None)
    n = min(o.n_strides, 4) if ctx.small else o.n_strides
    target = (o.target_height, o.target_speed)
    fixed = o.controller == "none"
    roa = region_of_attraction(
        leg,
        ys,
        vs,
        n_strides=n,
        criterion=o.criterion,
        target=target,
        tolerance=(o.tol_height, o.tol_speed),
        controller=None if fixed else o.controller,
        touchdown_angle=o.touchdown_angle if fixed else None,
        plant=o.plant,
        **_sweep_options(ctx, "sweep_roa"),
    )
    cols = roa.columns
    keys = ("apex_height", "apex_speed", "status", "strides", "final_height", "final_speed")
    rows = [
        {**{k: cols[k][i].item() for k in keys}, "inside": bool(roa.inside.ravel()[i])}
        for i in range(roa.inside.size)
    ]
    summary = {
        "runs": int(roa.inside.size),
        "inside": int(roa.inside.sum()),
        "fraction": roa.fraction,
        "n_strides": n,
        "criterion": o.criterion,
        "statuses": dict(sorted(Counter(str(s) for s in cols["status"]).items())),
    }
    return StudyOutput(
        "ok",
        "",
        "apex",
        [_apex(*target)],
        [],
        [{"y": target[0], "dx": target[1]}],
        [],
        {"runs": summary["runs"], "inside": summary["inside"], "n_strides": n},
        tables={"roa": rows},
        figures={"roa": roa_figure(roa, mark=target)},
        extra={"summary": summary, "heights": ys.tolist(), "speeds": vs.tolist()},
    )


register(
    StudyType(
        "viability_kernel",
        ("slip",),
        ViabilityKernelOptions,
        run_kernel,
        "the state-action transition map and viability kernel of the running SLIP",
    )
)
register(
    StudyType(
        "walking_viability_kernel",
        ("bslip",),
        WalkingViabilityKernelOptions,
        run_walking_kernel,
        "the VLO state-action transition map and viability kernel of the walking B-SLIP",
    )
)
register(
    StudyType(
        "region_of_attraction",
        ("slip",),
        RegionOfAttractionOptions,
        run_roa,
        "a deadbeat or fixed-input loop from every grid apex: the region of attraction",
    )
)
