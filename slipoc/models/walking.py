"""Bipedal SLIP (walking), Shahbazi 2017 (1), as casadi SX.

State ``s = (x, y, dx, dy)`` of the mass (Cartesian, y up from the ground).
Two massless legs, each a linear spring k with a viscous damper b along the
leg and rest length l0; a leg in contact has its foot fixed at ``(x_i, 0)``.
The model is a :class:`WalkingParams`, a phase's feet, contact flags and touchdown
height a :class:`ContactInputs`; :func:`phase_vector` joins them into the engine's
vector ``p = (m, k, l0, b, g, x_h, x_f, c_h, c_f, y_td, l_min)``:
mass [kg], stiffness [N/m], rest length [m], damping [N s/m], gravity [m/s^2],
hind and fore foot positions [m], contact flags (1 in contact, 0 not), the
touchdown height of the swing leg ``l0 cos(theta_td)`` [m] and the collapse
length [m]. One right-hand side covers single stance (one flag set) and double
stance (both set).

For a leg in contact, with ``X = x - x_i``, ``l = |(X, y)|``,
``ldot = (X dx + y dy) / l``, the leg pushes with ``F = k (l0 - l) - b ldot``
along the leg, so that ``m xddot = sum F X / l`` and
``m yddot = sum F y / l - m g``: Shahbazi 2017 (1), whose ``phi_i`` is the leg angle
from the vertical with ``sin(phi_i) = (x_i - x) / l_i`` (foot ahead positive,
the slipoc convention).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import astuple, dataclass
from functools import cache
from typing import Any, ClassVar, NamedTuple, TypeVar

import casadi as ca
import numpy as np

from .params import SpringLegParams

#: A number or an SX expression: the plain-arithmetic formulas serve both.
_Num = TypeVar("_Num", float, ca.SX)

PARAMS = ("m", "k", "l0", "b", "g", "x_h", "x_f", "c_h", "c_f", "y_td", "l_min")
STATE = ("x", "y", "dx", "dy")
I_K, I_XH, I_XF, I_CH, I_CF, I_YTD = 1, 5, 6, 7, 8, 9

#: Event function components of :func:`events`, in order.
EVENTS = (
    "touchdown",
    "force_hind",
    "force_fore",
    "over_fore",
    "midpoint",
    "virtual_bottom",
    "height",
    "collapse_hind",
    "collapse_fore",
    "forward_speed",
)
(
    EV_TD,
    EV_FH,
    EV_FF,
    EV_OVER_FORE,
    EV_MID,
    EV_VBOTTOM,
    EV_HEIGHT,
    EV_COLLAPSE_H,
    EV_COLLAPSE_F,
    EV_DX,
) = range(len(EVENTS))


def leg(s: ca.SX, p: ca.SX, foot_x: ca.SX | float) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
    """Length [m], rate [m/s], angle from the vertical [rad] and force [N] of a leg."""
    X = s[0] - foot_x
    y = s[1]
    length = ca.sqrt(X**2 + y**2)
    rate = (X * s[2] + y * s[3]) / length
    force = p[1] * (p[2] - length) - p[3] * rate
    angle = ca.atan2(-X, y)
    return length, rate, angle, force, X


def rhs(s: ca.SX, p: ca.SX) -> ca.SX:
    """Shahbazi 2017 (1) with contact flags; returns ds/dt."""
    m, g = p[0], p[4]
    lh, _, _, fh, Xh = leg(s, p, p[I_XH])
    lf, _, _, ff, Xf = leg(s, p, p[I_XF])
    wh = p[I_CH] * fh / lh
    wf = p[I_CF] * ff / lf
    return ca.vertcat(s[2], s[3], (wh * Xh + wf * Xf) / m, (wh + wf) * s[1] / m - g)


def events(s: ca.SX, p: ca.SX) -> ca.SX:
    """Event functions, components named by :data:`EVENTS`.

    touchdown: y - y_td (+ to -, Shahbazi 2017 (56): ``l_h cos(phi_h) = y``);
    force_hind / force_fore: the legs' forces (+ to -: a leg unloads, Shahbazi 2017
    (57) for the hind leg); over_fore: x - x_f (- to +: VLO in single stance on
    the fore leg, a failure in double stance); midpoint: x - (x_h + x_f)/2;
    virtual_bottom: d/dt of half the squared distance to the feet's midpoint,
    (x - x_mid) dx + y dy (- to +, Shahbazi 2017 s.6.2); height: y; collapse_*:
    leg length minus l_min; forward_speed: dx.
    """
    lh, _, _, fh, _ = leg(s, p, p[I_XH])
    lf, _, _, ff, _ = leg(s, p, p[I_XF])
    x_mid = 0.5 * (p[I_XH] + p[I_XF])
    return _event_vector(s, p, (lh, fh), (lf, ff), x_mid, (s[0] - x_mid) * s[2] + s[1] * s[3], s[1])


def _event_vector(
    s: ca.SX,
    p: ca.SX,
    hind: tuple[ca.SX, ca.SX],
    fore: tuple[ca.SX, ca.SX],
    x_mid: ca.SX,
    approach: ca.SX,
    height: ca.SX,
) -> ca.SX:
    """The :data:`EVENTS` components from each leg's ``(length, force)``, the feet's
    midpoint x, the approach rate to it (virtual bottom) and the mass's height."""
    return ca.vertcat(
        s[1] - p[I_YTD],
        hind[1],
        fore[1],
        s[0] - p[I_XF],
        s[0] - x_mid,
        approach,
        height,
        hind[0] - p[10],
        fore[0] - p[10],
        s[2],
    )


