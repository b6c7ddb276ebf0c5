"""Disturbances of a closed-loop run: what changes the plant, and what the controller sees.

The kinds, each a :class:`Disturbance` (a hook with no-op defaults, so a run
takes any list of them):

:class:`ApexPush`
    a horizontal velocity change [m/s] at chosen apexes: the plant continues
    from ``(y, dx + dv)`` and the controller measures the pushed state (an
    impulse at the apex, before the decision).
:class:`ParameterMismatch`
    the plant is another SLIP than the one the controller plans on (relative
    factors on m, k, l0, b): plan on one model, run another.
:class:`TerrainPreview`
    the ground is a profile h(x) (:mod:`slipoc.ocp.gait.terrain`) that the
    controller knows only ``preview`` metres ahead of its apex; beyond, it
    assumes the last height it saw. The plant's foot lands where the leg tip
    first meets the true profile.
:class:`GroundHeights`
    the ground height under each touchdown, one per stride, known to the
    controller in advance (the ``terrain`` of :meth:`slipoc.SLIP.simulate` and
    of the deadbeat study; Ankarali 2010 s.5.2's controller knows the ground).
:class:`MeasurementNoise`
    the controller measures the apex height and speed with i.i.d. noise
    (uniform in ``[-a, a]``, as Chen 2020 Fig. 7, or normal with standard
    deviation ``a``), from a seeded generator: the same seed, the same noise.
    With an :class:`~slipoc.ActuatedSLIP` the noise is on both speeds at every
    plan of the controller (:meth:`MeasurementNoise.speeds`), as Chen 2020 s.IV-B.
:class:`PushAfterDecision`
    the first decision is taken on the undisturbed apex, the plant flies from the
    disturbed one (Chen 2020 Fig. 4b).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .._common import check_sequence
from ..errors import InvalidParameterError
from ..ocp.gait.replay import _contact
from ..ocp.gait.terrain import StrideHeights, Terrain, as_terrain
from ..results import EventState
from ..validation import check_choice, check_positive, check_real


def neutral_foot_ahead(apex: EventState, ground_height: float, leg: Any) -> float:
    """How far ahead of ``apex`` [m] the spring-mass neutral point puts the foot on ground at
    ``ground_height`` [m]: the leg at its linear-spring neutral angle after the fall to it."""
    s = min(1.0, apex.dx * math.pi * math.sqrt(leg.m / leg.k) / (2 * leg.l0))
    th = math.asin(s)
    drop = max(apex.y - ground_height - leg.l0 * math.cos(th), 0.0)
    return apex.dx * math.sqrt(2 * drop / leg.g) + leg.l0 * math.sin(th)


class Disturbance:
    """A disturbance of a closed-loop run; every hook defaults to "no change".

    The loop calls, per stride ``i``: :meth:`push` on the true apex (the plant's
    state changes), then :meth:`measure` on what the controller will see;
    :meth:`plant` once, on the plant, before the run; :meth:`reset` first (a
    seeded disturbance restarts its generator, so runs are reproducible).
    """

    def reset(self) -> None:
        return None

    def plant(self, plant: Any) -> Any:
        """The plant the run integrates (default: unchanged)."""
        return plant

    def push(self, stride: int, state: EventState) -> EventState:
        """The true apex after the disturbance acts on it (default: unchanged)."""
        return state

    def measure(self, stride: int, state: EventState) -> EventState:
        """The apex the controller measures (default: the true one)."""
        return state


def _finite(name: str, v: Any) -> float:
    return check_real(name, v)


class ApexPush(Disturbance):
    """A horizontal velocity change ``dv`` [m/s] at the apex of chosen strides.

    ``pushes`` maps the stride index (its starting apex, 0 = the initial apex)
    to ``dv``. The plant continues from the pushed apex and the controller
    measures it (the push acts before the decision). A push that would make the
    speed negative ends the run as ``"control_failed"`` (the stride refuses a
    negative apex speed), with the strides before it kept.

    >>> p = ApexPush({2: 0.3})
    >>> p.push(2, EventState(0.0, 0.0, 1.6, 3.0, 0.0)).dx
    3.3
    """

    def __init__(self, pushes: Mapping[int, float]) -> None:
        if not isinstance(pushes, Mapping) or not pushes:
            raise InvalidParameterError("pushes", pushes, "a non-empty {stride: dv} mapping")
        self.pushes: dict[int, float] = {}
        for i, dv in pushes.items():
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
                raise InvalidParameterError("pushes stride", i, "an integer >= 0")
            self.pushes[int(i)] = _finite(f"pushes[{i}]", dv)

    def push(self, stride: int, state: EventState) -> EventState:
        dv = self.pushes.get(stride, 0.0)
        if dv == 0.0:
            return state
        return EventState(state.t, state.x, state.y, state.dx + dv, state.dy, dict(state.extra))


class ParameterMismatch(Disturbance):
    """The plant is the controller's SLIP with its parameters scaled.

    Factors (dimensionless, > 0) on mass ``m``, stiffness ``k``, rest length
    ``l0`` and damping ``b``; the plan uses the nominal leg, the plant the
    scaled one (gravity and the integrator tolerances are kept).

    >>> import slipoc
    >>> ParameterMismatch(k=1.1).plant(slipoc.SLIP(1.0, 1000.0, 1.0, 2.0)).k
    1100.0
    """

    def __init__(self, *, m: float = 1.0, k: float = 1.0, l0: float = 1.0, b: float = 1.0):
        self.factors = {
            "m": check_positive("m factor", m),
            "k": check_positive("k factor", k),
            "l0": check_positive("l0 factor", l0),
            "b": check_real("b factor", b, 0.0),
        }

    def plant(self, plant: Any) -> Any:
        f = self.factors
        from ..actuated_slip import ActuatedSLIP

        if isinstance(plant, ActuatedSLIP):
            if f["b"] != 1.0:
                raise InvalidParameterError(
                    "b factor", f["b"], "1 with an ActuatedSLIP (its leg has no damping)"
                )
            return ActuatedSLIP(
                plant.m * f["m"],
                plant.k * f["k"],
                plant.l0 * f["l0"],
                plant.g,
                plant.w_max,
                plant.takeoff,
                collapse_length=plant.collapse_length * f["l0"],
                swing_clearance=plant.swing_clearance,
                rtol=plant.tolerances.rtol,
                atol=plant.tolerances.atol,
            )
        return type(plant)(
            plant.m * f["m"],
            plant.k * f["k"],
            plant.l0 * f["l0"],
            plant.b * f["b"],
            plant.g,
            collapse_length=plant.collapse_length * f["l0"],
            rtol=plant.tolerances.rtol,
            atol=plant.tolerances.atol,
        )


class TerrainPreview(Disturbance):
    """Ground that is a profile h(x) [m], known to the controller ``preview`` [m] ahead.

    At the apex at ``x_a`` the controller knows ``h(x)`` for ``x <= x_a +
    preview`` and assumes ``h(x_a + preview)`` beyond (the furthest height it
    has seen). Its expected touchdown heights (``Observation.ground_ahead``)
    are that known profile at the feet it predicts: the first at the foot
    advance of the last stride (before any stride: the spring-mass neutral
    point, ``sin(theta) = v pi sqrt(m / k) / (2 l0)``, after the descent), the
    later ones a stride length apart. The plant's foot lands where the leg
    tip's ballistic descent first meets the true profile
    (:func:`slipoc.ocp.gait.replay`'s contact search); a walker's swing tip where it
    first meets it in single stance (:func:`slipoc.sim.walking_terrain.terrain_contact`,
    as :meth:`slipoc.BSLIP.simulate` with ``terrain=h``).
    """

    def __init__(self, terrain: Any, preview: float) -> None:
        t = as_terrain(terrain)
        if isinstance(t, StrideHeights):
            raise InvalidParameterError("terrain", "StrideHeights", "a height profile over x")
        self.terrain: Terrain = t
        self.preview = check_real("preview", preview, 0.0)
        self._f = t.function()
        self._args = [t.values[k] for k in t.symbols]

    def height(self, x: float) -> float:
        """The true ground height [m] at ``x`` [m]."""
        return float(self._f(x, *self._args))

    def known(self, apex_x: float) -> Callable[[float], float]:
        """The profile the controller knows at an apex at ``apex_x`` [m]."""
        edge = apex_x + self.preview
        h_edge = self.height(edge)
        return lambda x: self.height(x) if x <= edge else h_edge

    def ground_ahead(self, apex: EventState, k: int, leg: Any, last: Any) -> tuple[float, ...]:
        """The controller's expected ground under the next ``k`` touchdowns [m]."""
        known = self.known(apex.x)
        # The last stride's foot advance and length (a walking step: its fore foot, VLO).
        foot_x = getattr(last, "foot_x", getattr(last, "x_fore", math.nan))
        end = getattr(last, "apex", getattr(last, "vlo_next", None))
        if last is not None and last.ok and math.isfinite(foot_x) and end is not None:
            foot, length = float(foot_x), float(end.x)
        else:
            foot = neutral_foot_ahead(apex, known(apex.x), leg)
            length = 2 * foot
        return tuple(known(apex.x + foot + j * length) for j in range(k))

    def contact(self, apex: EventState, theta: float, leg: Any) -> tuple[float | None, bool]:
        """``(ground height [m], face contact)`` where the plant's leg tip meets the ground."""
        return _contact(self.terrain, self.terrain.values, apex, theta, leg.l0, leg.g)


class GroundHeights(Disturbance):
    """The ground height [m] under each touchdown, one per stride, known in advance.

    Stride ``i``'s foot lands on ground at ``heights[i]`` and the controller knows the
    heights ahead (``Observation.ground_ahead[j] = heights[i + j]``, the last repeating
    past the end), as :meth:`slipoc.SLIP.simulate` with ``terrain=heights`` and
    :meth:`slipoc.control.DeadbeatController.run` with ``terrain=``. Running SLIP only;
    a run of ``n`` strides needs at least ``n`` heights. For ground that is a profile
    over x, known only a preview ahead, use :class:`TerrainPreview`.

    >>> GroundHeights([0.0, 0.05, 0.1]).ahead(1, 3)
    (0.05, 0.1, 0.1)
    """

    def __init__(self, heights: Any) -> None:
        if isinstance(heights, (list, tuple)) or (
            isinstance(heights, np.ndarray) and heights.ndim == 1
        ):
            n = max(len(heights), 1)  # an empty sequence is refused below, by name
        else:
            n = 1
        self.heights: list[float] = check_sequence("heights", heights, n, "stride")

    def at(self, stride: int) -> float:
        """The ground height [m] under stride ``stride``'s touchdown."""
        return self.heights[stride]

    def ahead(self, stride: int, k: int) -> tuple[float, ...]:
        """The heights [m] under the next ``k`` touchdowns from stride ``stride``."""
        last = len(self.heights) - 1
        return tuple(self.heights[min(j, last)] for j in range(stride, stride + k))


class MeasurementNoise(Disturbance):
    """I.i.d. noise on the measured apex height [m] and speed [m/s], from a seeded generator.

    ``distribution="uniform"``: in ``[-a, a]`` (Chen 2020 Fig. 7's noise on the
    speeds); ``"normal"``: standard deviation ``a``. The generator restarts at
    :meth:`reset` (every run), so one seed gives one noise sequence.
    """

    DISTRIBUTIONS = ("uniform", "normal")

    def __init__(
        self,
        *,
        height: float = 0.0,
        speed: float = 0.0,
        distribution: str = "uniform",
        seed: int = 0,
    ) -> None:
        self.height = check_real("height noise", height, 0.0)
        self.speed = check_real("speed noise", speed, 0.0)
        self.distribution = check_choice("distribution", distribution, self.DISTRIBUTIONS)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidParameterError("seed", seed, "an integer >= 0")
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def speeds(self, dx: float, dy: float) -> tuple[float, float]:
        """Both speeds [m/s] as measured at one plan of an actuated-SLIP controller.

        Chen 2020 s.IV-B: noise of bound ``speed`` on the horizontal and the
        vertical speed at every plan (the apex and each re-plan inside the stride;
        the same draws as :class:`~slipoc.control.flat.FlatController`'s own
        ``noise``); ``height`` must be 0 there (positions are measured exactly).
        """
        if self.speed <= 0.0:
            return dx, dy
        if self.distribution == "uniform":
            e = self.rng.uniform(-self.speed, self.speed, 2)
        else:
            e = self.rng.normal(0.0, self.speed, 2)
        return dx + e[0], dy + e[1]

    def measure(self, stride: int, state: EventState) -> EventState:
        a = np.array([self.height, self.speed])
        if self.distribution == "uniform":
            e = self.rng.uniform(-1.0, 1.0, 2) * a
        else:
            e = self.rng.normal(0.0, 1.0, 2) * a
        return EventState(
            state.t, state.x, state.y + e[0], state.dx + e[1], state.dy, dict(state.extra)
        )


class PushAfterDecision(Disturbance):
    """A push just after the first apex, after the controller decided (Chen 2020 Fig. 4b).

    The controller measures the undisturbed apex ``seen = (height [m], speed [m/s])``
    at stride 0 while the plant flies from the run's start (the disturbed apex);
    later strides are measured as they are.

    >>> PushAfterDecision((1.02, 4.5)).measure(0, EventState(0.0, 0.0, 1.6, 3.0, 0.0)).dx
    4.5
    """

    def __init__(self, seen: Any) -> None:
        if isinstance(seen, str) or not hasattr(seen, "__len__") or len(seen) != 2:
            raise InvalidParameterError("seen", seen, "(apex height [m], apex speed [m/s])")
        self.seen = (
            check_real("seen height", seen[0], 0.0, low_open=True),
            check_real("seen speed", seen[1], 0.0),
        )

    def measure(self, stride: int, state: EventState) -> EventState:
        if stride != 0:
            return state
        y, v = self.seen
        return EventState(state.t, state.x, y, v, 0.0, dict(state.extra))


__all__ = [
    "Disturbance",
    "PushAfterDecision",
    "ApexPush",
    "ParameterMismatch",
    "TerrainPreview",
    "GroundHeights",
    "MeasurementNoise",
]
