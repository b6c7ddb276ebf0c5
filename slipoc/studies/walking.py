"""Shahbazi 2017 s.6 walking-control studies for ``slipoc solve`` (``[model] type = "bslip"``).

``"walking_touchdown_policy"`` is Fig. 9 (the lossless walker under the touchdown-angle
policy (61) against every constant angle of a scan, over VLOs on energy levels) and
``"walking_energy_regulation"`` Fig. 10 (the damped walker under (61) and the stiffness
update (63), per damping ratio). Both run on the region-of-attraction engine
(:func:`slipoc.viability.walking_roa.fig9`, :func:`~slipoc.viability.walking_roa.fig10`;
docs/walking-control.md "Studies and their options", docs/viability.md); this module holds
the options and turns them into those calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..bslip import BSLIP
from ..control.walking import (
    ANGLE,
    POLICY_MAPS,
    THETA_MAX,
    EnergyRegulatorOptions,
    TouchdownPolicyOptions,
)
from ..control.walking_evaluation import walker_of
from ..errors import ProblemFileError
from ..figures.walking import fig9a_figure, fig9b_figure, fig10_figure
from ..models.inputs import POSITIVE, leg_lengths
from ..options import (
    Array,
    Axis,
    Count,
    Flag,
    Number,
    Refusals,
    Scaled,
    Schema,
    Table,
    _dotted,
    documented,
    field_of,
    param,
    rule_of,
)
from ..viability.walking_example import ExampleWalk, unreached_levels, unreached_point
from ..viability.walking_roa import fig9, fig10
from . import StudyContext, StudyOutput, Sweeping, axis, median, study

_RATIO = Number(0.0, 0.7)
#: The regulator's stiffness box, a rule of the model (EnergyRegulatorOptions').
_RULE = rule_of(EnergyRegulatorOptions, "stiffness_bounds")
_LEVELS = (806.0, 816.0, 826.0, 836.0, 846.0)


@documented
@dataclass(frozen=True, kw_only=True)
class ExamplePoint(Schema):
    """``example = {energy = ..., vlo_height = ...}``: the Fig. 9b / results.json run."""

    energy: float = param("Energy level E_v of the initial VLO.", POSITIVE, unit="J")
    vlo_height: float = param(
        "Initial VLO height (dy = 0; the speed follows from E_v).", POSITIVE, unit="m"
    )


def _vlo_reach(opts: _WalkingGrid, model: Any) -> Refusals:
    """The checks that need the model: the VLO heights lie in (0.05 l0, l0], every energy
    level reaches at least one of them, and the example point lies on its level.

    An energy level below the potential energy m g y + k (l0 - y)^2 / 2 at every height
    of the grid would add only unreachable rows: the study would run with no initial
    condition on it (and with none at all if no level reaches), so it is refused here,
    before anything runs, at the key that is wrong.
    """
    ax, ex = opts.vlo_height, opts.example
    for end in ("low", "high"):
        for _, message in leg_lengths(model, end, getattr(ax, end)):
            yield ("vlo_height", end), message
    for i, message in unreached_levels(model, opts.energies, ax.values()):
        yield ("energies", i), message
    bad = [(("example", *parts), m) for parts, m in leg_lengths(model, "vlo_height", ex.vlo_height)]
    yield from bad
    off = None if bad else unreached_point(model, ex.energy, ex.vlo_height)
    if off:
        yield ("example", "energy"), off


@dataclass(frozen=True, kw_only=True)
class _WalkingGrid(Sweeping):
    """What both walking studies scan: initial VLOs on energy levels, and an example run."""

    energies: tuple = param(
        # Strictly increasing: a level given twice would run twice and be drawn twice.
        "Energy levels E_v of the initial VLOs (E_v0, the regulated energy, for Fig. 10), "
        "increasing; each must reach at least one VLO height of the grid.",
        Array(POSITIVE, increasing=True),
        _LEVELS,
        unit="J",
    )
    vlo_height: Axis = axis(
        POSITIVE,
        0.90,
        1.0,
        21,
        "Initial VLO heights scanned on every level, in (0.05 l0, l0] (points below the "
        "level's reach are skipped).",
        "m",
    )
    n_steps: int = param(
        "Steps in a row that count as stable (Shahbazi 2017: 50).", Count(10000), 50
    )
    example: ExamplePoint = param(
        "The example run (Fig. 9b or 10, results.json vlo).",
        Table(ExamplePoint),
        ExamplePoint(energy=806.0, vlo_height=0.92),
    )

    def check_model(self, model: Any) -> Refusals:
        yield from _vlo_reach(self, model)


@documented
@dataclass(frozen=True, kw_only=True)
class TouchdownPolicyStudy(TouchdownPolicyOptions, _WalkingGrid):
    """``[study] type = "walking_touchdown_policy"``: Shahbazi 2017 Fig. 9 (lossless
    walker). The policy's own settings (``touchdown_angle_bounds``, ``map``, ``weights``,
    ...) are :class:`~slipoc.control.walking.TouchdownPolicyOptions`' fields."""

    constant_angles: Axis = axis(
        ANGLE,
        math.radians(0.1),
        THETA_MAX,
        250,
        "Constant touchdown angles of the uncontrolled walker, from "
        "the vertical (default: alpha = 89.9 ... 65.0 deg by 0.1 deg, "
        "Shahbazi 2017 footnote 8).",
        "rad",
    )

    def check_model(self, model: Any) -> Refusals:
        if model.damping != 0:
            yield (
                ("type",),
                "needs a lossless model (model.b = 0): Shahbazi 2017 s.6.1 walks "
                "without damping; walking_energy_regulation adds it",
            )
        yield from super().check_model(model)


