"""Shahbazi 2017 Figs. 9-10 on the region-of-attraction engine (:func:`region_of_attraction`).

Shahbazi 2017 s.6 scans, on each energy level ``E_v = m dx^2/2 + k (l0 - y)^2/2 + m g y``,
the VLO states with ``dy = 0`` (a 1-D family in ``y``), walking each ``n`` steps:

:func:`fig9`
    the lossless walker under the touchdown-angle policy (61) (one engine run,
    :class:`~.controllers.WalkingPolicyFactory`) and with every constant angle of
    a scan (footnote 8; one engine run with the angle as a fixed-input axis), its
    best angle (most steps) and whether one walks ``n`` steps;
:func:`fig10`
    the damped walker under (61) and the stiffness update (63) regulating the
    initial VLO energy, with the damping ratio ``xi0`` as a plant axis.

Every walk is :func:`slipoc.closed_loop.run_closed_loop` on the exact model, so the
grids run on all cores or a Dask cluster and resume (:func:`slipoc.sim.sweep.sweep`).
:mod:`.walking_example` holds the studies' example walk (one such walk) and the checks
that an energy level reaches the grid's heights.
"""

from __future__ import annotations

import math
import pathlib
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..bslip import BSLIP
from ..closed_loop import ClosedLoopRun
from ..control.walking import (
    EnergyRegulatorOptions,
    TouchdownPolicyOptions,
)
from ..control.walking_evaluation import (
    largest_stable_damping,
    stable_per_level,
)
from .attraction import RegionOfAttraction, region_of_attraction
from .controllers import WalkingPolicyFactory
from .walking_example import (
    ConstantScan,
    ExampleWalk,
    constant_scan,
    example,
    example_inputs,
    example_walk,
    unreached_levels,
    unreached_point,
    vlo_energies,
)


def fig9_measure(cl: ClosedLoopRun | None, controller: Any) -> dict[str, float]:
    """The policy's median decision time [s] of a walk (a measure of the engine)."""
    times = [] if cl is None else [d.info["solve_time_s"] for d in cl.decisions]
    return {"decision_time_median_s": float(np.median(times)) if times else math.nan}


def fig10_measure(cl: ClosedLoopRun | None, controller: Any) -> dict[str, float | int]:
    """Of a regulated walk (Shahbazi 2017 (63)): the last VLO's energy error [J] from the
    regulated ``E_v0``, the mean updated stiffness [N/m], how many updates were clipped."""
    if cl is None:
        return {"energy_error_last": math.nan, "stiffness_mean": math.nan, "stiffness_clipped": 0}
    last = cl.run.events[-1]
    w = controller.walker
    ks = controller.stiffness_decisions
    e0 = controller.inner.regulator.target_energy
    return {
        "energy_error_last": w.vlo_energy(last.y, last.dx, last.dy) - e0,
        "stiffness_mean": float(np.mean([d.stiffness for d in ks])) if ks else math.nan,
        "stiffness_clipped": sum(d.status == "clipped" for d in ks),
    }


def fig10_measure_carried(cl: ClosedLoopRun | None, controller: Any) -> dict[str, float | int]:
    """:func:`fig10_measure` of a walk whose updated stiffness carries over
    (``stiffness_reset=False``): the last VLO's energy at the stiffness the next step
    starts with (that of the last completed step's update, as
    :func:`slipoc.control.walking.walk` takes it)."""
    out = fig10_measure(cl, controller)
    if cl is None or len(cl.run.events) < 2:
        return out
    last = cl.run.events[-1]
    k = cl.run.inputs[len(cl.run.events) - 2]["stiffness_after_bottom"]
    e0 = controller.inner.regulator.target_energy
    carried = controller.walker.replace(k=k)  # walk()'s plant after the last update
    out["energy_error_last"] = carried.vlo_energy(last.y, last.dx, last.dy) - e0
    return out


def _out(out: Any, name: str) -> pathlib.Path | None:
    return None if out is None else pathlib.Path(out) / name


