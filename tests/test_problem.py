"""Problem files: schema, validation messages with key paths and lines, round trip, docs."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipoc import ProblemFileError
from slipoc import problem as P

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

RUNNING = """\
# a running problem
[model]
type = "slip"
m = 1.0
k = 1000.0        # N/m
l0 = 1.0
zeta0 = 0.1

[simulation]
apex_height = 1.3
apex_speed = 3.0
n_strides = 3
touchdown_angle = { neutral_offset = 0.02 }
terrain = [
    0.0,
    0.05,   # a step up
    0.1,
]

[output]
csv = true
"""


def line_of(text: str, needle: str) -> int:
    """1-based line of the first line containing ``needle`` (the test's own oracle)."""
    for i, line in enumerate(text.splitlines(), 1):
        if needle in line:
            return i
    raise AssertionError(f"{needle!r} not in the text")


def edit(old: str, new: str, text: str = RUNNING) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# -- loading and the dataclasses ---------------------------------------------------------------
def test_running_text_loads_with_defaults():
    p = P.loads(RUNNING)
    assert p.running and p.model.k == 1000.0 and p.model.b is None
    assert p.model.damping == pytest.approx(0.1 * 2 * math.sqrt(1000.0))
    assert p.model.g == 9.81
    assert p.simulation.touchdown_angle == P.NeutralOffset(neutral_offset=0.02)
    assert p.simulation.terrain == (0.0, 0.05, 0.1)
    assert p.simulation.dense is True and p.simulation.dense_dt == 0.001
    assert p.output == P.OutputSpec()


def test_integers_are_accepted_for_real_numbers_and_stored_as_floats():
    p = P.loads(edit("k = 1000.0", "k = 1000"))
    assert p.model.k == 1000.0 and isinstance(p.model.k, float)


@pytest.mark.parametrize("name", ["running_simulation.toml", "walking_simulation.toml"])
def test_example_problems_load_and_round_trip(name):
    p = P.load(PROBLEMS / name)
    assert p.file == str(PROBLEMS / name)
    again = P.loads(p.to_toml())
    assert again == p
    assert again.to_toml() == p.to_toml()


def test_walking_example_is_the_seed001_case():
    p = P.load(PROBLEMS / "walking_simulation.toml")
    assert not p.running
    assert (p.model.m, p.model.k, p.model.l0, p.model.damping) == (80.0, 16500.0, 1.0, 0.0)
    sim = p.simulation
    assert (sim.vlo_height, sim.vlo_speed, sim.n_steps, sim.touchdown_angle) == (
        0.98,
        1.0,
        10,
        "neutral",
    )


def test_dataclasses_validate_python_construction_too():
    with pytest.raises(ProblemFileError) as e:
        P.ModelSpec(type="slip", m=1.0, k=-5.0, l0=1.0)
    assert e.value.key_path == "k"
    with pytest.raises(ProblemFileError):
        P.OutputSpec(figures="yes")
    m = P.ModelSpec(type="bslip", m=80, k=16500, l0=1)
    sim = P.WalkingSimulation(
        vlo_height=0.98, vlo_speed=1.0, n_steps=2, touchdown_angle=[0.26, 0.27]
    )
    p = P.Problem(model=m, simulation=sim)
    assert sim.touchdown_angle == (0.26, 0.27)
    assert P.loads(p.to_toml()) == p


def test_simulation_table_follows_the_model_type():
    p = P.loads(RUNNING)
    with pytest.raises(ProblemFileError):  # walking keys under a running model
        P.Problem(model=dataclasses.replace(p.model, type="bslip"), simulation=p.simulation)


# -- errors: key path and line ------------------------------------------------------------------
ERRORS = [
    # (old, new, key path, needle for the expected line, words in the message)
    ("k = 1000.0        # N/m", "k = -1", "model.k", "k = -1", "out of range"),
    ("k = 1000.0        # N/m", "k = nan", "model.k", "k = nan", "finite"),
    ("k = 1000.0        # N/m", "k = inf", "model.k", "k = inf", "finite"),
    ("k = 1000.0        # N/m", 'k = "stiff"', "model.k", 'k = "stiff"', "wrong type"),
    ("zeta0 = 0.1", "zeta0 = 2", "model.zeta0", "zeta0 = 2", "out of range"),
    ("zeta0 = 0.1", "zeta0 = 0.1\nb = 1.0", "model.zeta0", "zeta0 = 0.1", "not both"),
    ("zeta0 = 0.1", "b = 100.0", "model.b", "b = 100.0", "underdamped"),
    ("l0 = 1.0", "l0 = 1.0\nstiffnes = 3", "model.stiffnes", "stiffnes", "unknown key"),
    ('type = "slip"', 'type = "hopper"', "model.type", 'type = "hopper"', '"slip" or "bslip"'),
    ("m = 1.0\n", "", "model.m", "[model]", "missing"),
    ("n_strides = 3", "n_strides = 3.0", "simulation.n_strides", "n_strides", "integer"),
    ("n_strides = 3", "n_strides = 0", "simulation.n_strides", "n_strides", "out of range"),
    ("n_strides = 3", "n_strides = 4", "simulation.terrain", "terrain = [", "exactly"),
    ("    0.05,   # a step up", '    "high",', "simulation.terrain[1]", '"high"', "wrong type"),
    ("    0.1,", "    nan,", "simulation.terrain[2]", "nan,", "finite"),
    (
        "{ neutral_offset = 0.02 }",
        "{ neutral_offset = 0.02, scale = 2 }",
        "simulation.touchdown_angle.scale",
        "scale = 2",
        "unknown key",
    ),
    (
        "{ neutral_offset = 0.02 }",
        "{ neutral_offset = 3.0 }",
        "simulation.touchdown_angle.neutral_offset",
        "neutral_offset = 3.0",
        "out of range",
    ),
    (
        "{ neutral_offset = 0.02 }",
        '"neutrall"',
        "simulation.touchdown_angle",
        "neutrall",
        '"neutral"',
    ),
    (
        "{ neutral_offset = 0.02 }",
        "true",
        "simulation.touchdown_angle",
        "touchdown_angle",
        "wrong type",
    ),
    (
        "{ neutral_offset = 0.02 }",
        "[0.1, 0.2,\n  2.0]",
        "simulation.touchdown_angle[2]",
        "2.0]",
        "out of range",
    ),
    (
        "apex_speed = 3.0",
        "apex_speed = 3.0\nvlo_height = 0.9",
        "simulation.vlo_height",
        "vlo_height",
        "other model",
    ),
    (
        "apex_speed = 3.0",
        "apex_speed = 3.0\nliftoff_length = 1.2",
        "simulation.liftoff_length",
        "liftoff_length",
        "out of range",
    ),
    ("csv = true", "csv = 1", "output.csv", "csv = 1", "boolean"),
    ("[output]", "[outputs]", "outputs", "[outputs]", "unknown key"),
    ("[output]", "[model.extra]\nx = 1\n[output]", "model.extra", "[model.extra]", "unknown key"),
    # An unknown table that appears only in a dotted header (found by the file fuzzer): the
    # error has the header's line, not none.
    ("[output]", "[outputs.more]\nx = 1\n[output]", "outputs", "[outputs.more]", "unknown key"),
]


@pytest.mark.parametrize(
    "old,new,key,needle,words", ERRORS, ids=[e[2] + ":" + e[1][:18] for e in ERRORS]
)
def test_error_names_key_path_and_line(old, new, key, needle, words):
    text = edit(old, new)
    with pytest.raises(ProblemFileError) as e:
        P.loads(text, file="bad.toml")
    err = e.value
    assert err.key_path == key
    assert err.line == line_of(text, needle)
    assert words in str(err)
    assert str(err).startswith(f"bad.toml:{err.line}: [{key}]")


def test_error_is_a_value_error():
    with pytest.raises(ValueError):
        P.loads(edit("k = 1000.0        # N/m", "k = -1"))


def test_missing_table_has_no_line():
    text = RUNNING[: RUNNING.index("[simulation]")]
    with pytest.raises(ProblemFileError) as e:
        P.loads(text)
    assert e.value.key_path == "simulation" and e.value.line is None


@pytest.mark.parametrize(
    "old,new",
    [
        ("apex_speed = 3.0", "apex_speed = = 3.0"),
        ("l0 = 1.0", "l0 = 1.0\nl0 = 2.0"),
        ("    0.1,", "    0.1,,"),
    ],
)
def test_syntax_error_gives_the_parser_line(old, new):
    text = edit(old, new)
    with pytest.raises(ProblemFileError) as e:
        P.loads(text)
    assert "syntax" in str(e.value)
    assert e.value.line == line_of(text, new.splitlines()[-1])


def test_missing_neutral_angle_is_reported_at_the_key():
    # The first touchdown is 1.5 m up: the apex is below the ground there.
    text = edit("n_strides = 3", "n_strides = 1").replace(
        "terrain = [\n    0.0,\n    0.05,   # a step up\n    0.1,\n]", "terrain = [1.5]"
    )
    p = P.loads(text, file="f.toml")
    with pytest.raises(ProblemFileError) as e:
        p.touchdown_angles()
    assert e.value.key_path == "simulation.touchdown_angle"
    assert e.value.line == line_of(text, "touchdown_angle")


def test_neutral_plus_offset_out_of_range():
    p = P.loads(edit("{ neutral_offset = 0.02 }", "{ neutral_offset = 1.5 }"))
    with pytest.raises(ProblemFileError) as e:
        p.touchdown_angles()
    assert e.value.key_path == "simulation.touchdown_angle.neutral_offset"


def test_touchdown_angle_forms():
    base = edit("n_strides = 3", "n_strides = 2").replace(
        "terrain = [\n    0.0,\n    0.05,   # a step up\n    0.1,\n]\n", ""
    )
    neutral = P.loads(edit("{ neutral_offset = 0.02 }", '"neutral"', base)).touchdown_angles()
    assert neutral[1] is not None and neutral[0] == (neutral[1],) * 2
    offset = P.loads(base).touchdown_angles()
    assert offset[0][0] == pytest.approx(neutral[1] + 0.02, abs=1e-12)
    assert P.loads(edit("{ neutral_offset = 0.02 }", "0.2", base)).touchdown_angles() == (
        (0.2, 0.2),
        None,
    )
    assert P.loads(edit("{ neutral_offset = 0.02 }", "[0.2, 0.25]", base)).touchdown_angles() == (
        (0.2, 0.25),
        None,
    )


# -- the line scanner ---------------------------------------------------------------------------
def test_key_lines_handle_toml_structure():
    text = '''\
title = "a # not a comment = [x]"   # comment with = and [brackets]
"quoted key" = 1
[a]
s = """multi
line [ { "
"""
b.c = 2
'lit' = 'x'
arr = [ [1, 2],
  { p = 1, q = [3,
  4] },   # trailing comment
  "s,]" ]
[[t]]
u = 1
[[t]]
u = 2
[a.deep]
v = {w = {z = 9}}
'''
    import tomllib

    tomllib.loads(text)  # the scanner only ever sees valid TOML
    lines = P._KeyLines(text).map
    expect = {
        ("title",): 1,
        ("quoted key",): 2,
        ("a",): 3,
        ("a", "s"): 4,
        ("a", "b"): 7,
        ("a", "b", "c"): 7,
        ("a", "lit"): 8,
        ("a", "arr"): 9,
        ("a", "arr", 0): 9,
        ("a", "arr", 0, 1): 9,
        ("a", "arr", 1): 10,
        ("a", "arr", 1, "q"): 10,
        ("a", "arr", 1, "q", 1): 11,
        ("a", "arr", 2): 12,
        ("t",): 13,
        ("t", 0): 13,
        ("t", 0, "u"): 14,
        ("t", 1): 15,
        ("t", 1, "u"): 16,
        ("a", "deep"): 17,
        ("a", "deep", "v", "w", "z"): 18,
    }
    for path, line in expect.items():
        assert lines.get(path) == line, path


# -- round trip over generated problems ----------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
positive = st.floats(1e-6, 1e6, allow_nan=False)


@st.composite
def problems(draw):
    model_type = draw(st.sampled_from(["slip", "bslip"]))
    m, k, l0 = draw(positive), draw(positive), draw(st.floats(0.1, 10.0))
    damping = draw(st.sampled_from(["none", "b", "zeta0"]))
    z = draw(st.floats(0.0, 0.99))
    model = P.ModelSpec(
        type=model_type,
        m=m,
        k=k,
        l0=l0,
        g=draw(st.floats(0.1, 30.0)),
        b=2 * math.sqrt(m * k) * z * 0.999 if damping == "b" else None,
        zeta0=z if damping == "zeta0" else None,
    )
    n = draw(st.integers(1, 4))
    low = -1.5 if model_type == "slip" else 0.01
    angle = draw(
        st.one_of(
            st.floats(low, 1.5),
            st.just("neutral"),
            st.builds(P.NeutralOffset, neutral_offset=st.floats(-1.5, 1.5)),
            st.lists(st.floats(low, 1.5), min_size=n, max_size=n),
        )
    )
    per = st.one_of(st.none(), positive, st.lists(positive, min_size=n, max_size=n))
    if model_type == "slip":
        sim = P.RunningSimulation(
            apex_height=draw(positive),
            apex_speed=draw(st.floats(0.0, 100.0)),
            n_strides=n,
            touchdown_angle=angle,
            decompression_stiffness=draw(per),
            liftoff_length=draw(st.one_of(st.none(), st.floats(0.06 * l0, l0))),
            terrain=draw(st.one_of(st.none(), st.lists(finite, min_size=n, max_size=n))),
            dense=draw(st.booleans()),
            dense_dt=draw(st.floats(1e-5, 0.1)),
        )
    else:
        sim = P.WalkingSimulation(
            vlo_height=draw(st.floats(0.06 * l0, l0)),
            vlo_speed=draw(positive),
            vlo_vertical_speed=draw(finite),
            n_steps=n,
            touchdown_angle=angle,
            stiffness_update=draw(per),
            dense=draw(st.booleans()),
        )
    text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)  # TOML: no surrogates
    out = P.OutputSpec(
        dir=draw(st.one_of(st.none(), text)), figures=draw(st.booleans()), csv=draw(st.booleans())
    )
    return P.Problem(model=model, simulation=sim, output=out)


