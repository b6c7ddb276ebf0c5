"""The whole walking step in C (slipoc.sim.cstride_walking) against the Python step.

The C chains the same generated Functions as slipoc.sim.walking.step, statement by
statement, so every status, reason, failure phase, phase and step count and every event
value must agree: the test allows 4 ulps per value (in practice they are bitwise equal),
on thousands of random steps over Shahbazi 2017's domain (undamped and damped legs, the
stiffness update (63) at the virtual bottom, VLOs with a vertical speed) and on one case
of every status and reason the random domain reaches. BSLIP.step and BSLIP.simulate
through C must give the Python step's StepResult field by field, and the sweep rows
(step_row's chunk form) the per-case rows.
"""

import math
from dataclasses import asdict

import cbatch_checks as K
import numpy as np
import pytest

import slipoc
from slipoc.errors import InvalidParameterError
from slipoc.rows import step_columns, step_row
from slipoc.sim import cstride_walking as C
from slipoc.sim import walking as S
from slipoc.sim.engine import _M, event_spec
from slipoc.sim.sweep import sweep

pytestmark = K.NEEDS_COMPILER


def random_cases(n, seed):
    """Shahbazi 2017's walking domain (m = 80 kg, l0 = 1 m, k 12-30 kN/m), damped (xi0
    up to 0.3) and undamped, with and without a stiffness update, VLOs rising or
    falling: most steps complete, the rest fail in each phase."""
    rng = np.random.default_rng(seed)
    m, l0 = np.full(n, 80.0), np.ones(n)
    k = rng.uniform(12000, 30000, n)
    b = rng.uniform(0, 0.3, n) * (rng.random(n) < 0.6) * 2 * np.sqrt(m * k)
    y = rng.uniform(0.92, 0.995, n)
    v = rng.uniform(0.5, 1.8, n)
    vy = np.where(rng.random(n) < 0.7, 0.0, rng.uniform(-0.5, 0.5, n))
    th = rng.uniform(0.1, 0.45, n)
    ku = np.where(rng.random(n) < 0.5, np.nan, k * rng.uniform(0.7, 1.4, n))
    flat = np.zeros(n)
    return np.column_stack([y, v, vy, m, k, l0, b, np.full(n, 9.81), 0.05 * l0, th, ku, flat, flat])


def uneven_cases(n, seed):
    """:func:`random_cases` on grounds: the stance foot up to 0.3 m up or down (the VLO
    height above it as before), the fore foot landing up to 5 cm above or below it,
    some on one level ground off zero."""
    cases = random_cases(n, seed)
    rng = np.random.default_rng(seed + 1)
    hh = rng.uniform(-0.3, 0.3, n)
    hf = np.where(rng.random(n) < 0.2, hh, hh + rng.uniform(-0.05, 0.05, n))
    cases[:, 0] += hh
    cases[:, 11], cases[:, 12] = hh, hf
    return cases


_NAN = math.nan


#: One case of each status and reason the Python step reaches on a wide random domain
#: (m = 80 kg, l0 = 1 m): (status, reason code, case in CASE_COLUMNS order).
def on_level(case):
    """A case of :data:`STATUS_CASES` with its grounds (level at 0)."""
    return [*case, 0.0, 0.0]


