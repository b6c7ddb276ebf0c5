"""The generic shapes of the schema (counts, arrays, range pairs, grid axes, field orders).

Three layers: the kinds on their own; a lint that every study options class and
problem table declares its counts, range pairs and grid axes with those kinds
(so a new option cannot forget its check); and mutations of every shipped
problem file, written to tmp_path and loaded, that break each declared shape
and must be refused with the key path and the line.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from slipoc import ProblemFileError, studies
from slipoc import problem as P
from slipoc.options import (
    AnyOf,
    Array,
    Axis,
    AxisOf,
    Count,
    Number,
    Range,
    Scaled,
    Schema,
    Table,
    Tagged,
    Text,
    _toml_value,
    count_mismatches,
    documented,
    param,
    per_stride,
)
from slipoc.options import OptionError as Bad

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))


# -- the kinds ------------------------------------------------------------------------------------
def bad(kind, value):
    with pytest.raises(Bad) as e:
        kind.check(value)
    return e.value


def test_range_needs_two_values_in_increasing_order():
    r = Range(Number(0.0, low_open=True))
    assert r.check([1, 2.5]) == (1.0, 2.5)
    assert "lower < upper" in bad(r, [2.0, 1.0]).bare
    assert "lower < upper" in bad(r, [1.0, 1.0]).bare
    assert "two values" in bad(r, [1.0]).bare
    assert "two values" in bad(r, [1.0, 2.0, 3.0]).bare
    assert "two values" in bad(r, []).bare
    assert bad(r, [1.0, -2.0]).parts == (1,)  # an item out of range names its index
    assert "lower < upper" in r.describe()


def test_array_is_never_empty_and_can_be_increasing_or_distinct():
    assert "must not be empty" in bad(Array(Number()), []).bare
    inc = Array(Number(), increasing=True)
    assert inc.check([1, 2, 3]) == (1.0, 2.0, 3.0)
    e = bad(inc, [1.0, 3.0, 3.0])
    assert e.parts == (2,) and "strictly increasing" in e.bare
    d = Array(Text(("a", "b")), distinct=True)
    assert d.check(["b", "a"]) == ("b", "a")
    e = bad(d, ["a", "b", "a"])
    assert e.parts == (2,) and "twice" in e.bare
    assert "strictly increasing" in inc.describe() and "twice" in d.describe()


def test_count_starts_at_one():
    assert Count(10).check(1) == 1
    assert "out of range" in bad(Count(10), 0).bare
    assert "integer" in bad(Count(10), 2.0).bare
    assert "out of range" in bad(Count(10, low=2), 1).bare
    with pytest.raises(ValueError):
        Count(10, low=0)


def test_axis_is_increasing_and_its_values_have_the_declared_kind():
    a = AxisOf(Number(0.0, low_open=True))
    assert list(a.check({"low": 1, "high": 2, "n": 3}).values()) == [1.0, 1.5, 2.0]
    assert list(a.check({"low": 1, "high": 1, "n": 1}).values()) == [1.0]
    assert bad(a, {"low": 2, "high": 1, "n": 3}).parts == ("high",)  # reversed
    assert bad(a, {"low": 1, "high": 1, "n": 3}).parts == ("high",)  # repeated values
    assert bad(a, {"low": 1, "high": 2, "n": 1}).parts == ("high",)  # high would be dropped
    assert bad(a, {"low": 1, "high": 2, "n": 0}).parts == ("n",)
    assert bad(a, {"low": -1, "high": 2, "n": 3}).parts == ("low",)
    assert bad(a, Axis(low=0.0, high=2.0, n=3)).parts == ("low",)  # Python objects too
    assert "(0, inf)" in a.describe()


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class _Ordered(Schema):
    """A test table with two order relations."""

    lo: float = param("Lower.", Number(), 0.0)
    hi: float = param("Upper.", Number(), 1.0, above="lo")
    n: int = param("A count.", Count(100), 10)
    k: int = param("At most n.", Count(100), 2, at_most="n")


def test_field_order_relations_name_the_declaring_key():
    assert _Ordered(lo=0.0, hi=1.0).hi == 1.0
    with pytest.raises(Bad) as e:
        _Ordered(lo=2.0, hi=1.0)
    assert e.value.parts == ("hi",) and "> lo = 2.0" in e.value.bare
    with pytest.raises(Bad) as e:
        _Ordered(lo=1.0, hi=1.0)
    assert e.value.parts == ("hi",)
    assert _Ordered(n=3, k=3).k == 3
    with pytest.raises(Bad) as e:
        _Ordered(n=3, k=4)
    assert e.value.parts == ("k",) and "<= n = 3" in e.value.bare
    assert "hi : number in (-inf, inf), > lo" in _Ordered.__doc__


@documented
@dataclasses.dataclass(frozen=True, kw_only=True)
class _PerStride(Schema):
    n: int = param("Strides.", Count(100), 3)
    u: object = param("One value or one per stride.", AnyOf(Number(), Array(Number())), 1.0)
    v: object = param("One value or one per stride.", AnyOf(Number(), Array(Number())), None)


def test_a_tagged_table_can_keep_its_tag_in_a_value_of_its_own():
    @dataclasses.dataclass(frozen=True)
    class Tag:  # what the [study] table is built into: its type and its options
        type: str
        options: Schema

    kind = Tagged({"a": _Ordered, "b": _PerStride}, what="kind of thing", into=Tag)
    v = kind.check({"type": "b", "n": 2})
    assert v == Tag("b", _PerStride(n=2)) and kind.check(v) is v  # built once, then kept
    e = bad(kind, {"type": "c"})
    assert e.parts == ("type",) and 'unknown kind of thing "c"; one of "a", "b"' in e.bare
    e = bad(kind, {"type": "a", "lo": 2.0, "hi": 1.0})
    assert e.parts == ("hi",)  # the chosen table's own errors, at its keys
    assert kind.matches({}) and not kind.matches(_Ordered())  # a bare table has no tag


def test_per_stride_values_expand_and_their_count_is_checked():
    assert per_stride(0.5, 3) == [0.5, 0.5, 0.5] and per_stride(None, 2) == [None, None]
    table = _PerStride(n=2, u=[1.0, 2.0])  # an array is validated into a tuple
    assert per_stride(table.u, 2) == [1.0, 2.0]
    assert list(count_mismatches(table, ("u", "v"), 2, "needs two")) == []
    assert list(count_mismatches(table, ("u", "v"), 3, "needs three")) == [
        (("u",), "has 2 values; needs three")
    ]


def test_a_study_output_of_a_run_takes_the_runs_sequence_and_its_own_status():
    from slipoc import SLIP

    run = SLIP(m=1.0, k=1000.0, l0=1.0).simulate(2, 1.2, 3.0, {"touchdown_angle": 0.3})
    out = studies.StudyOutput.of_run(run, solver={"n": 2}, run=run)
    assert (out.status, out.reason, out.kind) == (run.status, run.reason, "apex")
    assert out.events is run.events and out.inputs is run.inputs
    assert out.results is run.results and out.run is run and out.solver == {"n": 2}
    mine = studies.StudyOutput.of_run(run, "unstable", kind="vlo")
    assert (mine.status, mine.kind, mine.run) == ("unstable", "vlo", None)


# -- the lint: every options class uses the kinds ----------------------------------------------
def schema_classes():
    """Every table class of the problem files: the fixed tables, every registered study's
    options, and every table nested in them."""
    roots = [P.ModelSpec, P.RunningSimulation, P.WalkingSimulation, P.OutputSpec]
    roots += [st.options for st in studies.load_all().values()]
    seen, out = set(), []

    def visit(cls):
        if cls in seen:
            return
        seen.add(cls)
        out.append(cls)
        for f in dataclasses.fields(cls):
            for k in kinds_of(f.metadata["kind"]):
                if isinstance(k, Table):
                    visit(k.cls)

    for cls in roots:
        visit(cls)
    return out


def kinds_of(kind):
    return [kind, *getattr(kind, "alternatives", ())]


# Integer options that are not counts of something to run (0 has a meaning there).
NOT_COUNTS = {"workers", "seed", "settle", "degree"}


@pytest.mark.parametrize("cls", schema_classes(), ids=lambda c: c.__name__)
def test_every_count_range_pair_and_grid_uses_its_kind(cls):
    names = {f.name for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        kind, doc = f.metadata["kind"], f.metadata["doc"]
        for k in kinds_of(kind):
            if isinstance(k, Number) and k.integer and f.name not in NOT_COUNTS:
                assert isinstance(k, Count), f"{cls.__name__}.{f.name}: declare it a Count"
            if isinstance(k, Table):
                assert k.cls is not Axis or isinstance(k, AxisOf), (
                    f"{cls.__name__}.{f.name}: a grid axis is AxisOf(value kind)"
                )
        if "[lower, upper]" in doc:
            assert any(isinstance(k, Range) for k in kinds_of(kind)), (
                f"{cls.__name__}.{f.name}: a range pair is a Range"
            )
        if f.name.endswith("_min") and f.name[:-4] + "_max" in names:
            upper = next(g for g in dataclasses.fields(cls) if g.name == f.name[:-4] + "_max")
            assert ("above", f.name) in upper.metadata["order"], (
                f"{cls.__name__}.{upper.name}: declare above={f.name!r}"
            )


# -- mutations of every shipped problem file ------------------------------------------------------
def write(doc: dict) -> str:
    """TOML text with one line per key of each table (sub-tables inline)."""
    lines = []
    for table, content in doc.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in content.items() if v is not None]
        lines.append("")
    return "\n".join(lines)


def plain(v):
    if dataclasses.is_dataclass(v):
        return {
            f.name: plain(getattr(v, f.name))
            for f in dataclasses.fields(v)
            if getattr(v, f.name) is not None
        }
    return list(v) if isinstance(v, tuple) else v


def full_doc(problem, text):
    """The file's tables with the study (or simulation) table written out in full."""
    doc = tomllib.loads(text)
    section = "study" if problem.study is not None else "simulation"
    opts = problem.study.options if problem.study is not None else problem.simulation
    doc[section] = ({"type": problem.study.type} if problem.study is not None else {}) | plain(opts)
    return doc, section, opts


