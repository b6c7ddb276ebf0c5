"""Periodic walking gaits of the bipedal SLIP and their Floquet multipliers.

Shahbazi 2017's walker (m = 80 kg, k = 16.5 kN/m, l0 = 1 m, as in
problems/walking_simulation.toml). Two gaits of the lossless walker found by a scan
of the VLO (height, speed) plane: at (0.99 m, 1.2 m/s) the non-trivial multipliers
are a complex pair of modulus 0.883 (stable); at (0.98 m, 1.0 m/s) they are 0.423 and
1.178 (a saddle, unstable). The multipliers are checked against the eigenvalues of
central differences of the exact step at rtol 1e-13, independent of the sensitivities
through the events, and the stability verdicts against many steps of the exact
walker from a perturbed VLO.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.analysis import (
    WalkingGait,
    walking_branch,
    walking_fixed_point,
    walking_periodic_gait,
)
from slipoc.analysis.walking import vlo_map

STABLE = (0.99, 1.2)
UNSTABLE = (0.98, 1.0)


@pytest.fixture(scope="module")
def walker() -> slipoc.BSLIP:
    return slipoc.BSLIP(80.0, 16500.0, 1.0, rtol=1e-13, atol=1e-15)


@pytest.fixture(scope="module")
def gaits(walker: slipoc.BSLIP) -> dict[tuple[float, float], WalkingGait]:
    return {vlo: walking_periodic_gait(walker, *vlo) for vlo in (STABLE, UNSTABLE)}


def _next(walker: slipoc.BSLIP, x, theta: float, method: str = "exact", **kw) -> np.ndarray:
    r = walker.step(x[0], x[1], theta, x[2], method, **kw)
    assert r.ok, r.reason
    return np.array([r.vlo_next.y, r.vlo_next.dx, r.vlo_next.dy])


def _reduced_fd(walker: slipoc.BSLIP, gait: WalkingGait, method: str, h: float) -> np.ndarray:
    """Central differences of the fixed-energy map (y, dy) -> (y', dy') through BSLIP.step."""
    theta, E = gait.inputs["touchdown_angle"], gait.energy
    z0 = np.array([gait.vlo[0], gait.vlo[2]])
    D = np.zeros((2, 2))
    for j in range(2):
        cols = []
        for s in (1, -1):
            z = z0.copy()
            z[j] += s * h
            x = (z[0], walker.level_speed(E, z[0], z[1]), z[1])
            cols.append(_next(walker, x, theta, method)[[0, 2]])
        D[:, j] = (cols[0] - cols[1]) / (2 * h)
    return D


def _sorted(ev: np.ndarray) -> np.ndarray:
    return np.array(sorted(ev, key=lambda c: (round(c.real, 6), c.imag)))


@pytest.mark.parametrize("vlo", [STABLE, UNSTABLE])
def test_the_gait_maps_to_itself_on_the_exact_walker(walker, gaits, vlo):
    gait = gaits[vlo]
    assert gait.ok, gait.reason
    assert gait.reduced and gait.method == "exact"
    x = np.array(gait.vlo)
    assert x[:2] == pytest.approx(vlo, abs=0)  # the target VLO is kept
    assert abs(x[2]) < 1e-9  # the symmetric step: dy = 0 at the VLO
    assert np.max(np.abs(_next(walker, x, gait.inputs["touchdown_angle"]) - x)) < 1e-11
    # the touchdown angle is the symmetric step's (an independent root search)
    assert gait.inputs["touchdown_angle"] == pytest.approx(walker.neutral_angle(*vlo), abs=1e-9)


@pytest.mark.parametrize("vlo", [STABLE, UNSTABLE])
def test_multipliers_are_the_eigenvalues_of_central_differences(walker, gaits, vlo):
    gait = gaits[vlo]
    fd = np.linalg.eigvals(_reduced_fd(walker, gait, "exact", 2e-6))
    np.testing.assert_allclose(_sorted(gait.multipliers), _sorted(fd), rtol=1e-6)


@pytest.mark.parametrize("vlo", [STABLE, UNSTABLE])
def test_the_lossless_walkers_trivial_multiplier_is_one(gaits, vlo):
    gait = gaits[vlo]
    ev = gait.eigenvalues
    trivial = ev[np.argmin(np.abs(ev - 1))]
    assert abs(trivial - 1) < 1e-9
    # the other two eigenvalues of the 3-D map are the reduced map's multipliers
    rest = np.delete(ev, np.argmin(np.abs(ev - 1)))
    np.testing.assert_allclose(_sorted(rest), _sorted(gait.multipliers), rtol=1e-9)


def test_stability_verdicts(gaits):
    stable, unstable = gaits[STABLE], gaits[UNSTABLE]
    assert stable.stable and np.all(np.abs(stable.multipliers) < 0.9)
    assert np.iscomplexobj(stable.multipliers) and abs(stable.multipliers[0].imag) > 0.5
    assert not unstable.stable
    assert np.max(np.abs(unstable.multipliers)) == pytest.approx(1.1776, abs=1e-3)


def _distances(walker: slipoc.BSLIP, gait: WalkingGait, n: int, dy: float) -> np.ndarray:
    """Max-norm distance of each VLO from the gait's, starting ``dy`` below it at E_v."""
    y0 = gait.vlo[0] - dy
    run = walker.simulate(
        n, y0, walker.level_speed(gait.energy, y0, 0.0), gait.inputs["touchdown_angle"]
    )
    assert run.ok, run.reason
    x = np.array([(r.vlo_next.y, r.vlo_next.dx, r.vlo_next.dy) for r in run.results])
    return np.max(np.abs(x - np.array(gait.vlo)), axis=1)