STATUS_CASES = [
    ("ok", 0, [0.8709, 2.576, 0.0, 80, 2619.0, 1, 0.0, 9.81, 0.05, 0.5655, 400.0]),
    ("ok", 0, [0.8654, 1.870, 0.9028, 80, 3056.0, 1, 4.588, 9.81, 0.05, 0.475, _NAN]),
    ("airborne", 1, [0.8167, 0.2126, 1.677, 80, 22477.0, 1, 2689.0, 9.81, 0.7989, 0.1413, _NAN]),
    ("airborne", 8, [0.4871, 7.898, 0.0, 80, 37580.0, 1, 1898.0, 9.81, 0.05, 1.356, _NAN]),
    ("airborne", 18, [0.8945, 1.923, -2.166, 80, 6022.0, 1, 0.0, 9.81, 0.5497, 0.5714, 10926.0]),
    ("backward", 17, [0.6052, 0.02112, 0.0, 80, 7952.0, 1, 1136.0, 9.81, 0.05, 0.7132, 582.5]),
    ("backward", 21, [0.8962, 0.2379, -2.113, 80, 24208.0, 1, 3902.0, 9.81, 0.4946, 0.5794, 3865]),
    ("fell", 9, [0.6459, 0.02955, -1.292, 80, 2415.0, 1, 0.0, 9.81, 0.05, 0.4281, _NAN]),
    ("fell", 14, [0.3005, 0.4161, 1.288, 80, 2996.0, 1, 1585.0, 9.81, 0.05, 1.069, 25596.0]),
    ("fell", 19, [0.5035, 0.2036, 0.0, 80, 2094.0, 1, 0.0, 9.81, 0.05, 1.461, 5166.0]),
    ("fore_liftoff", 12, [0.6903, 0.2122, -2.986, 80, 2711.0, 1, 0.0, 9.81, 0.05, 1.018, _NAN]),
    ("leg_collapsed", 10, [0.9582, 0.06535, 0.0, 80, 2335.0, 1, 1318.0, 9.81, 0.7925, 1.257, _NAN]),
    ("leg_collapsed", 15, [0.9906, 0.2756, 0.0, 80, 2790.0, 1, 0.0, 9.81, 0.6034, 0.6207, 226.3]),
    ("leg_collapsed", 16, [0.989, 3.54, -2.584, 80, 6928.0, 1, 0.0, 9.81, 0.788, 0.8418, _NAN]),
    ("leg_collapsed", 20, [0.8918, 8.436, -1.353, 80, 2795.0, 1, 0.0, 9.81, 0.8224, 0.6678, 44213]),
    ("no_liftoff", 23, [0.9314, 0.01447, 0.0, 80, 2158.0, 1, 1439.0, 9.81, 0.3734, 0.8487, _NAN]),
    ("no_vlo", 13, [0.6529, 0.5094, 0.4172, 80, 3833.0, 1, 0.0, 9.81, 0.05, 0.566, 962.7]),
]


def assert_same(a, b):
    """Every code equal; every value within MAXULP ulps, NaN where the other has NaN."""
    codes = ("status", "reason", "failure_phase", "phases", "steps")
    K.assert_same(a, b, codes, ("scalars", "events"))


def test_random_steps_agree_with_the_python_step():
    cases = random_cases(2000, 7)
    c, py = C.step_batch(cases), C.step_batch(cases, backend="python")
    assert_same(c, py)
    # The sample is not trivial: many steps complete, with and without an update.
    assert {"ok", "airborne", "backward", "no_vlo"} <= set(c.status_names())
    done = c.status == 0
    assert done.sum() > 500
    bottom = done & ~np.isnan(c.value("virtual_bottom", "t"))
    updated = bottom & ~np.isnan(cases[:, 10])
    assert updated.sum() > 200
    # The update (63) applies from the virtual bottom on (a step that lifts off before
    # it keeps k): the stiffness after it.
    k_after = c.scalars[:, C.SCALARS.index("stiffness_after_bottom")]
    np.testing.assert_array_equal(k_after[updated], cases[updated, 10])
    np.testing.assert_array_equal(k_after[done & ~updated], cases[done & ~updated, 4])


def test_steps_on_grounds_agree_with_the_python_step():
    # The stance foot on its own ground and the fore foot landing on another
    # (models.walking.rhs_feet, the feet's library) or on the same one off zero.
    cases = uneven_cases(1500, 21)
    c, py = C.step_batch(cases), C.step_batch(cases, backend="python")
    assert_same(c, py)
    assert (c.status == 0).sum() > 300
    level = cases[:, 11] == cases[:, 12]
    assert (c.status[level] == 0).any() and (c.status[~level] == 0).any()
    # The events are in the world frame: the next VLO above the fore foot's ground.
    ok = c.status == 0
    assert np.all(c.value("vlo_next", "y")[ok] > cases[ok, 12])
    # A swing tip that starts below the fore foot's ground: its reason, numbers and all.
    high = np.array([STATUS_CASES[0][2] + [0.0, 0.2]])
    out = C.step_batch(high)
    s = slipoc.BSLIP(*high[0, 3:8]).step(*high[0, [0, 1, 9, 2]], stiffness_update=400.0,
                                         ground_height=0.2)  # fmt: skip
    assert out.status_names()[0] == s.status == "no_touchdown"
    assert out.reason_text(0, case=high[0]) == s.reason


