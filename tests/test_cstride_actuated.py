"""The actuated SLIP's ZOH run in C (slipoc.sim.cstride_actuated) against the Python
simulator (slipoc.sim.actuated.simulate) sampling the same generated laws, and against the
passive running SLIP's exact stride (an independent simulator) when the inputs are zero."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from slipoc import SLIP
from slipoc.codegen import compilation_enabled
from slipoc.errors import InvalidParameterError
from slipoc.models import actuated as M
from slipoc.sim import cstride_actuated as CA

needs_cc = pytest.mark.skipif(not compilation_enabled(), reason="no C compiler (set CC)")
P = (80.0, 11000.0, 1.0, 9.81)
#: The lossless leg's neutral touchdown angle at Chen 2020's apex (slipoc's, from the vertical).
NEUTRAL = SLIP(*P[:3], 0.0, P[3]).neutral_angle(1.02, 4.5)
TH_TD = float(M.theta_from_slipoc(NEUTRAL))


def _laws(push: float, swing: tuple[float, float] = (3.0, TH_TD)) -> CA.ZOHLaws:
    """Stance: a leg-length input ``push sin(20 t_phase + c1)`` (c re-planned every 50 ms:
    ``c = (t, c1 + 1)``, so the plans change the inputs); flight: Chen 2020 (19)'s swing
    law, speed c0 until the leg reaches c1, planned ``swing`` (back to the touchdown angle
    after each take-off)."""
    t, vs, vf = ca.SX.sym("t"), ca.SX.sym("v", 11), ca.SX.sym("v", 8)
    c, cf, start = ca.SX.sym("c", 2), ca.SX.sym("c", 2), ca.SX.sym("s")
    tag = f"{push:g}".replace(".", "p").replace("-", "m")
    law = ca.vertcat(push * ca.sin(20 * vs[0] + c[1]), 0.0)
    tag += f"_{swing[0]:g}".replace(".", "p")
    w = ca.if_else(cf[0] * (cf[1] - vf[6]) > 0, cf[0], 0)
    return CA.ZOHLaws(
        ca.Function(f"test_act_stance_law_{tag}", [t, vs, c], [law]),
        ca.Function(
            f"test_act_stance_update_{tag}", [t, vs, c, start], [ca.vertcat(t, c[1] + 1), 0]
        ),
        ca.Function(f"test_act_flight_law_{tag}", [t, vf, cf], [w]),
        ca.Function(f"test_act_flight_update_{tag}", [t, vf, cf, start], [ca.DM(swing), 0]),
        0.05,
    )


LAWS = _laws(0.002)
PASSIVE = _laws(0.0, (0.0, TH_TD))
X0 = np.array([0.0, 4.5, 1.02, 0.0, TH_TD])


def _settings(n):
    return CA.RunSettings.for_strides(P, n, w_max=2 * math.pi, collapse_length=0.05)


@needs_cc
def test_the_c_run_is_the_python_simulators_on_the_same_laws():
    """Five strides (about 3,000 ZOH samples, 25 stance re-plans): every apex, touchdown and
    take-off time and every counter as the Python simulator's on the same compiled laws."""
    assert CA.compiled(LAWS) is not None  # (the "c" backend would fall back to Python)
    runs = [CA.run(LAWS, _settings(5), X0, 5, backend=b) for b in ("c", "python")]
    c, py = runs
    assert c.status == py.status == "ok"
    assert c.apex.shape == (6, len(CA.APEX_VALUES))
    np.testing.assert_allclose(c.apex[1:], py.apex[1:], rtol=1e-12, atol=1e-12)
    assert c.stats == py.stats
    assert c.stats["stance_plans"] >= 20 and c.stats["samples"] > 2500
    assert c.stats["flight_plans"] >= 10 and c.stats["flight_plans_failed"] == 0
    np.testing.assert_array_equal(c.plans, py.plans)
    assert np.all(c.apex[1:, 4] == 0.0)  # an apex: zdot = 0


@needs_cc
def test_with_zero_inputs_the_stride_is_the_passive_slips():
    """Zero inputs and the leg held at the touchdown angle: the actuated SLIP is the lossless
    running SLIP, whose exact stride (slipoc.sim.running, another simulator) gives the apex."""
    out = CA.run(PASSIVE, _settings(1), X0, 1)
    s = SLIP(*P[:3], 0.0, P[3]).stride(1.02, 4.5, NEUTRAL)
    assert out.status == "ok" and s.apex is not None
    a = out.apex[1]
    assert a[2] == pytest.approx(s.apex.y, abs=1e-8)
    assert a[3] == pytest.approx(s.apex.dx, abs=1e-8)
    assert a[1] == pytest.approx(s.apex.x, abs=1e-8)
    assert a[6] == pytest.approx(s.touchdown.t, abs=1e-9)


