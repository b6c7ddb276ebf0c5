"""Exact Jacobians of the actuated stride (Chen 2020) through its events.

References, none of them the code under test: central finite differences of the exact
stride (slipoc.ActuatedSLIP.simulate, stopped at the next apex) at rtol 1e-13, every
column, on random strides of Chen 2020's hopper (problems/chen2020_fig6_run.toml: 80 kg,
11 kN/m, 1 m) under random held and linear stance and flight laws, for each take-off
condition; the conserved energy of the unactuated stance (an identity the Jacobian must
satisfy to round-off); the running SLIP's exact Jacobian, which the unactuated stride must
reproduce; the plain run (the recorded one takes the same steps).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import PPoly

import slipoc
from slipoc.actuated_slip import FlightState, PolynomialLaw, _law
from slipoc.analysis import exact_actuated_jacobian, exact_jacobian
from slipoc.errors import InvalidParameterError
from slipoc.sim.actuated_jacobian import BASE, OUTPUTS
from slipoc.sim.actuated_laws import PiecewisePolynomial

HOPPER = {"m": 80.0, "k": 11000.0, "l0": 1.0}  # problems/chen2020_fig6_run.toml
TAKEOFFS = ("vertical_force", "axial_force", "planned")


def _leg(takeoff: str = "vertical_force", **kw) -> slipoc.ActuatedSLIP:
    return slipoc.ActuatedSLIP(**HOPPER, takeoff=takeoff, rtol=1e-13, atol=1e-15, **kw)


def _outputs(r) -> np.ndarray:
    assert r.ok and r.result.final.kind == "apex", (r.reason, r.result.status)
    e = r.result.final
    return np.array([e.y, e.dx, e.x, e.t, e.extra["theta"]])


def _perturbed(law: PiecewisePolynomial, kind: str, name: str, h: float) -> PiecewisePolynomial:
    """``law`` with one of its columns (a coefficient or a break) moved by ``h``."""
    outs = [(x.copy(), [c.copy() for c in cs], ex) for x, cs, ex in law.outputs]
    if "_break[" in name:
        v = law.breaks[int(name.split("[")[1][:-1])]
        for x, _, _ in outs:
            x[x == v] += h
    else:
        inp, rest = name.split("[", 1)
        i, k = (int(s) for s in rest[:-1].split("]["))
        outs[{"u1": 0, "u2": 1, "w": 0}[inp]][1][i][k] += h
    return PiecewisePolynomial(outs, law.time)


def _step(name: str, value: float) -> float:
    """A central-difference step with truncation and noise (1e-13 / h) both ~1e-9 of
    the column's scale: inputs in their units (u2 in tens of N m), a coefficient of
    power j over the ~0.1 s of a piece."""
    if name in BASE:
        return 1e-5 * (0.1 if name == "stance_time" else max(1.0, abs(value)))
    if "_break[" in name:
        return 1e-6
    inp, rest = name.split("[", 1)
    power = int(rest[:-1].split("][")[1])
    return (1e-2 if inp == "u2" else 1e-5) / 0.1**power


def _central(leg, args: dict, r) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of the exact stride in every column of ``r.wrt``, and their steps."""
    base = {
        "apex_height": args["apex_height"],
        "apex_speed": args["apex_speed"],
        "touchdown_angle": args["touchdown_angle"],
        "stance_time": args.get("stance_time") or 0.0,
        **HOPPER,
        "g": leg.g,
        "w_max": leg.w_max,
    }
    fd, steps = np.zeros_like(r.J), np.zeros(len(r.wrt))
    for j, name in enumerate(r.wrt):
        h = steps[j] = _step(name, base.get(name, 0.0))
        outs = []
        for s in (1.0, -1.0):
            a, lg = dict(args), leg
            if name in ("apex_height", "apex_speed", "touchdown_angle", "stance_time"):
                a[name] = base[name] + s * h
                if name == "stance_time" and a.get("stance_time") is None:
                    a[name] = None  # (not planned: no such input, a zero column)
            elif name in BASE:
                changes = {n: base[n] for n in ("m", "k", "l0", "g", "w_max")}
                changes[name] += s * h
                lg = slipoc.ActuatedSLIP(
                    **changes, takeoff=leg.takeoff, collapse_length=leg.collapse_length,
                    swing_clearance=leg.swing_clearance, rtol=1e-13, atol=1e-15,
                )  # fmt: skip
            else:
                kind = "flight" if name.startswith(("w[", "flight_")) else "stance"
                c = dict(a["control"])
                law = _law(kind, c.get(kind))  # (a number or a PPoly: as the model reads it)
                c[kind] = _perturbed(law, kind, name, s * h)
                a["control"] = c
            outs.append(_outputs(exact_actuated_jacobian(lg, **a)))
        fd[:, j] = (outs[0] - outs[1]) / (2 * h)
    return fd, steps


