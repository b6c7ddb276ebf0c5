"""Closed-loop studies for ``slipoc solve``: receding horizon against deadbeat on the exact model.

``[study] type = "receding_horizon"``: :class:`~slipoc.closed_loop.RecedingHorizon`
(an N-stride map OCP re-solved at every apex, warm-started) and the deadbeat
controller on the same map (Ankarali 2010 s.5.2), each run by
:func:`~slipoc.closed_loop.run_closed_loop` on the exact model under the same
disturbances: a push at an apex, a plan/plant parameter mismatch, seeded
measurement noise (``runs`` seeds) and a terrain known only ``preview`` metres
ahead of each apex. Reported per controller: falls, RMS
tracking error, decision times (median, p99) and, for the receding horizon,
the warm re-solve's p99 against a cold solve of the same problems in the same
run (docs/closed-loop.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..closed_loop import (
    ApexPush,
    ClosedLoopRun,
    Controller,
    Deadbeat,
    Disturbance,
    MeasurementNoise,
    ParameterMismatch,
    RecedingHorizon,
    RecedingHorizonOptions,
    TerrainPreview,
    run_closed_loop,
    summary,
)
from ..control.deadbeat import DeadbeatOptions
from ..figures.closed_loop import closed_loop_figure
from ..models.inputs import ApexStart
from ..ocp.gait.spec import GaitStudy
from ..options import (
    Count,
    Flag,
    Number,
    Refusals,
    Schema,
    Table,
    Text,
    documented,
    field_of,
    param,
)
from ..results import EventState
from . import StudyContext, StudyOutput, study
from .flat import FlatNoiseOptions
from .running import ApexTarget

_POS = Number(0.0, low_open=True)
_FACTOR = Number(0.0, low_open=True)


@documented
@dataclass(frozen=True, kw_only=True)
class Disturbances(Schema):
    """``[study.disturbances]``: what acts on both controllers' runs alike (all off by default)."""

    push_stride: int = param(
        "The apex where the push acts (1 = the first apex after the start).", Count(10000), 1
    )
    push_speed: float = param("Horizontal velocity change of the push.", Number(), 0.0, unit="m/s")
    noise_height: float = param(
        "Measurement noise bound on the apex height.", Number(0.0), 0.0, unit="m"
    )
    noise_speed: float = param(
        "Measurement noise bound on the apex speed.", Number(0.0), 0.0, unit="m/s"
    )
    noise_distribution: str = param(
        '"uniform" (in [-a, a], Chen 2020 Fig. 7) or "normal" (standard deviation a).',
        Text(MeasurementNoise.DISTRIBUTIONS),
        "uniform",
    )
    seed: int = field_of(FlatNoiseOptions, "seed")  # run r uses seed + r
    plant_m: float = param("Plant mass over the planned one.", _FACTOR, 1.0)
    plant_k: float = param("Plant stiffness over the planned one.", _FACTOR, 1.0)
    plant_b: float = param("Plant damping over the planned one.", Number(0.0), 1.0)
    terrain: Any = field_of(GaitStudy, "terrain")  # declared once, as the gait OCP's
    preview: float = param(
        "How far ahead of its apex a controller knows the terrain (TerrainPreview).",
        Number(0.0),
        2.0,
        unit="m",
    )

    def build(self, seed: int) -> list[Disturbance]:
        """The disturbances of the run with noise ``seed``."""
        out: list = []
        if self.terrain is not None:
            out.append(TerrainPreview(self.terrain.make(), self.preview))
        if self.push_speed != 0.0:
            out.append(ApexPush({self.push_stride: self.push_speed}))
        if (self.plant_m, self.plant_k, self.plant_b) != (1.0, 1.0, 1.0):
            out.append(ParameterMismatch(m=self.plant_m, k=self.plant_k, b=self.plant_b))
        if self.noise_height > 0 or self.noise_speed > 0:
            out.append(
                MeasurementNoise(
                    height=self.noise_height,
                    speed=self.noise_speed,
                    distribution=self.noise_distribution,
                    seed=seed,
                )
            )
        return out


