"""The states of the actuated SLIP (Chen 2020) and the one check of their domains.

:class:`StanceState`, :class:`FlightState`, :class:`FlatOutputs` and their
inputs, re-exported by :mod:`slipoc.actuated_slip` (their public home). Every
method of :class:`slipoc.ActuatedSLIP` takes its states through the checks
here (``check_stance``, ``check_flight``, ``check_flat``, ``check_vector``,
``state_from_dict``), so that a state outside its documented domain (which lies
inside the numerical domain of docs/conventions.md: every number of magnitude at
most ``MAX_MAGNITUDE`` = 1e9, SI units) is an
:class:`~slipoc.errors.InvalidParameterError`, never a TypeError or a NaN, and
``check_finite`` refuses a map's result that overflowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..models import actuated as M
from ..validation import MAX_MAGNITUDE, check_bounded

__all__ = [
    "StanceState",
    "FlightState",
    "StanceInput",
    "FlatOutputs",
    "FlatInverse",
    "check_vector",
    "check_stance",
    "check_flight",
    "check_flat",
    "check_finite",
    "state_from_dict",
]


@dataclass(frozen=True)
class StanceState:
    """Stance state: leg angle theta [rad] (slipoc convention), its rate [rad/s],
    leg length l [m], its rate ldot [m/s], and the foot position foot_x [m].

    The methods of :class:`slipoc.ActuatedSLIP` take finite real numbers of magnitude
    at most 1e9 (the numerical domain) with the mass above the ground, ``theta`` in
    (-pi/2, pi/2), and ``l > 0`` (``simulate``: longer than the collapse length)."""

    theta: float
    thetadot: float
    l: float  # noqa: E741 - the leg length, Chen 2020's notation (as in actuated_slip.py)
    ldot: float
    foot_x: float = 0.0

    @property
    def theta_s(self) -> float:
        """Chen 2020's angle (from the horizontal, counter-clockwise) [rad]."""
        return float(M.theta_from_slipoc(self.theta))

    def seed(self) -> np.ndarray:
        """Chen 2020's ``x_s = (theta_s, thetadot, l, ldot)``."""
        return np.array([self.theta_s, self.thetadot, self.l, self.ldot])


@dataclass(frozen=True)
class FlightState:
    """Flight state: mass position x, y [m] and velocity dx, dy [m/s] (world frame),
    swing-leg angle theta [rad] (slipoc convention).

    The methods of :class:`slipoc.ActuatedSLIP` take finite real numbers of magnitude
    at most 1e9 (the numerical domain) with the mass above the ground (``y > 0``)."""

    x: float
    y: float
    dx: float
    dy: float
    theta: float = 0.0

    @classmethod
    def apex(cls, height: float, speed: float, theta: float = 0.0, x: float = 0.0) -> FlightState:
        """An apex (``dy = 0``) at ``height`` [m] with forward ``speed`` [m/s]."""
        return cls(x, height, speed, 0.0, theta)

    def seed(self) -> np.ndarray:
        """Chen 2020's ``x_f = (y, ydot, z, zdot, theta_s)``."""
        return np.array([self.x, self.dx, self.y, self.dy, float(M.theta_from_slipoc(self.theta))])


class StanceInput(NamedTuple):
    """Leg-actuator displacement u1 [m] and hip torque u2 [N m]."""

    u1: float
    u2: float


@dataclass(frozen=True)
class FlatOutputs:
    """Chen 2020's flat outputs: the vector from the foot to the mass, y1 forward and
    y2 up [m], and their first [m/s] and second [m/s^2] time derivatives.

    :meth:`slipoc.ActuatedSLIP.state_from_flat` takes finite real numbers of magnitude
    at most 1e9 (the numerical domain) with the mass above the foot (``y2 > 0``)."""

    y1: float
    y2: float
    y1dot: float
    y2dot: float
    y1ddot: float
    y2ddot: float


class FlatInverse(NamedTuple):
    """The stance state and inputs of a flat-output point, Chen 2020 (7)-(8)."""

    state: StanceState
    input: StanceInput


