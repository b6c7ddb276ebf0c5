"""Controller decisions as casadi Functions (slipoc.control.walking_function), against the
Python paths they transcribe: TouchdownPolicy.decide (Shahbazi 2017 (61), scan + scipy's
bounded Brent) and EnergyRegulator (Shahbazi 2017 (63)); interpreted and as compiled C;
and the input screen that returns the bad-input code instead of NaN.
"""

import math

import numpy as np
import pytest

import slipoc
from slipoc.codegen import FastCall, compile_function
from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.control.walking import EnergyRegulator, EnergyRegulatorOptions, TouchdownPolicy
from slipoc.control.walking_function import energy_regulator_function, touchdown_policy_function
from slipoc.errors import InvalidParameterError

NAMES = {code: name for name, code in STATUS_CODES.items()}
#: Python status -> code name (TouchdownDecision and StiffnessDecision statuses).
PY = {"ok": "ok", "at_bound": "saturated", "failed": "infeasible", "clipped": "saturated"}
WALKER = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
DAMPED = slipoc.BSLIP(80.0, 16500.0, 1.0, b=2 * 0.1 * (80.0 * 16500.0) ** 0.5)


def policy_args(pol, vlo, target, previous=None):
    prev = 0.5 * (pol.lower + pol.upper) if previous is None else previous
    params = pol.walker.parameters.vector()  # WalkingParams.NAMES
    return [vlo, target, params, pol.w, pol.options.touchdown_angle_bounds, prev, pol.options.xtol]


def outputs(f, args):
    return [np.asarray(v, dtype=float).ravel().copy() for v in f(*args)]


def vlo_draws(n, seed, speeds=(0.6, 1.8)):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            (rng.uniform(0.93, 0.995), rng.uniform(*speeds), rng.uniform(-0.05, 0.05)),
            (rng.uniform(0.94, 0.99), rng.uniform(0.8, 1.6), 0.0),
        )


def test_the_policy_graph_decides_as_the_python_policy():
    """Same status, evaluations and angle on random VLOs: the graph tries the Python
    search's angles, so the measured agreement is rounding (asserted: 1e-3 xtol)."""
    pol = TouchdownPolicy(WALKER)
    f = touchdown_policy_function("pb")
    seen = set()
    # Slow VLOs too: at steep angles the map predicts a step that walks backwards (dx <= 0 at
    # the next VLO), a failed step for the policy.
    for vlo, target in [*vlo_draws(30, seed=5), *vlo_draws(10, seed=6, speeds=(0.02, 0.3))]:
        pol.reset()
        d = pol.decide(vlo, target)
        th, code, res, pred, nev = outputs(f, policy_args(pol, vlo, target))
        status = NAMES[int(code[0])]
        assert status == PY[d.status], (vlo, target, d)
        seen.add(status)
        assert abs(th[0] - d.touchdown_angle) < 1e-3 * pol.options.xtol
        assert int(nev[0]) == d.evaluations
        if status != "infeasible":
            assert abs(res[0] - d.cost) < 1e-9
            assert np.allclose(pred, d.predicted, atol=1e-9)
    assert {"ok", "saturated"} <= seen


def test_other_scan_sizes_weights_and_bounds_follow_the_python_policy():
    opts = slipoc.control.walking.TouchdownPolicyOptions(
        n_scan=11, weights=(1.0, 2.0, 0.5), touchdown_angle_bounds=(0.1, 0.35), xtol=1e-8
    )
    pol = TouchdownPolicy(WALKER, opts)
    f = touchdown_policy_function("pb", n_scan=11)
    for vlo, target in vlo_draws(8, seed=9):
        pol.reset()
        d = pol.decide(vlo, target)
        th, code, _, _, nev = outputs(f, policy_args(pol, vlo, target))
        assert NAMES[int(code[0])] == PY[d.status]
        assert abs(th[0] - d.touchdown_angle) < 1e-3 * opts.xtol and int(nev[0]) == d.evaluations


