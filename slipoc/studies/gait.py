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

from ..figures.gait import footholds_figure
from ..ocp.gait.spec import GaitStudy, build
from ..options import OptionError, Refusals, documented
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


@study("gait_ocp", ("slip", "bslip"), GaitOCPStudy, resumable=False)
def _run(ctx: StudyContext) -> StudyOutput:
    """composable gait OCP: catalog costs and constraints, terrain, stones (slipoc.ocp.gait)."""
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
    obstacles = [(c.x, c.top) for c in o.constraint if type(c).__name__ == "Obstacle"]
    out.figures["footholds"] = footholds_figure(sol, out.extra["replay_apex"], feet, obstacles)
    return out


__all__ = ["GaitOCPStudy"]
