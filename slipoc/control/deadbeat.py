"""Deadbeat apex control of the running SLIP by inverting an apex return map.

At every apex ``x = (y, v)`` (height [m], forward speed [m/s]) the controller
chooses the inputs ``u = (theta_td, k_d)`` (touchdown angle [rad] and the
decompression stiffness [N/m] switched in at maximum compression) so that the
*model's* next apex equals the target ``x* = (y*, v*)``::

    find u in [u_lo, u_hi]  with  F(x, u, h_g) = x*            (deadbeat)

``F`` is an apex return map: ``"geyer"`` (Geyer et al. 2005, damping
ignored), ``"damped"`` (Ankarali 2010), ``"improved"`` (slipoc's refinement) or
``"exact"`` (the integrated model, for reference). This is the controller of
Ankarali 2010 s.5.2 (after Saranli's thesis, Ankarali 2010 ref. 9).

Energy input (a choice Ankarali 2010 leaves open, see docs/control.md): the leg
stiffness switches from ``k`` to ``k_d`` at the bottom, which adds
``(k_d - k)(l0 - r_b)^2 / 2`` to the spring energy; a damped leg needs
``k_d > k`` to keep its speed. The touchdown angle splits the energy between
height and speed.

The decision at each apex is :class:`~slipoc.ocp.apex_inverse.ApexInverse`
(projected Newton on the map with its Jacobian; the running OCP's cold start
uses the same inversion); this module runs it in closed loop on the exact model.
On ``"exact"`` the controller's Jacobian ``B = d next / d u`` is the exact one
through the events (:func:`slipoc.analysis.returnmap.exact_jacobian`, one
recorded stride per evaluation) instead of the inversion's central differences
(``fd_step``, which stay :class:`ApexInverse`'s).
When the target cannot be reached within the bounds the controller applies the
bounded input with the smallest residual and says so (``status = "saturated"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .._common import Run
from ..analysis.returnmap import exact_jacobian
from ..errors import InvalidParameterError
from ..ocp.apex_inverse import METHODS, STEP_STATUSES, ApexInverse, DeadbeatOptions, DeadbeatStep
from ..results import EventState

FloatArray = npt.NDArray[np.float64]

if TYPE_CHECKING:
    from ..slip import SLIP


@dataclass
class ControlRun:
    """A controlled run: the plant's strides and the controller's decisions.

    ``run`` is the :class:`~slipoc._common.Run` of the plant (its ``events`` the
    apex sequence, world frame); ``steps`` the :class:`DeadbeatStep` per stride;
    ``targets`` the target ``(y*, v*)`` per stride. ``status`` is the plant's
    (a gait failure) or ``"ok"``; controller saturation is per step.
    """

    run: Run
    steps: list[DeadbeatStep]
    targets: list[tuple[float, float]]
    method: str

    @property
    def status(self) -> str:
        return self.run.status

    @property
    def ok(self) -> bool:
        return self.run.ok

    def errors(self) -> np.ndarray:
        """``(n, 2)`` array of ``apex[i+1] - target[i]`` (height, speed), completed strides."""
        ev = self.run.events[1:]
        return np.array(
            [[e.y - t[0], e.dx - t[1]] for e, t in zip(ev, self.targets, strict=False)]
        ).reshape(-1, 2)

    def steady_state_error(self, last: int) -> tuple[float, float]:
        """Mean ``|error|`` (height [m], speed [m/s]) over the ``last`` completed strides."""
        e = self.errors()
        if len(e) < last:
            return math.nan, math.nan
        m = np.mean(np.abs(e[-last:]), axis=0)
        return float(m[0]), float(m[1])


class DeadbeatController(ApexInverse):
    """Deadbeat apex controller on an apex return map (Ankarali 2010 s.5.2).

    Its parameters and its decision at one apex (:meth:`step`) are
    :class:`~slipoc.ocp.apex_inverse.ApexInverse`'s; :meth:`run` closes the loop
    on the exact model.

    Examples
    --------
    >>> import slipoc
    >>> from slipoc.control import DeadbeatController
    >>> leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0 ** 0.5)
    >>> c = DeadbeatController(leg, "damped")
    >>> s = c.step((1.6, 3.0), target=(1.7, 3.5))
    >>> s.status, abs(s.predicted[0] - 1.7) < 1e-9
    ('ok', True)
    >>> r = c.run(6, 1.6, 3.0, target=(1.7, 3.5))      # on the exact model
    >>> r.ok, [e < 0.01 for e in r.steady_state_error(3)]   # the map's error remains
    (True, [True, True])
    """

    def predict(
        self, apex: npt.ArrayLike, u: npt.ArrayLike, ground_height: float = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        """``(next apex (y, v), B = d next / d u)``; NaN where the stride fails. On
        ``"exact"`` ``B`` is the exact Jacobian through the events (one stride)."""
        if self.method != "exact":
            return super().predict(apex, u, ground_height)
        x = np.asarray(apex, dtype=float)
        u = np.asarray(u, dtype=float)
        sj = exact_jacobian(
            self.leg,
            x[0],
            x[1],
            u[0],
            decompression_stiffness=u[1],
            ground_height=ground_height,
        )
        s = sj.result
        if not s.ok or s.apex is None:  # (an ok stride has its apex)
            return np.full(2, np.nan), np.full((2, 2), np.nan)
        rows = ("apex_height", "apex_speed")
        B = sj.block(rows, ("touchdown_angle", "decompression_stiffness"))
        return np.array([s.apex.y, s.apex.dx]), B

    # -- closed loop ----------------------------------------------------------------------
    def run(
        self,
        n_strides: int,
        apex_height: float,
        apex_speed: float,
        target: npt.ArrayLike,
        *,
        terrain: Sequence[float] | None = None,
        plant: SLIP | None = None,
        dense: bool = False,
    ) -> ControlRun:
        """Run the controller in closed loop for ``n_strides`` strides.

        Parameters
        ----------
        target : (y*, v*) or sequence of them
            The target apex, constant or one per stride (the i-th is the target
            of the apex that ends stride i).
        terrain : sequence of float, optional
            Ground height at each touchdown [m]; the controller knows it.
        plant : slipoc.SLIP, optional
            The simulated model (default ``self.leg``), always integrated exactly.
        """
        plant = self.leg if plant is None else plant
        tg = np.asarray(target, dtype=float)
        targets = [tuple(tg)] * n_strides if tg.ndim == 1 else [tuple(t) for t in tg]
        if len(targets) < n_strides:
            raise InvalidParameterError(
                "target",
                f"<{len(targets)} targets>",
                f"one target or at least n_strides = {n_strides}",
            )
        steps: list[DeadbeatStep] = []
        self.reset()

        def control(i: int, apex: EventState) -> dict[str, float]:
            hg = 0.0 if terrain is None else float(terrain[i])
            s = self.step(apex, targets[i], hg)
            steps.append(s)
            return s.inputs

        run = plant.simulate(
            n_strides,
            apex_height,
            apex_speed,
            control,
            terrain=terrain,
            method="exact",
            dense=dense,
        )
        return ControlRun(run, steps, targets[:n_strides], self.method)


__all__ = [
    "DeadbeatController",
    "DeadbeatOptions",
    "DeadbeatStep",
    "ControlRun",
    "METHODS",
    "STEP_STATUSES",
]
