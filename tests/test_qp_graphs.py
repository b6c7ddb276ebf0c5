"""The QP solvers written as casadi graphs (slipoc.ocp.qp_active, slipoc.ocp.qp_ipm) against
clarabel and the exact KKT conditions on random strictly convex QPs."""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from slipoc.errors import InvalidParameterError
from slipoc.ocp.qp_active import active_set_qp_function
from slipoc.ocp.qp_ipm import ipm_qp_function

N, M, K = 6, 16, 4  # unknowns, inequalities, mirrored rows (the stance QP's shape, smaller)
SOLVERS = {"active_set": active_set_qp_function, "interior_point": ipm_qp_function}


def _clarabel(H, g, A, b):
    """The independent answer: clarabel's interior point to 1e-12."""
    s = clarabel.DefaultSettings()
    s.verbose, s.tol_gap_abs, s.tol_gap_rel, s.tol_feas = False, 1e-12, 1e-12, 1e-12
    sol = clarabel.DefaultSolver(
        sp.csc_matrix(np.triu(H)), g, sp.csc_matrix(A), b, [clarabel.NonnegativeConeT(len(b))], s
    ).solve()
    return str(sol.status), np.array(sol.x), np.array(sol.z)


def _problems(n_cases: int, seed: int, infeasible_every: int = 0):
    """Random QPs with two-sided rows (the last K rows minus the K before them), some with
    the unconstrained minimiser far outside so that several constraints are active."""
    rng = np.random.default_rng(seed)
    for i in range(n_cases):
        F = rng.normal(size=(N + 3, N))
        H = F.T @ F + 1e-3 * np.eye(N)
        g = rng.normal(size=N) * (10.0 if i % 3 == 0 else 2.0)
        Au = rng.normal(size=(M - K, N))
        A = np.vstack([Au, -Au[M - 2 * K : M - K]])
        b = rng.uniform(0.1, 2.0, M)
        if infeasible_every and i % infeasible_every == 0:
            b[-1] = -b[M - K - 1] - 0.5  # l > u on the last two-sided row
        yield H, g, A, b


def _call(f, *args):
    return [np.array(v, float).ravel() for v in f(*args)]


@pytest.mark.parametrize("method", sorted(SOLVERS))
def test_graph_qp_solves_as_clarabel_and_meets_kkt(method):
    """Same optimum (1e-6 on x) and multipliers as clarabel; the KKT conditions at the
    answer: stationarity, primal and dual feasibility and complementarity."""
    f = SOLVERS[method](N, M, mirrored=K)
    n_active = []
    for H, g, A, b in _problems(60, seed=1):
        status, x_ref, z_ref = _clarabel(H, g, A, b)
        assert status == "Solved"
        x, z, iters, conv = _call(f, H, g, A, b)
        # the interior point stops at 1e-11 or returns its best iterate (flag 0)
        assert iters[0] <= 40 and (conv[0] == 1 or method == "interior_point")
        assert np.max(np.abs(x - x_ref)) < 1e-6 * max(1.0, np.max(np.abs(x_ref)))
        assert np.max(np.abs(z - z_ref)) < 1e-5 * max(1.0, np.max(np.abs(z_ref)))
        scale = max(1.0, np.max(np.abs(g)))
        assert np.max(np.abs(H @ x + g + A.T @ z)) < 1e-8 * scale
        assert np.max(A @ x - b) < 1e-8 and np.min(z) > -1e-12
        assert np.max(np.abs(z * (A @ x - b))) < 1e-8 * scale
        n_active.append(int(np.sum(z > 1e-8)))
    assert max(n_active) >= 3 and min(n_active) == 0  # the cases cover several active sets


def test_active_set_drops_constraints_on_the_way():
    """The dual method's partial steps: on some cases it takes more iterations than there are
    active constraints at the optimum, i.e. a constraint was added and dropped again, and
    still ends at clarabel's optimum."""
    f = active_set_qp_function(N, M, mirrored=K)
    dropped = 0
    for H, g, A, b in _problems(60, seed=2):
        _, x_ref, _ = _clarabel(H, g, A, b)
        x, z, iters, conv = _call(f, H, g, A, b)
        assert conv[0] == 1 and np.max(np.abs(x - x_ref)) < 1e-6 * max(1.0, np.abs(x_ref).max())
        dropped += iters[0] > np.sum(z > 0)  # an add per active constraint, the rest drops
    assert dropped > 0


def test_active_set_out_of_budget_is_not_converged():
    """Where the budget runs out before the optimum the flag is 0 and the count is the budget
    (the stance QP then reports not_converged, not infeasible)."""
    f = active_set_qp_function(N, M, max_iter=2, mirrored=K)
    cut = 0
    for H, g, A, b in _problems(30, seed=6):
        _, x_ref, z_ref = _clarabel(H, g, A, b)
        x, _, iters, conv = _call(f, H, g, A, b)
        if np.sum(z_ref > 1e-8) > 2:  # at least 3 adds needed
            assert conv[0] == 0 and iters[0] == 2 and np.max(A @ x - b) > 1e-8
            cut += 1
    assert cut > 0


@pytest.mark.parametrize("method", sorted(SOLVERS))
def test_graph_qp_reports_an_infeasible_problem(method):
    """l > u on a two-sided row: clarabel proves infeasibility, the graph does not converge
    and its answer violates the constraints (the stance QP's status reads that)."""
    f = SOLVERS[method](N, M, mirrored=K)
    for H, g, A, b in _problems(4, seed=3, infeasible_every=1):
        assert _clarabel(H, g, A, b)[0] == "PrimalInfeasible"
        x, z, _, conv = _call(f, H, g, A, b)
        assert conv[0] == 0 and np.all(np.isfinite(x)) and np.all(np.isfinite(z))
        assert np.max(A @ x - b) > 1e-3


def test_active_set_without_mirrored_rows_and_its_argument_check():
    f = active_set_qp_function(N, M)
    for H, g, A, b in _problems(10, seed=4):
        A = np.random.default_rng(5).normal(size=(M, N))  # no two-sided structure
        _, x_ref, _ = _clarabel(H, g, A, b)
        x, _, _, conv = _call(f, H, g, A, b)
        assert conv[0] == 1 and np.max(np.abs(x - x_ref)) < 1e-6 * max(1.0, np.abs(x_ref).max())
    with pytest.raises(InvalidParameterError):
        active_set_qp_function(N, M, mirrored=M)


@pytest.mark.parametrize("method", sorted(SOLVERS))
@pytest.mark.parametrize("where", ["H", "g", "A", "b"])
def test_graph_qp_with_a_nan_in_its_data_is_not_converged(method, where):
    """A NaN fails every comparison: a NaN row or bound was never "violated" and a NaN H or
    g stopped the active set at once, both flagged converged (with x infinite for H, g)."""
    f = SOLVERS[method](N, M, mirrored=K)
    data = dict(zip("HgAb", map(np.array, next(_problems(1, seed=1))), strict=True))
    data[where].flat[0] = np.nan
    _, _, _, conv = _call(f, data["H"], data["g"], data["A"], data["b"])
    assert conv[0] == 0
