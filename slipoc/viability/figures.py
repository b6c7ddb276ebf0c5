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


def kernel_figure(tm: TransitionMap, kernel: Kernel, title: str = "") -> Figure:
    """The kernel over the state grid (2-D state) or over height x angle (reduced state).

    The colour is the number of viable actions per state (2-D) or the viable
    pairs (reduced); the white line is the kernel's (viable set's) boundary.
    """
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


__all__ = ["heat_map", "kernel_figure", "roa_figure"]