def test_a_vlo_where_every_angle_fails_is_infeasible_and_applies_previous():
    pol = TouchdownPolicy(WALKER)
    vlo = (0.5, 1.0, 0.0)  # far below every touchdown height of the interval
    assert pol.decide(vlo, vlo).status == "failed"
    th, code, res, pred, nev = outputs(
        touchdown_policy_function("pb"), policy_args(pol, vlo, vlo, previous=0.21)
    )
    assert NAMES[int(code[0])] == "infeasible" and th[0] == 0.21
    assert res[0] == 0 and np.all(pred == 0) and int(nev[0]) == pol.options.n_scan


def test_a_small_refinement_budget_reports_not_converged():
    pol = TouchdownPolicy(WALKER)
    vlo, target = (0.96, 1.2, 0.0), (0.965, 1.25, 0.0)
    d = pol.decide(vlo, target)
    assert d.status == "ok" and d.evaluations > pol.options.n_scan + 3
    th, code, _, _, _ = outputs(
        touchdown_policy_function("pb", max_refine=2), policy_args(pol, vlo, target)
    )
    assert NAMES[int(code[0])] == "not_converged"
    assert pol.lower <= th[0] <= pol.upper


def test_compiled_policy_agrees_with_the_graph():
    pol = TouchdownPolicy(WALKER)
    f = touchdown_policy_function("pb")
    g = FastCall(compile_function(f))
    for vlo, target in vlo_draws(6, seed=2):
        a = outputs(f, policy_args(pol, vlo, target))
        b = outputs(g, policy_args(pol, vlo, target))
        assert a[1][0] == b[1][0] and a[4][0] == b[4][0]
        assert abs(a[0][0] - b[0][0]) < 1e-12


POLICY_BAD = {
    0: [(math.nan, 1.2, 0.0), (0.0, 1.2, 0.0), (0.96, -1.0, 0.0), (0.96, math.inf, 0.0)],
    1: [(0.96, math.nan, 0.0)],
    2: [
        (80.0, 0.0, 1.0, 0.0, 9.81, 0.05),
        (80.0, 16500.0, 1.0, -1.0, 9.81, 0.05),
        (80.0, 16500.0, 1.0, 0.0, 9.81, math.nan),
        (math.nan,) * 6,
    ],
    3: [(1.0, -1.0, 1.0)],
    4: [(-0.1, 0.4), (0.3, 0.2), (0.0, 1.6), (0.0, math.nan)],
    5: [math.nan],
    6: [0.0, -1e-6, math.inf],
}


@pytest.mark.parametrize("index,value", [(i, v) for i, vs in POLICY_BAD.items() for v in vs])
def test_bad_policy_input_gives_the_bad_input_code_and_no_nan(index, value):
    pol = TouchdownPolicy(WALKER)
    args = policy_args(pol, (0.96, 1.2, 0.0), (0.96, 1.2, 0.0))
    args[index] = value
    out = outputs(touchdown_policy_function("pb"), args)
    assert NAMES[int(out[1][0])] == "bad_input"
    assert all(np.all(np.isfinite(v)) for v in out) and out[4][0] == 0


def test_policy_build_options_are_checked():
    with pytest.raises(InvalidParameterError):
        touchdown_policy_function("pb", n_scan=2)
    with pytest.raises(InvalidParameterError):
        touchdown_policy_function("pb", max_refine=0)
    with pytest.raises(InvalidParameterError):
        touchdown_policy_function("exact")


# -- the stiffness update (63) ------------------------------------------------------------------
def virtual_bottoms(reg, n, seed):
    """Exact virtual bottoms of damped steps, with the Python decisions made there."""
    rng = np.random.default_rng(seed)
    while len(reg.decisions) < n:
        DAMPED.step(
            rng.uniform(0.95, 0.99),
            rng.uniform(1.0, 1.4),
            rng.uniform(0.3, 0.42),
            rng.uniform(0.2, 0.4),
            stiffness_update=reg,
        )
    return reg.decisions[:n]


