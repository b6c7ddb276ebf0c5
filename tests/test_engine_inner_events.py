"""In-step event detection against an independent tight integration (slow).

The exact simulators check every monitored event function at interior points of
each step and at every located event (slipoc.sim.engine). Before that, about 1
in 4,000 random strides on Ankarali 2010's domain crossed dx = 0 and back inside one
step and was reported "ok". Here 20,000 random strides are classified by slipoc
and by a fixed-step RK4 of the Cartesian stance about 50x finer
(tests/oracles.py), and every decision outside the oracle's resolution must agree.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
from oracles import stance_statuses_batch, walking_statuses_batch

import slipoc

pytestmark = pytest.mark.slow


def _random_strides(n, seed):
    rng = np.random.default_rng(seed)
    k = rng.uniform(250.0, 2000.0, n)
    zeta = rng.uniform(0.0, 0.5, n)
    b = 2 * zeta * np.sqrt(k)
    ya = rng.uniform(1.15, 1.75, n)
    va = rng.uniform(1.0, 5.0, n)
    theta = np.empty(n)
    for i in range(n):  # Ankarali 2010's domain: touchdown angle relative to the neutral angle
        theta[i] = slipoc.SLIP(m=1.0, k=k[i], l0=1.0).neutral_angle(ya[i], va[i]) + rng.uniform(
            -0.15, 0.25
        )
    return k, b, ya, va, theta


def test_exact_strides_agree_with_a_fine_independent_integration():
    n = 20_000
    k, b, ya, va, theta = _random_strides(n, seed=20261216)
    ref = stance_statuses_batch(1.0, k, b, 9.81, 1.0, ya, va, theta)
    ours = np.array(
        [
            slipoc.SLIP(m=1.0, k=k[i], l0=1.0, b=b[i]).stride(ya[i], va[i], theta[i]).status
            for i in range(n)
        ],
        dtype=object,
    )
    decided = ~ref["borderline"]
    assert decided.sum() > 0.99 * n, f"{n - decided.sum()} borderline strides"
    pairs = collections.Counter(zip(ref["status"][decided], ours[decided], strict=True))
    wrong = {p: c for p, c in pairs.items() if p[0] != p[1]}
    assert not wrong, f"oracle vs slipoc disagreements: {wrong} (all: {dict(pairs)})"
    # The cases that motivated the check are in the sample: backward strides whose
    # speed dips below zero only briefly, then returns (dx > 0 again before liftoff).
    assert (ref["status"] == "backward").sum() > 100


def test_exact_walking_steps_agree_with_a_fine_independent_integration():
    n = 10_000
    rng = np.random.default_rng(20261217)
    k = rng.uniform(12000.0, 25000.0, n)
    b = 2 * rng.uniform(0.0, 0.2, n) * np.sqrt(80.0 * k)
    y0, v0 = rng.uniform(0.9, 1.0, n), rng.uniform(0.5, 1.5, n)
    theta = rng.uniform(0.1, 0.5, n)
    ref = walking_statuses_batch(
        80.0, k, b, 9.81, 1.0, y0, v0, theta, steps_per_period=2000, periods=4.0
    )
    ours = np.array(
        [
            slipoc.BSLIP(m=80.0, k=k[i], l0=1.0, b=b[i]).step(y0[i], v0[i], theta[i]).status
            for i in range(n)
        ],
        dtype=object,
    )
    decided = ~ref["borderline"]
    assert decided.sum() > 0.99 * n, f"{n - decided.sum()} borderline steps"
    pairs = collections.Counter(zip(ref["status"][decided], ours[decided], strict=True))
    wrong = {p: c for p, c in pairs.items() if p[0] != p[1]}
    assert not wrong, f"oracle vs slipoc disagreements: {wrong} (all: {dict(pairs)})"
    assert {"ok", "backward", "airborne"} <= set(ref["status"][decided])