def mutations(obj, parts=()):
    """(key path, new value, key path of the expected error, words) for every declared shape
    of the schema object ``obj`` and the tables nested in it."""
    for f in dataclasses.fields(obj):
        v, kind, here = getattr(obj, f.name), f.metadata["kind"], parts + (f.name,)
        if v is None or isinstance(v, Scaled):  # a default that is a rule of the model
            continue
        for rel, other in f.metadata["order"]:
            w = getattr(obj, other)
            new = {"above": w, "below": w, "at_most": w + 1}[rel]
            yield here, new, here, other
        for k in kinds_of(kind):
            if isinstance(k, Count) and k.matches(v):
                yield here, k.low - 1, here, "out of range"
            if isinstance(k, Range) and isinstance(v, tuple):
                yield here, [v[1], v[0]], here, "lower < upper"
                yield here, [v[0]], here, "two values"
            elif isinstance(k, Array) and isinstance(v, tuple):
                yield here, [], here, "must not be empty"
                if k.increasing and len(v) > 1:
                    yield here, list(v[::-1]), here + (1,), "strictly increasing"
                if k.distinct:
                    yield here, [v[0], *v], here + (1,), "twice"
            if isinstance(k, AxisOf) and isinstance(v, Axis):
                if v.n > 1:
                    yield (
                        here,
                        {"low": v.high, "high": v.low, "n": v.n},
                        here + ("high",),
                        "must be >",
                    )
                yield here, {"low": v.low, "high": v.low + 1.0, "n": 1}, here + ("high",), "n = 1"
        if isinstance(v, Schema):
            yield from mutations(v, here)


