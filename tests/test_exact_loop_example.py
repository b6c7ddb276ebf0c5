"""The closed loop in C on the exact plant (slipoc.export.exact_loop_example): the exact
running stride in C (DOP853 with event location) under the generated deadbeat controller
for 1,000 strides with changing targets, built with make and CMake, against Python running
the same compiled pieces (to 1e-8: in practice bit for bit)."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

from slipoc.codegen import compilation_enabled, compiler
from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.export import exact_loop_example as E
from slipoc.export import library
from slipoc.export import loop_example as L

needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")
N_STRIDES = 1000


@pytest.fixture(scope="module")
def python_rows():
    return E.python_exact_loop(N_STRIDES)


@needs_cc
def test_the_exact_loop_tracks_each_target_despite_the_mismatch(python_rows):
    """Every decision reaches its model's target, every exact stride lands (no FALL), and
    the apex settles on a fixed point near each target in turn: the controller's analytic
    map and the 20 % more damped exact leg together leave it 5-8 cm low and 1.5-2.3 cm/s
    slow (the map-plant loop of test_loop_example misses by the leg alone)."""
    rows = python_rows
    assert rows.shape == (N_STRIDES, 6)
    assert np.all(rows[:, 5] == STATUS_CODES["ok"])
    for j in range(N_STRIDES // L.HOLD):
        y, v = L.TARGETS[j % len(L.TARGETS)]
        settled = rows[j * L.HOLD + 10 : (j + 1) * L.HOLD, 1:3]
        assert np.ptp(settled, axis=0) == pytest.approx([0, 0], abs=1e-7)
        assert abs(settled[0, 0] - y) < 0.1 and abs(settled[0, 1] - v) < 0.05


@needs_cc
def test_each_exact_stride_is_the_python_simulators(python_rows):
    """The plant of the loop is the exact stride: the Python simulator's chain
    (slipoc.sim.running.stride, backend="python") at a row's apex and decision gives the
    next row's apex."""
    from slipoc.models import running as M
    from slipoc.sim import running as R

    params = M.RunningParams(*L.PLANT)
    for j in (0, 49, 50, 333, 998):
        y, v, th, kd = (float(x) for x in python_rows[j, 1:5])
        inputs = M.StrideInputs(th, kd, L.PLANT[2], 0.0)
        s = R.stride(params, inputs, y, v, backend="python")
        assert s.status == "ok" and s.apex is not None
        assert (s.apex.y, s.apex.dx) == pytest.approx(tuple(python_rows[j + 1, 1:3]), rel=1e-12)


def _check(stdout: str, rows: np.ndarray) -> None:
    assert "FALL" not in stdout
    c = L.parse_loop_output(stdout)
    assert c.shape == rows.shape
    assert np.max(np.abs(c - rows) / np.maximum(1.0, np.abs(rows))) <= 1e-8


@needs_cc
def test_the_exact_c_loop_built_with_make_is_the_python_loop(tmp_path, python_rows):
    out = tmp_path / "gen"
    E.write_exact_loop_example(out)
    library.build(out, "exact_deadbeat_loop")
    p = subprocess.run(
        [str(out / "exact_deadbeat_loop"), str(N_STRIDES)],
        capture_output=True,
        text=True,
        check=True,
    )
    _check(p.stdout, python_rows)


@needs_cc
@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake")
def test_the_exact_c_loop_built_with_cmake_is_the_python_loop(tmp_path, python_rows):
    out = tmp_path / "gen"
    E.write_exact_loop_example(out)
    env = {"CC": compiler() or "cc", "PATH": os.environ["PATH"]}
    build = tmp_path / "build"
    for cmd in (
        ["cmake", "-S", str(out), "-B", str(build)],
        ["cmake", "--build", str(build), "--target", "exact_deadbeat_loop"],
    ):
        subprocess.run(cmd, check=True, capture_output=True, env=env)
    p = subprocess.run(
        [str(build / "exact_deadbeat_loop"), "200"], capture_output=True, text=True, check=True
    )
    _check(p.stdout, python_rows[:200])
