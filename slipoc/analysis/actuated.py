"""The actuated SLIP's exact apex-to-apex Jacobian, validated (Chen 2020).

:func:`exact_actuated_jacobian` checks its arguments as :meth:`slipoc.ActuatedSLIP.simulate`
does and returns :func:`slipoc.sim.actuated_jacobian.stride_jacobian`'s result: the exact
stride from an apex to the next one under piecewise-polynomial stance and flight laws, and
the derivatives of the next apex through touchdown (Chen 2020 S_TD, the foot placed where
it lands), the take-off the leg selects (S_TO's vertical ground force, the axial force or
the planned stance time), the laws' piece switches and the apex (docs/analysis.md, "Exact
return-map Jacobians").
"""

from __future__ import annotations

import math
from typing import Any

from ..actuated_slip import ActuatedSLIP, _law
from ..errors import InvalidParameterError
from ..models import actuated as M
from ..sim.actuated_jacobian import OUTPUTS, ActuatedStrideJacobian, columns, stride_jacobian
from ..sim.actuated_laws import PiecewisePolynomial
from ..validation import check_bounded, check_choice, check_positive, check_real


def _polynomial(kind: str, spec: Any) -> PiecewisePolynomial:
    law = _law(kind, spec)
    if not isinstance(law, PiecewisePolynomial):  # a callable's constants are not inputs here
        raise InvalidParameterError(
            f"control.{kind}",
            spec,
            "a piecewise-polynomial law (a number, a PolynomialLaw, a numpy or scipy "
            "polynomial) for the exact Jacobian: a callable law's parameters are not "
            "differentiated",
        )
    return law


def exact_actuated_jacobian(
    leg: ActuatedSLIP,
    apex_height: float,
    apex_speed: float,
    touchdown_angle: float,
    control: Any = None,
    *,
    stance_time: float | None = None,
    takeoff: str | None = None,
) -> ActuatedStrideJacobian:
    """The exact actuated stride of ``leg`` from an apex and its Jacobian ``J``.

    Parameters
    ----------
    leg : ActuatedSLIP
        The model and its integrator tolerances (use rtol 1e-13 to compare with finite
        differences); its ``takeoff`` unless ``takeoff`` is given.
    apex_height, apex_speed : float
        The start apex (``x = 0``, ``t = 0``, ``dy = 0``): height [m] > 0, speed [m/s] >= 0.
    touchdown_angle : float
        The swing-leg angle at the apex [rad] in (-pi/2, pi/2) (slipoc's, from the
        vertical): the touchdown angle when the flight law is zero.
    control : optional
        The stance and flight laws as :meth:`~slipoc.ActuatedSLIP.simulate` takes them
        (a dict, a pair, an object), each a piecewise polynomial in time: held inputs
        (numbers), a :class:`~slipoc.actuated_slip.PolynomialLaw`, a scipy ``PPoly``.
    stance_time : float, optional
        The planned stance time T_S [s] > 0 for ``takeoff="planned"`` (the control's own
        ``stance_time`` takes precedence, as in ``simulate``).
    takeoff : {"vertical_force", "axial_force", "planned"}, optional

    Returns
    -------
    ActuatedStrideJacobian
        ``result`` (the run, stopped at the next apex) and ``J``: rows
        :data:`~slipoc.sim.actuated_jacobian.OUTPUTS` (the next apex's height, speed, x,
        t and swing angle), columns ``wrt`` (:func:`~slipoc.sim.actuated_jacobian.columns`:
        the apex, ``touchdown_angle``, ``stance_time``, ``m, k, l0, g, w_max``, then each
        law's coefficients ``"u1[i][j]"`` and breaks ``"stance_break[b]"``); NaN with a
        ``reason`` when the stride reaches no apex.

    Raises
    ------
    InvalidParameterError
        A value outside the above, a callable law, a missing or callable planned
        stance time.
    """
    if not isinstance(leg, ActuatedSLIP):
        raise InvalidParameterError("leg", leg, "a slipoc.ActuatedSLIP")
    ya = check_bounded("apex_height", apex_height, 0.0, low_open=True)
    va = check_bounded("apex_speed", apex_speed, 0.0)
    th = check_real(
        "touchdown_angle", touchdown_angle, -math.pi / 2, math.pi / 2, low_open=True, high_open=True
    )
    to = leg.takeoff if takeoff is None else check_choice("takeoff", takeoff, M.TAKEOFF_CONDITIONS)
    stance, flight, ts = leg._split(control)
    ts = stance_time if ts is None else ts
    if to == "planned":
        if ts is None or callable(ts):
            raise InvalidParameterError(
                "stance_time", ts, "a positive number (the planned T_S [s]) for takeoff='planned'"
            )
        ts = check_positive("stance_time", ts)
    else:
        ts = None
    return stride_jacobian(
        leg.params, ya, va, th, _polynomial("stance", stance), _polynomial("flight", flight),
        takeoff=to, stance_time=ts, collapse_length=leg.collapse_length, w_max=leg.w_max,
        tolerances=leg.tolerances, swing_clearance=leg.swing_clearance,
    )  # fmt: skip


__all__ = ["OUTPUTS", "ActuatedStrideJacobian", "columns", "exact_actuated_jacobian"]
