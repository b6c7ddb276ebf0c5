"""The example walks of Shahbazi 2017 Figs. 9b and 10, and where an energy level holds VLOs.

:func:`example_walk` is one walk of the region-of-attraction engine (a
:func:`slipoc.closed_loop.run_closed_loop` run of the walking B-SLIP under the policy (61),
with the stiffness update (63), or at a constant angle); :func:`example` the studies' example
point as an :class:`ExampleWalk`, :func:`constant_scan` its constant-angle scan (Shahbazi 2017
footnote 8). :func:`unreached_levels` and :func:`unreached_point` say where an energy level
``E_v`` holds no forward VLO (Shahbazi 2017 s.6: ``E_v`` must exceed the potential energy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._common import Run
from ..bslip import BSLIP
from ..closed_loop import ClosedLoopRun, run_closed_loop
from ..control.walking import (
    EnergyRegulatorOptions,
    TouchdownPolicyOptions,
)
from ..errors import InvalidParameterError
from ..models.walking import vlo_energy
from .controllers import FixedInputs, WalkingPolicyFactory

#: closed-loop Decision status -> the policy's own (Shahbazi 2017 (61) minimiser) status.
_POLICY_STATUS = {"ok": "ok", "saturated": "at_bound", "failed": "failed"}


def _potential(model: Any, y: float) -> float:
    """The VLO energy [J] at height ``y`` [m] at rest, m g y + k (l0 - y)^2 / 2."""
    return vlo_energy(float(y), 0.0, 0.0, model.m, model.k, model.l0, model.g)


def unreached_levels(model: Any, energies: Any, heights: Any) -> list[tuple[int, str]]:
    """The energy levels [J] that reach none of the VLO ``heights`` [m] (a level must
    exceed the potential energy at a height to hold a forward VLO there, Shahbazi 2017
    s.6), by index with the reason: on such a level a grid has no initial condition."""
    hs = list(heights)
    lowest = min(_potential(model, y) for y in hs)
    return [
        (
            i,
            f"the energy level {e:g} J reaches none of the {len(hs)} VLO heights "
            f"of vlo_height (it must exceed the potential energy there, at least "
            f"{lowest:.6g} J): the level would have no initial condition",
        )
        for i, e in enumerate(energies)
        if not any(e > _potential(model, y) for y in hs)
    ]


def unreached_point(model: Any, energy: float, y: float) -> str | None:
    """Why the level ``energy`` [J] holds no forward VLO at ``y`` [m], or None if it does."""
    if energy > _potential(model, y):
        return None
    return (
        f"the level {energy:g} J does not reach the VLO height {y:g} m "
        f"(it needs more than {_potential(model, y):.6g} J)"
    )


def example_walk(
    walker: BSLIP,
    y: float,
    v: float,
    n_steps: int,
    policy: TouchdownPolicyOptions | None = None,
    regulator: EnergyRegulatorOptions | None = None,
    *,
    touchdown_angle: float | None = None,
    stiffness_reset: bool = True,
) -> tuple[ClosedLoopRun, Any]:
    """One walk of ``n_steps`` from the VLO ``(y [m], v [m/s], 0)`` towards it, as the
    engine runs it: under (61) (and (63) with ``regulator``; ``stiffness_reset=False``
    carries its stiffness over), or with a constant ``touchdown_angle`` [rad]. Returns
    the run and its controller."""
    factory: Any = (
        FixedInputs(touchdown_angle)
        if touchdown_angle is not None
        else WalkingPolicyFactory(policy or TouchdownPolicyOptions(), regulator)
    )
    ctrl = factory(walker)
    start = (float(y), float(v), 0.0)
    run = run_closed_loop(walker, ctrl, start, start, n_steps, stiffness_reset=stiffness_reset)
    return run, ctrl


@dataclass(frozen=True)
class ExampleWalk:
    """A study's example walk: the plant's ``run``, the ``target`` VLO ``(y, dx, dy)``, the
    ``inputs`` of each step with the policy's decision beside them (the angle ``alpha``
    from the horizontal [rad], ``decision_status``, ``predicted_cost``,
    ``decision_time_s``), the VLO ``energies`` [J] (at the stiffness each step starts
    with), the updated ``stiffness`` [N/m] of each update (63), its ``target_energy`` [J]."""

    run: Run
    target: tuple[float, ...]
    inputs: list[dict[str, Any]]
    energies: list[float]
    stiffness: list[float]
    target_energy: float = math.nan
    start: dict[str, float] = field(default_factory=dict)

    def energy_errors(self) -> list[float]:
        """Each VLO's energy error [J] from the regulated ``E_v0`` (Shahbazi 2017 Fig. 10)."""
        return [e - self.target_energy for e in self.energies]