def set_in(doc, parts, value):
    for p in parts[:-1]:
        doc = doc[p]
    doc[parts[-1]] = value


def dotted(parts):
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts)[1:]


def line_of_key(text, section, key):
    lines = text.splitlines()
    start = lines.index(f"[{section}]")
    return next(i for i, s in enumerate(lines[start:], start + 1) if s.startswith(f"{key} = "))


CASES = []
for _path in PROBLEMS:
    _problem = P.load(_path)
    _doc, _section, _opts = full_doc(_problem, _path.read_text())
    for _m in mutations(_opts):
        CASES.append((_path.name, _section, *_m))


def test_the_mutations_cover_every_shape():
    words = {c[-1] for c in CASES}
    assert {
        "out of range",
        "lower < upper",
        "two values",
        "must not be empty",
        "strictly increasing",
        "twice",
        "must be >",
        "n = 1",
    } <= words
    assert {"height_min", "speed_min", "noise_min", "n_strides"} <= words  # order relations
    assert len(CASES) > 60


@pytest.mark.parametrize("name", [p.name for p in PROBLEMS])
def test_the_full_rewrite_of_each_shipped_file_loads_back_equal(name, tmp_path):
    problem = P.load(ROOT / "problems" / name)
    doc, _, _ = full_doc(problem, (ROOT / "problems" / name).read_text())
    f = tmp_path / name
    f.write_text(write(doc))
    again = P.load(f)
    assert again.study == problem.study and again.simulation == problem.simulation


@pytest.mark.parametrize(
    "name,section,parts,value,error_parts,words",
    CASES,
    ids=[f"{c[0][:-5]}:{dotted(c[2])}={_toml_value(c[3])[:24]}" for c in CASES],
)
def test_a_broken_shape_is_refused_with_key_path_and_line(
    name, section, parts, value, error_parts, words, tmp_path
):
    problem = P.load(ROOT / "problems" / name)
    doc, _, _ = full_doc(problem, (ROOT / "problems" / name).read_text())
    set_in(doc[section], parts, value)
    text = write(doc)
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert e.value.key_path == f"{section}.{dotted(error_parts)}"
    assert e.value.line == line_of_key(text, section, parts[0])
    assert words in str(e.value)
    assert str(e.value).startswith(f"{f}:{e.value.line}: ")


