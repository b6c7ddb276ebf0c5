"""The papers' figures (slipoc.figures) draw what they are given: one panel per quantity,
the points of the rows they are given and nothing else."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from slipoc.figures.flat import fig4, fig5, fig6, fig7
from slipoc.figures.running import damping_figure
from slipoc.figures.walking import fig9a_figure, fig9b_figure, fig10_figure


def test_damping_figure_draws_one_error_bar_line_per_map():
    rows = [
        {
            "map": m,
            "zeta0": z,
            **{f"{s}_{k}": 0.1 for s in ("mean", "std") for k in ("err_speed", "err_height")},
        }
        for m in ("geyer", "damped")
        for z in (0.0, 0.3)
    ]
    fig = damping_figure(rows)
    assert len(fig.axes) == 2
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == [
        "geyer map",
        "damped map",
    ]


def test_levels_figures_mark_only_the_selected_points():
    rows = [
        {"energy": 806.0, "y": 0.9, "dx": 1.0, "uncontrolled_stable": 1, "controlled_stable": 1},
        {"energy": 806.0, "y": 0.95, "dx": 0.8, "uncontrolled_stable": 0, "controlled_stable": 1},
        {
            "energy": 806.0,
            "y": 0.99,
            "dx": math.nan,
            "uncontrolled_stable": 0,
            "controlled_stable": 0,
        },
    ]
    ax = fig9a_figure(rows, (806.0,), 50).axes[0]
    level, uncontrolled, controlled = ax.get_lines()
    assert list(level.get_xdata()) == [0.9, 0.95]  # the unreachable height is not on the level
    assert list(uncontrolled.get_xdata()) == [0.9] and list(controlled.get_xdata()) == [0.9, 0.95]
    points = [{**r, "xi_max": xi} for r, xi in zip(rows[:2], (0.1, math.nan), strict=True)]
    ax = fig10_figure(points, (806.0,), (0.05, 0.1)).axes[0]
    assert [list(line.get_xdata()) for line in ax.get_lines()[1:]] == [[], [0.9]]


def test_fig9b_draws_the_controlled_walk_and_the_constant_angle():
    def walked(angles):
        events = [SimpleNamespace(y=0.9 + 0.01 * i) for i in range(len(angles) + 1)]
        inputs = [{"touchdown_angle": a} for a in angles]
        return SimpleNamespace(run=SimpleNamespace(events=events, inputs=inputs))

    fig = fig9b_figure(walked([0.3, 0.31]), walked([0.35]), 70.0)
    heights, angles = fig.axes
    assert [len(line.get_xdata()) for line in heights.get_lines()] == [3, 2]
    assert np.allclose(angles.get_lines()[1].get_ydata(), [90 - math.degrees(0.35)])
    assert len(fig9b_figure(walked([0.3]), None, math.nan).axes[0].get_lines()) == 1


def test_flat_figures_one_panel_per_case():
    hs, vs = np.array([1.0, 2.0]), np.array([3.0, 4.0, 5.0])
    g = np.array(np.meshgrid([0, 1], [0, 1], hs, vs, indexing="ij")).reshape(4, -1)
    cols = {"controller": g[0], "after": g[1], "converged": (g[2] > 1).astype(float)}
    cols["acc_error"] = g[3] * 0.1
    assert len(fig4(cols, hs, vs, (1.02, 4.5)).axes) == 2
    assert len(fig5(cols, hs, vs, (1.02, 4.5)).axes) == 6  # three maps and their colour bars
    apex = [{"t": 0.0, "x": 0.0, "y": 1.8, "dx": 4.0}, {"t": 1.0, "x": 4.0, "y": 1.1, "dx": 4.4}]
    db = SimpleNamespace(apex=apex, status="ok")
    assert len(fig6(None, apex, db, (1.02, 4.5)).axes) == 2
    levels = np.array([0.1, 0.2])
    noise = {"receding": np.array([0, 0, 1, 1]), "noise": np.array([0.1, 0.2, 0.1, 0.2])}
    noise.update({k: np.ones(4) for k in ("y_mean", "y_std", "v_mean", "v_std")})
    assert len(fig7(noise, levels, (1.02, 4.5)).axes) == 2


def test_closed_loop_figure_draws_each_controller_against_the_target():
    from slipoc.figures.closed_loop import closed_loop_figure

    def run(ys):
        events = [SimpleNamespace(y=y, dx=3.0) for y in ys]
        return SimpleNamespace(run=SimpleNamespace(events=events))

    fig = closed_loop_figure({"a": run([1.0, 1.1]), "b": run([1.0])}, [(1.2, 3.0)])
    height = fig.axes[0]
    assert [list(line.get_ydata()) for line in height.get_lines()[1:]] == [[1.0, 1.1], [1.0]]
