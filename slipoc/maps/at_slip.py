"""The Axial-Torsional SLIP (AT-SLIP) equivalent of the double stance, Shahbazi 2017 s.2.

In double stance the bipedal SLIP (feet at ``x_h < x_f``, distance
``c = x_f - x_h``) is replaced by one leg from the feet's midpoint
``x_mid = (x_h + x_f) / 2`` with an axial spring-damper ``(k_a, b_a)`` of rest
length ``r_rest`` and a torsional spring-damper ``(k_t, b_t)`` at the toe with
zero-torque angle ``theta_rest``. Polar coordinates about the midpoint use the
slipoc angle convention (docs/conventions.md): ``theta`` from the vertical,
positive while the mass is behind the midpoint,

    x = x_mid - r sin(theta),    y = r cos(theta),

which is the orientation in which Shahbazi 2017 (13) reads
``pdot = -k_t theta - b_t thetadot + m g r sin(theta)`` with ``p = m r^2 thetadot``.

The parameters come from matching the resultant spring force of both legs to
the AT-SLIP's at the symmetric rest configuration (both legs at rest length,
the mass above the midpoint). Linearising each leg's force ``k (l0 - l_i) u_i``
there gives the stiffness matrix ``k sum u_i u_i^T`` with
``u = (+-c/2, r_rest) / l0``: vertical ``2 k (r_rest / l0)^2`` (Shahbazi 2017 (8))
and horizontal ``k c^2 / (2 l0^2)``, which the torsional spring provides as
``k_t / r_rest^2`` (Shahbazi 2017 (9)); dampers likewise ((10), (11)).

Shahbazi 2017 prints ``T_AT`` with the torsional column ``(cos theta, sin theta)``;
that direction makes the torsional spring push *away* from ``theta_rest``. The
force field here is the one of (12)-(13), which is restoring (checked against
the B-SLIP in tests/test_walking_maps.py).
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..models.walking import WalkingParams

#: Names of :func:`equivalent`'s outputs, in order.
EQUIVALENT = ("theta_rest", "r_rest", "k_a", "k_t", "b_a", "b_t")


def equivalent(c: ca.SX, k: ca.SX, l0: ca.SX, b: ca.SX) -> dict[str, ca.SX]:
    """AT-SLIP parameters of a double stance with feet distance ``c``, Shahbazi 2017 (5)-(11).

    Parameters
    ----------
    c : SX or float
        Distance between the feet, ``x_f - x_h`` [m], ``0 <= c < 2 l0``.
    k, l0, b : SX or float
        Leg stiffness [N/m], rest length [m] and damping [N s/m] of each leg.

    Returns
    -------
    dict
        ``theta_rest`` [rad] (5), ``r_rest`` [m] (6), ``k_a`` [N/m] (8),
        ``k_t`` [N m/rad] (9), ``b_a`` [N s/m] (10), ``b_t`` [N m s/rad] (11).
    """
    r_rest = ca.sqrt(l0**2 - c**2 / 4)
    ratio2 = (r_rest / l0) ** 2
    return {
        "theta_rest": 0 * c,
        "r_rest": r_rest,
        "k_a": 2 * ratio2 * k,
        "k_t": c**2 / 2 * ratio2 * k,
        "b_a": 2 * ratio2 * b,
        "b_t": c**2 / 2 * ratio2 * b,
    }


def to_polar(s: ca.SX, x_mid: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(r, theta, rdot, thetadot)`` of ``s = (x, y, dx, dy)`` about ``(x_mid, 0)``."""
    X = s[0] - x_mid
    y = s[1]
    r = ca.sqrt(X**2 + y**2)
    theta = ca.atan2(-X, y)
    rdot = (X * s[2] + y * s[3]) / r
    # d/dt atan2(-X, y) = (X dy - y dx) / r^2
    thetadot = (X * s[3] - y * s[2]) / r**2
    return r, theta, rdot, thetadot


def to_cartesian(r: ca.SX, theta: ca.SX, rdot: ca.SX, thetadot: ca.SX, x_mid: ca.SX) -> ca.SX:
    """Inverse of :func:`to_polar`: ``(x, y, dx, dy)`` as a column."""
    st, ct = ca.sin(theta), ca.cos(theta)
    return ca.vertcat(
        x_mid - r * st, r * ct, -rdot * st - r * ct * thetadot, rdot * ct - r * st * thetadot
    )


def force(s: ca.SX, feet: ca.SX, p: ca.SX) -> ca.SX:
    """Exact AT-SLIP force on the mass (springs, dampers, no gravity), Shahbazi 2017 (2), (12)-(13).

    ``feet = (x_h, x_f)``, ``p = (m, k, l0, b, g)``. The axial force
    ``k_a (r_rest - r) - b_a rdot`` acts along the leg, the torsional torque
    ``k_t (theta_rest - theta) - b_t thetadot`` as a force ``torque / r``
    along ``d(x, y)/d(theta) / r = (-cos theta, -sin theta)``.
    """
    x_h, x_f = feet[0], feet[1]
    eq = equivalent(x_f - x_h, p[1], p[2], p[3])
    x_mid = 0.5 * (x_h + x_f)
    r, th, rd, thd = to_polar(s, x_mid)
    f_ax = eq["k_a"] * (eq["r_rest"] - r) - eq["b_a"] * rd
    torque = eq["k_t"] * (eq["theta_rest"] - th) - eq["b_t"] * thd
    return ca.vertcat(
        -f_ax * ca.sin(th) - torque / r * ca.cos(th), f_ax * ca.cos(th) - torque / r * ca.sin(th)
    )


@cache
def functions() -> dict[str, ca.Function]:
    """``equivalent`` (c, params) -> the six AT-SLIP parameters, and ``force`` (s, feet,
    params) -> F; ``params`` the :class:`~slipoc.models.walking.WalkingParams` vector (m, k,
    l0, b, g, collapse_length; the collapse length is not read)."""
    c = ca.SX.sym("c")
    params = WalkingParams.symbols()
    s = ca.SX.sym("s", 4)
    feet = ca.SX.sym("feet", 2)
    p = params[0:5]
    eq = equivalent(c, p[1], p[2], p[3])
    return {
        "equivalent": ca.Function(
            "at_slip_equivalent",
            [c, params],
            [eq[n] for n in EQUIVALENT],
            ["c", "params"],
            list(EQUIVALENT),
        ),
        "force": ca.Function(
            "at_slip_force", [s, feet, params], [force(s, feet, p)], ["s", "feet", "params"], ["F"]
        ),
    }
