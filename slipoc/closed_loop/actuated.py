"""The actuated SLIP (Chen 2020) in the closed loop: the flat-QP controller and its plant.

:class:`FlatQP` puts :class:`~slipoc.control.flat.FlatController` (Chen 2020 s.III-C)
behind the :class:`~.api.Controller` interface. At each apex it returns an
:class:`~.api.ActuatedDecision`: the swing-leg inputs of the coming flight (Chen 2020
(19): the leg angle ``theta_f`` the swing leg moves to and the speed ``w``; planned from
the measured apex at the first apex, at the last take-off afterwards, as the paper's
event-based scheme does) and the law the plant runs until the next apex, whose stance
part solves the stance QP (14) at touchdown and, in the receding mode, re-plans at its
rate. :func:`run_actuated` is :func:`~.loop.run_closed_loop`'s loop for this plant: the
plant is integrated once over the whole run, and the loop decides at each apex through
the simulator's apex hook (``ActuatedSLIP.simulate(on_apex=)``), so the ZOH samples and
the re-plan times are those of :meth:`FlatController.run` and the closed loop repeats
that run exactly (tests/test_closed_loop_actuated.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._common import ControlFailed
from ..actuated_slip import ActuatedSLIP, FlightState
from ..control.flat import FlatController, FlatControlOptions, FlatRun
from ..errors import InvalidParameterError
from ..models import actuated as M
from ..results import EventState, Run
from ..sim.actuated import ActuatedRunResult, ApexStop
from .api import ACTUATED_INPUT_KEYS, ActuatedDecision, Controller, Observation, check_inputs
from .disturbances import Disturbance, MeasurementNoise, TerrainPreview
from .loop import observe, timed_decision

__all__ = ["FlatQP", "ActuatedStride", "run_actuated"]


class FlatQP:
    """Chen 2020's flat-QP controller of an :class:`~slipoc.ActuatedSLIP` as a Controller.

    Parameters
    ----------
    controller : FlatController or ActuatedSLIP
        The controller (its leg is the model it plans on), or the leg to build one on
        with ``options``.
    options : FlatControlOptions, optional
        With a leg: the controller's options (its ``target_apex`` is the apex it
        steers to; its own ``noise`` must be 0: measurement noise is the loop's
        :class:`~.disturbances.MeasurementNoise`).

    Decision statuses: ``"ok"`` (the flight optimisation found its swing), ``"fallback"``
    (it failed at the last take-off: the previous swing target is kept), ``"failed"`` (it
    failed at the first apex: the leg is held). ``info``: ``plan`` (the flight plan's
    log record: ``theta_f``, ``T_F``, ``value``, ...), ``stance_plans`` (the stance QP
    plans of the stride that ended at this apex). The target of every stride must be the
    controller's ``target_apex`` (its QP is built around that take-off state).
    """

    name = "flat_qp"

    def __init__(self, controller: Any, options: FlatControlOptions | None = None) -> None:
        if isinstance(controller, ActuatedSLIP):
            controller = FlatController(controller, options)
        elif options is not None:
            raise InvalidParameterError(
                "options", options, "None with a FlatController (it has its own options)"
            )
        if not isinstance(controller, FlatController):
            raise InvalidParameterError(
                "controller", controller, "a slipoc.control.flat.FlatController or ActuatedSLIP"
            )
        if controller.o.noise > 0.0:
            raise InvalidParameterError(
                "controller.o.noise",
                controller.o.noise,
                "0 in a closed loop (measurement noise is a MeasurementNoise disturbance)",
            )
        self.controller = controller
        self._seen = 0  # the controller's plan log entries already reported

    def reset(self) -> None:
        self.controller.reset()
        self._seen = 0

    def flat_run(self, result: ActuatedRunResult) -> FlatRun:
        """The :class:`~slipoc.control.flat.FlatRun` (apexes, plan log, solver summary) of
        the last closed-loop run of this adapter, from its plant result
        (``ClosedLoopRun.plant_result``)."""
        return self.controller.summarise(result)

    def decide(self, state: Observation, target: np.ndarray) -> ActuatedDecision:
        ctl = self.controller
        goal = tuple(float(v) for v in np.asarray(target, dtype=float)[0][:2])
        if not np.allclose(goal, ctl.o.target_apex, rtol=0.0, atol=1e-12):
            raise InvalidParameterError(
                "target", goal, f"the controller's target_apex {tuple(ctl.o.target_apex)}"
            )
        ctl.sensor = state.sensor
        a = state.apex
        if state.stride == 0:  # Chen 2020: the first flight is planned from the initial state
            dx, dy = ctl.measure(a.dx, a.dy)
            th_s = float(M.theta_from_slipoc(a.extra["theta"]))
            ctl.flight.plan(a.t, np.array([a.x, dx, a.y, dy, th_s]), th_s)
            ctl.flight.decided = True  # the simulator's first flight update keeps this plan
        new = ctl.plans[self._seen :]
        self._seen = len(ctl.plans)
        flights = [r for r in ctl.plans if r["phase"] == "flight"]
        plan = flights[-1] if flights else {}
        ok = plan.get("status") == "ok"
        status = "ok" if ok else ("failed" if state.stride == 0 else "fallback")
        return ActuatedDecision(
            {
                "touchdown_angle": float(M.theta_to_slipoc(ctl.flight.theta_f)),
                "swing_speed": float(ctl.flight.w),
            },
            status,
            {"plan": plan, "stance_plans": [r for r in new if r["phase"] == "stance"]},
            "" if ok else f"the flight optimisation failed ({plan.get('status')})",
            law=ctl,
        )


@dataclass
class ActuatedStride:
    """One stride of an actuated closed-loop run (apex to apex, world frame).

    ``status`` is ``"ok"`` when it reached its apex (``apex``), else the plant's
    failure; ``touchdown`` and ``takeoff`` are the events of the stride (None if not
    reached).
    """

    status: str
    reason: str
    apex: EventState | None
    touchdown: EventState | None = None
    takeoff: EventState | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _strides(res: ActuatedRunResult, n: int) -> list[ActuatedStride]:
    """The run's events cut at its apexes: the completed strides and the one that failed."""
    out: list[ActuatedStride] = []
    td = to = None
    for e in res.events[1:]:
        if e.kind == "touchdown":
            td = e
        elif e.kind == "takeoff":
            to = e
        elif e.kind == "apex":
            out.append(ActuatedStride("ok", "", e, td, to))
            td = to = None
    if len(out) < n and res.status == "ok":  # stopped early without a failure (t_final)
        out.append(ActuatedStride("t_final", res.reason, None, td, to))
    elif len(out) < n:
        out.append(ActuatedStride(res.status, res.reason, None, td, to))
    return out[:n]