@documented
@dataclass(frozen=True, kw_only=True)
class EnergyRegulationStudy(_WalkingGrid):
    """``[study] type = "walking_energy_regulation"``: Shahbazi 2017 Fig. 10 (damped walker)."""

    damping_ratios: tuple = param(
        "Damping ratios xi0 = b / (2 sqrt(m k)) (replace model.b), increasing.",
        Array(_RATIO, increasing=True),
        (0.05, 0.1, 0.2, 0.4),
    )
    map: str = field_of(TouchdownPolicyOptions, "map", "um_regulated")
    iterations: int = field_of(EnergyRegulatorOptions, "iterations")
    stiffness_max: float = param(
        "Upper bound of the updated stiffness, a multiple of k (the lower bound is "
        "EnergyRegulatorOptions' rule).",
        Number(1.0, low_open=True),
        _RULE.factors[1],
    )
    stiffness_reset: bool = param(
        "Start every step at the nominal k (else the updated stiffness carries over).", Flag(), True
    )
    example: ExamplePoint = field_of(
        _WalkingGrid, "example", ExamplePoint(energy=806.0, vlo_height=0.96)
    )
    example_damping: float = param("Damping ratio of the example run.", _RATIO, 0.1)


# -- the runs --------------------------------------------------------------------------------------
def _grid(o: _WalkingGrid, model: Any, small: bool) -> tuple[BSLIP, tuple[float, ...], Any]:
    """The lossless walker of the model, the energy levels and the VLO heights of the grid
    (``small``: two levels, three heights)."""
    # Loading a file already ran these checks (check_model); options built in Python
    # reach here unchecked, and must not run a grid without initial conditions either.
    for parts, message in _vlo_reach(o, model):
        raise ProblemFileError(message, _dotted(("study",) + tuple(parts)))
    levels = tuple(o.energies[::2][:2] if small else o.energies)
    case = {"m": model.m, "k": model.k, "l0": model.l0, "g": model.g}
    return walker_of(case), levels, o.vlo_height.values(3 if small else None)


def _table(rows: list[dict[str, Any]], model: Any, **constants: float) -> list[dict[str, Any]]:
    """A grid's table: its rows with the model and the study's settings beside them."""
    fixed = {"m": model.m, "k": model.k, "l0": model.l0, "g": model.g, **constants}
    return [{**r, **{k: float(v) for k, v in fixed.items()}} for r in rows]


def _policy(o: TouchdownPolicyStudy | EnergyRegulationStudy) -> TouchdownPolicyOptions:
    """The touchdown-angle policy (61) of a walking study: Fig. 9's own settings; for
    Fig. 10 the policy's defaults (Shahbazi 2017's angle interval) with the study's map
    and repetitions of (63)."""
    if isinstance(o, TouchdownPolicyOptions):
        return TouchdownPolicyOptions(**o.shared(TouchdownPolicyOptions))
    return TouchdownPolicyOptions(map=o.map, regulation_iterations=o.iterations)


def _regulator(o: EnergyRegulationStudy) -> EnergyRegulatorOptions:
    """Fig. 10's stiffness update (63): the rule's lower multiple of k, the study's upper."""
    bounds = Scaled(_RULE.of, _RULE.factors[0], o.stiffness_max)
    # stiffness_bounds is annotated as the resolved pair; a model rule is accepted too.
    return EnergyRegulatorOptions(stiffness_bounds=bounds, iterations=o.iterations)  # type: ignore[arg-type]


