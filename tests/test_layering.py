"""The import contract: no module of slipoc imports a layer above its own.

The layers are README.md's "Architecture" section, bottom up; every import
statement of every module under ``slipoc/`` counts (module level, inside a
function or a method, under ``if TYPE_CHECKING``, relative or absolute,
``from package import submodule`` resolved to the submodule, and
``importlib.import_module("slipoc...")`` with a literal name). A module may
import its own layer and the layers below it. The upward imports that are
accepted are :data:`ALLOWED`, each with its reason, and the README lists the
same ones with the same reasons; an exception that no longer occurs is an
error too, so the list only shrinks. A new module must be placed in
:data:`LAYERS` (and in the README's list) before the test passes.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "slipoc"

#: The layers, bottom up: (name, modules). An entry names a module or a package
#: (then every module under it); the longest matching entry decides a module's layer.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    (
        "base",
        (
            "slipoc.errors",
            "slipoc.validation",
            "slipoc.conventions",
            "slipoc.options",
            "slipoc._toml",
            "slipoc.results",
            "slipoc.progress",
            "slipoc.transaction",
            "slipoc._manifest",
            "slipoc._version",
            "slipoc._deprecation",
        ),
    ),
    ("models", ("slipoc.models",)),
    ("codegen", ("slipoc.codegen",)),
    ("sim", ("slipoc.sim",)),
    ("maps", ("slipoc.maps",)),
    (
        "facades",
        (
            "slipoc.slip",
            "slipoc.bslip",
            "slipoc.actuated_slip",
            "slipoc._common",
            "slipoc.periodic",
            "slipoc.analysis",
        ),
    ),
    ("rows", ("slipoc.rows", "slipoc.grids")),
    ("ocp", ("slipoc.ocp",)),
    ("control", ("slipoc.control",)),
    # control/tracking_error.py is the deprecated alias of closed_loop.tracking_error.
    ("closed_loop", ("slipoc.closed_loop", "slipoc.control.tracking_error")),
    ("viability", ("slipoc.viability",)),
    ("export", ("slipoc.export",)),
    ("studies", ("slipoc.studies", "slipoc.plotting", "slipoc.animation", "slipoc.figures")),
    (
        "front end",
        (
            "slipoc",
            "slipoc.__main__",
            "slipoc.problem",
            "slipoc.cli",
            "slipoc.solve",
            "slipoc.output",
        ),
    ),
]

#: Accepted upward imports: (importer, imported) -> reason. README.md lists the same.
ALLOWED: dict[tuple[str, str], str] = {}


# -- the checker ----------------------------------------------------------------------


@dataclass(frozen=True)
class Import:
    """One import: ``importer`` (in ``path``, at ``line``) imports ``imported``."""

    path: str
    line: int
    importer: str
    imported: str


def modules(root: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Every module under ``root/package``: dotted name -> (file, is a package's __init__)."""
    found = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        found[".".join(parts)] = (path, is_pkg)
    return found


