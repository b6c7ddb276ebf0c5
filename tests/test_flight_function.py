"""Chen 2020 (18)-(19) as one casadi Function against the Python flight planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.control.flat import CHEN2020, desired_takeoff
from slipoc.control.flight import FlightPlanner
from slipoc.control.flight_function import flight_function
from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP

P = (CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], CHEN2020["g"])
TARGET = desired_takeoff(*P, *CHEN2020["target_apex"])[0]


@pytest.fixture(scope="module")
def paths():
    qp = StanceQP(P, TARGET)
    return FlightPlanner(qp), flight_function(qp)


def flight_states(n: int, seed: int) -> list[np.ndarray]:
    """Apex flight states near Chen 2020's hop (1.02 m, 4.5 m/s), swing leg anywhere."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        y, v = 1.02 * rng.uniform(0.9, 1.1), 4.5 * rng.uniform(0.8, 1.2)
        out.append(
            np.array([0.0, v, y, rng.uniform(-0.3, 0.3), math.pi / 2 + rng.uniform(-0.6, 0.6)])
        )
    return out


def test_the_graph_finds_the_python_planners_touchdown(paths):
    planner, F = paths
    n_ok = 0
    for xf in flight_states(12, 3):
        py = planner.plan(xf)
        th, w, T, value, status, n_eval = (float(v) for v in F(xf, P, TARGET))
        assert status == (STATUS_CODES["ok"] if py.ok else STATUS_CODES["infeasible"])
        if not py.ok:
            assert n_eval == py.evaluations == 10  # the scan only
            continue
        n_ok += 1
        # The same bounded Brent search as scipy's on the same bracket: the same points
        # evaluated, so the same angle to the QP solvers' agreement and as many QPs.
        assert th == pytest.approx(py.theta_f, abs=1e-7)
        assert value == pytest.approx(py.value, rel=1e-6)
        assert n_eval == py.evaluations
        assert T == pytest.approx((xf[3] + math.sqrt(xf[3] ** 2 - 2 * P[3] * (
            P[2] * math.sin(th) - xf[2]))) / P[3], rel=1e-12)  # fmt: skip
        assert w == pytest.approx((th - xf[4]) / T, rel=1e-12)
        assert abs(w) <= 2 * math.pi * (1 + 1e-12)
    assert n_ok >= 4  # the sample has feasible and infeasible states


def test_the_interior_point_qp_finds_the_python_planners_touchdown_too():
    """FlatQPOptions.codegen_qp = "interior_point" (the stance QPs by Mehrotra's method in the
    graph): the same status, evaluation count and angle as the Python planner (clarabel)."""
    qp = StanceQP(P, TARGET, FlatQPOptions(codegen_qp="interior_point"))
    planner, F = FlightPlanner(qp), flight_function(qp)
    for xf in flight_states(12, 3)[:4]:
        py = planner.plan(xf)
        th, _, _, _, status, n_eval = (float(v) for v in F(xf, P, TARGET))
        assert status == (STATUS_CODES["ok"] if py.ok else STATUS_CODES["infeasible"])
        assert n_eval == py.evaluations
        if py.ok:
            assert th == pytest.approx(py.theta_f, abs=1e-7)


@pytest.mark.parametrize(
    "xf, p",
    [
        ([0.0, math.nan, 1.02, 0.0, 2.0], P),
        ([0.0, 4.5, math.inf, 0.0, 2.0], P),
        ([0.0, 4.5, 1.02, 0.0, 2.0], (80.0, -1.0, 1.0, 9.81)),
        ([0.0, 4.5, 1.02, 0.0, 2.0], (80.0, 11000.0, 1.0, 0.0)),
    ],
)
def test_bad_input_gives_the_bad_input_code_and_zeros(paths, xf, p):
    _, F = paths
    out = [float(v) for v in F(xf, p, TARGET)]
    assert out[4] == STATUS_CODES["bad_input"]
    assert all(v == 0.0 for i, v in enumerate(out) if i != 4)


@pytest.mark.slow
def test_the_generated_c_is_the_graph(paths):
    from slipoc.codegen import compile_function

    _, F = paths
    C = compile_function(F)
    for xf in flight_states(4, 7):
        a = np.array([float(v) for v in F(xf, P, TARGET)])
        b = np.array([float(v) for v in C(xf, P, TARGET)])
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12, equal_nan=True)