@dataclass(frozen=True)
class Fig9:
    """Shahbazi 2017 Fig. 9 on a grid: ``rows`` one per initial VLO (energy slowest).

    A row: ``energy`` [J], ``y`` [m], ``dx`` [m/s] (NaN: the level does not reach ``y``);
    the walk under (61), ``controlled_steps``, ``_status``, ``_stable`` (0/1),
    ``decision_time_median_s``, ``controlled_wall_s``; the constant-angle scan's best
    angle ``best_theta`` [rad] (``best_alpha_deg`` from the horizontal) and its
    ``best_steps``, ``n_stable_angles``, ``uncontrolled_stable`` (0/1). ``controlled``
    and ``constant`` are the engine's two regions.
    """

    rows: list[dict[str, Any]]
    controlled: RegionOfAttraction
    constant: RegionOfAttraction
    wall_s: float
    example: ExampleWalk | None = None
    scan: ConstantScan | None = None

    @property
    def reachable(self) -> list[dict[str, Any]]:
        """The rows whose level reaches their height (the initial conditions)."""
        return [r for r in self.rows if math.isfinite(r["dx"])]

    def summary(self) -> dict[str, Any]:
        """Fig. 9a's counts: initial conditions, stable walks uncontrolled (some constant
        angle), controlled (61), both, and the same per energy level."""
        rs = self.reachable
        out: dict[str, Any] = {
            "initial_conditions": len(rs),
            "uncontrolled_stable": sum(r["uncontrolled_stable"] for r in rs),
            "controlled_stable": sum(r["controlled_stable"] for r in rs),
            "both_stable": sum(r["uncontrolled_stable"] and r["controlled_stable"] for r in rs),
            "per_level": stable_per_level(rs, ("uncontrolled_stable", "controlled_stable")),
        }
        ex, scan = self.example, self.scan
        if ex is not None and scan is not None:
            out["example"] = {
                **ex.start,
                "controlled_steps": ex.run.n_completed,
                "controlled_status": ex.run.status,
                "best_constant_alpha_deg": scan.best_alpha_deg,
                "best_constant_steps": int(scan.steps[scan.best_index]),
            }
        return out


def fig9(
    walker: BSLIP,
    energies: ArrayLike,
    heights: ArrayLike,
    thetas: ArrayLike,
    *,
    n_steps: int,
    policy: TouchdownPolicyOptions,
    example_point: tuple[float, float] | None = None,
    out: Any = None,
    **sweep_options: Any,
) -> Fig9:
    """Shahbazi 2017 Fig. 9: every initial VLO ``(energy [J], y [m])`` walked ``n_steps``
    under the policy (61) and with each constant angle of ``thetas`` [rad] (exact model).

    ``example_point`` ``(energy [J], y [m])``: Fig. 9b's walk under (61) from it, and
    its constant-angle scan (:func:`constant_scan`). ``out``: the resumable sweeps go to
    ``out/policy`` and ``out/constant``; the other keywords to :func:`region_of_attraction`.
    """
    t0 = time.perf_counter()
    common = dict(energies=energies, n_strides=n_steps, criterion="survive", **sweep_options)
    ctl = region_of_attraction(
        walker,
        heights,
        controller=WalkingPolicyFactory(policy),
        target="start",
        measure=fig9_measure,
        out=_out(out, "policy"),
        chunk_size=1,
        **common,
    )
    th = np.asarray(thetas, dtype=float)
    const = region_of_attraction(
        walker,
        heights,
        touchdown_angle=th,
        out=_out(out, "constant"),
        chunk_size=len(th),  # one initial VLO per chunk, as a policy walk
        **common,
    )
    steps = const.grid_of("strides").reshape(-1, len(th))
    c = ctl.columns
    rows = []
    for i, s in enumerate(steps):
        row: dict[str, Any] = {
            "energy": float(c["vlo_energy"][i]),
            "y": float(c["vlo_height"][i]),
            "dx": math.nan,
            "controlled_steps": int(c["strides"][i]),
            "controlled_status": str(c["status"][i]),
            "controlled_stable": int(ctl.inside.ravel()[i]),
            "best_theta": math.nan,
            "best_alpha_deg": math.nan,
            "best_steps": 0,
            "n_stable_angles": 0,
            "uncontrolled_stable": 0,
            "decision_time_median_s": float(c["decision_time_median_s"][i]),
            "controlled_wall_s": float(c["wall_s"][i]),
        }
        rows.append(row)
        if row["controlled_status"] == "unreachable":
            continue
        j = int(np.argmax(s))  # the first of the angles that walk the most steps
        row.update(
            dx=walker.level_speed(row["energy"], row["y"]),
            best_theta=float(th[j]),
            best_alpha_deg=90.0 - math.degrees(th[j]),
            best_steps=int(s[j]),
            n_stable_angles=int(np.sum(s >= n_steps)),
            uncontrolled_stable=int(s[j] >= n_steps),
        )
    wall = time.perf_counter() - t0
    if example_point is None:
        return Fig9(rows, ctl, const, wall)
    ex = example(walker, *example_point, n_steps, policy)
    y, v = ex.start["vlo_height"], ex.start["vlo_speed"]
    return Fig9(rows, ctl, const, wall, ex, constant_scan(walker, y, v, th, n_steps))