# -- the examples ---------------------------------------------------------------------
def shipped(name, old, new, tmp_path):
    text = (ROOT / "problems" / name).read_text()
    assert old in text
    f = tmp_path / name
    f.write_text(text.replace(old, new, 1))
    return f, f.read_text()


def line_with(text, needle):
    return next(i for i, s in enumerate(text.splitlines(), 1) if needle in s)


def test_fig9_with_an_unreachable_energy_level_is_refused_before_running(tmp_path):
    f, text = shipped(
        "shahbazi2017_fig9.toml",
        "energies = [806.0, 816.0, 826.0, 836.0, 846.0]",
        "energies = [1.0]",
        tmp_path,
    )
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert e.value.key_path == "study.energies[0]"
    assert e.value.line == line_with(text, "energies = [1.0]")
    assert "no initial condition" in str(e.value)


@pytest.mark.parametrize("name", ["shahbazi2017_fig9.toml", "shahbazi2017_fig10.toml"])
def test_one_unreachable_level_among_good_ones_is_named(name, tmp_path):
    f, _ = shipped(name, "energies = [806.0, 816.0,", "energies = [1.0, 816.0,", tmp_path)
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert e.value.key_path == "study.energies[0]"


@pytest.mark.parametrize(
    "name,old,new,key",
    [
        (
            "shahbazi2017_fig9.toml",
            "example = { energy = 806.0, vlo_height = 0.92 }",
            "example = { energy = 700.0, vlo_height = 0.92 }",
            "study.example.energy",
        ),
        (
            "shahbazi2017_fig10.toml",
            "example = { energy = 806.0, vlo_height = 0.96 }",
            "example = { energy = 806.0, vlo_height = 1.5 }",
            "study.example.vlo_height",
        ),
        (
            "shahbazi2017_fig9.toml",
            "vlo_height = { low = 0.90,",
            "vlo_height = { low = 0.01,",
            "study.vlo_height.low",
        ),
        (
            "shahbazi2017_fig10.toml",
            "vlo_height = { low = 0.90, high = 1.0,",
            "vlo_height = { low = 0.90, high = 1.1,",
            "study.vlo_height.high",
        ),
    ],
)
def test_walking_grid_and_example_are_checked_against_the_model(name, old, new, key, tmp_path):
    f, text = shipped(name, old, new, tmp_path)
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert e.value.key_path == key and e.value.line == line_with(text, new)


def test_fig9_built_in_python_refuses_an_empty_grid_before_running():
    from slipoc.bslip import BSLIP
    from slipoc.studies import StudyContext
    from slipoc.studies.walking import TouchdownPolicyStudy, _run_fig9

    ctx = StudyContext(
        BSLIP(80.0, 16500.0, 1.0), TouchdownPolicyStudy(energies=[1.0]), progress=False
    )
    with pytest.raises(ProblemFileError) as e:
        _run_fig9(ctx)
    assert e.value.key_path == "study.energies[0]"


def test_roa_with_a_reversed_height_range_is_refused(tmp_path):
    f, text = shipped("chen2020_fig4_roa.toml", "height_min = 1.01", "height_min = 3.5", tmp_path)
    with pytest.raises(ProblemFileError) as e:
        P.load(f)
    assert e.value.key_path == "study.height_max"
    assert e.value.line == line_with(text, "height_max")
    assert "height_min = 3.5" in str(e.value)


def test_valid_grids_keep_their_values():
    """The kinds only refuse: a valid file's grid is the same numbers as before."""
    p = P.load(ROOT / "problems" / "shahbazi2017_fig9.toml")
    assert np.array_equal(p.study.options.vlo_height.values(), np.linspace(0.9, 1.0, 21))
    assert np.array_equal(p.study.options.vlo_height.values(3), np.linspace(0.9, 1.0, 3))
    p3 = P.load(ROOT / "problems" / "ankarali2010_fig3.toml")
    assert np.array_equal(p3.study.options.grid.zeta0.values(), np.linspace(0.0, 0.3, 7))


def test_nested_arrays_are_described_in_plain_english():
    from slipoc.options import Array, Number

    assert Array(Number()).describe().startswith("array of numbers")
    assert Array(Array(Number())).describe().startswith("array of array of numbers ")
