"""Shahbazi 2017 s.6 walking-control studies for ``slipoc solve`` (``[model] type = "bslip"``).

``"walking_touchdown_policy"`` (Shahbazi 2017 Fig. 9)
    On each energy level ``E_v = m dx^2/2 + k (l0 - y)^2/2 + m g y`` the VLO
    states with ``dy = 0`` form a 1-D family in ``y``. For each ``y`` of the
    grid: the uncontrolled walker with every constant angle of the scan
    (Shahbazi 2017 footnote 8: alpha 65-90 deg by 0.1 deg), its best angle (most
    steps) and whether one is stable (``>= n_steps`` steps in a row), and the
    walker under the touchdown-angle policy (61) on the PB map; both on the
    exact model. Fig. 9a: the domains; Fig. 9b: the example point's VLO
    heights and angles over the steps, controlled against the best constant
    angle.
``"walking_energy_regulation"`` (Shahbazi 2017 Fig. 10)
    The same grid for each damping ratio: the walker under (61) and the
    stiffness update (63); Fig. 10 marks, per initial condition, the largest
    damping ratio with a stable walk.

Grids run through :func:`slipoc.sim.sweep.sweep` (all cores, a progress bar,
resumable from ``<out>/sweep_*``). ``small`` keeps a handful of points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..control.walking import (
    ANGLE,
    POLICY_MAPS,
    THETA_MAX,
    EnergyRegulatorOptions,
    TouchdownPolicyOptions,
)
from ..options import (
    Array,
    Axis,
    AxisOf,
    Count,
    Flag,
    Number,
    Scaled,
    Schema,
    Table,
    documented,
    field_of,
    param,
)
from . import StudyOutput, StudyType, Sweeping, register, run_sweep

_POS = Number(0.0, low_open=True)
_RATIO = Number(0.0, 0.7)
#: The regulator's stiffness box, a rule of the model (EnergyRegulatorOptions').
_RULE = EnergyRegulatorOptions.stiffness_bounds
_LEVELS = (806.0, 816.0, 826.0, 836.0, 846.0)


@documented
@dataclass(frozen=True, kw_only=True)
class ExamplePoint(Schema):
    """``example = {energy = ..., vlo_height = ...}``: the Fig. 9b / results.json run."""

    energy: float = param("Energy level E_v of the initial VLO.", _POS, unit="J")
    vlo_height: float = param(
        "Initial VLO height (dy = 0; the speed follows from E_v).", _POS, unit="m"
    )


def _axis(kind, low, high, n, doc, unit=""):
    return param(doc, AxisOf(kind), Axis(low=low, high=high, n=n), unit=unit)


def _energies(doc):
    # Strictly increasing: a level given twice would run twice and be drawn twice.
    return param(doc, Array(_POS, increasing=True), _LEVELS, unit="J")


def _vlo_reach(opts, model):
    """The checks that need the model: the VLO heights lie in (0.05 l0, l0], every energy
    level reaches at least one of them, and the example point lies on its level.

    An energy level below the potential energy m g y + k (l0 - y)^2 / 2 at every height
    of the grid would add only unreachable rows: the study would run with no initial
    condition on it (and with none at all if no level reaches), so it is refused here,
    before anything runs, at the key that is wrong.
    """
    from ..models.walking import vlo_energy

    lo = model.collapse_length  # a VLO leg must be longer
    ax = opts.vlo_height
    if ax.low <= lo:
        yield ("vlo_height", "low"), f"out of range: must be above 0.05 model.l0 = {lo:g}"
    if ax.high > model.l0:
        yield ("vlo_height", "high"), f"must be at most model.l0 = {model.l0:g}"
    heights = ax.values()

    def potential(y):
        return vlo_energy(float(y), 0.0, 0.0, model.m, model.k, model.l0, model.g)

    lowest = min(potential(y) for y in heights)
    for i, e in enumerate(opts.energies):
        if not any(e > potential(y) for y in heights):
            yield (
                ("energies", i),
                (
                    f"the energy level {e:g} J reaches none of the {len(heights)} VLO heights "
                    f"of vlo_height (it must exceed the potential energy there, at least "
                    f"{lowest:.6g} J): the level would have no initial condition"
                ),
            )
    ex = opts.example
    if not lo < ex.vlo_height <= model.l0:
        yield (
            ("example", "vlo_height"),
            (f"out of range: must be in ({lo:g}, {model.l0:g}] (0.05 model.l0, model.l0]"),
        )
    elif not ex.energy > potential(ex.vlo_height):
        yield (
            ("example", "energy"),
            (
                f"the level {ex.energy:g} J does not reach the VLO height {ex.vlo_height:g} m "
                f"(it needs more than {potential(ex.vlo_height):.6g} J)"
            ),
        )


@documented
@dataclass(frozen=True, kw_only=True)
class TouchdownPolicyStudy(TouchdownPolicyOptions, Sweeping):
    """``[study] type = "walking_touchdown_policy"``: Shahbazi 2017 Fig. 9 (lossless
    walker). The policy's own settings (``touchdown_angle_bounds``, ``map``, ``weights``,
    ...) are :class:`~slipoc.control.walking.TouchdownPolicyOptions`' fields."""

    energies: tuple = _energies(
        "Energy levels E_v of the initial VLOs, increasing; each "
        "must reach at least one VLO height of the grid."
    )
    vlo_height: Axis = _axis(
        _POS,
        0.90,
        1.0,
        21,
        "Initial VLO heights scanned on every "
        "level, in (0.05 l0, l0] (points below the level's reach are "
        "skipped).",
        "m",
    )
    constant_angles: Axis = _axis(
        ANGLE,
        math.radians(0.1),
        THETA_MAX,
        250,
        "Constant touchdown angles of the uncontrolled walker, from "
        "the vertical (default: alpha = 89.9 ... 65.0 deg by 0.1 deg, "
        "Shahbazi 2017 footnote 8).",
        "rad",
    )
    n_steps: int = param(
        "Steps in a row that count as stable (Shahbazi 2017: 50).", Count(10000), 50
    )
    example: ExamplePoint = param(
        "The example run (Fig. 9b, results.json vlo).",
        Table(ExamplePoint),
        ExamplePoint(energy=806.0, vlo_height=0.92),
    )

    def check_model(self, model):
        if model.damping != 0:
            yield (
                ("type",),
                (
                    "needs a lossless model (model.b = 0): Shahbazi 2017 s.6.1 walks "
                    "without damping; walking_energy_regulation adds it"
                ),
            )
        yield from _vlo_reach(self, model)


