"""Hypothesis strategies and oracles for the problem-file, CLI and sweep fuzz tests.

Used by tests/test_fuzz_files.py, tests/test_fuzz_cli.py and tests/test_fuzz_sweep.py.

* :func:`budget` sets the example budget (``SLIPOC_FUZZ=long`` multiplies it
  by 20, ``SLIPOC_FUZZ=<number>`` by that number).
* A problem file is mutated either as a **document** (the parsed TOML: delete a
  key, add an unknown key, replace a value, swap two values), written back by
  :func:`write_doc`, the test's own TOML writer, which also returns the line of
  every key path it wrote (the oracle for the line an error must name), or as
  **bytes** (truncate, insert, overwrite, delete a span, duplicate a line).
* :func:`parse_key_path` reads the dotted key path of a ProblemFileError back
  into parts (``"study.target.apex_speed[3]"`` -> ``("study", "target",
  "apex_speed", 3)``).
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
PROBLEM_FILES = sorted((ROOT / "problems").glob("*.toml"))
PROBLEM_NAMES = [p.name for p in PROBLEM_FILES]

_FUZZ = os.environ.get("SLIPOC_FUZZ", "")
SCALE = 20.0 if _FUZZ == "long" else (float(_FUZZ) if _FUZZ.replace(".", "", 1).isdigit() else 1.0)


def budget(n: int, **kw) -> settings:
    """``settings`` with ``n`` examples (times :data:`SCALE`), no deadline.

    Without the ``explain`` phase: it adds nothing to a shrunk example here, and
    hypothesis 6.155 can fail an internal assertion in it, losing the failing example.
    """
    return settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        suppress_health_check=list(HealthCheck),
        phases=[p for p in Phase if p is not Phase.explain],
        **kw,
    )


# -- the test's own TOML writer ------------------------------------------------------------------
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_string(v: str) -> str:
    """A TOML basic string: quote, backslash and control characters escaped."""
    out = []
    for c in v:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def toml_key(k: str) -> str:
    return k if _BARE.match(k) else toml_string(k)


def toml_value(v) -> str:
    """Inline TOML for a parsed value (independent of slipoc._toml)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


#: How :func:`write_doc` writes a table nested in a top-level table (and arrays).
STYLES = ("inline", "headers", "dotted", "multiline")


def write_doc(doc: dict, style: str = "inline") -> tuple[str, dict]:
    """TOML text for ``doc`` and the line (1-based) of every key path it wrote.

    Top-level scalars first, then one ``[table]`` section per top-level table,
    one line per key. A table nested in a top-level table is an inline table
    (``style="inline"``), its own ``[table.key]`` section (``"headers"``) or
    dotted keys ``key.sub = ...`` (``"dotted"``: the table's path is mapped to
    its first line, as for any key first seen there). ``"multiline"`` is
    ``"headers"`` with every array of a section written one element per line,
    with comments and blank lines between them. Deeper values sit on the line
    of their key (or element), which :func:`expected_line` finds.
    """
    out: list[str] = []
    lines: dict[tuple, int] = {}

    def emit(s: str) -> int:
        out.append(s)
        return len(out)

    def pair(path: tuple, key: str, x) -> None:
        if style == "multiline" and isinstance(x, list) and x:
            lines[path + (key,)] = emit(f"{toml_key(key)} = [  # {len(x)} values")
            for i, xx in enumerate(x):
                if i % 2:
                    emit("    # a comment, then a blank line")
                    emit("")
                lines[path + (key, i)] = emit(f"    {toml_value(xx)},")
            emit("]")
        else:
            lines[path + (key,)] = emit(f"{toml_key(key)} = {toml_value(x)}")

    for k, v in doc.items():
        if not isinstance(v, dict):
            lines[(k,)] = emit(f"{toml_key(k)} = {toml_value(v)}")
    for k, v in doc.items():
        if not isinstance(v, dict):
            continue
        emit("")
        lines[(k,)] = emit(f"[{toml_key(k)}]")
        subs = []
        for key, x in v.items():
            if style in ("headers", "multiline") and isinstance(x, dict):
                subs.append((key, x))
            elif style == "dotted" and isinstance(x, dict) and x:
                for kk, xx in x.items():
                    n = emit(f"{toml_key(key)}.{toml_key(kk)} = {toml_value(xx)}")
                    lines.setdefault((k, key), n)
                    lines[(k, key, kk)] = n
            else:
                pair((k,), key, x)
        for key, x in subs:
            emit("")
            lines[(k, key)] = emit(f"[{toml_key(k)}.{toml_key(key)}]")
            for kk, xx in x.items():
                pair((k, key), kk, xx)
    text = "\n".join(out) + "\n"
    assert same_value(tomllib.loads(text), doc), "the test's TOML writer is wrong"
    return text, lines


