"""Optimal-control builders (DESIGN.md, ``ocp/``).

:class:`RunningOCP`: the multiple-shooting hybrid OCP of the running SLIP over
N strides, on an analytic return map or on the exact phases; :class:`WalkingOCP`:
the bipedal SLIP over N steps on its exact phases (IPOPT through CasADi). The
flat-output QP of Chen 2020 lives beside them (``flat_qp``).
"""

from .gait import GaitOCP
from .multiple_shooting import (
    DYNAMICS,
    OCPBounds,
    OCPSolution,
    OCPWeights,
    RunningOCP,
    RunningOCPOptions,
)
from .walking import WalkingOCP

__all__ = [
    "GaitOCP",
    "RunningOCP",
    "RunningOCPOptions",
    "WalkingOCP",
    "OCPSolution",
    "OCPBounds",
    "OCPWeights",
    "DYNAMICS",
]