def _known(name: str, known) -> str:
    """``name`` itself if it is a module of ours, else its longest prefix that is."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in known:
            return candidate
        parts.pop()
    return name


def _literal_import_module(node: ast.Call) -> str | None:
    """The module named by ``importlib.import_module("x")`` / ``__import__("x")``, if literal."""
    f = node.func
    name = f.attr if isinstance(f, ast.Attribute) else (f.id if isinstance(f, ast.Name) else "")
    if name not in ("import_module", "__import__") or not node.args:
        return None
    arg = node.args[0]
    if (
        isinstance(arg, ast.Constant)
        and isinstance(arg.value, str)
        and not arg.value.startswith(".")
    ):
        return arg.value
    return None


def collect_imports(root: Path, package: str = PACKAGE) -> list[Import]:
    """Every import of one of ``package``'s modules by another, wherever it is written."""
    known = modules(root, package)
    found = []
    for importer, (path, is_pkg) in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        here = importer.split(".") if is_pkg else importer.split(".")[:-1]
        rel = path.relative_to(root).as_posix()
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    assert node.level <= len(here), (
                        f"{rel}:{node.lineno}: relative import beyond the top-level package"
                    )
                    base = here[: len(here) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                # ``from pkg import sub`` imports the submodule pkg.sub when there is one.
                targets = [
                    f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names
                ]
            elif isinstance(node, ast.Call):
                literal = _literal_import_module(node)
                targets = [literal] if literal else []
            for t in targets:
                if t == package or t.startswith(package + "."):
                    found.append(Import(rel, node.lineno, importer, _known(t, known)))
    return found


def layer_of(module: str, layers=LAYERS) -> int | None:
    """Index of ``module``'s layer in ``layers`` (the longest matching entry), or None."""
    best, rank = -1, None
    for i, (_, entries) in enumerate(layers):
        for e in entries:
            if (module == e or module.startswith(e + ".")) and len(e) > best:
                best, rank = len(e), i
    return rank


def check(imports: list[Import], known, layers=LAYERS, allowed=ALLOWED) -> list[str]:
    """Problems: unplaced modules, upward imports not in ``allowed``, stale exceptions."""
    problems = [
        f"{known[m][0]}: module {m} is in no layer; add it to LAYERS in "
        f"tests/test_layering.py and to README.md's architecture section"
        for m in sorted(known)
        if layer_of(m, layers) is None
    ]
    used = set()
    for imp in sorted(imports, key=lambda i: (i.path, i.line, i.imported)):
        a, b = layer_of(imp.importer, layers), layer_of(imp.imported, layers)
        if a is None or b is None or b <= a:
            continue
        if (imp.importer, imp.imported) in allowed:
            used.add((imp.importer, imp.imported))
            continue
        problems.append(
            f"{imp.path}:{imp.line}: {imp.importer} ({layers[a][0]}) imports "
            f"{imp.imported} ({layers[b][0]}), a higher layer"
        )
    for pair in sorted(set(allowed) - used):
        problems.append(
            f"allowed exception {pair[0]} -> {pair[1]} no longer occurs: remove "
            f"it from ALLOWED and from README.md's architecture section"
        )
    return problems


# -- the README's list ------------------------------------------------------------------


def architecture_section(readme: str) -> str:
    m = re.search(r"^## Architecture\n(.*?)(?=^## )", readme, re.S | re.M)
    assert m, "README.md has no '## Architecture' section"
    return m.group(1)


def _items(section: str, start: str) -> list[str]:
    """The list items starting with the regex ``start``, continuation lines joined."""
    items, current = [], None
    for line in section.splitlines():
        if re.match(start, line):
            current = [line.strip()]
            items.append(current)
        elif current is not None and line.startswith(" ") and line.strip():
            current.append(line.strip())
        else:
            current = None
    return [" ".join(i) for i in items]


def readme_layers(section: str) -> list[tuple[str, set[str]]]:
    """The numbered layer list: ``N. **name** (`file.py`, `package/`): text``."""
    out = []
    for item in _items(section, r"^\d+\. \*\*"):
        m = re.match(r"\d+\. \*\*(.+?)\*\* \(([^)]*)\)", item)
        assert m, f"README.md layer item {item[:60]!r} is not 'N. **name** (`module`, ...)'"
        out.append((m.group(1), set(re.findall(r"`([^`]+)`", m.group(2)))))
    return out


def readme_exceptions(section: str) -> dict[tuple[str, str], str]:
    """The exception list: ``- `importer` -> `imported`: reason``."""
    out = {}
    for item in _items(section, r"^- `"):
        m = re.match(r"- `([\w.]+)` -> `([\w.]+)`: (.+)$", item)
        if m:
            out[(m.group(1), m.group(2))] = m.group(3).rstrip(".")
    return out


def _readme_names(entries) -> set[str]:
    """How the README names LAYERS entries: ``slipoc.sim`` -> ``sim/``, ``slipoc.cli`` ->
    ``cli.py``, the package itself -> ``__init__.py``."""
    names = set()
    for e in entries:
        rest = e.split(".")[1:]
        if not rest:
            names.add("__init__.py")
        elif (ROOT / PACKAGE / Path(*rest)).is_dir():
            names.add("/".join(rest) + "/")
        else:
            names.add("/".join(rest) + ".py")
    return names


# -- the tests ----------------------------------------------------------------------------


def test_no_module_imports_a_higher_layer():
    known = modules(ROOT, PACKAGE)
    problems = check(collect_imports(ROOT), known)
    for p in problems:
        print(p)
    assert not problems, "import contract broken:\n" + "\n".join(problems)


def test_the_readme_lists_the_same_layers_and_exceptions():
    section = architecture_section((ROOT / "README.md").read_text(encoding="utf-8"))
    layers = readme_layers(section)
    assert [n for n, _ in layers] == [n for n, _ in LAYERS], (
        "README.md's layer list (names, bottom up) differs from LAYERS"
    )
    for (name, listed), (_, entries) in zip(layers, LAYERS, strict=True):
        assert listed == _readme_names(entries), (
            f"layer {name}: README.md lists {sorted(listed)}, LAYERS {sorted(entries)}"
        )
    listed = readme_exceptions(section)
    assert set(listed) == set(ALLOWED), (
        f"README.md lists the exceptions {sorted(listed)}, the test {sorted(ALLOWED)}"
    )
    for pair, reason in ALLOWED.items():
        assert listed[pair] == reason, (
            f"{pair}: README.md gives {listed[pair]!r}, the test {reason!r}"
        )


def test_no_module_is_in_two_layers():
    entries = [e for _, es in LAYERS for e in es]
    assert sorted(e for e in entries if entries.count(e) > 1) == []


# -- the checker can fail ------------------------------------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


SYNTHETIC_LAYERS = [("low", ("pkg.low", "pkg.util")), ("high", ("pkg.high", "pkg"))]


def test_the_checker_flags_upward_imports_wherever_they_are_written(tmp_path):
    root = _tree(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/util.py": "import json\n",
            "pkg/high/__init__.py": "VALUE = 1\n",
            "pkg/high/top.py": "from ..low import base\n",  # downward: fine
            "pkg/low/__init__.py": "",
            "pkg/low/base.py": (
                "from . import sibling\n"  # same layer: fine
                "from .. import util\n"  # same layer: fine
                "def f():\n"
                "    from ..high import top\n"  # line 4: in a function
                "    return top\n"
                "class C:\n"
                "    def m(self):\n"
                "        import pkg.high.top as t\n"  # line 8: in a method
                "        return t\n"
                "from pkg.high import VALUE\n"  # line 10: a name of pkg.high
                "import importlib\n"
                "mod = importlib.import_module('pkg.high.top')\n"  # line 12: dynamic, literal
            ),
            "pkg/low/sibling.py": "from pkg import util\n",
        },
    )
    known = modules(root, "pkg")
    imports = collect_imports(root, "pkg")
    problems = check(imports, known, SYNTHETIC_LAYERS, {})
    assert [p.split(": ")[0] for p in problems] == [
        "pkg/low/base.py:4",
        "pkg/low/base.py:8",
        "pkg/low/base.py:10",
        "pkg/low/base.py:12",
    ]
    assert "pkg.low.base (low) imports pkg.high.top (high)" in problems[0]
    assert "imports pkg.high (high)" in problems[2]
    # An allowed pair is accepted, and reported once it no longer occurs.
    allowed = {("pkg.low.base", "pkg.high.top"): "a reason", ("pkg.low.base", "pkg"): "stale"}
    problems = check(imports, known, SYNTHETIC_LAYERS, allowed)
    assert [p.split(": ")[0] for p in problems] == [
        "pkg/low/base.py:10",
        "allowed exception pkg.low.base -> pkg no longer occurs",
    ]