def energy(s: ca.SX, p: ca.SX) -> ca.SX:
    """Kinetic + gravitational (y from the ground) + energy of the springs in contact [J]."""
    m, k, l0, g = p[0], p[1], p[2], p[4]
    lh = leg(s, p, p[I_XH])[0]
    lf = leg(s, p, p[I_XF])[0]
    springs = 0.5 * k * (p[I_CH] * (l0 - lh) ** 2 + p[I_CF] * (l0 - lf) ** 2)
    return 0.5 * m * (s[2] ** 2 + s[3] ** 2) + m * g * s[1] + springs


def square(x: _Num) -> _Num:
    # x * x, not x ** 2: a Python float's power raises OverflowError past 1e154,
    # where the product gives inf (which the callers' finiteness checks then see).
    return x * x


def damping_ratio(b: float, m: float, k: float) -> float:
    """Shahbazi 2017's ``xi0 = b / (2 sqrt(m k))`` without under- or overflow of ``m k``.

    ``sqrt(m) sqrt(k)`` is never 0 or inf for positive finite floats (``m k`` is,
    for ``m = k = 1e-200``: the plain formula then divides by zero); the
    quotient may still be ``inf`` (a huge ratio), which the callers refuse.
    """
    return b / (2.0 * math.sqrt(m) * math.sqrt(k))


def vlo_energy(y: _Num, dx: _Num, dy: _Num, m: _Num, k: _Num, l0: _Num, g: _Num) -> _Num:
    """Energy at a VLO: the stance leg vertical with length ``y`` (Shahbazi 2017 s.6.2) [J].

    ``E_v = m (dx^2 + dy^2)/2 + k (l0 - y)^2/2 + m g y``. Plain arithmetic, so it
    serves numbers and SX alike (one source); a float result past the float
    range is ``inf``, never an OverflowError.
    """
    return 0.5 * m * (square(dx) + square(dy)) + 0.5 * k * square(l0 - y) + m * g * y


def min_vlo_energy(theta: _Num, m: _Num, k: _Num, l0: _Num, g: _Num) -> _Num:
    """Shahbazi 2017 s.5.1's E_min with ``sin(alpha) = cos(theta)``: the VLO energy of the
    mass at rest at the touchdown height on a vertical stance leg [J]."""
    c = ca.cos(theta) if isinstance(theta, (ca.SX, ca.MX)) else math.cos(theta)
    return m * g * l0 * c + 0.5 * k * square(l0) * square(1.0 - c)


