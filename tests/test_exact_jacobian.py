"""Exact Jacobians of the running stride through its events (slipoc.sim.running_jacobian).

References, none of them the code under test: central finite differences of the exact
stride at rtol 1e-13 (issue 14: at 1e-10 the differences carry ~1e-6 noise) on random
strides of Ankarali 2010's domain, damped and undamped; energy conservation of the
lossless leg (an identity the Jacobian must satisfy to round-off); the analytic maps'
Jacobians to their approximation error; and the finite-difference paths of the periodic
search and the deadbeat controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.analysis.returnmap import ReturnMap, exact_jacobian, return_map_jacobian
from slipoc.errors import InvalidParameterError
from slipoc.export.catalog import ankarali2010_cases
from slipoc.models import running as M
from slipoc.sim.engine import Tolerances
from slipoc.sim.running import stride
from slipoc.sim.running_jacobian import OUTPUTS, WRT, stride_jacobian

TIGHT = Tolerances(rtol=1e-13, atol=1e-15)
#: Relative central-difference step: the differences' truncation (h^2) and noise
#: (1e-13 / h) are both ~1e-9 of the scale.
STEP = 1e-5


def _outputs(z: np.ndarray) -> np.ndarray:
    s = stride(M.RunningParams(*z[6:]), M.StrideInputs(*z[2:6]), z[0], z[1], tolerances=TIGHT)
    assert s.ok, (s.status, s.reason)
    return np.array([s.apex.y, s.apex.dx, s.apex.x, s.apex.t])


def _central(z: np.ndarray, cols) -> np.ndarray:
    """Central differences of the exact stride in the columns ``cols`` of WRT."""
    out = np.zeros((len(OUTPUTS), len(WRT)))
    for j in cols:
        h = STEP * max(1.0, abs(z[j]))
        e = np.zeros_like(z)
        e[j] = h
        out[:, j] = (_outputs(z + e) - _outputs(z - e)) / (2 * h)
    return out


def _cases(n: int, seed: int, damped: bool):
    c = ankarali2010_cases(np.random.default_rng(seed), n)
    rng = np.random.default_rng(seed + 1)
    for i in range(n):
        k = c["params"][1, i]
        b = 2 * rng.uniform(0.05, 0.5) * math.sqrt(k) if damped else 0.0
        params = M.RunningParams(1.0, k, 1.0, b)
        # every other damped stride lifts off at a commanded length (Ankarali 2010 (15))
        r_lo = rng.uniform(0.9, 0.97) if damped and i % 2 else 1.0
        inputs = M.StrideInputs(c["touchdown_angle"][i], c["k_d"][i], r_lo, c["ground_height"][i])
        yield params, inputs, c["apex_height"][i], c["apex_speed"][i]


def _columns(damped: bool):
    """The columns the stride is differentiable in. Undamped with r_lo = l0 the force
    zero (r = l0) and the commanded length coincide at liftoff: l0 and r_lo are kinks
    there (the liftoff is the first of the two), and b = 0 is the domain's edge."""
    skip = () if damped else ("l0", "liftoff_length", "b")
    return [j for j, name in enumerate(WRT) if name not in skip]


@pytest.mark.parametrize("damped", [True, False])
def test_jacobian_matches_central_differences_on_random_strides(damped):
    checked = liftoffs = 0
    for params, inputs, ya, va in _cases(10, seed=1411 if damped else 1412, damped=damped):
        sj = stride_jacobian(params, inputs, ya, va, tolerances=TIGHT)
        if not sj.result.ok:
            continue  # the domain has failing strides: no map to differentiate
        z = np.concatenate([[ya, va], inputs.vector(), params.vector()])
        cols = _columns(damped)
        fd = _central(z, cols)
        # Compared as dimensionless sensitivities (per relative change of z_j): each
        # column to 1e-6 of itself, a column that (nearly) vanishes (k_d when the leg
        # lifts off at the bottom) to 1e-6 of 1e-4 of the largest.
        zs = np.maximum(1.0, np.abs(z))
        top = np.max(np.abs(fd * zs))
        for j in cols:
            scale = max(np.max(np.abs(fd[:, j])) * zs[j], 1e-4 * top)
            err = np.max(np.abs(sj.J[:, j] - fd[:, j])) * zs[j] / scale
            assert err < 1e-6, (WRT[j], sj.J[:, j], fd[:, j])
        checked += 1
        liftoffs += sj.result.liftoff_reason == "length"
    assert checked >= 7
    if damped:
        assert liftoffs >= 1  # the (15) event's saltation term was exercised


