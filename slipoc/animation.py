"""Animations of simulated (and planned) gaits: GIF through Pillow, MP4 through ffmpeg.

:func:`animate` turns a :class:`~slipoc.results.Run` of ``SLIP.simulate`` or
``BSLIP.simulate`` with dense samples (``dense=True``) into a movie: the mass,
the leg(s) in contact (drawn from the foot to the mass), the swing leg of a
running SLIP at its next touchdown angle, the ground under each stride (or a
terrain profile), the path so far, and optionally a *planned* motion beside the
replayed one (an OCP's apex or VLO sequence, or another run), the planned feet
and footholds (allowed foot intervals, e.g. stepping stones). A Run whose
results are the actuated SLIP's (``ActuatedSLIP.simulate`` runs with dense
samples, each offset in time; a gait OCP's replay) is drawn too: its stance leg
from the foot to the mass, its swing leg at the commanded angle in flight
(Chen 2020), on flat ground.

Frames are equally spaced in simulated time (``fps`` frames per second of
the movie, ``speed`` simulated seconds per second of the movie), at most
``max_frames`` of them. The file is written to a temporary name in the target
folder and renamed into place when complete (a reader never sees half a
movie), and an existing file is kept unless ``overwrite=True``.
"""

from __future__ import annotations

import math
import os
import pathlib
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import InvalidParameterError, OutputConflictError
from .plotting import (
    LEG,
    PATH,
    dense_world_samples,
    draw_ground,
    draw_profile,
    feet_of,
    is_walking,
)
from .results import EventState, Run, StrideResult

__all__ = ["animate", "frame_geometry", "FrameGeometry", "WRITERS"]

#: Movie formats by file suffix and what writes them.
WRITERS = {".gif": "Pillow (matplotlib's PillowWriter)", ".mp4": "ffmpeg (FFMpegWriter)"}
#: Colours of the mass, the plan and the footholds (the leg colours are the figures').
MASS, PLAN, FOOTHOLD = "#111111", "#9467bd", "#8c564b"


def _frames(t: np.ndarray, fps: float, speed: float, max_frames: int) -> np.ndarray:
    """Frame times: every ``speed / fps`` s of simulated time, at most ``max_frames``."""
    span = float(t[-1] - t[0])
    n = int(math.floor(span * fps / speed)) + 1
    if n > max_frames:
        raise InvalidParameterError(
            "fps",
            fps,
            f"at most max_frames = {max_frames} frames: {span:.3g} s of motion at fps {fps:g} "
            f"and speed {speed:g} needs {n} (lower fps, raise speed or max_frames)",
        )
    return t[0] + np.arange(max(n, 2)) * (span / max(n - 1, 1))


