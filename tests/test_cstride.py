"""The whole running stride in C (slipoc.sim.cstride) against the Python stride.

The C chains the same generated Functions as slipoc.sim.running.stride, statement by
statement, so every status, reason, step count and event value must agree: the test
allows 4 ulps per value (in practice they are bitwise equal), on thousands of random
strides over Ankarali 2010's domain and on one case of every status the Python stride
reaches. The sweep rows (stride_row's chunk form) must equal the per-case rows.
"""

import math

import cbatch_checks as K
import numpy as np
import pytest

import slipoc
from slipoc.errors import InvalidParameterError
from slipoc.grids import ankarali2010_grid
from slipoc.rows import stride_columns, stride_row
from slipoc.sim import cstride as C
from slipoc.sim.sweep import sweep

pytestmark = K.NEEDS_COMPILER


def random_cases(n, seed):
    """Ankarali 2010's running domain: k 250-2000 N/m (m = l0 = 1), damped (zeta0 up to
    0.5) and undamped, k_d != k, commanded liftoff lengths, ground heights, vertical
    hops and standstill apexes."""
    rng = np.random.default_rng(seed)
    m, l0 = np.ones(n), np.ones(n)
    k = rng.uniform(250, 2000, n)
    b = rng.uniform(0, 0.5, n) * (rng.random(n) < 0.7) * 2 * np.sqrt(m * k)
    va = rng.uniform(0, 6, n) * (rng.random(n) > 0.05)
    th = rng.uniform(-0.3, 0.7, n)
    th[rng.random(n) < 0.03] = 0.0
    kd = np.where(rng.random(n) < 0.5, k, k * rng.uniform(0.5, 2.0, n))
    rlo = np.where(rng.random(n) < 0.6, l0, rng.uniform(0.6, 1.0, n))
    hg = np.where(rng.random(n) < 0.6, 0.0, rng.uniform(-0.3, 0.3, n))
    ya = rng.uniform(0.7, 1.8, n)
    return np.column_stack([ya, va, m, k, l0, b, np.full(n, 9.81), 0.05 * l0, th, kd, rlo, hg])


#: One case of each status (and reason) the Python stride reaches: (status, reason code,
#: case in CASE_COLUMNS order).
STATUS_CASES = [
    ("ok", 0, [1.3, 3.0, 1.0, 1000.0, 1.0, 2.0, 9.81, 0.05, 0.25, 1000.0, 1.0, 0.0]),
    ("ok", 0, [1.3, 0.0, 1.0, 1000.0, 1.0, 2.0, 9.81, 0.05, 0.0, 1200.0, 1.0, 0.0]),  # hop
    ("ok", 0, [1.26, 5.21, 1.0, 4384.0, 1.0, 0.0, 9.81, 0.05, 0.1317, 961.1, 1.0, -0.2284]),
    ("no_touchdown", 1, [0.9, 2.0, 1.0, 1000.0, 1.0, 0.0, 9.81, 0.05, 0.2, 1000.0, 1.0, 0.0]),
    ("no_touchdown", 2, [0.679, 2.969, 1.0, 2077.0, 1.0, 6.04, 9.81, 0.05, -1.32, 4955, 1, 0]),
    ("backward", 3, [1.3, 0.0, 1.0, 1000.0, 1.0, 0.0, 9.81, 0.05, 0.2, 1000.0, 1.0, 0.0]),
    ("backward", 6, [1.599, 5.68, 1.0, 85.05, 1.0, 132.3, 9.81, 0.05, 1.3016, 85.05, 1.0, 0.0]),
    ("fell", 4, [3.92, 4.508, 1.0, 69.47, 1.0, 0.0, 9.81, 0.05, 0.8262, 193.4, 1.0, 0.0]),
    ("fell", 8, [2.419, 7.478, 1.0, 31.64, 1.0, 0.0, 9.81, 0.05, 0.4913, 31.64, 1.0, 0.0]),
    ("leg_collapsed", 5, [2.423, 3.915, 1, 29.55, 1, 0.01706, 9.81, 0.05, 0.5689, 28.29, 1, 0]),
    (
        "no_liftoff",
        7,
        [
            1.1838993432810936,
            0.715148636733038,
            1.0,
            164.90349687852617,
            1.0,
            112530.19910246783,
            9.81,
            0.05,
            -0.3680996971550139,
            37.09392175364308,
            1.0,
            0.0,
        ],
    ),
    ("no_flight", 15, [1.326, 3.832, 1, 201.2, 1, 361.4, 9.81, 0.05, -0.07807, 201.2, 1, 0]),
    (
        "integration_failed",
        14,
        [3.781, 0.9418, 1, 875.7, 1, 525952, 9.81, 0.05, 0.081, 875.7, 1, 0],
    ),
]


