"""Running studies for ``slipoc solve``: deadbeat control, the N-stride OCPs, Ankarali 2010 Fig. 3.

``"deadbeat"`` (Ankarali 2010 s.5.2, :func:`slipoc.closed_loop.tracking_error.run_deadbeat`),
``"running_ocp"`` (:class:`~slipoc.ocp.RunningOCP`), ``"walking_ocp"``
(:class:`~slipoc.ocp.walking.WalkingOCP`, registered here beside it) and
``"deadbeat_damping"`` (Ankarali 2010 Fig. 3, a resumable sweep); docs/problem-files.md,
generated from the options classes below, describes each.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..closed_loop.tracking_error import (
    damping_row,
    decision_rows,
    decision_statistics,
    run_deadbeat,
    summarise_damping,
    tracking_summary,
)
from ..control.deadbeat import METHODS, DeadbeatOptions
from ..figures.running import damping_figure
from ..models.inputs import POSITIVE, ApexStart, InputBounds, Terrain, VLOStart
from ..ocp.multiple_shooting import RunningOCPOptions
from ..ocp.walking import WalkingOCP, WalkingOCPOptions
from ..options import (
    AnyOf,
    Array,
    Axis,
    Count,
    Flag,
    Number,
    Refusals,
    Schema,
    Table,
    Text,
    count_mismatches,
    documented,
    field_of,
    param,
    per_stride,
    rule_of,
)
from . import (
    StudyContext,
    StudyOutput,
    Sweeping,
    axis,
    replayed_output,
    run_sweep,
    study,
    trajectory_figure,
)

_PER_STRIDE = AnyOf(POSITIVE, Array(POSITIVE))
MAPS = METHODS  # the return maps a deadbeat controller inverts


@dataclass(frozen=True, kw_only=True)
class _Target(Schema):
    """A target event of every stride or step: each field one value or one per stride."""

    def sequence(self, n: int) -> list[tuple[float, ...]]:
        """The ``n`` targets, one tuple of the fields' values per stride or step."""
        return list(
            zip(*(per_stride(getattr(self, f.name), n) for f in fields(self)), strict=False)
        )

    def check_count(self, n: int, unit: str = "stride") -> Refusals:
        """``(key, message)`` of a field whose list does not hold one value per stride."""
        return count_mismatches(
            self, [f.name for f in fields(self)], n, f"needs one per {unit} ({n})"
        )


@documented
@dataclass(frozen=True, kw_only=True)
class ApexTarget(_Target):
    """``target = {apex_height = ..., apex_speed = ...}``: the target apex of every stride."""

    apex_height: object = param(
        "Target apex height above y = 0: one value or one per stride.", _PER_STRIDE, unit="m"
    )
    apex_speed: object = param(
        "Target apex forward speed: one value or one per stride.", _PER_STRIDE, unit="m/s"
    )


def _common_checks(opts: DeadbeatStudy | OCPStudy, n: int, model: Any) -> Refusals:
    yield from count_mismatches(opts, ("terrain",), n, f"needs one per stride ({n})")
    for parts, message in opts.target.check_count(n):
        yield ("target", *parts), message
    for parts, message in opts.bounds.check_model(model):
        yield ("bounds", *parts), message


# -- deadbeat --------------------------------------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class DeadbeatStudy(DeadbeatOptions, ApexStart):
    """``[study] type = "deadbeat"``: deadbeat apex control on the exact model (Ankarali 2010
    s.5.2). The controller's own settings (``bounds``, ``tol``, ``max_iter``, ``fd_step``)
    are :class:`~slipoc.control.DeadbeatOptions`'s fields."""

    map: str = param(
        'The return map the controller inverts: "geyer", "damped" (Ankarali '
        '2010), "improved" or "exact" (reference).',
        Text(MAPS),
        "damped",
    )
    n_strides: int = param("Strides to run.", Count(10000))
    target: ApexTarget = param("The target apex (constant or one per stride).", Table(ApexTarget))
    terrain: tuple | None = field_of(Terrain, "terrain")
    dense: bool = param(
        "Record dense samples of the exact strides (trajectory figure).", Flag(), True
    )

    def check_model(self, model: Any) -> Refusals:
        yield from _common_checks(self, self.n_strides, model)