@documented
@dataclass(frozen=True, kw_only=True)
class EnergyRegulationStudy(Sweeping):
    """``[study] type = "walking_energy_regulation"``: Shahbazi 2017 Fig. 10 (damped walker)."""

    energies: tuple = _energies(
        "Energy levels E_v0 of the initial VLOs (the regulated "
        "energy), increasing; each must reach at least one VLO "
        "height of the grid."
    )
    vlo_height: Axis = _axis(
        _POS, 0.90, 1.0, 21, "Initial VLO heights scanned on every level, in (0.05 l0, l0].", "m"
    )
    damping_ratios: tuple = param(
        "Damping ratios xi0 = b / (2 sqrt(m k)) (replace model.b), increasing.",
        Array(_RATIO, increasing=True),
        (0.05, 0.1, 0.2, 0.4),
    )
    n_steps: int = param("Steps in a row that count as stable.", Count(10000), 50)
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
    example: ExamplePoint = param(
        "The example run (results.json vlo).",
        Table(ExamplePoint),
        ExamplePoint(energy=806.0, vlo_height=0.96),
    )
    example_damping: float = param("Damping ratio of the example run.", _RATIO, 0.1)

    def check_model(self, model):
        yield from _vlo_reach(self, model)


# -- shared pieces ---------------------------------------------------------------------------------
def level_speed(walker, energy: float, y: float) -> float:
    """Forward VLO speed [m/s] with ``dy = 0`` at height ``y`` on the level ``energy``; NaN
    where the level is below the potential energy there."""
    pot = walker.vlo_energy(y, 0.0)
    return math.sqrt(2.0 * (energy - pot) / walker.m) if energy > pot else math.nan


def _walker(case, xi=0.0):
    from ..bslip import BSLIP

    b = 2.0 * xi * math.sqrt(case["m"] * case["k"])
    return BSLIP(case["m"], case["k"], case["l0"], b, case["g"])


def _cases(o, model, small, extra_axes=None):
    from ..errors import ProblemFileError
    from ..options import _dotted
    from ..sim.sweep import grid

    # Loading a file already ran these checks (check_model); options built in Python
    # reach here unchecked, and must not run a grid without initial conditions either.
    for parts, message in _vlo_reach(o, model):
        raise ProblemFileError(message, _dotted(("study",) + tuple(parts)))
    levels = o.energies[::2][:2] if small else o.energies
    heights = o.vlo_height.values(3 if small else None)
    axes = {"energy": levels, "y": heights}
    axes.update(extra_axes or {})
    return grid(**axes), {"m": model.m, "k": model.k, "l0": model.l0, "g": model.g}


