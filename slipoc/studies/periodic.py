"""Periodic-gait studies for ``slipoc solve`` (issue 14, docs/analysis.md).

Three study types (``[study] type = ...``), all on ``model.type = "slip"``:

``"periodic_gait"``
    The inputs that make a target apex periodic and the gait's Floquet
    multipliers (:func:`slipoc.analysis.floquet.periodic_gait`).
``"gait_family"``
    That gait continued along one parameter in both directions
    (:func:`slipoc.analysis.continuation.continue_branch`): the branch table
    with folds and stability changes, and its figure.
``"stable_region"``
    Seyfarth 2002's self-stable region of the lossless leg in (angle of
    attack, stiffness) at a fixed system energy, from the multipliers, with
    brute-force survival on the exact model on a subgrid.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import options as opt
from ..slip import SLIP
from . import StudyContext, StudyOutput, axis, study

_POS = opt.Number(0.0, low_open=True)
METHODS = SLIP.METHODS  # the running facade's stride methods
_FAMILY_PARAMETERS = ("touchdown_angle", "k", "b", "decompression_stiffness", "energy")


def _float(v: float) -> float | str:
    """A JSON-able number: NaN (no gait in a cell) as the string "nan"."""
    return float(v) if np.isfinite(v) else "nan"


def _gait_row(fp: Any) -> dict[str, Any]:
    row = {
        "status": fp.status,
        "apex_height": fp.apex[0],
        "apex_speed": fp.apex[1],
        "energy": fp.energy,
        **{f"{k}": v for k, v in fp.parameters.items() if v is not None},
        "reduced": fp.reduced,
        "stable": fp.stable,
    }
    for i, mu in enumerate(fp.multipliers):
        row[f"multiplier_{i}_real"], row[f"multiplier_{i}_imag"] = float(mu.real), float(mu.imag)
        row[f"multiplier_{i}_abs"] = float(abs(mu))
    return row


# -- a periodic gait --------------------------------------------------------------------------
@opt.documented
@dataclass(frozen=True, kw_only=True)
class PeriodicGaitStudy(opt.Schema):
    """``[study] type = "periodic_gait"``: the inputs that make an apex periodic, and its
    Floquet multipliers (docs/analysis.md)."""

    method: str = opt.param(
        'The return map: "exact" (finite differences at rtol 1e-13) or an analytic map.',
        opt.Text(METHODS),
        "exact",
    )
    apex_height: float = opt.param("The periodic apex's height above y = 0.", _POS, unit="m")
    apex_speed: float = opt.param("The periodic apex's forward speed.", _POS, unit="m/s")
    n_strides: int = opt.param("Strides run from the gait, to show it repeats.", opt.Count(1000), 5)
    touchdown_angle: float | None = opt.param(
        "Lossless leg only: fix the touchdown angle instead and take the most stable gait at "
        "the energy of (apex_height, apex_speed) (Seyfarth 2002's fixed-energy map).",
        opt.Number(-math.pi / 2, math.pi / 2, low_open=True, high_open=True),
        None,
        unit="rad",
    )

    def check_model(self, model: Any) -> opt.Refusals:
        if self.touchdown_angle is not None and model.damping != 0:
            yield ("touchdown_angle",), "a fixed touchdown angle needs a lossless leg (no model.b)"


def _start(ctx: StudyContext) -> tuple[Any, Any]:
    from ..analysis.floquet import fixed_points_at_energy, no_gait, periodic_gait
    from ..analysis.region import most_stable
    from ..analysis.returnmap import ReturnMap

    o, leg = ctx.options, ctx.model
    if o.touchdown_angle is None:
        return periodic_gait(leg, o.apex_height, o.apex_speed, o.method)
    rm = ReturnMap(leg, o.method, touchdown_angle=o.touchdown_angle)
    energy = leg.energy(o.apex_height, o.apex_speed)
    best = most_stable(fixed_points_at_energy(rm, energy))
    if best is None:
        reason = f"no periodic gait at touchdown angle {o.touchdown_angle} rad and {energy:.6g} J"
        x = (o.apex_height, o.apex_speed)
        return rm, no_gait(rm, "no_gait", reason, x, energy)
    return rm, best


@study("periodic_gait", ("slip",), PeriodicGaitStudy)
def _run_periodic_gait(ctx: StudyContext) -> StudyOutput:
    """the inputs that make an apex periodic, and its Floquet multipliers."""
    o, leg = ctx.options, ctx.model
    t0 = time.perf_counter()
    rm, fp = _start(ctx)
    wall = time.perf_counter() - t0
    solver = {"wall_time_s": wall, "residual": fp.residual}
    if not fp.ok:
        return StudyOutput(fp.status, fp.reason, solver=solver, tables={"gait": [_gait_row(fp)]})
    v = rm.values()
    run = leg.simulate(
        o.n_strides,
        fp.apex[0],
        fp.apex[1],
        {k: v[k] for k in ("touchdown_angle", "decompression_stiffness")},
    )
    return StudyOutput(
        run.status,
        run.reason,
        "apex",
        run.events,
        run.inputs,
        [{"y": fp.apex[0], "dx": fp.apex[1]}] * len(run.events),
        run.results,
        solver,
        {"gait": [_gait_row(fp)]},
        {},
        {"gait": _gait_row(fp), "small": ctx.small},
    )


# -- a family ---------------------------------------------------------------------------------
@opt.documented
@dataclass(frozen=True, kw_only=True)
class GaitFamilyStudy(PeriodicGaitStudy):
    """``[study] type = "gait_family"``: the periodic gait of ``apex_height``, ``apex_speed``
    continued along one parameter in both directions (pseudo-arclength; docs/analysis.md)."""

    parameter: str = opt.param(
        "The parameter continued along: a lossless leg's family keeps its energy along "
        "touchdown_angle or k, or is continued along the energy itself (J).",
        opt.Text(_FAMILY_PARAMETERS),
        "touchdown_angle",
    )
    bounds: tuple | None = opt.param(
        "The parameter's range [lower, upper] (rad, N/m, N s/m or J); the branch stops at it. "
        "Default: unbounded (the branch ends where the strides fail).",
        opt.Range(opt.Number()),
        None,
    )
    max_points: int = opt.param("Branch points per direction.", opt.Count(10000, low=2), 60)
    step: float = opt.param(
        "Initial scaled arclength step (the parameter in units of 0.1 rad or 10% of its value).",
        _POS,
        0.05,
    )

    def check_model(self, model: Any) -> opt.Refusals:
        yield from super().check_model(model)
        if model.damping == 0 and self.parameter in ("b", "decompression_stiffness"):
            yield (
                ("parameter",),
                (
                    f"{self.parameter} cannot vary on a lossless leg's fixed-energy family; "
                    "give model.b (a damped leg) or use touchdown_angle, k or energy"
                ),
            )
        if model.damping != 0 and self.parameter == "energy":
            yield ("parameter",), "energy families are those of a lossless leg: drop model.b"


def _family(ctx: StudyContext) -> tuple[Any, list[Any]]:
    from ..analysis.continuation import continue_branch

    o = ctx.options
    rm, fp = _start(ctx)
    if not fp.ok:
        return fp, []
    n = min(o.max_points, 12) if ctx.small else o.max_points
    bounds = (-math.inf, math.inf) if o.bounds is None else o.bounds
    kw = {"bounds": bounds, "max_points": n, "step": o.step}
    return fp, [continue_branch(rm, o.parameter, fp, direction=d, **kw) for d in (-1, 1)]


def branch_rows(branches: Sequence[Any]) -> list[dict[str, Any]]:
    """One row per branch point: both directions, the start once, in parameter order of travel."""
    rows: list[dict[str, Any]] = []
    for d, br in zip((-1, 1), branches, strict=True):
        folds, changes = set(br.folds), set(br.stability_changes)
        order = range(len(br) - 1, -1, -1) if d < 0 else range(1 if rows else 0, len(br))
        for i in order:
            mu = np.abs(br.multipliers[i])
            rows.append(
                {
                    br.parameter: float(br.values[i]),
                    "apex_height": float(br.apex[i, 0]),
                    "apex_speed": float(br.apex[i, 1]),
                    "max_abs_multiplier": float(mu.max()),
                    **{f"multiplier_{j}_abs": float(m) for j, m in enumerate(mu)},
                    "stable": bool(br.stable[i]),
                    "fold": i in folds,
                    "stability_change": i in changes,
                    "direction": d,
                }
            )
    return rows


@study("gait_family", ("slip",), GaitFamilyStudy)
def _run_family(ctx: StudyContext) -> StudyOutput:
    """a periodic gait continued along a parameter: folds, stability changes."""
    from ..analysis.continuation import plot_branches

    t0 = time.perf_counter()
    fp, branches = _family(ctx)
    wall = time.perf_counter() - t0
    if not fp.ok:
        return StudyOutput(fp.status, fp.reason, solver={"wall_time_s": wall})
    rows = branch_rows(branches)
    points = sum(len(b) for b in branches)
    solver = {
        "wall_time_s": wall,
        "points": points,
        "time_per_point_s": wall / points,
        "map_evaluations": sum(b.evaluations for b in branches),
        "ends": {str(d): [b.status, b.reason] for d, b in zip((-1, 1), branches, strict=True)},
        "folds": [v for b in branches for v in b.fold_values],
    }
    title = f"{ctx.options.method}: periodic gaits along {ctx.options.parameter}"
    return StudyOutput(
        "ok",
        "",
        solver=solver,
        tables={"branch": rows, "start": [_gait_row(fp)]},
        figures={"branch": plot_branches(branches, title=title)},
        extra={"start": _gait_row(fp), "small": ctx.small},
    )


# -- the stable region ------------------------------------------------------------------------
@opt.documented
@dataclass(frozen=True, kw_only=True)
class StableRegionStudy(opt.Schema):
    """``[study] type = "stable_region"``: Seyfarth 2002's self-stable region of the lossless
    leg (model.m, model.l0, model.g used; model.k replaced by the grid), docs/analysis.md."""

    method: str = opt.field_of(PeriodicGaitStudy, "method")  # declared once
    energy: float = opt.param("System energy m g y + m v^2 / 2.", _POS, 1784.8, unit="J")
    angle_of_attack: opt.Axis = axis(
        opt.Number(0.0, 90.0, low_open=True, high_open=True), 60.0, 78.0, 19,
        "Angle of attack alpha0, from the horizontal (90 deg - touchdown_angle).", "deg",
    )  # fmt: skip
    stiffness: opt.Axis = axis(_POS, 5000.0, 50000.0, 10, "Leg stiffness k.", "N/m")
    brute_force: tuple = opt.param(
        "Every n-th cell of [angle, stiffness] checked by perturbed runs on the exact model.",
        opt.Array(opt.Count(1000)),
        (3, 3),
    )
    n_strides: int = opt.param("Strides of each brute-force run.", opt.Count(10000, low=2), 100)
    check_brute_force: bool = opt.param("Run the brute-force check.", opt.Flag(), True)

    def check_model(self, model: Any) -> opt.Refusals:
        if model.damping != 0:
            yield ("type",), "the self-stable region is that of a lossless leg: drop model.b"
        if len(self.brute_force) != 2:
            yield ("brute_force",), "must be [every n-th angle, every n-th stiffness]"


def region_rows(region: Any, checked: dict[tuple[int, int], bool]) -> list[dict[str, Any]]:
    rows = []
    for i, k in enumerate(region.stiffness):
        for j, a in enumerate(region.angle_of_attack):
            mu = region.multiplier[i, j]
            row = {
                "angle_of_attack_deg": float(a),
                "k": float(k),
                "n_fixed_points": int(region.n_fixed[i, j]),
                "multiplier": _float(mu),
                "apex_height": _float(region.height[i, j]),
                "stable": bool(region.stable[i, j]),
            }
            # every row has the same columns: "" where the cell was not run by brute force
            bf = checked.get((i, j), "")
            row["brute_force_stable"] = bf
            row["agree"] = "" if bf == "" else bf == row["stable"]
            rows.append(row)
    return rows


def region_summary(region: Any) -> list[dict[str, Any]]:
    """Per stiffness: the stable angles of attack [deg] and the smallest |multiplier|."""
    out = []
    for i, k in enumerate(region.stiffness):
        a = region.angle_of_attack[region.stable[i]]
        mu = np.abs(region.multiplier[i])
        out.append(
            {
                "k": float(k),
                "stable_cells": int(a.size),
                "alpha0_min_deg": float(a.min()) if a.size else "nan",
                "alpha0_max_deg": float(a.max()) if a.size else "nan",
                "min_abs_multiplier": float(np.nanmin(mu)) if np.isfinite(mu).any() else "nan",
            }
        )
    return out


@study("stable_region", ("slip",), StableRegionStudy)
def _run_region(ctx: StudyContext) -> StudyOutput:
    """Seyfarth 2002: the self-stable region in (angle of attack, stiffness)."""
    from ..analysis.region import brute_force_stable, stable_region

    o, leg = ctx.options, ctx.model
    sn = 5 if ctx.small else None
    angles, ks = o.angle_of_attack.values(sn), o.stiffness.values(4 if ctx.small else None)
    model = {"m": leg.m, "l0": leg.l0, "g": leg.g}
    t0 = time.perf_counter()
    region = stable_region(angles, ks, energy=o.energy, method=o.method, **model)
    t_region = time.perf_counter() - t0
    checked: dict = {}
    if o.check_brute_force:
        for i in range(0, len(ks), o.brute_force[1]):
            for j in range(0, len(angles), o.brute_force[0]):
                checked[(i, j)] = brute_force_stable(
                    float(angles[j]), float(ks[i]), energy=o.energy, n_strides=o.n_strides,
                    **model,
                )  # fmt: skip
    rows = region_rows(region, checked)
    agree = [r["agree"] for r in rows if r["agree"] != ""]
    near = [
        r["agree"]
        for r in rows
        if r["agree"] != ""
        and not (isinstance(r["multiplier"], float) and abs(abs(r["multiplier"]) - 1) < 0.05)
    ]
    solver = {
        "cells": int(region.multiplier.size),
        "stable_cells": int(region.stable.sum()),
        "region_time_s": t_region,
        "time_per_cell_s": t_region / region.multiplier.size,
        "brute_force_cells": len(agree),
        "brute_force_agree": int(sum(agree)),
        "brute_force_agree_off_boundary": f"{sum(near)}/{len(near)}",
        "brute_force_time_s": time.perf_counter() - t0 - t_region,
    }
    status, reason = "ok", ""
    if len(near) != sum(near):
        status = "disagreement"
        reason = f"multipliers and brute force disagree on {len(near) - sum(near)} cells"
    summary = region_summary(region)
    return StudyOutput(
        status,
        reason,
        solver=solver,
        tables={"region": rows, "summary": summary},
        figures={"region": region.plot()},
        extra={"summary": summary, "small": ctx.small, "energy": o.energy},
    )


__all__ = [
    "PeriodicGaitStudy",
    "GaitFamilyStudy",
    "StableRegionStudy",
    "branch_rows",
    "region_rows",
    "region_summary",
]
