"""slipoc's running controllers behind the one closed-loop interface (:class:`Controller`).

:class:`Deadbeat` wraps :class:`~slipoc.control.DeadbeatController` (the
one-stride inverse of an apex return map, Ankarali 2010 s.5.2) and
:class:`LinearDeadbeat` the linearised deadbeat law of Chen 2020 s.IV-A
(:class:`~slipoc.control.linearized_deadbeat.LinearizedDeadbeat`, after
Wensing & Orin 2013). Each returns the controller's inputs unchanged, so a
closed-loop run without disturbances is the controller's own run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.deadbeat import DeadbeatController, DeadbeatOptions
from ..control.linearized_deadbeat import LinearizedDeadbeat
from ..errors import InvalidParameterError, SolveError
from .api import Decision, Observation


class Deadbeat:
    """Deadbeat apex control on a return map, as a :class:`~.api.Controller`.

    Parameters
    ----------
    leg : slipoc.SLIP
        The model the controller plans on.
    method : {"geyer", "damped", "improved", "exact"}
        The apex return map it inverts.
    options : DeadbeatOptions, optional
        Bounds and Newton settings (:class:`~slipoc.control.DeadbeatOptions`).

    ``info``: ``predicted`` (the map's next apex), ``residual``, ``iterations``,
    ``solve_time_s`` (the controller's own timing).
    """

    name = "deadbeat"

    def __init__(
        self, leg: Any, method: str = "damped", options: DeadbeatOptions | None = None
    ) -> None:
        self.controller = DeadbeatController(leg, method, options)
        self.leg = leg
        self.method = method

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


__all__ = ["Deadbeat", "LinearDeadbeat"]
