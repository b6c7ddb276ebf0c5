"""The runs behind Shahbazi 2017 Figs. 9 and 10: controlled and uncontrolled walks from
initial VLO states on energy levels, one row of numbers each.

Shahbazi 2017 s.6 scans, on each energy level ``E_v = m dx^2/2 + k (l0 - y)^2/2 + m g y``,
the VLO states with ``dy = 0`` (a 1-D family in ``y``): :func:`fig9_row` walks one of them
with every constant touchdown angle of a scan (the uncontrolled walker, Shahbazi 2017
footnote 8) and under the touchdown-angle policy (61); :func:`fig10_row` walks it damped,
under (61) and the energy-regulating stiffness update (63). Both are rows of
:func:`slipoc.sim.sweep.sweep` (a dict of numbers in, a dict out), so the grids run on all
cores; the options are bound with :func:`functools.partial`. They walk with
:func:`slipoc.control.walking.walk`; the studies run the same walks through the closed loop
on the region-of-attraction engine (:mod:`slipoc.viability.walking_roa`, whose results equal
these rows: tests/test_viability_engine.py), and keep :func:`fig10_row` for a stiffness
carried over from step to step, which the closed loop does not model:

>>> from functools import partial
>>> from slipoc.control.walking import TouchdownPolicyOptions
>>> row = partial(fig9_row, TouchdownPolicyOptions())   # doctest: +SKIP
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..bslip import BSLIP
from .walking import (
    EnergyRegulator,
    EnergyRegulatorOptions,
    TouchdownPolicy,
    TouchdownPolicyOptions,
    WalkingControlRun,
    walk,
)

__all__ = [
    "walker_of",
    "constant_angle_steps",
    "fig9_row",
    "fig10_row",
    "stable_per_level",
    "largest_stable_damping",
    "decision_inputs",
]

Case = Mapping[str, Any]


def walker_of(case: Case, xi: float = 0.0) -> BSLIP:
    """The bipedal SLIP of a case's ``m, k, l0, g`` with the damping ratio ``xi``
    (Shahbazi 2017's xi0 = b / (2 sqrt(m k)))."""
    b = 2.0 * xi * math.sqrt(case["m"] * case["k"])
    return BSLIP(case["m"], case["k"], case["l0"], b, case["g"])


def constant_angle_steps(
    walker: Any, y: float, v: float, thetas: Iterable[float], n_steps: int
) -> np.ndarray:
    """Steps in a row [count] of the uncontrolled walker from the VLO ``(y, v)`` for each
    constant touchdown angle of ``thetas`` [rad], at most ``n_steps`` (exact model)."""
    return np.array(
        [len(walker.simulate(n_steps, y, v, float(th)).events) - 1 for th in thetas], dtype=int
    )


def _start(case: Case, xi: float = 0.0) -> tuple[BSLIP, float, int, float]:
    """A case's walker, initial VLO height, stable step count and speed on its level."""
    w = walker_of(case, xi)
    return w, case["y"], int(case["n_steps"]), w.level_speed(case["energy"], case["y"])


def fig9_row(policy: TouchdownPolicyOptions, case: Case) -> dict[str, Any]:
    """One initial condition of Shahbazi 2017 Fig. 9 on the lossless walker.

    ``case`` holds the model (``m, k, l0, g``), the level and height (``energy, y``), the
    steps that count as stable (``n_steps``) and the constant-angle scan (``scan_lo``,
    ``scan_hi`` [rad], ``scan_n``). The row: the walk under ``policy`` (61) and the best
    constant angle of the scan (most steps), each ``*_stable`` when it walks ``n_steps``.
    """
    w, y, n, v = _start(case)
    row: dict[str, Any] = {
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


def fig10_row(
    policy: TouchdownPolicyOptions, regulator: EnergyRegulatorOptions, case: Case
) -> dict[str, Any]:
    """One (initial condition, damping ratio ``xi0``) of Shahbazi 2017 Fig. 10: the damped
    walker under the policy (61) and the stiffness update (63) regulating the initial VLO
    energy; ``case`` as :func:`fig9_row`'s, plus ``xi0`` and ``stiffness_reset`` (0/1)."""
    w, y, n, v = _start(case, case["xi0"])
    row: dict[str, Any] = {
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


def stable_per_level(rows: Sequence[Case], keys: Sequence[str]) -> list[dict[str, Any]]:
    """Per energy level (increasing): the initial conditions and how many of them each
    0/1 column of ``keys`` counts (Fig. 9's stable walks per level)."""
    out = []
    for e in sorted({r["energy"] for r in rows}):
        rs = [r for r in rows if r["energy"] == e]
        counts = {k: sum(int(r[k]) for r in rs) for k in keys}
        out.append({"energy": e, "initial_conditions": len(rs), **counts})
    return out


def largest_stable_damping(rows: Sequence[Case]) -> list[dict[str, Any]]:
    """Fig. 10's points from :func:`fig10_row`'s rows: per initial condition ``(energy, y)``
    the largest damping ratio with a stable walk (``xi_max``, NaN if none) and the steps
    walked at each ratio (``steps_xi<xi0>``)."""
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
    return points


def decision_inputs(ctrl: WalkingControlRun) -> list[dict[str, Any]]:
    """The inputs of each step of a controlled walk with the policy's decision beside them
    (the angle alpha from the horizontal, the decision's status, predicted cost and time)."""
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
