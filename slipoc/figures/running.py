"""Ankarali 2010 Fig. 3: deadbeat apex tracking error against the leg's damping ratio."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from matplotlib.figure import Figure

#: One colour per return map, the same in every running figure.
MAP_COLOURS = {"geyer": "#d62728", "damped": "#1f77b4", "improved": "#2ca02c", "exact": "k"}


def damping_figure(rows: Sequence[dict[str, Any]], title: str = "") -> Figure:
    """Ankarali 2010 Fig. 3: mean steady-state apex speed and height errors against zeta0.

    ``rows`` are :func:`slipoc.control.tracking_error.summarise_damping`'s, one per map and
    damping ratio, with the means and standard deviations drawn as error bars.
    """
    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, key, label in (
        (axes[0], "err_speed", "apex speed error [m/s]"),
        (axes[1], "err_height", "apex height error [m]"),
    ):
        for m in dict.fromkeys(r["map"] for r in rows):
            rs = [r for r in rows if r["map"] == m]
            ax.errorbar(
                [r["zeta0"] for r in rs],
                [r[f"mean_{key}"] for r in rs],
                yerr=[r[f"std_{key}"] for r in rs],
                marker="o",
                capsize=3,
                color=MAP_COLOURS.get(m),
                label=f"{m} map",
            )
        ax.set_xlabel("damping ratio zeta0")
        ax.set_ylabel("mean steady-state " + label)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title or "deadbeat apex control on the exact damped SLIP (Ankarali 2010 Fig. 3)")
    return fig
