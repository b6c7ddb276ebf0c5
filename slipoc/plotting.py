"""Figures of simulated gaits: matplotlib without a screen.

:func:`plot_run` draws a :class:`~slipoc._common.Run` (from ``SLIP.simulate``
or ``BSLIP.simulate``) in three panels: the path of the mass in the world
frame with the leg(s) drawn at the stance events and the stance (running) or
double-stance (walking) phases shaded; the ground reaction force over time
when the run has dense samples; the apex (or VLO) height and speed per stride.

The figure is a bare :class:`matplotlib.figure.Figure` (no pyplot, so no GUI
backend and no global figure list): safe in scripts, servers and tests.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .results import Run, StepResult, StrideResult
from .results import numeric_input_keys as _numeric_inputs

__all__ = [
    "plot_run",
    "draw_path",
    "draw_forces",
    "draw_event_states",
    "draw_ground",
    "dense_world_samples",
    "feet_of",
    "is_walking",
]

# One colour per meaning, the same in every panel.
PATH = {
    "flight": "#1f77b4",
    "stance": "#d62728",
    "single_stance": "#1f77b4",
    "double_stance": "#d62728",
}
LEG = {
    "touchdown": "#2ca02c",
    "bottom": "#6a3d9a",
    "virtual_bottom": "#6a3d9a",
    "liftoff": "#ff7f0e",
}
SHADE = "#d62728"
SHADE_ALPHA = 0.08
GROUND = "#7f7f7f"
HEIGHT, SPEED = "#1f77b4", "#ff7f0e"


if TYPE_CHECKING:
    from matplotlib.gridspec import SubplotSpec

    from .studies import StudyOutput

#: One stride (running) or step (walking) of a run.
Result = StrideResult | StepResult
#: A leg's foot, world frame [m].
Foot = tuple[float, float]


def is_walking(run: Run) -> bool:
    return bool(run.results) and isinstance(run.results[0], StepResult)


def _strides(run: Run) -> Iterator[tuple[int, Result, float, float]]:
    """(index, result, t0, x0): each stride or step with its world offset."""
    results: Sequence[Result] = run.results
    for i, (res, (t0, x0)) in enumerate(zip(results, run.offsets, strict=False)):
        yield i, res, t0, x0


def dense_world_samples(run: Run) -> dict[str, np.ndarray] | None:
    """The world-frame dense samples of the whole run, or None."""
    parts = []
    for _, res, t0, x0 in _strides(run):
        tr = res.trajectory
        if tr is None or len(tr) == 0:
            continue
        cols = {k: np.asarray(v) for k, v in tr.columns.items()}
        cols["t"] = cols["t"] + t0
        cols["x"] = cols["x"] + x0
        parts.append(cols)
    if not parts:
        return None
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _segments(phase: Sequence[Any]) -> list[tuple[int, int, Any]]:
    """Index ranges [a, b] of constant phase, each overlapping the next by one sample."""
    edges = [0] + [i for i in range(1, len(phase)) if phase[i] != phase[i - 1]] + [len(phase)]
    return [
        (a, min(b + 1, len(phase)), phase[a]) for a, b in zip(edges[:-1], edges[1:], strict=False)
    ]


def _stance_intervals(run: Run, key: str) -> list[tuple[float, float]]:
    """(start, end) of each stance (running) or double stance (walking) in ``key``."""
    out = []
    for _, res, t0, x0 in _strides(run):
        td = res.touchdown
        end = res.liftoff or res.failure_state
        if (
            td is None
            or end is None
            or (
                isinstance(res, StepResult)  # (walking)
                and res.liftoff is None
                and res.failure_phase != "double_stance"
            )
        ):
            continue
        off = t0 if key == "t" else x0
        out.append((getattr(td, key) + off, getattr(end, key) + off))
    return out


def feet_of(res: Result, x0: float, walking: bool) -> dict[str, Foot]:
    """(foot x, foot y) per leg of a stride or step, in the world frame."""
    if walking:
        assert isinstance(res, StepResult)  # (walking: a BSLIP step)
        return {"hind": (x0 + res.x_hind, res.y_hind), "fore": (x0 + res.x_fore, res.y_fore)}
    assert isinstance(res, StrideResult)
    return {"stance": (x0 + res.foot_x, res.foot_y)}


def draw_path(ax: Axes, run: Run) -> list[Artist]:
    """The path of the mass, the legs at the events, stance shading, ground.

    Returns legend handles. ``ax`` gets an equal aspect ratio so the legs are
    drawn at their true angles.
    """
    walking = is_walking(run)
    dense = dense_world_samples(run)
    handles: list[Artist] = []
    for a, b in _stance_intervals(run, "x"):
        ax.axvspan(a, b, color=SHADE, alpha=SHADE_ALPHA, lw=0)
    if dense is not None:
        seen = set()
        for a, b, ph in _segments(list(dense["phase"])):
            thick = ph in ("stance", "double_stance")
            ax.plot(
                dense["x"][a:b],
                dense["y"][a:b],
                color=PATH[ph],
                lw=2.2 if thick else 1.4,
                solid_capstyle="round",
                zorder=5,
            )
            seen.add(ph)
        names = {
            "flight": "flight",
            "stance": "stance",
            "single_stance": "single stance",
            "double_stance": "double stance",
        }
        for ph in ("flight", "single_stance", "stance", "double_stance"):
            if ph in seen:
                handles.append(Line2D([], [], color=PATH[ph], lw=2, label=f"path, {names[ph]}"))
    else:  # no dense samples: the events in order, joined by straight lines
        xs, ys = [], []
        for _, res, _t0, x0 in _strides(run):
            for ev in res.events().values():
                xs.append(ev.x + x0)
                ys.append(ev.y)
        ax.plot(xs, ys, color=PATH["flight"], lw=1, ls=":", zorder=3)
        handles.append(
            Line2D([], [], color=PATH["flight"], ls=":", label="events joined (no dense samples)")
        )
    handles += _draw_legs(ax, run, walking)
    draw_ground(ax, run, walking)
    starts = run.events
    mark = "apex" if not walking else "VLO"
    ax.plot([e.x for e in starts], [e.y for e in starts], "v", color="k", ms=6, zorder=6)
    handles.append(Line2D([], [], marker="v", color="k", ls="", label=mark))
    handles.append(
        Patch(color=SHADE, alpha=3 * SHADE_ALPHA, label="double stance" if walking else "stance")
    )
    _mark_failure(ax, run)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return handles


def _draw_legs(ax: Axes, run: Run, walking: bool) -> list[Line2D]:
    events = (
        ("touchdown", "virtual_bottom", "liftoff")
        if walking
        else ("touchdown", "bottom", "liftoff")
    )
    used = set()
    # Walking has six leg lines per step: lighter lines keep the path readable.
    lw, alpha = (0.8, 0.6) if walking else (1.1, 0.85)
    for _, res, _, x0 in _strides(run):
        feet = feet_of(res, x0, walking)
        for fx, fy in feet.values():
            if math.isfinite(fx):
                ax.plot([fx], [fy], marker="^", color="#333333", ms=5, zorder=6)
        for name in events:
            ev = getattr(res, name)
            if ev is None:
                continue
            if walking:  # both legs are on the ground at all three events
                legs = [feet["hind"], feet["fore"]]
            else:
                legs = [feet["stance"]]
            for fx, fy in legs:
                if not math.isfinite(fx):
                    continue
                ax.plot([fx, ev.x + x0], [fy, ev.y], color=LEG[name], lw=lw, alpha=alpha, zorder=3)
            ax.plot([ev.x + x0], [ev.y], "o", color=LEG[name], ms=3.5, zorder=6)
            used.add(name)
    labels = {
        "touchdown": "leg at touchdown",
        "bottom": "leg at bottom",
        "virtual_bottom": "legs at virtual bottom",
        "liftoff": "leg at liftoff",
    }
    if walking:
        labels["touchdown"], labels["liftoff"] = "legs at touchdown", "legs at liftoff"
    out = [Line2D([], [], color=LEG[n], lw=1.5, label=labels[n]) for n in events if n in used]
    return out + [Line2D([], [], marker="^", color="#333333", ls="", label="foot")]


def draw_ground(ax: Axes, run: Run, walking: bool) -> None:
    """The ground: for running the height under each stride, for walking under each foot."""
    xs, ys = [], []
    strides = list(_strides(run))
    for j, (i, res, _t0, x0) in enumerate(strides):
        if j + 1 < len(strides):
            x1 = strides[j + 1][3]
        elif len(run.events) > i + 1:  # the stride completed: it ends at its apex
            x1 = run.events[i + 1].x
        else:  # a failed stride: as far as it got, and a little beyond
            reach = [ev.x + x0 for ev in res.events().values()]
            if res.failure_state is not None:
                reach.append(res.failure_state.x + x0)
            reach += [fx for fx, _ in feet_of(res, x0, walking).values() if math.isfinite(fx)]
            x1 = max(reach) + 0.15
        if isinstance(res, StepResult) and res.y_fore != res.y_hind and math.isfinite(res.x_fore):
            # Each walking foot on its own ground: the hind foot's, then the fore foot's.
            mid = x0 + 0.5 * (res.x_hind + res.x_fore)
            xs += [x0, mid, mid, x1]
            ys += [res.y_hind, res.y_hind, res.y_fore, res.y_fore]
            continue
        hg = res.foot_y if isinstance(res, StrideResult) else res.y_hind
        xs += [x0, x1]
        ys += [hg, hg]
    if xs:
        draw_profile(ax, xs, ys)


def draw_profile(
    ax: Axes, xs: Sequence[float] | np.ndarray, ys: Sequence[float] | np.ndarray
) -> None:
    """A ground profile, heights ``ys`` [m] at ``xs``: its line, shaded to below y = 0."""
    lo = min(min(ys), 0.0) - 0.06
    ax.fill_between(xs, ys, lo, color=GROUND, alpha=0.25, lw=0, zorder=1)
    ax.plot(xs, ys, color=GROUND, lw=1.2, zorder=2)


def _mark_failure(ax: Axes, run: Run, key_x: str = "x", key_y: str = "y") -> None:
    if run.ok or not run.results:
        return
    i, res = len(run.results) - 1, run.results[-1]
    fs = res.failure_state
    if fs is None:
        return
    t0, x0 = run.offsets[i]
    x = getattr(fs, key_x) + (x0 if key_x == "x" else t0)
    ax.plot([x], [getattr(fs, key_y)], "X", color="#b00000", ms=9, zorder=7)
    ax.annotate(
        res.status,
        (x, getattr(fs, key_y)),
        textcoords="offset points",
        xytext=(6, 6),
        color="#b00000",
        fontsize=9,
        weight="bold",
    )


def draw_forces(ax: Axes, run: Run) -> bool:
    """Ground reaction force over time (dense samples); False if there are none."""
    dense = dense_world_samples(run)
    if dense is None:
        return False
    for a, b in _stance_intervals(run, "t"):
        ax.axvspan(a, b, color=SHADE, alpha=SHADE_ALPHA, lw=0)
    t = dense["t"]
    # Zero in flight, so the curve shows the force jump a damped leg has at touchdown.
    fy = np.nan_to_num(dense["grf_y"].astype(float))
    fx = np.nan_to_num(dense["grf_x"].astype(float))
    ax.plot(t, fy, color="#1f77b4", lw=1.4, label="vertical GRF")
    ax.plot(t, fx, color="#ff7f0e", lw=1.4, label="horizontal GRF")
    if is_walking(run):
        for key, ls, label in (("F_h", "--", "hind leg force"), ("F_f", ":", "fore leg force")):
            ax.plot(t, dense[key].astype(float), color="#555555", lw=1, ls=ls, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    ax.set_xlim(t[0], t[-1])
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.25 * (hi - lo))  # headroom for the legend above the peaks
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=4, framealpha=0.9)
    return True


def draw_event_states(ax_height: Axes, ax_speed: Axes, run: Run) -> None:
    """Apex (or VLO) height and forward speed at the start of each stride or step."""
    walking = is_walking(run)
    name = "VLO" if walking else "apex"
    idx = np.arange(len(run.events))
    for ax, key, color, label, unit in (
        (ax_height, "y", HEIGHT, "height", "m"),
        (ax_speed, "dx", SPEED, "speed", "m/s"),
    ):
        vals = [getattr(e, key) for e in run.events]
        ax.plot(idx, vals, "o-", color=color, ms=5)
        lo, hi = min(vals), max(vals)
        # A periodic gait would otherwise get a microscopic, noise-sized axis range.
        half = max(0.5 * (hi - lo) * 1.15, 0.01 * max(abs(hi), 1e-3))
        ax.set_ylim(0.5 * (lo + hi) - half, 0.5 * (lo + hi) + half)
        ax.set_ylabel(f"{name} {label} [{unit}]")
        ax.set_xlabel(f"{'step' if walking else 'stride'} (0: the initial {name})")
        ax.set_xticks(idx if len(idx) <= 21 else idx[:: max(1, len(idx) // 10)])
        ax.set_xlim(-0.4, max(len(run.results), 1) + 0.4)
        ax.grid(alpha=0.3)
        ax.set_title(f"{name} {label}", fontsize=10)


def _caption(run: Run) -> str:
    unit = "steps" if is_walking(run) else "strides"
    text = f"status: {run.status}\n{run.n_completed} of {len(run.results)} {unit} completed"
    if not run.ok:
        text += "\n" + "\n".join(textwrap.wrap(run.reason, 26))
    return text


def plot_run(
    run: Run,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    notes: str | None = None,
    dpi: int = 150,
) -> Figure:
    """The trajectory figure of a run; saved as PNG to ``path`` if given.

    Parameters
    ----------
    run : Run
        From :meth:`slipoc.SLIP.simulate` or :meth:`slipoc.BSLIP.simulate`;
        with ``dense=True`` the path is exact and the force panel is drawn.
    path : str or Path, optional
        Where to save the PNG.
    title : str, optional
        Figure title (the command puts the problem file and model there).
    notes : str, optional
        Text for the box beside the per-stride panels (default: the status).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import slipoc
    >>> leg = slipoc.SLIP(m=1.0, k=1000.0, l0=1.0)
    >>> fig = plot_run(leg.simulate(2, 1.3, 3.0, 0.2, dense=True))
    >>> sorted(ax.get_title() for ax in fig.axes if ax.get_title())[:2]
    ['apex height', 'apex speed']
    """
    walking = is_walking(run)
    dense = dense_world_samples(run)
    has_dense = dense is not None
    # Size the path row to the path's aspect ratio (the panel has equal axes), so the
    # equal-aspect adjustment does not pad it with empty metres above and below.
    xs = dense["x"] if dense is not None else [e.x for e in run.events]
    ys = list(dense["y"] if dense is not None else [e.y for e in run.events])
    ys += [0.0] + [getattr(r, "foot_y", 0.0) for r in run.results]
    span_x = max(float(np.nanmax(xs) - np.nanmin(xs)), 1e-3) * 1.06
    span_y = (float(np.nanmax(ys) - np.nanmin(ys)) + 0.12) * 1.1
    path_h = float(np.clip(8.4 * span_y / span_x, 1.6, 4.5)) + 0.8  # + labels and title
    rows = [path_h, 2.7, 2.5] if has_dense else [path_h, 2.5]
    fig = Figure(figsize=(11, sum(rows) + 0.4), layout="constrained")
    # A narrow right column holds the legends, so every panel gets the same width.
    gs = fig.add_gridspec(len(rows), 2, height_ratios=rows, width_ratios=[1.0, 0.19])
    ax_path = fig.add_subplot(gs[0, 0])
    handles = draw_path(ax_path, run)
    ax_path.set_title("path of the mass, legs drawn at the events", fontsize=10)
    _side(fig, gs[0, 1]).legend(
        handles=handles, loc="upper left", fontsize=8, borderaxespad=0.0, frameon=False
    )
    if has_dense:
        ax_f = fig.add_subplot(gs[1, 0])
        draw_forces(ax_f, run)
        ax_f.set_title(
            f"ground reaction force (shaded: {'double stance' if walking else 'stance'})",
            fontsize=10,
        )
        handles, _ = ax_f.get_legend_handles_labels()
        legend = ax_f.get_legend()
        if legend is not None:
            legend.remove()
        _side(fig, gs[1, 1]).legend(
            handles=handles, loc="upper left", fontsize=8, borderaxespad=0.0, frameon=False
        )
    row = gs[-1, 0].subgridspec(1, 2)
    draw_event_states(fig.add_subplot(row[0]), fig.add_subplot(row[1]), run)
    box = _side(fig, gs[-1, 1])
    box.text(
        0.0,
        1.0,
        _caption(run) if notes is None else notes,
        va="top",
        ha="left",
        fontsize=8,
        family="monospace",
        transform=box.transAxes,
        color="#b00000" if not run.ok else "k",
    )
    if title:
        fig.suptitle(title, fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def _side(fig: Figure, spec: SubplotSpec) -> Axes:
    ax = fig.add_subplot(spec)
    ax.set_axis_off()
    return ax


def event_figure(output: StudyOutput, title: str = "") -> Figure:
    """apex.png: the event sequence (height, speed) against the target, per stride."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    axes = fig.subplots(1, 2)
    ev = output.events
    name = "apex" if output.kind != "vlo" else "VLO"
    idx = np.arange(len(ev))
    replay = output.extra.get("replay_apex") if isinstance(output.extra, dict) else None
    for ax, key, label in (
        (axes[0], "y", f"{name} height [m]"),
        (axes[1], "dx", f"{name} speed [m/s]"),
    ):
        ax.plot(idx, [getattr(e, key) for e in ev], "o-", label=f"{name} (study)")
        if replay:
            ax.plot(
                np.arange(len(replay)),
                [r[key] for r in replay],
                "s--",
                ms=4,
                label="exact model replay",
            )
        if output.target:
            ax.plot(
                np.arange(1, len(output.target) + 1),
                [t.get(key, math.nan) for t in output.target],
                "kx",
                ms=8,
                label="target",
            )
        ax.set_xlabel(f"{name} index")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def inputs_figure(output: StudyOutput, title: str = "") -> Figure:
    """inputs.png: every numeric input per stride or step."""
    from matplotlib.figure import Figure

    keys = _numeric_inputs(output.inputs)
    # Inputs that never change (a default liftoff length, flat ground) go in the title.
    fixed = [k for k in keys if len({u[k] for u in output.inputs}) == 1]
    shown = [k for k in keys if k not in fixed] or keys[:1]
    units = {
        "touchdown_angle": "rad",
        "decompression_stiffness": "N/m",
        "liftoff_length": "m",
        "ground_height": "m",
    }
    fig = Figure(figsize=(10, 2.0 * len(shown) + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(shown), 1, sharex=True))
    for ax, key in zip(axes, shown, strict=False):
        ax.plot(np.arange(len(output.inputs)), [u[key] for u in output.inputs], "o-")
        ax.set_ylabel(f"{key} [{units[key]}]" if key in units else key, fontsize=8)
        ax.grid(alpha=0.3)
    if fixed:
        title += (
            ("\n" if title else "")
            + "constant: "
            + ", ".join(f"{k} = {output.inputs[0][k]:.6g}" for k in fixed if k not in shown)
        )
    axes[-1].set_xlabel("stride" if output.kind != "vlo" else "step")
    fig.suptitle(title, fontsize=10)
    return fig
