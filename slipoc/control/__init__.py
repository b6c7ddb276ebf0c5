"""Gait controllers built on the return maps (DESIGN.md, ``control/``).

:class:`DeadbeatController` inverts an apex return map at every apex
(Ankarali 2010 s.5.2); docs/control.md describes the choices.
"""

from .deadbeat import (
    METHODS,
    STEP_STATUSES,
    ControlRun,
    DeadbeatController,
    DeadbeatOptions,
    DeadbeatStep,
)

__all__ = [
    "DeadbeatController",
    "DeadbeatOptions",
    "DeadbeatStep",
    "ControlRun",
    "METHODS",
    "STEP_STATUSES",
]
