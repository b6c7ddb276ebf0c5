"""The linearised deadbeat baseline of Chen 2020 s.IV-A (its ref. 19, Wensing & Orin 2013).

A once-per-stride controller on a variable-stiffness (lossless) SLIP:

1. the periodic gait through the target apex ``x* = (y*, v*)``: the maps
   issue's fixed-point finder on the exact model
   (:meth:`slipoc.SLIP.periodic_gait`, ``method="exact"``), which solves for
   the touchdown angle ``theta*`` (the stiffness is the nominal k);
2. the exact apex return map linearised there in the state and the inputs
   ``u = (theta_td, k_d)`` (central finite differences of the exact stride, kept
   for the recorded results; the exact Jacobian is :func:`slipoc.analysis.exact_jacobian`):
   ``x_{i+1} - x* ~ A (x_i - x*) + B (u_i - u*)``;
3. at each apex the inputs that null the linearised next-apex error,
   ``u_i = u* - B^{-1} A (x_i - x*)``; no actuation limits (Chen 2020).

"Variable stiffness": the leg has the nominal stiffness k in compression
and ``k_d`` from the bottom on (slipoc's ``decompression_stiffness``). A
stiffness held over the whole stance conserves the energy of the lossless
leg, so it could not correct an energy error: B would be singular along the
energy level. Switching at the bottom adds ``(k_d - k)(l0 - r_b)^2 / 2`` and
makes B invertible. Where the linear law asks for ``k_d <= 0`` the stride
cannot be run and the run fails (a result, not an exception).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import SolveError
from ..periodic import periodic_inputs
from ..validation import check_bounded

__all__ = ["LinearizedDeadbeat", "DeadbeatRun"]


@dataclass
class DeadbeatRun:
    """``status`` ("ok" or the failing stride's status), ``apex`` dicts ``t, x, y, dx, dy``
    (the initial one first), ``inputs`` per stride (touchdown angle [rad], k_d [N/m])."""

    status: str
    reason: str
    apex: list[dict[str, float]]
    inputs: list[dict[str, float]]

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class LinearizedDeadbeat:
    """Deadbeat apex control from the linearised exact return map.

    Parameters
    ----------
    m, k, l0 : float
        Mass [kg], nominal stiffness [N/m], rest length [m].
    target : (float, float)
        Desired apex (height [m], speed [m/s]).
    g : float

    Examples
    --------
    >>> ctl = LinearizedDeadbeat(80.0, 11000.0, 1.0, (1.02, 4.5))
    >>> run = ctl.run((1.04, 4.45), n_strides=3)
    >>> run.status, round(run.apex[-1]["y"], 3), round(run.apex[-1]["dx"], 3)
    ('ok', 1.02, 4.5)
    """

    def __init__(
        self,
        m: float,
        k: float,
        l0: float,
        target: tuple[float, float] = (1.02, 4.5),
        g: float = 9.81,
    ) -> None:
        from ..slip import SLIP

        self.leg = SLIP(m, k, l0, 0.0, g)
        self.x_star = np.asarray(target, float)
        # The gait and its Jacobians as SLIP.periodic_gait(*target, "exact") finds them (its
        # defaults: the neutral angle, k_d = k, the angle solved for, the exact sensitivities
        # of the stride: docs/analysis.md, "Exact return-map Jacobians").
        ya = check_bounded("apex_height", target[0], 0.0, low_open=True)
        va = check_bounded("apex_speed", target[1], 0.0)
        gait = periodic_inputs(
            self.leg,
            ya,
            va,
            "exact",
            self.leg.neutral_angle(ya, va),
            k,
            ("touchdown_angle",),
        )
        if not gait.ok:
            raise SolveError(f"no periodic gait through the target apex: {gait.reason}")
        self.gait = gait
        self.u_star = np.array(
            [gait.inputs["touchdown_angle"], gait.inputs["decompression_stiffness"]]
        )
        self.A, self.B = np.asarray(gait.A, float), np.asarray(gait.B, float)
        # u = u* + K (x - x*) with K = -B^{-1} A nulls the linearised next-apex error.
        self.K = -np.linalg.solve(self.B, self.A)

    def inputs(self, apex_height: float, apex_speed: float) -> dict[str, float]:
        """The touchdown angle [rad] and decompression stiffness [N/m] for this apex."""
        u = self.u_star + self.K @ (np.array([apex_height, apex_speed]) - self.x_star)
        return {"touchdown_angle": float(u[0]), "decompression_stiffness": float(u[1])}

    def predicted_error(
        self, apex: Sequence[float] | np.ndarray, u: Mapping[str, float]
    ) -> np.ndarray:
        """The linearised next-apex error ``A (x - x*) + B (u - u*)`` (zero for :meth:`inputs`)."""
        dx = np.asarray(apex, float) - self.x_star
        du = np.array([u["touchdown_angle"], u["decompression_stiffness"]]) - self.u_star
        return self.A @ dx + self.B @ du

    def run(
        self,
        initial_apex: Sequence[float],
        n_strides: int = 8,
        *,
        planning_apex: tuple[float, float] | None = None,
    ) -> DeadbeatRun:
        """Strides from ``initial_apex = (height, speed)``.

        ``planning_apex``: the apex the controller sees at the first stride
        (Chen 2020 Fig. 4b: the disturbance strikes just after the apex, so the
        controller acts on the undisturbed apex while the flight continues
        from the disturbed one). Later strides use the true apexes.
        """
        y, v = map(float, initial_apex)
        t = x = 0.0
        apex = [{"t": 0.0, "x": 0.0, "y": y, "dx": v, "dy": 0.0}]
        inputs: list[dict[str, float]] = []
        for i in range(n_strides):
            seen = planning_apex if (i == 0 and planning_apex is not None) else (y, v)
            u = self.inputs(*seen)
            inputs.append(u)
            th, kd = u["touchdown_angle"], u["decompression_stiffness"]
            if not (kd > 0 and math.isfinite(kd) and abs(th) < math.pi / 2):
                return DeadbeatRun(
                    "input_out_of_range",
                    f"stride {i}: the linear law asks for theta {th:.3g} rad, k_d {kd:.4g} N/m",
                    apex,
                    inputs,
                )
            s = self.leg.stride(y, v, th, decompression_stiffness=kd)
            if not s.ok or s.apex is None:  # an ok stride has its apex (results.checked)
                return DeadbeatRun(s.status, f"stride {i}: {s.reason}", apex, inputs)
            t, x = t + s.apex.t, x + s.apex.x
            y, v = s.apex.y, s.apex.dx
            apex.append({"t": t, "x": x, "y": y, "dx": v, "dy": 0.0})
        return DeadbeatRun("ok", "", apex, inputs)