def _random_stride(rng, takeoff: str) -> dict:
    """A stride from an apex near Chen 2020's (1.02 m, 4.5 m/s) under three stance pieces
    (u1 held, u2 linear, over 0.07 s each in stance time) and a linear swing rate."""
    b = np.array([0.0, 0.07, 0.14, 1.0])
    u1 = PPoly(rng.uniform(-0.02, 0.02, (1, 3)), b)
    u2 = PPoly(np.vstack([rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)]), b)
    w = np.polynomial.Polynomial(rng.uniform(-0.5, 0.5, 2))
    args = {
        "apex_height": rng.uniform(1.0, 1.2),
        "apex_speed": rng.uniform(3.5, 4.8),
        "touchdown_angle": rng.uniform(0.38, 0.5),
        "control": {
            "stance": PolynomialLaw([u1, u2], time="phase"),
            "flight": PolynomialLaw([w], time="phase"),
        },
    }
    if takeoff == "planned":
        args["stance_time"] = rng.uniform(0.18, 0.24)
    return args


def _agreement(J: np.ndarray, fd_steps: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Per column, the largest difference relative to the column's largest entry, or to
    1e-7 / h where that is larger: the differences' noise (~1e-13 / h, the outputs being of
    order 1) on a column that is zero (a break before the stride's first switch, w_max
    unsaturated) would otherwise count as a relative error of 1."""
    fd, steps = fd_steps
    scale = np.maximum(np.max(np.abs(fd), axis=0), 1e-7 / steps)
    return np.max(np.abs(J - fd), axis=0) / scale


@pytest.mark.parametrize("takeoff", TAKEOFFS)
def test_every_column_matches_central_differences_on_random_strides(takeoff):
    rng = np.random.default_rng(1801 + TAKEOFFS.index(takeoff))
    checked = 0
    for i in range(3):
        leg = _leg(takeoff, swing_clearance=i != 1)  # one stride takes S_TD literally
        args = _random_stride(rng, takeoff)
        r = exact_actuated_jacobian(leg, **args)
        assert r.ok, r.reason
        err = _agreement(r.J, _central(leg, args, r))
        worst = int(np.argmax(err))
        assert err[worst] < 1e-6, (r.wrt[worst], err[worst])
        checked += 1
    assert checked == 3


def test_a_hop_past_a_crossing_that_is_not_s_to_is_differentiated():
    """Axial-force take-off under a hip torque that makes the vertical ground force cross
    zero first (a crossing that is not S_TO: a segment ends at it and its component is
    ignored for 1e-7 s), with the stance law's pieces switching in stance."""
    b = np.array([0.0, 0.08, 0.16, 1.0])
    u1 = PPoly(np.array([[0.01, -0.02, 0.015]]), b)
    u2 = PPoly(np.array([[5.0, -8.0, 3.0], [10.0, 0.0, -20.0]]), np.array([0, 0.07, 0.15, 1.0]))
    args = {
        "apex_height": 1.02,
        "apex_speed": 4.5,
        "touchdown_angle": 0.45,
        "control": {
            "stance": PolynomialLaw([u1, u2], time="phase"),
            "flight": PolynomialLaw([np.polynomial.Polynomial([0.2, -0.5])], time="phase"),
        },
    }
    leg = _leg("axial_force")
    r = exact_actuated_jacobian(leg, **args)
    assert any("vertical ground force became negative" in w for w in r.result.warnings)
    assert r.segments >= 8  # 2 flights, stance split at 4 switches and the crossing
    err = _agreement(r.J, _central(leg, args, r))
    assert err.max() < 1e-6, (r.wrt[int(np.argmax(err))], err.max())


