"""Every problem file still gives the results it gave when the baseline was recorded.

Each ``problems/<stem>.toml`` of the working tree is run through the command line,
as a user runs it, from the repository root into pytest's tmp_path
(``slipoc solve FILE --small --out DIR --no-plot --quiet`` for a study,
``slipoc simulate FILE --out DIR --no-plot`` for a simulation, as ``python -m
slipoc``; the command is built by ``tests/data/make_results_baseline.py``), and its
``results.json`` and CSV tables are compared with
``tests/data/results_baseline/<stem>/``, recorded at the commit named in
``tests/data/results_baseline/baseline.json`` (issue 10: the redesign of options,
parameters and front end must not change a result). Regenerate the baseline only
as that script's docstring says; a deliberate change of what is excluded below is an
edit of this file, reviewed as such.

Comparison (:func:`compare_json`): the same structure and keys, strings and
booleans and nulls equal, numbers (int or float) equal to a relative and absolute
1e-9, ``|a - b| <= 1e-9 * max(1, |a|, |b|)``, NaN equal to NaN. Every mismatch is
reported with its JSON path and both values. Physics is never excluded: event
states, inputs, costs, errors, statuses and reasons, counts of strides, runs and
outcomes, the solver's return status and the cost it reached are all compared.

Excluded (absent from either side is fine too), decided by inspecting every
results.json of the baseline:

* wall-clock timings, by key anywhere: a key ending in ``_s`` (every such key in
  the baseline is a measured duration: ``wall_time_s``, ``sweep_wall_time_s``,
  ``build_s``, ``solve_s``, ``total_s``, ``ipopt_nlp_eval_s``,
  ``step_time_median_s``, ``step_time_max_s``, ``controller_step_time_median_s``,
  ``decision_time_median_s``, ``decision_time_s``), a key containing ``wall``,
  ``elapsed``, ``timing``, ``seconds`` or ``cpu``, and the two planning times of the
  flat controller named without the suffix, ``flight_time_median`` and
  ``stance_replan_time_median``. Not excluded: ``stance_time``, ``flight_time``,
  ``compression_time``, ``decompression_time``, ``t``, ``t0`` (simulated time);
* solver statistics: ``solver.iterations`` (Newton iterations per deadbeat step, or
  IPOPT's count), ``solver.iter_count``, ``solver.stance_iterations_max``,
  ``stats.integrator_steps`` and the per-stride / per-step integrator step count
  ``strides[*].stats.steps`` / ``steps[*].stats.steps`` (``stats.phases``,
  ``stats.n_events``, ``n_inputs``, ``n_requested``, ``n_completed`` and
  ``neutral_angle`` are results and stay; ``problem.study.iterations`` and
  ``max_iter`` are inputs and stay);
* version and paths: ``slipoc_version``, ``problem_file``, ``problem.output.dir``.

One asymmetry (:data:`ADDITIONS_ALLOWED`): below ``problem`` (the echo of the
validated problem file with its defaults filled in) a key that the baseline lacks
is accepted, because adding an option adds one; a key of the baseline that is
missing, or whose value differs, is still reported. Everywhere else a new key is a
difference.

The CSV tables kept in the baseline (those < 200 kB) are compared cell by cell by
column name (:func:`compare_csv`; numbers to the same tolerance, other cells
exactly), without the timing and solver-statistics columns listed in
:data:`CSV_EXCLUDED`.

The problems whose run takes more than a few seconds are marked slow (see
:data:`SLOW`, with the times measured on 2 cores): the default run stays under a
minute.
"""

from __future__ import annotations

import csv
import functools
import importlib.util
import json
import math
import pathlib
import re

import pytest

HERE = pathlib.Path(__file__).resolve().parent
BASELINE = HERE / "data" / "results_baseline"
_spec = importlib.util.spec_from_file_location(
    "make_results_baseline", HERE / "data" / "make_results_baseline.py"
)
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)

#: Relative and absolute tolerance of a number.
TOL = 1e-9

