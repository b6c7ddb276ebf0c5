"""Exact Jacobian of the walking SLIP's VLO-to-VLO step, through its events.

The step of :func:`slipoc.sim.walking.step` (Shahbazi 2017 s.4, Fig. 3) is three
integrated phases joined by events and resets, all on the Cartesian state
``s = (x, y, dx, dy)``: single stance on the hind leg (SS1) until the swing leg's tip
reaches the ground (``y = l0 cos(theta_td)``, Shahbazi 2017 (56)); the reset puts the
fore foot at ``x_f = x_td + l0 sin(theta_td)``, so the phase vector itself moves with
the touchdown state; double stance (DS), split at the midpoint and the virtual bottom
(where a stiffness update, Shahbazi 2017 (63), is a reset of ``k``), until the hind leg's
force vanishes (57); single stance on the fore leg (SS2) until the mass is above the
fore foot (``x = x_f``, the next VLO). Each phase's tangent is
:func:`slipoc.sim.variational.phase_tangent` (forward sensitivities of the computed
solution plus the event time's implicit derivative); the resets are the chain rule
on the phase vector's tangent ``P = dp/dz`` between them (docs/analysis.md).

Rows :data:`OUTPUTS` (the next VLO's height, speed, vertical speed, position and
time), columns :data:`WRT` (the VLO, the inputs and the model's parameters). A
callable stiffness update is not differentiable here (its answer is user code): only
None (no update) or a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..models import walking as W
from ..results import StepResult
from .engine import PhaseOutcome, Tolerances
from .variational import phase_tangent
from .walking import _DS, _DS_MARKS, _kit, step

#: Rows of :attr:`StepJacobian.J`: the next VLO's height [m], speed [m/s], vertical speed
#: [m/s], position [m] (from the start VLO at x = 0) and time [s] (from t = 0).
OUTPUTS = ("vlo_height", "vlo_speed", "vlo_vertical_speed", "vlo_x", "vlo_t")
#: Columns: the start VLO, the step's inputs (W.StepInputs) and the model (W.WalkingParams).
WRT = (
    "vlo_height",
    "vlo_speed",
    "vlo_vertical_speed",
    *W.StepInputs.NAMES,
    *W.WalkingParams.NAMES,
)
_I = {name: i for i, name in enumerate(WRT)}
_NZ = len(WRT)


@dataclass
class StepJacobian:
    """One exact walking step (``result``) and ``J`` (len(OUTPUTS) x len(WRT)); NaN
    when the step is not ``ok``."""

    result: StepResult
    J: np.ndarray

    def block(self, rows: tuple[str, ...], cols: tuple[str, ...]) -> np.ndarray:
        """The sub-matrix of ``J`` of the named rows and columns."""
        return self.J[np.ix_([OUTPUTS.index(r) for r in rows], [_I[c] for c in cols])]


def _phase_parameters(theta: float, l0: float, uneven: bool = False) -> np.ndarray:
    """``dp/dz`` of single stance on the hind leg (:func:`W.phase_vector`): the model's
    parameters, the touchdown height ``dh + l0 cos(theta)``; feet, flags and the fore
    foot's ground ``dh`` (the last entry on uneven ground, :data:`W.PARAMS_FEET`) fixed."""
    P = np.zeros((len(W.PARAMS_FEET if uneven else W.PARAMS), _NZ))
    for row, name in enumerate(("m", "k", "l0", "b", "g")):
        P[row, _I[name]] = 1.0
    P[W.I_YTD, _I["l0"]] = math.cos(theta)
    P[W.I_YTD, _I["touchdown_angle"]] = -l0 * math.sin(theta)
    P[len(W.PARAMS) - 1, _I["collapse_length"]] = 1.0  # (l_min: before dh)
    return P


def _ds_components(outcomes: list[PhaseOutcome]) -> list[int]:
    """The event component that ended each double-stance piece: the simulator's own
    rule (:func:`slipoc.sim.walking.double_stance`), marks dropped once crossed."""
    marks, comps = list(_DS_MARKS), []
    for out in outcomes:
        spec = _DS + marks
        assert out.event is not None  # (an ok step's pieces all end on an event)
        comps.append(spec[out.event][0])
        hit = {spec[k][0] for k in (out.event, *out.ties)}
        marks = [mk for mk in marks if mk[0] not in hit]
    return comps


def step_jacobian(
    params: W.WalkingParams,
    vlo_height: float,
    vlo_speed: float,
    touchdown_angle: float,
    *,
    vlo_vertical_speed: float = 0.0,
    stiffness_update: float | None = None,
    tolerances: Tolerances = Tolerances(),
    ground_heights: tuple[float, float] = (0.0, 0.0),
) -> StepJacobian:
    """The exact step (inputs already validated, as :func:`slipoc.sim.walking.step`) and
    its Jacobian through touchdown, the double-stance marks, liftoff and the next VLO.

    ``ground_heights = (hind, fore)`` [m]: the feet's grounds, as the step takes them
    (held fixed: not among :data:`WRT`); the heights are world heights, so the rows
    and the VLO columns are those of level ground."""
    m, k, l0, b, g, l_min = params.vector()
    phases: list = []
    res = step(
        m, k, l0, b, g, vlo_height, vlo_speed, touchdown_angle,
        vlo_vertical_speed=vlo_vertical_speed, stiffness_update=stiffness_update,
        collapse_length=l_min, tolerances=tolerances, phases=phases,
        ground_heights=ground_heights,
    )  # fmt: skip
    J = np.full((len(OUTPUTS), _NZ), np.nan)
    labels = [label for _, _, label in phases]
    if not res.ok or len(phases) < 3 or labels[0] != "single_stance":
        return StepJacobian(res, J)  # (a VLO at the touchdown height skips SS1: not covered)
    uneven = ground_heights[0] != ground_heights[1]
    stepper = _kit(uneven)["stepper"]
    S = np.zeros((4, _NZ))
    S[1, _I["vlo_height"]] = S[2, _I["vlo_speed"]] = S[3, _I["vlo_vertical_speed"]] = 1.0
    dt = np.zeros(_NZ)
    P = _phase_parameters(touchdown_angle, l0, uneven)
    ss1, p1, _ = phases[0]
    S, dt = phase_tangent(stepper, ss1, p1, S, P, dt, W.EV_TD)
    # Touchdown reset: the fore foot lands l0 sin(theta) ahead of the mass.
    P = P.copy()
    P[W.I_XF] = S[0]
    P[W.I_XF, _I["l0"]] += math.sin(touchdown_angle)
    P[W.I_XF, _I["touchdown_angle"]] += l0 * math.cos(touchdown_angle)
    ds = [(out, p) for out, p, label in phases[1:-1]]
    for (out, p), comp in zip(ds, _ds_components([o for o, _ in ds]), strict=True):
        S, dt = phase_tangent(stepper, out, p, S, P, dt, comp)
        if comp == W.EV_VBOTTOM and stiffness_update is not None:  # Shahbazi 2017 (63)
            P = P.copy()
            P[W.I_K] = 0.0
            P[W.I_K, _I["stiffness_update"]] = 1.0
    ss2, p2, _ = phases[-1]
    S, dt = phase_tangent(stepper, ss2, p2, S, P, dt, W.EV_OVER_FORE)
    J[:] = np.vstack([S[1], S[2], S[3], S[0], dt])
    return StepJacobian(res, J)


__all__ = ["OUTPUTS", "WRT", "StepJacobian", "step_jacobian"]
