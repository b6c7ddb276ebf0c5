"""Chen 2020's case studies (s.IV) as registered studies on ``[model] type = "actuated"``.

``flat_roa`` (Figs. 4-5: regions of attraction and accumulated apex error of the flat-QP
controller and the linearised deadbeat baseline, on the region-of-attraction engine,
:func:`slipoc.viability.flat_roa.figs45`), ``flat_run`` (Fig. 6: both from one apex) and
``flat_noise`` (Fig. 7: measurement noise, TD/TO planning against re-planning). The runs are
:mod:`slipoc.closed_loop.flat_comparison`'s (docs/closed-loop.md), the figures
:mod:`slipoc.figures.flat`'s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..actuated_slip import ActuatedSLIP
from ..closed_loop.flat_comparison import (
    case_constants,
    deadbeat_closed_loop,
    flat_closed_loop,
    flat_controller,
    flat_options,
    noise_row,
    noise_summary,
)
from ..control.flat import FlatControlOptions
from ..figures.flat import EXAMPLE_APEX, fig4, fig5, fig6, fig7
from ..models.inputs import POSITIVE
from ..ocp.flat_qp import FlatQPOptions
from ..options import Count, Flag, Number, Refusals, Schema, documented, field_of, param
from ..results import EventState
from ..sim.sweep import grid
from ..viability.flat_roa import figs45
from . import StudyContext, StudyOutput, Sweeping, run_sweep, study


@dataclass(frozen=True, kw_only=True)
class _FlatStudy(Schema):
    """The settings every flat study passes on: the stance QP's and the leg's."""

    degree: int = field_of(FlatQPOptions, "degree")
    reference: str = field_of(FlatQPOptions, "reference")
    limits: str = field_of(FlatQPOptions, "limits")
    swing_clearance: bool = param(
        "The swing foot cannot pass through the ground (true, the default: "
        "touchdown is its first downward crossing with the mass descending); "
        "false follows Chen 2020's Xi (first contact assumed at T_F).",
        Flag(),
        True,
    )

    def check_model(self, model: Any) -> Refusals:
        # The controller plans Chen 2020's vertical-force take-off (S_TO, the QP's terminal
        # condition) and the studies build their leg with it: another model.takeoff would
        # be ignored without a word.
        takeoff = getattr(model, "takeoff", None)
        if takeoff not in (None, "vertical_force"):
            yield (
                ("type",),
                "runs Chen 2020's flat-QP controller, which plans the vertical-force "
                f'take-off (S_TO): model.takeoff = "{takeoff}" would not be used; leave '
                'it out or set "vertical_force"',
            )


@documented
@dataclass(frozen=True, kw_only=True)
class FlatRunOptions(_FlatStudy):
    """``[study] type = "flat_run"``: both controllers from one apex (Chen 2020 Fig. 6)."""

    apex_height: float = param("Initial apex height.", POSITIVE, 1.8, unit="m")
    apex_speed: float = param("Initial apex speed.", POSITIVE, 4.0, unit="m/s")
    target_height: float = param("Desired apex height.", POSITIVE, 1.02, unit="m")
    target_speed: float = param("Desired apex speed.", POSITIVE, 4.5, unit="m/s")
    n_strides: int = param("Strides (apex to apex).", Count(1000), 8)
    mode: str = field_of(FlatControlOptions, "mode")
    rate: float = field_of(FlatControlOptions, "rate")


@documented
@dataclass(frozen=True, kw_only=True)
class FlatRoAOptions(_FlatStudy, Sweeping):
    """``[study] type = "flat_roa"``: regions of attraction and transients (Figs. 4-5)."""

    workers: int | None = field_of(Sweeping, "workers", 0)

    height_min: float = param("Lowest initial apex height.", POSITIVE, 1.01, unit="m")
    height_max: float = param(
        "Highest initial apex height.", POSITIVE, 3.0, unit="m", above="height_min"
    )
    n_heights: int = param("Grid points in height, both ends included.", Count(1000, low=2), 21)
    speed_min: float = param("Lowest initial apex speed.", POSITIVE, 1.8, unit="m/s")
    speed_max: float = param(
        "Highest initial apex speed.", POSITIVE, 7.3, unit="m/s", above="speed_min"
    )
    n_speeds: int = param("Grid points in speed, both ends included.", Count(1000, low=2), 23)
    target_height: float = param("Desired apex height.", POSITIVE, 1.02, unit="m")
    target_speed: float = param("Desired apex speed.", POSITIVE, 4.5, unit="m/s")
    n_strides: int = param("Strides per run (the accumulated error's periods).", Count(100), 8)
    tol_height: float = param(
        "Convergence tolerance on the last apex height.", POSITIVE, 0.01, unit="m"
    )
    tol_speed: float = param(
        "Convergence tolerance on the last apex speed.", POSITIVE, 0.05, unit="m/s"
    )


@documented
@dataclass(frozen=True, kw_only=True)
class FlatNoiseOptions(_FlatStudy, Sweeping):
    """``[study] type = "flat_noise"``: measurement noise, TD/TO vs re-planning (Fig. 7)."""

    workers: int | None = field_of(Sweeping, "workers", 0)

    noise_min: float = param("Smallest noise bound on both speeds.", POSITIVE, 0.1, unit="m/s")
    noise_max: float = param("Largest noise bound.", POSITIVE, 0.8, unit="m/s", above="noise_min")
    n_levels: int = param(
        "Noise levels from noise_min to noise_max, both included.", Count(100, low=2), 8
    )
    n_seeds: int = param("Seeded runs per level and scheme.", Count(1000), 3)
    seed: int = param("Base seed of the noise generators.", Number(0, 2**31, integer=True), 0)
    n_strides: int = param("Strides per run.", Count(1000), 16)
    settle: int = param(
        "Leading strides left out of the apex statistics (fewer than "
        "n_strides, so that some are left).",
        Number(0, 1000, integer=True),
        2,
        below="n_strides",
    )
    rate: float = field_of(FlatControlOptions, "rate")
    apex_height: float = param("Initial (and desired) apex height.", POSITIVE, 1.02, unit="m")
    apex_speed: float = param("Initial (and desired) apex speed.", POSITIVE, 4.5, unit="m/s")
    exact_event: bool = param(
        "Run the TD/TO scheme on the exact inputs (true) or with the "
        "same 1 kHz ZOH as the receding scheme (false).",
        Flag(),
        False,
    )


def _output(apex: Sequence[Mapping[str, float]], target: Sequence[float], **kw: Any) -> StudyOutput:
    """A flat study's output: the apexes of its example run and the target apex."""
    kw.setdefault("status", "ok")
    events = [EventState(a["t"], a["x"], a["y"], a["dx"], a["dy"]) for a in apex]
    return StudyOutput(kind="apex", events=events, target=[{"y": target[0], "dx": target[1]}], **kw)


