"""Model families of the gait OCP: what the builder asks of a model, behind one protocol.

A family names the free fields of a node (the running SLIP's apex ``(y, dx)``,
the walker's VLO ``(y, dx, dy)``), creates each stride's inputs, resolves
transcription names, makes the default initial guess and replays a solution
on the exact model. The builder (:mod:`.builder`) knows only this protocol,
so a new model (the actuated SLIP) is a new family with its transcriptions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import casadi as ca
import numpy as np

from ...errors import InvalidParameterError
from .phases import ExactStride, Leg, Transcription, transcription
from .quantities import Handle

if TYPE_CHECKING:
    from ...results import Run
    from ...slip import SLIP
    from .builder import GaitOCP
    from .nlp import NLPParts
    from .settings import GaitOCPOptions
    from .solution import GaitSolution
    from .terrain import Terrain


class Family(Protocol):
    """What the builder needs of a model."""

    name: str
    #: The per-stride stiffness input (the energy input the catalog's effort terms weigh).
    stiffness_input: str
    #: Free fields of a node, in order, with their bounds and initial guess.
    node: dict[str, tuple[float, float, float]]

    def context(self, leg: Any, options: GaitOCPOptions) -> Any: ...

    def transcription(self, spec: Any, options: GaitOCPOptions) -> Any: ...

    def inputs(self, nlp: NLPParts, prefix: str, ctx: Any, previous: Handle | None) -> Handle: ...

    def check_terrain(self, terrain: Terrain) -> None: ...

    def guess(self, ocp: GaitOCP) -> np.ndarray: ...

    def replay(self, sol: GaitSolution, plant: Any, dense: bool) -> Any:
        """The planned inputs on the exact model: a :class:`~slipoc.Run` (running, walking)
        or one run per stride (the actuated SLIP, from each planned apex)."""
        ...


class RunningFamily:
    """The damped running SLIP (Ankarali 2010): apex nodes ``(y, dx)``, inputs per stride."""

    name = "running"
    stiffness_input = "decompression_stiffness"

    def __init__(self, leg: SLIP) -> None:
        self.node = {"y": (1e-6, np.inf, 1.2 * leg.l0), "dx": (0.0, np.inf, 1.0)}

    def context(self, leg: SLIP, options: GaitOCPOptions) -> Leg:
        self.bounds = options.bounds.resolved(leg)
        return Leg.of(
            leg,
            free_liftoff_length=options.free_liftoff_length,
            clearance=options.clearance * leg.l0,
            phase_time=tuple(options.phase_time),
        )

    def transcription(self, spec: Any, options: GaitOCPOptions) -> Transcription:
        if spec == "exact":
            return ExactStride(options.steps_per_phase, options.integrator)
        return transcription(spec)

    def inputs(self, nlp: NLPParts, prefix: str, ctx: Leg, previous: Handle | None) -> Handle:
        """Touchdown angle [rad], decompression stiffness k_d [N/m], liftoff length r_lo [m]."""
        b = self.bounds
        (r_min, r_max), (k_min, k_max) = b.liftoff_length, b.stiffness  # [lower, upper] pairs
        rlo = (
            nlp.variable(
                f"{prefix}.liftoff_length",
                1,
                r_min,
                r_max,
                # r_lo = l0 sits on the map's branch edge (no root of the length condition
                # there): start just inside the box, as RunningOCP does.
                init=b.liftoff_length[1] - 0.02 * np.diff(b.liftoff_length)[0],
            )
            if ctx.free_liftoff_length
            else ca.SX(ctx.l0)
        )
        return Handle(
            prefix.replace("stride", "inputs"),
            {
                "touchdown_angle": nlp.variable(f"{prefix}.touchdown_angle", 1, *b.touchdown_angle),
                "decompression_stiffness": nlp.variable(
                    f"{prefix}.decompression_stiffness", 1, k_min, k_max, init=ctx.k
                ),
                "liftoff_length": rlo,
            },
        )

    def check_terrain(self, terrain: Terrain) -> None:
        return None

    def check_strides(
        self, leg: SLIP, options: GaitOCPOptions, strides: Sequence[Transcription]
    ) -> None:
        """The analytic maps assume an underdamped leg, with k and with every k_d in bounds."""
        from ...options import OptionError

        if not any(getattr(s, "kind", "").startswith("map:") for s in strides):
            return
        if leg.b >= 2.0 * (leg.m * leg.k) ** 0.5:
            raise InvalidParameterError(
                "leg", leg, "underdamped (b < 2 sqrt(m k)) for a map stride"
            )
        for parts, message in options.bounds.check_model(leg):
            raise OptionError(message, ("bounds", *parts))

    def guess(self, ocp: GaitOCP) -> np.ndarray:
        from .initial import forward_guess

        return forward_guess(ocp)

    def replay(self, sol: GaitSolution, plant: SLIP | None, dense: bool) -> Run:
        from .replay import replay

        return replay(sol, plant=plant, dense=dense)


def family_of(leg: Any) -> Family:
    """The family of a model object: ``slipoc.SLIP`` (running), ``slipoc.BSLIP`` (walking)
    or ``slipoc.ActuatedSLIP`` (the actuated hopper of Chen 2020, :mod:`.actuated`)."""
    names = {c.__name__ for c in type(leg).__mro__}
    if "ActuatedSLIP" in names:
        from .actuated import ActuatedFamily

        return ActuatedFamily(leg)
    if "BSLIP" in names:
        from .walking import WalkingFamily

        return WalkingFamily(leg)
    if "SLIP" in names:
        return RunningFamily(leg)
    raise InvalidParameterError(
        "leg", leg, "a slipoc.SLIP, a slipoc.BSLIP or a slipoc.ActuatedSLIP"
    )