#: Keys excluded wherever they occur: wall-clock timings.
TIMING_KEYS = frozenset({"flight_time_median", "stance_replan_time_median"})
TIMING_PATTERN = re.compile(r"_s$|wall|elapsed|timing|seconds|cpu")
#: Paths excluded ("*" matches any list index): solver statistics, version, paths.
EXCLUDED_PATHS = (
    ("solver", "iterations"),
    ("solver", "iter_count"),
    ("solver", "stance_iterations_max"),
    ("stats", "integrator_steps"),
    ("strides", "*", "stats", "steps"),
    ("steps", "*", "stats", "steps"),
    ("slipoc_version",),
    ("problem_file",),
    ("problem", "output", "dir"),
)
#: Where a key absent from the baseline may appear: the echo of the validated problem
#: file, with its defaults filled in, gains a key whenever an option is added (issue 10:
#: "a study option added as one field in one class ... with no other edit"). Every key
#: of the baseline's echo must still be there with its value.
ADDITIONS_ALLOWED = (("problem",),)
#: CSV columns excluded, per table: wall-clock timings and solver statistics.
CSV_EXCLUDED = {
    "controller.csv": {"solve_time_s", "iterations"},
    "cases.csv": {"step_time_median"},
    "inputs.csv": {"decision_time_s"},
    "fig9.csv": {"decision_time_median_s", "controlled_wall_s"},
    "roa_grid.csv": {"qp_median_s"},
    "flat_plans.csv": {
        "time_total",
        "time_reference",
        "time_build",
        "time_solve",
        "time_solver",
        "iterations",
        "evaluations",
    },
}
#: Problems run only by ``pytest -m slow``, with the wall time of their run (--small,
#: 2 shared cores, warm compile cache); the others take 2-10 s each, about 45 s in all.
SLOW = {
    "running_ocp_exact": "13-22 s: builds the NLP of the exact stance phases",
    "walking_ocp_speed_change": "15-23 s: builds the NLP of the exact walking steps",
    "chen2020_fig4_roa": "6-13 s: the region-of-attraction grid",
}

MANIFEST = json.loads((BASELINE / "baseline.json").read_text())
STEMS = sorted(MANIFEST["problems"])


# -- the comparison ---------------------------------------------------------------


def excluded(path: tuple) -> bool:
    """Whether the value at ``path`` (keys and list indices) is not compared."""
    keys = [k for k in path if isinstance(k, str)]
    if keys and (keys[-1] in TIMING_KEYS or TIMING_PATTERN.search(keys[-1])):
        return True
    for pattern in EXCLUDED_PATHS:
        if len(pattern) == len(path) and all(
            p == "*" and isinstance(k, int) or p == k for p, k in zip(pattern, path, strict=True)
        ):
            return True
    return False


