"""slipoc.analysis: return-map Jacobians, fixed points and their Floquet multipliers.

Setting: Seyfarth 2002's runner (m = 80 kg, l0 = 1 m) at the energy of an apex 1 m high at
5 m/s, and a damped leg (b = 40 N s/m) whose stiffness switch at bottom restores the loss
(Ankarali 2010). References: central finite differences of the strides themselves, the exact
stride re-run at the fixed point, and the second eigenvalue of the 2-D map.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.analysis import (
    PARAMETERS,
    ReturnMap,
    fixed_point,
    fixed_points_at_energy,
    return_map_jacobian,
)
from slipoc.analysis.floquet import periodic_gait, speed_at
from slipoc.analysis.region import SEYFARTH_ENERGY
from slipoc.errors import InvalidParameterError

LOSSLESS = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0)
DAMPED = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0, b=40.0)
TH68 = math.radians(90 - 68)  # Seyfarth 2002's angle of attack 68 deg, from the vertical


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("method", ["damped", "improved", "geyer"])
def test_map_jacobians_match_central_differences_of_the_map(method):
    """AD of the analytic map against differences of the validated strides, every parameter."""
    leg = DAMPED if method != "geyer" else LOSSLESS
    kw = {"touchdown_angle": 0.38, "decompression_stiffness": 22000.0}
    ad = ReturnMap(leg, method, **kw)([1.0, 5.0], wrt=PARAMETERS)
    fd = ReturnMap(leg, method, finite_differences=True, **kw)([1.0, 5.0], wrt=PARAMETERS)
    assert ad.ok and fd.ok
    assert rel(ad.A, fd.A) < 1e-6
    for j, name in enumerate(PARAMETERS):
        if method == "geyer" and name == "b":  # the Geyer 2005 map ignores damping: both 0
            assert abs(ad.P[0, j]) == 0 and abs(fd.P[0, j]) < 1e-12
            continue
        assert rel(ad.P[:, j], fd.P[:, j]) < 1e-6, name


def test_tied_decompression_stiffness_adds_its_derivative_to_k():
    tied = ReturnMap(DAMPED, "damped", touchdown_angle=0.38)([1.0, 5.0], wrt=("k",))
    free = ReturnMap(DAMPED, "damped", touchdown_angle=0.38, decompression_stiffness=20000.0)(
        [1.0, 5.0], wrt=("k", "decompression_stiffness")
    )
    assert np.allclose(tied.P[:, 0], free.P.sum(axis=1), rtol=1e-12)


def test_exact_jacobian_is_converged_in_its_step_and_matches_the_sensitivities():
    """The exact FD Jacobian at rtol 1e-13 does not move when the step is 4x larger, and it
    is the exact sensitivities' (return_map_jacobian's default)."""
    import slipoc.analysis.returnmap as RM

    inputs = {"touchdown_angle": 0.38, "decompression_stiffness": 22000.0}
    fd = ReturnMap(DAMPED, "exact", touchdown_angle=0.38, finite_differences=True)
    a = fd((1.0, 5.0), inputs, wrt=PARAMETERS)
    step = RM.FD_STEP
    try:
        RM.FD_STEP = 4 * step
        b = fd((1.0, 5.0), inputs, wrt=PARAMETERS)
    finally:
        RM.FD_STEP = step
    exact = return_map_jacobian(DAMPED, (1.0, 5.0), inputs, "exact", wrt=PARAMETERS)
    assert a.ok and b.ok and exact.ok
    assert rel(a.A, b.A) < 1e-6 and rel(exact.A, a.A) < 1e-6
    for j in range(len(PARAMETERS)):
        assert rel(a.P[:, j], b.P[:, j]) < 1e-6, PARAMETERS[j]
        assert rel(exact.P[:, j], a.P[:, j]) < 1e-6, PARAMETERS[j]
    # and it is the exact model, not a map: the damped map differs by percent
    m = return_map_jacobian(DAMPED, (1.0, 5.0), inputs, "damped")
    assert 1e-3 < rel(m.A, a.A) < 0.2


def test_lossless_exact_fixed_points_are_fixed_with_a_trivial_multiplier_of_one():
    rm = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68)
    points = fixed_points_at_energy(rm, SEYFARTH_ENERGY)
    assert len(points) == 2  # a stable gait low, an unstable one high (Seyfarth 2002 s.3)
    for p in points:
        assert p.ok and p.reduced
        s = LOSSLESS.stride(*p.apex, TH68)  # the leg's own tolerance, not the analysis copy
        assert abs(s.apex.y - p.apex[0]) < 1e-8 and abs(s.apex.dx - p.apex[1]) < 1e-8
        assert abs(LOSSLESS.energy(*p.apex) - SEYFARTH_ENERGY) < 1e-9
        eig = np.sort(np.real(p.eigenvalues))
        one = np.argmin(np.abs(eig - 1))
        assert abs(eig[one] - 1) < 1e-6
        assert abs(eig[1 - one] - p.multipliers[0]) < 1e-6
    low, high = points
    assert low.stable and not high.stable
    assert -0.3 < low.multipliers[0] < 0 and high.multipliers[0] > 1


def test_reduced_multiplier_matches_differences_of_the_height_map():
    rm = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68)
    p = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
    y, h = p.apex[0], 1e-5

    def f(yy):
        return rm.next_apex((yy, speed_at(rm, SEYFARTH_ENERGY, yy))).next[0]

    assert abs((f(y + h) - f(y - h)) / (2 * h) - p.multipliers[0]) < 1e-6


@pytest.mark.parametrize("method", ["damped", "exact"])
def test_damped_fixed_point_is_isolated_and_both_multipliers_count(method):
    rm, start = periodic_gait(DAMPED, 1.0, 5.0, method)
    assert start.ok and not start.reduced
    kd = start.parameters["decompression_stiffness"]
    assert kd > DAMPED.k  # the switch restores what the damper takes
    p = fixed_point(rm, (1.03, 4.95))
    assert p.ok and np.allclose(p.apex, (1.0, 5.0), atol=1e-8)
    s = DAMPED.stride(*p.apex, rm.values()["touchdown_angle"], method, decompression_stiffness=kd)
    assert np.allclose((s.apex.y, s.apex.dx), p.apex, atol=1e-8)
    assert len(p.multipliers) == 2 and p.stable
    h = 1e-5
    A = np.column_stack(
        [
            (rm.next_apex(np.add(p.apex, e)).next - rm.next_apex(np.subtract(p.apex, e)).next)
            / (2 * h)
            for e in ([h, 0.0], [0.0, h])
        ]
    )
    assert rel(np.sort(np.abs(np.linalg.eigvals(A))), np.sort(np.abs(p.multipliers))) < 1e-5


def test_a_failing_stride_is_a_named_failure_not_a_value():
    rm = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68, finite_differences=False)
    v = rm((0.5, 5.0))  # apex below the touchdown height
    assert not v.ok and "no_touchdown" in v.reason and np.all(np.isnan(v.next))
    # the stride completes but a finite-difference neighbour lands below the touchdown height
    y = math.cos(TH68) + 3e-6
    assert rm.next_apex((y, 5.1)).ok
    fd = ReturnMap(LOSSLESS, "exact", touchdown_angle=TH68, finite_differences=True)
    v = fd((y, 5.1))
    assert not v.ok and "neighbouring stride" in v.reason and "no_touchdown" in v.reason
    # the exact sensitivities need no neighbour: the steep slope of a touchdown 3 um below
    # the apex (d y_next / d y ~ -1 / sqrt(gap)) is a value
    v = rm((y, 5.1))
    assert v.ok and v.A[0, 0] < -10
    v = ReturnMap(DAMPED, "damped", touchdown_angle=0.38)((1.0, 5.0), {"b": 1e5})
    assert not v.ok and "refuses" in v.reason  # overdamped for the map: refused, not a number


@pytest.mark.parametrize(
    "call",
    [
        lambda: return_map_jacobian(LOSSLESS, (1, 5), {"touchdown_angle": 0.3}, wrt=("stiff",)),
        lambda: ReturnMap(LOSSLESS, "exact", touchdown_angle=0.3)((1, 5), {"mass": 70.0}),
        lambda: ReturnMap(LOSSLESS, "nope", touchdown_angle=0.3),
        lambda: ReturnMap("leg", "exact", touchdown_angle=0.3),
        lambda: return_map_jacobian(LOSSLESS, (1, 5), {"k": 1e4}),
        lambda: fixed_points_at_energy(ReturnMap(DAMPED, "damped", touchdown_angle=0.3), 1800.0),
    ],
)
def test_bad_input_is_a_named_error(call):
    with pytest.raises(InvalidParameterError):
        call()


def test_the_map_derivative_in_b_at_zero_is_the_limit_from_above():
    """At b = 0 the map's graph takes a lossless branch; dF/db there is the b -> 0+ limit."""
    kw = {"touchdown_angle": 0.38, "decompression_stiffness": 22000.0}
    at0 = ReturnMap(LOSSLESS, "damped", **kw)([1.0, 5.0], wrt=("b",))
    above = ReturnMap(LOSSLESS.replace(b=1e-6), "damped", **kw)([1.0, 5.0], wrt=("b",))
    assert at0.ok and rel(at0.P, above.P) < 1e-6
