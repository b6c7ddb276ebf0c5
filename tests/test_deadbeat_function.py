"""The deadbeat controller as one casadi Function (slipoc.control.deadbeat_function).

Checked against the Python controller it transcribes (DeadbeatController.step, the
projected Newton of Ankarali 2010 s.5.2), interpreted and as compiled C, and for the
input screen that returns the bad-input code instead of NaN.
"""

import math

import numpy as np
import pytest

import slipoc
from slipoc.codegen import FastCall, compile_function
from slipoc.control import DeadbeatController
from slipoc.control.deadbeat_function import (
    STATUS_CODES,
    STATUS_MEANINGS,
    deadbeat_function,
    status_header,
)
from slipoc.errors import InvalidParameterError

LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
NAMES = {code: name for name, code in STATUS_CODES.items()}
PARAMS = LEG.parameters.vector()


def inputs(guess, ground_height=0.0):
    """The Function's ``inputs``: the warm start, the default liftoff length, the ground."""
    return np.array([*guess, LEG.l0, ground_height])


def decide(f, controller, apex, target, guess, tol=1e-9):
    u, code, res, pred, it = (
        np.asarray(v, dtype=float).ravel()
        for v in f(apex, target, PARAMS, inputs(guess), controller.lower, controller.upper, tol)
    )
    return u, NAMES[int(code[0])], float(res[0]), pred, int(it[0])


