"""The ``[simulation]`` of a problem file: plain exact runs, registered as studies.

``running_simulation`` (:class:`RunningSimulation`, ``n_strides`` from an apex) and
``walking_simulation`` (:class:`WalkingSimulation`, ``n_steps`` from a VLO) are study types
whose table is ``[simulation]``, selected by ``model.type`` (docs/problem-files.md).
:func:`simulate` returns a :class:`~slipoc.studies.StudyOutput` that keeps the run, written
and summarised like every study's (:mod:`slipoc.output`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

from ..models.inputs import ANGLE, POSITIVE, ApexStart, Terrain, VLOStart, leg_lengths
from ..options import (
    AnyOf,
    Array,
    Count,
    Flag,
    Number,
    OptionError,
    Refusals,
    Schema,
    Table,
    Text,
    count_mismatches,
    documented,
    field_of,
    param,
    per_stride,
)
from . import StudyContext, StudyOutput, StudyType, register

_HALF_PI = math.pi / 2
_PER_STRIDE_POSITIVE = AnyOf(POSITIVE, Array(POSITIVE))


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class NeutralOffset(Schema):
    """``touchdown_angle = {neutral_offset = ...}``: an angle relative to the neutral one."""

    neutral_offset: float = param(
        "Touchdown angle minus the neutral angle at the initial state (theta_td = theta_n + "
        "neutral_offset, Ankarali 2010's relative angle theta_td_rel). Positive puts the "
        "foot further ahead, which brakes; Shahbazi 2017's alpha_rel is -neutral_offset.",
        ANGLE,
        unit="rad",
    )


def _touchdown(low: float) -> AnyOf:
    angle = Number(low, _HALF_PI, low_open=True, high_open=True)
    return AnyOf(angle, Text(("neutral",)), Table(NeutralOffset), Array(angle))


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Simulation(Schema):
    """What both simulation tables declare: the dense samples, and one value per stride."""

    #: The count field (``n_strides`` or ``n_steps``), the per-stride fields, the event
    #: sequence (``apex`` or ``vlo``) and the lowest touchdown angle (open).
    _count: ClassVar[str] = ""
    _per_stride: ClassVar[tuple[str, ...]] = ()
    _sequence: ClassVar[str] = "apex"
    _lowest: ClassVar[float] = -_HALF_PI

    dense: bool = param(
        "Record dense samples (trajectory.csv and the force panel of the plot).", Flag(), True
    )
    dense_dt: float = param(
        "Spacing of the dense samples, at least 1e-6 s: a million per simulated second is "
        "finer than any figure needs, and a smaller spacing asks for more samples than "
        "memory holds. Walking with stiffness_update samples the steps after the first "
        "update at the default 1e-3 s (BSLIP.simulate does not carry it yet).",
        Number(1e-6, 0.1),
        0.001,
        unit="s",
    )

    @property
    def count(self) -> int:
        """The number of strides or steps to simulate."""
        return int(getattr(self, self._count))

    # Each table also has start() (the initial height, speed and the simulator's other
    # keywords) and neutral(model) (the neutral touchdown angle there, and where that is).

    def controls(self, angles: tuple[float, ...]) -> list[dict[str, Any]]:
        """The per-stride inputs of the simulator: each angle with the other fields' values."""
        keys = [k for k in self._per_stride if k not in ("touchdown_angle", "terrain")]
        values = {k: per_stride(getattr(self, k), len(angles)) for k in keys}
        return [
            {"touchdown_angle": a, **{k: values[k][i] for k in keys}} for i, a in enumerate(angles)
        ]

    def _cross(self) -> Refusals:
        unit = "stride" if self._count == "n_strides" else "step"
        needs = f"{self._count} = {self.count} needs exactly one per {unit}"
        return count_mismatches(self, self._per_stride, self.count, needs)


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class RunningSimulation(_Simulation, ApexStart):
    """``[simulation]`` for ``model.type = "slip"``: strides from an apex (Ankarali 2010)."""

    _count = "n_strides"
    _per_stride = ("touchdown_angle", "decompression_stiffness", "liftoff_length", "terrain")

    n_strides: int = param("Number of strides (apex to apex) to simulate.", Count(10000))
    touchdown_angle: object = param(
        "Leg angle at touchdown, from the vertical, positive with the foot ahead: a number, "
        '"neutral" (the neutral angle of the lossless leg at the initial apex, over '
        "terrain[0]), a table {neutral_offset = ...} (relative to that neutral angle) or an "
        "array with one angle per stride.",
        _touchdown(-_HALF_PI),
        unit="rad",
    )
    decompression_stiffness: object = param(
        "Stiffness from bottom to liftoff (default k): one value or one per stride.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="N/m",
    )
    liftoff_length: object = param(
        "Commanded liftoff leg length (Ankarali 2010 (15)), in (0.05 l0, l0]: one value or "
        "one per stride; default l0.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="m",
    )
    terrain: tuple | None = field_of(Terrain, "terrain")

    def check_model(self, model: Any) -> Refusals:
        return leg_lengths(model, "liftoff_length", self.liftoff_length)

    def start(self) -> tuple[float, float, dict[str, Any]]:
        return self.apex_height, self.apex_speed, {"terrain": self.terrain}

    def neutral(self, model: Any) -> tuple[float, str]:
        hg = self.terrain[0] if self.terrain else 0.0
        where = (
            f"apex height {self.apex_height:g} m (ground {hg:g} m), speed {self.apex_speed:g} m/s"
        )
        return model.neutral_angle(self.apex_height, self.apex_speed, hg), where


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class WalkingSimulation(_Simulation, VLOStart):
    """``[simulation]`` for ``model.type = "bslip"``: steps from a VLO (Shahbazi 2017 s.4)."""

    _count = "n_steps"
    _per_stride = ("touchdown_angle", "stiffness_update")
    _sequence = "vlo"
    _lowest = 0.0

    vlo_vertical_speed: float = param(
        "Vertical speed at the initial VLO.", Number(), 0.0, unit="m/s"
    )
    n_steps: int = param("Number of steps (VLO to VLO) to simulate.", Count(10000))
    touchdown_angle: object = param(
        "Swing-leg angle at touchdown from the vertical (Shahbazi 2017: alpha = pi/2 - "
        'angle): a number, "neutral" (the symmetric step of the lossless walker at the '
        "initial VLO height and speed), a table {neutral_offset = ...} or an array with one "
        "angle per step.",
        _touchdown(0.0),
        unit="rad",
    )
    stiffness_update: object = param(
        "Stiffness of both legs from each step's virtual bottom on (Shahbazi 2017 (63)); it "
        "carries over to later steps. One value or one per step; default: no update.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="N/m",
    )

    def start(self) -> tuple[float, float, dict[str, Any]]:
        return self.vlo_height, self.vlo_speed, {"vlo_vertical_speed": self.vlo_vertical_speed}

    def neutral(self, model: Any) -> tuple[float, str]:
        where = f"VLO height {self.vlo_height:g} m, speed {self.vlo_speed:g} m/s"
        return model.neutral_angle(self.vlo_height, self.vlo_speed), where


