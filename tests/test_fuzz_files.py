"""Fuzz the problem-file loader with mutations of every shipped file (issue 9, section 6).

``slipoc.problem.load`` must either return a :class:`~slipoc.problem.Problem`
that round-trips through ``Problem.to_toml()`` to an equal Problem, or raise
:class:`~slipoc.ProblemFileError` (never another exception type) whose message
starts with ``FILE:LINE: [key.path]`` when it concerns a key, with the line of
that key (or of its nearest enclosing key or table; none for a missing table).

The mutations (tests/fuzz_files_strategies.py) go beyond the deterministic
shape mutations of tests/test_schema_kinds.py: any key deleted, unknown or
misplaced keys added, any value replaced by a value of another type, nan,
+-inf, negative, zero, huge, an empty array or string, a nested table, two
values swapped, several at once; and byte-level damage (truncation at any
byte, random bytes inserted or overwritten, spans cut, lines duplicated).
The line oracle is independent of slipoc: the test writes the mutated
document itself and knows the line of every key it wrote; for in-place edits
of the shipped text it knows the line it edited.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import tomllib
from pathlib import Path

import pytest
from fuzz_files_strategies import (
    PROBLEM_FILES,
    PROBLEM_NAMES,
    STYLES,
    all_paths,
    budget,
    byte_mutation,
    doc_mutation,
    expected_line,
    parse_key_path,
    replacement,
    toml_value,
    write_doc,
)
from hypothesis import event, given, note
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from slipoc import ProblemFileError
from slipoc import problem as P

ROOT = Path(__file__).resolve().parents[1]
TEXTS = {p.name: p.read_text(encoding="utf-8") for p in PROBLEM_FILES}
DOCS = {name: tomllib.loads(text) for name, text in TEXTS.items()}


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_files")


def _key(k: str) -> str:
    """A key as a key path shows it: bare, or quoted as a TOML basic string (control
    characters as \\uXXXX), so a key with dots, quotes or newlines stays one readable key."""
    if re.fullmatch(r"[A-Za-z0-9_-]+", k):
        return k
    body = "".join(
        "\\" + c if c in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c
        for c in k
    )
    return f'"{body}"'


def dotted(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{_key(p)}" if out else _key(p))
    return out


def _event(text: str) -> None:
    """Coverage statistics (--hypothesis-show-statistics); nothing outside hypothesis."""
    with contextlib.suppress(InvalidArgument):
        event(text)


def resolve_key_path(key_path: str, doc: dict) -> tuple:
    """The parts of a dotted key path: those of the document's own key of that dotted
    name (quoted keys may hold dots and brackets), else the path as parsed."""
    parts = parse_key_path(key_path)
    if dotted(parts) != key_path or parts not in set(all_paths(doc)):
        same = [p for p in all_paths(doc) if dotted(p) == key_path]
        if same:
            assert len(same) == 1 or len({dotted(p) for p in same}) == 1
            return same[0]
    assert dotted(parts) == key_path, f"cannot read the key path [{key_path}]"
    return parts


def load_or_error(path: Path):
    """The Problem, or the ProblemFileError; any other exception propagates and fails the
    test (hypothesis then reports the file text it noted)."""
    try:
        problem = P.load(path)
    except ProblemFileError as e:
        bare = str(e)[len(str(path)) :].lstrip(":0123456789 ")
        bare = bare[len(e.key_path) + 3 :] if e.key_path and bare.startswith("[") else bare
        _event(
            f"error{' at a key' if e.key_path else ''}: "
            f"{' '.join(re.sub(r'[^a-z ]', ' ', bare.lower()).split()[:2])}"
        )
        return None, e
    _event("loaded")
    return problem, None


def check_round_trip(problem: P.Problem, work: Path) -> None:
    text = problem.to_toml()
    assert isinstance(text, str)
    again = P.loads(text)
    assert again == problem, f"to_toml() does not load back equal:\n{text}"
    assert again.to_toml() == text, "to_toml() is not a fixed point"
    f = work / "round_trip.toml"
    f.write_text(text, encoding="utf-8")
    assert P.load(f) == problem


def check_message(e: ProblemFileError, path: Path) -> None:
    """The documented message shape: ``FILE[:LINE]: [key.path] message``."""
    msg = str(e)
    assert "\n" not in msg, f"a message of several lines: {msg!r}"
    where = f"{path}:{e.line}: " if e.line is not None else f"{path}: "
    assert msg.startswith(where), (msg, where)
    if e.key_path:
        assert msg[len(where) :].startswith(f"[{e.key_path}] "), msg
        assert e.file == str(path)
    rest = msg[len(where) + (len(e.key_path) + 3 if e.key_path else 0) :]
    assert rest.strip(), f"an error with no message: {msg!r}"
    for internal in ("Traceback", "_Bad", "<slipoc.", "object at 0x"):
        assert internal not in msg, msg


# -- document mutations ----------------------------------------------------------------------------
@budget(250)
@given(name=st.sampled_from(PROBLEM_NAMES), style=st.sampled_from(STYLES), data=st.data())
def test_document_mutations_load_or_name_the_key_and_its_line(name, style, data, work):
    kind, doc, detail = data.draw(doc_mutation(DOCS[name]), label="mutation")
    text, lines = write_doc(doc, style)
    note(f"{kind} {detail!r}\n--- {name} mutated ---\n{text}")
    f = work / name
    f.write_text(text, encoding="utf-8")
    problem, e = load_or_error(f)
    if problem is not None:
        assert kind not in ("unknown", "quoted", "nonfinite"), (
            f"a {kind} mutation at {detail!r} loaded without an error"
        )
        check_round_trip(problem, work)
        return
    check_message(e, f)
    # A valid TOML document: every error concerns a key (or a missing table).
    assert e.key_path, f"an error about a parsed document names no key: {e}"
    if kind == "quoted":  # a key name with dots, spaces, quotes: quoted in the path
        assert "unknown key" in str(e) and json.dumps(detail[-1]) in str(e), str(e)
        assert e.key_path == dotted(detail)
        assert e.line == expected_line(lines, detail)
        return
    parts = resolve_key_path(e.key_path, doc)
    assert e.line == expected_line(lines, parts), (
        f"line {e.line} for [{e.key_path}]; the key (or its table) is on line "
        f"{expected_line(lines, parts)}"
    )
    if kind in ("unknown", "nonfinite"):
        # The file's only fault: the error must be about that very key.
        assert parts == detail, f"the {kind} key is {dotted(detail)}, the error names {e.key_path}"
        if kind == "unknown":
            assert "unknown key" in str(e) and detail[-1] in str(e)


# The original of every shipped file loads and round-trips (the baseline of the test above).
@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_every_shipped_file_written_back_by_the_test_loads_equal(name, work):
    for style in STYLES:
        text, _ = write_doc(DOCS[name], style)
        f = work / f"plain_{name}"
        f.write_text(text, encoding="utf-8")
        problem = P.load(f)
        assert problem == P.load(ROOT / "problems" / name)
        check_round_trip(problem, work)


# -- in-place edits of the shipped text (its comments, headers and layout kept) ----------------
_ASSIGN = re.compile(r"^(?P<key>[A-Za-z0-9_]+)(?P<eq>\s*=\s*)(?P<value>[^#]*?)(?P<tail>\s*#.*)?$")
_HEADER = re.compile(r"^\[(?P<table>[A-Za-z0-9_.]+)\]\s*(#.*)?$")
#: ``[[a.b]]``: the next table of an array of tables (its keys are ``a.b[i].key``).
_ARRAY_HEADER = re.compile(r"^\[\[(?P<table>[A-Za-z0-9_.]+)\]\]\s*(#.*)?$")


def assignments(text: str):
    """(line number, table parts, key, value text) of every one-line ``key = value``."""
    table, out, count = (), [], {}
    for i, line in enumerate(text.splitlines(), 1):
        m = _HEADER.match(line)
        if m:
            table = tuple(m.group("table").split("."))
            continue
        m = _ARRAY_HEADER.match(line)
        if m:
            name = m.group("table")
            count[name] = count.get(name, -1) + 1
            table = (*name.split("."), count[name])
            continue
        m = _ASSIGN.match(line)
        if m:
            out.append((i, table, m.group("key"), m.group("value")))
    return out


ASSIGNMENTS = {name: assignments(text) for name, text in TEXTS.items()}


@budget(150)
@given(name=st.sampled_from(PROBLEM_NAMES), crlf=st.booleans(), data=st.data())
def test_a_value_edited_in_place_is_refused_at_its_line(name, crlf, data, work):
    lineno, table, key, value = data.draw(st.sampled_from(ASSIGNMENTS[name]), label="line")
    old = tomllib.loads(f"v = {value}")["v"]
    new = data.draw(replacement(old), label="new value")
    lines = TEXTS[name].splitlines(keepends=True)
    m = _ASSIGN.match(lines[lineno - 1].rstrip("\n"))
    lines[lineno - 1] = f"{m.group('key')}{m.group('eq')}{toml_value(new)}{m.group('tail') or ''}\n"
    text = "".join(lines)
    if crlf:  # Windows line ends: the same lines
        text = text.replace("\n", "\r\n")
    note(f"line {lineno}: {lines[lineno - 1]!r}")
    f = work / name
    f.write_bytes(text.encode("utf-8"))
    problem, e = load_or_error(f)
    nonfinite = isinstance(new, float) and not math.isfinite(new)
    here = table + (key,)
    if problem is not None:
        assert not nonfinite, f"{dotted(here)} = {toml_value(new)} loaded without an error"
        check_round_trip(problem, work)
        return
    check_message(e, f)
    parts = parse_key_path(e.key_path)
    if nonfinite:
        assert parts == here, f"nan/inf at {dotted(here)}; the error names [{e.key_path}]"
    if parts[: len(here)] == here:  # about the edited key, or a value inside it
        assert e.line == lineno, f"[{e.key_path}] is on line {lineno}, not {e.line}"


# -- byte-level damage -----------------------------------------------------------------------------
def line_count(data: bytes) -> int:
    return data.count(b"\n") + 1


@budget(300)
@given(name=st.sampled_from(PROBLEM_NAMES), data=st.data())
def test_damaged_bytes_load_or_give_a_located_error(name, data, work):
    original = TEXTS[name].encode("utf-8")
    kind, damaged = data.draw(byte_mutation(original), label="damage")
    note(f"{kind}: {damaged!r}")
    f = work / name
    f.write_bytes(damaged)
    problem, e = load_or_error(f)
    if problem is not None:
        check_round_trip(problem, work)
        return
    check_message(e, f)
    if e.line is not None:
        assert 1 <= e.line <= line_count(damaged), f"line {e.line} is not in the file"
    if "TOML syntax error" in str(e) or "UTF-8" in str(e):
        assert e.line is not None, f"a syntax or encoding error without a line: {e}"
        return
    if not e.key_path:
        return
    # The text parsed: the key's nearest existing prefix must be on the line named.
    doc = tomllib.loads(damaged.decode("utf-8"))
    parts = parse_key_path(e.key_path)
    existing = parts
    while existing and existing not in set(all_paths(doc)):
        existing = existing[:-1]
    if not existing:
        assert e.line is None, (
            f"[{e.key_path}]: nothing of it is in the file, yet line {e.line} is named"
        )
        return
    assert e.line is not None, f"[{e.key_path}] is in the file but the error has no line"
    last = existing[-1]
    if isinstance(last, str):
        line = damaged.decode("utf-8").splitlines()[e.line - 1]
        assert last in line, f"line {e.line} ({line!r}) does not hold [{dotted(existing)}]"


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\n",
        b"# only a comment\n",
        b"\xef\xbb\xbf[model]\n",
        b"[model]\n" * 2,
        b"model = 1\n",
        b"[[model]]\n",
        b"[model]\ntype = 'slip'\n[model.sub]\nx = 1\n",
    ],
    ids=repr,
)
def test_degenerate_files(data, work):
    f = work / "degenerate.toml"
    f.write_bytes(data)
    problem, e = load_or_error(f)
    assert problem is None
    check_message(e, f)


# -- bugs the fuzzing found, fixed (minimal reproducers; the random strategies draw the same
# -- kinds of values: fuzz_files_strategies.HUGE_INTEGERS, control characters in keys) --------
RUNNING_TEXT = TEXTS["running_simulation.toml"]


@pytest.mark.parametrize(
    "old,new",
    [
        ("k = 1000.0", "k = 1" + "0" * 309),  # a real number
        ("n_strides = 5", "n_strides = 1" + "0" * 309),  # a count
        (
            "terrain = [0.0, 0.05, 0.1, 0.05, 0.0]",
            "terrain = [0.0, 0.05, 0.1, 0.05, -1" + "0" * 309 + "]",
        ),  # an array element
    ],
    ids=["model.k", "simulation.n_strides", "simulation.terrain[4]"],
)
def test_an_integer_no_float_can_hold_is_a_problem_file_error(old, new, work):
    f = work / "huge_int.toml"
    f.write_text(RUNNING_TEXT.replace(old, new, 1), encoding="utf-8")
    problem, e = load_or_error(f)
    assert problem is None and "out of range" in str(e)


@pytest.mark.parametrize("depth", [400, 2000])
def test_a_deeply_nested_array_is_a_problem_file_error(depth, work):
    f = work / "deep.toml"
    f.write_text(
        RUNNING_TEXT.replace("apex_height = 1.3", "apex_height = " + "[" * depth + "]" * depth, 1)
    )
    problem, e = load_or_error(f)
    assert problem is None
    check_message(e, f)


@pytest.mark.parametrize("key", ["a\nb", "\x1b[31mred"], ids=["newline", "escape"])
def test_a_key_with_control_characters_is_named_without_them(key, work):
    f = work / "control.toml"
    f.write_text(RUNNING_TEXT.replace("[model]\n", f"[model]\n{toml_value(key)} = 1\n", 1))
    problem, e = load_or_error(f)
    assert problem is None and "unknown key" in str(e)
    assert not any(ord(c) < 0x20 or ord(c) == 0x7F for c in str(e)), repr(str(e))


def test_a_vanishing_m_times_k_is_a_problem_file_error(work):
    f = work / "tiny.toml"
    text = TEXTS["walking_simulation.toml"]
    f.write_text(text.replace("m = 80.0", "m = 1e-200", 1).replace("k = 16500.0", "k = 1e-200", 1))
    problem, e = load_or_error(f)
    assert problem is None and e.key_path.startswith("model.")
