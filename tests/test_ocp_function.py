"""The N-stride running OCP as one Function (slipoc.ocp.ocp_function) and its generated C.

Checked against an independent solver of the same NLP: IPOPT through RunningOCP.solve
(cold, from its own map-inverse start), which is the running_ocp study's path for
problems/running_ocp_speed_change.toml. The Function's SQP and IPOPT stop on their own
tolerances (1e-10), so the optima agree to ~1e-7 (the NLP's conditioning).
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from slipoc.closed_loop.receding import _shift_map
from slipoc.codegen import compilation_enabled, compile_function
from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.errors import InvalidParameterError
from slipoc.export import catalog, library
from slipoc.export.decisions import SPEED_CHANGE, ocp_layout, speed_change_ocp

ROOT = pathlib.Path(__file__).resolve().parents[1]
N = SPEED_CHANGE.N
NAME = f"slip_ocp_damped_{N}"
needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")


def _call(f, apex, target, warm, terrain=None):
    out = f(apex, target.ravel(), np.zeros(N) if terrain is None else terrain, *warm)
    return [np.array(o) if o.numel() > 1 else float(o) for o in out]


def _check_against_ipopt(R, out, apex, target):
    """The Function's plan is IPOPT's optimum of the same data, to the solvers' tolerance."""
    ipopt = R.ocp.solve(apex, target, warm_start=False)
    assert ipopt.status == "ok", ipopt.reason
    u_ref = np.array([[u["touchdown_angle"], u["decompression_stiffness"]] for u in ipopt.inputs]).T
    plan_ref = np.array([[a.y, a.dx] for a in ipopt.apex[1:]]).T
    u, plan = out[0].reshape(N, 2).T, out[1].reshape(N, 2).T
    assert u[0] == pytest.approx(u_ref[0], abs=1e-7)  # touchdown angles [rad]
    assert u[1] == pytest.approx(u_ref[1], rel=1e-8)  # k_d ~ 1e3 N/m
    assert plan == pytest.approx(plan_ref, abs=1e-7)
    assert out[5].ravel() == pytest.approx(ipopt.gait.x, rel=1e-7, abs=1e-7)


def test_the_catalog_function_is_the_speed_change_problem_file():
    from slipoc import problem

    p = problem.load(ROOT / "problems" / "running_ocp_speed_change.toml")
    o, m = p.study.options, p.model
    assert (m.m, m.k, m.l0, m.zeta0) == (
        SPEED_CHANGE.m,
        SPEED_CHANGE.k,
        SPEED_CHANGE.l0,
        SPEED_CHANGE.zeta0,
    )
    assert (o.dynamics, o.N, o.terminal, o.free_liftoff_length) == ("damped", N, "soft", False)
    assert (o.apex_height, o.apex_speed) == SPEED_CHANGE.apex
    assert o.target.apex_height == SPEED_CHANGE.target_height
    assert tuple(o.target.apex_speed) == SPEED_CHANGE.target_speed
    R = speed_change_ocp()
    assert o.weights == R.ocp.options.weights
    assert o.bounds.resolved(R.leg) == R.ocp.options.bounds.resolved(R.leg)
    # the header's layout of x and lam_g is the NLP's
    xs, gs = ocp_layout(N)
    names = [
        b.name if b.size == 1 else f"{b.name}[{j}]" for b in R.variables for j in range(b.size)
    ]
    assert names == [n for n, _ in xs]
    names = [
        b.name if b.size == 1 else f"{b.name}[{j}]" for b in R.constraints for j in range(b.size)
    ]
    assert names == [n for n, _ in gs]


def test_a_warm_resolve_of_new_data_is_ipopts_optimum():
    R = speed_change_ocp()
    f = R.function
    # the nominal data from its own solution: converged at once
    out = _call(f, SPEED_CHANGE.apex, SPEED_CHANGE.targets(), R.warm_start())
    assert int(out[2]) == STATUS_CODES["ok"] and float(out[3]) < 1e-8
    # new data: another start and target ramp, warm from the nominal solution
    apex, target = (1.62, 3.05), SPEED_CHANGE.targets(0.02, 0.05)
    out = _call(f, apex, target, R.warm_start())
    assert int(out[2]) == STATUS_CODES["ok"], out[2]
    assert float(out[3]) < R.kkt_tol and float(out[4]) < 1e-9
    _check_against_ipopt(R, out, apex, target)


def test_a_warm_resolve_from_the_shifted_solution_converges():
    """The receding-horizon use: apply u[:, 0], measure the next apex, shift the solution
    by one stride as the warm start, extend the targets by one, solve again."""
    R = speed_change_ocp()
    f = R.function
    apex, target = SPEED_CHANGE.apex, SPEED_CHANGE.targets()
    out = _call(f, apex, target, R.warm_start())
    sx, sg = _shift_map(R.variables), _shift_map(R.constraints)
    for step in range(3):
        x, lx, lg = out[5].ravel(), out[6].ravel(), out[7].ravel()
        apex = tuple(out[1].ravel()[:2] + [0.005, -0.02])  # the plan's next apex, a little off
        target = np.vstack([target[1:], target[-1] + [0.0, 0.1]])
        out = _call(f, apex, target, (x[sx], lx[sx], lg[sg]))
        assert int(out[2]) == STATUS_CODES["ok"], (step, out[2], out[3])
    _check_against_ipopt(R, out, apex, target)