@needs_cc
def test_a_leg_held_flat_falls_in_both():
    """A leg swung to 0.3 rad above the ground touches down far ahead and cannot vault."""
    x0 = np.array([0.0, 1.0, 0.9, 0.0, math.pi - 0.3])
    runs = [CA.run(PASSIVE, _settings(2), x0, 2, backend=b) for b in ("c", "python")]
    assert runs[0].status == runs[1].status
    assert runs[0].status in ("fell", "leg_collapsed")
    assert runs[0].stats == runs[1].stats


@needs_cc
def test_a_plan_turning_nan_fails_the_control_in_both_with_the_same_counters():
    """The flight plan NaN after 0.5 s: control_failed at that sample, counted as a sample
    in both (the C counted only the samples whose law gave inputs)."""
    t, v, c, s = ca.SX.sym("t"), ca.SX.sym("v", 8), ca.SX.sym("c", 2), ca.SX.sym("s")
    plan = ca.if_else(t > 0.5, ca.DM([math.nan, math.nan]), ca.DM([3.0, TH_TD]))
    upd = ca.Function("test_act_flight_update_nan", [t, v, c, s], [plan, 0])
    laws = dataclasses.replace(LAWS, flight_update=upd)
    c_run, py = (CA.run(laws, _settings(3), X0, 3, backend=b) for b in ("c", "python"))
    assert c_run.status == py.status == "control_failed"
    assert c_run.stats == py.stats


@needs_cc
@pytest.mark.parametrize("max_events", [3, 4])
def test_the_event_limit_ends_both_runs_at_the_same_row(max_events):
    """The fourth event is the first apex: over a limit of 3 it ends the run there, and the
    Python run gave a row for it (with no plan row) that the C does not."""
    settings = dataclasses.replace(_settings(2), max_events=max_events)
    c_run, py = (CA.run(LAWS, settings, X0, 2, backend=b) for b in ("c", "python"))
    assert c_run.status == py.status == "too_many_events"
    assert c_run.apex.shape == py.apex.shape and len(py.apex) == len(py.plans)
    assert c_run.stats == py.stats


def test_bad_settings_and_states_are_named_errors():
    with pytest.raises(InvalidParameterError, match="settings.collapse_length"):
        CA.run(LAWS, CA.RunSettings(P, 2 * math.pi, 2.0), X0, 1)
    for limit in ("max_steps", "max_events"):  # C holds them in an int
        for v in (10**10, 2.5):
            with pytest.raises(InvalidParameterError, match=f"settings.{limit}"):
                CA.run(LAWS, dataclasses.replace(_settings(1), **{limit: v}), X0, 1)
    with pytest.raises(InvalidParameterError, match="xf0"):
        CA.run(LAWS, _settings(1), [0.0, 4.5, math.nan, 0.0, 1.0], 1)
    for backend in ("c", "python"):  # the C screen refuses it; Python ignored it
        with pytest.raises(InvalidParameterError, match="foot_x"):
            CA.run(LAWS, _settings(1), X0, 1, foot_x=math.nan, backend=backend)
    with pytest.raises(InvalidParameterError, match="settings.max_steps"):  # fixed in Python
        CA.run(LAWS, dataclasses.replace(_settings(1), max_steps=500), X0, 1, backend="python")
    with pytest.raises(InvalidParameterError, match="n_strides"):
        CA.run(LAWS, _settings(1), X0, 0)
    with pytest.raises(InvalidParameterError, match="backend"):
        CA.run(LAWS, _settings(1), X0, 1, backend="fortran")
    wrong = CA.ZOHLaws(LAWS.flight_law, LAWS.stance_update, LAWS.flight_law, LAWS.flight_update)
    with pytest.raises(InvalidParameterError, match="laws.stance_law"):
        CA.run(wrong, _settings(1), X0, 1)


@needs_cc
def test_the_c_screen_returns_the_bad_input_code():
    """slipoc_actuated_begin screens what a C caller gives (NaN, a non-positive mass)."""
    import ctypes

    lib = CA.compiled(LAWS)
    assert lib is not None
    r = ctypes.create_string_buffer(lib.size)
    cfg = _settings(1).vector(LAWS)
    assert lib.begin(r, cfg.ctypes.data, X0.ctypes.data, 0.0) == 0
    bad = X0.copy()
    bad[1] = math.nan
    code = CA.STATUS_CODES.index("bad_input")
    assert lib.begin(r, cfg.ctypes.data, bad.ctypes.data, 0.0) == code
    for i, v in ((11, 1e10), (12, 1e10), (12, 2.5), (11, 0.5)):  # (int) of 1e10: undefined
        c = cfg.copy()
        c[i] = v
        assert lib.begin(r, c.ctypes.data, X0.ctypes.data, 0.0) == code
    cfg[0] = -1.0
    assert lib.begin(r, cfg.ctypes.data, X0.ctypes.data, 0.0) == code
    out = np.empty(len(CA.APEX_VALUES) + 2)
    assert lib.next_apex(r, out.ctypes.data) == code  # a refused run stays so