def _planned_xy(planned: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """(x, y) of a plan: a Run (its dense path, else its events) or a sequence of events."""
    if planned is None:
        return None
    if hasattr(planned, "results") and hasattr(planned, "events"):
        dense = dense_world_samples(planned)
        if dense is not None:
            return np.asarray(dense["x"]), np.asarray(dense["y"])
        planned = planned.events
    pts = list(planned)
    if not pts or not all(isinstance(e, EventState) for e in pts):
        raise InvalidParameterError(
            "planned", planned, "a Run or a non-empty sequence of EventState (apex or VLO)"
        )
    return np.array([e.x for e in pts]), np.array([e.y for e in pts])


def _is_actuated(run: Run) -> bool:
    """Whether the run's results are ActuatedSLIP.simulate runs (Chen 2020)."""
    return bool(run.results) and hasattr(run.results[0], "foot_positions")


def _rest_length(res: Any) -> float:
    """An actuated run's leg rest length [m]: the leg length at its first touchdown."""
    for e in getattr(res, "events", ()):
        if getattr(e, "kind", "") == "touchdown" and "l" in e.extra:
            return float(e.extra["l"])
    return 1.0


def _points(name: str, value: Any) -> np.ndarray | None:
    """``value`` as an (n, 2) array of finite (x, y) [m] (None stays None)."""
    if value is None:
        return None
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = np.empty((0, 0))
    if a.ndim != 2 or a.shape[1] != 2 or not np.all(np.isfinite(a)):
        raise InvalidParameterError(name, value, "a sequence of finite (x, y) pairs [m]")
    return a


def _profile(terrain: Any) -> np.ndarray | None:
    """``terrain = (x, h)`` as an (n, 2) array: n >= 2 finite samples, x increasing."""
    if terrain is None:
        return None
    try:
        gx, gh = (np.asarray(v, dtype=float).ravel() for v in terrain)
    except (TypeError, ValueError):
        gx = gh = np.empty(0)
    ok = gx.size >= 2 and gx.shape == gh.shape and np.all(np.isfinite(gx) & np.isfinite(gh))
    if not ok or not np.all(np.diff(gx) > 0):
        raise InvalidParameterError(
            "terrain",
            terrain,
            "(x, h): two equally long sequences of finite numbers [m], x increasing",
        )
    return np.column_stack([gx, gh])


def _check_footholds(footholds: Any) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for item in footholds or ():
        try:
            lo, hi = (float(v) for v in item)
        except (TypeError, ValueError):
            raise InvalidParameterError(
                "footholds", footholds, "a sequence of (x_lo, x_hi) intervals [m]"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InvalidParameterError("footholds", item, "finite x_lo < x_hi [m]")
        out.append((lo, hi))
    return out


@dataclass(frozen=True)
class FrameGeometry:
    """What one frame draws: the mass, the legs in contact (foot, mass) and the swing leg.

    ``legs`` holds one ``((foot_x, foot_y), (x, y))`` pair per leg on the ground;
    ``swing`` the running SLIP's leg in flight at its next touchdown angle (None
    for walking or in stance); ``index`` the stride or step shown.
    """

    t: float
    mass: tuple[float, float]
    legs: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    swing: tuple[tuple[float, float], tuple[float, float]] | None
    index: int


def frame_geometry(run: Run, dense: dict[str, np.ndarray], t: float) -> FrameGeometry:
    """The frame at time ``t`` [s] of ``run`` (``dense``: its world-frame samples).

    The sample at or before ``t`` is shown (no interpolation across an event).
    Contact comes from the samples: a walking leg is on the ground where its
    force column is finite, the running leg where the phase is ``"stance"``.
    """
    walking = is_walking(run)
    times = dense["t"]
    j = min(max(int(np.searchsorted(times, t, side="right") - 1), 0), len(times) - 1)
    x, y = float(dense["x"][j]), float(dense["y"][j])
    starts = np.array([t0 for t0, _ in run.offsets])
    i = min(max(int(np.searchsorted(starts, times[j], side="right") - 1), 0), len(run.results) - 1)
    res, x0 = run.results[i], run.offsets[i][1]
    if _is_actuated(run):  # the actuated SLIP: its samples carry the foot and the leg angle
        if dense["phase"][j] == "stance":
            foot = ((float(dense["foot_x"][j]), 0.0), (x, y))
            return FrameGeometry(float(t), (x, y), (foot,), None, i)
        th, l0 = float(dense["theta"][j]), _rest_length(res)
        tip = (x + l0 * math.sin(th), y - l0 * math.cos(th))
        return FrameGeometry(float(t), (x, y), (), ((x, y), tip), i)
    feet = feet_of(res, x0, walking)
    contact = []
    if walking:
        for leg, force in (("hind", "F_h"), ("fore", "F_f")):
            if math.isfinite(float(dense[force][j])):
                contact.append(feet[leg])
    elif dense["phase"][j] == "stance":
        contact.append(feet["stance"])
    swing = None
    angle = None if walking else run.inputs[i].get("touchdown_angle")
    # (angle is None for walking: the swing leg is the running SLIP's, a StrideResult's.)
    if not contact and angle is not None and math.isfinite(angle) and isinstance(res, StrideResult):
        td = res.touchdown  # the leg's rest length: foot to mass at touchdown
        l0 = math.hypot(td.x - res.foot_x, td.y - res.foot_y) if td is not None else 1.0
        swing = ((x, y), (x + l0 * math.sin(angle), y - l0 * math.cos(angle)))
    return FrameGeometry(
        float(t), (x, y), tuple(((fx, fy), (x, y)) for fx, fy in contact), swing, i
    )


def animate(
    run: Run,
    path: str | os.PathLike[str],
    *,
    planned: Any = None,
    footholds: Sequence[tuple[float, float]] | None = None,
    feet: Sequence[tuple[float, float]] | None = None,
    terrain: tuple[Sequence[float], Sequence[float]] | None = None,
    fps: float = 25.0,
    speed: float = 0.5,
    max_frames: int = 2000,
    dpi: int = 80,
    title: str = "",
    overwrite: bool = False,
) -> pathlib.Path:
    """Write an animation of ``run`` (and ``planned``) to ``path`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    run : Run
        From ``SLIP.simulate`` or ``BSLIP.simulate`` with ``dense=True``, a gait
        OCP's replay, or a Run of ``ActuatedSLIP.simulate`` runs with dense samples.
    path : path-like
        The movie file; the suffix picks the writer (:data:`WRITERS`).
    planned : Run or sequence of EventState, optional
        A plan drawn beside the replay (dashed): an OCP's apex/VLO sequence, or
        another run (its dense path).
    footholds : sequence of (x_lo, x_hi), optional
        Allowed foot intervals [m], drawn on the ground.
    feet : sequence of (x, y), optional
        Planned footholds [m] (an OCP's feet on the ground), drawn as triangles.
    terrain : (x, h), optional
        The ground profile [m] sampled at increasing x, drawn instead of the ground under
        each stride (steps, gaps between stones).
    fps : float
        Frames per second of the movie.
    speed : float
        Simulated seconds per second of the movie (0.5: half speed).
    max_frames : int
        Refuse a movie of more frames (a long run at a high frame rate).
    dpi : int
        Resolution (the figure is 8 x 3.2 inches).
    overwrite : bool
        Replace an existing file (default: refuse with ``OutputConflictError``).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if not (hasattr(run, "results") and hasattr(run, "offsets")):
        raise InvalidParameterError(
            "run", run, "a Run from SLIP.simulate, BSLIP.simulate or a gait OCP's replay"
        )
    dense = dense_world_samples(run)
    if dense is None or len(dense["t"]) < 2:
        raise InvalidParameterError("run", run.status, "a run simulated with dense=True")
    for name, value, low in (("fps", fps, 0.0), ("speed", speed, 0.0)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > low):
            raise InvalidParameterError(name, value, "a finite number > 0")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 2:
        raise InvalidParameterError("max_frames", max_frames, "an integer >= 2")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 20 <= dpi <= 600:
        raise InvalidParameterError("dpi", dpi, "an integer in [20, 600]")
    target = pathlib.Path(path)
    suffix = target.suffix.lower()
    if suffix not in WRITERS:
        raise InvalidParameterError("path", str(path), f"a file ending in {', '.join(WRITERS)}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise InvalidParameterError("path", str(path), "a .gif: .mp4 needs ffmpeg on the PATH")
    if target.exists() and not overwrite:
        raise OutputConflictError(
            target.parent,
            f"{target.name} exists (pass overwrite=True to replace it)",
            (target.name,),
        )
    if not target.parent.is_dir():
        raise InvalidParameterError("path", str(path), "a file in an existing folder")
    plan = _planned_xy(planned)
    holds = _check_footholds(footholds)
    steps = _points("feet", feet)
    ground = _profile(terrain)
    times = _frames(np.asarray(dense["t"], dtype=float), fps, speed, max_frames)

    fig = Figure(figsize=(8.0, 3.2), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    walking = is_walking(run)
    x_all, y_all = np.asarray(dense["x"]), np.asarray(dense["y"])
    if ground is None and _is_actuated(run):  # the actuated simulator's ground: y = 0
        ground = np.array([[x_all.min() - 1.0, 0.0], [x_all.max() + 1.0, 0.0]])
    if ground is not None:
        draw_profile(ax, ground[:, 0], ground[:, 1])
    else:
        draw_ground(ax, run, walking)
    if steps is not None and len(steps):
        ax.plot(*steps.T, "^", color=PLAN, ms=7, mfc="none", label="planned foot", zorder=3)
    for lo, hi in holds:  # on the terrain where it is given (a stone's top), else at 0
        y = 0.0 if ground is None else float(np.interp(0.5 * (lo + hi), *ground.T))
        ax.plot([lo, hi], [y, y], color=FOOTHOLD, lw=5, solid_capstyle="butt", zorder=2)
    if plan is not None:
        ax.plot(*plan, "--", color=PLAN, lw=1.2, marker="o", ms=3, label="planned", zorder=3)
    xs = [x_all.min(), x_all.max()] + ([plan[0].min(), plan[0].max()] if plan else [])
    ax.set_xlim(min(xs) - 0.6, max(xs) + 0.6)
    ax.set_ylim(min(-0.1, float(np.nanmin(y_all)) - 0.2), float(np.nanmax(y_all)) + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    (trail,) = ax.plot([], [], color=PATH["flight"], lw=1.0, label="replayed", zorder=3)
    legs = [ax.plot([], [], color=LEG["touchdown"], lw=2.0, zorder=4)[0] for _ in range(2)]
    (swing,) = ax.plot([], [], color="#999999", lw=1.2, ls=":", zorder=4)
    (mass,) = ax.plot([], [], "o", color=MASS, ms=9, zorder=5)
    clock = ax.text(0.01, 0.95, "", transform=ax.transAxes, va="top", fontsize=8)
    ax.legend(loc="upper right", fontsize=7, frameon=False)

    def draw(k: int) -> list[Artist]:
        g = frame_geometry(run, dense, times[k])
        for line, leg in zip(legs, list(g.legs) + [None] * (2 - len(g.legs)), strict=True):
            line.set_data(
                *((([leg[0][0], leg[1][0]], [leg[0][1], leg[1][1]])) if leg else ([], []))
            )
        if g.swing is None:
            swing.set_data([], [])
        else:
            swing.set_data([g.swing[0][0], g.swing[1][0]], [g.swing[0][1], g.swing[1][1]])
        mass.set_data([g.mass[0]], [g.mass[1]])
        j = int(np.searchsorted(dense["t"], times[k], side="right"))
        trail.set_data(x_all[:j], y_all[:j])
        clock.set_text(f"t = {times[k]:.2f} s   {'step' if walking else 'stride'} {g.index + 1}")
        return [*legs, swing, mass, trail, clock]

    anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
    # matplotlib's stubs say fps: int, but its writers take any positive number (PillowWriter
    # 1000 / fps ms per frame, ffmpeg -r str(fps); matplotlib itself passes 1000. / interval).
    writer = (
        PillowWriter(fps=fps)  # type: ignore[arg-type]
        if suffix == ".gif"
        else FFMpegWriter(fps=fps)  # type: ignore[arg-type]
    )
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=suffix, dir=target.parent)
    os.close(fd)
    try:
        anim.save(tmp, writer=writer, dpi=dpi)
        os.replace(tmp, target)  # the commit point: complete or absent
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
