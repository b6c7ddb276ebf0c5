"""The walking SLIP's exact VLO-to-VLO Jacobian, validated (Shahbazi 2017 s.4).

:func:`exact_vlo_jacobian` checks its arguments as :meth:`slipoc.BSLIP.step` does and
returns :func:`slipoc.sim.walking_jacobian.step_jacobian`'s result: the exact step and
the derivatives of the next VLO through touchdown (56), the double-stance marks, the
hind leg's liftoff (57) and the VLO itself (docs/analysis.md, "Exact return-map
Jacobians").
"""

from __future__ import annotations

from ..bslip import BSLIP
from ..errors import InvalidParameterError
from ..sim.walking_jacobian import OUTPUTS, WRT, StepJacobian, step_jacobian
from ..validation import check_bounded, check_real


def exact_vlo_jacobian(
    walker: BSLIP,
    vlo_height: float,
    vlo_speed: float,
    touchdown_angle: float,
    *,
    vlo_vertical_speed: float = 0.0,
    stiffness_update: float | None = None,
) -> StepJacobian:
    """The exact step of ``walker`` from a VLO and its Jacobian ``J``.

    ``vlo_height`` [m] in (collapse_length, l0], ``vlo_speed`` [m/s] > 0,
    ``touchdown_angle`` [rad] in (0, pi/2), ``stiffness_update`` k' [N/m] from the
    virtual bottom on (Shahbazi 2017 (63); None: no update); a bad value raises
    :class:`~slipoc.InvalidParameterError`. ``J`` has rows
    :data:`~slipoc.sim.walking_jacobian.OUTPUTS` (the next VLO's height, speed,
    vertical speed, x, t) and columns :data:`~slipoc.sim.walking_jacobian.WRT`; NaN when
    the step is not ``ok`` (``result`` says why).
    """
    if not isinstance(walker, BSLIP):
        raise InvalidParameterError("walker", walker, "a slipoc.BSLIP")
    y = check_real("vlo_height", vlo_height, walker.collapse_length, walker.l0, low_open=True)
    v = check_bounded("vlo_speed", vlo_speed, 0.0, low_open=True)
    vy = check_bounded("vlo_vertical_speed", vlo_vertical_speed)
    inputs = walker.step_inputs(touchdown_angle, stiffness_update)
    walker.check_exact_damping(stiffness_update)
    return step_jacobian(
        walker.parameters,
        y,
        v,
        inputs.touchdown_angle,
        vlo_vertical_speed=vy,
        stiffness_update=None if stiffness_update is None else inputs.stiffness_update,
        tolerances=walker.tolerances,
    )


__all__ = ["OUTPUTS", "WRT", "StepJacobian", "exact_vlo_jacobian"]
