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


def actuated_figure(run: Any, mu: float | None = None) -> Figure:
    """The actuated SLIP's replayed strides (Chen 2020): the mass's path with the legs at
    touchdown and take-off, the friction the stance needs (``|F_x| / F_y``, with the cone
    ``mu``) and the held stance inputs u1 [m] and u2 [N m] over time.

    ``run`` is a :class:`~slipoc.results.Run` whose results are
    :class:`~slipoc.sim.actuated.ActuatedRunResult` with dense samples, each offset in
    time by ``run.offsets`` (their x is already the world's).
    """
    fig = Figure(figsize=(10, 7), layout="constrained")
    path, ratio, inputs = fig.subplots(3, 1)
    for k, (r, (t0, _)) in enumerate(zip(run.results, run.offsets, strict=False)):
        tr = r.trajectory
        if tr is None:
            continue
        t, st = np.asarray(tr["t"]) + t0, np.asarray(tr["phase"]) == "stance"
        path.plot(tr["x"], tr["y"], color="#1f77b4", lw=1.2)
        for e in r.events:
            if e.kind in ("touchdown", "takeoff"):
                foot = e.extra.get("foot_x", np.nan)
                path.plot([e.x, foot], [e.y, 0.0], color="0.4", lw=1)
        fx, fy = np.asarray(tr["grf_x"])[st], np.asarray(tr["grf_y"])[st]
        pushing = fy > 1e-6 * max(float(np.max(fy, initial=0.0)), 1.0)
        ratio.plot(t[st][pushing], np.abs(fx[pushing]) / fy[pushing], color="#1f77b4")
        u1, u2 = np.asarray(tr["u1"])[st] * 1000.0, np.asarray(tr["u2"])[st] / 10.0
        inputs.plot(t[st], u1, color="#2ca02c", label=None if k else "u1 [mm]")
        inputs.plot(t[st], u2, color="#d62728", label=None if k else "u2 / 10 [N m]")
    path.axhline(0.0, color="0.3", lw=1)
    path.set(xlabel="x [m]", ylabel="y [m]", title="replayed on the exact model")
    path.set_aspect("equal", adjustable="datalim")
    if mu is not None:
        ratio.axhline(mu, color="k", ls="--", lw=1, label=f"friction cone mu = {mu:g}")
        ratio.legend(loc="upper right")
    ratio.set(xlabel="t [s]", ylabel="|F_x| / F_y", title="friction the stance needs")
    inputs.set(xlabel="t [s]", ylabel="input", title="held stance inputs")
    inputs.legend(loc="lower left")
    return fig