def same_value(a, b) -> bool:
    """Equality of parsed TOML values with nan equal to nan and types kept apart."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return set(a) == set(b) and all(same_value(a[k], b[k]) for k in a)
    return a == b


def expected_line(lines: dict, parts: tuple) -> int | None:
    """The line an error at ``parts`` must name: that of its deepest written prefix."""
    while parts:
        if parts in lines:
            return lines[parts]
        parts = parts[:-1]
    return None


_PATH_TOKEN = re.compile(r"\[(\d+)\]|\.?([^.\[\]]+)")


def parse_key_path(text: str) -> tuple:
    """``"a.b[2].c"`` -> ``("a", "b", 2, "c")`` (bare keys only)."""
    parts = []
    for m in _PATH_TOKEN.finditer(text):
        parts.append(int(m.group(1)) if m.group(1) is not None else m.group(2))
    return tuple(parts)


# -- paths of a document ---------------------------------------------------------------------------
def all_paths(doc, prefix=()) -> list[tuple]:
    """Every key path (tables, keys, array elements) of a parsed document, depth first."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for k, v in items:
        p = prefix + (k,)
        out.append(p)
        if isinstance(v, (dict, list)):
            out += all_paths(v, p)
    return out


def table_paths(doc, prefix=()) -> list[tuple]:
    """Every table (dict) of a document, the root ``()`` included (not tables in arrays)."""
    out = [prefix]
    for k, v in doc.items():
        if isinstance(v, dict):
            out += table_paths(v, prefix + (k,))
    return out


def get_in(doc, parts):
    for p in parts:
        doc = doc[p]
    return doc


def set_in(doc, parts, value):
    get_in(doc, parts[:-1])[parts[-1]] = value


def del_in(doc, parts):
    del get_in(doc, parts[:-1])[parts[-1]]


# -- values ------------------------------------------------------------------------------------
NONFINITE = [math.nan, math.inf, -math.inf]
_SPECIAL = [
    0,
    0.0,
    -0.0,
    -1,
    -1.0,
    1e308,
    -1e308,
    1.7976931348623157e308,
    5e-324,
    -5e-324,
    2**63 - 1,
    -(2**63),
    2**64,
    2**53 + 1,
    10**300,
    -(10**300),
    10**15 + 1,
    1e-300,
    10000,
    10001,
    200,
    201,
    1,
    2,
    True,
    False,
    "",
    " ",
    "neutral",
    "slip",
    "bslip",
    "actuated",
    "exact",
    "damped",
    "x" * 300,
    "\u00e9t\u00e9",
    "a\tb",
    "[model]",
    "1.0",
    [],
    [[]],
    [1.0],
    [0.0, 0.0],
    [1.0, 0.5],
    [1, 2, 3],
    ["a"],
    [True],
    [{}],
    [math.nan],
    [1.0, math.inf],
    {},
    {"a": 1},
    {"low": 1.0, "high": 2.0, "n": 3},
    {"neutral_offset": 0.0},
    {"type": "deadbeat"},
]
# Any character but surrogates (which TOML cannot hold); control characters are escaped.
_TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
_SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    _TEXT,
)
ANY_VALUE = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.from_regex(r"[a-z_]{1,8}", fullmatch=True), inner, max_size=3),
    ),
    max_leaves=6,
)


#: Integers no float can hold: the loader must name them "out of range" (once an
#: OverflowError; tests/test_fuzz_files.py keeps the minimal reproducers).
HUGE_INTEGERS = [10**400, -(10**400), 2**1024]


def nested_array(depth: int, leaf=1.0):
    v = leaf
    for _ in range(depth):
        v = [v]
    return v


def related_values(old) -> list:
    """Hostile values made from the value they replace (its sign, scale, type)."""
    out = []
    if isinstance(old, int) and not isinstance(old, bool) and abs(old) > 1.7976931348623157e308:
        # an integer no float holds (HUGE_INTEGERS, put there by an earlier mutation):
        # only the values integer arithmetic can make
        out += [-old, old + 1, old * 10, str(old), [old]]
    elif isinstance(old, (int, float)) and not isinstance(old, bool):
        out += [
            -old,
            old * 1e300,
            old * 1e-300,
            old + 1,
            old - 1,
            float(old),
            str(old),
            [old],
            {"value": old},
        ]
        if isinstance(old, int):
            out += [float(old) + 0.5, old * 10**6, old * 10**17]
        elif math.isfinite(old):
            out += [int(old), math.nextafter(old, math.inf), math.nextafter(old, -math.inf)]
    elif isinstance(old, str):
        out += [old.upper(), old + " ", old[:-1], [old], old * 2]
    elif isinstance(old, list):
        out += [
            old[:-1],
            old + old[-1:],
            old[::-1],
            old[:1],
            [old],
            old + [[]],
            {"0": old[0]} if old else {},
        ]
    elif isinstance(old, dict):
        out += [list(old.values()), {k: v for k, v in list(old.items())[:-1]}, json.dumps(old)]
    return [v for v in out if v is not None]


