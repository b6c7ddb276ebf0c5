"""The walking accuracy benchmark (Shahbazi 2017 Table 2) at CI size, in-process.

Bounds come from the full run (benchmarks/results/accuracy_walking.json) with
margin for the smaller sample; no timing is asserted (DESIGN.md).
"""

import importlib
import pathlib
import sys

import pytest

pytestmark = pytest.mark.slow  # a benchmark at CI size: ~15 s

BENCH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    # A regular import, so that the sweep's worker processes can unpickle its row function.
    sys.path.insert(0, str(BENCH))
    try:
        mod = importlib.import_module("accuracy_walking")
    finally:
        sys.path.remove(str(BENCH))
    tmp = tmp_path_factory.mktemp("accuracy_walking")
    return mod.main(
        [
            "--reduced",
            "--quiet",
            "--workers",
            "2",
            "--out",
            str(tmp / "r.json"),
            "--fig-dir",
            str(tmp),
            "--cache",
            str(tmp / "cache"),
        ]
    )


def test_sample_and_validity_counts(result):
    c = result["counts"]
    assert result["sample"]["evaluated_runs"] >= 400
    assert 0 < c["valid_i_ii_next_vlo"] <= c["valid_i"] <= result["sample"]["evaluated_runs"]
    assert c["valid_i_ii_next_vlo"] <= c["valid_i_ii_start_vlo"]
    assert c["valid_lossless"] > 30 and c["valid_lossy"] > 100


# column -> measure -> (bound on the mean, bound on the max) [%]
BOUNDS = {
    "ds_lossless_pb": {"e_p": (0.5, 15.0), "e_pdot": (1.5, 30.0), "e_E": (1e-6, 1e-5)},
    "ds_lossless_um": {"e_p": (0.6, 20.0), "e_pdot": (2.0, 35.0), "e_E": (1e-6, 1e-5)},
    "ds_lossy_um": {"e_p": (0.6, 20.0), "e_pdot": (2.0, 30.0), "e_E": (0.2, 3.0)},
    "step_um": {"e_p": (1.5, 20.0), "e_pdot": (5.0, 60.0), "e_E": (0.5, 10.0)},
}


@pytest.mark.parametrize("column", sorted(BOUNDS))
def test_table2_errors_within_the_full_runs_bounds(result, column):
    col = result["table2"][column]
    assert col["n"] > 0
    for measure, (mean_max, max_max) in BOUNDS[column].items():
        mean, sd, mx = col[measure]
        assert mean <= mean_max, (column, measure, mean)
        assert mx <= max_max, (column, measure, mx)


def test_newton_count_converges(result):
    for name in ("um", "pb"):
        per = result["newton"][name]
        three = per["3"] if "3" in per else per[3]
        assert three["n"] > 20 and three["later_root"] == 0
        assert three["max_dt_s"] < 1e-10  # 3 Newton steps: round-off (5 are used)
        assert three["max_residual_N"] < 1e-6


def test_speed_and_figures_reported(result):
    for kind in ("step", "double_stance"):
        assert {"exact_slipoc", "solve_ivp_dop853"} <= set(result["speed_us"][kind])
    assert len(result["figures"]) == 4
    assert all(pathlib.Path(f).exists() for f in result["figures"])
