"""Damped monopedal SLIP (running), Ankarali 2010 (1)-(2), as casadi SX.

Stance state (polar, foot at the origin of the leg frame)::

    xs = (r, theta, rdot, thetadot)

with theta from the upward vertical, positive when the foot is ahead of the
mass (slipoc convention, docs/conventions.md): the mass is at
``(x_foot - r sin(theta), y_foot + r cos(theta))``.

The model's constants are a :class:`RunningParams` (m, k, l0, b, g,
collapse_length), the inputs chosen at each apex a :class:`StrideInputs`
(touchdown angle, decompression stiffness, liftoff length, ground height); each
has one ``vector()`` in the order of its ``NAMES``. The stance right-hand side and
events take one concatenated *stance vector* ``p = (m, k, l0, b, g, r_lo, r_min)``
(:data:`PARAMS`, built only by :func:`stance_vector`): mass [kg], the leg
stiffness of the current sub-phase [N/m] (k in compression, the decompression
stiffness k_d after bottom), rest length [m], damping [N s/m], gravity [m/s^2],
the commanded liftoff length [m] (Ankarali 2010 (15); l0 by default) and the length
below which the leg counts as collapsed [m]. It is the integrator's layout, an
implementation detail of the exact simulator's fused step.

Equations of motion, Ankarali 2010 (1)-(2) with the gravity torque's sign corrected
(Ankarali 2010; see docs/references.md, "Corrections"): from the Lagrangian
``T = m/2 (rdot^2 + r^2 thetadot^2)``, ``V = m g r cos(theta) + k/2 (l0 - r)^2``
and the damper force ``-b rdot`` along the leg,

    m rddot = m r thetadot^2 + k (l0 - r) - m g cos(theta) - b rdot
    d/dt (m r^2 thetadot) = + m g r sin(theta)

Flight is ballistic and solved in closed form here (touchdown and apex), so the
exact simulator integrates only the stance phase.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import astuple, dataclass
from functools import cache
from typing import Any, ClassVar, Generic, TypeVar

import casadi as ca
import numpy as np

from .params import SpringLegParams

PARAMS = ("m", "k", "l0", "b", "g", "r_lo", "r_min")
#: The state type of :func:`stride_status` (an event record).
S = TypeVar("S")

STATE = ("r", "theta", "rdot", "thetadot")

#: Event function components of :func:`stance_events`, in order.
EVENTS = ("bottom", "force_zero", "length", "height", "collapse", "forward_speed")
EV_BOTTOM, EV_FORCE, EV_LENGTH, EV_HEIGHT, EV_COLLAPSE, EV_DX = range(len(EVENTS))


@dataclass(frozen=True)
class RunningParams(SpringLegParams):
    """The physical parameters of the damped running SLIP, Ankarali 2010 (1)-(2).

    ``m`` mass [kg], ``k`` leg stiffness in compression [N/m], ``l0`` leg rest
    length [m], ``b`` leg damping [N s/m], ``g`` gravity [m/s^2] and
    ``collapse_length`` the leg length below which a stride is ``leg_collapsed``
    [m] (None: 0.05 l0), in the order of ``NAMES`` (:class:`SpringLegParams`).
    The values are not checked here: :class:`slipoc.SLIP` validates them and gives
    its ``parameters``.

    >>> RunningParams(m=1.0, k=1000.0, l0=1.0).vector().tolist()
    [1.0, 1000.0, 1.0, 0.0, 9.81, 0.05]
    """

    @property
    def r_min(self) -> float:
        """The collapse length r_min [m] of the stance vector, its default resolved."""
        return self.min_length


@dataclass(frozen=True)
class StrideInputs:
    """The inputs of one running stride, chosen at its apex.

    ``touchdown_angle`` the leg angle at touchdown [rad] from the vertical, foot
    ahead positive (docs/conventions.md); ``decompression_stiffness`` k_d, the
    leg stiffness from bottom to liftoff [N/m] (Ankarali 2010's energy input);
    ``liftoff_length`` r_lo, the commanded liftoff length [m] (Ankarali 2010 (15));
    ``ground_height`` the ground under this stride's touchdown [m]. Resolved
    values (no defaults left); :meth:`of` fills in the model's defaults and
    :meth:`slipoc.SLIP.stride_inputs` validates them.

    >>> StrideInputs.of(RunningParams(1.0, 1000.0, 1.0), 0.2).vector().tolist()
    [0.2, 1000.0, 1.0, 0.0]
    """

    touchdown_angle: float
    decompression_stiffness: float
    liftoff_length: float
    ground_height: float = 0.0

    #: The order of :meth:`vector` and of a Function's ``inputs`` argument.
    NAMES: ClassVar[tuple[str, ...]] = (
        "touchdown_angle",
        "decompression_stiffness",
        "liftoff_length",
        "ground_height",
    )
    UNITS: ClassVar[tuple[str, ...]] = ("rad", "N/m", "m", "m")

    @classmethod
    def of(
        cls,
        params: RunningParams,
        touchdown_angle: float,
        decompression_stiffness: float | None = None,
        liftoff_length: float | None = None,
        ground_height: float = 0.0,
    ) -> StrideInputs:
        """The inputs with the model's defaults: k_d = k, r_lo = l0."""
        return cls(
            touchdown_angle,
            params.k if decompression_stiffness is None else decompression_stiffness,
            params.l0 if liftoff_length is None else liftoff_length,
            ground_height,
        )

    def vector(self) -> np.ndarray:
        """The floats in the order of :data:`NAMES`."""
        return np.array(astuple(self), dtype=float)

    @classmethod
    def symbols(cls, name: str = "inputs") -> ca.SX:
        """A symbolic ``inputs`` argument for the Function builders (layout :data:`NAMES`)."""
        return ca.SX.sym(name, len(cls.NAMES))

    def record(self, apex_height: float, apex_speed: float) -> dict[str, float]:
        """``StrideResult.inputs``: the start apex and these inputs, by name (results.json)."""
        return {"apex_height": apex_height, "apex_speed": apex_speed, **self.__dict__}


#: Positions in :meth:`StrideInputs.vector` (and a Function's ``inputs``).
IN_TOUCHDOWN_ANGLE, IN_DECOMPRESSION_STIFFNESS, IN_LIFTOFF_LENGTH, IN_GROUND_HEIGHT = range(4)


def stance_vector(params: Sequence[Any] | np.ndarray | ca.SX, liftoff_length: Any) -> list[Any]:
    """The stance vector :data:`PARAMS` from a ``params`` vector and the liftoff length.

    The one place the integrator's layout ``(m, k, l0, b, g, r_lo, r_min)`` is
    assembled: :class:`RunningParams`' vector (numbers, or its ``symbols()``) with
    the stride input r_lo [m] (``StrideInputs.liftoff_length``) put in. The
    compression stiffness k is in it; the decompression phase puts k_d in its place.
    """
    return [params[0], params[1], params[2], params[3], params[4], liftoff_length, params[5]]


def unpack_params(p):
    return [p[i] for i in range(len(PARAMS))]


def stance_rhs(xs, p):
    """Ankarali 2010 (1)-(2), corrected gravity torque; returns d/dt xs."""
    r, th, rd, thd = xs[0], xs[1], xs[2], xs[3]
    m, k, l0, b, g = p[0], p[1], p[2], p[3], p[4]
    rdd = r * thd**2 + (k * (l0 - r) - b * rd) / m - g * ca.cos(th)
    thdd = (g * ca.sin(th) - 2 * rd * thd) / r
    return ca.vertcat(rd, thd, rdd, thdd)


def leg_force(xs, p):
    """Axial leg force [N], pushing positive: k (l0 - r) - b rdot, Ankarali 2010 (14)."""
    return p[1] * (p[2] - xs[0]) - p[3] * xs[2]


def polar_to_cartesian(xs, foot_x, foot_y):
    """Mass position and velocity ``(x, y, dx, dy)`` from the stance state."""
    r, th, rd, thd = xs[0], xs[1], xs[2], xs[3]
    s, c = ca.sin(th), ca.cos(th)
    return ca.vertcat(foot_x - r * s, foot_y + r * c, -rd * s - r * thd * c, rd * c - r * thd * s)


def cartesian_to_polar(x, y, dx, dy, foot_x, foot_y):
    """Inverse of :func:`polar_to_cartesian` (leg in the upper half plane)."""
    X = foot_x - x  # horizontal distance from the mass to the foot
    Y = y - foot_y
    r = ca.sqrt(X**2 + Y**2)
    th = ca.atan2(X, Y)
    s, c = X / r, Y / r
    rd = -dx * s + dy * c
    thd = (-dx * c - dy * s) / r
    return ca.vertcat(r, th, rd, thd)


def stance_events(xs, p):
    """Event functions during stance, components named by :data:`EVENTS`.

    bottom: rdot (- to + at maximum compression); force_zero: the leg force
    (+ to - at liftoff, Ankarali 2010 (14)); length: r - r_lo (- to + at the
    commanded liftoff length, Ankarali 2010 (15)); height: height of the mass above
    the foot, r cos(theta) (+ to -: the mass hits the ground); collapse:
    r - r_min (+ to -); forward_speed: dx (+ to -: the mass moves backward).
    """
    r, th, rd, thd = xs[0], xs[1], xs[2], xs[3]
    dx = -rd * ca.sin(th) - r * thd * ca.cos(th)
    return ca.vertcat(rd, leg_force(xs, p), r - p[5], r * ca.cos(th), r - p[6], dx)


def forward_motion_at_touchdown(dx_touchdown: float, touchdown_angle: float) -> str:
    """The one definition of ``"backward"`` (docs/conventions.md), at touchdown.

    A stride is backward when the forward speed ``dx`` falls to zero or below at
    any time in stance after a touchdown with ``dx > 0``, or becomes negative
    after a touchdown with ``dx = 0``. Returns

    * ``"backward"`` when that is already decided at touchdown: ``dx < 0``, or
      ``dx = 0`` with the foot ahead of the mass (``touchdown_angle > 0``): the
      axial leg force is never negative in stance (``k (l0 - r) - b rdot`` with
      ``r <= l0`` and ``rdot < 0`` at touchdown), so it pushes the mass backward
      at once;
    * ``"hop"`` for a vertical hop (``dx = 0`` and ``touchdown_angle = 0``):
      ``dx`` stays exactly zero, which is valid;
    * ``"monitor"`` otherwise: the stance phases watch ``forward_speed``
      crossing from + to - (the exact simulators) or test ``dx <= 0`` at the
      bottom and liftoff (the analytic maps, which cannot see between events).
    """
    if dx_touchdown < 0.0 or (dx_touchdown == 0.0 and touchdown_angle > 0.0):
        return "backward"
    if dx_touchdown == 0.0 and touchdown_angle == 0.0:
        return "hop"
    return "monitor"


@dataclass(frozen=True)
class StrideSeen(Generic[S]):
    """What a path (the exact simulator, a map) saw of a running stride, stage by stage.

    ``start`` is the apex record; ``gap`` [m] the apex height above the touchdown
    height (``h_g + l0 cos(theta_td)``); ``touchdown`` the touchdown record (None
    when not reached) with its leg speed ``touchdown_rdot`` [m/s] and ``motion``,
    :func:`forward_motion_at_touchdown`'s answer; ``stance_failure`` the first
    failure in stance as ``(status, reason, state)`` (the exact simulator's events,
    a map's checks at its bottom and liftoff); ``liftoff`` the liftoff record (None
    when not reached) with its vertical speed ``liftoff_dy`` [m/s]. A path adds the
    later stages with :func:`dataclasses.replace` as it reaches them.
    """

    start: S
    gap: float
    touchdown: S | None = None
    touchdown_rdot: float = -1.0
    motion: str = "monitor"
    stance_failure: tuple[str, str, S] | None = None
    liftoff: S | None = None
    liftoff_dy: float = 0.0


def stride_status(seen: StrideSeen[S]) -> tuple[str, str, S | None] | None:
    """The status of a running stride, shared by the exact simulator and the maps.

    The one status ladder of docs/conventions.md ("Statuses", precedence), for
    both paths; each path only says what it saw (:class:`StrideSeen`). Returns
    ``(status, reason, failure_state)``, checked in this order, the first that
    holds winning:

    1. ``no_touchdown`` at ``start``: the apex is below the touchdown height
       (``gap < 0``);
    2. ``no_touchdown`` at ``touchdown``: the mass moves away from the foot
       (``touchdown_rdot >= 0``), the leg cannot load;
    3. ``backward`` at ``touchdown``: ``motion == "backward"``
       (docs/conventions.md, "Moving backward: one definition");
    4. ``stance_failure``, as the path reports it;
    5. ``no_flight`` at ``liftoff``: ``liftoff_dy <= 0``, no apex follows
       (Ankarali 2010 s.2: flight needs an upward liftoff speed);
    6. ``("ok", "", None)``.

    A stage not reached yet (``touchdown`` or ``liftoff`` None) makes the verdict
    None while no earlier check failed, so the exact simulator asks after each
    stage and integrates on only while the answer is None. A NaN fails no check
    (the result invariants, :func:`slipoc.results.checked`, report it).
    """
    gap = seen.gap
    touchdown, liftoff, liftoff_dy = seen.touchdown, seen.liftoff, seen.liftoff_dy
    start = seen.start
    if gap < 0.0:
        return "no_touchdown", f"the apex is {-gap:.6g} m below the touchdown height", start
    if touchdown is None:
        return None
    if seen.touchdown_rdot >= 0.0:
        return (
            "no_touchdown",
            "the mass moves away from the foot at touchdown (rdot >= 0): the leg cannot load",
            touchdown,
        )
    if seen.motion == "backward":
        return (
            "backward",
            "no forward speed at touchdown with the foot ahead: the leg pushes the mass back",
            touchdown,
        )
    if seen.stance_failure is not None:
        return seen.stance_failure
    if liftoff is None:
        return None
    if liftoff_dy <= 0.0:
        return (
            "no_flight",
            f"vertical velocity at liftoff is {liftoff_dy:.6g} m/s <= 0: no apex follows",
            liftoff,
        )
    return "ok", "", None


def mechanical_energy(x_cart, p, spring_compression):
    """Kinetic + gravitational (y from the world ground, y = 0) + spring energy [J].

    ``x_cart = (x, y, dx, dy)``; plain arithmetic, so it evaluates numbers
    (flight states: ``spring_compression = 0``) as well as SX.
    """
    m, k, g = p[0], p[1], p[4]
    return (
        0.5 * m * (x_cart[2] ** 2 + x_cart[3] ** 2)
        + m * g * x_cart[1]
        + 0.5 * k * spring_compression**2
    )


def level_speed(energy: float, height: float, m: float, g: float) -> float:
    """The apex speed [m/s] at ``height`` [m] on the energy level ``energy`` [J]: the
    inverse of :func:`mechanical_energy` at an apex, ``sqrt(2 (E/m - g y))``; NaN where the
    level holds no apex at that height (``E <= m g y``)."""
    e = 2.0 * (energy / m - g * height)
    return math.sqrt(e) if e > 0 else math.nan


def touchdown_from_apex(apex_height, apex_speed, theta_td, ground_height, p):
    """Ballistic descent from an apex at ``x = 0, t = 0`` to touchdown.

    Touchdown is the leg tip reaching the ground: ``y = h_g + l0 cos(theta)``.
    Returns ``(gap, t, x, y, dx, dy, foot_x, xs_td)`` with ``gap`` the apex
    height above the touchdown height (negative: the leg cannot touch down).
    """
    l0, g = p[2], p[4]
    y_td = ground_height + l0 * ca.cos(theta_td)
    gap = apex_height - y_td
    t = ca.sqrt(2 * ca.fmax(gap, 0) / g)
    x = apex_speed * t
    dy = -g * t
    foot_x = x + l0 * ca.sin(theta_td)
    xs_td = cartesian_to_polar(x, y_td, apex_speed, dy, foot_x, ground_height)
    return gap, t, x, y_td, apex_speed, dy, foot_x, xs_td


def ballistic(cart, g, tau):
    """Flight state ``tau`` seconds after ``cart = (x, y, dx, dy)``."""
    return ca.vertcat(
        cart[0] + cart[2] * tau,
        cart[1] + cart[3] * tau - 0.5 * g * tau**2,
        cart[2],
        cart[3] - g * tau,
    )


def apex_from_liftoff(x, y, dx, dy, g):
    """Ballistic ascent from liftoff to the next apex: ``(t_up, x_a, y_a, dx_a)``."""
    t_up = dy / g
    return t_up, x + dx * t_up, y + dy**2 / (2 * g), dx


@cache
def functions() -> dict[str, ca.Function]:
    """The model's casadi Functions, built once per process."""
    xs = ca.SX.sym("xs", 4)
    p = ca.SX.sym("p", len(PARAMS))
    fx, fy = ca.SX.sym("foot_x"), ca.SX.sym("foot_y")
    ya, va = ca.SX.sym("apex_height"), ca.SX.sym("apex_speed")
    params, inputs = RunningParams.symbols(), StrideInputs.symbols()
    # The flight reads l0 and g only: the stance vector of params with the inputs' r_lo.
    p_td = ca.vertcat(*stance_vector(params, inputs[IN_LIFTOFF_LENGTH]))
    td = touchdown_from_apex(ya, va, inputs[IN_TOUCHDOWN_ANGLE], inputs[IN_GROUND_HEIGHT], p_td)
    cart = polar_to_cartesian(xs, fx, fy)
    comp = p[2] - xs[0]
    out = {
        "rhs": ca.Function(
            "slip_stance_rhs", [xs, p], [stance_rhs(xs, p)], ["xs", "p"], ["xs_dot"]
        ),
        "events": ca.Function(
            "slip_stance_events", [xs, p], [stance_events(xs, p)], ["xs", "p"], ["g"]
        ),
        # Everything an event record needs, in one call.
        "event_state": ca.Function(
            "slip_event_state",
            [xs, p, fx, fy],
            [
                cart,
                mechanical_energy(cart, p, comp),
                0.5 * p[1] * comp**2,
                leg_force(xs, p),
                leg_force(xs, p) * ca.vertcat(-ca.sin(xs[1]), ca.cos(xs[1])),
            ],
            ["xs", "p", "foot_x", "foot_y"],
            ["cart", "energy", "spring_energy", "leg_force", "grf"],
        ),
        "touchdown": ca.Function(
            "slip_touchdown",
            [ya, va, params, inputs],
            [ca.vertcat(*td[:7]), td[7]],
            ["apex_height", "apex_speed", "params", "inputs"],
            ["td", "xs_td"],
        ),
    }
    c = ca.SX.sym("cart", 4)
    out["apex"] = ca.Function(
        "slip_apex",
        [c, p],
        [ca.vertcat(*apex_from_liftoff(c[0], c[1], c[2], c[3], p[4]))],
        ["cart_lo", "p"],
        ["apex"],
    )
    tau = ca.SX.sym("tau")
    out["ballistic"] = ca.Function(
        "slip_ballistic", [c, p, tau], [ballistic(c, p[4], tau)], ["cart", "p", "tau"], ["cart_tau"]
    )
    out["to_polar"] = ca.Function(
        "slip_to_polar",
        [c, fx, fy],
        [cartesian_to_polar(c[0], c[1], c[2], c[3], fx, fy)],
        ["cart", "foot_x", "foot_y"],
        ["xs"],
    )
    out["to_cartesian"] = ca.Function(
        "slip_to_cartesian", [xs, fx, fy], [cart], ["xs", "foot_x", "foot_y"], ["cart"]
    )
    return out