def regulator_args(reg, vb):
    x_f = vb.x + vb.y * math.tan(vb.extra["theta_f"])
    w = DAMPED
    return [
        [vb.x, vb.y, vb.dx, vb.dy],
        x_f,
        w.parameters.vector(),
        reg.target_energy,
        (reg.k_lo, reg.k_hi),
    ]


@pytest.mark.parametrize("iterations,bounds", [(1, None), (3, None), (1, (15000.0, 20000.0))])
def test_the_regulator_graph_updates_as_the_python_regulator(iterations, bounds):
    """Same status and k' (to 1e-9 relative: the leg lengths are recomputed from the feet)."""
    extra = {} if bounds is None else {"stiffness_bounds": bounds}
    opts = EnergyRegulatorOptions(iterations=iterations, **extra)
    reg = EnergyRegulator(DAMPED, target_energy=826.0, options=opts)
    f = energy_regulator_function(iterations)
    seen = set()
    for d in virtual_bottoms(reg, 5, seed=1):
        k, code, res, e_v = outputs(f, regulator_args(reg, d.virtual_bottom))
        status = NAMES[int(code[0])]
        assert status == PY[d.status], d
        seen.add(status)
        assert abs(k[0] - d.stiffness) < 1e-9 * d.stiffness
        assert abs(e_v[0] - d.predicted_energy) < 1e-9 * d.predicted_energy
        assert abs(res[0] - abs(d.target_energy - d.predicted_energy)) < 1e-6
    if bounds is not None:
        assert "saturated" in seen


def test_compiled_regulator_agrees_with_the_graph():
    reg = EnergyRegulator(DAMPED, target_energy=826.0)
    f = energy_regulator_function()
    g = FastCall(compile_function(f))
    for d in virtual_bottoms(reg, 3, seed=4):
        a, b = (
            outputs(f, regulator_args(reg, d.virtual_bottom)),
            outputs(g, regulator_args(reg, d.virtual_bottom)),
        )
        assert a[1][0] == b[1][0] and abs(a[0][0] - b[0][0]) < 1e-9 * abs(a[0][0])


REG_BAD = {
    0: [(0.1, math.nan, 0.0, 0.0), (0.1, -0.9, 0.0, 0.0), (0.3, 1.0, 0.0, 0.0)],  # legs at l0
    1: [math.inf],
    2: [
        (0.0, 16500.0, 1.0, 0.0, 9.81, 0.05),
        (80.0, 16500.0, 1.0, -5.0, 9.81, 0.05),
        (80.0, 16500.0, 1.0, 57.0, 9.81, math.inf),
    ],
    3: [0.0, math.nan],
    4: [(0.0, 1e5), (2e4, 1e4)],
}


@pytest.mark.parametrize("index,value", [(i, v) for i, vs in REG_BAD.items() for v in vs])
def test_bad_regulator_input_gives_the_bad_input_code_and_no_nan(index, value):
    args = [(0.3, 0.9, 1.0, -0.1), 0.6, (80.0, 16500.0, 1.0, 57.0, 9.81, 0.05), 826.0, (8e3, 1e5)]
    args[index] = value
    out = outputs(energy_regulator_function(), args)
    assert NAMES[int(out[1][0])] == "bad_input"
    assert all(np.all(np.isfinite(v)) for v in out)


# -- the flat stance QP re-plan (Chen 2020 (14)) -------------------------------------------------
def _flat_case():
    from slipoc.control.flat import CHEN2020, desired_takeoff

    c = CHEN2020
    p = (c["m"], c["k"], c["l0"], c["g"])
    return p, desired_takeoff(*p, *c["target_apex"])[0]


