"""Deadbeat apex control (Ankarali 2010 s.5.2): convergence on the exact model, bounds, statuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.control import DeadbeatController, DeadbeatOptions
from slipoc.models.inputs import InputBounds


def leg(zeta0=0.1, k=1500.0):
    return slipoc.SLIP(m=1.0, k=k, l0=1.0, b=2 * zeta0 * math.sqrt(k))


def test_exact_map_controller_reaches_a_reachable_target_in_a_few_strides():
    c = DeadbeatController(leg(0.1), "exact")
    r = c.run(4, 1.6, 3.0, (1.65, 3.3))
    assert r.ok
    err = np.abs(r.errors())
    # Deadbeat on the plant's own map: the first stride already lands on the target.
    assert np.all(err[:, 0] < 1e-6) and np.all(err[:, 1] < 1e-6), err
    assert all(s.status == "ok" for s in r.steps)


@pytest.mark.parametrize("method", ["damped", "improved"])
def test_damped_map_controller_tracks_on_the_exact_model(method):
    r = DeadbeatController(leg(0.2), method).run(10, 1.5, 2.5, (1.7, 3.5))
    assert r.ok
    ey, ev = r.steady_state_error(4)
    assert ey < 0.01 and ev < 0.02, (ey, ev)


def test_geyer_controller_is_far_worse_under_damping_ankarali2010_fig3():
    # Ankarali 2010 s.5.2: the Geyer-based controller's error grows with damping, the
    # damped-map controller's stays small.
    out = {}
    for method in ("geyer", "damped"):
        out[method] = (
            DeadbeatController(leg(0.2), method).run(10, 1.6, 3.0, (1.7, 3.5)).steady_state_error(4)
        )
    assert out["geyer"][0] > 10 * out["damped"][0]
    assert out["geyer"][1] > 5 * out["damped"][1]
    lossless = DeadbeatController(leg(0.0), "geyer").run(10, 1.6, 3.0, (1.7, 3.5))
    assert lossless.steady_state_error(4)[0] < 0.02  # without damping Geyer's map is fine


def test_the_map_prediction_is_the_facades_map():
    c = DeadbeatController(leg(0.1), "damped")
    s = c.step((1.6, 3.0), (1.7, 3.4))
    assert s.ok and s.residual < 1e-9
    u = s.inputs
    check = leg(0.1).stride(
        1.6,
        3.0,
        u["touchdown_angle"],
        "damped",
        decompression_stiffness=u["decompression_stiffness"],
    )
    assert check.apex.y == pytest.approx(1.7, abs=1e-8)
    assert check.apex.dx == pytest.approx(3.4, abs=1e-8)


def test_newton_respects_the_bounds_and_reports_saturation():
    k = 1500.0
    opts = DeadbeatOptions(bounds=InputBounds(touchdown_angle=(0.05, 0.6), stiffness=(k, 1.2 * k)))
    c = DeadbeatController(leg(0.2, k), "damped", opts)
    s = c.step((1.5, 2.0), (1.8, 4.0))  # needs far more energy than k_d <= 1.2 k gives
    assert s.status == "saturated" and "decompression_stiffness" in s.active_bounds
    assert 0.05 <= s.inputs["touchdown_angle"] <= 0.6
    assert k <= s.inputs["decompression_stiffness"] <= 1.2 * k
    assert s.inputs["decompression_stiffness"] == pytest.approx(1.2 * k)
    with pytest.raises(slipoc.SolveError):
        s.raise_for_status()
    r = c.run(5, 1.5, 2.0, (1.8, 4.0))  # the plant still runs, every input in the box
    for u in r.run.inputs:
        assert 0.05 <= u["touchdown_angle"] <= 0.6
        assert k <= u["decompression_stiffness"] <= 1.2 * k + 1e-9


def test_terrain_is_known_to_the_controller():
    terrain = [0.0, 0.1, 0.1, 0.0, 0.0, 0.0]
    r = DeadbeatController(leg(0.1), "exact").run(6, 1.6, 3.0, (1.6, 3.0), terrain=terrain)
    assert r.ok and np.max(np.abs(r.errors())) < 1e-6
    assert [u["ground_height"] for u in r.run.inputs] == terrain


def test_invalid_settings_raise():
    with pytest.raises(ValueError):
        DeadbeatController(leg(), "spline")
    with pytest.raises(ValueError):
        DeadbeatController(
            leg(), options=DeadbeatOptions(bounds=InputBounds(touchdown_angle=(0.5, 0.1)))
        )
    with pytest.raises(ValueError):  # a soft decompression leg would be overdamped
        DeadbeatController(
            leg(0.5, 1000.0), options=DeadbeatOptions(bounds=InputBounds(stiffness=(100, 200)))
        )


def test_overdamped_compression_is_refused_for_the_maps():
    import math

    import pytest

    import slipoc
    from slipoc.control import DeadbeatController, DeadbeatOptions

    leg = slipoc.SLIP(1.0, 1000.0, 1.0, 1.05 * 2 * math.sqrt(1000.0))
    with pytest.raises(slipoc.InvalidParameterError, match="zeta0"):
        DeadbeatController(
            leg, "damped", DeadbeatOptions(bounds=InputBounds(stiffness=(2000.0, 5000.0)))
        )