def test_brute_force_a_stable_gait_returns_an_unstable_one_diverges(walker, gaits):
    d = _distances(walker, gaits[STABLE], 200, 2e-4)
    assert d[-1] < 1e-9 and d[-1] < 1e-6 * d[0]  # |mu| = 0.883: 0.883^200 ~ 1e-11
    d = _distances(walker, gaits[UNSTABLE], 80, 1e-7)
    assert d.max() > 1e4 * d[0]  # grows until the walk leaves the saddle's neighbourhood
    # at the rate of the unstable multiplier 1.178 while the deviation is small
    assert (d[30] / d[10]) ** (1 / 20) == pytest.approx(1.1776, abs=0.01)


def test_fixed_point_at_a_touchdown_angle_from_a_perturbed_guess(walker, gaits):
    gait = gaits[STABLE]
    theta = gait.inputs["touchdown_angle"]
    guess = (gait.vlo[0] + 2e-3, gait.vlo[1], 0.02)
    fp = walking_fixed_point(walker, theta, guess, energy=gait.energy)
    assert fp.ok and fp.reduced, fp.reason
    np.testing.assert_allclose(fp.vlo, gait.vlo, atol=1e-10)
    np.testing.assert_allclose(_sorted(fp.multipliers), _sorted(gait.multipliers), rtol=1e-8)


def test_periodic_gait_from_a_given_touchdown_angle(walker, gaits):
    """Started 0.01 rad off the neutral angle, Newton on (theta, dy) finds the same gait."""
    gait = gaits[STABLE]
    again = walking_periodic_gait(
        walker, *STABLE, touchdown_angle=gait.inputs["touchdown_angle"] + 0.01
    )
    assert again.ok and again.iterations > 1, again.reason
    assert again.inputs["touchdown_angle"] == pytest.approx(
        gait.inputs["touchdown_angle"], abs=1e-10
    )
    assert abs(again.vlo[2]) < 1e-9


def test_damped_walker_with_a_stiffness_update_has_isolated_gaits(walker, gaits):
    """Damping (zeta 0.005) and Shahbazi 2017 (63)'s update k' = 17 kN/m restore the
    energy: a 3-D fixed point with three multipliers, checked by central differences."""
    damped = walker.replace(b=2 * 0.005 * math.sqrt(80.0 * 16500.0))
    theta = gaits[STABLE].inputs["touchdown_angle"]
    fp = walking_fixed_point(damped, theta, gaits[STABLE].vlo, stiffness_update=17000.0)
    assert fp.ok and not fp.reduced, fp.reason
    x = np.array(fp.vlo)
    assert np.max(np.abs(_next(damped, x, theta, stiffness_update=17000.0) - x)) < 1e-11
    h, D = 2e-6, np.zeros((3, 3))
    for j in range(3):
        e = np.eye(3)[j] * h
        D[:, j] = (
            _next(damped, x + e, theta, stiffness_update=17000.0)
            - _next(damped, x - e, theta, stiffness_update=17000.0)
        ) / (2 * h)
    np.testing.assert_allclose(_sorted(fp.multipliers), _sorted(np.linalg.eigvals(D)), rtol=1e-6)
    assert fp.stable and len(fp.multipliers) == 3


@pytest.mark.parametrize("method", ["um", "pb"])
def test_analytic_maps_gaits_and_their_ad_multipliers(walker, method):
    gait = walking_periodic_gait(walker, *STABLE, method=method)
    assert gait.ok and gait.method == method, gait.reason
    x = np.array(gait.vlo)
    theta = gait.inputs["touchdown_angle"]
    assert np.max(np.abs(_next(walker, x, theta, method) - x)) < 1e-10
    # the closed forms are smooth: central differences at 1e-6 agree with AD to ~1e-8
    fd = np.linalg.eigvals(_reduced_fd(walker, gait, method, 1e-6))
    np.testing.assert_allclose(_sorted(gait.multipliers), _sorted(fd), rtol=1e-6)
    ev = gait.eigenvalues
    assert np.min(np.abs(ev - 1)) < 1e-9  # the maps conserve E_v too
    # the maps approximate the exact walker's gait (Shahbazi 2017 s.6)
    exact = walking_periodic_gait(walker, *STABLE)
    assert theta == pytest.approx(exact.inputs["touchdown_angle"], abs=0.01)
    assert gait.stable