def test_the_checker_refuses_a_module_in_no_layer(tmp_path):
    root = _tree(tmp_path, {"pkg/__init__.py": "", "pkg/low.py": "", "pkg/new.py": ""})
    problems = check(
        collect_imports(root, "pkg"),
        modules(root, "pkg"),
        [("low", ("pkg.low",)), ("high", ("pkg",))],
        {},
    )
    assert problems == []  # "pkg" covers pkg.new
    problems = check([], modules(root, "pkg"), [("low", ("pkg.low",))], {})
    assert (
        len(problems) == 2
        and "module pkg is in no layer" in problems[0]
        and "module pkg.new is in no layer" in problems[1]
    )


def test_the_readme_parser_reads_wrapped_items():
    section = (
        "text\n\n1. **base** (`errors.py`, `a/`,\n   `more.py`): generic, see "
        "`sim/engine.py`.\n2. **top** (`cli.py`): the rest\n\nAllowed exceptions:\n\n"
        "- `slipoc.a` -> `slipoc.b`: a reason\n  that wraps.\n- not an exception\n"
    )
    assert readme_layers(section) == [("base", {"errors.py", "a/", "more.py"}), ("top", {"cli.py"})]
    assert readme_exceptions(section) == {("slipoc.a", "slipoc.b"): "a reason that wraps"}


@pytest.mark.parametrize(
    "module, layer",
    [
        ("slipoc.sim.engine", "sim"),
        ("slipoc.sim", "sim"),
        ("slipoc", "front end"),
        ("slipoc.errors", "base"),
        ("slipoc.export.catalog", "export"),
        ("slipoc.ocp.multiple_shooting", "ocp"),
        ("slipoc.plotting", "studies"),
    ],
)
def test_layer_of(module, layer):
    assert LAYERS[layer_of(module)][0] == layer
