"""The periodic-gait studies (slipoc/studies/periodic.py) and their problem files, --small.

The module registers its study types on import (slipoc.studies.STUDY_MODULES lists it once
the registration line is in); the problem files then load and solve like every other.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import slipoc.problem as P
import slipoc.studies.periodic as S
from slipoc.errors import ProblemFileError
from slipoc.solve import solve

ROOT = Path(__file__).resolve().parents[1]
GAIT, FAMILY = 'type = "periodic_gait"', 'type = "gait_family"'


def test_the_periodic_gait_problem_solves_to_a_periodic_exact_run():
    out, _ = solve(P.load(ROOT / "problems" / "periodic_gait.toml"), small=True, progress=False)
    assert out.status == "ok"
    (row,) = out.tables["gait"]
    assert row["stable"] and row["decompression_stiffness"] > 20000.0
    assert 0 < row["multiplier_0_abs"] < 1 and 0 < row["multiplier_1_abs"] < 1
    heights = [e.y for e in out.events]
    assert len(heights) == 6 and np.allclose(heights, 1.0, atol=1e-8)


def test_the_family_problem_finds_the_fold_and_a_stability_change():
    out, _ = solve(P.load(ROOT / "problems" / "periodic_family.toml"), small=True, progress=False)
    assert out.status == "ok"
    rows = out.tables["branch"]
    assert len(rows) == 23  # 12 points each way, the start once
    assert sum(r["fold"] for r in rows) == 1 and any(r["stability_change"] for r in rows)
    (fold,) = out.solver["folds"]
    assert abs((90 - math.degrees(fold)) - 66.31) < 0.05  # docs/analysis.md
    assert "branch" in out.figures


def test_the_region_problem_agrees_with_brute_force():
    problem = P.load(ROOT / "problems" / "periodic_stable_region.toml")
    out, _ = solve(problem, small=True, progress=False)
    assert out.status == "ok", out.reason
    assert out.solver["cells"] == 20 and out.solver["brute_force_cells"] == 4
    assert out.solver["brute_force_agree"] == 4
    assert {r["k"] for r in out.tables["summary"]} == {5000.0, 20000.0, 35000.0, 50000.0}


@pytest.mark.parametrize(
    ("name", "old", "new", "key"),
    [
        ("periodic_stable_region.toml", "l0 = 1.0       # [m]", "l0 = 1.0\nb = 10.0", "study.type"),
        (
            "periodic_family.toml",
            'parameter = "touchdown_angle"',
            'parameter = "b"',
            "study.parameter",
        ),
        (
            "periodic_family.toml",
            'parameter = "touchdown_angle"',
            'parameter = "mass"',
            "study.parameter",
        ),
        ("periodic_gait.toml", 'method = "exact"', 'method = "fast"', "study.method"),
        ("periodic_gait.toml", GAIT, FAMILY + '\nparameter = "energy"', "study.parameter"),
        ("periodic_gait.toml", GAIT, FAMILY + "\ntouchdown_angle = 0.3", "study.touchdown_angle"),
        (
            "periodic_gait.toml",
            "apex_speed = 5.0",
            "apex_speed = 5.0\ntouchdown_angle = 0.3",
            "study.touchdown_angle",
        ),
    ],
)
def test_bad_study_settings_are_refused_with_their_key(name, old, new, key):
    text = (ROOT / "problems" / name).read_text()
    assert old in text
    with pytest.raises(ProblemFileError) as err:
        P.loads(text.replace(old, new, 1))
    assert err.value.key_path == key


def test_no_gait_at_the_touchdown_angle_is_a_status_not_a_crash():
    text = (ROOT / "problems" / "periodic_gait.toml").read_text()
    text = text.replace("b = 40.0       # [N s/m]\n", "").replace(
        "apex_speed = 5.0    # [m/s]", "apex_speed = 5.0\ntouchdown_angle = 0.7"
    )
    out, _ = solve(P.loads(text), small=True, progress=False)
    assert out.status == "no_gait" and "no periodic gait" in out.reason
    assert S.StableRegionStudy().energy == pytest.approx(80 * 9.81 + 0.5 * 80 * 25)
