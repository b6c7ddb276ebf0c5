"""Exact Jacobian of the actuated SLIP's apex-to-apex stride (Chen 2020), through its events.

The stride is :func:`slipoc.sim.actuated.simulate` from an apex (``x = 0``, ``t = 0``,
``dy = 0``, the swing leg at ``touchdown_angle``) to the next apex, in ``mode="exact"``
under piecewise-polynomial laws (:class:`~slipoc.sim.actuated_laws.PiecewisePolynomial`:
held inputs, a ``PolynomialLaw``, a scipy ``PPoly``). It is a chain of integrated
*segments* on the time-augmented states of Chen 2020 (2) (``x_f = (y, ydot, z, zdot,
theta_s, t)`` in flight, ``x_s = (theta_s, thetadot, l, ldot, t)`` in stance), each ended
by an event or at a fixed time, joined by resets:

* flight to touchdown: the swing foot height ``z - l0 sin(theta_s) = 0`` (Chen 2020
  S_TD, with the swing law moving ``theta_s``; an early strike is the same event), then
  Gamma_fs (corrected) with the foot set where it is, ``y_f = y - l0 cos(theta_s)``: the
  stance state *and* the phase vector's foot move with the touchdown state;
* stance to take-off: the vertical ground force (Chen 2020 S_TO's formula), the axial leg
  force ``k (l0 - l + u1)``, or the planned time ``t_td + T_S``; then Gamma_sf;
* flight to the apex ``zdot = 0``;
* a law's piece switch at ``t_0 + b`` (the phase start ``t_0`` for a phase-time law) is no
  event: the simulator lands a segment end on it, and the new piece's block enters the
  phase vector; a crossing that is not the phase's transition (a force zero with the mass
  descending, ...) ends a segment at the event and its components are ignored until
  ``t_event + 1e-7`` s, another fixed-time end.

Each segment's tangent is :func:`slipoc.sim.variational.phase_tangent` (the variational
DOP853 step over the accepted steps plus, for an event end, the implicit-function term
``d delta/dz = -(g_x S^- + g_p P) / (g_x Phi_h)``). A fixed end time ``T(z)`` is the event
``t - T = 0`` of the augmented state: ``S^+ = S^- + Phi_h (dT/dz - S^-_t)``. The phase
vector's tangent ``P = dp/dz`` carries the model's parameters, the foot, the phase start
and planned take-off times and the current law block (its reference time and
coefficients); the resets are the chain rule of Gamma_fs and Gamma_sf
(docs/analysis.md, "Exact return-map Jacobians").

Rows :data:`OUTPUTS`, columns :func:`columns` (the start apex, the touchdown angle, the
planned stance time, the model's parameters, then each law's coefficients and breaks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..models import actuated as M
from .actuated import ActuatedRunResult, simulate
from .actuated_laws import (
    EV_APEX,
    I_FOOT,
    I_T0,
    I_TPLAN,
    I_WMAX,
    NP,
    PiecewisePolynomial,
    _piece,
    _poly_kit,
)
from .engine import Tolerances
from .variational import phase_tangent

#: Rows of :attr:`ActuatedStrideJacobian.J`: the next apex's height [m], speed [m/s],
#: position [m] (from the start apex at x = 0), time [s] and swing-leg angle [rad]
#: (slipoc's, from the vertical).
OUTPUTS = ("apex_height", "apex_speed", "apex_x", "apex_t", "apex_theta")
#: The first columns, whatever the laws: the start apex, the swing angle there, the
#: planned stance time (``takeoff="planned"``; zero column otherwise) and the model.
BASE = (
    "apex_height",
    "apex_speed",
    "touchdown_angle",
    "stance_time",
    "m",
    "k",
    "l0",
    "g",
    "w_max",
)
_INPUTS = {"stance": ("u1", "u2"), "flight": ("w",)}
#: The stride runs at most this long [s] before it counts as having no next apex.
T_MAX = 10.0


def law_columns(kind: str, law: PiecewisePolynomial) -> tuple[str, ...]:
    """The columns of one law: ``"u1[i][j]"`` the ``j``-th ascending coefficient of piece
    ``i`` of input u1 (u2; ``"w"`` in flight), then ``"stance_break[b]"`` the ``b``-th
    finite breakpoint of the law (every input's piece boundary at that time moves)."""
    names = []
    for name, (_, coefs, _) in zip(_INPUTS[kind], law.outputs, strict=True):
        names += [f"{name}[{i}][{j}]" for i, c in enumerate(coefs) for j in range(len(c))]
    return (*names, *(f"{kind}_break[{b}]" for b in range(law.breaks.size)))


def columns(stance: PiecewisePolynomial, flight: PiecewisePolynomial) -> tuple[str, ...]:
    """The columns of :attr:`ActuatedStrideJacobian.J` for these laws."""
    return (*BASE, *law_columns("stance", stance), *law_columns("flight", flight))


@dataclass
class ActuatedStrideJacobian:
    """One exact actuated stride (``result``, stopped at the next apex) and ``J``
    (len(OUTPUTS) x len(wrt)); NaN when the stride reaches no apex (``reason`` says why)."""

    result: ActuatedRunResult
    J: np.ndarray
    wrt: tuple[str, ...]
    reason: str = ""
    segments: int = 0  # how many integrated segments the stride had

    @property
    def ok(self) -> bool:
        return not self.reason

    def block(self, rows: tuple[str, ...], cols: tuple[str, ...]) -> np.ndarray:
        """The sub-matrix of ``J`` of the named rows and columns."""
        return self.J[np.ix_([OUTPUTS.index(r) for r in rows], [self.wrt.index(c) for c in cols])]


@cache
def _resets() -> tuple[FastCall, FastCall]:
    """Gamma_fs with the foot where it lands and Gamma_sf, with their Jacobians (AD).

    ``touchdown(xf, pm) -> (xs, foot, dxs/dxf, dxs/dpm, dfoot/dxf, dfoot/dpm)`` and
    ``takeoff(xs, foot) -> (xf, dxf/dxs, dxf/dfoot)`` on the time-augmented states.
    """
    xf, pm = ca.SX.sym("xf", 6), ca.SX.sym("pm", 4)
    foot = M.foot_position(xf[:5], pm)
    xs = ca.vertcat(M.to_stance(xf[:5], foot), xf[5])
    jac = ca.jacobian
    td = ca.Function(
        "actuated_touchdown_reset",
        [xf, pm],
        [xs, foot] + [ca.densify(jac(a, b)) for a in (xs, foot) for b in (xf, pm)],
    )
    xs5, f = ca.SX.sym("xs", 5), ca.SX.sym("foot")
    xo = ca.vertcat(M.to_flight(xs5[:4], f), xs5[4])
    to = ca.Function(
        "actuated_takeoff_reset", [xs5, f], [xo, ca.densify(jac(xo, xs5)), ca.densify(jac(xo, f))]
    )
    return FastCall(td), FastCall(to)


class _LawTangent:
    """A law's columns and the tangents of its block and of its next break."""

    def __init__(self, kind: str, law: PiecewisePolynomial, col0: int, nz: int):
        self.law, self.nz, self.kind = law, nz, kind
        self.coef0: list[list[int]] = []  # per input, per piece: the first coefficient column
        c = col0
        for _, coefs, _ in law.outputs:
            self.coef0.append([])
            for piece in coefs:
                self.coef0[-1].append(c)
                c += len(piece)
        self.break0 = c
        self.n_cols = c + law.breaks.size - col0

    def _break_col(self, value: float) -> int | None:
        if not math.isfinite(value):
            return None
        return self.break0 + int(np.searchsorted(self.law.breaks, value))

    def block(self, t_local: float, d_shift: np.ndarray) -> np.ndarray:
        """``d(block)/dz`` of the block :meth:`PiecewisePolynomial.block` gives at ``t_local``
        (the same piece rule), ``d_shift`` the tangent of the law's time origin."""
        law, width = self.law, self.law.degree + 2
        T = np.zeros((law.n_out * width, self.nz))
        for j, (x, coefs, _) in enumerate(law.outputs):
            i = min(max(_piece(x, t_local), 0), len(coefs) - 1)
            T[j * width] = d_shift  # the piece's reference time [t_ref + shift]
            b = self._break_col(float(x[i]))
            if b is not None:
                T[j * width, b] += 1.0
            for k in range(len(coefs[i])):
                T[j * width + 1 + k, self.coef0[j][i] + k] = 1.0
        return T

    def next_break(self, t_local: float, d_shift: np.ndarray) -> np.ndarray:
        """``d t_next/dz`` of the switch the simulator lands on next (``next_break + shift``)."""
        out = d_shift.copy()
        j = _piece(self.law.breaks, t_local) + 1
        out[self.break0 + j] += 1.0
        return out


def stride_jacobian(
    params: np.ndarray,
    apex_height: float,
    apex_speed: float,
    touchdown_angle: float,
    stance: PiecewisePolynomial,
    flight: PiecewisePolynomial,
    *,
    takeoff: str,
    stance_time: float | None,
    collapse_length: float,
    w_max: float,
    tolerances: Tolerances = Tolerances(),
    swing_clearance: bool = True,
) -> ActuatedStrideJacobian:
    """The exact stride (inputs already validated, as :meth:`slipoc.ActuatedSLIP.simulate`)
    and its Jacobian through touchdown, take-off, the law switches and the next apex.

    ``params = (m, k, l0, g)``; the run is the plain one with its segments recorded (the
    same steps, so the same apex to round-off); one forward pass with ``len(wrt)`` tangents.
    """
    wrt = columns(stance, flight)
    nz = len(wrt)
    col = {name: i for i, name in enumerate(wrt)}
    segments: list = []
    x0 = np.array([0.0, apex_speed, apex_height, 0.0, float(M.theta_from_slipoc(touchdown_angle))])
    res = simulate(
        params, "flight", x0, stance, flight, T_MAX,
        takeoff=takeoff, mode="exact", stance_time=stance_time,
        collapse_length=collapse_length, w_max=w_max, tolerances=tolerances,
        stop_at="apex", swing_clearance=swing_clearance, segments=segments,
    )  # fmt: skip
    J = np.full((len(OUTPUTS), nz), np.nan)
    if not res.ok or res.final.kind != "apex":
        why = res.reason if not res.ok else f"no apex within {T_MAX:g} s"
        return ActuatedStrideJacobian(res, J, wrt, reason=f"stride {res.status}: {why}")
    laws = {
        "stance": _LawTangent("stance", stance, len(BASE), nz),
        "flight": _LawTangent("flight", flight, len(BASE) + len(law_columns("stance", stance)), nz),
    }
    unit = np.eye(nz)
    pm_tangent = np.vstack([unit[col[n]] for n in ("m", "k", "l0", "g")])
    S = np.zeros((6, nz))
    S[2], S[1] = unit[col["apex_height"]], unit[col["apex_speed"]]
    S[4] = unit[col["touchdown_angle"]]  # theta_s = theta + pi/2
    td_reset, to_reset = _resets()
    phase, kind = 0, "flight"
    dt0 = np.zeros(nz)  # the current phase's start time, d/dz
    dfoot = np.zeros(nz)  # the stance foot's position, d/dz
    hop, d_hop = math.inf, np.zeros(nz)  # a pending re-arm time (its tangent)
    end_x, end_p = x0, np.zeros(NP)  # the previous segment's end state and phase vector
    for ph, kd, t_start, out, p, active, ends in segments:
        if ph != phase:  # a transition: the reset between the phases
            if kind == "flight":  # Gamma_fs, the foot where it lands
                _, _, jx, jp, fx, fp = td_reset(end_x, end_p[:4])
                jx, fx = jx.reshape(5, 6, order="F"), fx.reshape(1, 6, order="F")
                dfoot = (fx @ S + fp.reshape(1, 4, order="F") @ pm_tangent)[0]
                S = jx @ S + jp.reshape(5, 4, order="F") @ pm_tangent
            else:  # Gamma_sf
                _, jx, jf = to_reset(end_x, end_p[I_FOOT])
                S = jx.reshape(6, 5, order="F") @ S + np.outer(jf, dfoot)
            phase, kind, hop = ph, kd, math.inf
            dt0 = S[-1].copy()
        lt = laws[kind]
        d_shift = dt0 if lt.law.time == "phase" else np.zeros(nz)
        shift = p[I_T0] if lt.law.time == "phase" else 0.0
        if ends[3] != hop:  # a new re-arm time: the segment before ended at its event
            hop, d_hop = ends[3], S[-1].copy()
        P = np.zeros((len(p), nz))
        P[:4] = pm_tangent
        P[I_WMAX] = unit[col["w_max"]]
        P[I_T0] = dt0
        if kind == "stance":
            P[I_FOOT] = dfoot
            if takeoff == "planned":
                P[I_TPLAN] = dt0 + unit[col["stance_time"]]
        P[NP:] = lt.block(t_start - shift, d_shift)
        stepper = _poly_kit(kind, len(_INPUTS[kind]), lt.law.degree)["stepper"]
        comp = active[out.event][0] if out.event is not None else None
        dT = None
        if comp is None:  # a fixed end time T(z): the event t - T = 0
            which = int(np.argmin(ends))  # (t_final, t_plan, t_next, hop_end)
            if which == 0:
                dT = np.zeros(nz)
            elif which == 1:
                dT = P[I_TPLAN]
            elif which == 2:
                dT = lt.next_break(t_start - shift, d_shift)
            else:
                dT = d_hop
        S, _ = phase_tangent(stepper, out, p, S, P, S[-1], comp, end_time=dT)
        end_x, end_p = out.x, p
    last = segments[-1]
    if last[1] != "flight" or last[3].event is None or last[5][last[3].event][0] != EV_APEX:
        return ActuatedStrideJacobian(res, J, wrt, reason="the stride did not end at an apex")
    J[:] = np.vstack([S[2], S[1], S[0], S[5], S[4]])
    return ActuatedStrideJacobian(res, J, wrt, segments=len(segments))


__all__ = [
    "BASE",
    "OUTPUTS",
    "T_MAX",
    "ActuatedStrideJacobian",
    "columns",
    "law_columns",
    "stride_jacobian",
]