@settings(max_examples=60, deadline=None)
@given(problems())
def test_round_trip_file_objects_file(p):
    text = p.to_toml()
    again = P.loads(text)
    assert again == p
    assert again.to_toml() == text


# -- the documentation is the schema -------------------------------------------------------------
def test_docs_embed_the_generated_schema_reference():
    doc = (ROOT / "docs" / "problem-files.md").read_text(encoding="utf-8")
    assert P.schema_reference() in doc, (
        "docs/problem-files.md is out of date: paste the output of "
        "python -c 'import slipoc.problem as p; print(p.schema_reference())'"
    )
    for cls in (
        P.ModelSpec,
        P.RunningSimulation,
        P.WalkingSimulation,
        P.NeutralOffset,
        P.OutputSpec,
    ):
        for f in dataclasses.fields(cls):
            assert f"`{f.name}`" in doc, f.name
            assert f.metadata["doc"], f.name
            assert f.name in cls.__doc__


def test_docs_describe_every_results_json_key(tmp_path):
    doc = (ROOT / "docs" / "problem-files.md").read_text(encoding="utf-8")
    for key in (
        "schema",
        "slipoc_version",
        "command",
        "problem_file",
        "problem",
        "model",
        "status",
        "reason",
        "units",
        "apex",
        "vlo",
        "inputs",
        "strides",
        "steps",
        "stats",
    ):
        assert f"`{key}`" in doc, key


