"""The ``slipoc`` command: output files, results.json, exit codes, errors that write nothing."""

from __future__ import annotations

import csv
import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import slipoc
import slipoc.cli
import slipoc.problem
from slipoc.cli import main

ROOT = Path(__file__).resolve().parents[1]
RUNNING = ROOT / "problems" / "running_simulation.toml"
WALKING = ROOT / "problems" / "walking_simulation.toml"
#: A simulation's files: the one study writer's tables and figures, with the dense samples.
FILES = {"results.json", "apex.csv", "inputs.csv", "events.csv", "trajectory.csv"}
FILES |= {"apex.png", "inputs.png", "trajectory.png"}
MANIFEST = ".slipoc-manifest.json"  # written last: what belongs to the run
TOP_KEYS = {
    "schema",
    "slipoc_version",
    "command",
    "problem_file",
    "problem",
    "model",
    "status",
    "reason",
    "units",
    "inputs",
    "stats",
    "study",
    "target",
    "solver",
    "extra",
}


@pytest.fixture(scope="module")
def running_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("running") / "out"
    code = main(["simulate", str(RUNNING), "--out", str(out)])
    return code, out


def test_running_example_writes_its_files(running_out):
    code, out = running_out
    assert code == 0
    assert {p.name for p in out.iterdir()} == FILES | {MANIFEST}
    png = (out / "trajectory.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000


def test_results_json_has_the_documented_schema(running_out):
    _, out = running_out
    doc = json.loads((out / "results.json").read_text())
    assert TOP_KEYS | {"apex", "strides"} == set(doc)
    assert doc["schema"] == "slipoc-results/1"
    assert doc["slipoc_version"] == slipoc.__version__
    assert doc["command"] == "simulate" and doc["status"] == "ok" and doc["reason"] == ""
    assert doc["model"]["zeta0"] == pytest.approx(0.1)
    assert doc["model"]["b"] == pytest.approx(0.2 * math.sqrt(1000.0))
    assert doc["problem"]["simulation"]["touchdown_angle"] == {"neutral_offset": -0.02}
    assert len(doc["apex"]) == 6 and len(doc["strides"]) == 5 and len(doc["inputs"]) == 5
    assert all(set(a) == {"t", "x", "y", "dx", "dy"} for a in doc["apex"])
    for i, s in enumerate(doc["strides"]):
        assert s["index"] == i and s["status"] == "ok"
        assert list(s["events"]) == ["start", "touchdown", "bottom", "liftoff", "apex"]
        # Each stride starts at the apex the previous one ended at (world frame).
        assert s["events"]["start"]["x"] == pytest.approx(doc["apex"][i]["x"], abs=1e-12)
        assert s["events"]["apex"]["t"] == pytest.approx(doc["apex"][i + 1]["t"], abs=1e-12)
        assert s["foot_y"] == doc["problem"]["simulation"]["terrain"][i]
        assert s["events"]["touchdown"]["x"] < s["foot_x"] < s["events"]["liftoff"]["x"] + 0.5


def test_apex_sequence_equals_slip_simulate(running_out):
    _, out = running_out
    doc = json.loads((out / "results.json").read_text())
    leg = slipoc.SLIP(m=1.0, k=1000.0, l0=1.0, b=0.2 * math.sqrt(1000.0))
    theta = leg.neutral_angle(1.3, 3.0) - 0.02
    terrain = [0.0, 0.05, 0.1, 0.05, 0.0]
    run = leg.simulate(
        5, 1.3, 3.0, {"touchdown_angle": theta, "decompression_stiffness": 1300.0}, terrain=terrain
    )
    assert run.ok
    assert len(run.events) == len(doc["apex"])
    for ev, a in zip(run.events, doc["apex"], strict=True):
        for key in ("t", "x", "y", "dx", "dy"):
            assert a[key] == pytest.approx(getattr(ev, key), rel=1e-9, abs=1e-12), key
    assert [u["touchdown_angle"] for u in doc["inputs"]] == pytest.approx([theta] * 5, abs=1e-12)
    assert doc["stats"]["neutral_angle"] == pytest.approx(theta + 0.02, abs=1e-12)


def test_events_and_trajectory_csv(running_out):
    _, out = running_out
    doc = json.loads((out / "results.json").read_text())
    with open(out / "events.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["stride", "event", "t", "x", "y", "dx", "dy", "E"]
    assert len(rows) == sum(len(s["events"]) for s in doc["strides"])
    bottom = [r for r in rows if r["stride"] == "2" and r["event"] == "bottom"][0]
    assert float(bottom["y"]) == doc["strides"][2]["events"]["bottom"]["y"]
    assert float(bottom["E"]) == doc["strides"][2]["events"]["bottom"]["E"]
    with open(out / "trajectory.csv", newline="") as fh:
        traj = list(csv.DictReader(fh))
    assert list(traj[0])[:7] == ["stride", "t", "x", "y", "dx", "dy", "phase"]
    t = [float(r["t"]) for r in traj]
    assert all(b >= a for a, b in zip(t, t[1:], strict=False))  # world time runs on across strides
    assert t[-1] == pytest.approx(doc["apex"][-1]["t"], abs=1e-9)
    assert {r["phase"] for r in traj} == {"flight", "stance"}


def test_summary_table_is_printed(tmp_path, capsys):
    assert main(["simulate", str(RUNNING), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "apex y [m]" in text and "theta_td [rad]" in text and "status: ok" in text
    rows = [line.split() for line in text.splitlines() if line.strip()[:1].isdigit()]
    assert [r[0] for r in rows] == ["0", "1", "2", "3", "4", "5"]  # the initial apex first
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert [float(r[-2]) for r in rows] == pytest.approx([a["y"] for a in doc["apex"]], abs=1e-5)
    assert not (tmp_path / "o" / "trajectory.png").exists()  # --no-plot


def test_walking_example(tmp_path):
    out = tmp_path / "walk"
    assert main(["simulate", str(WALKING), "--out", str(out), "--no-plot"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert TOP_KEYS | {"vlo", "steps"} == set(doc)
    assert len(doc["vlo"]) == 11 and doc["status"] == "ok"
    # Lossless and neutral: every VLO repeats the first.
    for v in doc["vlo"]:
        assert v["y"] == pytest.approx(0.98, abs=1e-8)
        assert v["dx"] == pytest.approx(1.0, abs=1e-8)
    step = doc["steps"][3]
    assert list(step["events"]) == [
        "vlo",
        "touchdown",
        "virtual_bottom",
        "midpoint",
        "liftoff",
        "vlo_next",
    ]
    assert step["x_hind"] == pytest.approx(doc["vlo"][3]["x"], abs=1e-12)
    assert step["x_fore"] == pytest.approx(doc["vlo"][4]["x"], abs=1e-9)
    with open(out / "events.csv", newline="") as fh:
        assert next(csv.reader(fh))[0] == "step"


def test_default_output_folder_is_out_slash_stem(tmp_path, monkeypatch):
    problem = tmp_path / "my_case.toml"
    problem.write_text(
        RUNNING.read_text()
        .replace("n_strides = 5", "n_strides = 1")
        .replace("terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "")
    )
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", str(problem), "--no-plot"]) == 0
    assert (tmp_path / "out" / "my_case" / "results.json").is_file()


def test_output_table_switches_files_off(tmp_path):
    problem = tmp_path / "quiet.toml"
    problem.write_text(
        RUNNING.read_text()
        .replace("figures = true", "figures = false")
        .replace("csv = true", "csv = false")
        .replace('# dir = "out/running_simulation"', f'dir = "{(tmp_path / "here").as_posix()}"')
    )
    assert main(["simulate", str(problem)]) == 0
    assert {p.name for p in (tmp_path / "here").iterdir()} == {"results.json", MANIFEST}


def test_failed_gait_exits_1_and_still_writes(tmp_path):
    problem = tmp_path / "falls.toml"
    problem.write_text(
        RUNNING.read_text().replace("neutral_offset = -0.02", "neutral_offset = 0.08")
    )
    out = tmp_path / "o"
    assert main(["simulate", str(problem), "--out", str(out), "--no-plot"]) == 1
    doc = json.loads((out / "results.json").read_text())
    assert doc["status"] != "ok" and doc["status"] in slipoc.STATUSES
    assert doc["reason"].startswith("stride ")
    last = doc["strides"][-1]
    assert last["status"] == doc["status"] and last["failure_state"] is not None
    assert len(doc["apex"]) == len(doc["strides"])  # the failed stride has no apex


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"slipoc {slipoc.__version__}"


def test_python_dash_m(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "slipoc", "--version"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert r.returncode == 0 and slipoc.__version__ in r.stdout


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2


# -- invalid problem files: exit code 2, key path and line on stderr, nothing written ----------
BAD = [
    # (old, new, key path, text on the expected line)
    ("k = 1000.0", "k = -1.0", "model.k", "k = -1.0"),
    ("zeta0 = 0.1 ", "zeta0 = 2.0 ", "model.zeta0", "zeta0 = 2.0"),
    ("apex_speed = 3.0", "apex_speed = nan", "simulation.apex_speed", "apex_speed = nan"),
    ("n_strides = 5", 'n_strides = "five"', "simulation.n_strides", 'n_strides = "five"'),
    ("g = 9.81", "g = 9.81\ngravity = 9.81", "model.gravity", "gravity = 9.81"),
    (
        "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]",
        "terrain = [0.0, 0.05, 0.1]",
        "simulation.terrain",
        "terrain = [0.0, 0.05, 0.1]",
    ),
    ("csv = true", "csv = yes", "", "csv = yes"),  # TOML syntax error
]


@pytest.mark.parametrize("old,new,key,needle", BAD, ids=[b[1][:20] for b in BAD])
def test_invalid_problem_file_exits_2_and_writes_nothing(tmp_path, capsys, old, new, key, needle):
    text = RUNNING.read_text()
    assert old in text
    text = text.replace(old, new, 1)
    problem = tmp_path / "bad.toml"
    problem.write_text(text)
    out = tmp_path / "never"
    assert main(["simulate", str(problem), "--out", str(out)]) == 2
    err = capsys.readouterr()
    line = next(i for i, s in enumerate(text.splitlines(), 1) if needle in s)
    assert f"{problem}:{line}:" in err.err
    if key:
        assert f"[{key}]" in err.err
    else:
        assert "syntax error" in err.err
    assert err.out == ""
    assert not out.exists()


def test_missing_neutral_angle_writes_nothing(tmp_path, capsys):
    text = RUNNING.read_text().replace(
        "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]", "terrain = [2.0, 0.0, 0.0, 0.0, 0.0]"
    )
    problem = tmp_path / "high_ground.toml"
    problem.write_text(text)
    assert main(["simulate", str(problem), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "[simulation.touchdown_angle]" in err and "neutral" in err
    assert not (tmp_path / "o").exists()


def test_unreadable_file_exits_2(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# -- user errors: one line, a named error, an exit code; never a traceback ---------------------
def test_one_front_end_solve_runs_a_simulation_file_and_simulate_is_its_alias(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["solve", str(RUNNING), "--out", str(a), "--no-plot"]) == 0
    assert main(["simulate", str(RUNNING), "--out", str(b), "--no-plot"]) == 0
    doc_a = json.loads((a / "results.json").read_text())
    doc_b = json.loads((b / "results.json").read_text())
    for doc in (doc_a, doc_b):
        doc["stats"].pop("wall_time_s")
    assert doc_a == doc_b and doc_a["command"] == "simulate"
    assert sorted(p.name for p in a.iterdir()) == sorted(p.name for p in b.iterdir())
    # A study file through the alias runs the study (one front end).
    deadbeat = ROOT / "problems" / "running_deadbeat.toml"
    out = tmp_path / "d"
    assert (
        main(["simulate", str(deadbeat), "--small", "--quiet", "--no-plot", "--out", str(out)]) == 0
    )
    assert json.loads((out / "results.json").read_text())["command"] == "solve"
    from slipoc.studies.simulation import simulate

    with pytest.raises(slipoc.ProblemFileError, match=r"\[simulation\]"):
        simulate(slipoc.problem.load(deadbeat))


def test_main_turns_every_slipoc_error_into_one_line(monkeypatch, capsys):
    def fails(args):
        raise slipoc.errors.OutputFolderError("x", "first line\n  second line")

    monkeypatch.setattr(slipoc.cli, "_cmd_solve", fails)
    assert main(["simulate", str(RUNNING)]) == 2
    assert capsys.readouterr().err == "slipoc: error: first line second line\n"


def test_ctrl_c_during_simulate_is_one_line_and_exit_130(tmp_path, monkeypatch, capsys):
    def interrupted(problem):
        raise KeyboardInterrupt

    monkeypatch.setattr("slipoc.studies.simulation.simulate", interrupted)
    out = tmp_path / "o"
    assert main(["simulate", str(RUNNING), "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip()
    assert err == f"slipoc: interrupted; nothing was written to {out}"
    assert not out.exists()


FIG3_TINY = {
    "apex_speed": "{ low = 3.0, high = 3.0, n = 1 }",
    "target_speed": "{ low = 3.5, high = 3.5, n = 1 }",
    "apex_height": "{ low = 1.6, high = 1.6, n = 1 }",
    "target_height": "{ low = 1.7, high = 1.7, n = 1 }",
    "k": "{ low = 1500.0, high = 1500.0, n = 1 }",
    "zeta0": "{ low = 0.0, high = 0.3, n = 1000 }",
}


def test_ctrl_c_during_a_parallel_study_sweep_says_how_to_resume(tmp_path):
    text = (ROOT / "problems" / "ankarali2010_fig3.toml").read_text()
    for axis, new in FIG3_TINY.items():
        start = text.index(f"\n{axis} = {{") + 1
        text = text[:start] + f"{axis} = {new}" + text[text.index("}", start) + 1 :]
    f = tmp_path / "tiny.toml"
    f.write_text(text.replace("[study]", "[study]\nworkers = 2", 1))  # 2,000 runs, 32 chunks
    p = subprocess.Popen(
        [sys.executable, "-m", "slipoc", "solve", str(f), "--out", "o", "--no-plot"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seen = []
        # A chunk is committed; the sweep has 30 more to go, so it cannot finish before the
        # signal arrives even when this reader lags far behind (a loaded machine).
        while not re.search(r" [1-9][0-9]*/2000 runs", seen[-1] if seen else ""):
            seen.append(p.stderr.readline())
            assert seen[-1], "".join(seen)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    lines = [line for line in err.splitlines() if line.startswith("slipoc:")]
    assert len(lines) == 1 and lines[0].startswith("slipoc: interrupted;"), err
    assert lines[0].endswith("run the same command again to resume")
    assert not (tmp_path / "o" / "results.json").exists()
    assert list((tmp_path / "o" / ".slipoc-partial").rglob("chunk_*.parquet"))  # one chunk at least
