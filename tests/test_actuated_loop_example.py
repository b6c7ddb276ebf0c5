"""The actuated hopper's closed loop in C (slipoc.export.actuated_loop_example): Chen 2020's
flat-QP controller (the stance QP (14) and the flight optimisation (18)-(19) as generated
Functions) on the actuated SLIP's ZOH run in C for 20 strides, built with make and CMake,
against Python running the same generated Functions (to 1e-8: in practice bit for bit) and
against today's FlatController (clarabel for the QPs)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from c_programs import built_with

from slipoc.codegen import compilation_enabled
from slipoc.export import actuated_loop_example as E

needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")
N = E.N_STRIDES


@pytest.fixture(scope="module")
def c_run():
    """The run of the compiled library from Python (the loop's generated code, built by
    slipoc.codegen's cache)."""
    return E.python_loop(N, backend="c")


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-8) -> bool:
    return a.shape == b.shape and bool(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))) <= tol)


@needs_cc
def test_the_compiled_loop_is_the_python_simulators_on_the_same_functions(c_run):
    """Twenty strides (about 6,600 ZOH samples, 120 stance QPs, 150 flight optimisations):
    the Python simulator sampling the same compiled Functions gives the same apexes,
    touchdown and take-off times, flight plans and counters."""
    py, rp = E.python_loop(N, backend="python")
    assert c_run[1].status == rp.status == "ok"
    assert _close(c_run[0], py, 1e-8)
    assert c_run[1].stats == rp.stats
    assert rp.stats["stance_plans"] >= 100 and rp.stats["flight_plans"] >= 100
    assert rp.stats["stance_plans_failed"] == 0


@needs_cc
def test_the_loop_is_the_flat_controller_within_the_qp_tolerance(c_run):
    """FlatController in the matching configuration (controller(): receding at 20 Hz, ZOH at
    1 kHz, one linearisation, no penalty fallback, the same target and start), clarabel for
    every QP: all twenty apexes agree within the QP tolerance. (Before the stance QP's screen
    let l exceed l0 by round-off, the generated flight optimisation scored touchdown states
    with l = l0 + 1 ulp inadmissible and the runs parted from the fifth apex.)"""
    rows, run = c_run
    assert run.status == "ok" and len(rows) == N
    ctl = E.controller()
    ref = ctl.run(E.start_state(ctl), n_strides=N)
    assert ref.status == "ok"
    a = np.array([[e["t"], e["x"], e["y"], e["dx"]] for e in ref.apex[1:]])
    assert a.shape == rows[:, 1:5].shape
    # within the QP's tolerance (kkt_tol 1e-6), relative to the position's scale
    assert _close(rows[:, 1:5], a, 1e-6)
    # both steer towards the passive gait through Chen 2020's target apex (1.02 m, 4.5 m/s)
    assert np.all(np.abs(rows[:, 3] - 1.02) < 0.01) and np.all(np.abs(rows[:, 4] - 4.5) < 0.02)
    assert run.stats["flight_plans"] == sum(r["phase"] == "flight" for r in ref.plans)


@needs_cc
@pytest.mark.parametrize(
    "tool",
    [
        "make",
        pytest.param(
            "cmake",
            marks=[
                pytest.mark.slow,
                pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake"),
            ],
        ),
    ],
)
def test_the_c_loop_built_is_the_python_loop(tool, tmp_path, c_run):
    """The program, built with make (and CMake, slow), prints the compiled run's apexes,
    plans and counters (the same generated code: bit for bit)."""
    prog = built_with(tool, tmp_path, E.write_actuated_loop_example, "actuated_flat_loop")
    p = subprocess.run([str(prog), str(N)], capture_output=True, text=True, check=True)
    assert "FALL" not in p.stdout
    got, stats = E.parse_output(p.stdout)
    assert _close(got, c_run[0], 1e-8)
    assert stats == c_run[1].stats


def test_slipoc_codegen_writes_the_loop_examples(tmp_path, capsys):
    """``slipoc codegen --loop PROGRAM`` writes the program, its run's C and the library it
    links (the writer's files); NAMEs with --loop are refused (exit 2)."""
    from slipoc.export import command

    out = tmp_path / "gen"
    assert command.main(["codegen", "--loop", "actuated_flat_loop", "--out", str(out)]) == 0
    assert (out / "actuated_flat_loop.c").read_text() == E.loop_source()
    for f in ("slipoc_actuated.h", "actuated_stance_poly0_dop853_step.c", "Makefile"):
        assert (out / f).is_file()
    assert "actuated_flat_loop:" in (out / "Makefile").read_text()
    assert "make actuated_flat_loop" in capsys.readouterr().out
    bad = ["codegen", "--loop", "deadbeat_loop", "actuated_flight_rhs", "--out", str(out)]
    assert command.main(bad) == 2