def test_every_status_agrees():
    cases = np.array([on_level(c) for _, _, c in STATUS_CASES], dtype=float)
    c, py = C.step_batch(cases), C.step_batch(cases, backend="python")
    assert_same(c, py)
    assert [(s, r) for s, r, _ in STATUS_CASES] == list(
        zip(c.status_names().tolist(), c.reason.tolist(), strict=True)
    )
    for i, row in enumerate(cases.tolist()):  # the reasons read as the public step's
        walker = slipoc.BSLIP(*row[3:8], collapse_length=row[8])
        ku = None if math.isnan(row[10]) else row[10]
        s = walker.step(row[0], row[1], row[9], row[2], stiffness_update=ku)
        assert (c.status_names()[i], c.reason_text(i)) == (s.status, s.reason)
        phase = c.failure_phase[i]
        assert s.failure_phase == (None if phase < 0 else C.PHASES[phase])


def test_the_phase_time_limits_agree():
    # Each phase's own time limit: SS1 (no_touchdown), DS from a VLO at the touchdown
    # height (no_liftoff), SS2 (no_vlo), at a limit between the phases' durations.
    cases = random_cases(300, 3)
    ref = C.step_batch(cases)
    t_td, t_lo, t_end = (ref.value(n, "t") for n in ("touchdown", "liftoff", "vlo_next"))
    first = np.maximum(t_td, t_lo - t_td)
    i = np.flatnonzero((ref.status == 0) & (t_end - t_lo > 1.2 * first))[0]  # SS2 longest
    ok = cases[i]
    at_td = ok.copy()
    at_td[0], at_td[2] = ok[5] * math.cos(ok[9]), 0.0
    for case, limit, reason in (
        (ok, 1e-3, S._TIMEOUTS[0]),
        (at_td, 1e-3, S._TIMEOUTS[1]),
        (ok, 0.5 * (first[i] + t_end[i] - t_lo[i]), S._TIMEOUTS[2]),
    ):
        c = C.step_batch(case[None], max_phase_time=limit)
        py = C.step_batch(case[None], max_phase_time=limit, backend="python")
        assert_same(c, py)
        assert (c.status_names()[0], c.reason_text(0)) == reason


COLUMN_BAD = {
    "vlo_height": [0.05, 1.0 + 1e-12, _NAN, math.inf],
    "vlo_speed": [0.0, -1.0, 2e9, _NAN],
    "vlo_vertical_speed": [2e9, _NAN],
    "m": [0.0, _NAN],
    "k": [1e-10, math.inf],
    "l0": [2e9],
    "b": [-1.0, _NAN, 1e10],  # 1e10: damping ratio > 1e4
    "g": [0.0],
    "collapse_length": [0.0, 1.0],
    "touchdown_angle": [0.0, math.pi / 2, _NAN],
    "stiffness_update": [0.0, 2e9, math.inf, 1e-8],  # 1e-8: damping ratio > 1e4 after it
    "stance_ground_height": [2e9, _NAN, 0.9],  # 0.9: the VLO below the stance foot's ground
    "ground_height": [-2e9, _NAN],
}


@pytest.mark.parametrize("column", sorted(COLUMN_BAD))
def test_bad_input_is_a_code_in_c_and_a_named_error_in_python(column):
    j = C.CASE_COLUMNS.index(column)
    for value in COLUMN_BAD[column]:
        case = np.array([on_level(STATUS_CASES[0][2])], dtype=float)
        case[0, 6] = 100.0  # a damped leg (the damping-ratio checks)
        case[0, j] = value
        K.assert_bad_input(C.compiled_step(), C.step_batch, case, column, value)
        # The public step refuses it too (the C screens the domain of BSLIP.step).
        row = case[0].tolist()
        ku = None if math.isnan(row[10]) else row[10]
        with pytest.raises(InvalidParameterError):
            slipoc.BSLIP(*row[3:8], collapse_length=row[8]).step(
                row[0], row[1], row[9], row[2], stiffness_update=ku,
                stance_ground_height=row[11], ground_height=row[12],
            )  # fmt: skip


