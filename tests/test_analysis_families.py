"""slipoc.analysis: gait families by continuation, and the self-stable region (Seyfarth 2002).

The references are independent of the continuation: fixed points found point-wise by the
bracketing scan at the branch's parameter values, the scan's emptiness past a fold, the damped
map's Newton fixed point, and brute-force survival of perturbed apexes on the exact model.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from test_analysis import DAMPED, LOSSLESS, SEYFARTH_ENERGY, TH68, InvalidParameterError

from slipoc import analysis as an
from slipoc.analysis import ReturnMap, continue_branch, fixed_points_at_energy


@pytest.fixture(scope="module")
def angle_branch():
    """The stable exact gait at 68 deg continued towards flatter legs, through its fold."""
    rm = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    return rm, continue_branch(rm, "touchdown_angle", low, direction=1, max_points=25)


def test_continuation_reproduces_pointwise_fixed_points(angle_branch):
    rm, br = angle_branch
    assert len(br) == 25 and br.status == "max_points"
    for i in (3, 9, 15, 24):
        th = br.values[i]
        points = fixed_points_at_energy(rm, SEYFARTH_ENERGY, {"touchdown_angle": th})
        assert points, th
        dist = min(abs(p.apex[0] - br.apex[i, 0]) for p in points)
        assert dist < 1e-8, (i, dist)
        match = min(points, key=lambda p: abs(p.apex[0] - br.apex[i, 0]))
        assert abs(match.multipliers[0] - br.multipliers[i, 0]) < 1e-6


def test_the_fold_is_found_where_the_two_gaits_meet(angle_branch):
    rm, br = angle_branch
    assert len(br.folds) == 1
    i = br.folds[0]
    th_fold = br.values[i - 1 : i + 1].max()  # the turning point lies at the largest angle
    assert np.all(br.values <= th_fold + 1e-12)
    # the multiplier passes +1 there (a saddle-node): stable before, unstable after
    assert br.stable[0] and not br.stable[-1]
    assert br.multipliers[i - 1, 0] < 1.2 and br.multipliers[i, 0] > 0.8
    assert i in br.stability_changes or i - 1 in br.stability_changes
    # the interpolated fold: past it there is no gait at all, just before it there are two
    (fold,) = br.fold_values
    assert th_fold <= fold < th_fold + 0.01
    past = fixed_points_at_energy(rm, SEYFARTH_ENERGY, {"touchdown_angle": fold + 0.002})
    before = fixed_points_at_energy(rm, SEYFARTH_ENERGY, {"touchdown_angle": fold - 0.002})
    assert past == [] and len(before) == 2


def test_a_flip_is_marked_where_the_multiplier_passes_minus_one():
    rm = ReturnMap(LOSSLESS, "geyer", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    br = continue_branch(rm, "touchdown_angle", low, direction=-1, max_points=15)
    (i,) = br.stability_changes[:1]
    assert br.multipliers[i - 1, 0] > -1 > br.multipliers[i, 0]
    assert br.folds == []


def test_a_branch_that_leaves_the_domain_ends_with_the_strides_reason():
    """Steeper legs push the stable gait's apex down onto the touchdown height: no touchdown."""
    rm = ReturnMap(LOSSLESS, "geyer", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    br = continue_branch(rm, "touchdown_angle", low, direction=-1, max_points=200)
    assert br.status == "left_domain"
    assert "no_touchdown" in br.reason
    gap = br.apex[-1, 0] - LOSSLESS.l0 * np.cos(br.values[-1])
    assert 0 <= gap < 1e-4


def test_damped_family_along_decompression_stiffness_is_made_of_fixed_points():
    rm, start = an.floquet.periodic_gait(DAMPED, 1.0, 5.0, "damped")
    br = continue_branch(rm, "decompression_stiffness", start, direction=1, max_points=12)
    assert br.multipliers.shape == (12, 2) and not br.reduced
    assert np.all(np.diff(br.values) > 0)
    for i in (4, 11):
        kd = {"decompression_stiffness": br.values[i]}
        p = an.fixed_point(rm, br.apex[i] + [0.01, -0.01], kd)
        assert p.ok and np.allclose(p.apex, br.apex[i], atol=1e-7)
        assert np.allclose(np.sort(np.abs(p.multipliers)), np.sort(np.abs(br.multipliers[i])))
    assert br.stable[0] and br.stability_changes  # more k_d: the gait loses stability


def test_branch_bounds_and_plot():
    rm = ReturnMap(LOSSLESS, "geyer", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    br = continue_branch(rm, "k", low, bounds=(15000.0, 25000.0), max_points=200)
    assert br.status == "reached_bound"
    assert np.all((br.values >= 15000.0) & (br.values <= 25000.0))
    fig = br.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"parameter": "stiffness"}, "parameter"),
        ({"parameter": "b"}, "parameter"),  # a lossless energy map cannot change its damping
        ({"direction": 0}, "direction"),
        ({"bounds": (0.5, 0.1)}, "bounds"),
        ({"bounds": (0.5, 0.9)}, "bounds"),  # the start is outside
        ({"step": -1.0}, "step"),
    ],
)
def test_continuation_refuses_bad_input_by_name(kwargs, name):
    rm = ReturnMap(LOSSLESS, "geyer", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    args = {"parameter": "touchdown_angle", **kwargs}
    with pytest.raises(InvalidParameterError) as err:
        continue_branch(rm, args.pop("parameter"), low, **args)
    assert err.value.name == name


def test_the_stable_region_agrees_with_brute_force_on_the_exact_model():
    """Multipliers on a 5 x 5 grid against perturbed apexes run for 100 exact strides."""
    angles, ks = [66.0, 67.0, 68.0, 69.0, 72.0], [10000.0, 15000.0, 20000.0, 30000.0, 40000.0]
    region = an.stable_region(angles, ks)
    assert region.multiplier.shape == (5, 5)
    assert 2 <= region.stable.sum() <= 20  # both kinds of cells are tested
    for i, k in enumerate(ks):
        for j, a in enumerate(angles):
            mu = region.multiplier[i, j]
            if np.isfinite(mu) and abs(abs(mu) - 1) < 0.05:
                continue  # too close to the boundary for 100 strides to decide
            assert an.brute_force_stable(a, k) == bool(region.stable[i, j]), (a, k, mu)
    # the 68 deg, 20 kN/m gait at 5 m/s and 1 m is stable; flat legs at 66 deg have no gait
    assert region.stable[2, 2] and region.n_fixed[2, 0] == 0
    fig = region.plot()
    assert isinstance(fig, Figure)


@pytest.mark.slow
def test_the_region_has_a_minimum_speed_and_widens_with_speed():
    """Seyfarth 2002's abstract: self-stability needs a minimum speed, and with increasing speed
    the leg adjustment becomes less critical (more stable cells at 1 m apex height)."""
    angles, ks = np.arange(56.0, 80.1, 2.0), np.arange(10000.0, 50001.0, 10000.0)
    counts = {
        v: int(an.stable_region(angles, ks, energy=80 * 9.81 + 40 * v**2).stable.sum())
        for v in (3.0, 5.0, 7.0)
    }
    assert counts[3.0] == 0 < counts[5.0] < counts[7.0], counts


@pytest.mark.parametrize("direction", [-1, 1])
def test_the_energy_family_has_a_minimum_energy_and_matches_pointwise_gaits(direction):
    """At 68 deg and 20 kN/m the stable gait exists above a fold in the energy (the minimum
    speed of Seyfarth 2002) and loses stability in a flip at higher energy."""
    rm = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68)
    low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    br = continue_branch(rm, "energy", low, direction=direction, max_points=30)
    assert br.reduced and br.values[0] == SEYFARTH_ENERGY
    for i in (len(br) // 2, len(br) - 1):
        points = fixed_points_at_energy(rm, br.values[i])
        assert min(abs(p.apex[0] - br.apex[i, 0]) for p in points) < 1e-8
    (i,) = br.stability_changes[:1]
    if direction < 0:  # the fold, where the stable and the unstable gait meet
        (fold,) = br.fold_values
        assert 1500 < fold < SEYFARTH_ENERGY
        assert fixed_points_at_energy(rm, fold - 2.0) == []
        assert len(fixed_points_at_energy(rm, fold + 2.0)) == 2
    else:  # the flip
        assert br.folds == [] and br.multipliers[i - 1, 0] > -1 > br.multipliers[i, 0]