#: How the walking grids run: one initial condition per chunk (a walk takes seconds).
_GRID = {"chunk_size": 1, "unit": "initial conditions"}


def _policy(o) -> TouchdownPolicyOptions:
    """The touchdown-angle policy (61) of a walking study: Fig. 9's own settings; for
    Fig. 10 the policy's defaults (Shahbazi 2017's angle interval) with the study's map
    and repetitions of (63)."""
    if isinstance(o, TouchdownPolicyOptions):
        return TouchdownPolicyOptions(**o.shared(TouchdownPolicyOptions))
    return TouchdownPolicyOptions(map=o.map, regulation_iterations=o.iterations)


def _regulator(o) -> EnergyRegulatorOptions:
    """Fig. 10's stiffness update (63): the rule's lower multiple of k, the study's upper."""
    bounds = Scaled(_RULE.of, _RULE.factors[0], o.stiffness_max)
    return EnergyRegulatorOptions(stiffness_bounds=bounds, iterations=o.iterations)


# -- Fig. 9 ----------------------------------------------------------------------------------------
def constant_angle_steps(walker, y, v, thetas, n_steps) -> np.ndarray:
    """Steps in a row [count] of the uncontrolled walker for each constant angle (exact)."""
    out = np.zeros(len(thetas), dtype=int)
    for j, th in enumerate(thetas):
        out[j] = len(walker.simulate(n_steps, y, v, float(th)).events) - 1
    return out


def fig9_row(policy: TouchdownPolicyOptions, case) -> dict:
    """One initial condition of Fig. 9 under ``policy`` (a :func:`~slipoc.sim.sweep.sweep`
    row, with the policy bound by :func:`functools.partial`)."""
    from ..control.walking import TouchdownPolicy, walk

    w = _walker(case)
    y, n = case["y"], int(case["n_steps"])
    v = level_speed(w, case["energy"], y)
    row = {
        "dx": v,
        "controlled_steps": 0,
        "controlled_status": "unreachable",
        "controlled_stable": 0,
        "best_theta": math.nan,
        "best_alpha_deg": math.nan,
        "best_steps": 0,
        "n_stable_angles": 0,
        "uncontrolled_stable": 0,
        "decision_time_median_s": math.nan,
    }
    if not math.isfinite(v):
        return row
    t0 = time.perf_counter()
    r = walk(w, n, y, v, policy=TouchdownPolicy(w, policy))
    times = [d.solve_time for d in r.decisions if d is not None]
    row.update(
        controlled_steps=r.n_steps,
        controlled_status=r.status,
        controlled_stable=int(r.stable(n)),
        decision_time_median_s=float(np.median(times)),
        controlled_wall_s=time.perf_counter() - t0,
    )
    thetas = np.linspace(case["scan_lo"], case["scan_hi"], int(case["scan_n"]))
    steps = constant_angle_steps(w, y, v, thetas, n)
    j = int(np.argmax(steps))
    row.update(
        best_theta=float(thetas[j]),
        best_alpha_deg=90.0 - math.degrees(thetas[j]),
        best_steps=int(steps[j]),
        n_stable_angles=int(np.sum(steps >= n)),
        uncontrolled_stable=int(steps[j] >= n),
    )
    return row