def test_lossless_jacobian_conserves_energy_to_round_off():
    """m g y + m v^2 / 2 is conserved by a lossless stride (k_d = k): its gradient is."""
    for params, inputs, ya, va in _cases(6, seed=7, damped=False):
        inputs = M.StrideInputs(inputs.touchdown_angle, params.k, 1.0, 0.0)
        sj = stride_jacobian(params, inputs, ya, va, tolerances=TIGHT)
        if not sj.result.ok:
            continue
        y1, v1 = sj.result.apex.y, sj.result.apex.dx
        g = params.g
        dE1 = g * sj.J[0] + v1 * sj.J[1]  # per unit mass
        assert abs(dE1[WRT.index("apex_height")] - g) < 1e-9 * g
        assert abs(dE1[WRT.index("apex_speed")] - va) < 1e-9 * max(1.0, va)
        assert abs(dE1[WRT.index("touchdown_angle")]) < 1e-9 * g
        # k and k_d move together for a lossless leg: the sum conserves energy too
        both = dE1[WRT.index("k")] + dE1[WRT.index("decompression_stiffness")]
        assert abs(both) < 1e-12 * g
        del y1


def test_lossless_fixed_point_has_the_unit_multiplier_to_round_off():
    """At a lossless periodic gait (Seyfarth 2002's runner) energy conservation makes 1 a
    multiplier of the exact map; the sensitivities have it to round-off (the differences
    of tests/test_analysis.py only to 1e-6)."""
    from slipoc.analysis import fixed_points_at_energy
    from slipoc.analysis.region import SEYFARTH_ENERGY

    leg = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0)
    rm = ReturnMap(leg, "exact", touchdown_angle=math.radians(22), finite_differences=False)
    for p in fixed_points_at_energy(rm, SEYFARTH_ENERGY):
        A = rm(p.apex).A
        assert np.min(np.abs(np.linalg.eigvals(A) - 1.0)) < 1e-9


def test_stiff_lossless_leg_agrees_with_the_improved_maps_jacobian_to_its_error():
    """Where an analytic map is accurate its Jacobian is the exact one's to the map's
    error: the improved map on a stiff lossless leg (values 1e-4 apart, Jacobians
    measured 0.15%). Geyer 2005's map is not asserted: its values are within 1.4% there
    but its Jacobians 24-92% off (its small-sweep approximation), so it cannot hold."""
    leg = slipoc.SLIP(m=80.0, k=40000.0, l0=1.0)
    args = ((1.0, 4.0), {"touchdown_angle": 0.2})
    exact = return_map_jacobian(leg, *args, "exact", wrt=("touchdown_angle", "k"))
    improved = return_map_jacobian(leg, *args, "improved", wrt=("touchdown_angle", "k"))
    assert np.max(np.abs(improved.next - exact.next)) < 1e-3
    assert np.max(np.abs(improved.A - exact.A)) < 1e-2 * np.max(np.abs(exact.A))
    for j in range(2):
        assert np.max(np.abs(improved.P[:, j] - exact.P[:, j])) < 1e-2 * np.max(
            np.abs(exact.P[:, j])
        )


