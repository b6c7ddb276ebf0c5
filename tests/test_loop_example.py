"""The closed loop in C (slipoc.export.loop_example): the damped apex map under the deadbeat
controller for 1,000 strides with changing targets, built with make and CMake, against
Python running the same generated Functions (to 1e-8: in practice bit for bit)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from slipoc.codegen import compilation_enabled, compiler
from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.export import library
from slipoc.export import loop_example as L

needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")
N_STRIDES = 1000


@pytest.fixture(scope="module")
def python_rows():
    return L.python_loop(N_STRIDES)


def test_the_loop_decides_as_the_python_controller(python_rows):
    """Every decision of the loop is DeadbeatController's (the Python Newton around the
    compiled map) at the same apex, target and warm start; the apex follows each target."""
    import slipoc
    from slipoc.control import DeadbeatController

    rows = python_rows
    assert rows.shape == (N_STRIDES, 6)
    assert np.all(rows[:, 5] == STATUS_CODES["ok"])  # every decision reaches its model's target
    m, k, l0, b, g, _ = L.MODEL
    ctl = DeadbeatController(slipoc.SLIP(m=m, k=k, l0=l0, b=b, g=g), "damped")
    assert (tuple(ctl.lower), tuple(ctl.upper)) == (L.LOWER, L.UPPER)
    for j in range(0, N_STRIDES, 37):
        guess = rows[j - 1, 3:5] if j else L.GUESS
        step = ctl.step(rows[j, 1:3], L.TARGETS[(j // L.HOLD) % len(L.TARGETS)], guess=guess)
        u = [step.inputs["touchdown_angle"], step.inputs["decompression_stiffness"]]
        assert rows[j, 3] == pytest.approx(u[0], abs=1e-9)
        assert rows[j, 4] == pytest.approx(u[1], rel=1e-9)
    # A mismatched plant (20 % more damping): each stride misses its target by the model
    # error, so the loop settles on a fixed apex near each target in turn (deadbeat
    # control of a contracting map), within 0.1 m and 0.3 m/s of it.
    for j in range(N_STRIDES // L.HOLD):
        y, v = L.TARGETS[j % len(L.TARGETS)]
        settled = rows[j * L.HOLD + 10 : (j + 1) * L.HOLD, 1:3]
        assert np.ptp(settled, axis=0) == pytest.approx([0, 0], abs=1e-7)  # tol 1e-9 per stride
        assert abs(settled[0, 0] - y) < 0.1 and abs(settled[0, 1] - v) < 0.3
    # the interpreted Functions give the same loop (the compiled code is the graph)
    interpreted = L.python_loop(60, compiled=False)
    assert np.max(np.abs(interpreted - rows[:60]) / np.maximum(1.0, np.abs(rows[:60]))) <= 1e-8


def _check(stdout: str, rows: np.ndarray) -> None:
    c = L.parse_loop_output(stdout)
    assert c.shape == rows.shape
    assert np.max(np.abs(c - rows) / np.maximum(1.0, np.abs(rows))) <= 1e-8


@pytest.mark.slow
@needs_cc
def test_the_c_loop_built_with_make_is_the_python_loop(tmp_path, python_rows):
    out = tmp_path / "gen"
    L.write_loop_example(out)
    library.build(out, "deadbeat_loop")
    p = subprocess.run(
        [str(out / "deadbeat_loop"), str(N_STRIDES)], capture_output=True, text=True, check=True
    )
    _check(p.stdout, python_rows)


@pytest.mark.slow
@needs_cc
@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake")
def test_the_c_loop_built_with_cmake_is_the_python_loop(tmp_path, python_rows):
    out = tmp_path / "gen"
    L.write_loop_example(out)
    env = {"CC": compiler() or "cc", "PATH": __import__("os").environ["PATH"]}
    build = tmp_path / "build"
    subprocess.run(
        ["cmake", "-S", str(out), "-B", str(build)], check=True, capture_output=True, env=env
    )
    subprocess.run(
        ["cmake", "--build", str(build), "--target", "deadbeat_loop"],
        check=True,
        capture_output=True,
        env=env,
    )
    p = subprocess.run(
        [str(build / "deadbeat_loop"), "200"], capture_output=True, text=True, check=True
    )
    _check(p.stdout, python_rows[:200])


# -- the receding-horizon loop: the damped map under the generated OCP -------------------


def test_the_ocp_loops_shift_is_the_receding_horizons():
    from slipoc.closed_loop.receding import _shift_map
    from slipoc.export import ocp_loop_example as O
    from slipoc.export.decisions import speed_change_ocp

    R = speed_change_ocp()
    for blocks, per in ((R.variables, O.X_PER_STRIDE), (R.constraints, O.G_PER_STRIDE)):
        v = np.arange(sum(b.size for b in blocks), dtype=float)
        assert np.array_equal(O.shift(v, per), v[_shift_map(blocks)])


def test_each_ocp_loop_decision_is_ipopts_plan():
    """The loop on the interpreted Functions: every solve ok, and its applied input is the
    first input of IPOPT's plan (RunningOCP.solve, cold) for the same apex and targets."""
    from slipoc.export import ocp_loop_example as O
    from slipoc.export.decisions import speed_change_ocp

    rows = O.python_ocp_loop(30, compiled=False)
    assert np.all(rows[:, 5] == STATUS_CODES["ok"])
    ocp = speed_change_ocp().ocp
    for k in (0, 7, 19, 29):  # 19, 29: the horizon spans a target change
        sol = ocp.solve(rows[k, 1:3], O.targets(k).reshape(-1, 2), warm_start=False)
        assert sol.status == "ok"
        assert rows[k, 3] == pytest.approx(sol.inputs[0]["touchdown_angle"], abs=1e-7)
        assert rows[k, 4] == pytest.approx(sol.inputs[0]["decompression_stiffness"], rel=1e-8)


@pytest.mark.slow
@needs_cc
def test_the_c_ocp_loop_built_with_make_is_the_python_loop(tmp_path):
    """100 receding solves in C (the OCP's C takes 1-3 min to compile) against Python
    running the same generated Functions."""
    from slipoc.export import ocp_loop_example as O

    out = tmp_path / "gen"
    O.write_ocp_loop_example(out)
    library.build(out, "ocp_loop")
    p = subprocess.run([str(out / "ocp_loop"), "100"], capture_output=True, text=True, check=True)
    _check(p.stdout, O.python_ocp_loop(100))
