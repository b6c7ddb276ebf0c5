"""The stance QP of Chen 2020 (14): boundary conditions, exact cost, solver paths, constraints."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from slipoc.control.flat import SEED003, chen2020_touchdown, desired_takeoff
from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
from slipoc.ocp.passive_reference import ReferenceBuilder

P = (SEED003["m"], SEED003["k"], SEED003["l0"], SEED003["g"])
TARGET = desired_takeoff(*P, *SEED003["target_apex"])[0]
XS_TD = chen2020_touchdown()
# A disturbed touchdown (higher apex, steeper leg): the limits and ground force bind.
XS_HARD = chen2020_touchdown(1.6, 3.5, 0.05)


def _qp(**kw):
    return StanceQP(P, TARGET, FlatQPOptions(**kw))


def test_boundary_conditions_and_takeoff():
    qp = _qp()
    u0 = np.array([0.01, 20.0])
    plan = qp.plan(XS_TD, u0).raise_for_status()
    flat0 = qp._flat0(XS_TD, u0, qp.p)
    for order in range(3):
        np.testing.assert_allclose(plan.flat([0.0], order)[0], flat0[order], atol=1e-9)
    assert plan.flat([plan.T], 2)[0, 1] == pytest.approx(-P[3], abs=1e-8)
    assert plan.flat([plan.T], 1)[0, 1] >= qp.o.eps - 1e-9
    a, b = plan.monomial()
    t = np.linspace(0, plan.T, 5)
    np.testing.assert_allclose(
        np.polynomial.polynomial.polyval(t, b), plan.flat(t)[:, 1], atol=1e-9
    )


def _oracle_passive(xs):
    """Independent Cartesian passive SLIP from a stance state (foot at the origin)."""
    m, k, l0, g = P
    th, thd, l, ld = xs
    y = np.array([l * math.cos(th), l * math.sin(th)])
    v = np.array(
        [-math.sin(th) * thd * l + math.cos(th) * ld, math.cos(th) * thd * l + math.sin(th) * ld]
    )

    def f(_, z):
        r = math.hypot(z[0], z[1])
        a = k * (l0 - r) / (m * r) * z[:2] - np.array([0.0, g])
        return np.concatenate([z[2:], a])

    def lo(_, z):
        return math.hypot(z[0], z[1]) - l0

    lo.terminal, lo.direction = True, 1.0
    sol = solve_ivp(
        f,
        (0, 1.0),
        np.concatenate([y, v]),
        events=lo,
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
        method="DOP853",
    )
    return sol.t_events[0][-1], sol.sol, f


@pytest.mark.parametrize("nq, rel", [(None, 1e-6), (30, 1e-9)])
def test_running_cost_is_integrated_exactly(nq, rel):
    """QP objective = adaptive quadrature of the cost against the exact passive reference.

    The polynomial part is exact; the reference enters through its Gauss-node
    interpolant, whose error shrinks spectrally with the number of nodes.
    """
    qp = _qp(reference="integrate", limits="none", ground_force=False, n_quadrature=nq)
    u0 = np.array([0.03, 50.0])  # a plan that differs from the reference: a non-trivial cost
    plan = qp.plan(XS_HARD, u0).raise_for_status()
    T, sol, f = _oracle_passive(XS_HARD)
    assert plan.T == pytest.approx(T, rel=1e-8)
    q, Q = qp.o.weights_running, qp.o.weights_terminal

    def cost(t):
        z = sol(t)
        ref = (z[:2], z[2:], f(t, z)[2:])
        return sum(q[i] * np.sum((plan.flat([t], i)[0] - ref[i]) ** 2) for i in range(3))

    run = quad(cost, 0, T, epsabs=1e-13, epsrel=1e-11, limit=200)[0]
    z = plan.takeoff()
    term = float(np.sum(np.asarray(Q) * (z - TARGET) ** 2))
    assert plan.objective == pytest.approx(run + term, rel=rel)


@pytest.mark.parametrize("degree", [6, 8, 12])
@pytest.mark.parametrize("xs", [XS_TD, XS_HARD], ids=["nominal", "hard"])
def test_clarabel_and_cvxpy_agree(degree, xs):
    kw = dict(degree=degree, limits="constraints")
    a = _qp(**kw).plan(xs).raise_for_status()
    assert a.iterations > 0
    b = _qp(solver="cvxpy", **kw).plan(xs).raise_for_status()
    t = np.linspace(0, a.T, 21)
    for order in range(3):
        scale = max(1.0, np.abs(a.flat(t, order)).max())
        assert np.abs(a.flat(t, order) - b.flat(t, order)).max() < 1e-6 * scale
    assert a.objective == pytest.approx(b.objective, rel=1e-6, abs=1e-9)


def test_solved_really_meets_the_constraints():
    qp = _qp(limits="constraints", linearization_iterations=1)  # the data below are the QP's
    plan = qp.plan(XS_HARD).raise_for_status()
    d, _ = qp.data(XS_HARD, np.zeros(2))
    c = plan.coefs.ravel()
    slack = d["hh"] - d["G"] @ c
    assert slack.min() > -1e-7  # every inequality holds
    assert np.sum(slack < 1e-6) >= 2  # and some are active: the case is a real test
    assert plan.violation < 1e-7
    # The linearised inputs at the collocation nodes respect the limits.
    nq, nc = qp.sq.size, qp.sc.size
    A, b = qp._linear_inputs(plan.reference, plan.T)
    u = A[2 * nq :] @ c + b[2 * nq :]
    assert np.abs(u[:nc]).max() <= qp.o.u1_max + 1e-7
    assert np.abs(u[nc:]).max() <= qp.o.u2_max + 1e-5
    # The plain P form reaches the same optimum only less accurately.
    normal = _qp(limits="constraints", form="normal", linearization_iterations=1).plan(XS_HARD)
    assert normal.objective >= plan.objective - 1e-6 * plan.objective


def test_constraints_change_the_plan_and_penalty_is_soft():
    free = _qp(limits="none", ground_force=False).plan(XS_HARD).raise_for_status()
    hard = _qp(limits="constraints").plan(XS_HARD).raise_for_status()
    soft = _qp(limits="penalty").plan(XS_HARD).raise_for_status()
    assert hard.objective > free.objective
    assert soft.objective > free.objective
    assert not np.allclose(hard.coefs, free.coefs)


def test_closed_form_reference_is_close_to_the_integrated_one():
    from slipoc.ocp.basis import gauss_nodes

    s = gauss_nodes(13)[0]
    a = ReferenceBuilder(P, s, "integrate")(XS_TD)
    b = ReferenceBuilder(P, s, "closed_form")(XS_TD)
    assert a.ok and b.ok
    assert abs(b.T - a.T) < 0.05 * a.T  # Geyer's stance time within 5% here
    assert np.abs(b.y - a.y).max() < 0.05  # [m]
    # Mid-stance, decompressing: the single-segment branch.
    mid = np.array([np.pi / 2 - 0.1, -3.2, 0.93, 0.9])
    a, b = (ReferenceBuilder(P, s, m)(mid) for m in ("integrate", "closed_form"))
    assert a.ok and b.ok and abs(b.T - a.T) < 0.1 * a.T