_WORDS = [
    "neutral",
    "slip",
    "bslip",
    "actuated",
    "exact",
    "damped",
    "geyer",
    "improved",
    "soft",
    "hard",
    "pb",
    "um_regulated",
    "event",
    "closed_form",
    "constraints",
    "vertical_force",
    "planned",
    "deadbeat",
    "running_ocp",
    "flat_roa",
    "out/x",
    "",
]


def same_type(old):
    """A value of the type of ``old``, any size or sign (the range and cross checks)."""
    if isinstance(old, bool):
        return st.just(not old)
    if isinstance(old, int):
        return st.one_of(
            st.integers(-3, 3),
            st.integers(-(10**6), 10**6),
            st.sampled_from([old - 1, old + 1, 2 * old, 10**4, 10**4 + 1]),
        )
    if isinstance(old, float):
        return st.one_of(
            st.floats(-10.0, 10.0),
            st.floats(allow_nan=False, allow_infinity=False),
            st.sampled_from(
                [
                    0.0,
                    -0.0,
                    old / 2,
                    old * 2,
                    -old,
                    old * 1e6,
                    math.pi / 2,
                    -math.pi / 2,
                    1.0,
                    5e-324,
                ]
            ),
        )
    if isinstance(old, str):
        return st.one_of(st.sampled_from(_WORDS), _TEXT)
    if isinstance(old, list):
        items = [same_type(x) for x in old[:1]] or [ANY_VALUE]
        return st.one_of(
            st.lists(items[0], max_size=max(3, len(old) + 2)),
            st.permutations(old) if old else st.just(old),
        )
    if isinstance(old, dict):
        return st.fixed_dictionaries(
            {k: st.one_of(st.just(v), same_type(v)) for k, v in old.items()}
        )
    return ANY_VALUE


@st.composite
def replacement(draw, old):
    """A value to put where ``old`` was: of its type but another size or sign (half of
    the draws), a value made from it, nan or +-inf, a special value, anything."""
    other = [
        st.sampled_from(NONFINITE),
        st.sampled_from(_SPECIAL),
        ANY_VALUE,
        # At most 150 deep: this module's TOML writer and comparison recurse (the loader's
        # own limit is tested at 400 and 2,000 by tests/test_fuzz_files.py).
        st.integers(1, 150).map(nested_array),
        st.sampled_from(HUGE_INTEGERS),
    ]
    rel = related_values(old)
    if rel:
        other.append(st.sampled_from(rel))
    if draw(st.booleans()):
        return draw(same_type(old))
    return draw(st.one_of(*other))


# -- document mutations --------------------------------------------------------------------------
UNKNOWN_KEY = st.from_regex(r"unknown_[a-z0-9_]{0,6}", fullmatch=True)
#: Keys that must be quoted in TOML (dots, spaces, any character); never a schema key.
#: Control characters included: the error message must name such a key without them.
QUOTED_KEY = (
    st.text(
        st.characters(blacklist_categories=("Cs",)),
        min_size=1,
        max_size=10,
    )
    .filter(lambda k: not _BARE.match(k))
    .map(lambda k: "?" + k)
)


def all_field_names() -> list[str]:
    """Every key name of every schema table (to add a real key in the wrong place)."""
    import dataclasses

    from slipoc import problem as P
    from slipoc import studies
    from slipoc.options import Table

    seen, names = set(), set()

    def visit(cls):
        if cls in seen:
            return
        seen.add(cls)
        for f in dataclasses.fields(cls):
            names.add(f.name)
            kind = f.metadata.get("kind")
            for k in [kind, *getattr(kind, "alternatives", ())]:
                if isinstance(k, Table):
                    visit(k.cls)

    for cls in [
        P.ModelSpec,
        P.RunningSimulation,
        P.WalkingSimulation,
        P.OutputSpec,
        *[s.options for s in studies.load_all().values()],
    ]:
        visit(cls)
    return sorted(names | {"type", "model", "simulation", "study", "output"})


