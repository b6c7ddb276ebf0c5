"""Actuated, differentially flat SLIP of Chen 2020 (Chen, Wensing & Zhang), as casadi SX.

Coordinates inside this module are Chen 2020's own (docs/conventions.md): ``y``
horizontal (forward), ``z`` vertical (up), ground at ``z = 0``; the leg angle
``theta_s`` is measured from the horizontal ``+y`` axis, counter-clockwise, of
the vector from the foot to the mass, so that the mass sits at
``foot + l (cos(theta_s), sin(theta_s))``. The slipoc API angle (from the
vertical, foot ahead positive) is ``theta = theta_s - pi/2``
(:func:`theta_to_slipoc`, :func:`theta_from_slipoc`); the slipoc world frame
is ``x = y_seed``, ``y = z_seed``.

States, inputs and parameters (SI units)::

    xs = (theta_s, thetadot, l, ldot)        stance, Chen 2020 x_s  [rad, rad/s, m, m/s]
    xf = (y, ydot, z, zdot, theta_s)         flight, Chen 2020 x_f  [m, m/s, m, m/s, rad]
    u  = (u1, u2)                            leg-actuator displacement [m], hip torque [N m]
    w                                        swing-leg angular speed [rad/s]
    p  = (m, k, l0, g)                       mass [kg], stiffness [N/m], rest length [m],
                                             gravity [m/s^2]

Stance, Chen 2020 (1). From ``T = m/2 (ldot^2 + l^2 thetadot^2)``,
``V = m g l sin(theta_s) + k/2 (l - l0 - u1)^2`` (the actuator in series with
the spring shifts its rest length to ``l0 + u1``) and the generalised force
``u2`` on ``theta_s``::

    m lddot          = m l thetadot^2 - k (l - l0) - m g sin(theta_s) + k u1
    m l^2 thetaddot  = -m g l cos(theta_s) - 2 m l ldot thetadot + u2

The printed angle equation lacks ``ldot`` in the Coriolis term; the
state-space form below it in the seed (and this module) has it right
(Chen 2020; docs/references.md, "Corrections").

The hip torque acts through the massless leg as a force ``u2 / l`` normal to
the leg, so the ground reaction on the mass is
``F_a e_r + (u2 / l) e_theta`` with the axial force ``F_a = k (l0 - l + u1)``,
``e_r = (cos, sin)(theta_s)``, ``e_theta = (-sin, cos)(theta_s)``; the flat
outputs' second derivatives Chen 2020 (6) are this force over ``m`` minus
gravity, and the code derives (6) from it.

Flight: ballistic mass plus a kinematic swing leg of length l0,
``theta_s' = w``; the bound ``|w| <= w_max`` (Chen 2020 Remark 1) is applied by
:func:`swing_rate` (saturation), which the simulator uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import ClassVar

import casadi as ca
import numpy as np

PARAMS = ("m", "k", "l0", "g")


@dataclass(frozen=True)
class ActuatedParams:
    """The physical parameters of Chen 2020's actuated SLIP, the ``params`` of its Functions.

    ``m`` mass [kg], ``k`` leg spring stiffness [N/m], ``l0`` leg rest length [m], ``g``
    gravity [m/s^2] (Chen 2020 (1)). The per-instant inputs are separate arguments
    (``u = (u1, u2)`` in stance, ``w`` in flight), so this is the whole model. The values
    are not checked here: :class:`slipoc.ActuatedSLIP` validates them.

    >>> ActuatedParams(80.0, 20000.0, 1.0).vector().tolist()
    [80.0, 20000.0, 1.0, 9.81]
    """

    m: float
    k: float
    l0: float
    g: float = 9.81

    #: The order of :meth:`vector` and of a Function's ``params`` argument (:data:`PARAMS`).
    NAMES: ClassVar[tuple[str, ...]] = PARAMS
    UNITS: ClassVar[tuple[str, ...]] = ("kg", "N/m", "m", "m/s^2")

    def vector(self) -> np.ndarray:
        """The floats in the order of :data:`NAMES`."""
        return np.array([self.m, self.k, self.l0, self.g], dtype=float)

    @classmethod
    def symbols(cls, name: str = "params") -> ca.SX:
        """A symbolic ``params`` argument for the Function builders (layout :data:`NAMES`)."""
        return ca.SX.sym(name, len(cls.NAMES))


STANCE_STATE = ("theta_s", "thetadot", "l", "ldot")
FLIGHT_STATE = ("y", "ydot", "z", "zdot", "theta_s")
INPUTS = ("u1", "u2")

#: Take-off conditions (Chen 2020 S_TO and its alternatives), see :func:`takeoff_residuals`.
TAKEOFF_CONDITIONS = ("vertical_force", "axial_force", "planned")


# -- angle conventions -------------------------------------------------------
def theta_to_slipoc(theta_s):
    """Chen 2020 angle (from +y, CCW, foot to mass) -> slipoc angle (from vertical, foot ahead)."""
    return theta_s - ca.pi / 2


def theta_from_slipoc(theta):
    """slipoc angle (from the vertical, foot ahead positive) -> Chen 2020 angle ``theta_s``."""
    return theta + ca.pi / 2


# -- stance, Chen 2020 (1) -----------------------------------------------------
def stance_drift(xs, p):
    """``f_s(x_s)`` of Chen 2020 (1), with the corrected Coriolis term ``-2 ldot thetadot / l``."""
    th, thd, l, ld = xs[0], xs[1], xs[2], xs[3]
    m, k, l0, g = p[0], p[1], p[2], p[3]
    return ca.vertcat(
        thd,
        -2 * thd * ld / l - g * ca.cos(th) / l,
        ld,
        -g * ca.sin(th) + thd**2 * l + k / m * (l0 - l),
    )


def stance_input_matrix(xs, p):
    """``g_s(x_s)`` of Chen 2020 (1): u1 enters the leg equation, u2 the angle equation."""
    m, k = p[0], p[1]
    z = ca.SX(1, 1)
    return ca.vertcat(
        ca.horzcat(z, z),
        ca.horzcat(z, 1 / (m * xs[2] ** 2)),
        ca.horzcat(z, z),
        ca.horzcat(k / m, z),
    )


def stance_rhs(xs, u, p):
    """Chen 2020 (1): ``xs_dot = f_s(xs) + g_s(xs) u``."""
    return stance_drift(xs, p) + ca.mtimes(stance_input_matrix(xs, p), u)


def axial_force(xs, u, p):
    """Spring force along the leg on the mass [N], positive pushing: ``k (l0 - l + u1)``."""
    return p[1] * (p[2] - xs[2] + u[0])


def ground_reaction(xs, u, p):
    """Ground reaction force on the mass ``(F_y, F_z)`` [N], Chen 2020 frame.

    Axial spring force along the leg plus the hip torque's normal force ``u2 / l``.
    """
    th, l = xs[0], xs[2]
    fa = axial_force(xs, u, p)
    return ca.vertcat(
        fa * ca.cos(th) - u[1] * ca.sin(th) / l, fa * ca.sin(th) + u[1] * ca.cos(th) / l
    )


def vertical_velocity(xs):
    """``zdot`` in stance: ``cos(theta_s) thetadot l + sin(theta_s) ldot`` (Chen 2020 S_TO)."""
    return ca.cos(xs[0]) * xs[1] * xs[2] + ca.sin(xs[0]) * xs[3]


def takeoff_residuals(xs, u, p):
    """Take-off residuals ``(axial, vertical)``; each crosses zero from + to - at take-off.

    * ``axial``: the axial leg force ``k (l0 - l + u1)`` [N] (zero leg force;
      with ``u2 = 0`` the classic SLIP liftoff).
    * ``vertical``: Chen 2020's S_TO formula
      ``(k/m) sin(theta_s)(l0 - l + u1) + cos(theta_s) u2 / (m l)`` [m/s^2],
      i.e. ``yddot_2 + g``, the vertical ground force over m. The seed's text
      says "horizontal acceleration zero" but the formula (and the QP's
      terminal constraint Chen 2020 (11)/(14), ``yddot_2 = -g``) is zero
      *vertical* ground force; slipoc follows the formula.

    Both conditions also need an upward vertical velocity (:func:`vertical_velocity`).
    """
    return ca.vertcat(axial_force(xs, u, p), ground_reaction(xs, u, p)[1] / p[0])


def stance_energy(xs, u, p):
    """Kinetic + gravitational (z from the ground) + spring energy [J].

    The spring term is ``k/2 (l0 + u1 - l)^2``: the actuator displacement u1
    moves the spring's rest length, so the stored energy depends on u; the
    total is conserved only when u = 0 (the actuators do work otherwise).
    """
    m, g = p[0], p[3]
    th, thd, l, ld = xs[0], xs[1], xs[2], xs[3]
    return 0.5 * m * (ld**2 + (l * thd) ** 2) + m * g * l * ca.sin(th) + spring_energy(xs, u, p)


def spring_energy(xs, u, p):
    """The leg spring's stored energy ``k/2 (l0 + u1 - l)^2`` [J] (Chen 2020 (1)'s V)."""
    return 0.5 * p[1] * (p[2] + u[0] - xs[2]) ** 2


# -- flight ------------------------------------------------------------------
def swing_rate(w, w_max):
    """The applied swing speed: ``w`` saturated to ``[-w_max, w_max]`` (Chen 2020 Remark 1)."""
    return ca.fmin(ca.fmax(w, -w_max), w_max)


def flight_rhs(xf, w, p):
    """Ballistic mass and kinematic swing leg: ``(ydot, 0, zdot, -g, w)``."""
    return ca.vertcat(xf[1], 0, xf[3], -p[3], w)


def foot_position(xf, p):
    """Horizontal position of the swing foot [m]: ``y - l0 cos(theta_s)`` (on the ground at TD)."""
    return xf[0] - p[2] * ca.cos(xf[4])


def foot_height(xf, p):
    """Height of the swing foot [m]: ``z - l0 sin(theta_s)``; zero on Chen 2020 S_TD."""
    return xf[2] - p[2] * ca.sin(xf[4])


def flight_energy(xf, p):
    """Kinetic + gravitational energy in flight [J] (the massless leg stores nothing)."""
    m, g = p[0], p[3]
    return 0.5 * m * (xf[1] ** 2 + xf[3] ** 2) + m * g * xf[2]


# -- changes of variables ----------------------------------------------------
def to_stance(xf, foot_y):
    """Chen 2020 Gamma_fs (flight -> stance) with the foot at ``(foot_y, 0)``.

    The corrected form (seeds/README.md): ``y_f`` appears in the first two
    lines and the leg rate's numerator uses ``(y - y_f)``; the angle uses
    ``atan2(z, y - y_f)`` (in (0, pi) above ground) rather than arccot, whose
    principal branch loses the quadrant.
    """
    dy = xf[0] - foot_y
    z = xf[2]
    l = ca.sqrt(dy**2 + z**2)
    return ca.vertcat(
        ca.atan2(z, dy), (dy * xf[3] - z * xf[1]) / l**2, l, (dy * xf[1] + z * xf[3]) / l
    )


def to_flight(xs, foot_y):
    """Chen 2020 Gamma_sf (stance -> flight); the swing angle starts at the stance angle."""
    th, thd, l, ld = xs[0], xs[1], xs[2], xs[3]
    c, s = ca.cos(th), ca.sin(th)
    return ca.vertcat(c * l + foot_y, -s * thd * l + c * ld, s * l, c * thd * l + s * ld, th)


# -- differential flatness, Chen 2020 (6)-(8) ----------------------------------
def flat_from_state(xs, u, p):
    """Chen 2020 (6): flat outputs (leg vector, foot to mass) and two derivatives.

    Returns ``(y, ydot, yddot)``, each ``(horizontal, vertical)`` relative to
    the foot [m, m/s, m/s^2].
    """
    th, thd, l, ld = xs[0], xs[1], xs[2], xs[3]
    c, s = ca.cos(th), ca.sin(th)
    y = ca.vertcat(l * c, l * s)
    ydot = ca.vertcat(-s * thd * l + c * ld, c * thd * l + s * ld)
    yddot = ground_reaction(xs, u, p) / p[0] - ca.vertcat(0, p[3])
    return y, ydot, yddot


def state_from_flat(y, ydot, yddot, p):
    """Chen 2020 (7)-(8): stance state and inputs from the flat outputs.

    The leg rate is ``(y1 ydot1 + y2 ydot2) / sqrt(y1^2 + y2^2)`` (the printed
    (7) lacks the square root); the angle is ``atan2(y2, y1)``.
    """
    m, k, l0, g = p[0], p[1], p[2], p[3]
    y1, y2, d1, d2, a1, a2 = y[0], y[1], ydot[0], ydot[1], yddot[0], yddot[1]
    r2 = y1**2 + y2**2
    l = ca.sqrt(r2)
    xs = ca.vertcat(ca.atan2(y2, y1), (y1 * d2 - y2 * d1) / r2, l, (y1 * d1 + y2 * d2) / l)
    u = ca.vertcat(
        l + m * (y1 * a1 + y2 * a2 + g * y2) / (k * l) - l0, m * g * y1 + m * y1 * a2 - m * y2 * a1
    )
    return xs, u


@cache
def functions() -> dict[str, ca.Function]:
    """The model's casadi Functions (named inputs and outputs), built once per process."""
    xs = ca.SX.sym("xs", 4)
    xf = ca.SX.sym("xf", 5)
    u = ca.SX.sym("u", 2)
    w, w_max = ca.SX.sym("w"), ca.SX.sym("w_max")
    p = ActuatedParams.symbols()
    yf = ca.SX.sym("foot_y")
    y, yd, ydd = ca.SX.sym("y", 2), ca.SX.sym("ydot", 2), ca.SX.sym("yddot", 2)
    F = ca.Function
    fy, fyd, fydd = flat_from_state(xs, u, p)
    xs_flat, u_flat = state_from_flat(y, yd, ydd, p)
    return {
        "stance_rhs": F(
            "actuated_stance_rhs",
            [xs, u, p],
            [stance_rhs(xs, u, p)],
            ["xs", "u", "params"],
            ["xs_dot"],
        ),
        "stance_affine": F(
            "actuated_stance_affine",
            [xs, p],
            [stance_drift(xs, p), stance_input_matrix(xs, p)],
            ["xs", "params"],
            ["f_s", "g_s"],
        ),
        "flight_rhs": F(
            "actuated_flight_rhs",
            [xf, w, p],
            [flight_rhs(xf, w, p)],
            ["xf", "w", "params"],
            ["xf_dot"],
        ),
        "swing_rate": F(
            "actuated_swing_rate", [w, w_max], [swing_rate(w, w_max)], ["w", "w_max"], ["w_applied"]
        ),
        "foot": F(
            "actuated_foot",
            [xf, p],
            [foot_position(xf, p), foot_height(xf, p)],
            ["xf", "params"],
            ["foot_y", "foot_height"],
        ),
        "takeoff": F(
            "actuated_takeoff",
            [xs, u, p],
            [takeoff_residuals(xs, u, p), vertical_velocity(xs)],
            ["xs", "u", "params"],
            ["residuals", "zdot"],
        ),
        "forces": F(
            "actuated_forces",
            [xs, u, p],
            [axial_force(xs, u, p), ground_reaction(xs, u, p)],
            ["xs", "u", "params"],
            ["leg_force", "grf"],
        ),
        "stance_energy": F(
            "actuated_stance_energy",
            [xs, u, p],
            [stance_energy(xs, u, p)],
            ["xs", "u", "params"],
            ["E"],
        ),
        "flight_energy": F(
            "actuated_flight_energy", [xf, p], [flight_energy(xf, p)], ["xf", "params"], ["E"]
        ),
        "to_stance": F(
            "actuated_gamma_fs", [xf, yf], [to_stance(xf, yf)], ["xf", "foot_y"], ["xs"]
        ),
        "to_flight": F(
            "actuated_gamma_sf", [xs, yf], [to_flight(xs, yf)], ["xs", "foot_y"], ["xf"]
        ),
        "flat_from_state": F(
            "actuated_flat_from_state",
            [xs, u, p],
            [fy, fyd, fydd],
            ["xs", "u", "params"],
            ["y", "ydot", "yddot"],
        ),
        "state_from_flat": F(
            "actuated_state_from_flat",
            [y, yd, ydd, p],
            [xs_flat, u_flat],
            ["y", "ydot", "yddot", "params"],
            ["xs", "u"],
        ),
    }
