"""Forward sensitivities of an integrated phase, through its ending event.

The exact simulators integrate each phase with :class:`~slipoc.sim.engine.Stepper`:
accepted DOP853 steps ``x_{i+1} = Phi(x_i, p, h_i)`` and a last *partial* step of
located length ``delta`` to the event state. This module differentiates that
computed solution, not the ODE: with the step lengths ``h_i`` held at the values
the error control chose (the step size is controlled on the state only), the
tangent ``S = dx/dz`` of a state with respect to any vector ``z`` (initial state,
inputs, parameters) obeys the variational step

    S_{i+1} = Phi_x(x_i, p, h_i) S_i + Phi_p(x_i, p, h_i) P,        P = dp/dz,

which is the same DOP853 tableau applied to the variational equations
``Sdot = f_x S + f_p P`` (differentiation and Runge-Kutta discretisation commute),
so ``S`` is the exact derivative of the computed state. At the event ``g_c(x, p) = 0``
that ends the phase, the partial step's length moves with ``z`` (implicit function
theorem on ``g_c(Phi(x_n, p, delta), p) = 0``):

    d delta / dz = -(g_x S^- + g_p P) / (g_x Phi_h),     S^+ = S^- + Phi_h d delta/dz,

with ``S^-`` the tangent through the partial step at fixed ``delta`` and
``Phi_h = d Phi / d delta`` (the slope of the discrete solution; it equals ``f`` to the
method's order). This is the saltation term of the event time (docs/analysis.md,
"Exact return-map Jacobians"); a reset map at the event (a parameter switch, a change
of coordinates) is the caller's chain rule.

The neglected dependence of the chosen ``h_i`` on ``z`` changes the state by the
order of the local error only, so finite differences of the stride agree with these
derivatives to ~tolerance / difference step (tests/test_exact_jacobian.py).

The variational step is one casadi Function per stepper and tangent count
(:func:`tangent_function`). A phase integrated by the C driver
(:mod:`slipoc.sim.cdriver`) comes with its accepted steps recorded in C
(``PhaseOutcome.record``) and its tangents are propagated by the C tangent pass
(:func:`slipoc.sim.cdriver.compiled_tangent`: the generated variational step in a
hand-written loop, one call a phase); a phase of the Python loop (``record=True``, no
compiler, or ``backend="python"``) by the same Function compiled and called once a step.
The event term and the resets are small matrix products here.
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..codegen import FastCall, compile_function
from .engine import PhaseOutcome, Stepper, dop853_step

if TYPE_CHECKING:  # (cdriver is imported where used: it builds libraries)
    from .cdriver import CompiledTangent


@cache
def tangent_function(stepper: Stepper, nz: int) -> ca.Function:
    """The variational DOP853 step of ``stepper`` for ``nz`` tangents.

    ``(x, p, h, S, P) -> (S_next, phi_h)``: ``S_next = Phi_x S + Phi_p P`` (nx x nz) and
    ``phi_h = dPhi/dh`` (nx), the step ``Phi`` being the fused step's own (the same
    tableau, :func:`~slipoc.sim.engine.dop853_step`), its Jacobians by forward
    automatic differentiation of the step's graph.
    """
    nx, npar = stepper.nx, stepper.rhs_function.size1_in(1)
    x, p, h = ca.SX.sym("x", nx), ca.SX.sym("p", npar), ca.SX.sym("h")
    S, P = ca.SX.sym("S", nx, nz), ca.SX.sym("P", npar, nz)
    x_new = dop853_step(stepper.rhs_function, x, p, h)[0]
    s_next = ca.jtimes(x_new, ca.vertcat(x, p), ca.vertcat(S, P))
    return ca.Function(
        f"{stepper.step_function.name()}_tangent{nz}",
        [x, p, h, S, P],
        [ca.densify(s_next), ca.densify(ca.jacobian(x_new, h))],
        ["x", "p", "h", "S", "P"],
        ["S_next", "phi_h"],
    )


@cache
def tangent_step(stepper: Stepper, nz: int) -> FastCall:
    """:func:`tangent_function` compiled, for one step at a time (the Python pass)."""
    return FastCall(compile_function(tangent_function(stepper, nz)))


def _c_pass(stepper: Stepper, nz: int) -> CompiledTangent | None:
    """The tangent pass in C (:func:`slipoc.sim.cdriver.compiled_tangent`), or None."""
    return _compiled_pass(stepper, nz) if stepper.backend == "c" else None


@cache
def _compiled_pass(stepper: Stepper, nz: int) -> CompiledTangent | None:
    # Cached here: the library's content key serializes the Function (milliseconds).
    from .cdriver import compiled_tangent

    return compiled_tangent(tangent_function(stepper, nz), stepper.nx, nz)


@cache
def _event_jacobians(stepper: Stepper) -> FastCall:
    """``(x, p) -> (g_x, g_p)``: the Jacobians of ``stepper``'s event functions."""
    nx, npar = stepper.nx, stepper.rhs_function.size1_in(1)
    x, p = ca.SX.sym("x", nx), ca.SX.sym("p", npar)
    g = stepper.event_function(x, p)
    fn = ca.Function(
        f"{stepper.step_function.name()}_event_jacobians",
        [x, p],
        [ca.densify(ca.jacobian(g, x)), ca.densify(ca.jacobian(g, p))],
    )
    return FastCall(fn)