@st.composite
def doc_mutation(draw, doc: dict):
    """One mutation of a parsed problem file: (kind, mutated doc, details).

    kinds: ``delete``, ``unknown`` (a key no table has), ``foreign`` (a key
    name of the schema, maybe in the wrong table), ``nonfinite`` (a number or
    array element replaced by nan or +-inf), ``replace`` (any value), ``swap``
    (two values exchanged), ``several`` (two to four of these at once).
    """
    import copy

    kind = draw(
        st.sampled_from(
            [
                "delete",
                "unknown",
                "quoted",
                "foreign",
                "nonfinite",
                "replace",
                "replace",
                "swap",
                "several",
            ]
        )
    )
    new = copy.deepcopy(doc)
    if kind == "several":
        details = []
        for _ in range(draw(st.integers(2, 4))):
            k, new, d = draw(doc_mutation(new).filter(lambda m: m[0] != "several"))
            details.append((k, d))
        return kind, new, details
    paths = all_paths(new)
    if len(paths) < 2 and kind in ("delete", "nonfinite", "replace", "swap"):
        return "none", new, ()
    if kind == "delete":
        p = draw(st.sampled_from(paths))
        del_in(new, p) if isinstance(p[-1], str) else get_in(new, p[:-1]).pop(p[-1])
        return kind, new, p
    if kind in ("unknown", "quoted", "foreign"):
        t = draw(st.sampled_from(table_paths(new)))
        name = draw(
            {
                "unknown": UNKNOWN_KEY,
                "quoted": QUOTED_KEY,
                "foreign": st.sampled_from(all_field_names()),
            }[kind]
        )
        table = get_in(new, t)
        if name in table:
            name = "unknown_" + name
        table[name] = draw(st.one_of(st.sampled_from(_SPECIAL), ANY_VALUE))
        return kind, new, t + (name,)
    if kind == "nonfinite":
        nums = [
            p
            for p in paths
            if isinstance(get_in(new, p), (int, float)) and not isinstance(get_in(new, p), bool)
        ]
        if not nums:
            return "none", new, ()
        p = draw(st.sampled_from(nums))
        set_in(new, p, draw(st.sampled_from(NONFINITE)))
        return kind, new, p
    if kind == "replace":
        p = draw(st.sampled_from(paths))
        set_in(new, p, draw(replacement(get_in(new, p))))
        return kind, new, p
    a, b = draw(st.lists(st.sampled_from(paths), min_size=2, max_size=2, unique=True))
    if a[: len(b)] == b or b[: len(a)] == a:  # one inside the other: not a swap
        return "none", new, ()
    va, vb = get_in(new, a), get_in(new, b)
    set_in(new, a, vb)
    set_in(new, b, va)
    return "swap", new, (a, b)


# -- byte mutations -------------------------------------------------------------------------------
_TOKENS = [
    b"\x00",
    b"\xff",
    b"\xc3",
    b"\xe2\x82",
    b"\r",
    b"\n",
    b"\t",
    b"=",
    b"[",
    b"]",
    b"{",
    b"}",
    b"[[",
    b"]]",
    b'"',
    b"'",
    b'"""',
    b"'''",
    b"#",
    b",",
    b".",
    b"\\",
    b"nan",
    b"inf",
    b"-inf",
    b"1e999",
    b"[model]",
    b"[study]",
    b"[simulation]",
    b"[output]",
    b"[model.x]",
    b"type = 1\n",
    b'\ntype = "slip"\n',
    b"\xef\xbb\xbf",
    b"\x7f",
    b"\n[model]\n",
    b" = ",
    b"0x10",
    b"1_000",
    b"1979-05-27",
    b"true",
    "\u00e9".encode(),
]


@st.composite
def byte_mutation(draw, data: bytes):
    """(kind, mutated bytes): a truncation, an insertion, an overwrite, a cut span or a
    duplicated line, at a random place."""
    kind = draw(st.sampled_from(["truncate", "insert", "overwrite", "cut", "dupline"]))
    n = len(data)
    at = draw(st.integers(0, n))
    chunk = draw(st.one_of(st.sampled_from(_TOKENS), st.binary(min_size=1, max_size=8)))
    if kind == "truncate":
        return kind, data[:at]
    if kind == "insert":
        return kind, data[:at] + chunk + data[at:]
    if kind == "overwrite":
        return kind, data[:at] + chunk + data[at + len(chunk) :]
    if kind == "cut":
        end = draw(st.integers(at, min(n, at + 40)))
        return kind, data[:at] + data[end:]
    lines = data.split(b"\n")
    i = draw(st.integers(0, len(lines) - 1))
    j = draw(st.integers(0, len(lines)))
    lines.insert(j, lines[i])
    return kind, b"\n".join(lines)