def touchdown_angles(
    sim: RunningSimulation | WalkingSimulation, model: Any
) -> tuple[tuple[float, ...], float | None]:
    """Resolve ``touchdown_angle``: (one angle per stride or step, the neutral angle).

    The neutral angle (None unless asked for) is computed once, on ``model`` (a
    :class:`~slipoc.SLIP` or :class:`~slipoc.BSLIP`); a missing one, or a neutral
    angle plus offset outside the allowed interval, is an
    :class:`~slipoc.options.OptionError` at the key (``touchdown_angle``...).
    """
    n, ta = sim.count, sim.touchdown_angle
    if isinstance(ta, tuple):
        return ta, None
    if isinstance(ta, float):
        return (ta,) * n, None
    neutral, where = sim.neutral(model)
    if not math.isfinite(neutral):
        raise OptionError(
            f"no neutral touchdown angle exists at {where}; give the angle as a number",
            ("touchdown_angle",),
        )
    theta = neutral + (ta.neutral_offset if isinstance(ta, NeutralOffset) else 0.0)
    low = sim._lowest
    if not low < theta < _HALF_PI:
        raise OptionError(
            f"out of range: the neutral angle {neutral:.6g} plus the offset "
            f"is {theta:.6g} rad, outside ({low:g}, pi/2)",
            ("touchdown_angle", "neutral_offset"),
        )
    return (theta,) * n, neutral


def simulate(problem: Any) -> StudyOutput:
    """Run a validated problem's ``[simulation]`` on the exact model.

    Raises :class:`~slipoc.ProblemFileError` if the file has no ``[simulation]``
    or a neutral touchdown angle is asked for and does not exist (with the
    key's line); gait failures are in the result's ``status`` (and ``run``).
    """
    if problem.simulation is None:
        raise problem.error(
            ("simulation",),
            "simulate() runs a [simulation] table; this file "
            "has a [study] (slipoc solve runs either)",
        )
    sim = problem.simulation
    model = problem.model.build()
    # The facades take the dense sampling step from their integrator settings.
    model.tolerances = dataclasses.replace(model.tolerances, dense_dt=sim.dense_dt)
    angles, neutral = problem.touchdown_angles(model)
    y, v, kw = sim.start()
    run = model.simulate(sim.count, y, v, sim.controls(angles), dense=sim.dense, **kw)
    steps = [r.stats.get("steps") for r in run.results]
    stats = {
        "n_requested": sim.count,
        "n_completed": run.n_completed,
        "neutral_angle": neutral,
        "integrator_steps": None if None in steps else sum(steps),
    }
    return StudyOutput.of_run(run, kind=sim._sequence, stats=stats, run=run)


def _run(ctx: StudyContext) -> StudyOutput:
    # Through the module attribute, so that the one runner (and a test) can replace it.
    return simulate(ctx.problem)


for _name, _models, _options, _what in (
    ("running_simulation", ("slip",), RunningSimulation, "strides of the exact damped SLIP"),
    ("walking_simulation", ("bslip",), WalkingSimulation, "steps of the exact bipedal SLIP"),
):
    register(StudyType(_name, _models, _options, _run, _what, table="simulation", resumable=False))

__all__ = [
    "NeutralOffset",
    "RunningSimulation",
    "WalkingSimulation",
    "simulate",
    "touchdown_angles",
]
