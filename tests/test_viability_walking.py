"""The walking B-SLIP's viability kernel (slipoc.viability.walking) against independent checks.

Independent of the sweep and the map: each step is run again with a fresh
slipoc.BSLIP (Shahbazi 2017's exact model), next VLOs are put on the grid by a
plain arg-min, and the kernel is compared with its graph definition
(test_viability.graph_kernel), with chains of exact steps from every kernel
state, with an exhaustive search of every action sequence from the states
outside it, with a periodic gait, and with the energy level.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from test_viability import graph_kernel

import slipoc
from slipoc.errors import InvalidParameterError
from slipoc.viability import (
    WalkingTransitionMap,
    kernel_figure,
    viability_kernel,
    walking_transition_map,
)

# Shahbazi 2017 s.6.1's walker; the energy level of the VLO (0.98 m, 1.0 m/s, dy = 0).
WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
ENERGY = WALKER.vlo_energy(0.98, 1.0)
THETA_N = WALKER.neutral_angle(0.98, 1.0)  # the symmetric periodic gait's touchdown angle
HEIGHTS = np.linspace(0.9, 1.0, 11)  # contains 0.98
DY = np.linspace(-0.6, 0.6, 13)  # contains 0
ANGLES = np.sort(np.append(np.linspace(0.1, 0.45, 15), THETA_N))


@pytest.fixture(scope="module")
def exact():
    tm = walking_transition_map(
        WALKER, HEIGHTS, ANGLES, vertical_speeds=DY, energy=ENERGY, workers=1
    )
    return tm, viability_kernel(tm)


def cell(tm: WalkingTransitionMap, y: float, dy: float) -> tuple[int, int] | None:
    """The nearest grid cell of a VLO, or None beyond half a spacing outside the grid."""
    half_y, half_dy = 0.5 * np.diff(tm.heights)[0], 0.5 * np.diff(tm.vertical_speeds)[0]
    if not (tm.heights[0] - half_y <= y <= tm.heights[-1] + half_y):
        return None
    if not (tm.vertical_speeds[0] - half_dy <= dy <= tm.vertical_speeds[-1] + half_dy):
        return None
    return int(np.argmin(abs(tm.heights - y))), int(np.argmin(abs(tm.vertical_speeds - dy)))


@functools.cache  # chains from neighbouring states share their steps
def step(y: float, dy: float, angle: float) -> tuple[str, tuple[float, float, float] | None]:
    """One exact step from the grid VLO (y, dy) on the energy level, by a fresh BSLIP."""
    dx2 = 2 * (ENERGY - 0.5 * WALKER.k * (WALKER.l0 - y) ** 2 - WALKER.m * WALKER.g * y) / 80.0
    dx = np.sqrt(dx2 - dy**2)
    r = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0).step(y, dx, angle, dy)
    v = r.vlo_next
    return r.status, (None if r.status != "ok" or v is None else (v.y, v.dx, v.dy))


def test_the_walking_kernel_is_the_definitions_kernel(exact):
    tm, k = exact
    assert tm.state_shape == (11, 13) and tm.status.shape == (11, 13, 16)
    assert k.iterations >= 2 and 0 < k.states.sum() < tm.non_failing.sum()
    np.testing.assert_array_equal(k.states, graph_kernel(tm))
    assert np.all(k.states[np.unravel_index(tm.next_index[k.pairs], tm.state_shape)])
    assert not np.any(k.pairs & tm.failed)


def test_kernel_states_walk_n_steps_of_the_exact_model_with_grid_actions(exact):
    """From every kernel VLO: 10 exact steps, each with a grid angle that lands in the kernel."""
    tm, k = exact
    for i, j in zip(*np.nonzero(k.states), strict=True):
        y, dy = tm.heights[i], tm.vertical_speeds[j]
        for _ in range(10):
            ahead = None
            for a in tm.angles:  # any grid action whose exact step stays in the kernel
                status, nxt = step(y, dy, float(a))
                c = None if nxt is None else cell(tm, nxt[0], nxt[2])
                if status == "ok" and c is not None and k.states[c]:
                    ahead = c
                    break
            assert ahead is not None, (tm.heights[i], tm.vertical_speeds[j], y, dy)
            y, dy = tm.heights[ahead[0]], tm.vertical_speeds[ahead[1]]


def test_the_kernel_as_a_policy_on_the_continuous_state_mostly_walks_on(exact):
    """Without snapping to the grid: the discretisation's cost, measured (docs/viability.md).

    From every kernel VLO, 20 exact steps; at each actual (off-grid) VLO the angle
    is a viable action of its nearest cell whose exact next VLO's cell is in the
    kernel. On this grid 75 of the 83 kernel states walk all 20 steps; the others fail
    next to the kernel's edge, where the grid's cell centre and the actual state
    take different branches.
    """
    tm, k = exact
    walked = 0
    for i, j in zip(*np.nonzero(k.states), strict=True):
        y, dx, dy = tm.state(int(np.ravel_multi_index((i, j), tm.state_shape)))
        n = 0
        while n < 20:
            c = cell(tm, y, dy)
            nxt = None
            for a in np.flatnonzero(k.pairs[c]) if c is not None else []:
                r = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0).step(y, dx, float(tm.angles[a]), dy)
                d = None if r.status != "ok" else cell(tm, r.vlo_next.y, r.vlo_next.dy)
                if d is not None and k.states[d]:
                    nxt = r.vlo_next
                    break
            if nxt is None:
                break
            y, dx, dy, n = nxt.y, nxt.dx, nxt.dy, n + 1
        walked += n == 20
    assert walked >= 0.85 * k.states.sum()  # 0.90 measured, (walked, int(k.states.sum()))


def test_states_outside_the_kernel_fail_within_its_iterations_whatever_the_actions(exact):
    """Exhaustive: every sequence of grid angles from a non-kernel VLO fails or leaves the grid.

    A state the iteration removes in sweep n has no sequence of n steps that stays
    in the grid, so n_iterations steps bound the search.
    """
    tm, k = exact
    memo: dict[tuple[int, int], set[tuple[int, int]]] = {}

    def successors(c: tuple[int, int]) -> set[tuple[int, int]]:
        if c not in memo:
            out = set()
            for a in tm.angles:
                status, nxt = step(tm.heights[c[0]], tm.vertical_speeds[c[1]], float(a))
                d = None if nxt is None else cell(tm, nxt[0], nxt[2])
                if status == "ok" and d is not None and np.isfinite(tm.state_speeds[d]):
                    out.add(d)
            memo[c] = out
        return memo[c]

    outside = [(int(i), int(j)) for i, j in zip(*np.nonzero(~k.states), strict=True)]
    outside = [c for c in outside if np.isfinite(tm.state_speeds[c])]
    assert len(outside) > 10
    for c in outside:
        frontier = {c}
        for _ in range(k.iterations):
            frontier = set().union(*(successors(d) for d in frontier))
        assert not frontier, (c, frontier)


def test_the_periodic_gait_is_a_viable_pair_onto_its_own_cell(exact):
    tm, k = exact
    i, j = cell(tm, 0.98, 0.0)
    a = int(np.flatnonzero(tm.angles == THETA_N)[0])
    assert tm.next_index[i, j, a] == np.ravel_multi_index((i, j), tm.state_shape)
    assert k.states[i, j] and k.pairs[i, j, a]


def test_every_next_vlo_of_the_lossless_walker_lies_on_the_energy_level(exact):
    tm, _ = exact
    ok = ~tm.failed
    y, dx, dy = (tm.next_state[ok][:, n] for n in range(3))
    e = 0.5 * 80.0 * (dx**2 + dy**2) + 0.5 * 16500.0 * (1.0 - y) ** 2 + 80.0 * 9.81 * y
    np.testing.assert_allclose(e, ENERGY, rtol=1e-6)
    assert ok.sum() > 20
    # A vertical speed beyond the level's kinetic energy (40 J at 0.98 m) holds no VLO.
    tm2 = walking_transition_map(
        WALKER, [0.98], [THETA_N], vertical_speeds=[0.0, 1.5], energy=ENERGY, workers=1
    )
    assert tm2.status[0, :, 0].tolist() == ["ok", "infeasible_state"]
    assert np.isnan(tm2.state_speeds[0, 1]) and tm2.next_index[0, 1, 0] == -1


def test_the_full_state_grid_keeps_the_forward_speed_axis():
    tm = walking_transition_map(
        slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=30.0),
        [0.94, 0.97, 1.0],
        [0.2, 0.3],
        vertical_speeds=[-0.2, 0.0, 0.2],
        speeds=[0.9, 1.1],
        workers=1,
    )
    assert tm.state_shape == (3, 2, 3) and tm.next_state.shape == (3, 2, 3, 2, 3)
    i = np.ravel_multi_index((1, 1, 2), tm.state_shape)
    assert tm.state(int(i)) == (0.97, 1.1, 0.2)
    status, nxt = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=30.0).step(0.97, 1.1, 0.3, 0.2), None
    assert tm.status[1, 1, 2, 1] == status.status
    if status.status == "ok":
        nxt = status.vlo_next
        np.testing.assert_allclose(tm.next_state[1, 1, 2, 1], [nxt.y, nxt.dx, nxt.dy], rtol=1e-12)
    k = viability_kernel(tm)
    assert k.states.shape == (3, 2, 3)
    fig = kernel_figure(tm, k)
    assert fig.axes[0].get_ylabel() == "VLO vertical speed [m/s]"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"heights": [0.9, 1.1]}, "heights"),  # above l0: no VLO
        ({"angles": [0.0, 0.3]}, "angles"),
        ({"angles": [0.3, 0.2]}, "angles"),
        ({"speeds": [1.0]}, "speeds"),  # both speeds and energy
        ({"energy": None}, "speeds"),  # neither
        ({"method": "geyer"}, "method"),
        ({"energy": 100.0}, "energy"),  # below every grid VLO
    ],
)
def test_bad_walking_maps_are_named_errors(kwargs, match):
    args = {
        "heights": [0.95, 1.0],
        "angles": [0.2, 0.3],
        "vertical_speeds": [0.0],
        "energy": ENERGY,
        "workers": 1,
    }
    args.update(kwargs)
    with pytest.raises(InvalidParameterError, match=match):
        walking_transition_map(WALKER, **args)


def test_the_reduction_is_refused_for_a_damped_walker():
    with pytest.raises(InvalidParameterError, match="lossless"):
        walking_transition_map(
            slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0, b=30.0),
            [0.95, 1.0],
            [0.2, 0.3],
            vertical_speeds=[0.0],
            energy=ENERGY,
            workers=1,
        )
    with pytest.raises(InvalidParameterError, match="BSLIP"):
        walking_transition_map(
            slipoc.SLIP(m=80.0, k=16500.0, l0=1.0), [0.9], [0.2], energy=1.0, vertical_speeds=[0.0]
        )


def test_the_walking_figure_draws_the_kernel_over_height_and_vertical_speed(exact):
    tm, k = exact
    fig = kernel_figure(tm, k)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "VLO height [m]" and "E_v" in ax.get_title()
    assert ax.collections  # the heat map, and the boundary's contour
