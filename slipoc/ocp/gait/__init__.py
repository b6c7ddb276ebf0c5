"""A composable gait OCP: state your own hybrid OCP of the running SLIP (docs/gait-ocp.md).

:class:`GaitOCP` builds the SLIP-specific part (apex nodes, per-stride inputs,
exact phases with free durations and guards or analytic maps, terrain under
the foot); the user adds costs, constraints and parameters with named handles.
"""

from .builder import GaitOCP
from .phases import PHASES, ExactStride, MapStride, StrideNodes, Transcription
from .quantities import Handle, UnavailableQuantityError, UnknownQuantityError, stack
from .replay import foot_positions
from .settings import GaitOCPOptions
from .solution import ConstraintReport, GaitSolution
from .terrain import Box, Flat, FunctionTerrain, PiecewiseLinear, Steps, StrideHeights, Terrain

__all__ = [
    "GaitOCP",
    "GaitOCPOptions",
    "GaitSolution",
    "ConstraintReport",
    "ExactStride",
    "MapStride",
    "Transcription",
    "StrideNodes",
    "PHASES",
    "Handle",
    "stack",
    "UnknownQuantityError",
    "UnavailableQuantityError",
    "Terrain",
    "Flat",
    "PiecewiseLinear",
    "Steps",
    "FunctionTerrain",
    "StrideHeights",
    "Box",
    "foot_positions",
]
