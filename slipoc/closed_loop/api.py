"""The closed-loop contract: what a controller sees at an apex and what it returns.

A controller is called once per stride, at the apex (the top of the flight,
``dy = 0``: the Poincare section of every running controller of slipoc, as in
Ankarali 2010 s.5.2), with an :class:`Observation` (the *measured* apex and the ground it
knows) and the targets of the next apexes; it returns a :class:`Decision`: the
inputs of the coming stride (touchdown angle [rad], decompression stiffness
k_d [N/m]), a status from :data:`DECISION_STATUSES` and free-form ``info``
(predictions, iterations, solver times). :func:`~slipoc.closed_loop.run_closed_loop`
closes the loop on the exact simulator; the disturbances
(:mod:`~slipoc.closed_loop.disturbances`) change what the plant does and what
the controller measures, never the controller itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InvalidParameterError
from ..results import EventState

#: What each :class:`Decision` status means (a controller uses these names).
DECISION_STATUSES = {
    "ok": "the controller reached its own goal (deadbeat: the predicted apex equals the "
    "target; receding horizon: the OCP solved, its plan feasible)",
    "saturated": "the target is out of reach within the input bounds: the bounded input "
    "with the smallest predicted error is applied",
    "not_converged": "the controller's iteration stopped early; its best input is applied",
    "failed": "the controller found no usable input; the inputs it gives are its last resort",
    "fallback": "this decision's solve failed: the previous plan's next input is applied "
    "(receding horizon)",
}

#: The inputs a running controller chooses at an apex.
INPUT_KEYS = ("touchdown_angle", "decompression_stiffness")

#: The inputs of an actuated-SLIP decision at an apex (Chen 2020 (19)): the leg angle
#: [rad] the swing leg moves to and holds for the touchdown, and its swing speed w [rad/s];
#: the stance inputs are the law the decision hands the plant (:class:`ActuatedDecision`).
ACTUATED_INPUT_KEYS = ("touchdown_angle", "swing_speed")

#: The input a walking controller chooses at a VLO (the touchdown angle [rad] of the
#: swing leg, Shahbazi 2017 s.6); the stiffness update (63) is decided inside the step,
#: at the virtual bottom, by the controller's optional ``stiffness_update`` method.
WALKING_INPUT_KEYS = ("touchdown_angle",)


@dataclass(frozen=True)
class Observation:
    """What a controller knows at the apex of stride ``stride``.

    ``apex`` is the *measured* apex (world frame: ``t`` [s], ``x`` [m], ``y``
    height above y = 0 [m], ``dx`` [m/s]; measurement noise included).
    ``ground_ahead[j]`` is the ground height [m] the controller expects under
    the touchdown of the j-th stride from now (``j = 0``: the coming one), from
    the terrain it knows (:class:`~slipoc.closed_loop.TerrainPreview`; zeros on
    flat ground). ``terrain`` is that known profile ``h(x)`` [m] itself, or None.
    ``sensor`` (actuated plant only) is how the controller reads the speeds
    ``(dx, dy) -> (dx, dy)`` [m/s] whenever it plans, at this apex and inside
    the stride (Chen 2020 s.IV-B: the noise is on the speeds at every plan;
    :class:`~slipoc.closed_loop.MeasurementNoise` acts there, so ``apex`` holds
    the true speeds); None reads them exactly.
    """

    stride: int
    apex: EventState
    ground_ahead: tuple[float, ...] = (0.0,)
    terrain: Callable[[float], float] | None = None
    sensor: Callable[[float, float], tuple[float, float]] | None = None

    def speeds(self, dx: float, dy: float) -> tuple[float, float]:
        """The speeds [m/s] as the controller measures them (through ``sensor``)."""
        return (dx, dy) if self.sensor is None else self.sensor(dx, dy)

    @property
    def state(self) -> tuple[float, float]:
        """The measured apex ``(height [m], speed [m/s])``."""
        return (float(self.apex.y), float(self.apex.dx))

    @property
    def ground_height(self) -> float:
        """The ground height [m] expected under the coming touchdown."""
        return float(self.ground_ahead[0])


@dataclass
class Decision:
    """One controller decision: ``inputs``, ``status`` (:data:`DECISION_STATUSES`), ``info``.

    ``inputs``: ``touchdown_angle`` [rad] (from the vertical, foot ahead
    positive) and ``decompression_stiffness`` [N/m] (k_d, switched in at the
    bottom: Ankarali 2010's energy input). ``time_s`` is the wall time of the
    decision [s], measured by the loop. ``reason`` says why a status is not ``"ok"``.
    """

    inputs: dict[str, float]
    status: str
    info: dict[str, Any] = field(default_factory=dict)
    reason: str = ""
    time_s: float = math.nan

    def __post_init__(self) -> None:
        if self.status not in DECISION_STATUSES:
            raise InvalidParameterError(
                "Decision.status", self.status, "one of " + ", ".join(DECISION_STATUSES)
            )

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@runtime_checkable
class StrideLaw(Protocol):
    """What runs an :class:`~slipoc.ActuatedSLIP` plant between decisions.

    ``simulate(plant, initial_state, n_strides, dense=, on_apex=)`` runs the plant
    under the law's stance and flight parts (scheduled laws,
    :class:`~slipoc.sim.actuated_laws.ScheduledLaw`, that re-plan inside the stride:
    the stance QP at touchdown and, receding, at its rate; the flight at take-off)
    until the ``n_strides``-th apex, calling ``on_apex`` at the apexes in between
    (:meth:`slipoc.ActuatedSLIP.simulate`);
    :meth:`slipoc.control.flat.FlatController.simulate` is one.
    """

    def simulate(
        self,
        plant: Any,
        initial_state: Any,
        n_strides: int,
        *,
        dense: bool = False,
        on_apex: Callable[[Any], float] | None = None,
    ) -> Any: ...


@dataclass
class ActuatedDecision(Decision):
    """A decision for an :class:`~slipoc.ActuatedSLIP`: the swing inputs and the law.

    ``inputs``: :data:`ACTUATED_INPUT_KEYS`. ``law`` (a :class:`StrideLaw`) is what the
    plant executes until the next apex: the swing to ``touchdown_angle`` at
    ``swing_speed``, then the stance plan with its re-planning (its plans are logged
    by the controller, not returned per apex). One run keeps one law: the plant is
    integrated without a restart at the apexes, so a law's schedules run on.
    """

    law: Any = None


@runtime_checkable
class Controller(Protocol):
    """A once-per-stride controller: at the apex (running) or the VLO (walking).

    ``decide(state, target)``: ``state`` an :class:`Observation`, ``target`` a
    ``(k, 2)`` array of the target apexes ``(height [m], speed [m/s])`` of the
    next ``k >= 1`` strides (row 0: the apex that ends the coming stride); for
    the walking SLIP the targets are VLOs, ``(k, 3)`` with the vertical speed
    ``dy`` [m/s] third, and a controller may also define
    ``stiffness_update(virtual_bottom, stiffness) -> k'`` (Shahbazi 2017 (63)),
    which the loop calls inside each step.
    ``reset()`` forgets what the controller carried from one decision to the
    next (warm starts, previous plans): :func:`run_closed_loop` calls it first.
    """

    def decide(self, state: Observation, target: np.ndarray) -> Decision: ...

    def reset(self) -> None: ...


def check_inputs(
    inputs: Mapping[str, Any], stride: int, keys: tuple[str, ...] = INPUT_KEYS
) -> dict[str, float]:
    """The decision's inputs as floats; a missing, unknown or non-finite one is refused.

    ``keys``: :data:`INPUT_KEYS` (running) or :data:`WALKING_INPUT_KEYS` (walking).
    """
    if not isinstance(inputs, Mapping):
        raise InvalidParameterError(f"decision[{stride}].inputs", inputs, f"a mapping of {keys}")
    missing = [k for k in keys if k not in inputs]
    unknown = sorted(set(inputs) - set(keys))
    if missing or unknown:
        raise InvalidParameterError(
            f"decision[{stride}].inputs", dict(inputs), f"exactly the keys {keys}"
        )
    out = {}
    for k in keys:
        v = inputs[k]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise InvalidParameterError(f"decision[{stride}].inputs.{k}", v, "a finite number")
        if not math.isfinite(float(v)):
            raise InvalidParameterError(f"decision[{stride}].inputs.{k}", v, "a finite number")
        out[k] = float(v)
    return out


__all__ = [
    "Controller",
    "Decision",
    "ActuatedDecision",
    "StrideLaw",
    "Observation",
    "DECISION_STATUSES",
    "INPUT_KEYS",
    "ACTUATED_INPUT_KEYS",
    "WALKING_INPUT_KEYS",
    "check_inputs",
]