def _output(ex: ExampleWalk | None, n_steps: int, **kw: Any) -> StudyOutput:
    """A walking study's output: the example walk (``"ok"`` when it walks ``n_steps``),
    its target VLO at every step, and the study's solver, tables, figures and extra."""
    assert ex is not None  # (the studies always ask for their example point)
    y, dx, dy = ex.target
    return StudyOutput(
        "ok" if ex.run.n_completed >= n_steps else ex.run.status,
        ex.run.reason,
        "vlo",
        ex.run.events,
        kw.pop("inputs", ex.inputs),
        [{"y": y, "dx": dx, "dy": dy}] * len(ex.run.inputs),
        ex.run.results,
        **kw,
    )


@study("walking_touchdown_policy", ("bslip",), TouchdownPolicyStudy)
def _run_fig9(ctx: StudyContext) -> StudyOutput:
    """Shahbazi 2017 Fig. 9: touchdown-angle policy (61) against constant angles."""
    o, model = ctx.options, ctx.model
    w0, levels, heights = _grid(o, model, ctx.small)
    ax = o.constant_angles
    scan_n = min(ax.n, 26) if ctx.small else ax.n
    thetas = np.linspace(ax.low, ax.high, scan_n)
    policy = _policy(o)
    res = fig9(
        w0, levels, heights, thetas, n_steps=o.n_steps, policy=policy,
        example_point=(o.example.energy, o.example.vlo_height), **ctx.sweep_keywords("sweep_fig9"),
    )  # fmt: skip
    assert res.scan is not None  # (asked for with the example point)
    lo, hi = policy.touchdown_angle_bounds
    rows = _table(
        res.rows, model, n_steps=o.n_steps, map=POLICY_MAPS.index(policy.map_for(model)),
        theta_lo=lo, theta_hi=hi, scan_lo=ax.low, scan_hi=ax.high, scan_n=scan_n,
    )  # fmt: skip
    return _output(
        res.example,
        o.n_steps,
        solver={
            "sweep_wall_time_s": res.wall_s,
            "constant_angles": scan_n,
            "map": o.map,
            "decision_time_median_s": median(r["decision_time_median_s"] for r in res.reachable),
        },
        tables={"fig9": rows, "example_constant_scan": res.scan.rows()},
        figures={
            "fig9a": fig9a_figure(rows, levels, o.n_steps),
            "fig9b": fig9b_figure(res.example, res.scan.best, res.scan.best_alpha_deg),
        },
        extra={**res.summary(), "small": ctx.small},
    )


@study("walking_energy_regulation", ("bslip",), EnergyRegulationStudy)
def _run_fig10(ctx: StudyContext) -> StudyOutput:
    """Shahbazi 2017 Fig. 10: energy-regulating stiffness update (63)."""
    o, model = ctx.options, ctx.model
    ratios = tuple(o.damping_ratios)[1::2] if ctx.small else tuple(o.damping_ratios)
    w0, levels, heights = _grid(o, model, ctx.small)
    policy = _policy(o)
    res = fig10(
        w0, levels, heights, ratios, n_steps=o.n_steps, policy=policy, regulator=_regulator(o),
        stiffness_reset=o.stiffness_reset, **ctx.sweep_keywords("sweep_fig10"),
        example_point=(o.example.energy, o.example.vlo_height, o.example_damping),
    )  # fmt: skip
    lo, hi = policy.touchdown_angle_bounds
    rows = _table(
        res.rows, model, n_steps=o.n_steps, theta_lo=lo, theta_hi=hi,
        map=POLICY_MAPS.index(o.map), iterations=o.iterations, stiffness_max=o.stiffness_max,
        stiffness_reset=float(o.stiffness_reset),
    )  # fmt: skip
    points = res.points()
    return _output(
        res.example,
        o.n_steps,
        inputs=res.example_inputs(),
        solver={
            "sweep_wall_time_s": res.wall_s,
            "map": o.map,
            "iterations": o.iterations,
            "stiffness_reset": o.stiffness_reset,
        },
        tables={"fig10": points, "runs": rows},
        figures={"fig10": fig10_figure(points, levels, ratios)},
        extra={**res.summary(), "small": ctx.small},
    )


__all__ = ["TouchdownPolicyStudy", "EnergyRegulationStudy", "ExamplePoint"]