def test_a_single_step_through_c_is_the_python_step_field_by_field():
    cases = np.vstack([random_cases(200, 5), uneven_cases(200, 6),
                       [on_level(c) for _, _, c in STATUS_CASES]])  # fmt: skip
    for row in cases.tolist():
        ku = None if math.isnan(row[10]) else row[10]
        kw = dict(vlo_vertical_speed=row[2], stiffness_update=ku, collapse_length=row[8],
                  ground_heights=(row[11], row[12]))  # fmt: skip
        c = S.step(*row[3:8], row[0], row[1], row[9], **kw)
        py = S.step(*row[3:8], row[0], row[1], row[9], backend="python", **kw)
        assert K.same_value(asdict(c), asdict(py)), (asdict(c), asdict(py))


def test_a_callable_stiffness_update_is_called_back_from_c():
    # The callable gets the virtual-bottom state the Python step gives it, once, and its
    # answer is used from there on: the number through C, Shahbazi 2017's energy
    # regulator (63) and a bad answer all give the Python chain's result field by field.
    from slipoc.control.walking import EnergyRegulator

    walker = slipoc.BSLIP(80.0, 16500.0, 1.0, b=2 * 0.1 * (80.0 * 16500.0) ** 0.5)
    kw = dict(collapse_length=walker.collapse_length)
    args = (walker.m, walker.k, walker.l0, walker.b, walker.g, 0.97, 1.197, 0.38)
    number = S.step(*args, stiffness_update=17000.0, **kw)
    seen = []
    c = S.step(*args, stiffness_update=lambda vb: seen.append(vb) or 17000.0, **kw)
    assert c.ok and c.stiffness_after_bottom == 17000.0 and seen == [c.virtual_bottom]
    assert seen[0] is c.virtual_bottom  # (the object the Python step stores too)
    assert K.same_value(asdict(c), asdict(number))
    regs = [EnergyRegulator(walker, target_energy=826.0) for _ in range(2)]
    c = S.step(*args, stiffness_update=regs[0], **kw)
    py = S.step(*args, stiffness_update=regs[1], backend="python", **kw)
    assert c.ok and c.stiffness_after_bottom > walker.k  # energy is added
    assert K.same_value(asdict(c), asdict(py))
    assert [asdict(d) | {"solve_time": 0} for d in regs[0].decisions] == [
        asdict(d) | {"solve_time": 0} for d in regs[1].decisions
    ]
    for bad in (-1.0, math.nan, "stiff", None):
        c = S.step(*args, stiffness_update=lambda vb, v=bad: v, **kw)
        py = S.step(*args, stiffness_update=lambda vb, v=bad: v, backend="python", **kw)
        assert c.status == "no_liftoff" and c.reason.startswith("stiffness update returned")
        assert K.same_value(asdict(c), asdict(py))

    # A callable that runs an exact step itself (the C is re-entrant: no static state).
    def nested(vb):
        inner.append(S.step(*args, **kw).vlo_next)
        return 17000.0

    inner: list = []
    c = S.step(*args, stiffness_update=nested, **kw)
    py = S.step(*args, stiffness_update=nested, backend="python", **kw)
    assert K.same_value(asdict(c), asdict(py))
    assert inner[0] == inner[1] == S.step(*args, **kw).vlo_next

    def broken(vb):
        raise ZeroDivisionError("a controller bug")

    for backend in ("c", "python"):  # the callable's exception reaches the caller
        with pytest.raises(ZeroDivisionError, match="a controller bug"):
            S.step(*args, stiffness_update=broken, backend=backend, **kw)


