"""slipoc's stride controllers behind the one closed-loop interface (:class:`Controller`).

:class:`Deadbeat` wraps :class:`~slipoc.control.DeadbeatController` (the
one-stride inverse of an apex return map, Ankarali 2010 s.5.2),
:class:`LinearDeadbeat` the linearised deadbeat law of Chen 2020 s.IV-A
(:class:`~slipoc.control.linearized_deadbeat.LinearizedDeadbeat`, after
Wensing & Orin 2013), and :class:`WalkingPolicy` the walking controllers of
Shahbazi 2017 s.6 (the touchdown-angle policy (61) at each VLO and, optionally,
the energy-regulating stiffness update (63) at each virtual bottom). Each
returns the controller's inputs unchanged, so a closed-loop run without
disturbances is the controller's own run (tests/test_closed_loop.py,
tests/test_closed_loop_walking.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.deadbeat import DeadbeatController, DeadbeatOptions
from ..control.linearized_deadbeat import LinearizedDeadbeat
from ..control.walking import (
    EnergyRegulator,
    EnergyRegulatorOptions,
    TouchdownPolicy,
    TouchdownPolicyOptions,
)
from ..errors import InvalidParameterError, SolveError
from ..results import EventState
from .api import Decision, Observation


class Deadbeat:
    """Deadbeat apex control on a return map, as a :class:`~.api.Controller`.

    Parameters
    ----------
    leg : slipoc.SLIP or DeadbeatController
        The model the controller plans on, or a built controller to wrap as it is
        (building one compiles its map: a sweep keeps one per process and runs each
        case through it; ``method`` and ``options`` are then its own).
    method : {"geyer", "damped", "improved", "exact"}, optional
        The apex return map it inverts (default ``"damped"``).
    options : DeadbeatOptions, optional
        Bounds and Newton settings (:class:`~slipoc.control.DeadbeatOptions`).

    ``info``: ``predicted`` (the map's next apex), ``residual``, ``iterations``,
    ``solve_time_s`` (the controller's own timing).
    """

    name = "deadbeat"

    def __init__(
        self, leg: Any, method: str | None = None, options: DeadbeatOptions | None = None
    ) -> None:
        if isinstance(leg, DeadbeatController):
            if options is not None:
                raise InvalidParameterError(
                    "options", options, "None with a DeadbeatController (it has its own)"
                )
            if method not in (None, leg.method):
                raise InvalidParameterError(
                    "method", method, f"the DeadbeatController's own ({leg.method!r})"
                )
            self.controller = leg
        else:
            self.controller = DeadbeatController(
                leg, "damped" if method is None else method, options
            )
        self.leg = self.controller.leg
        self.method = self.controller.method

    def reset(self) -> None:
        self.controller.reset()

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        s = self.controller.step(state.apex, tuple(np.asarray(target)[0]), state.ground_height)
        return Decision(
            dict(s.inputs),
            s.status,
            {
                "predicted": s.predicted,
                "residual": s.residual,
                "iterations": s.iterations,
                "solve_time_s": s.solve_time,
                "active_bounds": list(s.active_bounds),
            },
            s.reason,
        )


class LinearDeadbeat:
    """The linearised deadbeat law of Chen 2020 s.IV-A as a :class:`~.api.Controller`.

    ``u = u* - B^-1 A (x - x*)`` about the periodic gait through the target
    apex of the lossless leg (``m`` [kg], ``k`` [N/m], ``l0`` [m]); a new target
    builds (and caches) its gait and linearisation. No input bounds (as in the
    paper): where the law asks for ``k_d <= 0`` or ``|theta| >= pi/2`` the
    decision is ``"failed"`` with the law's inputs, and the plant refuses the stride.
    """

    name = "linearized_deadbeat"

    def __init__(self, m: float, k: float, l0: float, g: float = 9.81) -> None:
        self.m, self.k, self.l0, self.g = m, k, l0, g
        self._laws: dict[tuple[float, float], LinearizedDeadbeat] = {}

    def law(self, target: Any) -> LinearizedDeadbeat:
        """The linearised law about the periodic gait through ``target`` (cached)."""
        key = (float(target[0]), float(target[1]))
        if key not in self._laws:
            self._laws[key] = LinearizedDeadbeat(self.m, self.k, self.l0, key, self.g)
        return self._laws[key]

    def reset(self) -> None:
        return None

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        if state.ground_height != 0.0:
            raise InvalidParameterError(
                "ground_height", state.ground_height, "0 (the linearised law is about flat ground)"
            )
        try:
            law = self.law(np.asarray(target)[0])
        except SolveError as exc:
            raise InvalidParameterError("target", tuple(target[0]), f"reachable: {exc}") from exc
        u = law.inputs(*state.state)
        th, kd = u["touchdown_angle"], u["decompression_stiffness"]
        pred = law.x_star + law.predicted_error(state.state, u)
        good = kd > 0 and math.isfinite(kd) and abs(th) < math.pi / 2
        return Decision(
            u,
            "ok" if good else "failed",
            {"predicted": (float(pred[0]), float(pred[1]))},
            "" if good else f"the linear law asks for theta {th:.3g} rad, k_d {kd:.4g} N/m",
        )


#: TouchdownDecision status (Shahbazi 2017 (61) minimiser) -> closed-loop Decision status.
_POLICY_STATUS = {"ok": "ok", "at_bound": "saturated", "failed": "failed"}


class WalkingPolicy:
    """Shahbazi 2017 s.6's walking controllers as a :class:`~.api.Controller` of a BSLIP.

    At each VLO, the touchdown-angle policy (61)
    (:class:`~slipoc.control.walking.TouchdownPolicy`) picks the angle whose
    predicted next VLO is nearest the target; with ``target_energy`` [J], the
    energy-regulating stiffness update (63)
    (:class:`~slipoc.control.walking.EnergyRegulator`) sets the stiffness after
    each virtual bottom (:meth:`stiffness_update`, called by the loop inside the
    step) and the policy predicts with it. Without it the policy predicts with the
    energy of the first VLO it sees, as :func:`slipoc.control.walking.walk` does.

    ``info``: ``predicted`` (the map's next VLO ``(y, dx, dy)``), ``cost``,
    ``evaluations`` (map calls), ``solve_time_s``, ``k_update`` (the stiffness the
    prediction assumed [N/m]). ``stiffness_decisions`` lists the regulator's
    :class:`~slipoc.control.walking.StiffnessDecision` objects of the run.
    """

    name = "walking_policy"

    def __init__(
        self,
        walker: Any,
        options: TouchdownPolicyOptions | None = None,
        *,
        target_energy: float | None = None,
        regulator_options: EnergyRegulatorOptions | None = None,
    ) -> None:
        from ..bslip import BSLIP

        if not isinstance(walker, BSLIP):
            raise InvalidParameterError("walker", walker, "a slipoc.BSLIP")
        self.walker = walker
        self.policy = TouchdownPolicy(walker, options)
        self.regulator = (
            None
            if target_energy is None
            else EnergyRegulator(walker, target_energy, regulator_options)
        )
        if self.regulator is None and regulator_options is not None:
            raise InvalidParameterError(
                "regulator_options", regulator_options, "None unless target_energy is given"
            )
        self._energy: float | None = None

    @property
    def stiffness_decisions(self) -> list[Any]:
        return [] if self.regulator is None else self.regulator.decisions

    def reset(self) -> None:
        self.policy.reset()
        if self.regulator is not None:
            self.regulator.decisions.clear()
        self._energy = None

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        v = state.apex
        if self.regulator is not None:
            energy = self.regulator.target_energy
        else:
            if self._energy is None:  # walk()'s E_v0: the energy of the first VLO
                self._energy = self.walker.vlo_energy(v.y, v.dx, v.dy)
            energy = self._energy
        row = np.asarray(target, dtype=float)[0]
        goal = (float(row[0]), float(row[1]), float(row[2]) if row.size > 2 else 0.0)
        d = self.policy.decide((v.y, v.dx, v.dy), goal, energy)
        return Decision(
            {"touchdown_angle": float(d.touchdown_angle)},
            _POLICY_STATUS.get(d.status, "failed"),
            {
                "predicted": d.predicted,
                "cost": d.cost,
                "evaluations": d.evaluations,
                "solve_time_s": d.solve_time,
                "k_update": d.k_update,
            },
            "" if d.status == "ok" else d.reason,
        )

    def stiffness_update(self, virtual_bottom: EventState, stiffness: float) -> float:
        """Shahbazi 2017 (63): ``k'`` [N/m] at the virtual bottom (``stiffness``: the step's k).

        Without ``target_energy`` the stiffness is kept (no update).
        """
        if self.regulator is None:
            return float(stiffness)
        return self.regulator(virtual_bottom, stiffness)


__all__ = ["Deadbeat", "LinearDeadbeat", "WalkingPolicy"]
