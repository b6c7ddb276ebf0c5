"""Angle conventions and converters (docs/conventions.md).

slipoc's public API measures every leg angle from the upward vertical, positive
when the foot is ahead of the hip in the direction of travel (+x). With the
foot at ``(x_foot, y_foot)`` and leg length ``r`` the mass is at

    x = x_foot - r sin(theta),    y = y_foot + r cos(theta).

The seeds use other conventions; these helpers convert (all in radians):

* Ankarali 2010: theta from the vertical. Its Fig. 1 draws the
  touchdown leg ahead of the mass with a positive angle: the same as slipoc.
* Shahbazi 2017: touchdown angle ``alpha`` from the horizontal,
  front side: the fore foot lands at ``x_td + l_rest cos(alpha)``, so
  ``theta = pi/2 - alpha``.
* Chen 2020: angle ``theta_s`` between the +y (horizontal) axis and
  the vector from the foot to the mass, counter-clockwise, so the mass sits at
  ``foot + l (cos(theta_s), sin(theta_s))`` and ``theta_s = pi/2 + theta``.
"""

from __future__ import annotations

import math

from ._deprecation import deprecated_alias


def theta_from_ankarali2010(theta: float) -> float:
    """Ankarali 2010's leg angle (from the vertical, foot ahead positive) -> slipoc."""
    return theta


def theta_to_ankarali2010(theta: float) -> float:
    """slipoc leg angle -> Ankarali 2010's (identical conventions)."""
    return theta


def theta_from_alpha(alpha: float) -> float:
    """Shahbazi 2017's touchdown angle alpha (from the horizontal) -> slipoc theta."""
    return math.pi / 2 - alpha


def alpha_from_theta(theta: float) -> float:
    """slipoc theta -> Shahbazi 2017's alpha (from the horizontal, front side)."""
    return math.pi / 2 - theta


def theta_from_chen2020(theta_s: float) -> float:
    """Chen 2020's leg angle (from the horizontal +y axis, CCW, foot-to-mass) -> slipoc."""
    return theta_s - math.pi / 2


def theta_to_chen2020(theta: float) -> float:
    """slipoc leg angle -> Chen 2020's (from the horizontal, CCW)."""
    return theta + math.pi / 2


# Deprecated aliases (the old names carried internal labels of the papers).
theta_from_seed000 = deprecated_alias(theta_from_ankarali2010, "theta_from_seed000")
theta_to_seed000 = deprecated_alias(theta_to_ankarali2010, "theta_to_seed000")
theta_from_seed003 = deprecated_alias(theta_from_chen2020, "theta_from_seed003")
theta_to_seed003 = deprecated_alias(theta_to_chen2020, "theta_to_seed003")