def test_return_map_uses_the_sensitivities_and_agrees_with_its_differences():
    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
    kw = {"touchdown_angle": 0.3, "decompression_stiffness": 1800.0}
    names = ("touchdown_angle", "k", "b", "decompression_stiffness")
    sens = ReturnMap(leg, "exact", finite_differences=False, **kw)((1.5, 3.0), wrt=names)
    fd = ReturnMap(leg, "exact", finite_differences=True, **kw)((1.5, 3.0), wrt=names)
    assert sens.ok and fd.ok
    assert np.max(np.abs(sens.A - fd.A)) < 1e-6 * np.max(np.abs(fd.A))
    for j in range(len(names)):
        assert np.max(np.abs(sens.P[:, j] - fd.P[:, j])) < 1e-6 * np.max(np.abs(fd.P[:, j]))
    # tied k_d: dF/dk includes dF/dk_d
    tied = ReturnMap(leg, "exact", touchdown_angle=0.3, finite_differences=False)(
        (1.5, 3.0), wrt=("k",)
    )
    tied_fd = ReturnMap(leg, "exact", touchdown_angle=0.3, finite_differences=True)(
        (1.5, 3.0), wrt=("k",)
    )
    assert np.max(np.abs(tied.P - tied_fd.P)) < 1e-6 * np.max(np.abs(tied_fd.P))


def test_periodic_gait_on_exact_uses_the_sensitivities():
    """SLIP.periodic_gait(..., "exact"): the inputs of the finite-difference search, and
    its Jacobian B is the exact one (the differences at the leg's rtol 1e-10 to ~1e-4)."""
    from slipoc.periodic import _Evaluator

    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
    g = leg.periodic_gait(1.5, 3.0, "exact").raise_for_status()
    ev = _Evaluator(leg, "exact", finite_differences=True)
    u = np.array([g.inputs["touchdown_angle"], g.inputs["decompression_stiffness"]])
    _, A_fd, B_fd = ev(np.array(g.apex), u)
    assert np.max(np.abs(g.B - B_fd)) < 1e-4 * np.max(np.abs(B_fd))
    assert np.max(np.abs(g.A - A_fd)) < 1e-4 * np.max(np.abs(A_fd))
    s = leg.stride(*g.apex, u[0], decompression_stiffness=u[1])
    assert abs(s.apex.y - 1.5) < 1e-9 and abs(s.apex.dx - 3.0) < 1e-9
    sj = exact_jacobian(leg, *g.apex, u[0], decompression_stiffness=u[1])
    rows = ("apex_height", "apex_speed")
    assert np.array_equal(g.B, sj.block(rows, ("touchdown_angle", "decompression_stiffness")))


def test_bad_input_is_a_named_error_and_a_failed_stride_has_no_jacobian():
    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0)
    with pytest.raises(InvalidParameterError):
        exact_jacobian(leg, -1.0, 3.0, 0.3)
    with pytest.raises(InvalidParameterError):
        exact_jacobian(leg, 1.5, 3.0, 2.0)  # beyond pi/2
    sj = exact_jacobian(leg, 0.5, 3.0, 0.3)  # below the touchdown height
    assert sj.result.status == "no_touchdown" and np.all(np.isnan(sj.J))


def test_c_driver_records_the_python_loops_steps_and_gives_the_same_jacobian():
    """The sensitivities' steps from the C driver (slipoc.sim.cdriver) are the Python
    loop's to round-off, and so is the Jacobian built on them."""
    from slipoc.codegen.compile import compilation_enabled
    from slipoc.sim import running as SR

    if not compilation_enabled():
        pytest.skip("needs a C compiler")
    stepper = SR._kit()["stepper"]
    before = stepper.backend
    out = {}
    try:
        for backend in ("python", "c"):
            stepper.backend = backend
            phases: list = []
            params, inputs, ya, va = next(_cases(1, seed=3, damped=True))
            stride(params, inputs, ya, va, tolerances=TIGHT, phases=phases)
            sj = stride_jacobian(params, inputs, ya, va, tolerances=TIGHT)
            out[backend] = ([o.steps for o, _ in phases], sj.J)
    finally:
        stepper.backend = before
    (steps_py, J_py), (steps_c, J_c) = out["python"], out["c"]
    assert [len(s) for s in steps_py] == [len(s) for s in steps_c] and len(steps_c[0]) > 3
    for a, b in zip(steps_py, steps_c, strict=True):
        for (ta, xa, ha), (tb, xb, hb) in zip(a, b, strict=True):
            assert abs(ta - tb) < 1e-14 and abs(ha - hb) < 1e-14
            assert np.max(np.abs(xa - xb)) < 1e-12
    assert np.max(np.abs(J_py - J_c)) < 1e-10 * np.max(np.abs(J_py))


