"""Heat maps of viability kernels and regions of attraction, with the boundary drawn.

As in the seeds' maps of the states a gait survives (Shahbazi 2017 Figs. 9-10,
Chen 2020 Figs. 4-5): a value per grid cell, and the boundary of the set as a
contour of its indicator at 1/2. Bare :class:`matplotlib.figure.Figure` (no
pyplot), like :mod:`slipoc.plotting`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .attraction import RegionOfAttraction
from .transition import Kernel, TransitionMap
from .walking import WalkingTransitionMap


def heat_map(
    x: np.ndarray,
    y: np.ndarray,
    values: np.ndarray,
    inside: np.ndarray,
    *,
    xlabel: str,
    ylabel: str,
    label: str,
    title: str = "",
    mark: tuple[float, float] | None = None,
) -> Figure:
    """``values[i, j]`` at ``(x[i], y[j])`` with the boundary of ``inside`` drawn."""
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(x, y, np.asarray(values, dtype=float).T, shading="nearest")
    fig.colorbar(mesh, ax=ax, label=label)
    if inside.any() and not inside.all() and min(inside.shape) > 1:
        ax.contour(x, y, inside.T.astype(float), levels=[0.5], colors="w", linewidths=1.5)
    if mark is not None:
        ax.plot(*mark, marker="*", color="r", markersize=12, linestyle="none")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return fig


def kernel_figure(
    tm: TransitionMap | WalkingTransitionMap, kernel: Kernel, title: str = ""
) -> Figure:
    """The kernel over the state grid (2-D state) or over height x angle (reduced state).

    The colour is the number of viable actions per state (2-D) or the viable
    pairs (reduced); the white line is the kernel's (viable set's) boundary.
    A walking map is drawn over VLO height x vertical speed
    (:func:`walking_kernel_figure`).
    """
    if isinstance(tm, WalkingTransitionMap):
        return walking_kernel_figure(tm, kernel, title)
    deg = np.degrees(tm.angles)
    if tm.speeds is None:
        viable = kernel.pairs.astype(float) + (~tm.failed).astype(float)
        return heat_map(
            tm.heights,
            deg,
            viable,
            kernel.pairs,
            xlabel="apex height [m]",
            ylabel="touchdown angle [deg]",
            label="0 fails, 1 survives one stride, 2 viable",
            title=title or f"viable set ({tm.method}, E = {tm.energy:.1f} J)",
        )
    return heat_map(
        tm.heights,
        tm.speeds,
        kernel.pairs.sum(axis=-1),
        kernel.states,
        xlabel="apex height [m]",
        ylabel="apex speed [m/s]",
        label="viable actions",
        title=title or f"viability kernel ({tm.method})",
    )


def walking_kernel_figure(tm: WalkingTransitionMap, kernel: Kernel, title: str = "") -> Figure:
    """The walking kernel over VLO height x vertical speed, its boundary in white.

    Reduced state (one energy level): the colour is the number of viable
    touchdown angles per VLO. Full state: the forward-speed axis is summed, so
    the colour is the number of viable (speed, angle) pairs and the line bounds
    the VLOs viable at some speed.
    """
    pairs = kernel.pairs.sum(axis=-1)
    states = kernel.states
    if tm.speeds is not None:  # (y, dx, dy): summed over dx
        pairs, states = pairs.sum(axis=1), np.asarray(states.any(axis=1))
    level = "" if tm.energy is None else f", E_v = {tm.energy:.1f} J"
    return heat_map(
        tm.heights,
        tm.vertical_speeds,
        pairs,
        states,
        xlabel="VLO height [m]",
        ylabel="VLO vertical speed [m/s]",
        label="viable touchdown angles",
        title=title or f"walking viability kernel ({tm.method}{level})",
    )


def roa_figure(
    roa: RegionOfAttraction, title: str = "", mark: tuple[float, float] | None = None
) -> Figure:
    """The region of attraction: strides survived per grid apex, its boundary in white."""
    return heat_map(
        roa.heights,
        roa.speeds,
        np.asarray(roa.columns["strides"], dtype=float).reshape(roa.inside.shape),
        roa.inside,
        xlabel="initial apex height [m]",
        ylabel="initial apex speed [m/s]",
        label="strides completed",
        title=title or f"region of attraction ({roa.criterion}, {roa.n_strides} strides)",
        mark=mark,
    )


__all__ = ["heat_map", "kernel_figure", "roa_figure", "walking_kernel_figure"]