def _special(case: str) -> tuple[slipoc.ActuatedSLIP, dict]:
    if case == "take-off at a jump":  # u1 drops at 0.2 s of stance: the force jumps below 0
        u1 = PPoly(np.array([[0.0, -0.15]]), np.array([0.0, 0.2, 1.0]))
        return _leg(), {"stance": PolynomialLaw([u1, 0.0], time="phase")}
    if case == "absolute time":  # the laws' switches fixed in time, one flight law for both
        u1 = PPoly(np.array([[0.01, -0.01, 0.02]]), np.array([0.0, 0.25, 0.33, 2.0]))
        u2 = PPoly(np.array([[3.0, -5.0]]), np.array([0.0, 0.3, 2.0]))
        w = PPoly(np.array([[0.1, -0.2, 0.3]]), np.array([0.0, 0.1, 0.45, 2.0]))
        return _leg("axial_force"), {"stance": PolynomialLaw([u1, u2]), "flight": PolynomialLaw(w)}
    leg = slipoc.ActuatedSLIP(**HOPPER, w_max=0.3, rtol=1e-13, atol=1e-15)
    return leg, {"flight": 0.5}  # the swing rate saturates at w_max


@pytest.mark.parametrize("case", ["take-off at a jump", "absolute time", "saturated swing"])
def test_switch_times_fixed_in_time_and_a_saturated_swing_are_differentiated(case):
    leg, control = _special(case)
    args = {"apex_height": 1.05, "apex_speed": 4.3, "touchdown_angle": 0.44, "control": control}
    r = exact_actuated_jacobian(leg, **args)
    td, to = r.result.touchdowns[0].t, r.result.takeoffs[0].t
    col = r.J[:, r.wrt.index("stance_break[1]" if case != "saturated swing" else "w_max")]
    if case == "take-off at a jump":
        assert to == pytest.approx(td + 0.2, abs=1e-12)  # the jump fired S_TO
    if case == "saturated swing":
        assert np.all(r.J[:, r.wrt.index("w[0][0]")] == 0.0)  # only w_max moves the leg
    assert np.max(np.abs(col)) > 1e-3  # the column the case is about is not trivially zero
    err = _agreement(r.J, _central(leg, args, r))
    assert err.max() < 1e-6, (r.wrt[int(np.argmax(err))], err.max())


@pytest.mark.parametrize("takeoff", ["vertical_force", "axial_force"])
def test_the_unactuated_stance_conserves_the_energy_gradient(takeoff):
    """With u = 0 the stance is conservative and take-off comes at l = l0 (the spring
    empty), the swing leg massless: e = g y + v^2 / 2 at the next apex equals the start
    apex's, so its gradient is g dy' + v' dv' = (g, v_a, 0, ...) with y_a in the column of
    g, whatever the swing law."""
    rng = np.random.default_rng(1810)
    leg = _leg(takeoff)
    for _ in range(3):
        ya, va, th = rng.uniform(1.0, 1.2), rng.uniform(3.5, 4.8), rng.uniform(0.38, 0.5)
        w = PolynomialLaw([np.polynomial.Polynomial(rng.uniform(-0.5, 0.5, 2))])
        r = exact_actuated_jacobian(leg, ya, va, th, {"flight": w})
        y, v = _outputs(r)[:2]
        grad = leg.g * r.J[OUTPUTS.index("apex_height")] + v * r.J[OUTPUTS.index("apex_speed")]
        grad[r.wrt.index("g")] += y
        expected = np.zeros(len(r.wrt))
        expected[r.wrt.index("apex_height")] = leg.g
        expected[r.wrt.index("apex_speed")] = va
        expected[r.wrt.index("g")] = ya
        assert math.isclose(0.5 * v * v + leg.g * y, 0.5 * va * va + leg.g * ya, rel_tol=1e-11)
        stance = [j for j, n in enumerate(r.wrt) if n.startswith(("u1", "u2"))]
        keep = np.setdiff1d(np.arange(len(r.wrt)), stance)  # the actuators do work
        np.testing.assert_allclose(grad[keep], expected[keep], rtol=0, atol=1e-9 * leg.g)