def event_record(s: ca.SX, p: ca.SX) -> ca.SX:
    """Everything an event record needs: energies, both legs, GRF, AT-SLIP polar state.

    The AT-SLIP coordinates (Shahbazi 2017 s.2.2) are relative to the feet's midpoint:
    ``r_mid``, ``rdot_mid`` and ``theta_mid`` (from the vertical, slipoc sign).
    """
    lh, ldh, thh, fh, Xh = leg(s, p, p[I_XH])
    lf, ldf, thf, ff, Xf = leg(s, p, p[I_XF])
    Fh = p[I_CH] * fh
    Ff = p[I_CF] * ff
    grf_x = Fh * Xh / lh + Ff * Xf / lf
    grf_y = (Fh / lh + Ff / lf) * s[1]
    Xm = s[0] - 0.5 * (p[I_XH] + p[I_XF])
    rm = ca.sqrt(Xm**2 + s[1] ** 2)
    rdm = (Xm * s[2] + s[1] * s[3]) / rm
    thm = ca.atan2(-Xm, s[1])
    spring_h = 0.5 * p[1] * (p[2] - lh) ** 2
    return ca.vertcat(
        energy(s, p), lh, ldh, thh, fh, lf, ldf, thf, ff, grf_x, grf_y, rm, rdm, thm, spring_h
    )


#: Names of the components of :func:`event_record`.
RECORD = (
    "E",
    "l_h",
    "ldot_h",
    "theta_h",
    "F_h",
    "l_f",
    "ldot_f",
    "theta_f",
    "F_f",
    "grf_x",
    "grf_y",
    "r_mid",
    "rdot_mid",
    "theta_mid",
    "E_spring_h",
)


@cache
def functions() -> dict[str, ca.Function]:
    """The model's casadi Functions, built once per process."""
    s = ca.SX.sym("s", 4)
    p = ca.SX.sym("p", len(PARAMS))
    return {
        "rhs": ca.Function("bslip_rhs", [s, p], [rhs(s, p)], ["s", "p"], ["s_dot"]),
        "events": ca.Function("bslip_events", [s, p], [events(s, p)], ["s", "p"], ["g"]),
        "record": ca.Function("bslip_record", [s, p], [event_record(s, p)], ["s", "p"], ["record"]),
        "event_rates": ca.Function(
            "bslip_event_rates",
            [s, p],
            [events(s, p), ca.jacobian(events(s, p), s) @ rhs(s, p)],
            ["s", "p"],
            ["g", "g_dot"],
        ),
    }


#: The uneven-ground vector: :data:`PARAMS` and ``dh``, the fore foot's ground above the
#: hind foot's [m] (heights in the hind foot's frame: the hind foot at ``(x_h, 0)``).
PARAMS_FEET = (*PARAMS, "dh")
I_DH = len(PARAMS)


def _from_fore(s: ca.SX, dh: ca.SX) -> ca.SX:
    """The state seen from a foot ``dh`` above the hind foot's ground."""
    return s - ca.vertcat(0, dh, 0, 0)


def rhs_feet(s: ca.SX, q: ca.SX) -> ca.SX:
    """Shahbazi 2017 (1) with the fore foot ``q[11]`` [m] above the hind foot (uneven ground).

    ``q`` is the model's ``p`` (:data:`PARAMS`) and that height (:data:`PARAMS_FEET`);
    ``y`` is measured from the hind foot. Each leg in contact pushes with
    ``k (l0 - l) - b ldot`` along the leg from its own foot.
    """
    p, dh = q[: len(PARAMS)], q[I_DH]
    m, g = p[0], p[4]
    lh, _, _, fh, Xh = leg(s, p, p[I_XH])
    lf, _, _, ff, Xf = leg(_from_fore(s, dh), p, p[I_XF])
    wh, wf = p[I_CH] * fh / lh, p[I_CF] * ff / lf
    return ca.vertcat(s[2], s[3], (wh * Xh + wf * Xf) / m, (wh * s[1] + wf * (s[1] - dh)) / m - g)