def _levels_figure(rows, energies, stable_keys, title):
    """Fig. 9a / 10: the level curves (dashed) in the (y, dx) plane and the stable points."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax = fig.subplots()
    for e in energies:
        rs = sorted(
            (r for r in rows if r["energy"] == e and math.isfinite(r["dx"])), key=lambda r: r["y"]
        )
        if not rs:
            continue
        ax.plot([r["y"] for r in rs], [r["dx"] for r in rs], "k--", lw=0.8)
        ax.annotate(
            f"{e:g} J",
            (rs[-1]["y"], rs[-1]["dx"]),
            fontsize=7,
            xytext=(3, 0),
            textcoords="offset points",
        )
        for _key, style in stable_keys:
            pts = [r for r in rs if style["select"](r)]
            ax.plot(
                [r["y"] for r in pts],
                [r["dx"] for r in pts],
                linestyle="none",
                **style["kw"],
                label=style["label"] if e == energies[0] else None,
            )
    ax.set_xlabel("initial VLO height y [m]")
    ax.set_ylabel("initial VLO speed dx [m/s] (dy = 0)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return fig


def fig9a_figure(rows, energies, n):
    keys = [
        (
            "u",
            {
                "select": lambda r: r["uncontrolled_stable"],
                "label": f"uncontrolled: a constant angle walks >= {n} steps",
                "kw": {"marker": "o", "ms": 9, "mfc": "none", "color": "tab:blue"},
            },
        ),
        (
            "c",
            {
                "select": lambda r: r["controlled_stable"],
                "label": f"controlled by (61) on the PB map: >= {n} steps",
                "kw": {"marker": ".", "ms": 8, "color": "tab:red"},
            },
        ),
    ]
    return _levels_figure(
        rows,
        list(energies),
        keys,
        "Shahbazi 2017 Fig. 9a: stable initial conditions (dashed: the energy levels)",
    )


def fig9b_figure(ctrl, best, best_alpha):
    """Fig. 9b: VLO heights and touchdown angles over the steps, controlled against constant."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for run, lab, st in (
        (ctrl.run, "controlled (61)", "o-"),
        (best.run if best is not None else None, f"constant alpha = {best_alpha:.1f} deg", "s--"),
    ):
        if run is None:
            continue
        a1.plot(range(len(run.events)), [e.y for e in run.events], st, ms=3, label=lab)
        a2.plot(
            range(len(run.inputs)),
            [90 - math.degrees(u["touchdown_angle"]) for u in run.inputs],
            st,
            ms=3,
            label=lab,
        )
    a1.set_ylabel("VLO height y [m]")
    a2.set_ylabel("touchdown angle alpha [deg]\n(from the horizontal)")
    a2.set_xlabel("step")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Shahbazi 2017 Fig. 9b: the example point", fontsize=10)
    return fig


def _example(ctx, o, regulate: bool):
    """The example run, controlled; for Fig. 9 also its best constant angle (full scan)."""
    from ..control.walking import EnergyRegulator, TouchdownPolicy, walk

    model = ctx.model
    xi = o.example_damping if regulate else 0.0
    w = _walker({"m": model.m, "k": model.k, "l0": model.l0, "g": model.g}, xi)
    y = o.example.vlo_height
    v = level_speed(w, o.example.energy, y)
    if not math.isfinite(v):
        from ..errors import InvalidParameterError

        raise InvalidParameterError(
            "study.example", o.example.to_dict(), "a VLO height the energy level reaches"
        )
    reg = EnergyRegulator(w, w.vlo_energy(y, v), _regulator(o)) if regulate else None
    popt = _policy(o)
    ctrl = walk(
        w,
        o.n_steps,
        y,
        v,
        policy=TouchdownPolicy(w, popt),
        regulator=reg,
        stiffness_reset=getattr(o, "stiffness_reset", True),
    )
    return w, y, v, ctrl


def _inputs(ctrl):
    out = []
    for u, d in zip(ctrl.run.inputs, ctrl.decisions, strict=False):
        row = dict(u)
        if d is not None:
            row.update(
                alpha=d.alpha,
                decision_status=d.status,
                predicted_cost=d.cost,
                decision_time_s=d.solve_time,
            )
        out.append(row)
    return out


