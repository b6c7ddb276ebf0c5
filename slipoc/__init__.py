"""slipoc: SLIP-family legged-locomotion models on CasADi.

Public objects: :class:`SLIP` (damped monopedal running, Ankarali 2010),
:class:`BSLIP` (bipedal walking, Shahbazi 2017), :class:`ActuatedSLIP` (the
differentially flat extended SLIP, Chen 2020), the result types and the error
tree. Conventions: docs/conventions.md.
"""

from ._version import __version__
from .actuated_slip import ActuatedSLIP
from .bslip import BSLIP
from .errors import (
    CheckpointWarning,
    InvalidParameterError,
    ManifestError,
    OutputConflictError,
    OutputFolderError,
    ProblemFileError,
    SlipocError,
    SolveError,
)
from .results import STATUSES, EventState, StepResult, StrideResult, Trajectory
from .slip import SLIP

__all__ = [
    "__version__",
    "SLIP",
    "EventState",
    "StrideResult",
    "StepResult",
    "Trajectory",
    "STATUSES",
    "SlipocError",
    "InvalidParameterError",
    "ProblemFileError",
    "SolveError",
    "OutputFolderError",
    "OutputConflictError",
    "ManifestError",
    "CheckpointWarning",
    "BSLIP",
    "ActuatedSLIP",
]
