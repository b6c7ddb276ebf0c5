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
:func:`example_walk` is one such walk, as the studies' example point.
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
from ..closed_loop import ClosedLoopRun, run_closed_loop
from ..control.walking import EnergyRegulatorOptions, TouchdownPolicyOptions
from .attraction import RegionOfAttraction, region_of_attraction
from .controllers import FixedInputs, WalkingPolicyFactory

#: closed-loop Decision status -> the policy's own (Shahbazi 2017 (61) minimiser) status.
_POLICY_STATUS = {"ok": "ok", "saturated": "at_bound", "failed": "failed"}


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


def fig9(
    walker: BSLIP,
    energies: ArrayLike,
    heights: ArrayLike,
    thetas: ArrayLike,
    *,
    n_steps: int,
    policy: TouchdownPolicyOptions,
    out: Any = None,
    **sweep_options: Any,
) -> Fig9:
    """Shahbazi 2017 Fig. 9: every initial VLO ``(energy [J], y [m])`` walked ``n_steps``
    under the policy (61) and with each constant angle of ``thetas`` [rad] (exact model).

    ``out``: the resumable sweeps go to ``out/policy`` and ``out/constant``; the other
    keywords to :func:`region_of_attraction`.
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
    return Fig9(rows, ctl, const, time.perf_counter() - t0)


@dataclass(frozen=True)
class Fig10:
    """Shahbazi 2017 Fig. 10 on a grid: ``rows`` one per (initial VLO, damping ratio), xi0
    fastest: ``energy``, ``y``, ``xi0``, ``dx``, ``steps``, ``status``, ``stable`` (0/1)
    and :func:`fig10_measure`'s columns; ``region`` the engine's region."""

    rows: list[dict[str, Any]]
    region: RegionOfAttraction
    wall_s: float


def fig10(
    walker: BSLIP,
    energies: ArrayLike,
    heights: ArrayLike,
    damping_ratios: ArrayLike,
    *,
    n_steps: int,
    policy: TouchdownPolicyOptions,
    regulator: EnergyRegulatorOptions,
    out: Any = None,
    **sweep_options: Any,
) -> Fig10:
    """Shahbazi 2017 Fig. 10: every initial VLO walked ``n_steps`` by the walker with each
    damping ratio xi0 = b / (2 sqrt(m k)) under (61) and the stiffness update (63)
    regulating the initial VLO energy; every step starts at the nominal k."""
    t0 = time.perf_counter()
    roa = region_of_attraction(
        walker,
        heights,
        energies=energies,
        parameters={"damping_ratio": damping_ratios},
        controller=WalkingPolicyFactory(policy, regulator),
        target="start",
        n_strides=n_steps,
        criterion="survive",
        measure=fig10_measure,
        out=out,
        chunk_size=1,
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
    return Fig10(rows, roa, time.perf_counter() - t0)


def example_walk(
    walker: BSLIP,
    y: float,
    v: float,
    n_steps: int,
    policy: TouchdownPolicyOptions | None = None,
    regulator: EnergyRegulatorOptions | None = None,
    *,
    touchdown_angle: float | None = None,
) -> tuple[ClosedLoopRun, Any]:
    """One walk of ``n_steps`` from the VLO ``(y [m], v [m/s], 0)`` towards it, as the
    engine runs it: under (61) (and (63) with ``regulator``), or with a constant
    ``touchdown_angle`` [rad]. Returns the run and its controller."""
    factory: Any = (
        FixedInputs(touchdown_angle)
        if touchdown_angle is not None
        else WalkingPolicyFactory(policy or TouchdownPolicyOptions(), regulator)
    )
    ctrl = factory(walker)
    start = (float(y), float(v), 0.0)
    return run_closed_loop(walker, ctrl, start, start, n_steps), ctrl


def example_inputs(cl: ClosedLoopRun) -> list[dict[str, Any]]:
    """The inputs of each step of a walk under (61) with the policy's decision beside them
    (the angle alpha from the horizontal [rad], the decision's status, predicted cost, time)."""
    out = []
    for u, d in zip(cl.run.inputs, cl.decisions, strict=False):
        out.append(
            {
                **u,
                "alpha": math.pi / 2 - u["touchdown_angle"],
                "decision_status": _POLICY_STATUS.get(d.status, d.status),
                "predicted_cost": d.info["cost"],
                "decision_time_s": d.info["solve_time_s"],
            }
        )
    return out


def vlo_energies(walker: BSLIP, cl: ClosedLoopRun) -> list[float]:
    """The VLO energies [J] of a walk at the nominal stiffness (every step starts at it)."""
    return [walker.vlo_energy(e.y, e.dx, e.dy) for e in cl.run.events]


__all__ = [
    "Fig9",
    "Fig10",
    "fig9",
    "fig10",
    "fig9_measure",
    "fig10_measure",
    "example_walk",
    "example_inputs",
    "vlo_energies",
]