def _run_fig9(ctx) -> StudyOutput:
    o, model = ctx.options, ctx.model
    cases, constants = _cases(o, model, ctx.small)
    ax = o.constant_angles
    scan_n = min(ax.n, 26) if ctx.small else ax.n
    policy = _policy(o)
    lo, hi = policy.touchdown_angle_bounds
    constants.update(n_steps=o.n_steps, map=POLICY_MAPS.index(policy.map_for(model)))
    constants.update(theta_lo=lo, theta_hi=hi, scan_lo=ax.low, scan_hi=ax.high, scan_n=scan_n)
    t0 = time.perf_counter()
    row = partial(fig9_row, policy)
    _, rows = run_sweep(ctx, row, cases, constants, **_GRID, workers=o.workers, name="sweep_fig9")
    wall = time.perf_counter() - t0
    w, y, v, ctrl = _example(ctx, o, regulate=False)
    thetas = np.linspace(ax.low, ax.high, scan_n)
    steps = constant_angle_steps(w, y, v, thetas, o.n_steps)
    j = int(np.argmax(steps))
    best = _walk_constant(w, o.n_steps, y, v, float(thetas[j]))
    best_alpha = 90.0 - math.degrees(thetas[j])
    reachable = [r for r in rows if math.isfinite(r["dx"])]
    summary = {
        "initial_conditions": len(reachable),
        "uncontrolled_stable": sum(r["uncontrolled_stable"] for r in reachable),
        "controlled_stable": sum(r["controlled_stable"] for r in reachable),
        "both_stable": sum(r["uncontrolled_stable"] and r["controlled_stable"] for r in reachable),
        "per_level": _per_level(reachable, ("uncontrolled_stable", "controlled_stable")),
        "example": {
            "energy": o.example.energy,
            "vlo_height": y,
            "vlo_speed": v,
            "controlled_steps": ctrl.n_steps,
            "controlled_status": ctrl.status,
            "best_constant_alpha_deg": best_alpha,
            "best_constant_steps": int(steps[j]),
        },
        "small": ctx.small,
    }
    solver = {
        "sweep_wall_time_s": wall,
        "constant_angles": scan_n,
        "map": o.map,
        "decision_time_median_s": _median(r["decision_time_median_s"] for r in reachable),
    }
    status = "ok" if ctrl.stable(o.n_steps) else ctrl.status
    figs = {
        "fig9a": fig9a_figure(rows, o.energies[::2][:2] if ctx.small else o.energies, o.n_steps),
        "fig9b": fig9b_figure(ctrl, best, best_alpha),
    }
    return StudyOutput(
        status,
        ctrl.run.reason,
        "vlo",
        ctrl.run.events,
        _inputs(ctrl),
        [{"y": ctrl.target[0], "dx": ctrl.target[1], "dy": ctrl.target[2]}] * len(ctrl.run.inputs),
        ctrl.run.results,
        solver,
        {
            "fig9": rows,
            "example_constant_scan": [
                {"theta": float(t), "alpha_deg": 90 - math.degrees(t), "steps": int(s)}
                for t, s in zip(thetas, steps, strict=False)
            ],
        },
        figs,
        summary,
    )


def _walk_constant(w, n, y, v, th):
    from ..control.walking import walk

    return walk(w, n, y, v, touchdown_angle=th)


def _median(values):
    v = [x for x in values if math.isfinite(x)]
    return float(np.median(v)) if v else None


def _per_level(rows, keys):
    out = []
    for e in sorted({r["energy"] for r in rows}):
        rs = [r for r in rows if r["energy"] == e]
        out.append(
            {
                "energy": e,
                "initial_conditions": len(rs),
                **{k: sum(int(r[k]) for r in rs) for k in keys},
            }
        )
    return out


# -- Fig. 10 ---------------------------------------------------------------------------------------
def fig10_row(policy: TouchdownPolicyOptions, regulator: EnergyRegulatorOptions, case) -> dict:
    """One (initial condition, damping ratio) of Fig. 10 (a sweep row; the options bound
    by :func:`functools.partial`)."""
    from ..control.walking import EnergyRegulator, TouchdownPolicy, walk

    w = _walker(case, case["xi0"])
    y, n = case["y"], int(case["n_steps"])
    v = level_speed(w, case["energy"], y)
    row = {
        "dx": v,
        "steps": 0,
        "status": "unreachable",
        "stable": 0,
        "energy_error_last": math.nan,
        "stiffness_mean": math.nan,
        "stiffness_clipped": 0,
    }
    if not math.isfinite(v):
        return row
    e0 = w.vlo_energy(y, v)
    r = walk(
        w,
        n,
        y,
        v,
        policy=TouchdownPolicy(w, policy),
        regulator=EnergyRegulator(w, e0, regulator),
        stiffness_reset=bool(case["stiffness_reset"]),
    )
    ks = [d.stiffness for d in r.stiffness]
    row.update(
        steps=r.n_steps,
        status=r.status,
        stable=int(r.stable(n)),
        energy_error_last=r.energies[-1] - e0,
        stiffness_mean=float(np.mean(ks)) if ks else math.nan,
        stiffness_clipped=sum(d.status == "clipped" for d in r.stiffness),
    )
    return row


def fig10_figure(points, energies, ratios):
    """Fig. 10: per initial condition, the largest damping ratio with a stable walk."""
    colours = ["tab:green", "tab:blue", "tab:orange", "tab:red", "tab:purple", "tab:brown"]
    markers = ["o", "s", "^", "D", "v", "P"]
    keys = []
    for i, xi in enumerate(sorted(ratios)):
        keys.append(
            (
                xi,
                {
                    "select": (lambda r, xi=xi: r["xi_max"] == xi),
                    "label": f"largest stable xi0 = {xi:g}",
                    "kw": {"marker": markers[i % 6], "ms": 7, "color": colours[i % 6]},
                },
            )
        )
    return _levels_figure(
        points,
        list(energies),
        keys,
        "Shahbazi 2017 Fig. 10: energy-regulated walking (63), stable initial conditions",
    )