# -- walking: VLO to VLO ------------------------------------------------------------------

#: The walker's central-difference step: its maps are steeper than the runner's (d/d
#: vlo_height ~ 20), so 1e-5 leaves ~5e-7 of truncation; 2e-6 leaves ~3e-8 with noise
#: ~1e-13 / 2e-6 = 5e-8.
WALK_STEP = 2e-6


def _vlo(z, update):
    from slipoc.sim.walking import step

    y, v, vy, th, k_up, m, k, l0, b, g, l_min = z
    s = step(
        m, k, l0, b, g, y, v, th, vlo_vertical_speed=vy,
        stiffness_update=k_up if update else None, collapse_length=l_min, tolerances=TIGHT,
    )  # fmt: skip
    assert s.ok, (s.status, s.reason)
    e = s.vlo_next
    return np.array([e.y, e.dx, e.dy, e.x, e.t])


def test_walking_vlo_jacobian_matches_central_differences():
    """Shahbazi 2017's walker (80 kg, 14-20 kN/m), damped or not, with and without the
    stiffness update (63) at the virtual bottom: every column to 1e-6."""
    from slipoc.sim.walking_jacobian import WRT as WWRT
    from slipoc.sim.walking_jacobian import step_jacobian as walk_jacobian

    rng = np.random.default_rng(3)
    checked = 0
    for i in range(10):
        k, b = rng.uniform(14000, 20000), rng.choice([0.0, rng.uniform(0, 300)])
        y, v, th = rng.uniform(0.93, 0.99), rng.uniform(0.8, 1.6), rng.uniform(0.15, 0.4)
        update, k_up = i % 2 == 1, k * rng.uniform(0.95, 1.1)
        params = slipoc.BSLIP(m=80.0, k=k, l0=1.0, b=b).parameters
        sj = walk_jacobian(
            params, y, v, th, stiffness_update=k_up if update else None, tolerances=TIGHT
        )
        if not sj.result.ok:
            continue  # the domain has failing steps (the stance leg unloads)
        z = np.array([y, v, 0.0, th, k_up, *params.vector()])
        for j, name in enumerate(WWRT):
            if name == "b" and b == 0.0:
                continue  # the domain's edge
            h = WALK_STEP * max(1.0, abs(z[j]))
            e = np.zeros_like(z)
            e[j] = h
            fd = (_vlo(z + e, update) - _vlo(z - e, update)) / (2 * h)
            scale = max(np.max(np.abs(fd)), 1e-6 / max(1.0, abs(z[j])))
            assert np.max(np.abs(sj.J[:, j] - fd)) < 1e-6 * scale, (name, sj.J[:, j], fd)
        checked += 1
    assert checked >= 4


def test_walking_vlo_jacobian_is_validated():
    from slipoc.analysis import exact_vlo_jacobian

    walker = slipoc.BSLIP(m=80.0, k=16000.0, l0=1.0)
    with pytest.raises(InvalidParameterError):
        exact_vlo_jacobian(walker, 1.5, 1.0, 0.3)  # above l0
    with pytest.raises(InvalidParameterError):
        exact_vlo_jacobian(walker, 0.97, 1.0, 0.3, stiffness_update=-1.0)
    with pytest.raises(InvalidParameterError):
        exact_vlo_jacobian(slipoc.SLIP(80.0, 16000.0, 1.0), 0.97, 1.0, 0.3)
    sj = exact_vlo_jacobian(walker, 0.97, 1.1, 0.25)
    assert sj.result.ok and np.all(np.isfinite(sj.J))
    # A lossless walker conserves g y + (dx^2 + dy^2) / 2 + (k / m) (l0 - y)^2 / 2 per unit
    # mass from VLO to VLO (the stance leg is vertical and compressed to y at a VLO).
    e, w = sj.result.vlo_next, 16000.0 / 80.0
    dE = (9.81 - w * (1.0 - e.y)) * sj.J[0] + e.dx * sj.J[1] + e.dy * sj.J[2]
    assert abs(dE[0] - (9.81 - w * (1.0 - 0.97))) < 1e-8
    assert abs(dE[1] - 1.1) < 1e-8 and abs(dE[3]) < 1e-8


