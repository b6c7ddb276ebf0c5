"""The C phase driver (slipoc.sim.cdriver) against the Python loop of Stepper.integrate.

Both run the same fused DOP853 step (compiled once), and the C loop follows the Python
one statement by statement, so every event time and state must agree to round-off, and
every status, on random running strides and walking steps (the two simulators that drive
Stepper.integrate phase by phase).
"""

import contextlib

import numpy as np
import pytest

import slipoc
from slipoc.codegen.compile import compilation_enabled
from slipoc.sim import running as SR
from slipoc.sim import walking as SW
from slipoc.sim.cdriver import compiled_phase

pytestmark = pytest.mark.skipif(not compilation_enabled(), reason="needs a C compiler")
FIELDS = ("t", "x", "y", "dx", "dy")


@contextlib.contextmanager
def through_c(stepper):
    """Route the stepper's unrecorded phases through the C driver."""
    assert compiled_phase(stepper.step_function, stepper.nx, stepper.ng) is not None
    before = stepper.backend
    stepper.backend = "c"
    try:
        yield
    finally:
        stepper.backend = before


@contextlib.contextmanager
def through_python(stepper):
    """The reference: Stepper.integrate's own Python loop."""
    before = stepper.backend
    stepper.backend = "python"
    try:
        yield
    finally:
        stepper.backend = before


def assert_same(a, b):
    assert a.status == b.status, (a.status, b.status)
    ea, eb = a.events(), b.events()
    assert ea.keys() == eb.keys()
    for name in ea:
        for f in FIELDS:
            va, vb = getattr(ea[name], f), getattr(eb[name], f)
            assert abs(va - vb) <= 1e-12 * max(1.0, abs(va)), (name, f, va, vb)


def running_strides(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        k, zeta = rng.uniform(250, 2000), rng.uniform(0, 0.5)
        leg = slipoc.SLIP(1.0, k, 1.0, b=2 * zeta * np.sqrt(k))
        args = (rng.uniform(1.15, 1.75), rng.uniform(0.0, 5.0), rng.uniform(-0.1, 0.5))
        yield (
            leg,
            args,
            {
                "decompression_stiffness": k * rng.uniform(1.0, 1.3),
                "liftoff_length": rng.choice([1.0, rng.uniform(0.9, 1.0)]),
            },
        )


def test_running_strides_agree_with_the_python_loop():
    cases = list(running_strides(200, seed=5))
    with through_python(SR._kit()["stepper"]):
        python = [leg.stride(*a, **kw) for leg, a, kw in cases]
    with through_c(SR._kit()["stepper"]):
        compiled = [leg.stride(*a, **kw) for leg, a, kw in cases]
    for a, b in zip(python, compiled, strict=True):
        assert_same(a, b)
    assert len({s.status for s in python}) >= 2  # more than one outcome was exercised


def test_walking_steps_agree_with_the_python_loop():
    rng = np.random.default_rng(3)
    cases = []
    for _ in range(40):
        walker = slipoc.BSLIP(
            m=80.0, k=rng.uniform(14000, 20000), l0=1.0, b=rng.choice([0.0, rng.uniform(0, 300)])
        )
        cases.append(
            (walker, (rng.uniform(0.93, 0.99), rng.uniform(0.8, 1.6), rng.uniform(0.15, 0.4)))
        )
    with through_python(SW._kit()["stepper"]):
        python = [w.step(*a) for w, a in cases]
    with through_c(SW._kit()["stepper"]):
        compiled = [w.step(*a) for w, a in cases]
    for a, b in zip(python, compiled, strict=True):
        assert_same(a, b)


def test_a_failed_phase_reports_the_same_failure():
    stepper = SR._kit()["stepper"]
    driver = compiled_phase(stepper.step_function, stepper.nx, stepper.ng)
    x0 = np.array([0.97, 0.2, -0.8, -2.0])
    p = np.array(slipoc.SLIP(1.0, 1000.0, 1.0).stance_vector())
    kw = {"h0": 1e-3, "h_max": 1e-2, "rtol": 1e-10, "atol": 1e-12, "max_steps": 3}
    events = [(0, +1)]
    with through_python(stepper):
        a = stepper.integrate(x0, p, 0.0, 10.0, events, **kw)
    b = driver.integrate(x0, p, 0.0, 10.0, events, **kw)
    assert a.failed and b.failed and a.failure == b.failure and a.event is b.event is None
    assert a.n_steps == b.n_steps and np.array_equal(a.x, b.x) and a.t == b.t
