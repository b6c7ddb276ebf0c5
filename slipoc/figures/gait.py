"""The gait OCP's figure: the planned gait and its replay on the exact model over the terrain."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def footholds_figure(
    sol: Any,
    replayed: Sequence[dict[str, Any]],
    feet: Sequence[dict[str, Any]],
    obstacles: Sequence[tuple[Sequence[float], float]] = (),
) -> Figure:
    """Planned and replayed apexes over the terrain, the footholds and the obstacles.

    ``sol`` is a :class:`~slipoc.ocp.gait.GaitOCP` solution (its apexes, status and
    terrain), ``replayed`` the replay's apexes (dicts with ``x, y``), ``feet`` one row per
    stride with ``planned_x``, ``planned_ground`` and, where the replay got there,
    ``replayed_x``; ``obstacles`` the ``([x_low, x_high], top)`` of each obstacle.
    """
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    xs = [e.x for e in sol.apex] + [r["x"] for r in replayed] + [f["planned_x"] for f in feet]
    grid = np.linspace(min(xs) - 0.3, max(xs) + 0.3, 800)
    t = sol.ocp.terrain
    if not t.by_stride:
        h = np.array(t.function()(grid.reshape(1, -1), *t.values.values())).ravel()
        ax.fill_between(grid, h, min(h.min(), 0.0) - 0.2, color="0.85", label="terrain")
        ax.plot(grid, h, color="0.3", lw=1)
    planned = ([e.x for e in sol.apex], [e.y for e in sol.apex])
    ax.plot(*planned, "o-", color="#1f77b4", label="planned apex (OCP)")
    again = ([r["x"] for r in replayed], [r["y"] for r in replayed])
    ax.plot(*again, "x--", color="#d62728", label="replayed apex (exact model)")
    steps = ([f["planned_x"] for f in feet], [f["planned_ground"] for f in feet])
    ax.plot(*steps, "^", color="#1f77b4", ms=9, label="planned foothold")
    # A replay that fell has no foothold after its fall.
    rx = [(f["replayed_x"], f["planned_ground"]) for f in feet if f.get("replayed_x") is not None]
    if rx:
        ax.plot(*zip(*rx, strict=True), "v", color="#d62728", mfc="none", ms=9,
                label="replayed foothold")  # fmt: skip
    for x, top in obstacles:
        ax.fill_between(list(x), [top] * 2, [0.0] * 2, color="#8c564b", alpha=0.5,
                        label="obstacle")  # fmt: skip
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncols=3)
    ax.set_title(f"gait OCP ({sol.status}): planned and replayed on the exact model")
    return fig
