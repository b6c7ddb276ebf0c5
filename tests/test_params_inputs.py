"""Parameters and per-stride inputs as types (issue 10, item 2).

``RunningParams`` (the model's constants) and ``StrideInputs`` (chosen at each apex)
each have one ``vector()`` in the order of their ``NAMES``; the model-level Functions
are evaluated on those vectors here and compared with the facade's stride, so a
reordered vector or Function argument fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipoc
from slipoc.maps.running import apex_to_apex
from slipoc.models.running import PARAMS, RunningParams, StrideInputs, stance_vector

LEG = slipoc.SLIP(m=1.3, k=1500.0, l0=0.95, b=4.0, g=9.7, collapse_length=0.1)


def test_vectors_follow_their_names():
    p = LEG.parameters
    assert p.vector().tolist() == [getattr(p, n) for n in RunningParams.NAMES]
    assert p.vector().tolist() == [1.3, 1500.0, 0.95, 4.0, 9.7, 0.1]
    u = LEG.stride_inputs(0.21, 1800.0, 0.9, -0.02)
    assert u.vector().tolist() == [getattr(u, n) for n in StrideInputs.NAMES]
    assert u.vector().tolist() == [0.21, 1800.0, 0.9, -0.02]
    assert len(RunningParams.UNITS) == len(RunningParams.NAMES)
    assert len(StrideInputs.UNITS) == len(StrideInputs.NAMES)


def test_defaults_are_the_models():
    assert RunningParams(1.0, 1000.0, 2.0).r_min == pytest.approx(0.1)
    u = LEG.stride_inputs(0.2)
    assert (u.decompression_stiffness, u.liftoff_length, u.ground_height) == (1500.0, 0.95, 0.0)


def test_the_stance_vector_puts_the_liftoff_length_in():
    p = stance_vector(LEG.parameters.vector(), 0.9)
    assert dict(zip(PARAMS, p, strict=True)) == {
        "m": 1.3,
        "k": 1500.0,
        "l0": 0.95,
        "b": 4.0,
        "g": 9.7,
        "r_lo": 0.9,
        "r_min": 0.1,
    }
    assert LEG.stance_vector(0.9) == p


@pytest.mark.parametrize("method", ["geyer", "damped", "improved"])
def test_the_map_functions_on_the_vectors_are_the_facades_stride(method):
    u = LEG.stride_inputs(0.2, 1700.0, 0.93, 0.01)
    s = LEG.stride(1.3, 3.0, 0.2, method, decompression_stiffness=1700.0, liftoff_length=0.93,
                   ground_height=0.01)  # fmt: skip
    assert s.ok
    params, inputs = LEG.parameters.vector(), u.vector()
    f = apex_to_apex(method)
    assert f.name_in() == ["apex_height", "apex_speed", "params", "inputs"]
    apex = np.array(f(1.3, 3.0, params, inputs)[f.name_out().index("apex")]).ravel()
    assert apex[:4].tolist() == [s.apex.t, s.apex.x, s.apex.y, s.apex.dx]
    nxt = np.array(LEG.return_map(method)([1.3, 3.0], params, inputs)[0]).ravel()
    assert nxt == pytest.approx([s.apex.y, s.apex.dx], rel=1e-12)
    td = s.touchdown
    st = LEG.stance_map(method)([td.r, td.theta, td.rdot, td.thetadot], params, inputs)
    assert float(st[2]) == pytest.approx(s.stance_time, rel=1e-12)
    assert s.inputs == {"apex_height": 1.3, "apex_speed": 3.0, **u.__dict__}


def test_each_input_moves_the_map_as_its_name_says():
    # A reordered vector would move the wrong quantity: ground up -> touchdown later.
    f = apex_to_apex("damped")
    base = LEG.stride_inputs(0.2).vector()
    td = f.name_out().index("touchdown")
    t0 = float(f(1.3, 3.0, LEG.parameters.vector(), base)[td][0])
    raised = base.copy()
    raised[StrideInputs.NAMES.index("ground_height")] = 0.05
    assert float(f(1.3, 3.0, LEG.parameters.vector(), raised)[td][0]) < t0
    heavier = LEG.parameters.vector()
    heavier[RunningParams.NAMES.index("g")] = 12.0
    assert float(f(1.3, 3.0, heavier, base)[td][0]) < t0


def test_the_old_parameter_vector_warns():
    with pytest.warns(DeprecationWarning, match="stance_vector"):
        p = LEG.params(0.9)
    assert p == LEG.stance_vector(0.9)


def test_the_exact_stride_takes_the_typed_objects():
    from slipoc.sim.running import stride

    u = LEG.stride_inputs(0.2, 1700.0)
    s = stride(LEG.parameters, u, 1.3, 3.0, tolerances=LEG.tolerances)
    t = LEG.stride(1.3, 3.0, 0.2, decompression_stiffness=1700.0)
    assert s.apex.y == t.apex.y and s.inputs == t.inputs


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((math.pi / 2,), "touchdown_angle"),
        ((math.nan,), "touchdown_angle"),
        ((0.2, -1.0), "decompression_stiffness"),
        ((0.2, None, 1.2), "liftoff_length"),
        ((0.2, None, 0.05), "liftoff_length"),
        ((0.2, None, None, math.inf), "ground_height"),
    ],
)
def test_bad_inputs_are_named_errors(args, name):
    with pytest.raises(slipoc.InvalidParameterError, match=name):
        LEG.stride_inputs(*args)


def test_the_objects_are_frozen():
    with pytest.raises(AttributeError):
        LEG.parameters.m = 2.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        LEG.stride_inputs(0.2).touchdown_angle = 0.3  # type: ignore[misc]


def test_the_actuated_params_are_the_layout_of_its_functions():
    from slipoc.models.actuated import ActuatedParams, functions
    from slipoc.sim.actuated_states import FlightState

    leg = slipoc.ActuatedSLIP(m=80.0, k=20000.0, l0=1.0, g=9.7)
    params = ActuatedParams(80.0, 20000.0, 1.0, 9.7)
    assert params.vector().tolist() == leg.params.tolist() == [80.0, 20000.0, 1.0, 9.7]
    f = functions()["flight_energy"]
    assert f.name_in() == ["xf", "params"]
    state = FlightState.apex(1.1, 2.0)
    e = float(f(state.seed(), params.vector()))
    # Independent: m v^2 / 2 + m g y.
    assert e == pytest.approx(80.0 * 2.0**2 / 2 + 80.0 * 9.7 * 1.1, rel=1e-14)
    assert e == pytest.approx(leg.energy(state), rel=1e-14)


def test_the_walking_phase_vector_is_the_model_and_its_contacts():
    from slipoc.models.walking import PARAMS as WALKING
    from slipoc.models.walking import ContactInputs, phase_vector

    walker = slipoc.BSLIP(m=80.0, k=20000.0, l0=1.0, b=30.0)
    assert walker.parameters.vector().tolist() == [80.0, 20000.0, 1.0, 30.0, 9.81, 0.05]
    contact = ContactInputs(0.1, 0.7, 1.0, 1.0, 0.95)
    p = dict(zip(WALKING, phase_vector(walker.parameters, contact).tolist(), strict=True))
    assert p == {
        "m": 80.0,
        "k": 20000.0,
        "l0": 1.0,
        "b": 30.0,
        "g": 9.81,
        "x_h": 0.1,
        "x_f": 0.7,
        "c_h": 1.0,
        "c_f": 1.0,
        "y_td": 0.95,
        "l_min": 0.05,
    }


def test_the_walking_phase_vector_drives_the_dynamics_as_named():
    from slipoc.models.walking import ContactInputs, WalkingParams, functions, phase_vector

    rhs = functions()["rhs"]
    model = WalkingParams(80.0, 20000.0, 1.0, 0.0, 9.7)
    # Only the hind leg, vertical over its foot at x = 0.3, compressed by 0.1 m:
    # m yddot = k 0.1 - m g (Shahbazi 2017 (1)); the fore foot far away is not in contact.
    p = phase_vector(model, ContactInputs(0.3, 5.0, 1.0, 0.0, 0.95))
    sdot = np.array(rhs([0.3, 0.9, 0.0, 0.0], p)).ravel()
    assert sdot == pytest.approx([0.0, 0.0, 0.0, 20000.0 * 0.1 / 80.0 - 9.7], abs=1e-12)


def test_the_c_headers_document_the_vectors_in_their_order():
    from slipoc.codegen.units import UNITS
    from slipoc.models.actuated import ActuatedParams
    from slipoc.models.walking import StepInputs, WalkingParams

    for family, cls, arg in (
        ("slip", RunningParams, "params"),
        ("slip", StrideInputs, "inputs"),
        ("actuated", ActuatedParams, "params"),
        ("bslip", WalkingParams, "params"),
        ("bslip", StepInputs, "inputs"),
    ):
        doc = UNITS[family][arg].components
        assert tuple(name for name, _ in doc) == cls.NAMES, (family, arg)
        assert tuple(unit for _, unit in doc) == cls.UNITS, (family, arg)
    assert tuple(name for name, _ in UNITS["slip"]["p"].components) == PARAMS


# -- the walking model (Shahbazi 2017) ------------------------------------------------------------

WALKERS = {
    "um": slipoc.BSLIP(m=80.0, k=18000.0, l0=1.0, b=120.0, g=9.7, collapse_length=0.1),
    "pb": slipoc.BSLIP(m=80.0, k=18000.0, l0=1.0, b=0.0, g=9.7, collapse_length=0.1),
}


def test_the_step_inputs_follow_their_names():
    from slipoc.models.walking import StepInputs

    w = WALKERS["um"]
    u = w.step_inputs(0.27, 19000.0)
    assert u.vector().tolist() == [getattr(u, n) for n in StepInputs.NAMES] == [0.27, 19000.0]
    assert len(StepInputs.UNITS) == len(StepInputs.NAMES)
    assert w.step_inputs(0.27).stiffness_update == 18000.0  # k: no update (63)
    with pytest.raises(AttributeError):
        u.touchdown_angle = 0.3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0,), "touchdown_angle"),
        ((math.pi / 2,), "touchdown_angle"),
        ((math.nan,), "touchdown_angle"),
        ((0.27, -1.0), "stiffness_update"),
        ((0.27, math.inf), "stiffness_update"),
    ],
)
def test_bad_step_inputs_are_named_errors(args, name):
    with pytest.raises(slipoc.InvalidParameterError, match=name):
        WALKERS["um"].step_inputs(*args)


@pytest.mark.parametrize("method", ["um", "pb"])
def test_the_walking_map_functions_on_the_vectors_are_the_facades_step(method):
    from slipoc.maps.walking import return_map_function, return_map_jacobian

    w = WALKERS[method]
    s = w.step(0.975, 1.1, 0.27, method=method, stiffness_update=19000.0)
    assert s.ok and s.stiffness_after_bottom == 19000.0
    params, inputs = w.parameters.vector(), w.step_inputs(0.27, 19000.0).vector()
    f = return_map_function(method)
    assert f.name_in() == ["vlo", "params", "inputs"]
    out = f(vlo=[0.975, 1.1, 0.0], params=params, inputs=inputs)
    assert np.array(out["s_vlo"]).ravel().tolist() == [s.vlo_next.x, s.vlo_next.y,
                                                      s.vlo_next.dx, s.vlo_next.dy]  # fmt: skip
    assert float(out["t_vb"]) == s.virtual_bottom.t
    assert float(out["E_v_next"]) == s.energy["E_v_next"]
    nxt, jac = (np.array(v) for v in return_map_jacobian(method)([0.975, 1.1, 0.0], params, inputs))
    assert nxt.ravel() == pytest.approx([s.vlo_next.y, s.vlo_next.dx, s.vlo_next.dy], rel=1e-12)
    assert jac.shape == (3, 5)


def test_each_walking_input_moves_the_step_as_its_name_says():
    from slipoc.maps.walking import return_map_function, return_map_jacobian
    from slipoc.models.walking import StepInputs, WalkingParams

    f = return_map_function("um")
    w = WALKERS["um"]
    base, vlo = w.step_inputs(0.27).vector(), [0.975, 1.1, 0.0]

    def run(params, inputs):
        return f(vlo=vlo, params=params, inputs=inputs)

    o = run(w.parameters.vector(), base)
    # A wider touchdown angle lands lower, y = l0 cos(theta) (Shahbazi 2017 (56)): later.
    wider = base.copy()
    wider[StepInputs.NAMES.index("touchdown_angle")] = 0.3
    assert float(run(w.parameters.vector(), wider)["t_td"]) > float(o["t_td"])
    # A stiffer leg after the virtual bottom returns more energy (63); before it, nothing moves.
    stiffer = base.copy()
    stiffer[StepInputs.NAMES.index("stiffness_update")] = 19000.0
    up = run(w.parameters.vector(), stiffer)
    assert float(up["t_vb"]) == float(o["t_vb"]) and float(up["E_v_next"]) > float(o["E_v_next"])
    # Stronger gravity pulls the mass down to the touchdown height sooner.
    heavier = w.parameters.vector()
    heavier[WalkingParams.NAMES.index("g")] = 12.0
    assert float(run(heavier, base)["t_td"]) < float(o["t_td"])
    # The Jacobian's last two columns are d/d inputs in their order: central differences.
    J = np.array(return_map_jacobian("um")(vlo, w.parameters.vector(), stiffer)[1])
    for i, h in enumerate((1e-7, 1e-2)):
        plus, minus = stiffer.copy(), stiffer.copy()
        plus[i] += h
        minus[i] -= h
        hi, lo = (
            np.array(run(w.parameters.vector(), u)["s_vlo"]).ravel()[1:] for u in (plus, minus)
        )
        d = (hi - lo) / (2 * h)
        assert J[:, 3 + i] == pytest.approx(d, rel=1e-4, abs=1e-6)


WALKING_ENTRIES = (
    "um_walking_step",
    "pb_walking_step",
    "um_walking_step_jacobian",
    "pb_walking_step_jacobian",
    "bslip_touchdown_policy_pb",
    "bslip_energy_regulator_1",
)


@pytest.mark.parametrize("name", WALKING_ENTRIES)
def test_the_walking_c_headers_document_params_and_inputs_by_the_types(name):
    from slipoc.codegen.units import describe
    from slipoc.export import catalog
    from slipoc.models.walking import StepInputs, WalkingParams

    f, args = catalog.get(name), catalog.entry(name).args()
    assert "params" in f.name_in() and "p" not in f.name_in()
    for arg, cls in (("params", WalkingParams), ("inputs", StepInputs)):
        if arg not in f.name_in():
            continue
        assert f.size1_in(arg) == len(cls.NAMES)
        lines = describe(args, arg, (f.size1_in(arg), 1))
        rows = [line.split() for line in lines[1:]]  # "[i] name  [unit]"
        assert [r[1] for r in rows] == list(cls.NAMES), lines
        assert [r[2].strip("[]") for r in rows] == list(cls.UNITS), lines


@pytest.mark.parametrize("method", ["um", "pb"])
def test_the_double_stance_function_on_the_params_vector_is_the_facades(method):
    from slipoc.maps import walking_pb, walking_um

    w = WALKERS[method]
    s = w.step(0.975, 1.1, 0.27, method=method)
    td = s.touchdown
    ds = w.double_stance([td.x, td.y, td.dx, td.dy], (0.0, s.x_fore), method,
                         stiffness_update=19000.0)  # fmt: skip
    assert ds.ok
    f = (walking_um if method == "um" else walking_pb).double_stance_function()
    assert f.name_in() == ["s_td", "feet", "params", "stiffness_update"]
    out = f(s_td=[td.x, td.y, td.dx, td.dy], feet=[0.0, s.x_fore],
            params=w.parameters.vector(), stiffness_update=19000.0)  # fmt: skip
    assert float(out["t_lo"]) == ds.liftoff.t
    assert np.array(out["s_lo"]).ravel().tolist() == [ds.liftoff.x, ds.liftoff.y,
                                                     ds.liftoff.dx, ds.liftoff.dy]  # fmt: skip
    # The stiffness after the bottom is the argument of that name: a stiffer leg lifts off
    # sooner (the update acts from the virtual bottom on, Shahbazi 2017 (63)).
    stiff = f(s_td=[td.x, td.y, td.dx, td.dy], feet=[0.0, s.x_fore],
              params=w.parameters.vector(), stiffness_update=30000.0)  # fmt: skip
    assert float(stiff["t_vb"]) == float(out["t_vb"]) and float(stiff["t_lo"]) < float(out["t_lo"])