def format_path(path: tuple) -> str:
    """``("strides", 3, "events", "t")`` -> ``strides[3].events.t``."""
    s = ""
    for k in path:
        s += f"[{k}]" if isinstance(k, int) else (f".{k}" if s else k)
    return s or "<root>"


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def numbers_equal(a: float, b: float, tol: float = TOL) -> bool:
    """``|a - b| <= tol * max(1, |a|, |b|)``; NaN equals NaN, an infinity itself."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def addition_allowed(path: tuple) -> bool:
    """Whether a key new at ``path`` (absent from the baseline) is fine."""
    return any(path[: len(p)] == p for p in ADDITIONS_ALLOWED)


def compare_json(expected, actual, path: tuple = (), tol: float = TOL, skip=excluded) -> list[str]:
    """The differences of ``actual`` from ``expected``, one message per JSON path."""
    out: list[str] = []
    where = format_path(path)
    if isinstance(expected, dict) and isinstance(actual, dict):
        ek = {k for k in expected if not skip(path + (k,))}
        ak = {k for k in actual if not skip(path + (k,))}
        for k in sorted(ek - ak, key=str):
            out.append(f"{format_path(path + (k,))}: missing (baseline {expected[k]!r:.80})")
        for k in sorted(ak - ek, key=str):
            if not addition_allowed(path + (k,)):
                out.append(
                    f"{format_path(path + (k,))}: not in the baseline (new {actual[k]!r:.80})"
                )
        for k in sorted(ek & ak, key=str):
            out += compare_json(expected[k], actual[k], path + (k,), tol, skip)
    elif isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            out.append(f"{where}: length {len(actual)}, baseline {len(expected)}")
        for i, (e, a) in enumerate(zip(expected, actual, strict=False)):  # lengths reported above
            out += compare_json(e, a, path + (i,), tol, skip)
    elif _is_number(expected) and _is_number(actual):
        if not numbers_equal(float(expected), float(actual), tol):
            out.append(
                f"{where}: baseline {expected!r}, new {actual!r} "
                f"(difference {float(actual) - float(expected):.3g})"
            )
    elif type(expected) is not type(actual) or expected != actual:
        out.append(f"{where}: baseline {expected!r:.200}, new {actual!r:.200}")
    return out


def _cell(s: str):
    try:
        return float(s)
    except ValueError:
        return s


def compare_csv(expected: pathlib.Path, actual: pathlib.Path, tol: float = TOL) -> list[str]:
    """The differences of the CSV table ``actual`` from ``expected``, by column name."""
    skip = CSV_EXCLUDED.get(expected.name, set())

    def read(path):
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            return rows, [c for c in (reader.fieldnames or []) if c not in skip]

    erows, ecols = read(expected)
    arows, acols = read(actual)
    name = expected.name
    out = [f"{name}: column {c!r} missing" for c in ecols if c not in acols]
    out += [f"{name}: column {c!r} not in the baseline" for c in acols if c not in ecols]
    if len(erows) != len(arows):
        out.append(f"{name}: {len(arows)} rows, baseline {len(erows)}")
    for i, (er, ar) in enumerate(zip(erows, arows, strict=True)):
        for c in ecols:
            if c not in acols:
                continue
            e, a = _cell(er[c]), _cell(ar[c])
            same = (
                numbers_equal(e, a, tol)
                if isinstance(e, float) and isinstance(a, float)
                else e == a
            )
            if not same:
                out.append(f"{name} row {i} column {c}: baseline {er[c]!r}, new {ar[c]!r}")
    return out


def report(problems: list[str], limit: int = 40) -> str:
    head = "\n  ".join(problems[:limit])
    more = f"\n  ... and {len(problems) - limit} more" if len(problems) > limit else ""
    return f"{len(problems)} difference(s) from the baseline:\n  {head}{more}"


# -- the runs -----------------------------------------------------------------------


@pytest.fixture(scope="session")
def run_problem(tmp_path_factory):
    """``run_problem(stem)``: the output folder of ``problems/<stem>.toml`` run now.

    Each problem runs once per session, into a folder of pytest's tmp_path; the
    JSON and the CSV tests share the run.
    """
    root = tmp_path_factory.mktemp("results_regression")

    @functools.cache
    def run(stem: str) -> pathlib.Path:
        problem, out = gen.PROBLEMS / f"{stem}.toml", root / stem
        proc, _ = gen.run(problem, out)
        assert proc.returncode == 0, (
            f"{' '.join(gen.command(problem, out))} exited {proc.returncode}:\n"
            f"{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
        )
        return out

    return run


def _cases():
    return [pytest.param(s, marks=pytest.mark.slow) if s in SLOW else s for s in STEMS]


def test_every_problem_file_has_a_baseline():
    """A new problem file needs its baseline (``make_results_baseline.py STEM``)."""
    assert sorted(p.stem for p in gen.problem_files()) == STEMS


@pytest.mark.parametrize("stem", _cases())
def test_results_json_matches_baseline(stem, run_problem):
    out = run_problem(stem)
    expected = json.loads((BASELINE / stem / "results.json").read_text())
    actual = json.loads((out / "results.json").read_text())
    problems = compare_json(expected, actual)
    assert not problems, f"{stem}/results.json: " + report(problems)


@pytest.mark.parametrize("stem", _cases())
def test_csv_tables_match_baseline(stem, run_problem):
    out = run_problem(stem)
    problems = []
    for table in MANIFEST["problems"][stem]["csv"]:
        if not (out / table).is_file():
            problems.append(f"{table}: not written")
            continue
        problems += compare_csv(BASELINE / stem / table, out / table)
    assert not problems, f"{stem}: " + report(problems)


# -- the comparison itself ----------------------------------------------------------


def _doc():
    return {
        "status": "ok",
        "reason": "",
        "slipoc_version": "0.1.0",
        "apex": [{"t": 0.0, "y": 1.6, "dx": 3.0}, {"t": 0.71, "y": 1.5999, "dx": 3.1}],
        "solver": {
            "cost": 4.5e-05,
            "iterations": 12,
            "return_status": "Solve_Succeeded",
            "build_s": 0.2,
        },
        "stats": {"wall_time_s": 1.0, "n_events": 7, "integrator_steps": 65},
        "strides": [{"stance_time": 0.067, "stats": {"steps": 15, "phases": 3}}],
        "extra": {"max_replay_deviation": 1.2e-11, "missing": None, "ratio": math.nan},
    }


def test_compare_json_accepts_equal_documents_and_tolerance():
    a, b = _doc(), _doc()
    assert compare_json(a, b) == []
    b["apex"][1]["y"] *= 1 + 5e-10  # inside 1e-9 relative
    b["extra"]["max_replay_deviation"] = 1.7e-11  # inside 1e-9 absolute
    b["solver"]["iterations"] = 40  # solver statistics
    b["solver"]["build_s"] = 9.0  # timings
    b["stats"]["wall_time_s"] = 3.0
    b["stats"]["integrator_steps"] = 99
    b["strides"][0]["stats"]["steps"] = 16
    b["slipoc_version"] = "0.2.0"  # version
    del b["solver"]["build_s"]  # an excluded key may disappear
    assert compare_json(a, b) == []


def test_compare_json_reports_a_perturbed_number_with_its_path_and_both_values():
    a = _doc()
    b = json.loads(json.dumps(a, allow_nan=True))  # a scratch copy, through JSON
    b["apex"][1]["y"] = a["apex"][1]["y"] + 1e-6
    problems = compare_json(a, b)
    assert len(problems) == 1
    assert problems[0].startswith(f"apex[1].y: baseline 1.5999, new {b['apex'][1]['y']!r}")


def test_compare_json_reports_a_perturbed_number_of_a_real_baseline():
    a = json.loads((BASELINE / "running_deadbeat" / "results.json").read_text())
    b = json.loads(json.dumps(a))  # a scratch copy
    assert compare_json(a, b) == []
    b["strides"][2]["events"]["bottom"]["y"] += 1e-6
    b["stats"]["wall_time_s"] += 5.0
    problems = compare_json(a, b)
    y = a["strides"][2]["events"]["bottom"]["y"]
    assert problems == [
        (
            f"strides[2].events.bottom.y: baseline {y!r}, new {y + 1e-6!r} "
            f"(difference {(y + 1e-6) - y:.3g})"
        )
    ]


def test_compare_json_reports_physics_strings_and_structure():
    a = _doc()
    b = _doc()
    b["solver"]["cost"] = 4.6e-05 + 1.0  # a cost
    b["strides"][0]["stance_time"] = 0.068  # simulated time, not a timing
    b["strides"][0]["stats"]["phases"] = 4  # a result in a stats table
    b["stats"]["n_events"] = 6
    b["status"] = "failed"
    b["solver"]["return_status"] = "Maximum_Iterations_Exceeded"
    b["extra"]["missing"] = 0.0
    b["extra"]["ratio"] = 1.0
    b["apex"].append({"t": 1.4, "y": 1.6, "dx": 3.2})
    b["extra"]["new_key"] = 1
    del b["reason"]
    problems = "\n".join(compare_json(a, b))
    for fragment in (
        "solver.cost:",
        "strides[0].stance_time:",
        "strides[0].stats.phases:",
        "stats.n_events:",
        "status: baseline 'ok', new 'failed'",
        "solver.return_status:",
        "extra.missing: baseline None, new 0.0",
        "extra.ratio: baseline nan, new 1.0",
        "apex: length 3, baseline 2",
        "extra.new_key: not in the baseline",
        "reason: missing",
    ):
        assert fragment in problems, fragment
    assert compare_json({"n": 1}, {"n": True}) != []  # a bool is not a number
    assert compare_json({"n": 2}, {"n": 2.0}) == []  # but int 2 is float 2.0


def test_compare_json_accepts_a_new_option_in_the_problem_echo_only():
    a = {"problem": {"study": {"tol": 1e-9}}, "extra": {}}
    b = {"problem": {"study": {"tol": 1e-9, "fd_step": 1e-6}}, "extra": {}}
    assert compare_json(a, b) == []
    assert compare_json(b, a) == ["problem.study.fd_step: missing (baseline 1e-06)"]
    b["problem"]["study"]["tol"] = 1e-8
    b["extra"]["fd_step"] = 1e-6
    assert compare_json(a, b) == [
        "extra.fd_step: not in the baseline (new 1e-06)",
        "problem.study.tol: baseline 1e-09, new 1e-08 (difference 9e-09)",
    ]


def test_compare_csv_reports_the_cell(tmp_path):
    rows = "stride,status,t,solve_time_s\n0,ok,0.25,0.001\n1,ok,0.5,0.002\n"
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "controller.csv").write_text(rows)
    (tmp_path / "b" / "controller.csv").write_text(rows.replace("0.002", "0.9"))
    assert compare_csv(tmp_path / "a" / "controller.csv", tmp_path / "b" / "controller.csv") == []
    (tmp_path / "b" / "controller.csv").write_text(rows.replace("0.5,", "0.500001,"))
    assert compare_csv(tmp_path / "a" / "controller.csv", tmp_path / "b" / "controller.csv") == [
        "controller.csv row 1 column t: baseline '0.5', new '0.500001'"
    ]


def test_every_excluded_key_of_the_baseline_is_a_timing_or_a_statistic():
    """The exclusion list hides nothing else: list what it hides in the baseline."""
    hidden: set[str] = set()

    def walk(o, path):
        if excluded(path):
            hidden.add(re.sub(r"\[\d+\]", "[*]", format_path(path)))
            return
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, path + (k,))
        elif isinstance(o, list):
            for i, v in enumerate(o):
                walk(v, path + (i,))

    for stem in STEMS:
        walk(json.loads((BASELINE / stem / "results.json").read_text()), ())
    assert hidden == {
        "slipoc_version",
        "problem_file",
        # the receding-horizon, periodic-gait and stable-region studies: measured durations
        "extra.comparison.deadbeat.decision_time_s",
        "extra.comparison.receding_horizon.cold_solve_s",
        "extra.comparison.receding_horizon.cold_start_s",
        "extra.comparison.receding_horizon.decision_time_s",
        "extra.comparison.receding_horizon.timing_ratio_cold_over_warm_p99",
        "extra.comparison.receding_horizon.warm_solve_s",
        "extra.decisions[*].time_s",
        "solver.brute_force_time_s",
        "solver.region_time_s",
        "solver.time_per_cell_s",
        "solver.time_per_point_s",
        "problem.output.dir",
        "solver.iterations",
        "solver.iter_count",
        "solver.stance_iterations_max",
        "stats.integrator_steps",
        "strides[*].stats.steps",
        "steps[*].stats.steps",
        "stats.wall_time_s",
        "solver.wall_time_s",
        "solver.sweep_wall_time_s",
        "solver.build_s",
        "solver.solve_s",
        "solver.total_s",
        "solver.ipopt_nlp_eval_s",
        "solver.step_time_median_s",
        "solver.step_time_max_s",
        "solver.controller_step_time_median_s",
        "solver.decision_time_median_s",
        "inputs[*].decision_time_s",
        "steps[*].inputs.decision_time_s",
        "solver.flight_time_median",
        "solver.stance_replan_time_median",
    }