@study("deadbeat", ("slip",), DeadbeatStudy)
def _run_deadbeat(ctx: StudyContext) -> StudyOutput:
    """deadbeat apex control on a return map, run on the exact model."""
    o, leg = ctx.options, ctx.model
    n = min(o.n_strides, 6) if ctx.small else o.n_strides
    targets = o.target.sequence(n)
    start = (o.apex_height, o.apex_speed)
    cr = run_deadbeat(leg, o.map, o, start, targets, n, terrain=o.terrain, dense=o.dense)
    solver = {"controller": "deadbeat", "map": o.map, **decision_statistics(cr)}
    return StudyOutput.of_run(
        cr.run,
        cr.status,
        target=[{"y": a, "dx": b} for a, b in targets],
        solver=solver,
        tables={"controller": decision_rows(cr)},
        figures=trajectory_figure(ctx, cr.run, f"deadbeat on the {o.map} map"),
        extra=tracking_summary(cr),
    )


# -- the OCP ---------------------------------------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class OCPStudy(RunningOCPOptions, ApexStart):
    """``[study] type = "running_ocp"``: N-stride multiple-shooting OCP (slipoc.ocp.RunningOCP).
    The OCP's own settings are :class:`~slipoc.ocp.RunningOCPOptions`'s fields."""

    target: ApexTarget = param("Target apex of each stride.", Table(ApexTarget))
    terrain: tuple | None = field_of(Terrain, "terrain")

    def check_model(self, model: Any) -> Refusals:
        yield from _common_checks(self, self.N, model)


@study("running_ocp", ("slip",), OCPStudy)
def _run_ocp(ctx: StudyContext) -> StudyOutput:
    """N-stride multiple-shooting OCP (analytic map or exact phases)."""
    from ..ocp import RunningOCP

    o, leg = ctx.options, ctx.model
    ocp = RunningOCP(leg, options=o)
    sol = ocp.solve((o.apex_height, o.apex_speed), o.target.sequence(o.N), terrain=o.terrain)
    replay = ocp.replay(sol, dense=True)
    extra = {"stance": sol.stance}
    return replayed_output(ctx, sol, replay, ("t", "x"), extra, target=sol.target)


# -- the walking OCP (exact B-SLIP phases; the OCP front end lives here) -------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class VLOTarget(_Target):
    """``target = {vlo_height = ..., vlo_speed = ...}``: the target VLO of every step."""

    vlo_height: object = param(
        "Target VLO height: one value or one per step.", _PER_STRIDE, unit="m"
    )
    vlo_speed: object = param(
        "Target VLO forward speed: one value or one per step.", _PER_STRIDE, unit="m/s"
    )


@documented
@dataclass(frozen=True, kw_only=True)
class WalkingOCPStudy(WalkingOCPOptions, VLOStart):
    """``[study] type = "walking_ocp"``: N-step OCP on the exact B-SLIP phases
    (slipoc.ocp.walking). The OCP's own settings are
    :class:`~slipoc.ocp.walking.WalkingOCPOptions`' fields."""

    target: VLOTarget = param("Target VLO of each step.", Table(VLOTarget))

    def check_model(self, model: Any) -> Refusals:
        yield from super().check_model(model)
        for parts, message in self.target.check_count(self.N, "step"):
            yield ("target", *parts), message


@study("walking_ocp", ("bslip",), WalkingOCPStudy)
def _run_walking_ocp(ctx: StudyContext) -> StudyOutput:
    """N-step walking OCP on the exact B-SLIP phases (Shahbazi 2017 model)."""
    o = ctx.options.resolved(ctx.model)
    ocp = WalkingOCP(
        ctx.model,
        o.N,
        stiffness_update=o.stiffness_update,
        steps_per_phase=o.steps_per_phase,
        ipopt={"max_iter": o.max_iter},
    )
    sol = ocp.solve(
        (o.vlo_height, o.vlo_speed),
        o.target.sequence(o.N),
        touchdown_angle_bounds=o.touchdown_angle,
        stiffness_bounds=o.stiffness,
        weights=o.cost_weights(),
    )
    replay = ocp.replay(sol, dense=True)
    return replayed_output(ctx, sol, replay, ("dy", "t", "x"), {}, target=sol.target, walking=True)


