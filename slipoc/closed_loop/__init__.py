"""Closed-loop control of the running, walking and actuated SLIP: one API, one loop.

docs/closed-loop.md describes it. A :class:`Controller` decides the inputs at
every apex from an :class:`Observation` and the targets ahead
(:class:`Decision`: inputs, status, info); :func:`run_closed_loop` runs it on
the exact model under :class:`Disturbance`\\ s (:class:`ApexPush`,
:class:`ParameterMismatch`, :class:`TerrainPreview`, :class:`GroundHeights`,
:class:`MeasurementNoise`).
The adapters put slipoc's controllers behind it (:class:`Deadbeat`,
:class:`LinearDeadbeat` for the running SLIP, :class:`WalkingPolicy` for the
walking SLIP, :class:`FlatQP` for the actuated SLIP of Chen 2020), and
:class:`RecedingHorizon` re-solves an N-stride gait OCP at every apex through its
parametric solver, warm-started.
"""

from .actuated import FlatQP
from .adapters import Deadbeat, LinearDeadbeat, WalkingPolicy
from .api import (
    ACTUATED_INPUT_KEYS,
    DECISION_STATUSES,
    INPUT_KEYS,
    WALKING_INPUT_KEYS,
    ActuatedDecision,
    Controller,
    Decision,
    Observation,
    StrideLaw,
)
from .disturbances import (
    ApexPush,
    Disturbance,
    GroundHeights,
    MeasurementNoise,
    ParameterMismatch,
    PushAfterDecision,
    TerrainPreview,
)
from .loop import ClosedLoopRun, run_closed_loop, summary
from .receding import RecedingHorizon, RecedingHorizonOptions

__all__ = [
    "Controller",
    "Decision",
    "ActuatedDecision",
    "StrideLaw",
    "Observation",
    "DECISION_STATUSES",
    "INPUT_KEYS",
    "WALKING_INPUT_KEYS",
    "ACTUATED_INPUT_KEYS",
    "Deadbeat",
    "LinearDeadbeat",
    "WalkingPolicy",
    "FlatQP",
    "Disturbance",
    "ApexPush",
    "PushAfterDecision",
    "ParameterMismatch",
    "TerrainPreview",
    "GroundHeights",
    "MeasurementNoise",
    "ClosedLoopRun",
    "run_closed_loop",
    "summary",
    "RecedingHorizon",
    "RecedingHorizonOptions",
]
