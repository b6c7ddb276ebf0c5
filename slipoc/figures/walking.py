"""Shahbazi 2017 Figs. 9 and 10: the stable initial conditions of the walking controllers.

The rows are :mod:`slipoc.control.walking_evaluation`'s (one per initial VLO on an
energy level); the example runs are :func:`slipoc.control.walking.walk`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from matplotlib.figure import Figure

Row = dict[str, Any]
#: A class of points to mark: (which rows, legend label, marker style).
Marks = Sequence[tuple[Callable[[Row], Any], str, dict[str, Any]]]


def levels_figure(
    rows: Sequence[Row], energies: Sequence[float], marks: Marks, title: str
) -> Figure:
    """The energy levels (dashed) in the (y, dx) plane of the initial VLOs, with the
    rows each of ``marks`` selects drawn on them (Shahbazi 2017 Figs. 9a and 10)."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax = fig.subplots()
    for e in energies:
        rs = sorted(
            (r for r in rows if r["energy"] == e and math.isfinite(r["dx"])), key=lambda r: r["y"]
        )
        if not rs:
            continue
        ax.plot([r["y"] for r in rs], [r["dx"] for r in rs], "k--", lw=0.8)
        ax.annotate(
            f"{e:g} J",
            (rs[-1]["y"], rs[-1]["dx"]),
            fontsize=7,
            xytext=(3, 0),
            textcoords="offset points",
        )
        for select, label, style in marks:
            pts = [r for r in rs if select(r)]
            ax.plot(
                [r["y"] for r in pts],
                [r["dx"] for r in pts],
                linestyle="none",
                **style,
                label=label if e == energies[0] else None,
            )
    ax.set_xlabel("initial VLO height y [m]")
    ax.set_ylabel("initial VLO speed dx [m/s] (dy = 0)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return fig


def fig9a_figure(rows: Sequence[Row], energies: Sequence[float], n: int) -> Figure:
    """Shahbazi 2017 Fig. 9a: where a constant angle and where the policy (61) walk ``n``
    steps (rows of :func:`slipoc.control.walking_evaluation.fig9_row`)."""
    marks: Marks = (
        (
            lambda r: r["uncontrolled_stable"],
            f"uncontrolled: a constant angle walks >= {n} steps",
            {"marker": "o", "ms": 9, "mfc": "none", "color": "tab:blue"},
        ),
        (
            lambda r: r["controlled_stable"],
            f"controlled by (61) on the PB map: >= {n} steps",
            {"marker": ".", "ms": 8, "color": "tab:red"},
        ),
    )
    title = "Shahbazi 2017 Fig. 9a: stable initial conditions (dashed: the energy levels)"
    return levels_figure(rows, list(energies), marks, title)


def fig9b_figure(ctrl: Any, best: Any, best_alpha: float) -> Figure:
    """Shahbazi 2017 Fig. 9b: VLO heights and touchdown angles over the steps of the walk
    ``ctrl`` under the policy, against the walk ``best`` at its best constant angle
    ``best_alpha`` [deg from the horizontal] (None: not drawn)."""
    fig = Figure(figsize=(9, 5), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for walked, lab, st in (
        (ctrl, "controlled (61)", "o-"),
        (best, f"constant alpha = {best_alpha:.1f} deg", "s--"),
    ):
        if walked is None:
            continue
        run = walked.run
        a1.plot(range(len(run.events)), [e.y for e in run.events], st, ms=3, label=lab)
        alphas = [90 - math.degrees(u["touchdown_angle"]) for u in run.inputs]
        a2.plot(range(len(run.inputs)), alphas, st, ms=3, label=lab)
    a1.set_ylabel("VLO height y [m]")
    a2.set_ylabel("touchdown angle alpha [deg]\n(from the horizontal)")
    a2.set_xlabel("step")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Shahbazi 2017 Fig. 9b: the example point", fontsize=10)
    return fig


_COLOURS = ("tab:green", "tab:blue", "tab:orange", "tab:red", "tab:purple", "tab:brown")
_MARKERS = ("o", "s", "^", "D", "v", "P")


def fig10_figure(
    points: Sequence[Row], energies: Sequence[float], ratios: Sequence[float]
) -> Figure:
    """Shahbazi 2017 Fig. 10: per initial condition, the largest damping ratio with a stable
    walk (``points`` of :func:`slipoc.control.walking_evaluation.largest_stable_damping`)."""
    marks: Marks = tuple(
        (
            (lambda r, xi=xi: r["xi_max"] == xi),
            f"largest stable xi0 = {xi:g}",
            {"marker": _MARKERS[i % 6], "ms": 7, "color": _COLOURS[i % 6]},
        )
        for i, xi in enumerate(sorted(ratios))
    )
    title = "Shahbazi 2017 Fig. 10: energy-regulated walking (63), stable initial conditions"
    return levels_figure(points, list(energies), marks, title)