def flat_draws(n, seed):
    """Chen 2020's touchdowns (Chen 2020 s.IV: neutral angle +- 0.1 rad), speeds disturbed by
    20 %, with the inputs a re-plan starts from."""
    from slipoc.control.flat import chen2020_touchdown

    rng = np.random.default_rng(seed)
    for _ in range(n):
        xs = chen2020_touchdown(angle_offset=rng.uniform(-0.1, 0.1))
        xs *= [1.0, rng.uniform(0.8, 1.2), 1.0, rng.uniform(0.8, 1.2)]
        yield xs, (rng.uniform(-0.03, 0.03), rng.uniform(-100.0, 100.0))


@pytest.mark.parametrize("method", ["active_set", "interior_point"])
@pytest.mark.parametrize("limits", ["constraints", "none"])
def test_the_stance_qp_graph_plans_as_clarabel(limits, method):
    """Same status and coefficients to 1e-6 (measured: 1e-10) as StanceQP.plan (clarabel),
    with either QP method in the graph (FlatQPOptions.codegen_qp)."""
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    qp = StanceQP(p, target, FlatQPOptions(limits=limits, codegen_qp=method))
    f = flat_qp_function(qp, STATUS_CODES)
    for xs, u0 in flat_draws(10, seed=0 if limits == "none" else 1):
        plan = qp.plan(xs, u0)
        coefs, T, code, res, obj = outputs(f, [xs, u0, p, target])
        assert plan.status == "ok" and NAMES[int(code[0])] == "ok"
        assert np.max(np.abs(coefs - plan.coefs.ravel())) < 1e-6
        assert abs(T[0] - plan.T) < 1e-12 and res[0] < 1e-6
        assert abs(obj[0] - plan.objective) < 1e-6 * max(1.0, plan.objective)


def test_an_infeasible_stance_qp_is_reported():
    """A deep, fast compression: the take-off conditions and the limits cannot all hold."""
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    qp = StanceQP(p, target)
    xs = np.array([math.pi / 2 + 0.5, -3.0, 0.3, -10.0])
    assert qp.plan(xs, (0.0, 0.0)).status == "infeasible"
    for method in ("active_set", "interior_point"):
        qp_m = StanceQP(p, target, FlatQPOptions(codegen_qp=method))
        out = outputs(flat_qp_function(qp_m, STATUS_CODES), [xs, (0.0, 0.0), p, target])
        assert NAMES[int(out[2][0])] == "infeasible"
        assert all(np.all(np.isfinite(v)) for v in out)


# Re-plans 7-9 ms before take-off of Chen 2020's hopper from 5 m/s starts
# (benchmarks/actuated_loop.py --batch), where the dual active set declared the QP infeasible
# and clarabel and the interior point solve it.
LATE_REPLANS = [
    ((1.04595286, -3.0125747, 0.99748319, 3.75167355), (7.49924065e-02, -3.88495369e02)),
    ((1.04640134, -3.01689595, 0.99719234, 3.75762402), (4.97299603e-02, -3.92527751e02)),
    ((1.04524967, -3.02157641, 0.99474553, 3.75989855), (4.70806890e-02, -3.91101146e02)),
]


def test_where_the_active_set_fails_the_interior_point_plans():
    """The default active-set graph hands a re-plan it does not solve to the interior point
    (a short-circuit branch): the late re-plans get the interior point's plan, status ok."""
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    f = flat_qp_function(StanceQP(p, target), STATUS_CODES)
    g = flat_qp_function(
        StanceQP(p, target, FlatQPOptions(codegen_qp="interior_point")), STATUS_CODES
    )
    for xs, u0 in LATE_REPLANS:
        a, b = outputs(f, [xs, u0, p, target]), outputs(g, [xs, u0, p, target])
        assert NAMES[int(a[2][0])] == NAMES[int(b[2][0])] == "ok"
        assert np.array_equal(a[0], b[0]) and a[3][0] < 1e-6


def test_compiled_stance_qp_agrees_with_the_graph():
    from slipoc.ocp.flat_qp import StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    f = flat_qp_function(StanceQP(p, target), STATUS_CODES)
    g = FastCall(compile_function(f))
    for xs, u0 in flat_draws(4, seed=3):
        a, b = outputs(f, [xs, u0, p, target]), outputs(g, [xs, u0, p, target])
        assert a[2][0] == b[2][0] and np.max(np.abs(a[0] - b[0])) < 1e-9


