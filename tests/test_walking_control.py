"""Shahbazi 2017 s.6 walking controllers: touchdown-angle policy (61), stiffness update (63).

Every walk runs on the exact model (BSLIP.step(method="exact")); the maps only predict.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import slipoc
from slipoc.cli import main
from slipoc.control.walking import (
    THETA_MAX,
    EnergyRegulator,
    EnergyRegulatorOptions,
    TouchdownPolicy,
    TouchdownPolicyOptions,
    walk,
)

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
M, K, L0 = 80.0, 16500.0, 1.0  # Shahbazi 2017 s.6


def lossless():
    return slipoc.BSLIP(M, K, L0)


def damped(xi0):
    return slipoc.BSLIP(M, K, L0, b=2 * xi0 * math.sqrt(M * K))


@pytest.fixture(scope="module")
def neutral_gait():
    """A symmetric lossless step on the 806 J level (y = 0.98 m)."""
    w = lossless()
    y = 0.98
    v = w.level_speed(806.0, y)
    th = w.neutral_angle(y, v)
    assert math.isfinite(th)
    return w, y, v, th


def test_level_speed_is_on_the_energy_level():
    w = lossless()
    v = w.level_speed(826.0, 0.97)
    assert w.vlo_energy(0.97, v) == pytest.approx(826.0, abs=1e-9)
    assert math.isnan(w.level_speed(700.0, 0.97))  # below the potential energy there


def test_policy_keeps_a_neutral_gait_walking_where_perturbed_constant_angles_fail(neutral_gait):
    w, y, v, th = neutral_gait
    run = walk(w, 50, y, v)  # (61) on the PB map, exact plant
    assert run.status == "ok" and run.stable(50)
    assert all(d.status in ("ok", "at_bound") for d in run.decisions)
    # The lossless walker keeps its energy; the controller changes the angle only.
    assert max(abs(e - 806.0) for e in run.energies) < 1e-5
    # The policy's first angle is the neutral one (the PB map is accurate there) ...
    assert run.touchdown_angles[0] == pytest.approx(th, abs=math.radians(0.5))
    # ... but the same gait with a constant angle 1 deg off falls within a few steps.
    for d in (-1.0, 1.0):
        const = walk(w, 50, y, v, touchdown_angle=th + math.radians(d))
        assert not const.stable(50) and const.n_steps < 20


def test_policy_angles_respect_the_seed_interval(neutral_gait):
    w, y, v, _ = neutral_gait
    pol = TouchdownPolicy(w)
    # A far-off target pushes the minimiser to a bound: it must stay inside [65, 90) deg.
    for target in ((y, v, 0.0), (0.90, 2.0, 0.0), (1.0, 0.3, 0.0)):
        d = pol.decide((y, v, 0.0), target)
        assert 0.0 < d.touchdown_angle <= THETA_MAX + 1e-12
        assert 65.0 - 1e-9 <= math.degrees(d.alpha) < 90.0
        assert d.evaluations > 0 and d.solve_time > 0
    # A narrower interval is honoured too.
    narrow = TouchdownPolicy(w, TouchdownPolicyOptions(touchdown_angle_bounds=(0.2, 0.25)))
    d = narrow.decide((y, v, 0.0), (0.90, 2.0, 0.0))
    assert 0.2 < d.touchdown_angle <= 0.25


def test_policy_minimum_matches_a_fine_scan_of_the_map(neutral_gait):
    w, y, v, _ = neutral_gait
    pol = TouchdownPolicy(w)
    target = np.array([y, v, 0.0])
    start = (0.97, v * 1.02, 0.05)
    d = pol.decide(start, target)
    grid = np.linspace(pol.lower, pol.upper, 2001)
    costs = [np.linalg.norm(pol.predict(start, t)[0] - target) for t in grid]
    best = np.nanmin(costs)
    assert d.cost <= best + 1e-9
    # The chosen angle's predicted step is a valid map step.
    assert pol.predict_step(start, d.touchdown_angle).ok


def test_vb_to_vlo_map_predicts_the_exact_next_vlo():
    for xi0 in (0.0, 0.1, 0.2):
        w = damped(xi0)
        reg = EnergyRegulator(w, 826.0)
        s = w.step(0.97, 1.197, math.radians(90 - 68.0))
        assert s.ok
        s_v, e_v = reg.predict(s.virtual_bottom)
        assert e_v == pytest.approx(s.energy["E_v_next"], abs=0.3)
        assert s_v[1] == pytest.approx(s.vlo_next.y, abs=2e-3)
        assert s_v[2] == pytest.approx(s.vlo_next.dx, abs=1e-2)


@pytest.mark.parametrize("xi0, iterations, tol", [(0.1, 1, 0.025), (0.05, 3, 0.002)])
def test_stiffness_update_restores_the_vlo_energy(xi0, iterations, tol):
    """(63) as printed (one iteration) holds the VLO energy within 2.5 % at xi0 = 0.1;
    iterated to consistency it holds it within 0.2 % at xi0 = 0.05 (docs/walking-control.md)."""
    w = damped(xi0)
    y = 0.96
    v = w.level_speed(806.0, y)
    e0 = w.vlo_energy(y, v)
    n = 8
    # The policy's own prediction of the update stays the seed's (one compiled map for both).
    free = walk(w, n, y, v, policy=TouchdownPolicy(w))  # no energy input
    reg = EnergyRegulator(w, e0, EnergyRegulatorOptions(iterations=iterations))
    run = walk(w, n, y, v, policy=TouchdownPolicy(w), regulator=reg)
    assert run.status == "ok" and run.n_steps == n
    assert len(run.stiffness) == n and all(d.status == "ok" for d in run.stiffness)
    assert all(d.stiffness > w.k for d in run.stiffness)  # energy goes in at the bottom
    err = np.abs(np.array(run.energies) - e0) / e0
    assert err.max() < tol
    # Without the update the damper drains the walker (or it falls first).
    assert free.n_steps < n or abs(free.energies[-1] - e0) / e0 > 1.5 * err.max()
    # Each step starts at the nominal stiffness (the reset).
    assert all(u["stiffness"] == w.k for u in run.run.inputs)


def test_stiffness_carry_over_is_an_option():
    w = damped(0.05)
    y = 0.96
    v = w.level_speed(806.0, y)
    reg = EnergyRegulator(w, w.vlo_energy(y, v))
    run = walk(w, 3, y, v, regulator=reg, stiffness_reset=False)
    ks = [u["stiffness"] for u in run.run.inputs]
    assert ks[0] == w.k and all(b > a for a, b in zip(ks, ks[1:], strict=False))  # the ratchet


def _solve(name, tmp_path):
    out = tmp_path / name
    code = main(["solve", str(PROBLEMS / f"{name}.toml"), "--small", "--out", str(out), "--quiet"])
    return code, out, json.loads((out / "results.json").read_text())


def test_fig9_study_through_solve(tmp_path):
    code, out, doc = _solve("shahbazi2017_fig9", tmp_path)
    assert code == 0 and doc["status"] == "ok" and doc["study"] == "walking_touchdown_policy"
    assert len(doc["vlo"]) == 51 and all(set(e) == {"t", "x", "y", "dx", "dy"} for e in doc["vlo"])
    assert len(doc["inputs"]) == 50
    assert all(65 <= math.degrees(u["alpha"]) < 90 for u in doc["inputs"])
    ex = doc["extra"]["example"]
    assert ex["controlled_steps"] == 50 and ex["best_constant_steps"] < 50
    assert {"fig9a.png", "fig9b.png", "fig9.csv"} <= {p.name for p in out.iterdir()}
    assert doc["extra"]["controlled_stable"] >= doc["extra"]["uncontrolled_stable"]


def test_fig10_study_through_solve(tmp_path):
    code, out, doc = _solve("shahbazi2017_fig10", tmp_path)
    assert code == 0 and doc["status"] == "ok" and doc["study"] == "walking_energy_regulation"
    assert len(doc["vlo"]) == 51
    err = doc["extra"]["example"]["vlo_energy_error"]
    assert max(abs(e) for e in err) < 0.03 * 806.0
    assert {"fig10.png", "fig10.csv", "runs.csv"} <= {p.name for p in out.iterdir()}