@documented
@dataclass(frozen=True, kw_only=True)
class RecedingHorizonStudy(RecedingHorizonOptions, ApexStart):
    """``[study] type = "receding_horizon"``: an N-stride map OCP re-solved at every apex on the
    exact model, against deadbeat control on the same map and the same disturbed runs. The
    controller's settings are :class:`~slipoc.closed_loop.RecedingHorizonOptions`' fields."""

    n_strides: int = param("Strides per run.", Count(10000))
    target: ApexTarget = param("The target apex (constant or one per stride).", Table(ApexTarget))
    runs: int = param("Runs (noise seeds seed, seed + 1, ...).", Count(1000), 1)
    settle: int = param(
        "Strides left out of the tracking error (the transient).", Number(0, 10000, integer=True), 0
    )
    deadbeat: bool = param("Run the deadbeat controller on the same runs.", Flag(), True)
    disturbances: Disturbances = param(
        "Push, mismatch, noise and terrain of every run.", Table(Disturbances), Disturbances()
    )

    def check_model(self, model: Any) -> Refusals:
        for parts, message in self.target.check_count(self.n_strides):
            yield ("target", *parts), message
        for parts, message in self.bounds.check_model(model):
            yield ("bounds", *parts), message
        if self.settle >= self.n_strides:
            yield ("settle",), f"must be below n_strides = {self.n_strides}"
        terrain = self.disturbances.terrain
        if self.footholds and (terrain is None or terrain.type != "steps"):
            yield ("footholds",), 'needs disturbances.terrain of type "steps" (the stones)'


def _stats(values: Any) -> dict[str, float | None]:
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if not a.size:
        return {"median_s": None, "p99_s": None, "max_s": None}
    return {
        "median_s": float(np.median(a)),
        "p99_s": float(np.percentile(a, 99)),
        "max_s": float(a.max()),
    }


def _row(name: str, run: int, cl: ClosedLoopRun, settle: int) -> dict[str, Any]:
    s = summary(cl, settle)
    return {
        "controller": name,
        "run": run,
        "status": s["status"],
        "fell": s["fell"],
        "completed": s["completed"],
        "rms_error_y": s["rms_error_y"],
        "rms_error_dx": s["rms_error_dx"],
        "decisions_not_ok": sum(v for k, v in s["statuses"].items() if k != "ok"),
    }


def _movie(o: RecedingHorizonStudy, cl: ClosedLoopRun) -> dict[str, Any]:
    """What ``[output] animation`` draws: the receding horizon's first run on the exact
    model (dense), with the apex each decision planned for its stride (its height and
    speed, drawn at the replayed apex's x) and the true terrain."""
    from .gait import stone_intervals, terrain_profile

    run = cl.run
    if not run.results:
        return {}
    planned = [run.events[0]]
    for d, e in zip(cl.decisions, run.events[1:], strict=False):
        if d.ok and d.info.get("plan_apex"):
            y, dx = d.info["plan_apex"][0]
            planned.append(EventState(e.t, e.x, float(y), float(dx), 0.0))
    terrain = o.disturbances.terrain
    xs = [e.x for e in run.events]
    stones = stone_intervals(terrain.segments, o.stone_margin) if o.footholds else None
    return {
        "run": run,
        "planned": planned if len(planned) > 1 else None,
        "terrain": None if terrain is None else terrain_profile(terrain.make(), xs),
        "footholds": stones or None,
    }


