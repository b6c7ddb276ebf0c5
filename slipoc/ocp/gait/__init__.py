"""A composable gait OCP: state your own hybrid OCP of a SLIP model (docs/gait-ocp.md).

:class:`GaitOCP` builds the SLIP-specific part (apex nodes, per-stride inputs,
exact phases with free durations and guards or analytic maps, terrain under
the foot); the user adds costs, constraints and parameters with named handles, or
states the whole problem as one table (:class:`GaitStudy`, with the catalog of
named costs and constraints). Running (``slipoc.SLIP``) and walking
(``slipoc.BSLIP``) are the two model families.
"""

from .builder import GaitOCP
from .catalog import CONSTRAINTS, COSTS, apply_catalog
from .family import Family, RunningFamily
from .phases import PHASES, ExactStride, MapStride, StrideNodes, Transcription
from .quantities import Handle, UnavailableQuantityError, UnknownQuantityError, stack
from .replay import foot_positions
from .settings import GaitOCPOptions
from .solution import ConstraintReport, GaitSolution
from .spec import GaitStudy
from .terrain import Box, Flat, FunctionTerrain, PiecewiseLinear, Steps, StrideHeights, Terrain
from .walking import WalkingFamily, WalkingMapStep, WalkingStep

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
    "apply_catalog",
    "COSTS",
    "CONSTRAINTS",
    "GaitStudy",
    "Family",
    "RunningFamily",
    "WalkingFamily",
    "WalkingStep",
    "WalkingMapStep",
]
