"""The flat stance QP against the full stance NLP on the exact dynamics (Chen 2020 (14), (1)).

The NLP has neither of the QP's approximations (polynomial flat outputs, linearised
limits), so on the same cost functional its optimum is at most the QP's (up to its own
discretisation); both take off on Chen 2020's S_TO and near the same state.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slipoc.control.flat import CHEN2020, chen2020_touchdown, desired_takeoff
from slipoc.models import actuated as M
from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
from slipoc.ocp.flat_qp_nlp import compare_with_qp, solve_stance_nlp

# IPOPT solves each NLP in 2-10 s: the module runs with the slow tests.
pytestmark = pytest.mark.slow

#: IPOPT's constraint tolerance on the input limits (it satisfies them to ~1e-8 relative).
SLACK = 1e-4

P = (CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], CHEN2020["g"])
Y_A, V_A = CHEN2020["target_apex"]


@pytest.fixture(scope="module")
def qp():
    return StanceQP(P, desired_takeoff(*P, Y_A, V_A)[0])


@pytest.fixture(scope="module")
def nominal(qp):
    xs = chen2020_touchdown(Y_A, V_A, 0.0)
    return xs, compare_with_qp(qp, xs)


def test_both_solve_and_the_dense_rule_gives_the_qps_own_objective(nominal):
    _, r = nominal
    assert r["status_qp"] == r["status_nlp"] == "ok"
    # The QP's trajectory is smooth: its Gauss cost and the dense trapezoid agree.
    assert r["cost_qp_dense"] == pytest.approx(r["cost_qp"], rel=1e-4)


def test_the_nlp_optimum_is_no_worse_and_close(nominal):
    """Measured on Chen 2020's nominal touchdown: the QP is 0.3 % above the NLP."""
    _, r = nominal
    assert r["cost_nlp_dense"] <= r["cost_qp_dense"] * (1 + 1e-4)
    assert r["cost_nlp_dense"] >= 0.9 * r["cost_qp_dense"]
    np.testing.assert_allclose(r["takeoff_nlp"], r["takeoff_qp"], atol=1e-3)
    assert r["peak_u1_nlp"] <= 0.1 + SLACK and r["peak_u2_nlp"] <= 400.0 + SLACK


def test_the_nlp_takes_off_on_s_to_and_its_trajectory_is_the_dynamics(qp):
    xs = chen2020_touchdown(Y_A, V_A * 1.05, 0.0)
    nlp = solve_stance_nlp(qp, xs)
    assert nlp.ok
    p = np.asarray(P)
    y, yd, ydd = (
        np.asarray(v).ravel() for v in M.functions()["flat_from_state"](nlp.x[-1], nlp.u[-1], p)
    )
    assert ydd[1] == pytest.approx(-P[3], abs=1e-8)  # zero vertical ground force at T
    assert yd[1] >= qp.o.eps - 1e-9
    rhs = M.functions()["stance_rhs"]

    def f(t, x):
        u = [np.interp(t, nlp.t, nlp.u[:, 0]), np.interp(t, nlp.t, nlp.u[:, 1])]
        return np.asarray(rhs(x, u, p)).ravel()

    sol = solve_ivp(f, (0.0, nlp.t[-1]), xs, method="DOP853", rtol=1e-12, atol=1e-12,
                    max_step=float(np.diff(nlp.t).min()))  # fmt: skip
    np.testing.assert_allclose(sol.y[:, -1], nlp.x[-1], atol=1e-7)


def test_exact_limits_bind_where_the_linearised_ones_let_the_true_input_past():
    """With a tight hip-torque limit, the QP's linearised constraint holds at its nodes but
    its true input (by flatness) may exceed the limit; the NLP's never does."""
    qp = StanceQP(P, desired_takeoff(*P, Y_A, V_A)[0], FlatQPOptions(u2_max=150.0))
    xs = chen2020_touchdown(Y_A, V_A * 1.1, 0.05)
    r = compare_with_qp(qp, xs)
    assert r["status_nlp"] == "ok"
    assert r["peak_u2_nlp"] <= 150.0 + SLACK
    if r["status_qp"] == "ok":
        assert r["cost_nlp_dense"] <= r["cost_qp_dense"] * (1 + 1e-4) or (
            r["peak_u2_qp"] > 150.0 + 1e-6  # the QP's plan is not feasible for the NLP
        )