def assert_same(a, b):
    """Every code equal; every value within MAXULP ulps, NaN where the other has NaN."""
    codes = ("status", "reason", "liftoff_by", "steps")
    K.assert_same(a, b, codes, ("stance_time", "foot_x", "E_apex0", "events"))


def test_random_strides_agree_with_the_python_stride():
    cases = random_cases(3000, 7)
    c, py = C.stride_batch(cases), C.stride_batch(cases, backend="python")
    assert_same(c, py)
    # The sample is not trivial: most of the strides reach stance, many fly.
    names = set(c.status_names())
    assert {"ok", "no_touchdown", "backward", "no_flight"} <= names
    assert (c.status == 0).sum() > 500


def test_every_status_agrees():
    cases = np.array([c for _, _, c in STATUS_CASES], dtype=float)
    c, py = C.stride_batch(cases), C.stride_batch(cases, backend="python")
    assert_same(c, py)
    assert [(s, r) for s, r, _ in STATUS_CASES] == list(
        zip(c.status_names().tolist(), c.reason.tolist(), strict=True)
    )
    hop = 1  # the vertical hop stays exactly vertical: dx = 0 at every event
    assert np.all(c.events[hop, :4, 3] == 0.0)
    for i, row in enumerate(cases):  # the reasons read as the public stride's
        leg = slipoc.SLIP(*row[2:7], collapse_length=row[7])
        s = leg.stride(*row[:2], row[8], decompression_stiffness=row[9],
                       liftoff_length=row[10], ground_height=row[11])  # fmt: skip
        assert (c.status_names()[i], c.reason_text(i)) == (s.status, s.reason)


def test_the_stance_time_limit_agrees():
    cases = np.array([STATUS_CASES[0][2]])
    c = C.stride_batch(cases, max_stance_time=1e-3)
    py = C.stride_batch(cases, max_stance_time=1e-3, backend="python")
    assert_same(c, py)
    assert c.status_names()[0] == "no_liftoff" and c.reason[0] == 11


COLUMN_BAD = {
    "apex_height": [0.0, -1.0, math.nan, math.inf],
    "apex_speed": [-1e-3, 2e9, math.nan],
    "m": [0.0, math.nan],
    "k": [1e-10, math.inf],
    "b": [-1.0, math.nan, 1e7],  # 1e7: damping ratio > 1e4
    "collapse_length": [0.0, 1.0],
    "touchdown_angle": [math.pi / 2, -math.pi / 2, math.nan],
    "decompression_stiffness": [0.0, math.nan],
    "liftoff_length": [0.05, 1.01, math.nan],
    "ground_height": [2e9, math.nan],
}


@pytest.mark.parametrize("column", sorted(COLUMN_BAD))
def test_bad_input_is_a_code_in_c_and_a_named_error_in_python(column):
    j = C.CASE_COLUMNS.index(column)
    for value in COLUMN_BAD[column]:
        case = np.array([STATUS_CASES[0][2]])
        case[0, j] = value
        K.assert_bad_input(C.compiled_stride(), C.stride_batch, case, column, value)
        with pytest.raises(InvalidParameterError):
            C.stride_batch(case, backend="python")


def sweep_cases(n, seed):
    cases = random_cases(n, seed)
    cols = {name: cases[:, j] for j, name in enumerate(C.CASE_COLUMNS)}
    del cols["collapse_length"]  # stride_row's default, 0.05 l0
    # NaN: the option absent (k_d = k, r_lo = l0)
    cols["liftoff_length"] = np.where(cols["liftoff_length"] == 1.0, np.nan, cols["liftoff_length"])
    return cols


@pytest.fixture
def python_stride(monkeypatch):
    """SLIP.stride through the Python chain (over the C phase driver), as before the C
    stride: the reference of the per-case rows."""
    from slipoc.sim import running as R

    monkeypatch.setattr(R, "STRIDE_BACKEND", "python")