@study("flat_run", ("actuated",), FlatRunOptions)
def run_flat_run(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Fig. 6: flat-QP control vs linearised deadbeat from one apex."""
    o, model = ctx.options, ctx.model
    n = min(o.n_strides, 4) if ctx.small else o.n_strides
    target = (o.target_height, o.target_speed)
    qp = o.shared(FlatQPOptions)
    ctl = flat_controller(
        model.params, target, o.swing_clearance, qp, mode=o.mode, rate=o.rate, w_max=model.w_max
    )
    start = (o.apex_height, o.apex_speed)
    run = flat_closed_loop(ctl, start, n, dense=True)
    db = deadbeat_closed_loop(model.params, target, start, n)
    plans = list(run.plans)
    inputs = [
        {"touchdown_angle": r["touchdown_angle"], "swing_speed": r["w"], "flight_time": r["T_F"]}
        for r in plans
        if r["phase"] == "flight"
    ]
    st = [r for r in plans if r["phase"] == "stance"]
    for i, r in enumerate(st[: len(inputs)]):
        inputs[i]["stance_time"] = r["T"]
    return _output(
        run.apex, target, status=run.status, reason=run.reason, inputs=inputs, solver=run.solver,
        tables={"flat_plans": plans, "deadbeat_apex": db.apex, "deadbeat_inputs": db.inputs},
        # FlatRun.result is annotated object (slipoc.control.flat): its trajectory by name
        figures={"fig6": fig6(getattr(run.result, "trajectory", None), run.apex, db, target)},
        extra={"deadbeat_status": db.status, "deadbeat_reason": db.reason,
               "flat_apex": run.apex, "deadbeat_apex": db.apex},
    )  # fmt: skip


@study("flat_roa", ("actuated",), FlatRoAOptions)
def run_flat_roa(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Figs. 4-5 on the region-of-attraction engine (:func:`figs45`)."""
    o, model = ctx.options, ctx.model
    nh, nv, n = (4, 4, min(o.n_strides, 4)) if ctx.small else (o.n_heights, o.n_speeds, o.n_strides)
    hs, vs = np.linspace(o.height_min, o.height_max, nh), np.linspace(o.speed_min, o.speed_max, nv)
    target, qp = (o.target_height, o.target_speed), o.shared(FlatQPOptions)
    leg = ActuatedSLIP(
        model.m, model.k, model.l0, model.g, model.w_max, swing_clearance=o.swing_clearance
    )
    res = figs45(
        leg, hs, vs, target=target, n_strides=n, tolerance=(o.tol_height, o.tol_speed),
        options=flat_options(qp), demo_start=EXAMPLE_APEX, **ctx.sweep_keywords("sweep_roa"),
    )  # fmt: skip
    const = case_constants(model, target, qp, o.swing_clearance)
    const.update(n=float(n), tol_h=o.tol_height, tol_v=o.tol_speed)
    cols, demo = res.columns(), res.demo
    assert demo is not None  # (asked for with the demo start)
    return _output(
        demo.apex, target, solver={**demo.solver, "grid_runs": len(res.rows)},
        tables={"roa_grid": [{**r, **const} for r in res.rows]},
        figures={"fig4": fig4(cols, hs, vs, target), "fig5": fig5(cols, hs, vs, target)},
        extra={"summary": res.summary(), "heights": hs.tolist(), "speeds": vs.tolist(),
               "n_strides": n, "demo_initial_apex": list(EXAMPLE_APEX)},
    )  # fmt: skip


@study("flat_noise", ("actuated",), FlatNoiseOptions)
def run_flat_noise(ctx: StudyContext) -> StudyOutput:
    """Chen 2020 Fig. 7: measurement noise, TD/TO planning vs 20 Hz re-planning."""
    o, model = ctx.options, ctx.model
    if ctx.small:
        levels, seeds, n = np.array([o.noise_min, o.noise_max]), 1, min(o.n_strides, 4)
    else:
        levels, seeds, n = np.linspace(o.noise_min, o.noise_max, o.n_levels), o.n_seeds, o.n_strides
    cases = grid(receding=[0, 1], noise=levels, seed=o.seed + np.arange(seeds))
    target = (o.apex_height, o.apex_speed)
    base = case_constants(model, target, o.shared(FlatQPOptions), o.swing_clearance)
    base.update(n=n, settle=min(o.settle, n - 1), rate=o.rate, exact_event=float(o.exact_event))
    cols, rows, _ = run_sweep(ctx, noise_row, cases, base, name="sweep_noise", chunk_size=2)
    start = {"t": 0.0, "x": 0.0, "y": target[0], "dx": target[1], "dy": 0.0}
    return _output(
        [start], target, solver={"runs": len(rows)}, tables={"noise_runs": rows},
        figures={"fig7": fig7(cols, levels, target)},
        extra={"summary": noise_summary(cols, levels), "levels": levels.tolist(),
               "n_strides": n, "seeds": seeds},
    )  # fmt: skip
