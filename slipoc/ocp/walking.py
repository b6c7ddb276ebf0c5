"""Multiple-shooting OCP of the bipedal SLIP walking over N steps, on the exact phases.

The problem, as :class:`WalkingOCP` states it::

    minimise    sum_i  w_y (y_{i+1} - y*_i)^2 + w_v (v_{i+1} - v*_i)^2 + w_dy ydot_{i+1}^2
                     + w_k ((k'_i - k) / k)^2 + w_th (theta_i - theta_{i-1})^2
    over        VLO nodes V_i = (y_i, xdot_i, ydot_i), i = 0..N, and per step the
                touchdown angle theta_i and the stiffness k'_i from the virtual bottom on
                (Shahbazi 2017 (63)); the phase durations T1..T4 and shooting nodes at
                touchdown S_td and liftoff S_lo
    subject to  V_0 given, inputs in bounds, and per step (hind foot at x = 0, stiffness
                k'_{i-1} until the virtual bottom, k'_{-1} = k):
                S_td = Phi_SS(V_i, T1),            y(S_td) = l0 cos(theta_i)      (touchdown, (56))
                                                   ydot(S_td) <= -0.01 m/s          (a crossing)
                x_f = x(S_td) + l0 sin(theta_i)
                S_vb = Phi_DS(S_td, T2),           (x - x_f/2) xdot + y ydot = 0    (virtual bottom)
                S_lo = Phi_DS,k'(S_vb, T3),        hind leg force = 0               (liftoff, (57))
                S_v  = Phi_SS,k'(S_lo, T4),        x(S_v) = x_f                     (next VLO)
                V_{i+1} = (y, xdot, ydot)(S_v)

Each Phi is ``steps_per_phase`` fixed DOP853 steps of Shahbazi 2017 (1)
(:func:`slipoc.models.walking.rhs`) over its free duration. The initial guess
is the exact simulation at the neutral touchdown angle. :class:`WalkingOCP` is
a preset on the composable builder (:class:`slipoc.ocp.gait.GaitOCP` with its
exact walking steps, :class:`slipoc.ocp.gait.presets.WalkingPreset`): the
targets and weights are its parameters, the input box its variable bounds. Results and statuses
as for :class:`~slipoc.ocp.RunningOCP`; :meth:`WalkingOCP.replay` runs the
inputs on :meth:`slipoc.BSLIP.simulate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..errors import InvalidParameterError
from ..options import Count, Flag, Number, Range, Scaled, Schema, Table, documented, field_of, param
from .multiple_shooting import OCPSolution, RunningOCPOptions, TrackingWeights

if TYPE_CHECKING:
    from ..bslip import BSLIP
    from ..results import Run
    from .gait.presets import WalkingPreset


@documented
@dataclass(frozen=True, kw_only=True)
class WalkingOCPOptions(Schema):
    """Settings of :class:`WalkingOCP` and its :meth:`~WalkingOCP.solve`; the
    ``walking_ocp`` study's keys too."""

    N: int = param("Number of steps (VLO nodes 0..N).", Count(200))
    stiffness_update: bool = param(
        "Make the stiffness from each virtual bottom on a decision (Shahbazi 2017 (63)); "
        "otherwise it stays k.",
        Flag(),
        True,
    )
    steps_per_phase: int = param("DOP853 steps per phase (four phases per step).", Count(200), 12)
    max_iter: int = field_of(RunningOCPOptions, "max_iter")
    touchdown_angle: tuple = param(
        "Touchdown angle bounds [lower, upper] from the vertical.",
        Range(Number(0.0, math.pi / 2, low_open=True, high_open=True)),
        (0.05, 0.7),
        unit="rad",
    )
    stiffness: tuple = param(
        "Stiffness-update bounds [lower, upper].",
        Range(Number(0.0, low_open=True)),
        Scaled("k", 0.5, 2.0),
        unit="N/m",
    )
    weights: TrackingWeights = param(
        "Cost weights of the tracking and the effort.", Table(TrackingWeights), TrackingWeights()
    )
    vertical_speed_weight: float = param(
        "Cost weight of the VLO vertical speed squared: a small one keeps the gait from "
        "bouncing without fighting the tracking.",
        Number(0.0),
        0.01,
    )

    def cost_weights(self) -> tuple[float, ...]:
        """The five weights of :meth:`WalkingOCP.solve` (height, speed, stiffness effort,
        angle rate, VLO vertical speed)."""
        return (*self.weights.vector(), self.vertical_speed_weight)


#: The declared defaults (a dataclass field's default is its class attribute).
_D = WalkingOCPOptions
_DEFAULT_WEIGHTS = WalkingOCPOptions(N=1).cost_weights()