def _bad_cases():
    R = speed_change_ocp()
    x0, lx, lg = R.warm_start()
    good = [np.array(SPEED_CHANGE.apex), SPEED_CHANGE.targets().ravel(), np.zeros(N), x0, lx, lg]
    cases = []
    for k, i, v in (
        (0, 0, np.nan),  # apex height NaN
        (0, 1, -0.5),  # negative speed
        (0, 0, -0.1),  # apex below the ground
        (1, 7, np.inf),  # stride 3's target speed
        (1, 4, 200.0),  # stride 2's target 200 m high
        (2, 4, 50.0),  # ground 50 m high
        (3, 7, np.nan),  # the warm start
        (5, 0, -np.inf),
    ):
        args = [a.copy() for a in good]
        args[k][i] = v
        cases.append(args)
    return cases


def _assert_refused(out):
    assert int(np.array(out[2]).ravel()[0]) == STATUS_CODES["bad_input"]
    for j, o in enumerate(out):
        if j != 2:
            assert np.all(np.array(o) == 0.0), j


def test_bad_inputs_give_the_bad_input_code_and_zeros():
    f = speed_change_ocp().function
    for args in _bad_cases():
        _assert_refused(f(*args))


def test_options_without_an_analytic_map_are_refused():
    from slipoc import SLIP
    from slipoc.ocp import RunningOCPOptions
    from slipoc.ocp.ocp_function import RunningOCPFunction

    leg = SLIP(m=1.0, k=1500.0, l0=1.0)
    for o in (
        RunningOCPOptions(N=3, dynamics="exact"),
        RunningOCPOptions(N=3, free_liftoff_length=True),
    ):
        with pytest.raises(InvalidParameterError):
            RunningOCPFunction(leg, o, STATUS_CODES)


def test_the_header_documents_arguments_units_and_status_codes():
    text = library.wrapper_header(NAME)
    for code, name in (
        (0, "ok"),
        (1, "saturated"),
        (2, "not_converged"),
        (3, "infeasible"),
        (4, "bad_input"),
    ):
        assert f"{code} {name}" in text
    assert "stride[9].decompression_stiffness  [N/m]" in text
    assert "u[0] touchdown_angle  [rad]" in text
    assert "stride[3].continuity[1]  [1/m/s]" in text
    assert catalog.entry(NAME).decision


@pytest.mark.slow
@needs_cc
def test_the_generated_c_is_the_function_and_screens_bad_inputs():
    """C against the interpreted graph (to 1e-8; the same code, so in practice exact) on
    warm re-solves of new data, and the bad-input code from C."""
    f = catalog.get(NAME)
    c = compile_function(f)
    assert c.is_a("External")
    args = catalog.sample(NAME, 4, seed=3)
    for j in range(4):
        col = [a[:, j] for a in args]
        ref, got = f(*col), c(*col)
        assert int(ref[2]) in (STATUS_CODES["ok"], STATUS_CODES["saturated"])
        for r, g in zip(ref, got, strict=True):
            r, g = np.array(r), np.array(g)
            assert np.max(np.abs(g - r) / np.maximum(1.0, np.abs(r))) <= 1e-8
    for bad in _bad_cases():
        _assert_refused(c(*bad))


def test_the_status_codes_follow_the_kkt_conditions():
    """Three strides (a small OCP of its own): an out-of-reach target saturates the box, a
    budget that ends away from the KKT point is not_converged, an unreachable hard terminal
    (or a step budget too short to restore the dynamics) is infeasible."""
    from slipoc.ocp import RunningOCPOptions
    from slipoc.ocp.ocp_function import RunningOCPFunction

    R = speed_change_ocp()
    n = 3
    ramp = np.array([[1.6, 3.1]] * n)
    soft = RunningOCPFunction(R.leg, RunningOCPOptions(N=n), STATUS_CODES, target=ramp)
    x0, lx, lg = soft.warm_start()
    out = _flat(soft.function([1.6, 3.0], np.ravel([[1.6, 6.0]] * n), np.zeros(n), x0, lx, lg))
    assert out[2] == STATUS_CODES["saturated"]  # 6 m/s in 3 strides: an input at its bound
    u = out[0].reshape(n, 2)
    assert np.any(
        np.isclose(u, [soft.lbx[0], soft.lbx[1]], atol=1e-9)
        | np.isclose(u, [soft.ubx[0], soft.ubx[1]], atol=1e-9)
    )
    short = RunningOCPFunction(R.leg, RunningOCPOptions(N=n), STATUS_CODES, max_iter=1, target=ramp)
    x0, lx, lg = short.warm_start()
    out = _flat(short.function([1.6, 3.0], ramp.ravel(), np.zeros(n), x0, lx, 1.01 * lg))
    assert out[2] == STATUS_CODES["not_converged"] and out[3] > short.kkt_tol and out[4] < 1e-9
    out = _flat(short.function([1.6, 3.0], np.ravel([[1.7, 3.6]] * n), np.zeros(n), x0, lx, lg))
    assert out[2] == STATUS_CODES["infeasible"] and out[4] > short.feasibility_tol
    hard = RunningOCPFunction(
        R.leg, RunningOCPOptions(N=n, terminal="hard"), STATUS_CODES, target=ramp
    )
    x0, lx, lg = hard.warm_start()
    out = _flat(hard.function([1.6, 3.0], np.ravel([[1.6, 10.0]] * n), np.zeros(n), x0, lx, lg))
    assert out[2] == STATUS_CODES["infeasible"] and out[4] > 1.0  # 10 m/s is out of reach


def _flat(out):
    return [np.array(o).ravel() if o.numel() > 1 else float(o) for o in out]