def events_feet(s: ca.SX, q: ca.SX) -> ca.SX:
    """:func:`events` with the fore foot at ``(x_f, dh)`` (:data:`PARAMS_FEET`).

    The same components; the fore leg's force and length are from its own foot,
    the virtual bottom is the closest approach to the feet's midpoint
    ``((x_h + x_f)/2, dh/2)`` (the flat definition of Shahbazi 2017 s.6.2 with the
    midpoint on the segment between the feet), and ``height`` is the mass's height
    above the lower ground among the legs in contact (the hind foot's in single
    stance on it, ``min(0, dh)`` in double stance, ``dh`` on the fore leg alone).
    The touchdown component is ``y - y_td``: the caller puts ``y_td = dh + l0 cos(theta)``.
    """
    p, dh = q[: len(PARAMS)], q[I_DH]
    lh, _, _, fh, _ = leg(s, p, p[I_XH])
    lf, _, _, ff, _ = leg(_from_fore(s, dh), p, p[I_XF])
    x_mid = 0.5 * (p[I_XH] + p[I_XF])
    floor = ca.if_else(p[I_CH] > 0, ca.fmin(0, p[I_CF] * dh), dh)
    approach = (s[0] - x_mid) * s[2] + (s[1] - 0.5 * dh) * s[3]
    return _event_vector(s, p, (lh, fh), (lf, ff), x_mid, approach, s[1] - floor)


def record_feet(s: ca.SX, q: ca.SX) -> ca.SX:
    """:func:`event_record` with the fore foot at ``(x_f, dh)``: the same :data:`RECORD`.

    The energy's potential is from the hind foot's ground; the AT-SLIP coordinates
    are relative to the feet's midpoint ``((x_h + x_f)/2, dh/2)``.
    """
    p, dh = q[: len(PARAMS)], q[I_DH]
    lh, ldh, thh, fh, Xh = leg(s, p, p[I_XH])
    lf, ldf, thf, ff, Xf = leg(_from_fore(s, dh), p, p[I_XF])
    Fh, Ff = p[I_CH] * fh, p[I_CF] * ff
    grf_x = Fh * Xh / lh + Ff * Xf / lf
    grf_y = Fh * s[1] / lh + Ff * (s[1] - dh) / lf
    Xm, Ym = s[0] - 0.5 * (p[I_XH] + p[I_XF]), s[1] - 0.5 * dh
    rm = ca.sqrt(Xm**2 + Ym**2)
    rdm = (Xm * s[2] + Ym * s[3]) / rm
    thm = ca.atan2(-Xm, Ym)
    m, k, l0, g = p[0], p[1], p[2], p[4]
    springs = 0.5 * k * (p[I_CH] * (l0 - lh) ** 2 + p[I_CF] * (l0 - lf) ** 2)
    energy_ = 0.5 * m * (s[2] ** 2 + s[3] ** 2) + m * g * s[1] + springs
    spring_h = 0.5 * k * (l0 - lh) ** 2
    return ca.vertcat(energy_, lh, ldh, thh, fh, lf, ldf, thf, ff, grf_x, grf_y, rm, rdm, thm,
                      spring_h)  # fmt: skip


@cache
def functions_feet() -> dict[str, ca.Function]:
    """:func:`functions` on uneven ground: parameters :data:`PARAMS_FEET`, built once."""
    s = ca.SX.sym("s", 4)
    q = ca.SX.sym("q", len(PARAMS_FEET))
    ev, f = events_feet(s, q), rhs_feet(s, q)
    return {
        "rhs": ca.Function("bslip_feet_rhs", [s, q], [f], ["s", "p"], ["s_dot"]),
        "events": ca.Function("bslip_feet_events", [s, q], [ev], ["s", "p"], ["g"]),
        "record": ca.Function(
            "bslip_feet_record", [s, q], [record_feet(s, q)], ["s", "p"], ["record"]
        ),  # fmt: skip
        "event_rates": ca.Function(
            "bslip_feet_event_rates",
            [s, q],
            [ev, ca.jacobian(ev, s) @ f],
            ["s", "p"],
            ["g", "g_dot"],
        ),  # fmt: skip
    }


