"""The physical parameters of the spring-leg models, as one type (issue 10, item 2).

The running SLIP (Ankarali 2010) and the bipedal SLIP (Shahbazi 2017) have the same
constants: a point mass on massless damped spring legs. :class:`SpringLegParams` holds
them with one ``vector()`` in the order of ``NAMES``; each model names it after itself
(:class:`slipoc.models.running.RunningParams`, :class:`slipoc.models.walking.WalkingParams`)
next to its equations. :class:`SpringLegSpec` declares them once (documentation, unit,
range, default): the facades check their arguments against its ranges and a problem
file's ``[model]`` table (:class:`slipoc.problem.ModelSpec`) composes its fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from ..options import Number, Refusals, Schema, documented, field_of, param
from ..validation import MAX_MAGNITUDE, MIN_PARAMETER

#: A model parameter: positive and inside the models' numerical domain (docs/conventions.md).
PARAMETER = Number(MIN_PARAMETER, MAX_MAGNITUDE)

#: The largest damping ratio the exact simulators accept. Past it the radial time constant
#: m / b is below 1/(2 pi 10^4) of the stance time: the damper makes the leg a rigid strut
#: and the explicit integrator, whose steps must stay below ~m / b, would need ~10^5 steps
#: per stance. (SpringLeg.MAX_EXACT_DAMPING_RATIO and the C stride's screen read it.)
MAX_EXACT_DAMPING_RATIO = 1.0e4


@documented
@dataclass(frozen=True, kw_only=True)
class SpringLegSpec(Schema):
    """The parameters of a spring-leg model as declared options (one declaration each).

    ``b`` and ``zeta0`` default to None (a lossless leg); :class:`slipoc.SLIP` and
    :class:`slipoc.BSLIP` take ``b`` only, with 0 for none.
    """

    m: float = param("Body mass.", PARAMETER, unit="kg")
    k: float = param("Leg stiffness (of each leg for bslip).", PARAMETER, unit="N/m")
    l0: float = param("Leg rest length.", PARAMETER, unit="m")
    b: float | None = param(
        "Leg damping coefficient. Give b or zeta0, not both; neither means a lossless leg. "
        "The leg must be underdamped: b < 2 sqrt(m k).",
        Number(0.0),
        None,
        unit="N s/m",
    )
    zeta0: float | None = param(
        "Leg damping ratio b / (2 sqrt(m k)) (Ankarali 2010's zeta0, Shahbazi 2017's xi0); the "
        "alternative to b. Below 1 (underdamped), the regime the seeds' maps are derived in.",
        Number(0.0, 1.0, high_open=True),
        None,
    )
    g: float = param("Gravitational acceleration.", PARAMETER, 9.81, unit="m/s^2")

    def _cross(self) -> Refusals:
        if self.b is not None and self.zeta0 is not None:
            yield ("zeta0",), "give b or zeta0, not both"
        elif self.b is not None and self.damping_ratio >= 1.0:
            yield (
                ("b",),
                f"out of range: the leg must be underdamped, b < 2 sqrt(m k) = "
                f"{2 * math.sqrt(self.m * self.k):.6g}; got {self.b!r}",
            )

    @property
    def collapse_length(self) -> float:
        """The facades' default collapse length 0.05 l0 [m]: the lower bound of lengths."""
        return 0.05 * self.l0

    @property
    def damping(self) -> float:
        """The damping coefficient b [N s/m] (from b, zeta0 or 0)."""
        if self.b is not None:
            return self.b
        return 2.0 * math.sqrt(self.m * self.k) * (self.zeta0 or 0.0)

    @property
    def damping_ratio(self) -> float:
        """b / (2 sqrt(m k)): Ankarali 2010's zeta0, Shahbazi 2017's xi0."""
        return self.damping / (2.0 * math.sqrt(self.m * self.k))


@dataclass(frozen=True)
class SpringLegParams:
    """Mass, leg and gravity of a spring-leg model.

    ``m`` mass [kg], ``k`` leg stiffness [N/m], ``l0`` leg rest length [m], ``b`` leg
    damping [N s/m], ``g`` gravity [m/s^2] and ``collapse_length`` the leg length below
    which the gait fails with ``leg_collapsed`` [m] (None: 0.05 l0). The values are not
    checked here: the facades (:class:`slipoc.SLIP`, :class:`slipoc.BSLIP`) validate them
    (:mod:`slipoc.validation`) and give their ``parameters``.
    """

    m: float
    k: float
    l0: float
    b: float = 0.0
    g: float = field_of(SpringLegSpec, "g")
    collapse_length: float | None = None

    #: The order of :meth:`vector` and of a Function's ``params`` argument.
    NAMES: ClassVar[tuple[str, ...]] = ("m", "k", "l0", "b", "g", "collapse_length")
    UNITS: ClassVar[tuple[str, ...]] = ("kg", "N/m", "m", "N*s/m", "m/s^2", "m")

    @property
    def min_length(self) -> float:
        """The collapse length [m], its default (0.05 l0) resolved."""
        return 0.05 * self.l0 if self.collapse_length is None else self.collapse_length

    def vector(self) -> np.ndarray:
        """The floats in the order of :data:`NAMES` (the collapse length resolved)."""
        return np.array([self.m, self.k, self.l0, self.b, self.g, self.min_length], dtype=float)

    @classmethod
    def symbols(cls, name: str = "params") -> ca.SX:
        """A symbolic ``params`` argument for the Function builders (layout :data:`NAMES`)."""
        return ca.SX.sym(name, len(cls.NAMES))