@dataclass(frozen=True)
class Fig10:
    """Shahbazi 2017 Fig. 10 on a grid: ``rows`` one per (initial VLO, damping ratio), xi0
    fastest: ``energy``, ``y``, ``xi0``, ``dx``, ``steps``, ``status``, ``stable`` (0/1)
    and :func:`fig10_measure`'s columns; ``region`` the engine's region."""

    rows: list[dict[str, Any]]
    region: RegionOfAttraction | None
    wall_s: float
    example: ExampleWalk | None = None

    def points(self) -> list[dict[str, Any]]:
        """Fig. 10's points: per initial VLO, the largest damping ratio with a stable walk."""
        return largest_stable_damping(self.rows)

    def per_damping_ratio(self) -> list[dict[str, Any]]:
        """Per damping ratio: the stable walks and the walks (reachable initial VLOs)."""
        return [
            {
                "xi0": xi,
                "stable": sum(int(r["stable"]) for r in self.rows if r["xi0"] == xi),
                "runs": sum(math.isfinite(r["dx"]) for r in self.rows if r["xi0"] == xi),
            }
            for xi in sorted({r["xi0"] for r in self.rows})
        ]

    def summary(self) -> dict[str, Any]:
        """Fig. 10's counts: the initial VLOs, the stable walks per damping ratio, and the
        example walk (its steps, status, VLO energy errors [J] and updated stiffnesses)."""
        out: dict[str, Any] = {
            "initial_conditions": sum(math.isfinite(p["dx"]) for p in self.points()),
            "stable_per_damping_ratio": self.per_damping_ratio(),
        }
        ex = self.example
        if ex is not None:
            out["example"] = {
                **ex.start,
                "steps": ex.run.n_completed,
                "status": ex.run.status,
                "vlo_energy_error": ex.energy_errors(),
                "stiffness": ex.stiffness,
            }
        return out

    def example_inputs(self) -> list[dict[str, Any]]:
        """The example walk's inputs, each with the VLO energy error [J] after its step."""
        if self.example is None:
            return []
        errors = self.example.energy_errors()[1:] + [math.nan]
        return [
            {**u, "vlo_energy_error_after": e}
            for u, e in zip(self.example.inputs, errors, strict=False)
        ]


def fig10(
    walker: BSLIP,
    energies: ArrayLike,
    heights: ArrayLike,
    damping_ratios: ArrayLike,
    *,
    n_steps: int,
    policy: TouchdownPolicyOptions,
    regulator: EnergyRegulatorOptions,
    stiffness_reset: bool = True,
    example_point: tuple[float, float, float] | None = None,
    out: Any = None,
    **sweep_options: Any,
) -> Fig10:
    """Shahbazi 2017 Fig. 10: every initial VLO walked ``n_steps`` by the walker with each
    damping ratio xi0 = b / (2 sqrt(m k)) under (61) and the stiffness update (63)
    regulating the initial VLO energy; every step starts at the nominal k.

    ``stiffness_reset=False`` carries the updated stiffness over to the next step (the
    closed loop's ``stiffness_reset``), and the last VLO's energy is then taken at the
    stiffness the next step would start with.
    ``example_point`` ``(energy [J], y [m], xi0)``: Fig. 10's example walk from it.
    """
    t0 = time.perf_counter()
    ex = None
    if example_point is not None:
        e, y, xi = example_point
        damped = walker.replace(b=2.0 * xi * math.sqrt(walker.m * walker.k))
        reg = regulator
        ex = example(damped, e, y, n_steps, policy, reg, stiffness_reset=stiffness_reset)
        ex.start["xi0"] = xi
    roa = region_of_attraction(
        walker,
        heights,
        energies=energies,
        parameters={"damping_ratio": damping_ratios},
        controller=WalkingPolicyFactory(policy, regulator),
        target="start",
        n_strides=n_steps,
        criterion="survive",
        measure=fig10_measure if stiffness_reset else fig10_measure_carried,
        out=out,
        chunk_size=1,
        stiffness_reset=stiffness_reset,
        **sweep_options,
    )
    c = roa.columns
    rows = []
    for i in range(roa.inside.size):
        e, y = float(c["vlo_energy"][i]), float(c["vlo_height"][i])
        rows.append(
            {
                "energy": e,
                "y": y,
                "xi0": float(c["damping_ratio"][i]),
                "dx": walker.level_speed(e, y),
                "steps": int(c["strides"][i]),
                "status": str(c["status"][i]),
                "stable": int(roa.inside.ravel()[i]),
                **{k: c[k][i].item() for k in fig10_measure(None, None)},
            }
        )
    return Fig10(rows, roa, time.perf_counter() - t0, ex)


__all__ = [
    "Fig9",
    "Fig10",
    "fig9",
    "fig10",
    "fig9_measure",
    "unreached_levels",
    "unreached_point",
    "fig10_measure",
    "ConstantScan",
    "ExampleWalk",
    "constant_scan",
    "example",
    "example_walk",
    "example_inputs",
    "vlo_energies",
]