def example(
    walker: BSLIP,
    energy: float,
    y: float,
    n_steps: int,
    policy: TouchdownPolicyOptions,
    regulator: EnergyRegulatorOptions | None = None,
    *,
    stiffness_reset: bool = True,
) -> ExampleWalk:
    """The example walk of Figs. 9b and 10 from the VLO at height ``y`` [m] (dy = 0) on the
    level ``energy`` [J] under (61) (and (63) with ``regulator``, its stiffness carried
    over with ``stiffness_reset=False``): :func:`example_walk`. ``start`` records the VLO."""
    v = walker.level_speed(energy, y)
    if not math.isfinite(v):
        raise InvalidParameterError(
            "example", {"energy": energy, "vlo_height": y}, "a VLO height the energy level reaches"
        )
    start = {"energy": energy, "vlo_height": y, "vlo_speed": v}
    cl, c = example_walk(walker, y, v, n_steps, policy, regulator, stiffness_reset=stiffness_reset)
    e0 = math.nan if regulator is None else c.inner.regulator.target_energy
    ks = [d.stiffness for d in c.stiffness_decisions]
    energies = vlo_energies(walker, cl, carried=not stiffness_reset)
    return ExampleWalk(cl.run, cl.targets[0], example_inputs(cl), energies, ks, e0, start)


@dataclass(frozen=True)
class ConstantScan:
    """The uncontrolled walker from one VLO with each constant angle ``thetas`` [rad]:
    ``steps`` walked with each, and the walk ``best`` at the first angle with the most."""

    thetas: np.ndarray
    steps: np.ndarray
    best: ClosedLoopRun

    @property
    def best_index(self) -> int:
        return int(np.argmax(self.steps))

    @property
    def best_alpha_deg(self) -> float:
        """The best angle from the horizontal [deg] (Shahbazi 2017's alpha)."""
        return 90.0 - math.degrees(self.thetas[self.best_index])

    def rows(self) -> list[dict[str, Any]]:
        """A row per angle: ``theta`` [rad], ``alpha_deg``, ``steps``."""
        return [
            {"theta": float(t), "alpha_deg": 90 - math.degrees(t), "steps": int(s)}
            for t, s in zip(self.thetas, self.steps, strict=True)
        ]


def constant_scan(walker: BSLIP, y: float, v: float, thetas: Any, n_steps: int) -> ConstantScan:
    """Shahbazi 2017 footnote 8 from one VLO ``(y [m], v [m/s], 0)``: ``n_steps`` with each
    constant angle of ``thetas`` [rad], as the engine walks them (:func:`example_walk`)."""
    th = np.asarray(thetas, dtype=float)
    runs = [example_walk(walker, y, v, n_steps, touchdown_angle=float(t))[0] for t in th]
    steps = np.array([r.run.n_completed for r in runs], dtype=int)
    return ConstantScan(th, steps, runs[int(np.argmax(steps))])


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


def vlo_energies(walker: BSLIP, cl: ClosedLoopRun, carried: bool = False) -> list[float]:
    """The VLO energies [J] of a walk at the stiffness the step from each VLO starts with:
    the nominal one (every step starts at it), or, ``carried`` (``stiffness_reset=False``),
    the one the step before set (as :func:`slipoc.control.walking.walk` takes them)."""
    if not carried:
        return [walker.vlo_energy(e.y, e.dx, e.dy) for e in cl.run.events]
    ks = [walker.k] + [u["stiffness_after_bottom"] for u in cl.run.inputs]
    # ks has one more entry than the VLOs reached when the last step failed.
    pairs = zip(cl.run.events, ks, strict=False)
    return [walker.replace(k=k).vlo_energy(e.y, e.dx, e.dy) for e, k in pairs]


__all__ = [
    "ConstantScan",
    "ExampleWalk",
    "constant_scan",
    "example",
    "example_inputs",
    "example_walk",
    "unreached_levels",
    "unreached_point",
    "vlo_energies",
]
