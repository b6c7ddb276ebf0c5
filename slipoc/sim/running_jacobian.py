"""Exact Jacobian of the running SLIP's apex-to-apex stride, through its events.

The stride of :func:`slipoc.sim.running.stride` is a chain of smooth maps between
events (Ankarali 2010 s.2): the closed-form descent from the apex to touchdown
(:func:`slipoc.models.running.touchdown_from_apex`, ending on ``y = h_g + l0
cos(theta_td)``), compression integrated to the bottom (``rdot = 0``), the stiffness
switch ``k -> k_d`` (a reset of the parameters, the state is continuous),
decompression integrated to liftoff (leg force zero, Ankarali 2010 (14), or
``r = r_lo``, (15)) and the closed-form ascent to the apex (``dy = 0``). Its
derivative is the chain rule over these pieces: automatic differentiation of the
closed forms, and for each integrated phase the forward sensitivities of the
computed solution with the event-time (saltation) term of the event that ends it
(:func:`slipoc.sim.variational.phase_tangent`). The touchdown and apex times are
explicit in the closed forms, so their implicit-function derivatives are exact there.

The result :class:`StrideJacobian` holds ``J = d(out)/d(z)`` with rows :data:`OUTPUTS`
(the next apex and its time) and columns :data:`WRT` (the start apex, every stride
input of :class:`~slipoc.models.running.StrideInputs` and every model parameter of
:class:`~slipoc.models.running.RunningParams`), so the return map's ``A`` and ``B``
and any parameter derivative are columns of one evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..models import running as M
from ..results import StrideResult
from .engine import PhaseOutcome, Tolerances
from .running import _DECOMPRESSION, _kit, stride
from .variational import phase_tangent

#: Rows of :attr:`StrideJacobian.J`: the next apex's height [m], speed [m/s], position
#: [m] (from the start apex at x = 0) and time [s] (from the start apex at t = 0).
OUTPUTS = ("apex_height", "apex_speed", "apex_x", "apex_t")
#: Columns of :attr:`StrideJacobian.J`, in the order of the inputs of one stride.
WRT = ("apex_height", "apex_speed", *M.StrideInputs.NAMES, *M.RunningParams.NAMES)
_I = {name: i for i, name in enumerate(WRT)}
_NZ = len(WRT)


@dataclass
class StrideJacobian:
    """One exact stride and its Jacobian ``J`` (len(OUTPUTS) x len(WRT)).

    ``J`` is NaN when the stride is not ``ok`` (no next apex to differentiate), with
    ``result`` saying why.
    """

    result: StrideResult
    J: np.ndarray

    def block(self, rows: tuple[str, ...], cols: tuple[str, ...]) -> np.ndarray:
        """The sub-matrix of ``J`` of the named rows and columns."""
        return self.J[np.ix_([OUTPUTS.index(r) for r in rows], [_I[c] for c in cols])]


@cache
def _flight_functions() -> tuple[FastCall, FastCall]:
    """The descent and the ascent with their Jacobians (automatic differentiation).

    ``descent(z) -> (xs_td, d xs_td/dz, [t_td, foot_x], d[t_td, foot_x]/dz)`` with ``z``
    in the order of :data:`WRT`; ``ascent(xs_lo, p, foot_x, foot_y) -> (out, d/dxs,
    d/dp, d/dfoot)`` with ``out = (y_a, dx_a, x_a, t_up)``.
    """
    z = ca.SX.sym("z", _NZ)
    ya, va = z[0], z[1]
    inputs, params = z[2:6], z[6:]
    p_td = ca.vertcat(*M.stance_vector(params, inputs[M.IN_LIFTOFF_LENGTH]))
    td = M.touchdown_from_apex(
        ya, va, inputs[M.IN_TOUCHDOWN_ANGLE], inputs[M.IN_GROUND_HEIGHT], p_td
    )
    scal = ca.vertcat(td[1], td[6])
    descent = ca.Function(
        "slip_descent_jacobian",
        [z],
        [td[7], ca.densify(ca.jacobian(td[7], z)), scal, ca.densify(ca.jacobian(scal, z))],
    )
    xs, p = ca.SX.sym("xs", 4), ca.SX.sym("p", len(M.PARAMS))
    foot = ca.SX.sym("foot", 2)
    c = M.polar_to_cartesian(xs, foot[0], foot[1])
    t_up, xa, ya_next, dxa = M.apex_from_liftoff(c[0], c[1], c[2], c[3], p[4])
    out = ca.vertcat(ya_next, dxa, xa, t_up)
    ascent = ca.Function(
        "slip_ascent_jacobian",
        [xs, p, foot],
        [out] + [ca.densify(ca.jacobian(out, v)) for v in (xs, p, foot)],
    )
    return FastCall(descent), FastCall(ascent)


@cache
def _parameter_tangents() -> tuple[np.ndarray, np.ndarray]:
    """``dp/dz`` of the stance vectors (:func:`M.stance_vector`, constant 0/1 matrices):
    k in compression, k_d after the bottom (the reset of the stiffness switch, index 1
    as :func:`slipoc.sim.running.stride` puts it)."""
    z = ca.SX.sym("z", _NZ)
    inputs = z[2:6]
    p = ca.vertcat(*M.stance_vector(z[6:], inputs[M.IN_LIFTOFF_LENGTH]))
    p_d = ca.vertcat(p[0], inputs[M.IN_DECOMPRESSION_STIFFNESS], p[2:])
    P_c, P_d = (np.array(ca.evalf(ca.jacobian(q, z))) for q in (p, p_d))
    P_c.flags.writeable = P_d.flags.writeable = False  # (shared by every stride)
    return P_c, P_d


def _phase(outcome: PhaseOutcome, p: np.ndarray, S: np.ndarray, dt: np.ndarray, comp: int, P):
    return phase_tangent(_kit()["stepper"], outcome, p, S, P, dt, comp)


def stride_jacobian(
    params: M.RunningParams,
    inputs: M.StrideInputs,
    apex_height: float,
    apex_speed: float,
    *,
    tolerances: Tolerances = Tolerances(),
) -> StrideJacobian:
    """The exact stride (inputs already validated, as :func:`slipoc.sim.running.stride`)
    and its Jacobian through the touchdown, bottom, liftoff and apex events.

    The stride is the plain one with its stance phases recorded (the same steps, so
    the same apex to round-off); derivatives with respect to every entry of
    :data:`WRT` at once (one forward pass with 12 tangents).
    """
    phases: list[tuple[PhaseOutcome, np.ndarray]] = []
    res = stride(params, inputs, apex_height, apex_speed, tolerances=tolerances, phases=phases)
    J = np.full((len(OUTPUTS), _NZ), np.nan)
    if not res.ok or len(phases) != 2:
        return StrideJacobian(res, J)
    descent, ascent = _flight_functions()
    z = np.concatenate([[apex_height, apex_speed], inputs.vector(), params.vector()])
    _, S, scal, dscal = descent(z)
    S = S.reshape(4, _NZ, order="F").copy()
    dscal = dscal.reshape(2, _NZ, order="F")
    dt, dfoot_x = dscal[0].copy(), dscal[1].copy()
    (comp, p_c), (dec, p_d) = phases
    # Compression ends at the bottom: rdot = 0 (+1 crossing).
    P_c, P_d = _parameter_tangents()
    S, dt = _phase(comp, p_c, S, dt, M.EV_BOTTOM, P_c)
    if not dec.steps:  # liftoff at the bottom: its rdot is set to 0 (running.stride)
        S[2] = 0.0
    else:
        assert dec.event is not None  # (an ok stride lifted off)
        ev = _DECOMPRESSION[dec.event][0]  # the leg force (14) or the length (15)
        S, dt = _phase(dec, p_d, S, dt, ev, P_d)
    out, d_xs, d_p, d_foot = ascent(dec.x, p_d, [res.foot_x, res.foot_y])
    d_foot = d_foot.reshape(4, 2, order="F")
    J[:] = (
        d_xs.reshape(4, 4, order="F") @ S
        + d_p.reshape(4, len(M.PARAMS), order="F") @ P_d
        + np.outer(d_foot[:, 0], dfoot_x)
    )
    J[:, _I["ground_height"]] += d_foot[:, 1]
    J[3] += dt  # the apex time is the liftoff time plus the ascent
    return StrideJacobian(res, J)


__all__ = ["OUTPUTS", "WRT", "StrideJacobian", "stride_jacobian"]