# -- Ankarali 2010 Fig. 3 ------------------------------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class Fig3Grid(Schema):
    """``[study.grid]``: Ankarali 2010 s.5.2's ranges (model.m, model.l0, model.g are used)."""

    apex_speed: Axis = axis(Number(0.0), 1.0, 4.0, 4, "Initial apex speed xdot_a.", "m/s")
    target_speed: Axis = axis(POSITIVE, 1.0, 4.0, 4, "Target apex speed xdot_a*.", "m/s")
    apex_height: Axis = axis(POSITIVE, 1.5, 1.8, 4, "Initial apex height y_a.", "m")
    target_height: Axis = axis(POSITIVE, 1.5, 1.8, 4, "Target apex height y_a*.", "m")
    k: Axis = axis(POSITIVE, 1000.0, 2000.0, 3, "Leg stiffness (replaces model.k).", "N/m")
    zeta0: Axis = axis(
        Number(0.0, 1.0, high_open=True),
        0.0,
        0.3,
        7,
        "Damping ratio (replaces model.b / zeta0), below 1 (underdamped).",
    )


@documented
@dataclass(frozen=True, kw_only=True)
class DampingStudy(Sweeping):
    """``[study] type = "deadbeat_damping"``: Ankarali 2010 Fig. 3 (tracking error vs damping)."""

    maps: tuple = param(
        "The maps compared (each controller runs on the exact model).",
        Array(Text(MAPS), distinct=True),
        ("geyer", "damped"),
    )
    n_strides: int = param("Strides per run.", Count(1000, low=2), 12)
    steady_strides: int = param(
        "The last strides averaged as the steady state.", Count(1000), 4, at_most="n_strides"
    )
    stiffness_max: float = param(
        "Upper bound of k_d as a multiple of k (the lower bound is InputBounds' rule).",
        Number(1.0, low_open=True),
        rule_of(InputBounds, "stiffness").factors[1],
    )
    grid: Fig3Grid = param("The grid.", Table(Fig3Grid), Fig3Grid())


def damping_cases(o: DampingStudy, small: bool) -> dict[str, Any]:
    """The Fig. 3 grid of ``o`` (``small``: 2 values per axis, 3 damping ratios), in the
    axes' order, with the maps as their indices in :data:`MAPS`."""
    from ..sim.sweep import grid

    names = ("k", "zeta0", "apex_height", "apex_speed", "target_height", "target_speed")
    sizes = {"zeta0": 3} if small else {}
    axes = {a: getattr(o.grid, a).values(sizes.get(a, 2) if small else None) for a in names}
    return grid(**axes, map=[MAPS.index(m) for m in o.maps])


@study("deadbeat_damping", ("slip",), DampingStudy)
def _run_damping(ctx: StudyContext) -> StudyOutput:
    """Ankarali 2010 Fig. 3: steady-state tracking error against damping."""
    o, leg = ctx.options, ctx.model
    cases = damping_cases(o, ctx.small)
    # strides are cheap: small shrinks the grid only (steady_strides <= n_strides is declared)
    n_str, steady = o.n_strides, o.steady_strides
    constants = {"m": leg.m, "l0": leg.l0, "g": leg.g, "n_strides": n_str}
    constants.update(steady_strides=steady, stiffness_max=o.stiffness_max)
    cols, case_rows, wall = run_sweep(
        ctx, damping_row, cases, constants, name="sweep", chunk_size=64
    )
    rows = summarise_damping(cols)
    for r in case_rows:
        r["map"] = MAPS[int(r["map"])]
    solver = {
        "runs": len(cases["k"]),
        "runs_ok": int(np.sum(cols["status"] == "ok")),
        "wall_time_s": wall,
        "n_strides": n_str,
        "steady_strides": steady,
        "controller_step_time_median_s": float(np.median(cols["step_time_median"])),
    }
    tables = {"fig3": rows, "cases": case_rows}
    figures, extra = {"fig3": damping_figure(rows)}, {"summary": rows, "small": ctx.small}
    return StudyOutput("ok", solver=solver, tables=tables, figures=figures, extra=extra)


__all__ = [
    "DeadbeatStudy",
    "OCPStudy",
    "WalkingOCPStudy",
    "VLOTarget",
    "DampingStudy",
    "ApexTarget",
    "Fig3Grid",
    "damping_cases",
]
