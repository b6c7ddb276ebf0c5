"""The viability studies through ``slipoc solve`` (problems/viability_*.toml, reduced grids)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import slipoc
from slipoc.cli import main
from slipoc.viability import transition_map, viability_kernel, walking_transition_map

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def solve(name: str, out: Path, *extra: str) -> int:
    return main(["solve", str(PROBLEMS / name), "--out", str(out), "--small", "--quiet", *extra])


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_the_kernel_study_writes_the_kernel_of_its_grid(tmp_path):
    out = tmp_path / "k"
    assert solve("viability_kernel.toml", out) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok"
    table = rows(out / "kernel.csv")
    viable = np.array([float(r["viable"]) > 0 for r in table])
    non_failing = np.array([float(r["non_failing"]) > 0 for r in table])
    assert viable.any() and not np.any(viable & ~non_failing)
    assert (out / "kernel.png").stat().st_size > 0
    # The same reduced grid (21 heights, 12 angles of the file's axes) through the API.
    leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
    tm = transition_map(
        leg,
        np.linspace(0.3, 2.3, 21),
        np.linspace(0.0, 1.22, 12),
        energy=leg.energy(1.0, 5.0),
        workers=1,
    )
    np.testing.assert_array_equal(viable, viability_kernel(tm).states)


def test_the_walking_kernel_study_writes_the_kernel_of_its_grid(tmp_path):
    out = tmp_path / "w"
    assert solve("viability_walking.toml", out) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and res["study"] == "walking_viability_kernel"
    table = rows(out / "kernel.csv")
    assert len(table) == 6 * 7  # --small: 6 heights x 7 vertical speeds
    viable = np.array([float(r["viable"]) > 0 for r in table])
    assert viable.any() and not viable.all()
    assert (out / "kernel.png").stat().st_size > 0
    # The same reduced grid (6 x 7 states, 8 angles of the file's axes) through the API.
    w = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    tm = walking_transition_map(
        w,
        np.linspace(0.9, 1.0, 6),
        np.linspace(0.1, 0.45, 8),
        vertical_speeds=np.linspace(-0.6, 0.6, 7),
        energy=w.vlo_energy(0.98, 1.0),
        workers=1,
    )
    np.testing.assert_array_equal(viable, viability_kernel(tm).states.ravel())
    speeds = [float(r["vlo_speed"]) for r in table]
    np.testing.assert_allclose(speeds, tm.state_speeds.ravel(), rtol=1e-12)
    first = (out / "kernel.csv").read_text()
    assert solve("viability_walking.toml", out, "--force") == 0
    assert (out / "kernel.csv").read_text() == first


def test_the_roa_study_marks_the_target_inside_and_resumes(tmp_path):
    out = tmp_path / "r"
    assert solve("viability_roa.toml", out) == 0
    table = rows(out / "roa.csv")
    assert len(table) == 25
    inside = [r for r in table if float(r["inside"]) > 0]
    assert inside and len(inside) < len(table)
    for r in table:  # inside only when every stride completed
        if float(r["inside"]) > 0:
            assert r["status"] == "ok" and int(r["strides"]) == 4
    # Run again into the same folder with --force: the sweep's checkpoints are reused.
    first = (out / "roa.csv").read_text()
    assert solve("viability_roa.toml", out, "--force") == 0
    assert (out / "roa.csv").read_text() == first


@pytest.mark.parametrize(
    ("problem", "old", "new", "key", "says"),
    [
        ("viability_roa.toml", 'criterion = "target"', 'criterion = "stable"', "criterion", ""),
        # A damped leg loses energy: the fixed-energy reduction would be wrong.
        ("viability_kernel.toml", "zeta0 = 0.0 ", "zeta0 = 0.1 ", "speeds", "damped"),
        ("viability_walking.toml", "b = 0.0 ", "b = 30.0 ", "speeds", "damped walker"),
        ("viability_walking.toml", 'method = "exact"', 'method = "geyer"', "method", ""),
        ("viability_walking.toml", "n = 11 }", "n = 0 }", "heights", ""),
    ],
)
def test_a_bad_viability_file_is_a_named_error_and_writes_nothing(
    problem, old, new, key, says, tmp_path, capsys
):
    bad = tmp_path / "bad.toml"
    text = (PROBLEMS / problem).read_text()
    assert old in text
    bad.write_text(text.replace(old, new))
    out = tmp_path / "out"
    assert main(["solve", str(bad), "--out", str(out), "--small", "--quiet"]) != 0
    err = capsys.readouterr().err
    assert f"study.{key}" in err and says in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())
