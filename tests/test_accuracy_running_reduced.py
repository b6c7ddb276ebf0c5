"""Ankarali 2010 Table 2 on the reduced (CI) grid, with bounds the full grid justifies.

Full grid (benchmarks/results/accuracy_running.json, 94,248 strides), mean PE [%]:
damped 0.39, 0.14, 0.21, 0.57, 1.42, 0.54; improved 0.23, 0.05, 0.22, 0.32, 0.54, 0.27.
The reduced grid keeps every axis's ends, where errors are largest: its means measured
at most 2.1x the full grid's, so the bounds below are 2.5x the full-grid means.
"""

import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
import accuracy_running as bench  # noqa: E402

FULL = {
    "damped": [0.39, 0.14, 0.21, 0.57, 1.42, 0.54],
    "improved": [0.23, 0.05, 0.22, 0.32, 0.54, 0.27],
}


def test_reduced_grid_table2(tmp_path):
    res = bench.main(
        ["--reduced", "--no-speed", "--workers", "2", "--out", str(tmp_path / "acc.json")]
    )
    assert res["strides"] == 675 and res["exact_ok"] > 500
    stats = res["stats"]
    for method, full in FULL.items():
        assert res["counted"][method] == res["exact_ok"]
        means = [stats[method][q]["mean"] for q in bench.QUANTITIES]
        assert np.all(np.array(means) < 2.5 * np.array(full)), (method, means)
    for q in bench.QUANTITIES:  # the seed's headline: the damped map beats Geyer's by far
        assert stats["damped"][q]["mean"] < 0.2 * stats["geyer"][q]["mean"]
    for q in ("liftoff pos.", "liftoff vel.", "stance time", "apex pos."):
        assert stats["improved"][q]["mean"] < stats["damped"][q]["mean"]
    assert (tmp_path / "accuracy_running_fig2.png").stat().st_size > 10_000