def test_what_the_c_step_does_not_do_goes_through_the_python_step():
    # Dense output keeps its Python path (its recorded loop: events round-off apart).
    walker = slipoc.BSLIP(80.0, 20000.0, 1.0, b=50.0)
    th = walker.neutral_angle(0.97, 1.2)
    c = walker.step(0.97, 1.2, th, stiffness_update=21000.0)
    d = walker.step(0.97, 1.2, th, stiffness_update=21000.0, dense=True)
    assert d.trajectory is not None and d.vlo_next is not None and c.vlo_next is not None
    for f in ("t", "x", "y", "dx", "dy"):  # the recorded Python loop: round-off apart
        assert getattr(d.vlo_next, f) == pytest.approx(getattr(c.vlo_next, f), abs=1e-12)


def test_simulate_through_c_is_the_python_chain(monkeypatch):
    walker = slipoc.BSLIP(80.0, 20000.0, 1.0, b=30.0)
    th = walker.neutral_angle(0.97, 1.2)

    def control(i, vlo):
        return {"touchdown_angle": th + 0.01 * math.sin(i), "stiffness_update": 20000.0 + 50 * i}

    c = walker.simulate(8, 0.97, 1.2, control)
    monkeypatch.setattr(S, "STEP_BACKEND", "python")
    py = walker.simulate(8, 0.97, 1.2, control)
    assert c.status == py.status and len(c.results) == len(py.results) >= 3
    for a, b in zip(c.results, py.results, strict=True):
        assert K.same_value(asdict(a), asdict(b))
    assert K.same_value([asdict(e) for e in c.events], [asdict(e) for e in py.events])


def sweep_cases(n, seed):
    cases = random_cases(n, seed)
    names = ("vlo_height", "vlo_speed", "vlo_vertical_speed", "m", "k", "l0", "b", "g")
    cols = {name: cases[:, C.CASE_COLUMNS.index(name)] for name in names}
    cols["touchdown_angle"] = cases[:, C.CASE_COLUMNS.index("touchdown_angle")]
    return cols


def test_sweep_rows_through_c_equal_the_per_case_rows(monkeypatch):
    cols = sweep_cases(800, 11)
    c = sweep(step_row, cols, workers=1, progress=False, chunk_size=300)
    monkeypatch.setattr(S, "STEP_BACKEND", "python")  # the per-case rows: the Python chain
    py = sweep(step_row, cols, workers=1, progress=False, backend="python")
    K.assert_rows_equal(c, py)
    assert (c["status"] == "ok").sum() > 200


def test_a_bad_case_in_a_sweep_raises_the_named_error_of_the_per_case_row():
    cols = sweep_cases(20, 3)
    cols["vlo_speed"][5] = -1.0
    K.assert_sweep_error_is_the_rows(step_columns, step_row, cols, "vlo_speed")


def test_batches_in_threads_at_once_give_the_same_results():
    K.assert_threads_agree(C.step_batch, random_cases(300, 9), 6, assert_same)


def phase_inputs(rng, contacts, feet):
    """A random start of a step of the phase with these contact flags: the state (the
    hind foot at 0), the phase vector as the chain sets it, a step length, tolerances."""
    ch, cf = contacts
    k, b = rng.uniform(10e3, 40e3), rng.uniform(0.0, 2000.0)
    x = rng.uniform(-0.05, 0.4) if cf == 0.0 else rng.uniform(0.0, 0.5)
    y = rng.uniform(0.85, 1.0)
    # The touchdown, the fore foot, the feet's midpoint near: crossings inside the step.
    x_f = 0.0 if cf == 0.0 else x + rng.uniform(-0.01, 0.05) if ch == 0.0 else 2 * x + 0.05
    y_td = y - rng.uniform(-0.002, 0.02)
    p = [80.0, k, 1.0, b, 9.81, 0.0, x_f, ch, cf, y_td, 0.05] + ([rng.uniform(-0.05, 0.05)] * feet)
    s = [x, y, rng.uniform(0.3, 2.0), rng.uniform(-0.6, 0.6)]
    return s, p, rng.uniform(1e-4, 0.05), [1e-10, 1e-12]


