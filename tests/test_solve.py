"""``slipoc solve``: the [study] schema, errors that write nothing, results.json, any study type."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from slipoc import ProblemFileError, studies
from slipoc import problem as P
from slipoc.cli import main
from slipoc.options import Number, Schema, Table, documented, param
from slipoc.results import EventState

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
DEADBEAT = (PROBLEMS / "running_deadbeat.toml").read_text()
TOP_KEYS = {
    "schema",
    "slipoc_version",
    "command",
    "problem_file",
    "problem",
    "model",
    "study",
    "status",
    "reason",
    "units",
    "inputs",
    "target",
    "solver",
    "stats",
    "extra",
}


def line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def edit(old, new, text=DEADBEAT):
    assert old in text, old
    return text.replace(old, new, 1)


@pytest.fixture(scope="module")
def deadbeat_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("db") / "out"
    code = main(["solve", str(PROBLEMS / "running_deadbeat.toml"), "--out", str(out), "--quiet"])
    return code, out


def test_deadbeat_problem_writes_results(deadbeat_out):
    code, out = deadbeat_out
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {
        "results.json",
        "apex.csv",
        "inputs.csv",
        "events.csv",
        "controller.csv",
        "trajectory.png",
        "apex.png",
        "inputs.png",
    } <= names
    doc = json.loads((out / "results.json").read_text())
    assert TOP_KEYS | {"apex", "strides"} == set(doc)
    assert doc["command"] == "solve" and doc["study"] == "deadbeat" and doc["status"] == "ok"
    assert doc["schema"] == "slipoc-results/1"
    assert len(doc["apex"]) == 11 and len(doc["inputs"]) == 10 and len(doc["target"]) == 10
    assert all(set(a) == {"t", "x", "y", "dx", "dy"} for a in doc["apex"])
    assert set(doc["target"][0]) == {"y", "dx"}
    assert doc["problem"]["study"]["type"] == "deadbeat"
    assert doc["problem"]["study"]["bounds"]["stiffness"] == [750.0, 7500.0]
    # The per-stride details chain: stride i starts where apex i is (world frame).
    for i, s in enumerate(doc["strides"]):
        assert s["events"]["start"]["x"] == pytest.approx(doc["apex"][i]["x"], abs=1e-9)
        assert s["events"]["apex"]["y"] == pytest.approx(doc["apex"][i + 1]["y"], abs=1e-12)
    # The controller converged on its map; the exact plant settles near the target.
    assert doc["apex"][-1]["y"] == pytest.approx(1.7, abs=0.01)
    assert doc["apex"][-1]["dx"] == pytest.approx(3.5, abs=0.02)
    assert doc["solver"]["step_time_median_s"] > 0


STUDY_ERRORS = [
    (
        "n_strides = 10",
        "n_strides = 10\nstiffnes = 3",
        "study.stiffnes",
        "stiffnes = 3",
        "unknown key",
    ),
    ("n_strides = 10", "n_strides = 0", "study.n_strides", "n_strides = 0", "out of range"),
    ('map = "damped"', 'map = "spline"', "study.map", 'map = "spline"', '"geyer"'),
    ('type = "deadbeat"', 'type = "deadbeet"', "study.type", "deadbeet", "unknown study type"),
    (
        "stiffness = [750.0, 7500.0]",
        'stiffness = [750.0, "x"]',
        "study.bounds.stiffness[1]",
        'stiffness = [750.0, "x"]',
        "wrong type",
    ),
    (
        "stiffness = [750.0, 7500.0]",
        "stiffness = [7500.0, 750.0]",
        "study.bounds.stiffness",
        "stiffness = [7500.0",
        "lower < upper",
    ),
    (
        "apex_speed = 3.5 }",
        "apex_speed = [3.5, 3.6] }",
        "study.target.apex_speed",
        "apex_speed = [3.5",
        "one per stride",
    ),
    ("[study.bounds]", "[study.bound]", "study.bound", "[study.bound]", "unknown key"),
    ("zeta0 = 0.1", "zeta0 = 0.1\nw_max = 3.0", "model.w_max", "w_max", "actuated"),
]


@pytest.mark.parametrize("old,new,key,needle,words", STUDY_ERRORS, ids=[e[2] for e in STUDY_ERRORS])
def test_study_errors_name_key_path_and_line_and_write_nothing(
    tmp_path, capsys, old, new, key, needle, words
):
    text = edit(old, new)
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    assert e.value.key_path == key
    assert e.value.line == line_of(text, needle)
    assert words in str(e.value)
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out)]) == 2
    assert not out.exists()
    assert f"bad.toml:{e.value.line}: [{key}]" in capsys.readouterr().err


def test_solve_runs_a_simulation_file(tmp_path):
    out = tmp_path / "o"
    assert main(["solve", str(PROBLEMS / "running_simulation.toml"), "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["command"] == "simulate" and doc["status"] == "ok" and len(doc["apex"]) == 6
    assert (out / "trajectory.png").stat().st_size > 0


def test_actuated_model_schema():
    base = (
        '[model]\ntype = "actuated"\nm = 80.0\nk = 11000.0\nl0 = 1.0\nw_max = 6.0\n'
        'takeoff = "axial_force"\n'
    )
    with pytest.raises(ProblemFileError) as e:  # actuated studies live in [study]
        P.loads(base + "[simulation]\napex_height = 1.0\n")
    assert e.value.key_path == "simulation" and "[study]" in str(e.value)
    with pytest.raises(ProblemFileError) as e:
        P.loads(base.replace("w_max = 6.0", "b = 1.0"))
    assert e.value.key_path == "model.b"
    with pytest.raises(ProblemFileError) as e:  # a running study refuses the actuated model
        P.loads(base + DEADBEAT[DEADBEAT.index("[study]") :])
    assert e.value.key_path == "study.type" and "slip" in str(e.value)
    spec = P.ModelSpec(type="actuated", m=80.0, k=11000.0, l0=1.0, w_max=6.0, takeoff="axial_force")
    leg = spec.build()
    assert (leg.w_max, leg.takeoff) == (6.0, "axial_force")
    assert spec.describe()["takeoff"] == "axial_force"


@pytest.mark.parametrize("path", sorted(PROBLEMS.glob("*.toml")), ids=lambda p: p.name)
def test_every_problem_file_loads_and_round_trips(path):
    p = P.load(path)
    again = P.loads(p.to_toml())
    assert again == p
    assert again.to_toml() == p.to_toml()


# -- a study type this front end does not know ----------------------------------------------
@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class _Inner(Schema):
    """A nested table."""

    gain: float = param("A gain.", Number(0.0), 2.0)


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class _EchoOptions(Schema):
    """Options of a test study."""

    n: int = param("Events.", Number(1, 10, integer=True))
    inner: _Inner = param("Nested.", Table(_Inner), _Inner())


def _echo(ctx):
    g = ctx.options.inner.gain
    ev = [EventState(float(i), g * i, 1.0, 2.0, 0.0) for i in range(ctx.options.n + 1)]
    return studies.StudyOutput(
        "ok",
        "",
        "vlo",
        ev,
        [{"u": g * i} for i in range(ctx.options.n)],
        None,
        [],
        {"iterations": 3},
        {"echo": [{"a": 1}]},
        {},
        {"small": ctx.small},
    )


@pytest.fixture
def echo_study():
    studies.register(studies.StudyType("test_echo", ("bslip",), _EchoOptions, _echo, "echo"))
    yield
    studies._REGISTRY.pop("test_echo", None)


def test_a_study_registered_elsewhere_runs_through_solve(echo_study, tmp_path, monkeypatch):
    f = tmp_path / "echo.toml"
    text = (
        '[model]\ntype = "bslip"\nm = 80.0\nk = 16500.0\nl0 = 1.0\n\n[study]\n'
        'type = "test_echo"\nn = 3\n\n[study.inner]\ngain = 0.5\n'
    )
    f.write_text(text)
    monkeypatch.setenv("SLIPOC_SMALL", "1")
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert doc["study"] == "test_echo" and len(doc["vlo"]) == 4 and "steps" in doc
    assert doc["vlo"][2]["x"] == 1.0 and doc["inputs"][1] == {"u": 0.5}
    assert doc["extra"] == {"small": True} and doc["solver"] == {"iterations": 3}
    assert (tmp_path / "o" / "echo.csv").exists() and (tmp_path / "o" / "vlo.csv").exists()
    with pytest.raises(ProblemFileError) as e:
        P.loads(text.replace("gain = 0.5", "gain = -1"))
    assert e.value.key_path == "study.inner.gain" and e.value.line == 12
    assert P.loads(P.loads(text).to_toml()) == P.loads(text)


def test_failed_study_exits_1_and_still_writes(tmp_path):
    f = tmp_path / "hard.toml"
    f.write_text(
        (PROBLEMS / "running_ocp_speed_change.toml")
        .read_text()
        .replace('terminal = "soft"', 'terminal = "hard"\nmax_iter = 60')
        .replace("stiffness = [750.0, 7500.0]", "stiffness = [1400.0, 1600.0]")
    )
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--no-plot", "--quiet"]) == 1
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert doc["status"] != "ok" and "IPOPT" in doc["reason"]
    assert doc["solver"]["success"] is False


def test_docs_hold_the_generated_references_of_every_study():
    """Each generated region of docs/problem-files.md sits between its own BEGIN and END
    markers and equals the text generated from the classes (every registered study)."""
    doc = (ROOT / "docs" / "problem-files.md").read_text(encoding="utf-8")
    assert P.update_docs(doc) == doc, (
        'docs/problem-files.md is out of date: run python -c "import slipoc.problem as p, '
        "pathlib; f = pathlib.Path('docs/problem-files.md'); "
        'f.write_text(p.update_docs(f.read_text()))"'
    )
    from slipoc import studies

    for name, st in studies.load_all().items():
        if st.table == "study":
            assert f'### [study] type = "{name}"' in doc, name
        else:  # the simulation types: their [simulation] table, by model.type
            assert f'### [simulation] with model.type = "{st.models[0]}"' in doc, name
    for key in ("study", "target", "solver", "extra"):
        assert f"`{key}`" in doc


def test_a_lost_docs_marker_is_an_error():
    doc = (ROOT / "docs" / "problem-files.md").read_text(encoding="utf-8")
    for marker in ("<!-- END study_reference() -->", "<!-- END schema_reference() -->"):
        with pytest.raises(ValueError, match="marker"):
            P.update_docs(doc.replace(marker, ""))


def _tiny_fig3(tmp_path, zeta_n=2):
    text = (PROBLEMS / "ankarali2010_fig3.toml").read_text()
    for axis, new in (
        ("apex_speed", "{ low = 3.0, high = 3.0, n = 1 }"),
        ("target_speed", "{ low = 3.5, high = 3.5, n = 1 }"),
        ("apex_height", "{ low = 1.6, high = 1.6, n = 1 }"),
        ("target_height", "{ low = 1.7, high = 1.7, n = 1 }"),
        ("k", "{ low = 1500.0, high = 1500.0, n = 1 }"),
        ("zeta0", f"{{ low = 0.0, high = 0.3, n = {zeta_n} }}"),
    ):
        start = text.index(f"\n{axis} = {{") + 1
        end = text.index("}", start) + 1
        text = text[:start] + f"{axis} = {new}" + text[end:]
    f = tmp_path / "tiny.toml"
    f.write_text(text.replace("[study]", "[study]\nworkers = 1", 1))
    return f


def test_fig3_study_on_a_tiny_grid(tmp_path):
    f = _tiny_fig3(tmp_path)
    out = tmp_path / "o"
    assert main(["solve", str(f), "--out", str(out), "--no-plot", "--quiet"]) == 0
    doc = json.loads((out / "results.json").read_text())
    rows = {(r["map"], r["zeta0"]): r for r in doc["extra"]["summary"]}
    assert set(rows) == {("geyer", 0.0), ("geyer", 0.3), ("damped", 0.0), ("damped", 0.3)}
    assert all(r["n_ok"] == r["n_runs"] == 1 for r in rows.values())
    # Ankarali 2010 Fig. 3: under damping the Geyer-based controller misses by far more.
    assert rows["geyer", 0.3]["mean_err_height"] > 20 * rows["damped", 0.3]["mean_err_height"]
    # The checkpoints served their purpose: a completed run leaves only its files.
    assert not (out / ".slipoc-partial").exists()
    manifest = json.loads((out / ".slipoc-manifest.json").read_text())
    assert set(manifest["files"]) == {p.name for p in out.iterdir()} - {".slipoc-manifest.json"}


def test_interrupted_fig3_study_resumes_from_its_checkpoints(tmp_path, monkeypatch, capsys):
    import slipoc.studies.running as R

    f = _tiny_fig3(tmp_path, zeta_n=33)  # 66 runs: chunks of 64 and 2
    out = tmp_path / "o"
    original = R.damping_row
    calls = {"n": 0, "limit": 66}  # the warm-up call, chunk 0, then Ctrl-C in chunk 1

    def row(case):
        calls["n"] += 1
        if calls["n"] > calls["limit"]:
            raise KeyboardInterrupt
        return original(case)

    row.__qualname__, row.__module__ = original.__qualname__, original.__module__
    monkeypatch.setattr(R, "damping_row", row)
    assert main(["solve", str(f), "--out", str(out), "--no-plot", "--quiet"]) == 130
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "run the same command again to resume" in err
    assert "Traceback" not in err
    assert not (out / "results.json").exists()
    sweep_dir = out / ".slipoc-partial" / "checkpoints" / "sweep"
    assert sorted(p.name for p in sweep_dir.glob("chunk_*.parquet")) == ["chunk_000000.parquet"]
    calls.update(n=0, limit=10**9)
    assert main(["solve", str(f), "--out", str(out), "--no-plot", "--quiet"]) == 0
    assert calls["n"] == 2 + 1  # only chunk 1 (and the warm-up call) ran again
    doc = json.loads((out / "results.json").read_text())
    assert sum(r["n_runs"] for r in doc["extra"]["summary"]) == 66
    assert not (out / ".slipoc-partial").exists()


# -- the terminal summary and the status tell the truth about the exact replay ---------------
def _replaying(ctx):
    """A study that 'plans' on target and whose exact replay is as the options say."""
    n, mode = ctx.options.n, ctx.options.inner.gain
    ev = [EventState(float(i), float(i), 1.5, 3.0, 0.0) for i in range(n + 1)]
    replay = [
        {"t": float(i), "x": float(i), "y": 1.5 - 0.1 * i, "dx": 3.0 + 0.2 * i, "dy": 0.0}
        for i in range(n + 1)
    ]
    extra = {"replay_status": "ok", "replay_reason": "", "replay_apex": replay}
    if mode == 1.0:  # the replay fell in its last stride
        extra.update(replay_status="fell", replay_reason=f"stride {n - 1}: fell")
        replay.pop()
    elif mode == 2.0:  # the replay "completed" with NaN
        replay[-1]["y"] = float("nan")
    return studies.StudyOutput(
        "ok",
        "",
        "apex",
        ev,
        [{"u": 0.1}] * n,
        [{"y": 1.5, "dx": 3.0}] * n,
        [],
        {"dynamics": "damped"},
        {},
        {},
        extra,
    )


@pytest.fixture
def replay_study():
    studies.register(studies.StudyType("test_replay", ("slip",), _EchoOptions, _replaying, "r"))
    yield
    studies._REGISTRY.pop("test_replay", None)


@pytest.mark.parametrize(
    "mode,code,status", [(0.0, 0, "ok"), (1.0, 1, "fell"), (2.0, 1, "non_finite")]
)
def test_the_summary_shows_planned_and_replayed_and_never_a_false_ok(
    replay_study, tmp_path, capsys, mode, code, status
):
    f = tmp_path / "r.toml"
    f.write_text(
        '[model]\ntype = "slip"\nm = 1.0\nk = 1000.0\nl0 = 1.0\n\n[study]\n'
        f'type = "test_replay"\nn = 3\n\n[study.inner]\ngain = {mode}\n'
    )
    out = tmp_path / "o"
    assert main(["solve", str(f), "--out", str(out), "--no-plot"]) == code
    text = capsys.readouterr().out
    assert "planned y [m]" in text and "replayed y [m]" in text
    assert "replayed: its inputs run on the exact model" in text
    status_line = next(line for line in text.splitlines() if line.startswith("status: "))
    assert status_line.startswith(f"status: {status}")
    if mode == 0.0:
        assert (
            "max |replayed - planned|: 0.3 m in height (apex 3), 0.6 m/s in speed (apex 3)" in text
        )
    else:
        assert "exact model" in status_line
    doc = json.loads((out / "results.json").read_text())
    assert doc["status"] == status


def test_the_main_job_prints_the_replay_on_the_exact_model(tmp_path, capsys):
    f = PROBLEMS / "running_ocp_speed_change.toml"
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--no-plot", "--quiet"]) == 0
    text = capsys.readouterr().out
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    rows = [line.split() for line in text.splitlines() if line.strip()[:2] == "10"]
    assert len(rows) == 1
    replayed = doc["extra"]["replay_apex"][10]
    # The last row: planned apex on target, then the exact replay's apex, as printed.
    assert float(rows[0][-4]) == pytest.approx(replayed["y"], abs=1e-5)
    assert float(rows[0][-3]) == pytest.approx(replayed["dx"], abs=1e-5)
    assert "replayed on the exact model: ok; max |replayed - planned|" in text
