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
from matplotlib.figure import Figure

from ..ocp.gait.spec import GaitStudy, build
from ..options import OptionError, Refusals, documented
from . import StudyContext, StudyOutput, StudyType, register, replayed_output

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


def _figure(
    o: GaitOCPStudy, sol: Any, replayed: list[dict[str, Any]], feet: list[dict[str, Any]]
) -> Figure:
    """Planned and replayed apexes over the terrain, the footholds and the obstacles."""
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    xs = [e.x for e in sol.apex] + [r["x"] for r in replayed] + [f["planned_x"] for f in feet]
    grid = np.linspace(min(xs) - 0.3, max(xs) + 0.3, 800)
    t = sol.ocp.terrain
    if not t.by_stride:
        h = np.array(t.function()(grid.reshape(1, -1), *t.values.values())).ravel()
        ax.fill_between(grid, h, min(h.min(), 0.0) - 0.2, color="0.85", label="terrain")
        ax.plot(grid, h, color="0.3", lw=1)
    ax.plot([e.x for e in sol.apex], [e.y for e in sol.apex], "o-", color="#1f77b4",
            label="planned apex (OCP)")  # fmt: skip
    ax.plot([r["x"] for r in replayed], [r["y"] for r in replayed], "x--", color="#d62728",
            label="replayed apex (exact model)")  # fmt: skip
    ax.plot([f["planned_x"] for f in feet], [f["planned_ground"] for f in feet], "^",
            color="#1f77b4", ms=9, label="planned foothold")  # fmt: skip
    rx = [(f["replayed_x"], f["planned_ground"]) for f in feet if f["replayed_x"] is not None]
    if rx:
        ax.plot(*zip(*rx, strict=True), "v", color="#d62728", mfc="none", ms=9,
                label="replayed foothold")  # fmt: skip
    for c in o.constraint:
        if type(c).__name__ == "Obstacle":
            ax.fill_between(list(c.x), [c.top] * 2, [0.0] * 2, color="#8c564b", alpha=0.5,
                            label="obstacle")  # fmt: skip
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncols=3)
    ax.set_title(f"gait OCP ({sol.status}): planned and replayed on the exact model")
    return fig


def _run(ctx: StudyContext) -> StudyOutput:
    o: GaitOCPStudy = _small(ctx.options) if ctx.small else ctx.options
    leg = ctx.model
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
    out.figures["footholds"] = _figure(o, sol, out.extra["replay_apex"], feet)
    return out


register(
    StudyType(
        "gait_ocp",
        ("slip", "bslip"),
        GaitOCPStudy,
        _run,
        "composable gait OCP: catalog costs and constraints, terrain, stones (slipoc.ocp.gait)",
        resumable=False,
    )
)

__all__ = ["GaitOCPStudy"]