@pytest.mark.parametrize("feet", [False, True])
def test_each_phase_step_is_the_full_step_where_the_driver_reads_it(feet):
    # The C step runs each phase on its own step (C.phase_step: the full step's graph
    # with the phase's flags and watched events, Shahbazi 2017 (1)); the driver reads
    # x_next, err_ratio, first's minimum and the watched components of the events, so
    # those must be the full step's to the last bit, crossings inside the step included.
    full = S._kit(feet)["stepper"].step_function
    rng = np.random.default_rng(11)
    for name, always, marks, contacts in C._PHASES:
        own = C.phase_step(full, name, always, marks, contacts)
        assert own.n_instructions() < 0.9 * full.n_instructions()
        watched = sorted({c for c, _ in always + marks})
        crossings = 0
        for _ in range(150):
            s, p, h, tol = phase_inputs(rng, contacts, feet)
            seen = [mk for mk in marks if rng.random() < 0.5]  # the marks still watched
            _, rise, fall = event_spec(always + seen, full.size1_out(2))
            a = [np.asarray(v).ravel() for v in full(s, p, h, tol, rise, fall)]
            b = [np.asarray(v).ravel() for v in own(s, p, h, tol, rise, fall)]
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1], equal_nan=True)
            for out in (2, 3, 5):  # g_next, g_dot_next, g_start
                assert np.array_equal(a[out][watched], b[out][watched], equal_nan=True)
            assert np.array_equal(a[4][watched + [-1]], b[4][watched + [-1]])
            crossings += a[4][-1] < _M
        assert crossings > 15, name  # (the flags were tested, not only "no crossing")


def test_backend_is_checked():
    with pytest.raises(InvalidParameterError, match="backend"):
        C.step_batch(random_cases(2, 1), backend="fortran")
    with pytest.raises(InvalidParameterError, match="cases"):
        C.step_batch(np.zeros((2, 3)))


MAIN_C = r"""
#include <stdio.h>
#include <stddef.h>
int slipoc_step_batch(int, const double *, double, double, double, int,
                      double (*)(const double *), int *, double *, double *);
static const double cases[][13] = {%s};
int main(void) {
  int n = sizeof cases / sizeof cases[0], ints[64 * 5], i, j;
  static double scal[64 * 5], ev[64 * 7 * 22];
  if (slipoc_step_batch(n, &cases[0][0], 0.0, 1e-10, 1e-12, 100000, NULL, ints, scal, ev))
    return 1;
  for (i = 0; i < n; ++i) {
    printf("%%d %%d", ints[5 * i], ints[5 * i + 4]);
    for (j = 0; j < 22; ++j) printf(" %%.17g", ev[(i * 7 + 5) * 22 + j]);
    printf("\n");
  }
  return 0;
}
"""


def test_the_written_source_builds_and_runs_without_python(tmp_path):
    # write_source's one file and a C main, built with the compiler alone: the next VLOs
    # of a few steps (with and without the update, one failing) as step_batch's, bit for bit.
    import subprocess

    from slipoc.codegen.compile import compiler

    cases = np.vstack([random_cases(6, 13), [on_level(STATUS_CASES[i][2]) for i in (0, 9)]])
    rows = ", ".join("{" + ", ".join(repr(float(v)) for v in r) + "}" for r in cases)
    name = C.write_source(tmp_path)
    (tmp_path / "main.c").write_text(MAIN_C % rows.replace("nan", "NAN"))
    exe = tmp_path / "walk"
    subprocess.run(
        [compiler(), "-O2", "-std=c99", "-include", "math.h", name, "main.c", "-o", str(exe),
         "-lm"], cwd=tmp_path, check=True, capture_output=True,
    )  # fmt: skip
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    ref = C.step_batch(cases)
    got = np.array([[float(x) for x in line.split()] for line in lines.splitlines()])
    np.testing.assert_array_equal(got[:, 0], ref.status)
    np.testing.assert_array_equal(got[:, 1], ref.steps)
    np.testing.assert_array_equal(got[:, 2:], ref.record("vlo_next"))
    assert (ref.status == 0).sum() >= 3 and (ref.status != 0).any()