def phase_tangent(
    stepper: Stepper,
    outcome: PhaseOutcome,
    p: np.ndarray,
    S: np.ndarray,
    P: np.ndarray,
    dt: np.ndarray,
    component: int | None,
    *,
    end_time: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Tangents at the end of a recorded phase: ``(dx_end/dz, dt_end/dz)``.

    ``outcome`` was integrated with its steps recorded from a state with tangent ``S``
    (nx x nz) and start time with gradient ``dt`` (nz), under parameters ``p`` with
    ``P = dp/dz`` (np x nz); ``component`` is the event function's component that
    ended it (its time moves with ``z``), or None when the phase ends at a fixed time.
    ``end_time`` (with ``component`` None), ``dT/dz`` of that fixed end time ``T(z)``
    on a time-augmented state (its last component is ``t``): the event ``t - T = 0``,
    ``S^+ = S^- + Phi_h (dT/dz - S^-_t)`` (``dt`` is returned as given).
    """
    nx, nz = stepper.nx, S.shape[1]
    rec = outcome.record
    c_pass = _c_pass(stepper, nz) if rec is not None and outcome.steps else None
    done = c_pass.propagate(rec, p, S, P) if c_pass is not None and rec is not None else None
    if done is not None:  # the C driver's record through the C pass: one call
        S, jh = done
    else:  # one compiled variational step a recorded step
        fc = tangent_step(stepper, nz)
        x_in, p_in, h_in, s_in, pp_in = fc.inputs
        s_out, jh = fc.outputs
        p_in[:] = p
        pp_in[:] = P.ravel(order="F")
        s_in[:] = S.ravel(order="F")
        for _, x_i, h_i in outcome.steps:
            x_in[:] = x_i
            h_in[0] = h_i
            fc.call_inplace()
            s_in[:] = s_out
        S = s_out.reshape(nx, nz, order="F").copy()
    dt = np.array(dt, dtype=float)
    if component is None or not outcome.steps:
        if end_time is not None and outcome.steps:
            S = S + np.outer(jh, end_time - S[-1])
        return S, dt
    gx, gp = _event_jacobians(stepper)(outcome.x, p)
    ng = stepper.ng
    gx_c = gx.reshape(ng, nx, order="F")[component]
    gp_c = gp.reshape(ng, len(p), order="F")[component]
    slope = float(gx_c @ jh)
    if slope == 0.0 or not np.isfinite(slope):  # a grazing event: no derivative
        return np.full_like(S, np.nan), np.full_like(dt, np.nan)
    d_delta = -(gx_c @ S + gp_c @ P) / slope
    return S + np.outer(jh, d_delta), dt + d_delta


__all__ = ["phase_tangent", "tangent_function", "tangent_step"]