@dataclass(frozen=True)
class WalkingParams(SpringLegParams):
    """The physical parameters of the bipedal SLIP, Shahbazi 2017 (1).

    ``m`` mass [kg], ``k`` leg stiffness [N/m] (a step may update it after the
    virtual bottom, Shahbazi 2017 (63)), ``l0`` leg rest length [m], ``b`` leg
    damping [N s/m], ``g`` gravity [m/s^2] and ``collapse_length`` the leg length
    below which a step is ``leg_collapsed`` [m] (None: 0.05 l0), in the order of
    ``NAMES`` (:class:`SpringLegParams`). Not checked here: :class:`slipoc.BSLIP`
    validates the values and gives its ``parameters``.

    >>> WalkingParams(80.0, 20000.0, 1.0).vector().tolist()
    [80.0, 20000.0, 1.0, 0.0, 9.81, 0.05]
    """

    @property
    def l_min(self) -> float:
        """The collapse length l_min [m] of the engine's vector, its default resolved."""
        return self.min_length


@dataclass(frozen=True)
class ContactInputs:
    """What a walking phase is given besides the model: feet, contacts, touchdown height.

    ``hind_foot``, ``fore_foot`` the feet's x [m] (on the ground, y = 0);
    ``hind_contact``, ``fore_contact`` 1 for a leg in contact, 0 for a swing leg;
    ``touchdown_height`` the swing leg's touchdown height ``l0 cos(theta_td)`` [m]
    (Shahbazi 2017 (1), the touchdown event). One right-hand side serves single and
    double stance through the flags.
    """

    hind_foot: float = 0.0
    fore_foot: float = 0.0
    hind_contact: float = 1.0
    fore_contact: float = 0.0
    touchdown_height: float = 0.0

    NAMES: ClassVar[tuple[str, ...]] = (
        "hind_foot",
        "fore_foot",
        "hind_contact",
        "fore_contact",
        "touchdown_height",
    )
    UNITS: ClassVar[tuple[str, ...]] = ("m", "m", "0/1", "0/1", "m")

    def vector(self) -> np.ndarray:
        """The floats in the order of :data:`NAMES`."""
        return np.array(astuple(self), dtype=float)


@dataclass(frozen=True)
class StepInputs:
    """The inputs of one walking step, chosen at its VLO (Shahbazi 2017 s.4-s.5).

    ``touchdown_angle`` theta_td, the swing leg's angle from the vertical at
    touchdown [rad], foot ahead positive: the touchdown happens at
    ``y = l0 cos(theta_td)`` (Shahbazi 2017 (56)), the input of the policy (61);
    ``stiffness_update`` k', the leg stiffness from the virtual bottom on [N/m]
    (Shahbazi 2017 (63)); ``k`` (:meth:`of`'s default) is no update. Resolved values;
    :meth:`slipoc.BSLIP.step_inputs` validates them.

    >>> StepInputs.of(WalkingParams(80.0, 20000.0, 1.0), 0.23).vector().tolist()
    [0.23, 20000.0]
    """

    touchdown_angle: float
    stiffness_update: float

    #: The order of :meth:`vector` and of a Function's ``inputs`` argument.
    NAMES: ClassVar[tuple[str, ...]] = ("touchdown_angle", "stiffness_update")
    UNITS: ClassVar[tuple[str, ...]] = ("rad", "N/m")

    @classmethod
    def of(
        cls, params: WalkingParams, touchdown_angle: float, stiffness_update: float | None = None
    ) -> StepInputs:
        """The inputs with the model's default: no stiffness update (k' = k)."""
        return cls(touchdown_angle, params.k if stiffness_update is None else stiffness_update)

    def vector(self) -> np.ndarray:
        """The floats in the order of :data:`NAMES`."""
        return np.array(astuple(self), dtype=float)

    @classmethod
    def symbols(cls, name: str = "inputs") -> ca.SX:
        """A symbolic ``inputs`` argument for the Function builders (layout :data:`NAMES`)."""
        return ca.SX.sym(name, len(cls.NAMES))


#: Indices into a :class:`StepInputs` vector.
IN_TOUCHDOWN_ANGLE, IN_STIFFNESS_UPDATE = range(2)