def _run_fig10(ctx) -> StudyOutput:
    o, model = ctx.options, ctx.model
    ratios = tuple(o.damping_ratios)[1::2] if ctx.small else tuple(o.damping_ratios)
    cases, constants = _cases(o, model, ctx.small, {"xi0": ratios})
    policy, regulator = _policy(o), _regulator(o)
    lo, hi = policy.touchdown_angle_bounds
    constants.update(n_steps=o.n_steps, theta_lo=lo, theta_hi=hi, map=POLICY_MAPS.index(o.map))
    constants.update(iterations=o.iterations, stiffness_max=o.stiffness_max)
    constants.update(stiffness_reset=float(o.stiffness_reset))
    t0 = time.perf_counter()
    row = partial(fig10_row, policy, regulator)
    _, rows = run_sweep(ctx, row, cases, constants, **_GRID, workers=o.workers, name="sweep_fig10")
    wall = time.perf_counter() - t0
    points = []
    for e, y in sorted({(r["energy"], r["y"]) for r in rows}):
        rs = [r for r in rows if r["energy"] == e and r["y"] == y]
        ok = [r["xi0"] for r in rs if r["stable"]]
        points.append(
            {
                "energy": e,
                "y": y,
                "dx": rs[0]["dx"],
                "xi_max": max(ok) if ok else math.nan,
                **{f"steps_xi{r['xi0']:g}": r["steps"] for r in rs},
            }
        )
    w, y, v, ctrl = _example(ctx, o, regulate=True)
    levels = o.energies[::2][:2] if ctx.small else o.energies
    reach = [p for p in points if math.isfinite(p["dx"])]
    per_xi = [
        {
            "xi0": xi,
            "stable": sum(int(r["stable"]) for r in rows if r["xi0"] == xi),
            "runs": sum(math.isfinite(r["dx"]) for r in rows if r["xi0"] == xi),
        }
        for xi in ratios
    ]
    ex_e = [e - ctrl.target_energy for e in ctrl.energies]
    summary = {
        "initial_conditions": len(reach),
        "stable_per_damping_ratio": per_xi,
        "example": {
            "energy": o.example.energy,
            "vlo_height": y,
            "vlo_speed": v,
            "xi0": o.example_damping,
            "steps": ctrl.n_steps,
            "status": ctrl.status,
            "vlo_energy_error": ex_e,
            "stiffness": [d.stiffness for d in ctrl.stiffness],
        },
        "small": ctx.small,
    }
    solver = {
        "sweep_wall_time_s": wall,
        "map": o.map,
        "iterations": o.iterations,
        "stiffness_reset": o.stiffness_reset,
    }
    status = "ok" if ctrl.stable(o.n_steps) else ctrl.status
    inputs = _inputs(ctrl)
    for u, e in zip(inputs, ex_e[1:] + [math.nan], strict=False):
        u["vlo_energy_error_after"] = e
    return StudyOutput(
        status,
        ctrl.run.reason,
        "vlo",
        ctrl.run.events,
        inputs,
        [{"y": ctrl.target[0], "dx": ctrl.target[1], "dy": ctrl.target[2]}] * len(ctrl.run.inputs),
        ctrl.run.results,
        solver,
        {"fig10": points, "runs": rows},
        {"fig10": fig10_figure(points, levels, ratios)},
        summary,
    )


register(
    StudyType(
        "walking_touchdown_policy",
        ("bslip",),
        TouchdownPolicyStudy,
        _run_fig9,
        "Shahbazi 2017 Fig. 9: touchdown-angle policy (61) against constant angles",
    )
)
register(
    StudyType(
        "walking_energy_regulation",
        ("bslip",),
        EnergyRegulationStudy,
        _run_fig10,
        "Shahbazi 2017 Fig. 10: energy-regulating stiffness update (63)",
    )
)

__all__ = [
    "TouchdownPolicyStudy",
    "EnergyRegulationStudy",
    "ExamplePoint",
    "fig9_row",
    "fig10_row",
    "constant_angle_steps",
    "level_speed",
    "fig9a_figure",
    "fig9b_figure",
    "fig10_figure",
]
