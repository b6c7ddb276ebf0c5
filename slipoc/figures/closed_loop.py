"""The closed-loop figure: apex height and speed of controllers run on the exact model."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def closed_loop_figure(runs: Mapping[str, Any], targets: Sequence[Sequence[float]]) -> Figure:
    """The apex heights and speeds of each controller's closed-loop run (``runs``: name ->
    :class:`~slipoc.closed_loop.ClosedLoopRun`) against the target apex of every stride."""
    fig = Figure(figsize=(9, 3.6), constrained_layout=True)
    axs = fig.subplots(1, 2)
    t = np.array(targets)
    for ax, j, label in ((axs[0], 0, "apex height [m]"), (axs[1], 1, "apex speed [m/s]")):
        ax.step(np.arange(1, len(t) + 1), t[:, j], "k--", where="mid", lw=0.8, label="target")
        for name, cl in runs.items():
            ev = cl.run.events
            ax.plot(range(len(ev)), [e.y if j == 0 else e.dx for e in ev], "o-", label=name)
        ax.set(xlabel="apex", ylabel=label)
    axs[0].legend(fontsize=7)
    fig.suptitle("closed loop on the exact model (first run)", fontsize=9)
    return fig