def phase_vector(params: WalkingParams, contact: ContactInputs) -> np.ndarray:
    """The engine's vector :data:`PARAMS` of a phase: the model and its contact inputs.

    The one place the layout ``(m, k, l0, b, g, x_h, x_f, c_h, c_f, y_td, l_min)``
    of :func:`rhs` and :func:`events` is assembled; the simulator then changes the
    stiffness, fore foot and flags in place (indices ``I_*``) as the step goes on.
    """
    m, k, l0, b, g, l_min = params.vector()
    return np.array([m, k, l0, b, g, *contact.vector(), l_min])


#: Leg length slack at touchdown, relative to l0 (BSLIP.double_stance accepts
#: legs up to ``l0 (1 + LENGTH_SLACK)``: round-off of a leg landing stretched).
LENGTH_SLACK = 1e-9


class StartCheck(NamedTuple):
    """A condition of :func:`start_failure`: event ``event`` of :data:`EVENTS`,
    watched from + to - when ``sign = 1`` (from - to + when ``sign = -1``), ends the
    phase with ``status`` and ``reason``; ``slack`` allows for the force of the
    touchdown length slack (``k LENGTH_SLACK l0``)."""

    event: str
    status: str
    reason: str
    slack: bool = False
    sign: int = 1


SS1_START = (StartCheck("force_hind", "airborne", "the stance leg pulls or unloads at the VLO"),)
DS_START = (
    StartCheck(
        "force_hind",
        "airborne",
        "the hind leg pulls or unloads at touchdown (no double stance)",
        True,
    ),
    StartCheck("force_fore", "fore_liftoff", "the fore leg pulls or unloads at touchdown", True),
    StartCheck("over_fore", "no_vlo", "the mass is past the fore foot at touchdown", sign=-1),
    StartCheck(
        "forward_speed", "backward", "the mass moves backward at touchdown (dx <= 0, not rising)"
    ),
)
SS2_START = (
    StartCheck("force_fore", "airborne", "the fore leg unloads at the hind leg's liftoff"),
    StartCheck("forward_speed", "backward", "the mass moves backward at the hind leg's liftoff"),
)


def start_failure(
    s: Sequence[float] | np.ndarray,
    p: Sequence[float] | np.ndarray,
    checks: Sequence[StartCheck],
    rates: Callable[..., Sequence[Any]] | None = None,
) -> tuple[str, str] | None:
    """``(status, reason)`` of the first of ``checks`` that holds at a phase start, else None.

    ``checks`` (:data:`SS1_START`, :data:`DS_START`, :data:`SS2_START`) name event
    functions watched from + to - (a leg force: the leg unloads, Shahbazi 2017 (57);
    the forward speed: the mass moves backward, docs/conventions.md; with
    ``sign = -1`` from - to +: the mass passing over the fore foot). An event
    search only sees a component that starts above zero and crosses it; one
    that starts *at or below* zero is missed, and the leg would pull on the
    ground. So each phase start asks here: the component is below ``-tol``
    (``tol`` the force of a leg longer than ``l0`` by the length slack, where
    allowed, else 0), or at most zero and decreasing (``g <= 0`` and
    ``dg/dt < 0`` along Shahbazi 2017 (1): a leg at rest length whose mass moves away
    from its foot unloads at once; ``dx = 0`` with a backward net force).
    ``s = (x, y, dx, dy)``, ``p`` the parameter vector :data:`PARAMS`;
    ``rates`` evaluates ``functions()["event_rates"]`` (a faster wrapper of it),
    by default that Function itself.
    """
    g, g_dot = (rates or functions()["event_rates"])(s, p)
    g, g_dot = np.asarray(g, dtype=float).ravel(), np.asarray(g_dot, dtype=float).ravel()
    slack_force = LENGTH_SLACK * float(p[1]) * float(p[2])
    for check in checks:
        comp = EVENTS.index(check.event)
        value, rate = check.sign * float(g[comp]), check.sign * float(g_dot[comp])
        if value < -(slack_force if check.slack else 0.0) or (value <= 0.0 and rate < 0.0):
            return check.status, check.reason
    return None