# -- reading the file: only regular UTF-8 text files up to the size limit -------------------------
def test_load_refuses_a_folder(tmp_path):
    with pytest.raises(ProblemFileError) as e:
        P.load(tmp_path)
    assert "folder" in str(e.value) and e.value.file == str(tmp_path)


def test_load_refuses_a_missing_file(tmp_path):
    with pytest.raises(ProblemFileError) as e:
        P.load(tmp_path / "nope.toml")
    assert "cannot read" in str(e.value)


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs named pipes")
def test_load_refuses_a_pipe_without_waiting_for_a_writer(tmp_path):
    import os
    import threading

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    result = []

    def run():
        try:
            P.load(fifo)
        except ProblemFileError as e:
            result.append(e)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(10)
    if t.is_alive():  # blocked opening the pipe: release it, then fail
        with open(fifo, "w"):
            pass
        t.join(10)
        pytest.fail("load() waited on a pipe")
    assert result and "not a regular file" in str(result[0])


def test_solve_dev_zero_is_refused_without_reading_it():
    """The issue's `slipoc solve /dev/zero`, which read until the kernel killed it."""
    import subprocess
    import sys

    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    # A memory limit, so that a regression fails the test instead of the machine.
    code = (
        "import resource; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30)); "
        "import sys; from slipoc.cli import main; sys.exit(main(['solve', '/dev/zero']))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False, timeout=120
    )
    assert r.returncode == 2, r.stderr
    assert "/dev/zero: not a regular file" in r.stderr and "Traceback" not in r.stderr


