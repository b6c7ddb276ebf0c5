"""The composable gait OCP from a problem file: ``[study] type = "gait_ocp"``.

The ``[study]`` table is :class:`~slipoc.ocp.gait.spec.GaitStudy` (the builder's
options, the strides, the start, the terrain, the stones and the catalog's
``[[study.cost]]`` / ``[[study.constraint]]`` tables selected by ``type``). The
study builds the :class:`~slipoc.ocp.gait.GaitOCP`, solves it (the stone
heuristic with ``stones = "auto"``), replays the planned inputs open loop on
the exact model (``SLIP.stride`` over the terrain, or ``BSLIP.simulate``) and
writes the one results.json schema: the planned apex (or VLO) sequence as
``apex`` / ``vlo``, the replay as ``extra.replay_apex`` with its deviation, and
per stride the planned and replayed footholds on the terrain.

Every check that needs the model (a stride index out of range, the leg force of
a map stride, stones without a ``steps`` terrain, a terrain under the walker)
runs when the file is loaded (:meth:`GaitOCPStudy.check_model` builds the OCP,
which takes a fraction of a second), so a bad file is a ``ProblemFileError``
naming the key path and its line, and nothing is written.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..figures.gait import actuated_figure, footholds_figure
from ..ocp.gait.actuated import actuator_work, takeoff_spring_energy
from ..ocp.gait.spec import GaitStudy, build
from ..options import OptionError, Refusals, documented
from ..results import EventState, Run
from . import StudyContext, StudyOutput, replayed_output, study

#: ``--small`` (CI, notebooks): at most this many integrator steps per exact phase,
#: and this many stone assignments tried with ``stones = "auto"``.
SMALL_STEPS, SMALL_CANDIDATES = 10, 2


@documented
@dataclass(frozen=True, kw_only=True)
class GaitOCPStudy(GaitStudy):
    """``[study] type = "gait_ocp"``: a GaitOCP of costs and constraints from the catalog
    (slipoc.ocp.gait, docs/gait-ocp.md), replayed on the exact model. The OCP's own
    settings are :class:`~slipoc.ocp.gait.GaitOCPOptions`' fields; the catalog's
    ``[[study.cost]]`` and ``[[study.constraint]]`` tables are listed below."""

    def check_model(self, model: Any) -> Refusals:
        """Build the OCP on the model: what only the model and the strides can refuse."""
        try:
            build(self, model.build())
        except OptionError as e:
            yield e.parts, e.bare


def _small(o: GaitOCPStudy) -> GaitOCPStudy:
    return replace(
        o,
        steps_per_phase=min(o.steps_per_phase, SMALL_STEPS),
        candidates=min(o.candidates, SMALL_CANDIDATES),
    )


def _replayed_feet(run: Any, leg: Any, walking: bool) -> list[float]:
    """World x [m] of each replayed foot (the fore foot of each walking step)."""
    out: list[float] = []
    for r, (_, x0) in zip(run.results, run.offsets, strict=False):
        if walking:
            th = run.inputs[len(out)]["touchdown_angle"]
            out.append(float(r.touchdown.x + x0 + leg.l0 * np.sin(th)))
        elif r.foot_x is not None and np.isfinite(r.foot_x):
            out.append(float(r.foot_x + x0))
    return out


def _footholds(sol: Any, run: Any, leg: Any, walking: bool) -> list[dict[str, Any]]:
    planned, ground = sol.sample("foot.x"), sol.sample("ground")
    replayed = _replayed_feet(run, leg, walking)
    rows = []
    for i in range(sol.ocp.N):
        row = {"stride": i, "planned_x": float(planned[i]), "planned_ground": float(ground[i])}
        if i < len(replayed):  # a replay that fell has no foot after its fall
            row.update(replayed_x=replayed[i], deviation=replayed[i] - float(planned[i]))
        if sol.stones is not None:
            row["stone"] = int(sol.stones[i])
        rows.append(row)
    return rows


@study("gait_ocp", ("slip", "bslip", "actuated"), GaitOCPStudy, resumable=False, animates=True)
def _run(ctx: StudyContext) -> StudyOutput:
    """composable gait OCP: catalog costs and constraints, terrain, stones (slipoc.ocp.gait)."""
    o: GaitOCPStudy = _small(ctx.options) if ctx.small else ctx.options
    leg = ctx.model
    if type(leg).__name__ == "ActuatedSLIP":
        return _actuated(ctx, o, build(o, leg))
    walking = type(leg).__name__ == "BSLIP"
    ocp = build(o, leg)
    sol = ocp.solve_footholds(o.candidates) if o.stones == "auto" else ocp.solve()
    run = sol.replay(dense=True)
    strides = list(o.strides) if isinstance(o.strides, tuple) else [o.transcription] * ocp.N
    feet = _footholds(sol, run, leg, walking)
    extra = {
        "footholds": feet,
        "stones": sol.stones,
        "most_violated": [{"constraint": n, "violation": v} for n, v in sol.most_violated(5)],
    }
    # target None: the costs are the catalog's, with no one target sequence.
    also = ("dy", "t", "x")
    out = replayed_output(
        ctx, sol, run, also, extra, dynamics="gait_ocp", target=None, walking=walking
    )
    out.solver.update(solver=o.solver, strides=strides)
    out.tables["footholds"] = feet
    obstacles = [(c.x, c.top) for c in o.constraint if type(c).__name__ == "Obstacle"]
    out.figures["footholds"] = footholds_figure(sol, out.extra["replay_apex"], feet, obstacles)
    stones = stone_intervals(o.terrain.segments, o.stone_margin) if sol.stones is not None else None
    out.animation = _movie(sol, run, feet, stones)
    return out


def stone_intervals(segments: Any, margin: float) -> list[tuple[float, float]]:
    """The allowed foot interval [m] on each stone ``(start, end, height)`` of ``segments``:
    ``margin`` inside its edges, for the stones wider than twice the margin."""
    return [(a + margin, b - margin) for a, b, _ in segments if b - a > 2 * margin]


def terrain_profile(terrain: Any, xs: list[float]) -> tuple[np.ndarray, np.ndarray] | None:
    """``(x, h)`` [m]: ``terrain`` (a slipoc.ocp.gait.terrain profile) sampled every 5 mm
    over the x range of ``xs`` and 1 m beyond; None for ground given per stride."""
    if terrain is None or terrain.by_stride:
        return None
    grid = np.arange(min(xs) - 1.0, max(xs) + 1.0, 5e-3)
    h = np.array(terrain.function()(grid.reshape(1, -1), *terrain.values.values())).ravel()
    return grid, h


def _movie(
    sol: Any, run: Any, feet: list[dict[str, Any]], stones: list | None = None
) -> dict[str, Any]:
    """What ``[output] animation`` draws: the replay, the planned apexes and feet, the
    terrain and the stones (:func:`slipoc.animation.animate`'s keywords)."""
    if not run.results:
        return {}
    xs = [e.x for e in run.events] + [f["planned_x"] for f in feet]
    return {
        "run": run,
        "planned": sol.apex,
        "feet": [(f["planned_x"], f["planned_ground"]) for f in feet],
        "footholds": stones,
        "terrain": terrain_profile(sol.ocp.terrain, xs),
    }


def _actuated_run(sol: Any, runs: list[Any]) -> Run:
    """The actuated replay (one simulator run per stride from its planned apex, slipoc.ocp.
    gait.actuated) as a :class:`~slipoc.results.Run` of world-frame apexes."""
    events, status, reason = [sol.apex[0]], "ok", ""
    for i, r in enumerate(runs):
        if not r.ok or not r.apexes:
            status, reason = r.status if not r.ok else "no_apex", f"stride {i}: {r.reason}"
            break
        a, t0 = r.apexes[-1], sol.apex[i].t  # each run starts at t = 0, x = its apex's x
        events.append(EventState(a.t + t0, a.x, a.y, a.dx, a.dy))
    return Run(status, reason, [], events, [], [(e.t, 0.0) for e in sol.apex[:-1]])


def _stance_rows(sol: Any, runs: list[Any], mu: float | None) -> list[dict[str, Any]]:
    """Per stride: the planned stance time, input peaks, actuator work [J] (positive, net) and
    the spring energy the massless leg takes away at take-off [J], and the replayed
    stance's ground reaction (its least vertical force and largest |F_x| / F_y, the friction
    the stride needs; with a cone, its least margin mu F_y - |F_x| [N])."""
    ocp, rows = sol.ocp, []
    for i, r in enumerate(runs):
        u = ocp.inputs[i]
        row = {
            "stride": i,
            "stance_time": float(sol.value(ocp.duration(i, "stance"))),
            "peak_leg_actuator": float(np.max(np.abs(sol.value(u.leg_actuator)))),
            "peak_hip_torque": float(np.max(np.abs(sol.value(u.hip_torque)))),
            "positive_work": float(sol.value(actuator_work(ocp, i))),
            "net_work": float(sol.value(actuator_work(ocp, i, positive=False))),
            "takeoff_spring_energy": float(sol.value(takeoff_spring_energy(ocp, i))),
        }
        tr = r.trajectory
        if tr is not None:
            stance = np.asarray(tr["phase"]) == "stance"
            fx, fy = np.asarray(tr["grf_x"])[stance], np.asarray(tr["grf_y"])[stance]
            # The take-off sample has F_y = 0 (Chen 2020 S_TO): the ratio is taken before it.
            inside = fy > 1e-6 * max(float(np.max(fy, initial=0.0)), 1.0)
            row["least_vertical_force"] = float(np.min(fy, initial=np.inf))
            row["friction_needed"] = float(np.max(np.abs(fx[inside]) / fy[inside], initial=0.0))
            if mu is not None:
                row["cone_margin"] = float(np.min(mu * fy - np.abs(fx), initial=np.inf))
        rows.append(row)
    return rows


def _actuated(ctx: StudyContext, o: GaitOCPStudy, ocp: Any) -> StudyOutput:
    """The actuated SLIP's gait OCP (Chen 2020): solved, each stride replayed on
    ``ActuatedSLIP.simulate`` from its planned apex under the planned held inputs."""
    sol = ocp.solve()
    runs = sol.replay(dense=True)
    run = _actuated_run(sol, runs)
    cones = [c.coefficient for c in o.constraint if c.type == "friction_cone"]
    stance = _stance_rows(sol, runs, min(cones) if cones else None)
    held = []  # the stance inputs, one row per hold interval
    for i in range(ocp.N):
        u, T = ocp.inputs[i], stance[i]["stance_time"]
        u1, u2 = np.atleast_1d(sol.value(u.leg_actuator)), np.atleast_1d(sol.value(u.hip_torque))
        held += [
            {"stride": i, "interval": j, "t_start": j * T / u1.size, "leg_actuator": float(a),
             "hip_torque": float(b)}
            for j, (a, b) in enumerate(zip(u1, u2, strict=True))
        ]  # fmt: skip
    inputs = [
        {"touchdown_angle": float(sol.value(ocp.inputs[i].touchdown_angle)),
         "stance_time": stance[i]["stance_time"]}
        for i in range(ocp.N)
    ]  # fmt: skip
    feet = [
        {"stride": i, "planned_x": float(px), "planned_ground": 0.0}
        | ({"replayed_x": r.foot_positions[0], "deviation": r.foot_positions[0] - float(px)}
           if r.foot_positions else {})
        for i, (px, r) in enumerate(zip(sol.sample("foot.x"), runs, strict=True))
    ]  # fmt: skip
    extra = {
        "footholds": feet,
        "stance": stance,
        "most_violated": [{"constraint": n, "violation": v} for n, v in sol.most_violated(5)],
    }
    out = replayed_output(ctx, sol, run, ("t", "x"), extra, dynamics="gait_ocp", target=None)
    # The simulator's runs, dense, as the study's run: trajectory.csv and the animation.
    run.results, out.inputs, out.results, out.run = runs[: len(run.events) - 1], inputs, runs, run
    out.figures["trajectory"] = actuated_figure(run, cones[0] if cones else None)
    out.solver.update(solver=o.solver, strides=["actuated"] * ocp.N)
    out.tables.update(footholds=feet, stance=stance, stance_inputs=held)
    out.figures["footholds"] = footholds_figure(sol, out.extra["replay_apex"], feet)
    out.animation = _movie(sol, run, feet)
    return out


__all__ = ["GaitOCPStudy", "stone_intervals", "terrain_profile"]