def check_vector(name: str, v: object, n: int | None) -> np.ndarray:
    """``v`` as a flat float array of ``n`` (None: one or more) finite real numbers."""
    allowed = (f"{n}" if n else "one or more") + " finite real numbers of magnitude <= 1e9"
    if isinstance(v, (str, bytes)):
        raise InvalidParameterError(name, v, allowed)
    try:
        # A sequence element by element (a bool among floats would become 1.0); an array
        # by its dtype (an object array like a sequence).
        a = np.asarray(v) if isinstance(v, np.ndarray) else np.asarray(v, dtype=object)
        if a.dtype.kind == "O":
            a = np.array([check_bounded(name, x) for x in a.ravel()], dtype=float)
        elif a.dtype.kind not in "iuf":  # bools, strings, complex numbers
            raise InvalidParameterError(name, v, allowed)
        a = a.astype(float).ravel()
    except (TypeError, ValueError, OverflowError):  # a ragged sequence, an int 10**400
        raise InvalidParameterError(name, v, allowed) from None
    if (
        a.size == 0
        or (n is not None and a.size != n)
        or not np.isfinite(a).all()
        or (np.abs(a) > MAX_MAGNITUDE).any()
    ):
        raise InvalidParameterError(name, v, allowed)
    return a


def check_stance(name: str, s: object, l_min: float = 0.0) -> StanceState:
    """``s`` checked against :class:`StanceState`'s domain, as floats.

    The mass above the ground (``theta`` in (-pi/2, pi/2)), a leg longer than
    ``l_min`` (the maps divide by l), every field a finite real number.
    """
    if not isinstance(s, StanceState):
        raise InvalidParameterError(name, s, "a StanceState")
    half = math.pi / 2
    return StanceState(
        check_bounded(f"{name}.theta", s.theta, -half, half, low_open=True, high_open=True),
        check_bounded(f"{name}.thetadot", s.thetadot),
        check_bounded(f"{name}.l", s.l, l_min, low_open=True),
        check_bounded(f"{name}.ldot", s.ldot),
        check_bounded(f"{name}.foot_x", s.foot_x),
    )


def check_flight(name: str, s: object) -> FlightState:
    """``s`` checked against :class:`FlightState`'s domain: finite, the mass above the ground."""
    if not isinstance(s, FlightState):
        raise InvalidParameterError(name, s, "a FlightState")
    return FlightState(
        check_bounded(f"{name}.x", s.x),
        check_bounded(f"{name}.y", s.y, 0.0, low_open=True),
        check_bounded(f"{name}.dx", s.dx),
        check_bounded(f"{name}.dy", s.dy),
        check_bounded(f"{name}.theta", s.theta),
    )


def check_flat(name: str, f: object) -> np.ndarray:
    """:class:`FlatOutputs` as six floats: finite, the mass above the foot (``y2 > 0``)."""
    if not isinstance(f, FlatOutputs):
        raise InvalidParameterError(name, f, "a FlatOutputs")
    return np.array(
        [
            check_bounded(f"{name}.{n}", getattr(f, n), 0.0, low_open=True)
            if n == "y2"
            else check_bounded(f"{name}.{n}", getattr(f, n))
            for n in ("y1", "y2", "y1dot", "y2dot", "y1ddot", "y2ddot")
        ]
    )


def check_finite(method: str, arg: object, out: npt.ArrayLike, name: str = "state") -> np.ndarray:
    """A map's result, refused if a finite argument overflowed it (never inf or NaN)."""
    out = np.asarray(out, float).ravel()
    if not np.isfinite(out).all():
        raise InvalidParameterError(
            name, arg, f"an argument whose {method} is finite (the result overflows a float)"
        )
    return out


#: The dict forms of an initial state: (required keys, optional keys, what it is).
_STATE_FORMS = (
    ({"apex_height", "apex_speed"}, {"theta"}, "an apex"),
    ({"theta", "thetadot", "l", "ldot"}, {"foot_x"}, "a StanceState"),
    ({"x", "y", "dx", "dy"}, {"theta"}, "a FlightState"),
)


def state_from_dict(d: dict) -> StanceState | FlightState:
    """The state a dict of :meth:`slipoc.ActuatedSLIP.simulate`'s ``initial_state`` names."""
    keys = set(d)
    form = 0 if "apex_height" in keys else 1 if "l" in keys else 2
    required, optional, what = _STATE_FORMS[form]
    if not required <= keys <= required | optional:
        forms = "; or ".join(
            f"{', '.join(sorted(r))} (+ {', '.join(sorted(o))}) for {w}" for r, o, w in _STATE_FORMS
        )
        raise InvalidParameterError(
            "initial_state", d, f"a dict with exactly the keys {forms}; this one is not {what}"
        )
    if form == 0:
        return FlightState.apex(d["apex_height"], d["apex_speed"], d.get("theta", 0.0))
    return (StanceState if form == 1 else FlightState)(**d)