FLAT_BAD = {
    0: [(math.nan, -3.0, 1.0, -3.7), (0.0, -3.0, 1.0, -3.7), (2.0, -3.0, 1.2, -3.7)],
    1: [(math.inf, 0.0)],
    2: [(0.0, 11000.0, 1.0, 9.81), (80.0, 11000.0, 1.0, -9.81)],
    3: [(math.nan, 4.5, 0.87, 1.7)],
}


@pytest.mark.parametrize("index,value", [(i, v) for i, vs in FLAT_BAD.items() for v in vs])
def test_bad_stance_qp_input_gives_the_bad_input_code_and_no_nan(index, value):
    from slipoc.ocp.flat_qp import StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    args = [np.array([2.09, -3.0, 1.0, -3.7]), (0.0, 0.0), p, target]
    args[index] = value
    out = outputs(flat_qp_function(StanceQP(p, target), STATUS_CODES), args)
    assert NAMES[int(out[2][0])] == "bad_input"
    assert all(np.all(np.isfinite(v)) for v in out)


@pytest.mark.parametrize("method", ["active_set", "interior_point"])
@pytest.mark.parametrize(
    "index,value", [(0, (2.09, -3.0, 1.0, -1e155)), (2, (80.0, 11000.0, 1.0, 1e300))]
)
def test_finite_stance_qp_input_whose_plan_overflows_is_bad_input(method, index, value):
    """The screen passes these finite inputs but the plan overflows (StanceQP.plan:
    solver_failed); NaN failed the KKT status's comparisons, which read ok with NaN outputs."""
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    args = [np.array([2.09, -3.0, 1.0, -3.7]), (0.0, 0.0), p, target]
    args[index] = value
    qp = StanceQP(p, target, FlatQPOptions(codegen_qp=method))
    out = outputs(flat_qp_function(qp, STATUS_CODES), args)
    assert NAMES[int(out[2][0])] == "bad_input"
    assert all(np.all(v == 0) for i, v in enumerate(out) if i != 2)


def test_a_touchdown_leg_longer_than_l0_by_round_off_is_planned_as_clarabel_plans_it():
    """A touchdown state computed from flight has l = l0 up to an ulp: the screen lets it
    through (relative L0_ROUND_OFF) and the plan is StanceQP.plan's; a leg really longer than
    l0 (1e-9 relative) is still bad input."""
    from slipoc.ocp.flat_qp import StanceQP
    from slipoc.ocp.flat_qp_function import L0_ROUND_OFF, flat_qp_function

    p, target = _flat_case()
    qp = StanceQP(p, target)
    f = flat_qp_function(qp, STATUS_CODES)
    xs = np.array([2.09, -3.0, np.nextafter(p[2], 2.0) * (1 + 2 * np.finfo(float).eps), -3.7])
    assert xs[2] > p[2] and xs[2] <= p[2] * (1 + L0_ROUND_OFF)
    plan = qp.plan(xs, (0.0, 0.0))
    coefs, _, code = outputs(f, [xs, (0.0, 0.0), p, target])[:3]
    assert plan.status == "ok" and NAMES[int(code[0])] == "ok"
    assert np.max(np.abs(coefs - plan.coefs.ravel())) < 1e-6
    xs[2] = p[2] * (1 + 1e-9)
    assert NAMES[int(outputs(f, [xs, (0.0, 0.0), p, target])[2][0])] == "bad_input"


def test_stance_qp_options_without_a_graph_are_refused():
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    p, target = _flat_case()
    for o in (FlatQPOptions(limits="penalty"), FlatQPOptions(linearization_iterations=2)):
        with pytest.raises(InvalidParameterError):
            flat_qp_function(StanceQP(p, target, o), STATUS_CODES)
