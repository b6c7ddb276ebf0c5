"""``[study] type = "gait_ocp"``: the composable gait OCP from a problem file, end to end.

Each ``problems/gait_*.toml`` runs through ``slipoc solve --small`` as a user runs it;
what it promises is checked on its replay on the exact model (results.json), not on
the plan. Bad catalog tables are ProblemFileErrors with the key path and line, and
write nothing.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from slipoc import ProblemFileError
from slipoc import problem as P
from slipoc.cli import main

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def solve(tmp_path, stem: str) -> dict:
    out = tmp_path / stem
    code = main(["solve", str(PROBLEMS / f"{stem}.toml"), "--small", "--out", str(out),
                 "--no-plot", "--quiet"])  # fmt: skip
    doc = json.loads((out / "results.json").read_text())
    assert code == 0, doc["reason"]
    assert doc["study"] == "gait_ocp" and doc["status"] == "ok"
    assert doc["extra"]["replay_status"] == "ok"
    assert doc["extra"]["max_replay_deviation"] < 1e-6  # the plan is what the exact model does
    assert (out / "footholds.csv").exists()
    return doc


def test_stepping_stones_every_replayed_foot_is_on_a_stone(tmp_path):
    doc = solve(tmp_path, "gait_stepping_stones")
    stones = doc["problem"]["study"]["terrain"]["segments"]
    margin = doc["problem"]["study"]["stone_margin"]
    feet = doc["extra"]["footholds"]
    for f in feet:
        lo, hi, h = stones[f["stone"]]
        assert lo + margin - 1e-6 <= f["replayed_x"] <= hi - margin + 1e-6
        assert f["planned_ground"] == pytest.approx(h, abs=1e-9)
    # the touchdown the exact model found is on that stone's height
    for s, f in zip(doc["strides"], feet, strict=True):
        assert s["foot_y"] == pytest.approx(stones[f["stone"]][2], abs=1e-9)


def test_obstacle_is_cleared_by_the_replayed_flight(tmp_path):
    doc = solve(tmp_path, "gait_obstacle")
    box = doc["problem"]["study"]["constraint"][0]
    g = doc["model"]["g"]
    lo = doc["strides"][box["after"]]["events"]["liftoff"]  # the replay's, world frame
    land = doc["strides"][box["after"] + 1]["events"]["touchdown"]
    assert lo["x"] < box["x"][0] and box["x"][1] < land["x"]  # the box is under this flight
    for x in box["x"]:  # the exact ballistic arc is concave: above both edges, above the box
        tau = (x - lo["x"]) / lo["dx"]
        assert lo["y"] + lo["dy"] * tau - 0.5 * g * tau**2 >= box["top"] + box["margin"] - 1e-6


def test_periodic_search_returns_to_its_start_on_the_exact_model(tmp_path):
    doc = solve(tmp_path, "gait_periodic")
    a, b = doc["extra"]["replay_apex"]
    assert (b["y"], b["dx"]) == pytest.approx((a["y"], a["dx"]), abs=1e-8)
    assert 2.9 - 1e-9 <= a["dx"] <= 3.1 + 1e-9
    import slipoc

    m = doc["model"]
    leg = slipoc.SLIP(m=m["m"], k=m["k"], l0=m["l0"], b=m["b"], g=m["g"])
    ref = leg.periodic_gait(a["y"], a["dx"], "exact")  # Newton on the exact model
    u = doc["inputs"][0]
    assert u["touchdown_angle"] == pytest.approx(ref.inputs["touchdown_angle"], abs=1e-6)


def test_walking_foothold_lands_the_replayed_fore_foot_in_its_interval(tmp_path):
    doc = solve(tmp_path, "gait_walking_foothold")
    c = doc["problem"]["study"]["constraint"][0]
    foot = doc["extra"]["footholds"][c["stride"]]
    assert c["interval"][0] - 1e-6 <= foot["replayed_x"] <= c["interval"][1] + 1e-6
    assert len(doc["vlo"]) == 3


STONES = (PROBLEMS / "gait_stepping_stones.toml").read_text()
BAD = [
    (
        'type = "apex_tracking"',
        'type = "apex_trackin"',
        "study.cost[0].type",
        'type = "apex_trackin"',
        "unknown type",
    ),
    ("force = 300.0", "force = -1.0", "study.constraint[0].force", "force = -1.0", "out of range"),
    (
        'type = "input_effort"',
        'type = "input_effort"\nstrides = [0, 9]',
        "study.cost[1].strides[1]",
        "strides = [0, 9]",
        "out of range",
    ),
    (
        'transcription = "exact"',
        'transcription = "damped"',
        "study.constraint[0].strides",
        "[[study.constraint]]",
        "not available",
    ),  # the leg force of a map stride
    (
        "force = 300.0",
        "force = 300.0\nlimit = 2",
        "study.constraint[0].limit",
        "limit = 2",
        "unknown key",
    ),
    (
        '\nstones = "auto"',
        "\nstones = [0, 0, 7, 1]",
        "study.stones",
        "stones = [0, 0, 7, 1]",
        "stone index",
    ),
]


@pytest.mark.parametrize("old,new,key,needle,words", BAD, ids=[b[2] for b in BAD])
def test_bad_catalog_tables_name_key_and_line_and_write_nothing(
    tmp_path, capsys, old, new, key, needle, words
):
    assert old in STONES
    text = STONES.replace(old, new, 1)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if needle in s)
    (tmp_path / "bad.toml").write_text(text)
    # the user's path: exit 2, one message with file, line and key path, nothing written
    assert main(["solve", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"bad.toml:{line}: [{key}]" in err and words in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ProblemFileError) as e:  # the same error from Python
        P.loads(text, file="bad.toml")
    assert (e.value.key_path, e.value.line) == (key, line)


def test_a_terrain_under_the_walkers_map_steps_is_refused_at_load():
    text = (
        (PROBLEMS / "gait_walking_foothold.toml")
        .read_text()
        .replace("start = {", 'terrain = { type = "flat", height = 0.1 }\nstart = {', 1)
        .replace("strides = 2", 'strides = ["exact", "um"]')  # a map walks on flat ground at 0
    )
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    assert e.value.key_path.startswith("study.terrain")
    assert e.value.line == next(i for i, s in enumerate(text.splitlines(), 1) if "terrain" in s)
