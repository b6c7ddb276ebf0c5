"""Viability kernels and regions of attraction (slipoc.viability) against independent checks.

The kernel is checked against its definition with a graph algorithm of its own
(a state is viable iff a path of non-failing strides from it reaches a cycle),
against single exact strides run outside the sweep, against a periodic gait
(slipoc.SLIP.periodic_gait) and against the same study on an analytic map.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

import slipoc
from slipoc.errors import InvalidParameterError
from slipoc.viability import (
    Kernel,
    TransitionMap,
    kernel_figure,
    nearest_cell,
    region_of_attraction,
    roa_figure,
    transition_map,
    viability_kernel,
)

# A lossless leg in the range of Heim 2019's SLIP (k l0 / (m g) ~ 10); the
# fixed-energy reduction of the state to the apex height.
LEG = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
ENERGY = LEG.energy(1.0, 5.0)
HEIGHTS = np.linspace(0.3, 2.3, 81)
ANGLES = np.radians(np.linspace(0.0, 70.0, 36))


@pytest.fixture(scope="module")
def exact():
    tm = transition_map(LEG, HEIGHTS, ANGLES, energy=ENERGY, method="exact", workers=1)
    return tm, viability_kernel(tm)


def graph_kernel(tm: TransitionMap) -> np.ndarray:
    """The states from which some path of in-grid, non-failing strides reaches a cycle."""
    idx = tm.next_index.reshape(-1, tm.next_index.shape[-1])
    n = idx.shape[0]
    src, dst = np.nonzero(idx >= 0)
    g = csr_matrix((np.ones(len(src)), (src, idx[src, dst])), shape=(n, n))
    _, label = connected_components(g, directed=True, connection="strong")
    sizes = np.bincount(label)
    on_cycle = (sizes[label] > 1) | (g.diagonal() > 0)
    viable = np.zeros(n, bool)
    reverse = g.T.tocsr()
    for s in np.flatnonzero(on_cycle):  # everything that reaches a cycle node
        viable[breadth_first_order(reverse, s, directed=True, return_predecessors=False)] = True
    return viable.reshape(tm.state_shape)


def test_the_kernel_is_the_definitions_kernel_and_inside_the_non_failing_set(exact):
    tm, k = exact
    assert k.iterations >= 2  # the grid is chosen so that the first sweep removes states
    assert 0 < k.states.sum() < tm.non_failing.sum()
    assert not np.any(k.states & ~tm.non_failing)
    np.testing.assert_array_equal(k.states, graph_kernel(tm))
    # Closed: every kernel state has a viable pair, and a viable pair lands in the kernel.
    assert np.all(k.pairs.any(axis=-1) == k.states)
    assert np.all(k.states[tm.next_index[k.pairs]])
    assert not np.any(k.pairs & tm.failed)


def test_the_reduction_keeps_each_next_apex_on_the_energy_level(exact):
    tm, _ = exact
    ok = ~tm.failed
    y, v = tm.next_state[ok][:, 0], tm.next_state[ok][:, 1]
    e = LEG.m * LEG.g * y + 0.5 * LEG.m * v**2
    np.testing.assert_allclose(e, ENERGY, rtol=1e-6)


def test_kernel_states_have_an_action_that_stays_in_the_kernel_on_single_exact_strides(exact):
    tm, k = exact
    rng = np.random.default_rng(0)
    for s in rng.choice(np.flatnonzero(k.states), 15, replace=False):
        y, v = tm.state(int(s))
        stays = False
        for a in np.flatnonzero(k.pairs[s]):
            r = LEG.stride(y, v, float(tm.angles[a]))
            cell = nearest_cell(tm.heights, np.array([r.apex.y]))[0]
            stays |= r.status == "ok" and cell >= 0 and bool(k.states[cell])
        assert stays, (y, v)


def test_a_periodic_gait_lies_in_the_kernel(exact):
    tm, k = exact
    pg = LEG.periodic_gait(1.0, 5.0, method="exact")
    assert pg.status == "ok"
    cell = nearest_cell(tm.heights, np.array([1.0]))[0]
    action = nearest_cell(tm.angles, np.array([pg.inputs["touchdown_angle"]]))[0]
    assert k.states[cell] and k.pairs[cell, action]


def test_the_kernel_on_the_improved_map_where_it_is_accurate_agrees_with_the_exact_one():
    # Ankarali 2010's stiff leg (k l0 / (m g) = 153), where Ankarali 2010's maps are made for.
    # Measured on this grid (docs/viability.md): the improved map's next apex height is
    # within 2.7 mm of the exact one (median 0.9 mm); statuses and viable pairs agree on
    # 99.8 % of the 861 pairs.
    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.0)
    e = leg.energy(1.2, 3.0)
    ys, th = np.linspace(0.8, 1.65, 41), np.radians(np.linspace(0.0, 40.0, 21))
    tm = transition_map(leg, ys, th, energy=e, workers=1)
    tm_map = transition_map(leg, ys, th, energy=e, method="improved", workers=1)
    ok = ~tm.failed & ~tm_map.failed
    dy = np.abs(tm.next_state[ok][:, 0] - tm_map.next_state[ok][:, 0])
    assert np.median(dy) < 2e-3 and dy.max() < 5e-3, (np.median(dy), dy.max())
    assert (tm.status == tm_map.status).mean() >= 0.99
    k, k_map = viability_kernel(tm), viability_kernel(tm_map)
    assert (k.pairs == k_map.pairs).mean() >= 0.99
    np.testing.assert_array_equal(k.states, k_map.states)


def test_on_a_soft_leg_the_maps_kernel_still_differs_only_near_its_boundary(exact):
    tm, k = exact
    tm_map = transition_map(LEG, HEIGHTS, ANGLES, energy=ENERGY, method="improved", workers=1)
    k_map = viability_kernel(tm_map)
    # At k l0 / (m g) = 10 the map is far from the exact stride (median next-height error
    # 0.3 m, measured), yet the kernels agree on 78 of the 81 heights (measured); the
    # disagreeing heights are next to the kernel's edge.
    differ = np.flatnonzero(k.states != k_map.states)
    assert len(differ) <= 6
    edge = np.flatnonzero(np.diff(k.states.astype(int)) != 0)
    assert all(np.min(np.abs(edge - d)) <= 3 for d in differ), (differ, edge)


def test_the_iteration_needs_as_many_sweeps_as_the_longest_path_to_failure():
    # Hand-built: 0 -> 1 -> 2 -> fails; 3 <-> 4; 5 -> 3. The kernel is {3, 4, 5}.
    nxt = np.array([[1], [2], [-1], [4], [3], [3]])
    status = np.where(nxt >= 0, "ok", "fell").astype(object)
    tm = TransitionMap(
        np.arange(6.0), None, np.zeros(1), 1.0, status, np.zeros((6, 1, 2)), nxt, "x", (1, 1)
    )
    k = viability_kernel(tm)
    assert isinstance(k, Kernel)
    np.testing.assert_array_equal(k.states, [False, False, False, True, True, True])
    # The start already drops 2 (no non-failing action); sweeps remove 1, then 0, and the
    # third sees no change.
    assert k.iterations == 3
    np.testing.assert_array_equal(viability_kernel(tm, max_iter=1).states, [1, 0, 0, 1, 1, 1])


def test_the_two_dimensional_state_keeps_the_speed_axis():
    leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
    tm = transition_map(
        leg, [0.9, 1.0, 1.1], np.radians([30, 37, 44]), speeds=[4.0, 5.0], workers=1
    )
    assert tm.state_shape == (3, 2) and tm.next_index.shape == (3, 2, 3)
    y, v = tm.state(3)
    assert (y, v) == (1.0, 5.0)
    r = leg.stride(1.0, 5.0, float(np.radians(37)))
    np.testing.assert_allclose(tm.next_state[1, 1, 1], [r.apex.y, r.apex.dx], rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"energy": 500.0, "speeds": [1.0]},  # both
        {},  # neither
        {"energy": 1.0},  # no apex on the level
        {"speeds": [2.0, 1.0]},  # not increasing
        {"speeds": [1.0], "method": "euler"},
    ],
)
def test_bad_transition_maps_are_named_errors(kwargs):
    with pytest.raises(InvalidParameterError):
        transition_map(LEG, [1.0, 1.1], [0.3], workers=1, **kwargs)


def test_the_reduction_is_refused_for_a_damped_leg():
    with pytest.raises(InvalidParameterError, match="lossless"):
        transition_map(LEG.replace(b=10.0), [1.0], [0.3], energy=ENERGY, workers=1)


# -- regions of attraction ----------------------------------------------------------------

DAMPED = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
TARGET = (1.7, 3.5)


@pytest.fixture(scope="module")
def deadbeat():
    return region_of_attraction(
        DAMPED,
        [0.8, 1.0, 1.7, 2.5],
        [0.2, 1.0, 3.5, 12.0],
        n_strides=5,
        controller="damped",
        target=TARGET,
        tolerance=(0.01, 0.01),
        workers=1,
    )


def test_the_deadbeat_region_holds_the_target_and_matches_single_closed_loops(deadbeat):
    roa = deadbeat
    assert roa.inside[2, 2]  # the target itself
    assert 0 < roa.inside.sum() < roa.inside.size
    # The grid holds gait failures (no touchdown from 0.8 m, backward at 12 m/s from 1 m)
    # and completed runs still off target (0.2 m/s).
    status = roa.columns["status"].reshape(roa.inside.shape)
    assert status[0, 0] != "ok" and status[1, 3] != "ok" and status[2, 0] == "ok"
    assert not roa.inside[2, 0]
    c = slipoc.control.DeadbeatController(DAMPED, "damped")
    for i, j in [(0, 0), (1, 3), (2, 0), (3, 1), (2, 2)]:
        run = c.run(5, roa.heights[i], roa.speeds[j], TARGET)
        e = run.errors()
        inside = run.ok and len(e) == 5 and bool(np.all(np.abs(e[-1]) <= 0.01))
        assert roa.inside[i, j] == inside


def test_fixed_inputs_survival_matches_chained_strides():
    leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
    th = LEG.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    ys, vs = [0.95, 1.0, 1.2], [4.0, 5.0, 6.0]
    roa = region_of_attraction(
        leg, ys, vs, n_strides=4, criterion="survive", touchdown_angle=th, workers=1
    )
    for i, y0 in enumerate(ys):
        for j, v0 in enumerate(vs):
            y, v, ok = y0, v0, True
            for _ in range(4):
                s = leg.stride(y, v, th)
                if s.status != "ok":
                    ok = False
                    break
                y, v = s.apex.y, s.apex.dx
            assert roa.inside[i, j] == ok
    assert roa.inside[1, 1]  # the periodic gait's own apex


@pytest.mark.parametrize(
    "kwargs",
    [
        {"criterion": "stable", "touchdown_angle": 0.3, "target": TARGET},
        {"controller": "damped", "touchdown_angle": 0.3, "target": TARGET},
        {"controller": "damped"},  # no target
        {"touchdown_angle": 0.3},  # the "target" criterion without a target
        {"touchdown_angle": 0.3, "target": TARGET, "tolerance": (0.0, 0.1)},
    ],
)
def test_bad_regions_of_attraction_are_named_errors(kwargs):
    with pytest.raises(InvalidParameterError):
        region_of_attraction(DAMPED, [1.5], [3.0], n_strides=2, workers=1, **kwargs)


def test_figures_draw_the_boundary(exact, deadbeat):
    tm, k = exact
    fig = kernel_figure(tm, k)
    assert fig.axes[0].collections and len(fig.axes[0].collections) >= 2  # mesh and contour
    fig = roa_figure(deadbeat, mark=TARGET)
    assert len(fig.axes[0].collections) >= 2
