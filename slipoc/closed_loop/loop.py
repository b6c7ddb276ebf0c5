"""One closed loop for every stride controller: :func:`run_closed_loop` on the exact model.

At the apex of stride i (running SLIP; the VLO of step i for the walking
SLIP) the loop (1) lets the disturbances push the true state, (2) gives the
controller what it measures (noise included) and the ground it knows, with the
targets of the next strides, (3) times its :class:`~.api.Decision`, and (4)
integrates the stride on the exact model (``plant.stride(..., "exact")``, the
stride :meth:`slipoc.SLIP.simulate` chains; ``plant.step(...)`` of
:class:`slipoc.BSLIP`, with the controller's stiffness update (Shahbazi 2017
(63)) at the virtual bottom when it has one) from the *true* state with the
decision's inputs, on the ground where the foot lands. A fall, a controller
that raises or gives unusable inputs ends the run with its status; the strides
finished before it, and every decision taken, are kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._common import ControlFailed, chain
from ..control.deadbeat import ControlRun
from ..errors import InvalidParameterError
from ..results import EventState
from ..validation import check_real
from .api import WALKING_INPUT_KEYS, Controller, Decision, Observation, check_inputs
from .disturbances import Disturbance, GroundHeights, TerrainPreview


@dataclass
class ClosedLoopRun(ControlRun):
    """A closed-loop run: the plant's :class:`~slipoc.Run` and the controller's decisions.

    A :class:`~slipoc.control.ControlRun` (``errors()``, ``steady_state_error()``)
    whose ``steps`` are the :class:`~.api.Decision`\\ s and ``method`` the
    controller's name. ``run.events`` are the true apexes the plant reached
    (world frame, before any push; the start first); ``decisions[i]`` was taken
    at apex i from ``observations[i]`` (the measured apex, the ground known) for
    the target ``targets[i]`` (the apex that ends stride i, ``(height [m], speed
    [m/s])``); ``true_starts[i]`` is the apex the plant started stride i from
    (after a push).
    """

    observations: list[Observation] = field(default_factory=list)
    true_starts: list[EventState] = field(default_factory=list)
    #: The plant's own result where it is one simulation (the actuated SLIP: its
    #: :class:`~slipoc.sim.actuated.ActuatedRunResult`, events and trajectory), else None.
    plant_result: Any = None

    @property
    def decisions(self) -> list[Decision]:
        return self.steps  # type: ignore[return-value]

    @property
    def fell(self) -> bool:
        """Whether the run ended before its last stride (a gait failure or a failed control)."""
        return not self.run.ok

    def decision_times(self) -> np.ndarray:
        """Wall time [s] of each decision (as the loop measured it)."""
        return np.array([d.time_s for d in self.decisions])

    def statuses(self) -> dict[str, int]:
        """How many decisions had each status."""
        out: dict[str, int] = {}
        for d in self.decisions:
            out[d.status] = out.get(d.status, 0) + 1
        return out


def _targets(targets: Any, n: int, walking: bool = False) -> list[tuple[float, ...]]:
    """``n`` targets: (height, speed) apexes, or (height, speed[, dy]) VLOs (dy 0 if omitted)."""
    what = "(height, speed[, vertical speed])" if walking else "(height, speed)"
    try:
        a = np.asarray(targets, dtype=float) if not isinstance(targets, str) else np.array([])
    except (TypeError, ValueError):
        a = np.array([])
    if a.ndim == 1 and (a.size == 2 or (walking and a.size == 3)):
        a = np.tile(a, (n, 1))
    widths = (2, 3) if walking else (2,)
    if a.ndim != 2 or a.shape[1] not in widths or a.shape[0] < n or not np.all(np.isfinite(a)):
        raise InvalidParameterError(
            "targets", targets, f"one {what} target or at least n = {n} of them, finite"
        )
    if walking and a.shape[1] == 2:
        a = np.hstack([a, np.zeros((a.shape[0], 1))])
    return [tuple(float(v) for v in row) for row in a[:n]]


def observe(
    i: int,
    apex: EventState,
    pushes: Sequence[Disturbance],
    sensors: Sequence[Disturbance],
    targets: Sequence[tuple[float, ...]],
    n: int,
    lookahead: int,
    observation: Callable[[EventState], Observation],
) -> tuple[EventState, Observation, np.ndarray]:
    """Stride ``i``'s disturbed apex: ``(true, observation, ahead)``.

    ``true`` is ``apex`` after every push of ``pushes`` (the state the plant starts the
    stride from), the controller sees ``observation(seen)``, ``seen`` the true apex
    through every measurement of ``sensors``, and ``ahead`` are the targets of strides
    ``i .. i + lookahead - 1`` (past the last of the ``n`` strides, its target repeated).
    """
    true = apex
    for d in pushes:
        true = d.push(i, true)
    seen = true
    for d in sensors:
        seen = d.measure(i, seen)
    ahead = np.array([targets[min(j, n - 1)] for j in range(i, i + lookahead)])
    return true, observation(seen), ahead


def timed_decision(
    controller: Controller, obs: Observation, ahead: np.ndarray
) -> tuple[Any, float]:
    """``controller.decide(obs, ahead)`` and its wall time [s]; a controller that raises
    ends the run (:class:`~slipoc._common.ControlFailed`, kept as a result)."""
    t0 = time.perf_counter()
    try:
        dec = controller.decide(obs, ahead)
    except Exception as exc:  # the controller's own failure ends the run, kept as a result
        raise ControlFailed(f"the controller raised {type(exc).__name__}: {exc}") from exc
    return dec, time.perf_counter() - t0


def run_closed_loop(
    plant: Any,
    controller: Controller,
    start: Sequence[float],
    targets: Any,
    n: int,
    *,
    disturbances: Sequence[Disturbance] = (),
    lookahead: int = 1,
    dense: bool = False,
    stiffness_reset: bool = True,
) -> ClosedLoopRun:
    """Run ``controller`` on the exact ``plant`` for ``n`` strides from ``start``.

    Parameters
    ----------
    plant : slipoc.SLIP, slipoc.BSLIP or slipoc.ActuatedSLIP
        The simulated model (integrated exactly); a :class:`ParameterMismatch`
        replaces it by its scaled copy. An ActuatedSLIP is integrated once over the
        whole run, the loop deciding at each apex through its apex hook
        (:func:`slipoc.closed_loop.actuated.run_actuated`); its decisions are
        :class:`~.api.ActuatedDecision` objects.
    controller : Controller
        Called at every apex or VLO (:meth:`Controller.decide`); :meth:`Controller.reset`
        first. With a BSLIP plant, its ``stiffness_update(virtual_bottom, k)`` (if it
        has one) gives the stiffness after the virtual bottom of each step [N/m].
    start : (height [m], speed [m/s]); walking (height, speed[, vertical speed]);
        actuated (height, speed[, leg angle [rad], default 0])
        The initial apex or VLO (t = 0, x = 0; world heights).
    targets : one target or a sequence of at least ``n`` of them
        The apex (VLO) that ends each stride (step), in the form of ``start``.
    disturbances : sequence of Disturbance
        Applied in order (pushes, then measurement); at most one :class:`TerrainPreview`
        (a SLIP lands where its leg tip meets the profile; a BSLIP's swing tip meets it
        as in :meth:`slipoc.BSLIP.simulate` with ``terrain=h``, each stance foot on the
        ground its fore foot landed on; an ActuatedSLIP refuses it: it runs on flat
        ground), or instead one :class:`GroundHeights` (a SLIP only: the ground under
        each touchdown, known in advance, as :meth:`slipoc.SLIP.simulate`'s
        ``terrain``). With an ActuatedSLIP, a :class:`MeasurementNoise` acts on both
        speeds at every plan of the controller (``Observation.sensor``, Chen 2020 s.IV-B).
    lookahead : int
        How many targets (and expected ground heights) ahead the controller is
        given (a receding horizon asks for its N); past the last, the last repeats.
    stiffness_reset : bool
        A BSLIP plant only: each step starts at the nominal stiffness (default); False
        carries the stiffness after a step's virtual bottom (Shahbazi 2017 (63)) over to
        the steps after it, both legs, as :meth:`slipoc.BSLIP.simulate` and
        :func:`slipoc.control.walking.walk` with ``stiffness_reset=False`` do.
    """
    from ..actuated_slip import ActuatedSLIP
    from ..bslip import BSLIP
    from ..slip import SLIP

    if not isinstance(plant, (SLIP, BSLIP, ActuatedSLIP)):
        raise InvalidParameterError(
            "plant",
            plant,
            "a slipoc.SLIP (running), a slipoc.BSLIP (walking) or a slipoc.ActuatedSLIP",
        )
    walking = isinstance(plant, BSLIP)
    actuated = isinstance(plant, ActuatedSLIP)
    if not (callable(getattr(controller, "decide", None)) and hasattr(controller, "reset")):
        raise InvalidParameterError("controller", controller, "a Controller (decide, reset)")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidParameterError("n", n, "an integer >= 1")
    if isinstance(lookahead, bool) or not isinstance(lookahead, (int, np.integer)) or lookahead < 1:
        raise InvalidParameterError("lookahead", lookahead, "an integer >= 1")
    if not isinstance(stiffness_reset, bool):
        raise InvalidParameterError("stiffness_reset", stiffness_reset, "True or False")
    if not stiffness_reset and not walking:
        raise InvalidParameterError(
            "stiffness_reset", stiffness_reset, "True unless the plant is a slipoc.BSLIP"
        )
    sizes = (2, 3) if walking or actuated else (2,)
    if isinstance(start, str) or not hasattr(start, "__len__") or len(start) not in sizes:
        raise InvalidParameterError(
            "start",
            start,
            "(VLO height [m], speed [m/s][, vertical speed [m/s]])"
            if walking
            else "(apex height [m], apex speed [m/s][, leg angle [rad]])"
            if actuated
            else "(apex height [m], apex speed [m/s])",
        )
    y0 = check_real("start height", start[0], 0.0, low_open=True)
    v0 = check_real("start speed", start[1], 0.0)
    third = "start leg angle" if actuated else "start vertical speed"
    dy0 = check_real(third, start[2]) if len(start) == 3 else 0.0
    tg = _targets(targets, n, walking)
    dist = list(disturbances)
    bad = [d for d in dist if not isinstance(d, Disturbance)]
    if bad:
        raise InvalidParameterError("disturbances", bad[0], "slipoc.closed_loop Disturbances")
    terrains = [d for d in dist if isinstance(d, (TerrainPreview, GroundHeights))]
    if len(terrains) > 1:
        raise InvalidParameterError(
            "disturbances", terrains, "at most one ground (TerrainPreview or GroundHeights)"
        )
    terrain = terrains[0] if terrains and isinstance(terrains[0], TerrainPreview) else None
    heights = terrains[0] if terrains and isinstance(terrains[0], GroundHeights) else None
    if heights is not None and (walking or actuated):
        raise InvalidParameterError(
            "disturbances", heights, "GroundHeights with a slipoc.SLIP plant only"
        )
    if heights is not None and len(heights.heights) < n:
        raise InvalidParameterError(
            "GroundHeights", f"<{len(heights.heights)} heights>", f"at least n = {n} heights"
        )
    # The walker's stance foot stands on the ground its fore foot landed on the step
    # before (BSLIP.simulate's terrain); the first on the terrain at the start, x = 0.
    grounds = [terrain.height(0.0) if walking and terrain is not None else 0.0]
    update = getattr(controller, "stiffness_update", None) if walking else None
    if update is not None and not callable(update):
        raise InvalidParameterError(
            "controller.stiffness_update", update, "a method (virtual bottom, k) -> k'"
        )
    for d in dist:
        d.reset()
        plant = d.plant(plant)
    controller.reset()
    name = str(getattr(controller, "name", type(controller).__name__))
    if actuated:
        from .actuated import run_actuated

        a_run, a_dec, a_obs, a_starts, res = run_actuated(
            plant, controller, (y0, v0, dy0), tg, n, dist, lookahead, dense
        )
        return ClosedLoopRun(a_run, a_dec, tg, name, a_obs, a_starts, res)  # type: ignore[arg-type]
    decisions: list[Decision] = []
    observations: list[Observation] = []
    starts: list[EventState] = []
    last: list[Any] = []
    walker_now = [plant]  # the walker of the next step (its k carried over, stiffness_reset)

    def advance(i: int, apex: EventState) -> tuple[Any, dict[str, Any], EventState | None]:
        def observation(seen: EventState) -> Observation:
            if heights is not None:
                return Observation(i, seen, heights.ahead(i, lookahead))
            if terrain is None:
                return Observation(i, seen, (0.0,) * lookahead)
            prev = last[-1] if last else None
            g = terrain.ground_ahead(seen, lookahead, plant, prev)
            return Observation(i, seen, g, terrain.known(seen.x))

        true, obs, ahead = observe(i, apex, dist, dist, tg, n, lookahead, observation)
        dec, elapsed = timed_decision(controller, obs, ahead)
        # A comparison the controller ran only to be measured (a cold solve) is not its cost.
        dec.time_s = elapsed - float(dec.info.get("comparison_s", 0.0))
        observations.append(obs)
        decisions.append(dec)
        starts.append(true)
        if walking:
            u_w = check_inputs(dec.inputs, i, WALKING_INPUT_KEYS)
            return _walking_step(walker_now[0], true, u_w)
        u = check_inputs(dec.inputs, i)
        face = False
        if terrain is None:
            hg = 0.0 if heights is None else heights.at(i)
        else:
            found, face = terrain.contact(true, u["touchdown_angle"], plant)
            if found is None:
                raise ControlFailed("the leg tip never reaches the terrain")
            hg = float(found)
        s = plant.stride(
            true.y,
            true.dx,
            u["touchdown_angle"],
            "exact",
            decompression_stiffness=u["decompression_stiffness"],
            ground_height=hg,
            dense=dense,
        )
        last.append(s)
        used = {
            "touchdown_angle": u["touchdown_angle"],
            "decompression_stiffness": s.inputs["decompression_stiffness"],
            "liftoff_length": s.inputs["liftoff_length"],
            "ground_height": hg,
        }
        if terrain is not None:
            used["face_contact"] = face
        return s, used, s.apex

    def _walking_step(
        walker: Any, true: EventState, u: dict[str, float]
    ) -> tuple[Any, dict[str, Any], EventState | None]:
        from ..results import StepResult
        from ..sim.walking_terrain import terrain_contact

        th = u["touchdown_angle"]
        hh, hf, why = grounds[-1], 0.0, ""
        if true.y - hh > walker.l0:  # as control.walking.walk: no leg reaches the ground
            s = StepResult(status="airborne", reason="the VLO is above the leg length")
        else:
            if terrain is not None:  # where the swing tip first meets the true terrain
                found, why = terrain_contact(
                    walker.m, walker.k, walker.l0, walker.b, walker.g, true.y, true.dx, th,
                    terrain.height, stance_ground=hh, vlo_vertical_speed=true.dy, x0=true.x,
                    collapse_length=walker.collapse_length, tolerances=walker.tolerances,
                )  # fmt: skip
                hf = math.nan if found is None else float(found)
            # (63)'s k is the stiffness the step starts with (each step starts at the nominal k).
            upd = None if update is None else (lambda vb, k=walker.k: update(vb, k))
            if math.isnan(hf):
                s = StepResult(status="no_touchdown", reason=why, touchdown_angle=th)
            else:
                s = walker.step(
                    true.y, true.dx, th, true.dy, stiffness_update=upd, dense=dense,
                    ground_height=hf, stance_ground_height=hh,
                )  # fmt: skip
        if s.ok and terrain is not None:
            grounds.append(s.y_fore)
        if s.ok and not stiffness_reset and s.stiffness_after_bottom != walker.k:
            walker_now[0] = walker.replace(k=s.stiffness_after_bottom)
        last.append(s)
        used = {
            "touchdown_angle": th,
            "stiffness": walker.k,
            "stiffness_after_bottom": s.stiffness_after_bottom,
        }
        if terrain is not None:
            used.update(stance_ground_height=hh, ground_height=hf)
        return s, used, s.vlo_next

    first = EventState(0.0, 0.0, y0, v0, dy0)
    label = "step" if walking else "stride"
    run = chain(n, first, advance, label=label, stop_on_failure=True)
    return ClosedLoopRun(run, decisions, tg, name, observations, starts)  # type: ignore[arg-type]


def summary(cl: ClosedLoopRun, settle: int = 0) -> dict:
    """Falls, tracking error and decision times of a run (the comparison's row).

    ``rms_error_y`` [m], ``rms_error_dx`` [m/s] over the completed strides after
    the first ``settle``; times in seconds (median, p99, max of the decisions).
    """
    e = cl.errors()[settle:]
    t = cl.decision_times()
    t = t[np.isfinite(t)]

    def q(p: float) -> float:
        return float(np.percentile(t, p)) if t.size else math.nan

    return {
        "status": cl.status,
        "fell": cl.fell,
        "completed": cl.run.n_completed,
        "rms_error_y": float(np.sqrt(np.mean(e[:, 0] ** 2))) if len(e) else math.nan,
        "rms_error_dx": float(np.sqrt(np.mean(e[:, 1] ** 2))) if len(e) else math.nan,
        "decision_median_s": q(50),
        "decision_p99_s": q(99),
        "decision_max_s": float(t.max()) if t.size else math.nan,
        "statuses": cl.statuses(),
    }


__all__ = ["ClosedLoopRun", "run_closed_loop", "summary"]
