"""Named costs and constraints of a gait OCP, for problem files and Python alike.

Each entry is one option declaration (:mod:`slipoc.options`): a ``[[study.cost]]``
or ``[[study.constraint]]`` table whose ``type`` selects the entry
(:data:`COSTS`, :data:`CONSTRAINTS`), validated field by field, then applied to
a :class:`~.builder.GaitOCP` with :func:`apply_catalog`. A stride index out of
range or a quantity the stride does not have (the leg force of a map stride)
is an :class:`~slipoc.options.OptionError` naming the key path
(``cost[1].strides[0]``), which the problem-file loader turns into a
``ProblemFileError`` with the file and line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

import casadi as ca

from ...errors import InvalidParameterError
from ...options import (
    Array,
    Flag,
    Number,
    OptionError,
    Range,
    Schema,
    Tagged,
    Text,
    documented,
    field_of,
    param,
)
from ..multiple_shooting import OCPWeights
from .quantities import UnavailableQuantityError, UnknownQuantityError

if TYPE_CHECKING:
    from .builder import GaitOCP

_W = Number(0.0)  # a weight: >= 0
_INDICES = Array(Number(0, integer=True))
_STRIDES = param("Stride indices (default: every stride).", _INDICES, None)
_NODES = param("Apex node indices 1..N (default: every node after the start).", _INDICES, None)


class Entry(Schema):
    """A table of a ``Tagged`` choice: its ``type`` is a declared field (default: its own
    tag), so its dict, the results.json echo and ``Problem.to_toml`` carry it and read
    back as the same entry."""

    type: str


def tag(name: str) -> Any:
    """The ``type`` field of the entry selected by ``type = name``."""
    return param(f'"{name}": selects this table.', Text((name,)), name)


def _pick(
    ocp: GaitOCP, given: Sequence[int] | None, default: range, key: str = "strides"
) -> list[tuple[int, int]]:
    """``(position in the array, index)``, each index checked against ``default``."""
    if given is None:
        return [(-1, i) for i in default]
    for pos, i in enumerate(given):
        if i not in default:
            raise OptionError(
                f"out of range: must be in [{default.start}, {default.stop - 1}]; got {i}",
                (key, pos),
            )
    return list(enumerate(given))


def _quantity(fn: Callable[[], Any], pos: int, key: str = "strides") -> Any:
    try:
        return fn()
    except (UnavailableQuantityError, UnknownQuantityError) as e:
        raise OptionError(str(e), (key, pos) if pos >= 0 else (key,)) from None


def _actuated(ocp: GaitOCP, i: int, pos: int, quantity: str) -> None:
    """Refuse stride ``i`` unless it is an actuated stride (Chen 2020's leg actuator and hip
    torque are its inputs): ``quantity`` names what the entry needs. The error names the
    stride's index in ``strides``, or the entry's ``type`` when it applies to every stride."""
    kind = ocp.kinds[i]
    if kind != "actuated":
        has = 'an actuated stride, model.type = "actuated"'
        e = UnavailableQuantityError(quantity, i, kind, has)
        raise OptionError(str(e), ("strides", pos) if pos >= 0 else ("type",))


def _no_stiffness_input(ocp: GaitOCP, entry: str) -> None:
    """The actuated SLIP has no stiffness input (its leg actuator is a length, Chen 2020 (1))."""
    if ocp.family.name == "actuated":
        raise OptionError(
            "an actuated stride has no stiffness input: use "
            f'"actuator_effort" instead of {entry!r}',
            ("type",),
        )


def _bound_each(
    ocp: GaitOCP,
    picks: list[tuple[int, int]],
    expr: Callable[[int], ca.SX],
    bounds: Sequence[float | None],
    label: str,
) -> None:
    """``bounds[0] <= expr(i) <= bounds[1]`` for each picked index, named ``label[i]``."""
    for _, i in picks:
        ocp.subject_to(ocp.bounded(bounds[0], expr(i), bounds[1]), name=f"{label}[{i}]")


# -- costs ------------------------------------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class ApexTracking(Entry):
    """``type = "apex_tracking"``: w_y (y_i - height)^2 + w_v (dx_i - speed)^2 over apex nodes."""

    type: str = tag("apex_tracking")

    height: float | None = param("Target apex height (world frame).", Number(), None, unit="m")
    speed: float | None = param("Target apex speed.", Number(0.0), None, unit="m/s")
    weight_height: float = param("Weight of the height error.", _W, 1.0, unit="1/m^2")
    weight_speed: float = param("Weight of the speed error.", _W, 1.0, unit="s^2/m^2")
    nodes: tuple | None = _NODES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        for _, i in _pick(ocp, self.nodes, range(1, ocp.N + 1), "nodes"):
            a, r = ocp.apex[i], []
            if self.height is not None:
                r.append(self.weight_height**0.5 * (a.y - self.height))
            if self.speed is not None:
                r.append(self.weight_speed**0.5 * (a.dx - self.speed))
            if r:
                ocp.add_least_squares(ca.vertcat(*r), name=f"{name}.apex[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class InputEffort(Entry):
    """``type = "input_effort"``: w_k ((k_d - k)/k)^2 + w_r ((l0 - r_lo)/l0)^2 per stride.

    k_d is the stride's stiffness input: the decompression stiffness (running) or the
    stiffness update (walking, Shahbazi 2017 (63)).
    """

    type: str = tag("input_effort")

    stiffness: float = field_of(OCPWeights, "stiffness")
    liftoff_length: float = field_of(OCPWeights, "liftoff_length")
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        _no_stiffness_input(ocp, self.type)
        k, l0 = ocp.leg.k, ocp.leg.l0
        for _, i in _pick(ocp, self.strides, range(ocp.N)):
            u = ocp.inputs[i]
            r = [self.stiffness**0.5 * (u[ocp.family.stiffness_input] - k) / k]
            if ocp.options.free_liftoff_length:
                r.append(self.liftoff_length**0.5 * (l0 - u.liftoff_length) / l0)
            ocp.add_least_squares(ca.vertcat(*r), name=f"{name}.stride[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class InputRate(Entry):
    """``type = "input_rate"``: w_th (theta_i - theta_(i-1))^2 + w_k ((k_d,i - k_d,(i-1))/k)^2."""

    type: str = tag("input_rate")

    angle: float = param("Weight of the touchdown-angle change.", _W, 1e-4, unit="1/rad^2")
    stiffness: float = param("Weight of the relative k_d change.", _W, 0.0)

    def apply(self, ocp: GaitOCP, name: str) -> None:
        _no_stiffness_input(ocp, self.type)
        for i in range(1, ocp.N):
            u, w = ocp.inputs[i], ocp.inputs[i - 1]
            r = ca.vertcat(
                self.angle**0.5 * (u.touchdown_angle - w.touchdown_angle),
                self.stiffness**0.5
                * (u[ocp.family.stiffness_input] - w[ocp.family.stiffness_input])
                / ocp.leg.k,
            )
            ocp.add_least_squares(r, name=f"{name}.stride[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class TotalTime(Entry):
    """``type = "total_time"``: weight * (time of the last apex)."""

    type: str = tag("total_time")

    weight: float = param("Weight of the horizon's duration.", _W, 1.0, unit="1/s")

    def apply(self, ocp: GaitOCP, name: str) -> None:
        ocp.add_objective(self.weight * ocp.apex[ocp.N].t, name=name)


@documented
@dataclass(frozen=True, kw_only=True)
class TerminalState(Entry):
    """``type = "terminal_state"``: w ((y_N - height)^2 + (dx_N - speed)^2) at the last apex."""

    type: str = tag("terminal_state")

    height: float | None = field_of(ApexTracking, "height")
    speed: float | None = field_of(ApexTracking, "speed")
    weight: float = param("Weight of the terminal error.", _W, 10.0)

    def apply(self, ocp: GaitOCP, name: str) -> None:
        ApexTracking(
            height=self.height,
            speed=self.speed,
            weight_height=self.weight,
            weight_speed=self.weight,
            nodes=(ocp.N,),
        ).apply(ocp, name)


@documented
@dataclass(frozen=True, kw_only=True)
class ActuatorEffort(Entry):
    """``type = "actuator_effort"``: per actuated stride, the mean over its stance intervals
    of w_1 (u1_j / u1_max)^2 + w_2 (u2_j / u2_max)^2.

    u1 [m] is the leg actuator in series with the spring and u2 [N m] the hip torque of
    Chen 2020 (1), each scaled by its limit (0.1 m and 400 N m, the box of Chen 2020's QP),
    so the weights are dimensionless. Actuated strides only (``model.type = "actuated"``).
    """

    type: str = tag("actuator_effort")

    leg_actuator: float = param("Weight of the scaled leg-actuator input u1 / u1_max.", _W, 1.0)
    hip_torque: float = param("Weight of the scaled hip torque u2 / u2_max.", _W, 1.0)
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        hop = ocp._leg  # the actuated family's context: the limits of the inputs
        for pos, i in _pick(ocp, self.strides, range(ocp.N)):
            _actuated(ocp, i, pos, "actuator_effort")
            u = ocp.inputs[i]
            n = u.leg_actuator.numel()  # a mean, so the cost does not grow with the grid
            r = ca.vertcat(
                (self.leg_actuator / n) ** 0.5 * u.leg_actuator / hop.u1_max,
                (self.hip_torque / n) ** 0.5 * u.hip_torque / hop.u2_max,
            )
            ocp.add_least_squares(r, name=f"{name}.stride[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class ActuatorWork(Entry):
    """``type = "actuator_work"``: weight * W_i per actuated stride, W_i [J] the work of both
    actuators (:func:`slipoc.ocp.gait.actuated.actuator_work`).

    Exact for the held inputs: the hip torque's u2 (theta_end - theta_start) per interval
    (its power is u2 thetadot, Chen 2020 (1)) and the leg actuator's change of spring energy
    k/2 ((l0 + u1' - l)^2 - (l0 + u1 - l)^2) at each switch of the hold. With ``positive``
    only positive work counts, term by term (a motor that cannot recover energy), each as
    the smooth (sqrt(w^2 + s^2) + w) / 2 with s = ``smoothing``. Actuated strides only.
    """

    type: str = tag("actuator_work")

    weight: float = param("Weight of the work.", _W, 1.0, unit="1/J")
    positive: bool = param("Count only positive work (true) or the net work (false).", Flag(), True)
    smoothing: float = param(
        "Smoothing s of each positive part (overestimates it by at most s / 2).",
        Number(0.0, low_open=True),
        1.0,
        unit="J",
    )
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        from .actuated import actuator_work

        for pos, i in _pick(ocp, self.strides, range(ocp.N)):
            _actuated(ocp, i, pos, "actuator_work")
            w = actuator_work(ocp, i, positive=self.positive, smoothing=self.smoothing)
            ocp.add_objective(self.weight * w, name=f"{name}.stride[{i}]")


COSTS: dict[str, type[Entry]] = {
    "apex_tracking": ApexTracking,
    "input_effort": InputEffort,
    "input_rate": InputRate,
    "total_time": TotalTime,
    "terminal_state": TerminalState,
    "actuator_effort": ActuatorEffort,
    "actuator_work": ActuatorWork,
}


# -- constraints ----------------------------------------------------------------------
@documented
@dataclass(frozen=True, kw_only=True)
class Periodic(Entry):
    """``type = "periodic"``: the last apex equals the first (``free_start``: a gait search)."""

    type: str = tag("periodic")

    states: tuple = param(
        'Apex fields to close: "y" and/or "dx".',
        Array(Text(("y", "dx")), distinct=True),
        ("y", "dx"),
    )

    def apply(self, ocp: GaitOCP, name: str) -> None:
        first, last = ocp.apex[0], ocp.apex[ocp.N]
        ocp.subject_to(ca.vertcat(*(last[s] - first[s] for s in self.states)) == 0, name=name)


@documented
@dataclass(frozen=True, kw_only=True)
class Foothold(Entry):
    """``type = "foothold"``: stride's foot x in [lower, upper] (a stepping stone, a target)."""

    type: str = tag("foothold")

    stride: int = param("The stride whose foot it is.", Number(0, integer=True))
    interval: tuple = param("Allowed foot x [lower, upper].", Range(Number()), unit="m")

    def apply(self, ocp: GaitOCP, name: str) -> None:
        ((_, i),) = _pick(ocp, (self.stride,), range(ocp.N), "stride")
        lo, hi = self.interval
        ocp.subject_to(ocp.bounded(lo, ocp.foot[i].x, hi), name=name)


@documented
@dataclass(frozen=True, kw_only=True)
class ApexClearance(Entry):
    """``type = "apex_clearance"``: apex i at least ``clearance`` above the ground under foot i.

    By default on every stride whose apex is a decision (a given start is not one).
    """

    type: str = tag("apex_clearance")

    clearance: float = param("Least apex height above that ground.", Number(0.0), unit="m")
    strides: tuple | None = _STRIDES  # default: the strides whose apex is a decision

    def apply(self, ocp: GaitOCP, name: str) -> None:
        # A given start is no decision: by default the apexes the OCP chooses.
        first = 0 if ocp.options.free_start or self.strides is not None else 1
        for _, i in _pick(ocp, self.strides, range(first, ocp.N)):
            ocp.subject_to(
                ocp.apex[i].y - ocp.ground[i] >= self.clearance, name=f"{name}.stride[{i}]"
            )


@documented
@dataclass(frozen=True, kw_only=True)
class Obstacle(Entry):
    """``type = "obstacle"``: a keep-out box cleared in the flight after stride ``after``."""

    type: str = tag("obstacle")

    after: int = param("The stride whose liftoff starts that flight.", Number(0, integer=True))
    x: tuple = param("The box's [x_min, x_max].", Range(Number()), unit="m")
    top: float = param("The box's top (world frame).", Number(), unit="m")
    margin: float = param("Least height of the arc above the top.", Number(0.0), 0.0, unit="m")

    def apply(self, ocp: GaitOCP, name: str) -> None:
        from .terrain import Box

        ((_, i),) = _pick(ocp, (self.after,), range(ocp.N), "after")
        ocp.avoid(Box(self.x[0], self.x[1], self.top, self.margin), after=i, name=name)


@documented
@dataclass(frozen=True, kw_only=True)
class MaxLegForce(Entry):
    """``type = "max_leg_force"``: axial leg force (Ankarali 2010 (14)) along stance <= force."""

    type: str = tag("max_leg_force")

    force: float = param("Largest leg force.", Number(0.0, low_open=True), unit="N")
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        for pos, i in _pick(ocp, self.strides, range(ocp.N)):
            F = _quantity(partial(ocp.leg_force, i), pos)
            ocp.subject_to(F <= self.force, name=f"{name}.stride[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class StanceTime(Entry):
    """``type = "stance_time"``: touchdown-to-liftoff time in [lower, upper]."""

    type: str = tag("stance_time")

    bounds: tuple = param("[lower, upper] stance time.", Range(Number(0.0)), unit="s")
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        picks = _pick(ocp, self.strides, range(ocp.N))
        _bound_each(ocp, picks, lambda i: ocp.duration(i, "stance"), self.bounds, name + ".stride")


@documented
@dataclass(frozen=True, kw_only=True)
class SpeedBounds(Entry):
    """``type = "speed"``: apex speed in [lower, upper] at the apex nodes."""

    type: str = tag("speed")

    bounds: tuple = param("[lower, upper] apex speed.", Range(Number(0.0)), unit="m/s")
    nodes: tuple | None = _NODES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        picks = _pick(ocp, self.nodes, range(1, ocp.N + 1), "nodes")
        _bound_each(ocp, picks, lambda i: ocp.apex[i].dx, self.bounds, name + ".apex")


@documented
@dataclass(frozen=True, kw_only=True)
class InputBoundsConstraint(Entry):
    """``type = "input_bounds"``: per-stride input ranges tighter than the OCP's box."""

    type: str = tag("input_bounds")

    touchdown_angle: tuple | None = param("[lower, upper].", Range(Number()), None, unit="rad")
    stiffness: tuple | None = param("[lower, upper] of k_d.", Range(Number(0.0)), None, unit="N/m")
    liftoff_length: tuple | None = param(
        "[lower, upper] of r_lo.", Range(Number(0.0)), None, unit="m"
    )
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        keys = {
            "touchdown_angle": "touchdown_angle",
            "stiffness": ocp.family.stiffness_input,
            "liftoff_length": "liftoff_length",
        }
        for _, i in _pick(ocp, self.strides, range(ocp.N)):
            for field, key in keys.items():
                box = getattr(self, field)
                if box is None:
                    continue
                if key == "liftoff_length" and not ocp.options.free_liftoff_length:
                    raise OptionError("needs free_liftoff_length = true", (field,))
                ocp.subject_to(
                    ocp.bounded(box[0], ocp.inputs[i][key], box[1]),
                    name=f"{name}.stride[{i}].{field}",
                )


@documented
@dataclass(frozen=True, kw_only=True)
class FrictionCone(Entry):
    """``type = "friction_cone"``: |F_x| <= mu F_y for the ground reaction at every stance
    node (:meth:`~.builder.GaitOCP.ground_reaction`). On an actuated stride at both ends of
    every hold interval (the hip torque's part jumps at a switch) and at ``samples`` points
    inside it (:func:`slipoc.ocp.gait.actuated.cone_forces`).

    F [N] is the force of the ground on the foot: the axial leg force (Ankarali 2010 (14)),
    plus the hip torque's normal force u2 / l on an actuated stride (Chen 2020). mu is
    dimensionless. Exact and actuated strides (a map stride has no stance trajectory).
    """

    type: str = tag("friction_cone")

    coefficient: float = param(
        "Friction coefficient mu (dimensionless).", Number(0.0, low_open=True)
    )
    samples: int = param(
        "Points inside each hold interval of an actuated stance where the cone is checked.",
        Number(0, 50, integer=True),
        3,
    )
    strides: tuple | None = _STRIDES

    def apply(self, ocp: GaitOCP, name: str) -> None:
        from .actuated import friction_cone, stance_cone_forces

        for pos, i in _pick(ocp, self.strides, range(ocp.N)):
            F = _quantity(partial(ocp.ground_reaction, i), pos)
            actuated = ocp.kinds[i] == "actuated"
            fx, fy = stance_cone_forces(ocp, i, self.samples) if actuated else (F.x, F.y)
            ocp.subject_to(friction_cone(fx, fy, self.coefficient) >= 0, name=f"{name}.stride[{i}]")


@documented
@dataclass(frozen=True, kw_only=True)
class ApexTarget(Entry):
    """``type = "apex_target"``: apex height and/or speed equal to the targets at one apex
    node (default: the last), a hard goal where ``terminal_state`` is a soft one."""

    type: str = tag("apex_target")

    height: float | None = field_of(ApexTracking, "height")
    speed: float | None = field_of(ApexTracking, "speed")
    node: int | None = param("The apex node 1..N (default: the last).", Number(1, integer=True),
                             None)  # fmt: skip

    def apply(self, ocp: GaitOCP, name: str) -> None:
        if self.height is None and self.speed is None:
            raise OptionError("give a target height, speed or both", ("height",))
        i = ocp.N if self.node is None else self.node
        if not 1 <= i <= ocp.N:
            raise OptionError(f"out of range: must be in [1, {ocp.N}]; got {i}", ("node",))
        a = ocp.apex[i]
        goal = [(a.y, self.height), (a.dx, self.speed)]
        gap = ca.vertcat(*(e - v for e, v in goal if v is not None))
        ocp.subject_to(gap == 0, name=f"{name}.apex[{i}]")


CONSTRAINTS: dict[str, type[Entry]] = {
    "periodic": Periodic,
    "foothold": Foothold,
    "apex_clearance": ApexClearance,
    "obstacle": Obstacle,
    "max_leg_force": MaxLegForce,
    "stance_time": StanceTime,
    "speed": SpeedBounds,
    "input_bounds": InputBoundsConstraint,
    "friction_cone": FrictionCone,
    "apex_target": ApexTarget,
}


def apply_catalog(ocp: GaitOCP, costs: Any = (), constraints: Any = ()) -> None:
    """Validate ``[[cost]]`` and ``[[constraint]]`` tables (dicts or entries) and add them.

    Every table is checked before any is added, so a bad one adds nothing; the
    error's key path starts with ``cost[i]`` or ``constraint[i]``.
    """
    checked = []
    for key, items, choices in (("cost", costs, COSTS), ("constraint", constraints, CONSTRAINTS)):
        if items is None or (isinstance(items, (list, tuple)) and not items):
            continue
        try:
            entries = Tagged(choices, many=True).check(
                list(items) if isinstance(items, tuple) else items
            )
        except OptionError as e:
            raise e.within(key) from None
        checked += [(key, j, e) for j, e in enumerate(entries)]
    mark = ocp.checkpoint()  # nothing is added unless every entry applies
    for key, j, entry in checked:
        try:
            entry.apply(ocp, f"{key}[{j}].{entry.type}")
        except OptionError as e:
            ocp.rollback(mark)
            raise e.within(key, j) from None
        except InvalidParameterError as e:  # the builder refused it (a constant constraint)
            ocp.rollback(mark)
            raise OptionError(str(e), (key, j)) from None