@study("receding_horizon", ("slip",), RecedingHorizonStudy, resumable=False, animates=True)
def run_receding_horizon(ctx: StudyContext) -> StudyOutput:
    """receding-horizon control (N-stride map OCP at every apex) vs deadbeat on the exact
    model.

    Both on the same disturbed runs of the exact model.
    """
    o, leg = ctx.options, ctx.model
    n = min(o.n_strides, 6) if ctx.small else o.n_strides
    runs = 1 if ctx.small else o.runs
    settle = min(o.settle, n - 1)
    targets = o.target.sequence(n)
    terrain = o.disturbances.terrain
    stones = terrain.make() if o.footholds else None  # known within the same preview
    rh = RecedingHorizon(leg, o, stones=stones, preview=o.disturbances.preview)
    controllers: list[tuple[str, Controller, int]] = [("receding_horizon", rh, o.horizon)]
    if o.deadbeat:
        db = Deadbeat(leg, o.map, DeadbeatOptions(bounds=o.bounds))
        controllers.append(("deadbeat", db, 1))
    rows: list[dict[str, Any]] = []
    decisions: list[dict[str, Any]] = []
    first: dict[str, ClosedLoopRun] = {}
    times: dict[str, list] = {name: [] for name, _, _ in controllers}
    warm, cold, cold_start = [], [], []
    for r in range(runs):
        dist = o.disturbances.build(o.disturbances.seed + r)
        for name, ctl, look in controllers:
            cl = run_closed_loop(
                leg,
                ctl,
                (o.apex_height, o.apex_speed),
                targets,
                n,
                disturbances=dist,
                lookahead=look,
                dense=(r == 0 and name == "receding_horizon"),
            )
            first.setdefault(name, cl)
            rows.append(_row(name, r, cl, settle))
            times[name] += list(cl.decision_times())
            for i, d in enumerate(cl.decisions):
                decisions.append(
                    {
                        "controller": name,
                        "run": r,
                        "stride": i,
                        "status": d.status,
                        "reason": d.reason,
                        "inputs": d.inputs,
                        "time_s": d.time_s,
                    }
                )
                if name == "receding_horizon":
                    if d.info.get("warm"):
                        warm.append(d.info["solve_s"])
                    if "cold_s" in d.info:
                        cold.append(d.info["cold_solve_s"])
                        cold_start.append(d.info["cold_s"])
    comparison = {}
    for name, _, _ in controllers:
        mine = [x for x in rows if x["controller"] == name]
        comparison[name] = {
            "falls": sum(x["fell"] for x in mine),
            "runs": len(mine),
            "rms_error_y_mean": float(np.nanmean([x["rms_error_y"] for x in mine])),
            "rms_error_dx_mean": float(np.nanmean([x["rms_error_dx"] for x in mine])),
            "decision_time_s": _stats(times[name]),
        }
    comparison["receding_horizon"]["warm_solve_s"] = _stats(warm)
    if o.compare_cold:
        comparison["receding_horizon"]["cold_solve_s"] = _stats(cold)
        comparison["receding_horizon"]["cold_start_s"] = _stats(cold_start)  # guess + solve
        p_w, p_c = _stats(warm)["p99_s"], _stats(cold)["p99_s"]
        comparison["receding_horizon"]["timing_ratio_cold_over_warm_p99"] = (
            None if not (p_w and p_c) else p_c / p_w
        )
    main = first["receding_horizon"]
    figs = {"closed_loop": closed_loop_figure(first, targets)}
    solver = {
        "controller": "receding_horizon",
        "horizon": o.horizon,
        "map": o.map,
        "solver": "sqpmethod + qrqp, Gauss-Newton Hessian (parametric Function)",
        "decision_statuses": main.statuses(),
    }
    out = StudyOutput(
        main.status,
        main.run.reason,
        "apex",
        main.run.events,
        main.run.inputs,
        [{"y": a, "dx": b} for a, b in targets],
        main.run.results,
        solver,
        {"runs": rows},
        figs,
        {"comparison": comparison, "decisions": decisions},
    )
    if stones is not None:  # where each replayed foot landed, on which true stone
        out.extra["footholds"] = {n: _on_stones(cl, stones) for n, cl in first.items()}
        for name, _, _ in controllers:
            feet = out.extra["footholds"][name]
            comparison[name]["feet_off_stones"] = sum(f["stone"] is None for f in feet)
    out.animation = _movie(o, main)
    return out


def _on_stones(cl: ClosedLoopRun, stones: Any) -> list[dict[str, Any]]:
    """Per replayed stride: the foot's world x [m], the ground it met [m] and the stone it
    is on (None: in a gap, or on a stone's face)."""
    v = stones.values
    rows = []
    results: list[Any] = list(cl.run.results)  # the running SLIP's StrideResults
    for i, (r, (_, x0)) in enumerate(zip(results, cl.run.offsets, strict=False)):
        if r.foot_x is None or not math.isfinite(r.foot_x):
            break
        x = float(r.foot_x + x0)
        on = [k for k in range(v["h"].size) if v["start"][k] <= x <= v["end"][k]]
        hit = on and abs(float(r.foot_y) - float(v["h"][on[0]])) < 1e-9
        rows.append({"stride": i, "foot_x": x, "ground": float(r.foot_y),
                     "stone": on[0] if hit else None})  # fmt: skip
    return rows