def draws(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (
            (rng.uniform(0.9, 1.8), rng.uniform(0.0, 5.0)),
            (rng.uniform(1.1, 1.8), rng.uniform(1.0, 5.0)),
            [rng.uniform(0.0, 0.5), rng.uniform(800.0, 4000.0)],
        )


@pytest.mark.parametrize("method", ["damped", "geyer"])
def test_the_graph_decides_as_the_python_controller(method):
    """Same status on every draw; the same inputs to 1e-12 where Newton converges, and
    to 1e-6 (scaled by the box) where the target is out of reach: a saturated iterate
    creeps along a bound, where the closed-form 2x2 solve and numpy's lstsq round
    differently."""
    c = DeadbeatController(LEG, method)
    f = deadbeat_function(method)
    seen = set()
    for apex, target, guess in draws(120, seed=7):
        s = c.step(apex, target, guess=guess)
        u, status, res, pred, it = decide(f, c, apex, target, guess)
        expected = "infeasible" if s.status == "failed" else s.status
        assert status == expected, (apex, target, guess, s)
        seen.add(status)
        scale = np.array([1.0, c.upper[1]])
        du = np.max(
            np.abs(u - [s.inputs["touchdown_angle"], s.inputs["decompression_stiffness"]]) / scale
        )
        if status == "ok":
            assert du < 1e-12 and it == s.iterations and res < 1e-9
            assert np.allclose(pred, target, atol=1e-9)
        else:
            assert du < 1e-6 and abs(res - s.residual) < 1e-6
        assert np.all(c.lower <= u) and np.all(u <= c.upper)
    assert {"ok", "saturated"} <= seen


def test_compiled_c_agrees_with_the_graph():
    c = DeadbeatController(LEG, "damped")
    f = deadbeat_function("damped")
    compiled = FastCall(compile_function(f))
    for apex, target, guess in draws(30, seed=3):
        a = decide(f, c, apex, target, guess)
        b = decide(lambda *x: [np.array(v).copy() for v in compiled(*x)], c, apex, target, guess)
        assert a[1] == b[1] and a[4] == b[4]
        assert np.allclose(a[0], b[0], rtol=1e-12, atol=1e-12)


def test_a_stride_that_fails_for_every_input_is_infeasible():
    """Apex below every touchdown height of the box: no input gives a stride."""
    c = DeadbeatController(
        LEG,
        "damped",
        slipoc.control.DeadbeatOptions(
            bounds=slipoc.models.inputs.InputBounds(touchdown_angle=(0.0, 0.3))
        ),
    )
    u, status, res, pred, _ = decide(
        deadbeat_function("damped"), c, (0.5, 3.0), (1.2, 3.0), [0.1, 1500.0]
    )
    assert c.step((0.5, 3.0), (1.2, 3.0), guess=[0.1, 1500.0]).status == "failed"
    assert status == "infeasible" and np.all(np.isfinite(u)) and res == 0


BAD = {
    "apex": [(math.nan, 3.0), (1.2, math.inf), (0.0, 3.0), (1.2, -1.0)],
    "target": [(math.nan, 3.0), (1.2, -math.inf)],
    "inputs": [(0.1, 1500.0, 1.0, math.nan), (math.nan, 1500.0, 1.0, 0.0)],
    "params": [(1.0, 1500.0, 1.0, 7.7, 9.81, math.inf)],
    "lower": [(1.3, 750.0), (-2.0, 750.0), (0.0, 0.0)],  # above upper; beyond -pi/2; k <= 0
    "upper": [(0.2, 7500.0), (2.0, 7500.0)],
    "tol": [0.0, -1.0, math.nan],
}


@pytest.mark.parametrize("name,value", [(name, v) for name, values in BAD.items() for v in values])
def test_bad_input_gives_the_bad_input_code_and_no_nan(name, value):
    f = deadbeat_function("damped")
    args = {
        "apex": (1.6, 3.0),
        "target": (1.7, 3.5),
        "params": PARAMS,
        "inputs": inputs((0.1, 1500.0)),
        "lower": (0.25, 750.0),
        "upper": (1.2, 7500.0),
        "tol": 1e-9,
    }
    args[name] = value
    out = f.call(args)
    assert int(out["status"]) == STATUS_CODES["bad_input"]
    assert all(np.all(np.isfinite(np.array(v))) for v in out.values())
    assert int(out["iterations"]) == 0


@pytest.mark.parametrize(
    "index,value", [(0, 0.0), (1, -1.0), (2, 0.0), (3, -0.5), (4, 0.0), (0, math.nan)]
)
def test_bad_model_parameters_give_the_bad_input_code(index, value):
    p = PARAMS.copy()
    p[index] = value
    out = deadbeat_function("damped").call(
        {
            "apex": (1.6, 3.0),
            "target": (1.7, 3.5),
            "params": p,
            "inputs": inputs((0.1, 1500.0)),
            "lower": (0.0, 750.0),
            "upper": (1.2, 7500.0),
            "tol": 1e-9,
        }
    )
    assert int(out["status"]) == STATUS_CODES["bad_input"]


def test_closed_loop_on_the_exact_model_matches_the_python_controller():
    """Ten strides of the exact SLIP, each decision from the graph (warm-started with the
    previous one), against DeadbeatController.run: the same apexes to 1e-9."""
    c = DeadbeatController(LEG, "damped")
    reference = c.run(10, 1.6, 3.0, target=(1.7, 3.5))
    f = deadbeat_function("damped")
    first = c.step((1.6, 3.0), (1.7, 3.5))  # the Python path's first guess (neutral angle)
    c.reset()
    guess = [first.inputs["touchdown_angle"], first.inputs["decompression_stiffness"]]
    state = {"guess": None}

    def control(i, apex):
        g = guess if state["guess"] is None else state["guess"]
        u, status, *_ = decide(f, c, (apex.y, apex.dx), (1.7, 3.5), g)
        assert status in ("ok", "saturated")
        state["guess"] = list(u)
        return {"touchdown_angle": u[0], "decompression_stiffness": u[1]}

    run = LEG.simulate(10, 1.6, 3.0, control)
    assert run.ok and reference.ok
    for a, b in zip(run.events, reference.run.events, strict=True):
        assert abs(a.y - b.y) < 1e-9 and abs(a.dx - b.dx) < 1e-9


def test_options_and_the_status_header():
    with pytest.raises(InvalidParameterError):
        deadbeat_function("exact")
    with pytest.raises(InvalidParameterError):
        deadbeat_function("damped", max_iter=0)
    header = status_header()
    for name, code in STATUS_CODES.items():
        assert f"#define SLIPOC_STATUS_{name.upper()} {code}" in header
        assert STATUS_MEANINGS[name]
    assert sorted(STATUS_CODES.values()) == list(range(len(STATUS_CODES)))
