"""Chen 2020 Figs. 4-7: the flat-QP controller against the linearised deadbeat baseline.

The columns are those of :meth:`slipoc.viability.flat_roa.Figs45.columns` (Figs. 4-5) and
of :func:`slipoc.sim.sweep.sweep` over
:func:`slipoc.closed_loop.flat_comparison.noise_row` (Fig. 7), on a grid of initial apex
heights ``hs`` and speeds ``vs`` (heights the slow axis).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

Columns = dict[str, np.ndarray]
#: Chen 2020's example apex (height [m], speed [m/s]), marked on every map (Fig. 6's start).
EXAMPLE_APEX = (1.8, 4.0)


def _subplots(n: int, size: tuple[float, float] = (9, 3.6)) -> tuple[Figure, Any]:
    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(1, n)


def _apex_marks(ax: Axes, target: Sequence[float]) -> None:
    ax.plot(target[1], target[0], "ko", mfc="none", ms=8)
    ax.plot(EXAMPLE_APEX[1], EXAMPLE_APEX[0], "kD", mfc="none", ms=7)
    ax.set(xlabel="apex speed [m/s]", ylabel="apex height [m]")


def fig4(cols: Columns, hs: np.ndarray, vs: np.ndarray, target: Sequence[float]) -> Figure:
    """Chen 2020 Fig. 4: regions of attraction, disturbance before and after the apex."""
    fig, axs = _subplots(2)
    for ax, after, name in zip(axs, (0, 1), ("before", "after"), strict=True):
        for c, color in ((0, "tab:blue"), (1, "tab:green")):
            sel = (cols["controller"] == c) & (cols["after"] == after)
            z = cols["converged"][sel].reshape(len(hs), len(vs))
            ax.contourf(vs, hs, z, levels=[0.5, 1.5], colors=[color], alpha=0.45)
            ax.contour(vs, hs, z, levels=[0.5], colors=["red" if c == 0 else "black"])
        _apex_marks(ax, target)
        ax.set_title(f"RoA, disturbance {name} apex\nblue: flat QP, green: deadbeat")
    return fig


def fig5(cols: Columns, hs: np.ndarray, vs: np.ndarray, target: Sequence[float]) -> Figure:
    """Chen 2020 Fig. 5: log10 of the accumulated squared apex error over the periods."""
    fig, axs = _subplots(3, size=(13, 3.6))
    panels = ((0, 0, "flat QP"), (1, 0, "deadbeat, before"), (1, 1, "deadbeat, after"))
    for ax, (c, after, name) in zip(axs, panels, strict=True):
        sel = (cols["controller"] == c) & (cols["after"] == after)
        z = cols["acc_error"][sel].reshape(len(hs), len(vs)).astype(float)
        z = np.log10(np.where(np.isfinite(z) & (z > 0), z, np.nan))
        im = ax.pcolormesh(vs, hs, z, shading="nearest", cmap="viridis")
        _apex_marks(ax, target)
        ax.set_title(f"log10 accumulated error: {name}")
        fig.colorbar(im, ax=ax)
    return fig


def fig6(
    traj: Any, flat_apex: Sequence[dict[str, float]], deadbeat: Any, target: Sequence[float]
) -> Figure:
    """Chen 2020 Fig. 6: the CoM path and forward speed under both controllers.

    ``traj`` is the flat-QP run's dense trajectory (None: apexes only), ``flat_apex`` its
    apexes and ``deadbeat`` the linearised deadbeat run from the same apex.
    """
    fig, axs = _subplots(2)
    if traj is not None:
        axs[0].plot(traj["x"], traj["y"], "b-", label="flat QP (CoM)")
        axs[1].plot(traj["t"], traj["dx"], "b-", label="flat QP")
    axs[0].plot([a["x"] for a in flat_apex], [a["y"] for a in flat_apex], "bo", ms=4)
    db = deadbeat.apex
    label = f"deadbeat apexes ({deadbeat.status})"
    axs[0].plot([a["x"] for a in db], [a["y"] for a in db], "gs-", ms=4, label=label)
    label = "deadbeat (apex speeds)"
    axs[1].plot([a["t"] for a in db], [a["dx"] for a in db], "gs-", ms=4, label=label)
    axs[0].axhline(target[0], color="k", lw=0.5)
    axs[1].axhline(target[1], color="k", lw=0.5)
    axs[0].set(xlabel="x [m]", ylabel="y [m]", title="CoM trajectory")
    axs[1].set(xlabel="t [s]", ylabel="forward speed [m/s]", title="horizontal speed")
    for ax in axs:
        ax.legend(fontsize=7)
    return fig


def _finite_mean(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else math.nan


def fig7(cols: Columns, levels: np.ndarray, target: Sequence[float]) -> Figure:
    """Chen 2020 Fig. 7: mean and standard deviation of the apex under measurement noise,
    TD/TO planning against re-planning."""
    fig, axs = _subplots(2)
    for r, name, color in ((0, "TD/TO planning", "tab:orange"), (1, "re-planning", "tab:blue")):
        for ax, key, tv in ((axs[0], "y", target[0]), (axs[1], "v", target[1])):
            m, s = [], []
            for lv in levels:
                sel = (cols["receding"] == r) & np.isclose(cols["noise"], lv)
                m.append(_finite_mean(np.asarray(cols[f"{key}_mean"][sel], float)))
                s.append(_finite_mean(np.asarray(cols[f"{key}_std"][sel], float)))
            x = levels + (0.01 if r else 0)
            ax.errorbar(x, m, yerr=s, fmt="o-", color=color, capsize=3, label=name)
            ax.axhline(tv, color="k", lw=0.5)
    axs[0].set(xlabel="noise bound [m/s]", ylabel="apex height [m]")
    axs[1].set(xlabel="noise bound [m/s]", ylabel="apex speed [m/s]")
    axs[0].legend(fontsize=7)
    return fig
