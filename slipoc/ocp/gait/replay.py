"""Replay of a gait OCP's plan on the exact model, with the ground found where the foot lands.

Each stride starts from the previous *replayed* apex (open loop: the planned
inputs, not the planned states). The touchdown is the first time the leg tip
of the ballistic descent, ``(x + v t + l0 sin(theta), y - g t^2/2 - l0 cos(theta))``,
reaches the terrain, found by a scan of ``tip_y - h(tip_x)`` and bisection, so
a foot that misses its stone falls into the gap in the replay. The stride is
then the facade's exact stride (``leg.stride(..., "exact")``) over that ground.

A walker's plan (:func:`replay_walking`) replays on ``BSLIP.simulate`` with the
terrain as a callable ``h(x)``: each step's fore foot lands where the swing leg's tip
first reaches the terrain, the hind foot stays on the ground of the step before.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np
from scipy.optimize import brentq

from ...results import EventState, Run, StrideResult
from .terrain import Flat, StrideHeights, Terrain

if TYPE_CHECKING:
    from ...bslip import BSLIP
    from ...slip import SLIP
    from .solution import GaitSolution

_DT = 2e-3  # scan step of the contact search [s]


def _contact(
    terrain: Terrain, vals: dict[str, np.ndarray], apex: EventState, th: float, l0: float, g: float
) -> tuple[float | None, bool]:
    """``(ground height, face contact)`` of the first leg-tip contact after ``apex``."""
    f = terrain.function()
    args = [vals[k] for k in terrain.symbols]
    lowest = terrain.numeric(apex.x, vals) - 10.0 * l0
    t_end = math.sqrt(2 * max(apex.y - l0 * math.cos(th) - lowest, 1e-9) / g) + _DT
    ts = np.arange(0.0, t_end + _DT, _DT)
    tip_x = apex.x + apex.dx * ts + l0 * math.sin(th)
    tip_y = apex.y - 0.5 * g * ts**2 - l0 * math.cos(th)
    h = np.array(f.map(ts.size)(tip_x.reshape(1, -1), *args)).ravel()
    gap = tip_y - h
    below = np.flatnonzero(gap <= 0)
    if below.size == 0:
        return None, False
    j = int(below[0])
    if j == 0:
        return float(tip_y[0]), False

    def resid(t: float) -> float:
        return (apex.y - 0.5 * g * t**2 - l0 * math.cos(th)) - float(
            f(apex.x + apex.dx * t + l0 * math.sin(th), *args)
        )

    t = brentq(resid, ts[j - 1], ts[j], xtol=1e-14)
    y_tip = apex.y - 0.5 * g * t**2 - l0 * math.cos(th)
    x_tip = apex.x + apex.dx * t + l0 * math.sin(th)
    h_here = float(f(x_tip + 1e-9, *args))
    return y_tip, abs(h_here - y_tip) > 1e-7


def _terrain_values(sol: GaitSolution) -> dict[str, np.ndarray]:
    """The terrain's parameter values the solution was solved with."""
    pv = {b.name: sol.p[b.start : b.start + b.size] for b in sol.ocp.nlp.parameters}
    return {k[len("terrain.") :]: v for k, v in pv.items() if k.startswith("terrain.")}


def replay_walking(sol: GaitSolution, walker: BSLIP, dense: bool = False) -> Run:
    """A walker's planned inputs, open loop, on the exact simulator (``BSLIP.simulate``).

    Level ground at 0 runs the simulator as is; any other terrain is passed as
    ``h(x)`` (the terrain's Function at the solved parameters), and the run's
    events are shifted to the plan's world x (the start's x).
    """
    ocp, v = sol.ocp, sol.apex[0]
    ctl = [{k: u[k] for k in ("touchdown_angle", "stiffness_update")} for u in sol.inputs]
    t, vals = ocp.terrain, _terrain_values(sol)
    if isinstance(t, Flat) and float(vals["height"][0]) == 0.0:
        run = walker.simulate(ocp.N, v.y, v.dx, ctl, vlo_vertical_speed=v.dy, dense=dense)
    else:
        f, args = t.function(), [vals[k] for k in t.symbols]

        def height(x: float) -> float:  # the simulator's x is from the start VLO
            return float(f(x + v.x, *args))

        run = walker.simulate(
            ocp.N, v.y, v.dx, ctl, vlo_vertical_speed=v.dy, terrain=height, dense=dense
        )
    if v.x != 0.0:
        run.events = [e.shifted(0.0, v.x) for e in run.events]
        run.offsets = [(ot, ox + v.x) for ot, ox in run.offsets]
    return run


def replay(sol: GaitSolution, *, plant: SLIP | None = None, dense: bool = False) -> Run:
    """The solution's inputs on the exact model (``plant``, default the OCP's leg)."""
    ocp = sol.ocp
    leg = ocp.leg if plant is None else plant
    t = ocp.terrain
    vals = _terrain_values(sol)
    event = sol.apex[0]  # the start as solved (a decision with free_start)
    events, results, used, offsets = [event], [], [], []
    status, reason = "ok", ""
    for i, u in enumerate(sol.inputs):
        th = u["touchdown_angle"]
        face = False
        hg: float | None
        if isinstance(t, StrideHeights):
            hg = float(vals["h"][i])
        elif isinstance(t, Flat):
            hg = float(vals["height"][0])
        else:
            hg, face = _contact(t, vals, event, th, leg.l0, leg.g)
            if hg is None:
                status, reason = (
                    "no_touchdown",
                    f"stride {i}: the leg tip never reaches the terrain",
                )
                break
        s = leg.stride(
            event.y,
            event.dx,
            th,
            "exact",
            decompression_stiffness=u["decompression_stiffness"],
            liftoff_length=u["liftoff_length"] if ocp.options.free_liftoff_length else None,
            ground_height=hg,
            dense=dense,
        )
        results.append(s)
        used.append({**u, "ground_height": hg, "face_contact": face})
        offsets.append((event.t, event.x))
        if not s.ok or s.apex is None:  # an ok stride has its apex (results.checked)
            status, reason = s.status, f"stride {i}: {s.reason}"
            break
        event = s.apex.shifted(event.t, event.x)
        events.append(event)
    return Run(status, reason, results, events, used, offsets)


def foot_positions(run: Run) -> np.ndarray:
    """World x [m] of each replayed stride's foot."""
    strides = cast("list[StrideResult]", run.results)  # a replay runs the running SLIP
    return np.array(
        [
            r.foot_x + off[1]
            for r, off in zip(strides, run.offsets, strict=True)
            if r.foot_x is not None
        ]
    )


__all__ = ["replay", "replay_walking", "foot_positions"]