def run_actuated(
    plant: ActuatedSLIP,
    controller: Controller,
    start: Sequence[float],
    targets: list[tuple[float, ...]],
    n: int,
    dist: list[Disturbance],
    lookahead: int,
    dense: bool,
) -> tuple[Run, list[Any], list[Observation], list[EventState], ActuatedRunResult | None]:
    """The closed loop on an actuated plant (see :func:`~.loop.run_closed_loop`).

    ``start``: ``(height [m], speed [m/s][, leg angle [rad]])``, the initial apex.
    """
    if any(isinstance(d, TerrainPreview) for d in dist):
        raise InvalidParameterError(
            "disturbances", "TerrainPreview", "none with an ActuatedSLIP (it runs on flat ground)"
        )
    noises = [d for d in dist if isinstance(d, MeasurementNoise)]
    for d in noises:
        if d.height != 0.0:
            raise InvalidParameterError(
                "MeasurementNoise.height",
                d.height,
                "0 with an ActuatedSLIP (Chen 2020 s.IV-B: noise on the speeds only)",
            )
    others = [d for d in dist if not isinstance(d, MeasurementNoise)]
    theta0 = float(start[2]) if len(start) == 3 else 0.0

    def sensor(dx: float, dy: float) -> tuple[float, float]:
        for d in noises:
            dx, dy = d.speeds(dx, dy)
        return dx, dy

    decisions: list[Any] = []
    observations: list[Observation] = []
    starts: list[EventState] = []
    laws: list[Any] = []

    def decide(apex: EventState) -> EventState:
        i = len(decisions)
        # MeasurementNoise acts on the speeds at every plan (the sensor), not on the apex.
        true, obs, ahead = observe(
            i,
            apex,
            dist,
            others,
            targets,
            n,
            lookahead,
            lambda seen: Observation(i, seen, (0.0,) * lookahead, None, sensor if noises else None),
        )
        # ApexPush's contract, as the SLIP's stride refuses it: a push that leaves the speed
        # below 0 ends the run. An apex the plant itself reached backwards is not a push:
        # the controller decides on it as before (and its stance fails).
        if true.dx != apex.dx and not true.dx >= 0.0:
            raise ControlFailed(f"a push leaves the apex speed at {true.dx:g} m/s (below 0)")
        dec, elapsed = timed_decision(controller, obs, ahead)
        dec.time_s = elapsed
        observations.append(obs)
        decisions.append(dec)
        starts.append(true)
        law = getattr(dec, "law", None)
        if not isinstance(dec, ActuatedDecision) or not callable(getattr(law, "simulate", None)):
            raise ControlFailed(f"decision {i} is not an ActuatedDecision with a law")
        if laws and law is not laws[0]:
            raise ControlFailed(f"decision {i} changes the law (one law per run)")
        laws.append(law)
        check_inputs(dec.inputs, i, ACTUATED_INPUT_KEYS)
        return true

    extra = {"theta": theta0, "theta_s": float(M.theta_from_slipoc(theta0))}
    first = EventState(0.0, 0.0, float(start[0]), float(start[1]), 0.0, extra)
    try:
        true0 = decide(first)
    except (ControlFailed, InvalidParameterError) as exc:
        run = Run("control_failed", f"stride 0: {exc}", [], [first], [], [])
        run.error = exc
        return run, decisions, observations, starts, None

    def on_apex(event: Any) -> float:
        i = len(decisions)
        try:
            return decide(event).dx - float(event.dx)
        except (ControlFailed, InvalidParameterError) as exc:
            raise ApexStop(f"stride {i}: {exc}") from exc

    res = laws[0].simulate(
        plant,
        FlightState.apex(true0.y, true0.dx, theta0),
        n,
        dense=dense,
        on_apex=on_apex,
    )
    strides = _strides(res, n)
    events: list[EventState] = [first] + [s.apex for s in strides if s.apex is not None]
    status, reason = "ok", ""
    bad = [(i, s) for i, s in enumerate(strides) if not s.ok]
    if res.status == "control_failed" and isinstance(res.error, ApexStop):
        status, reason = "control_failed", str(res.error)
    elif bad:
        status, reason = bad[0][1].status, f"stride {bad[0][0]}: {bad[0][1].reason}"
    inputs = []
    for s in strides:
        td = s.touchdown
        th = float(td.extra["theta"]) if td is not None else math.nan
        inputs.append({"touchdown_angle": th, "ground_height": 0.0})
    offsets = [(e.t, e.x) for e in events[: len(strides)]]
    run = Run(status, reason, strides, events, inputs, offsets)  # type: ignore[arg-type]
    run.error = res.error
    return run, decisions, observations, starts, res