class WalkingOCP:
    """N-step optimal control of the B-SLIP walker on its exact phases (Shahbazi 2017).

    Parameters
    ----------
    walker : slipoc.BSLIP
    N : int
        Number of steps (VLO nodes 0..N).
    stiffness_update : bool
        Make the stiffness from each virtual bottom on a decision (Shahbazi 2017 (63));
        otherwise it stays k.
    steps_per_phase : int
        DOP853 steps per phase (four phases per step).
    ipopt : dict, optional
        Extra IPOPT options.

    Examples
    --------
    >>> import slipoc
    >>> from slipoc.ocp.walking import WalkingOCP
    >>> w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    >>> sol = WalkingOCP(w, 2, steps_per_phase=8).solve((0.98, 1.0), (0.98, 1.05))
    >>> sol.status, round(sol.apex[-1].dx, 3)
    ('ok', 1.049)
    """

    def __init__(
        self,
        walker: BSLIP,
        N: int,
        *,
        stiffness_update: bool = _D.stiffness_update,
        steps_per_phase: int = _D.steps_per_phase,
        ipopt: dict[str, Any] | None = None,
    ) -> None:
        self.options = WalkingOCPOptions(
            N=N, stiffness_update=stiffness_update, steps_per_phase=steps_per_phase
        )
        self.walker, self.N = walker, N
        self.stiffness_update = self.options.stiffness_update
        self.steps_per_phase = self.options.steps_per_phase
        self.ipopt = {"max_iter": self.options.max_iter, **dict(ipopt or {})}
        self.descent = 0.01  # [m/s] the least downward speed at touchdown
        # the problem on the builder (slipoc.ocp.gait.presets)
        self._preset: WalkingPreset | None = None
        self._last: OCPSolution | None = None
        self.build_time = 0.0

    def solve(
        self,
        vlo: Sequence[float] | np.ndarray,
        target: npt.ArrayLike,
        *,
        touchdown_angle_bounds: tuple[float, float] = _D.touchdown_angle,
        stiffness_bounds: tuple[float, float] | None = None,
        weights: Sequence[float] = _DEFAULT_WEIGHTS,
        warm_start: bool = True,
    ) -> OCPSolution:
        """Solve from the VLO ``(y, xdot[, ydot])`` for the per-step target ``(y*, xdot*)``.

        ``weights`` = (height, speed, stiffness effort, angle rate, VLO vertical
        speed), :class:`WalkingOCPOptions`' weight fields; ``stiffness_bounds``
        default its rule. Bounds and weights are validated there.
        """
        if len(weights) != len(_DEFAULT_WEIGHTS):
            raise InvalidParameterError("weights", weights, "five numbers")
        *tracking, vertical = weights
        given: dict[str, Any] = {  # checked by WalkingOCPOptions
            "touchdown_angle": touchdown_angle_bounds,
            "weights": dict(
                zip(("height", "speed", "stiffness", "angle_rate"), tracking, strict=True)
            ),
            "vertical_speed_weight": vertical,
        }
        if stiffness_bounds is not None:
            given["stiffness"] = stiffness_bounds
        o = replace(self.options, **given).resolved(self.walker)
        from .gait.presets import WalkingPreset

        N, w = self.N, self.walker
        vlo = (
            np.r_[np.asarray(vlo, dtype=float), [0.0]][:3]
            if len(vlo) == 2
            else np.asarray(vlo, dtype=float)
        )
        tg = np.asarray(target, dtype=float)
        tg = np.tile(tg, (N, 1)) if tg.ndim == 1 else tg
        if tg.shape != (N, 2):
            raise InvalidParameterError("target", tg.shape, f"one (y, xdot) pair or {N}")
        kb = o.stiffness if self.stiffness_update else (w.k, w.k)
        if self._preset is None:
            self._preset = WalkingPreset(self)
        res = self._preset.solve(self, vlo, tg, o.touchdown_angle, kb, o.cost_weights(),
                                 warm_start)  # fmt: skip
        self.build_time = max(self.build_time, res.timings["build_s"])
        self._last = res
        return res

    def replay(self, sol: OCPSolution, *, dense: bool = False) -> Run:
        """The solution's inputs on :meth:`slipoc.BSLIP.simulate` (exact, event-locating)."""
        v = sol.apex[0]
        ctl = [dict(u) for u in sol.inputs]
        return self.walker.simulate(self.N, v.y, v.dx, ctl, vlo_vertical_speed=v.dy, dense=dense)


__all__ = ["WalkingOCP", "WalkingOCPOptions"]
