"""The per-stride inputs of the running SLIP and the box they are chosen in; the initial
event states (apex, VLO) that simulations, controllers and OCPs start from.

Declared once (:mod:`slipoc.options`) and shared by everything that chooses
inputs at an apex: the deadbeat controller (:mod:`slipoc.control.deadbeat`), the
multiple-shooting OCP (:mod:`slipoc.ocp.multiple_shooting`) and the studies and
problem files that configure them (``[study.bounds]``). The defaults that depend
on the leg are rules of the model (:class:`~slipoc.options.Scaled`), resolved
with :meth:`~slipoc.options.Schema.resolved`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from ..options import (
    Array,
    KeyParts,
    Number,
    Range,
    Refusals,
    Scaled,
    Schema,
    Table,
    documented,
    param,
)

_HALF_PI = math.pi / 2
POSITIVE = Number(0.0, low_open=True)
ANGLE = Number(-_HALF_PI, _HALF_PI, low_open=True, high_open=True)


@documented
@dataclass(frozen=True, kw_only=True)
class InputBounds(Schema):
    """``[study.bounds]``: the box of the per-stride inputs of the running SLIP.

    Angles from the vertical, foot ahead positive (docs/conventions.md). The
    decompression stiffness ``k_d`` is Ankarali 2010's energy input (its
    Fig. 3 grid at zeta0 = 0.3 needs up to ~3.6 k); the commanded liftoff length
    ``r_lo`` (Ankarali 2010 (15)) is used by OCPs with a free liftoff length.
    """

    touchdown_angle: tuple = param(
        "Touchdown angle [lower, upper] from the vertical.", Range(ANGLE), (0.0, 1.2), unit="rad"
    )
    stiffness: tuple = param(
        "Decompression stiffness [lower, upper].",
        Range(POSITIVE),
        Scaled("k", 0.5, 5.0),
        unit="N/m",
    )
    liftoff_length: tuple = param(
        "Commanded liftoff length [lower, upper] (OCPs with a free liftoff length).",
        Range(POSITIVE),
        Scaled("l0", 0.8, 1.0),
        unit="m",
    )

    def check_model(self, leg: Any) -> Iterator[tuple[KeyParts, str]]:
        """``(key parts, message)`` of what this box cannot be for ``leg`` (m, k, l0, b).

        The analytic maps assume an underdamped leg in decompression, so the
        lowest stiffness must keep ``b < 2 sqrt(m k_d)``.
        """
        b = self.resolved(leg)
        # A problem file's model spec has ``damping`` (from b or zeta0); a SLIP has ``b``.
        damping = leg.damping if hasattr(leg, "damping") else leg.b
        if damping >= 2 * math.sqrt(leg.m * b.stiffness[0]):
            yield (
                ("stiffness",),
                ("out of range: the lower bound must keep the leg underdamped, b < 2 sqrt(m k_d)"),
            )


@dataclass(frozen=True, kw_only=True)
class ChosenInputs(Schema):
    """What every table that chooses the running SLIP's inputs at an apex declares: the box
    they are chosen in (the deadbeat controller, the running OCP and their studies)."""

    bounds: InputBounds = param(
        "The box the per-stride inputs are chosen in.", Table(InputBounds), InputBounds()
    )


@dataclass(frozen=True, kw_only=True)
class Terrain(Schema):
    """``terrain``: the ground under each touchdown of a running simulation or study."""

    terrain: tuple | None = param(
        "Ground height at each touchdown, one per stride (default all 0; a controller or "
        "an OCP knows it in advance).",
        Array(Number()),
        None,
        unit="m",
    )


@dataclass(frozen=True, kw_only=True)
class ApexStart(Schema):
    """The initial apex of a running simulation, controller run or OCP (world frame)."""

    apex_height: float = param("Initial apex height above the ground y = 0.", POSITIVE, unit="m")
    apex_speed: float = param("Forward speed at the initial apex.", Number(0.0), unit="m/s")


@dataclass(frozen=True, kw_only=True)
class VLOStart(Schema):
    """The initial VLO (vertical leg orientation) of a walking simulation or OCP."""

    vlo_height: float = param(
        "Height of the mass at the initial VLO (the stance leg vertical), in (0.05 l0, l0].",
        POSITIVE,
        unit="m",
    )
    vlo_speed: float = param("Forward speed at the initial VLO.", POSITIVE, unit="m/s")

    def check_model(self, model: Any) -> Refusals:
        return leg_lengths(model, "vlo_height", self.vlo_height)


def leg_lengths(model: Any, name: str, value: Any) -> Refusals:
    """``(key parts, message)`` of each value of the length option ``name`` (a number, an
    array or None) outside (collapse length, l0] of ``model`` (0.05 l0 by default)."""
    lo, l0 = model.collapse_length, model.l0
    for i, x in enumerate(value if isinstance(value, tuple) else (value,)):
        if x is not None and not lo < x <= l0:
            yield (
                (name,) + ((i,) if isinstance(value, tuple) else ()),
                f"out of range: must be in ({lo:g}, {l0:g}] (0.05 model.l0, model.l0]; got {x!r}",
            )