def test_deadbeat_on_exact_predicts_with_the_exact_jacobian():
    """DeadbeatController(leg, "exact").predict: B from the sensitivities, the inversion's
    central differences (ApexInverse.predict, fd_step 1e-6 at the leg's rtol 1e-10) to
    their noise; and a decision that lands on the target (tests/test_deadbeat.py)."""
    from slipoc.control import DeadbeatController
    from slipoc.ocp.apex_inverse import ApexInverse

    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.2 * math.sqrt(1500.0))
    c = DeadbeatController(leg, "exact")
    u = np.array([0.35, 1700.0])
    nxt, B = c.predict((1.6, 3.0), u, 0.02)
    nxt_fd, B_fd = ApexInverse.predict(c, (1.6, 3.0), u, 0.02)
    assert np.max(np.abs(nxt - nxt_fd)) < 1e-12
    # column by column (the angle's and k_d's scales differ by 1e4)
    assert np.all(np.max(np.abs(B - B_fd), axis=0) < 1e-4 * np.max(np.abs(B_fd), axis=0))
    sj = exact_jacobian(leg, 1.6, 3.0, 0.35, decompression_stiffness=1700.0, ground_height=0.02)
    rows = ("apex_height", "apex_speed")
    assert np.array_equal(B, sj.block(rows, ("touchdown_angle", "decompression_stiffness")))
    s = c.step((1.6, 3.0), (1.65, 3.3))
    assert s.status == "ok"
    got = leg.stride(
        1.6,
        3.0,
        s.inputs["touchdown_angle"],
        decompression_stiffness=s.inputs["decompression_stiffness"],
    )
    assert abs(got.apex.y - 1.65) < 1e-8 and abs(got.apex.dx - 3.3) < 1e-8


def test_near_the_touchdown_height_the_sensitivities_are_right_and_the_differences_not():
    """The first point of problems/periodic_family.toml's branch: the apex 2.4e-5 m above
    the touchdown height, where the fall time's sqrt meets the differences' step (1e-5
    m). The reduced multiplier (d y_next / d y at fixed energy) from the sensitivities is
    the limit of differences with shrinking steps; ReturnMap's differences are 2% off
    (the value the recorded baseline holds; docs/analysis.md)."""
    from slipoc.analysis.floquet import speed_at

    leg = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0)
    th, y = 0.3377332733450348, 0.9435324278907543
    energy = leg.energy(1.0, 5.0)
    sens = ReturnMap(leg, "exact", touchdown_angle=th, finite_differences=False)
    fd = ReturnMap(leg, "exact", touchdown_angle=th, finite_differences=True)
    v = speed_at(sens, energy, y)
    dv_dy = -leg.g / v  # along the energy level

    def reduced(A):
        return A[0, 0] + A[0, 1] * dv_dy

    def height(yy):
        return sens.next_apex((yy, speed_at(sens, energy, yy))).next[0]

    exact = reduced(sens((y, v)).A)
    small = (height(y + 1e-8) - height(y - 1e-8)) / 2e-8
    assert abs(exact - small) < 1e-5 * abs(exact)
    assert abs(reduced(fd((y, v)).A) - exact) > 0.01 * abs(exact)


def test_a_phase_longer_than_the_drivers_record_is_recorded_by_the_python_loop(monkeypatch):
    """More accepted steps than cdriver.REC_STEPS: the phase is integrated again by the
    Python loop, which records them all; the Jacobian is the same."""
    import slipoc.sim.cdriver as CD

    params, inputs, ya, va = next(_cases(1, seed=3, damped=True))
    full = stride_jacobian(params, inputs, ya, va, tolerances=TIGHT)
    monkeypatch.setattr(CD, "REC_STEPS", 3)
    phases: list = []
    stride(params, inputs, ya, va, tolerances=TIGHT, phases=phases)
    assert all(o.record is None and len(o.steps) > 3 for o, _ in phases)  # the Python loop's
    short = stride_jacobian(params, inputs, ya, va, tolerances=TIGHT)
    assert np.max(np.abs(short.J - full.J)) < 1e-10 * np.max(np.abs(full.J))