def test_sweep_rows_through_c_equal_the_per_case_rows(python_stride):
    cols = sweep_cases(1500, 11)
    c = sweep(stride_row, cols, workers=1, progress=False, chunk_size=400)
    py = sweep(stride_row, cols, workers=1, progress=False, backend="python")
    K.assert_rows_equal(c, py)
    # Worker processes get their chunk's cases only: the same rows in the same order.
    K.assert_rows_equal(sweep(stride_row, cols, workers=2, progress=False, chunk_size=300), c)


def test_seed000_reduced_grid_rows_and_counts_are_identical(python_stride):
    cases = ankarali2010_grid(reduced=True, workers=1)
    c = sweep(stride_row, cases, workers=1, progress=False)
    py = sweep(stride_row, cases, workers=1, progress=False, backend="python")
    K.assert_rows_equal(c, py)
    names, counts = np.unique(c["status"], return_counts=True)
    assert dict(zip(names, counts, strict=True)) == dict(
        zip(*np.unique(py["status"], return_counts=True), strict=True)
    )


def test_a_bad_case_in_a_sweep_raises_the_named_error_of_the_per_case_row(python_stride):
    cols = sweep_cases(20, 3)
    cols["apex_height"][5] = -1.0
    K.assert_sweep_error_is_the_rows(stride_columns, stride_row, cols, "apex_height")


def test_sweep_backend_is_checked():
    with pytest.raises(InvalidParameterError, match="backend"):
        sweep(stride_row, sweep_cases(2, 1), workers=1, progress=False, backend="fortran")
    with pytest.raises(InvalidParameterError, match="backend"):
        C.stride_batch(random_cases(2, 1), backend="fortran")


def test_flight_energies_round_as_python_floats_do():
    # A seed000 stride whose apex energy is 1 ulp off when dx ** 2 is computed as dx * dx:
    # Python's float ** 2 is libm's pow, and the C must call it too.
    case = [1.25, 2.0, 1.0, 500.0, 1.0, 4.47213595499958, 9.81, 0.05, 0.1193669424410275]
    s = slipoc.SLIP(*case[2:7]).stride(1.25, 2.0, case[8])
    out = C.stride_batch(np.array([[*case, 500.0, 1.0, 0.0]]))
    assert out.status_names()[0] == s.status == "ok"
    assert out.record("apex")[0, C.VALUES.index("E")] == s.energy["E_apex"]
    assert out.E_apex0[0] == s.energy["E_apex0"]


def test_a_single_stride_through_c_is_the_python_stride_field_by_field():
    from dataclasses import asdict

    from slipoc.models import running as M
    from slipoc.sim import running as R

    cases = np.vstack([random_cases(300, 5), [c for _, _, c in STATUS_CASES]])
    for row in cases:
        params, inputs = M.RunningParams(*row[2:8]), M.StrideInputs(*row[8:])
        ya, va = float(row[0]), float(row[1])
        c = C.stride_result(params, inputs, (ya, va))
        py = R.stride(params, inputs, ya, va, backend="python")
        assert K.same_value(asdict(c), asdict(py)), (asdict(c), asdict(py))


def test_batches_in_threads_at_once_give_the_same_results():
    K.assert_threads_agree(C.stride_batch, random_cases(400, 9), 8, assert_same)


def test_the_light_location_step_replaces_every_partial_step_call():
    from slipoc.sim import cdriver

    src = C._with_light_steps(cdriver.DRIVER_C, "light_fn")
    assert src.count("slipoc_light(c, x,") == len(C._LIGHT_CALLS)
    with pytest.raises(RuntimeError, match="DRIVER_C changed"):
        C._with_light_steps(cdriver.DRIVER_C.replace("slipoc_step(c, x, lo_t)", ""), "f")


def test_a_python_reason_without_a_code_is_an_error_not_a_lost_reason():
    from slipoc.sim import cbatch

    assert cbatch.reason_code(C.REASONS, "ok", "", "x", C._PREFIXES) == 0
    with pytest.raises(ValueError, match="no code for the reason"):
        cbatch.reason_code(C.REASONS, "no_liftoff", "a reason no table holds", "x", C._PREFIXES)