def test_the_gait_ocps_held_inputs_over_a_planned_stance_chain_to_its_stance_time():
    """The gait OCP's replay (slipoc.ocp.gait.actuated): u1, u2 held on n intervals of
    T_S / n in stance time and take-off planned at T_S. Its stance time moves the planned
    take-off and every break ``j T_S / n``: the chain rule over the columns must match the
    differences in T_S."""
    n, ts = 3, 0.21
    u1, u2 = np.array([0.01, -0.005, 0.012]), np.array([15.0, -10.0, 5.0])

    def args(t_s: float) -> dict:
        b = np.linspace(0.0, t_s, n + 1)
        law = PolynomialLaw([PPoly(u1[None], b), PPoly(u2[None], b)], time="phase")
        return {"control": {"stance": law, "flight": 0.0}, "stance_time": t_s}

    leg = _leg("planned")
    r = exact_actuated_jacobian(leg, 1.02, 4.5, 0.45, **args(ts))
    chain = r.J[:, r.wrt.index("stance_time")].copy()
    for j in range(n + 1):
        chain += j / n * r.J[:, r.wrt.index(f"stance_break[{j}]")]
    h = 1e-6
    plus, minus = (
        _outputs(exact_actuated_jacobian(leg, 1.02, 4.5, 0.45, **args(ts + s))) for s in (h, -h)
    )
    fd = (plus - minus) / (2 * h)
    np.testing.assert_allclose(chain, fd, rtol=0, atol=1e-6 * np.max(np.abs(fd)))


@pytest.mark.parametrize("takeoff", ["vertical_force", "axial_force"])
def test_the_unactuated_stride_has_the_running_slips_jacobian(takeoff):
    """With u = 0 and a fixed swing leg the actuated SLIP is the lossless running SLIP
    (Ankarali 2010 with b = 0, liftoff at l = l0): its Jacobian must equal
    slipoc.analysis.exact_jacobian's, a separate construction (closed-form flights, the
    stance in polar coordinates; its k and k_d columns summed)."""
    run = slipoc.SLIP(**HOPPER, rtol=1e-13, atol=1e-15)
    rows, cols = ("apex_height", "apex_speed", "apex_x", "apex_t"), (
        "apex_height", "apex_speed", "touchdown_angle", "m", "k", "l0", "g",
    )  # fmt: skip
    rng = np.random.default_rng(1820)
    for _ in range(3):
        ya, va, th = rng.uniform(1.0, 1.2), rng.uniform(3.5, 4.8), rng.uniform(0.38, 0.5)
        a = exact_actuated_jacobian(_leg(takeoff), ya, va, th).block(rows, cols)
        r = exact_jacobian(run, ya, va, th)
        ref = r.block(rows, cols)
        ref[:, cols.index("k")] += r.block(rows, ("decompression_stiffness",))[:, 0]
        np.testing.assert_allclose(a, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def test_the_recorded_stride_is_the_plain_run():
    leg = _leg()
    control = {"stance": (0.01, 3.0), "flight": 0.2}
    r = exact_actuated_jacobian(leg, 1.05, 4.2, 0.44, control)
    plain = leg.simulate(FlightState.apex(1.05, 4.2, 0.44), control, 10.0, stop_at="apex")
    a, b = r.result.final, plain.final
    assert (a.t, a.x, a.y, a.dx) == pytest.approx((b.t, b.x, b.y, b.dx), rel=1e-14, abs=1e-14)
    assert r.wrt[: len(BASE)] == BASE and r.wrt[len(BASE) :] == ("u1[0][0]", "u2[0][0]", "w[0][0]")


def test_a_stride_without_a_next_apex_gives_nan_and_a_reason():
    r = exact_actuated_jacobian(_leg(), 0.5, 1.0, 0.0)  # the swing foot starts underground
    assert not r.ok and "stride" in r.reason
    assert np.isnan(r.J).all()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"leg": slipoc.SLIP(m=80.0, k=11000.0, l0=1.0)}, "leg"),
        ({"apex_height": 0.0}, "apex_height"),
        ({"apex_speed": -1.0}, "apex_speed"),
        ({"touchdown_angle": 2.0}, "touchdown_angle"),
        ({"takeoff": "liftoff"}, "takeoff"),
        ({"control": {"stance": lambda t, s: (0.0, 0.0)}}, "control.stance"),
        ({"control": {"flight": lambda t, f: 0.0}}, "control.flight"),
        ({"control": {"swing": 0.0}}, "control"),
        ({"takeoff": "planned"}, "stance_time"),
        ({"takeoff": "planned", "stance_time": lambda t, s: 0.2}, "stance_time"),
        ({"takeoff": "planned", "stance_time": -0.2}, "stance_time"),
    ],
)
def test_bad_input_is_a_named_error(kwargs, name):
    args = {"leg": _leg(), "apex_height": 1.02, "apex_speed": 4.5, "touchdown_angle": 0.45}
    args.update(kwargs)
    with pytest.raises(InvalidParameterError) as err:
        exact_actuated_jacobian(**args)
    assert err.value.name == name