def test_load_refuses_a_file_over_the_limit_before_reading_it(tmp_path, monkeypatch):
    import os

    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # sparse: takes no disk space
        fh.truncate(P.MAX_FILE_BYTES + 1)

    def no_open(*args, **kwargs):
        raise AssertionError("the file was opened")

    monkeypatch.setattr(os, "open", no_open)
    with pytest.raises(ProblemFileError) as e:
        P.load(big)
    assert f"{P.MAX_FILE_BYTES + 1} bytes" in str(e.value) and "1 MiB" in str(e.value)


def test_file_at_the_limit_is_read_and_a_file_that_grew_is_refused(tmp_path, monkeypatch):
    f = tmp_path / "ok.toml"
    f.write_text(RUNNING)
    monkeypatch.setattr(P, "MAX_FILE_BYTES", len(RUNNING.encode()))
    assert P.load(f).model.k == 1000.0
    # stat and fstat saw a small file, but it grew before the read: the read stops one
    # byte past the limit and refuses it.
    from types import SimpleNamespace

    f.write_text(RUNNING + "# more\n")
    real_stat, real_fstat = P.os.stat, P.os.fstat

    def small(st):
        return SimpleNamespace(st_mode=st.st_mode, st_size=10)

    monkeypatch.setattr(P.os, "stat", lambda path: small(real_stat(path)))
    monkeypatch.setattr(P.os, "fstat", lambda fd: small(real_fstat(fd)))
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert "larger than the limit" in str(e.value)


def test_non_utf8_text_names_its_line(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes(RUNNING.replace("# a running problem", "# caf\xe9").encode("latin-1"))
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert "not a UTF-8 text file" in str(e.value) and e.value.line == 1


@pytest.mark.parametrize(
    "data",
    [b"\x00\x01\x02\xff\xfe", b"\x7fELF\x02\x01\x01\x00" * 20, b"PK\x03\x04" + bytes(range(256))],
)
def test_binary_files_give_a_problem_file_error(tmp_path, data):
    f = tmp_path / "bin.toml"
    f.write_bytes(data)
    with pytest.raises(ProblemFileError):
        P.load(f)


def test_a_study_with_a_model_rule_default_round_trips():
    # walking_ocp's stiffness box defaults to the rule [0.5 k, 2 k]: to_toml leaves it out
    # (it loads back as the rule), where it used to fail to write the rule as TOML.
    text = (ROOT / "problems" / "walking_ocp_speed_change.toml").read_text(encoding="utf-8")
    p = P.loads(text.replace("stiffness = [8250.0, 33000.0]", ""))
    assert p.study.options.resolved(p.model).stiffness == (0.5 * 16500.0, 2.0 * 16500.0)
    assert P.loads(p.to_toml()) == p