def test_no_gait_is_a_result_with_a_reason(walker):
    # theta = 0.05: the swing leg reaches the ground above the VLO height, no step
    fp = walking_fixed_point(walker, 0.05, (0.99, 1.2, 0.0))
    assert fp.status == "failed" and not fp.ok and not fp.stable
    assert "does not complete a step" in fp.reason
    assert np.all(np.isnan(fp.multipliers))


def test_bad_input_is_a_named_error(walker):
    Err = slipoc.InvalidParameterError
    with pytest.raises(Err, match="vlo_height"):
        walking_periodic_gait(walker, 1.01, 1.0)  # above l0
    with pytest.raises(Err, match="vlo_height"):
        walking_fixed_point(walker, 0.3, (1.01, 1.0, 0.0))
    with pytest.raises(Err, match="walker"):
        walking_periodic_gait(slipoc.SLIP(80.0, 20000.0, 1.0), 0.99, 1.2)
    with pytest.raises(Err, match="touchdown_angle"):
        walking_fixed_point(walker, 2.0, (0.99, 1.2, 0.0))
    with pytest.raises(Err, match="method"):
        walking_periodic_gait(walker, 0.99, 1.2, method="geyer")
    with pytest.raises(Err, match="guess"):
        walking_fixed_point(walker, 0.3, (0.99, 1.2))
    with pytest.raises(Err, match="walker"):
        walking_periodic_gait(walker.replace(b=50.0), 0.99, 1.2)  # damping loses energy
    with pytest.raises(Err, match="energy"):
        walking_fixed_point(walker, 0.3, (0.99, 1.2, 0.0), energy=-1.0)


def test_the_exact_map_value_refuses_a_vlo_above_l0_as_a_failure(walker):
    val = vlo_map(walker, (1.01, 1.0, 0.0), 0.3)
    assert not val.ok and "vlo_height" in val.reason and np.all(np.isnan(val.A))


@pytest.fixture(scope="module")
def branch(walker, gaits):
    return walking_branch(walker, gaits[STABLE], max_points=40)


def test_branch_along_the_touchdown_angle(walker, gaits, branch):
    """From the stable gait towards flatter touchdowns the complex pair leaves
    the unit circle near theta = 0.41 rad; the family ends where the VLO reaches l0."""
    assert branch.parameter == "touchdown_angle" and branch.reduced
    assert len(branch) > 8 and branch.values[-1] > branch.values[0]
    assert branch.status == "left_domain" and "vlo_height" in branch.reason
    for i in (1, 4, 8):  # (the last points touch l0: a perturbed guess may not step)
        x, theta = branch.apex[i], branch.values[i]
        assert walker.vlo_energy(*x) == pytest.approx(gaits[STABLE].energy, rel=1e-12)
        assert np.max(np.abs(_next(walker, x, theta) - x)) < 1e-9
        # an independent Newton at that angle finds the same gait and multipliers
        fp = walking_fixed_point(walker, theta, x + [-1e-5, 0, 1e-5], energy=branch.energy)
        assert fp.ok, fp.reason
        np.testing.assert_allclose(fp.vlo, x, atol=1e-9)
        np.testing.assert_allclose(
            _sorted(fp.multipliers), _sorted(branch.multipliers[i]), rtol=1e-6
        )
    (change,) = branch.stability_changes
    assert branch.stable[change - 1] and not branch.stable[change]
    assert 0.39 < branch.values[change] < 0.43
    mod = np.abs(branch.multipliers[change - 1 : change + 1, 0])
    assert mod[0] < 1 < mod[1]


def test_branch_bad_input(walker, gaits):
    Err = slipoc.InvalidParameterError
    failed = walking_fixed_point(walker, 0.05, (0.99, 1.2, 0.0))
    with pytest.raises(Err, match="start"):
        walking_branch(walker, failed)
    with pytest.raises(Err, match="direction"):
        walking_branch(walker, gaits[STABLE], direction=0)
    with pytest.raises(Err, match="bounds"):
        walking_branch(walker, gaits[STABLE], bounds=(0.5, 0.6))
    with pytest.raises(Err, match="walker"):
        walking_branch(slipoc.SLIP(80.0, 20000.0, 1.0), gaits[STABLE])
