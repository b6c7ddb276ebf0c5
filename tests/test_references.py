"""The repository stands on its own: its references are inside it, papers are named by author.

docs/references.md cites every paper slipoc implements or compares with. These tests keep that
true:

(a) no tracked file points outside the repository, to the folder of paper texts slipoc was
    developed from (the shared folder beside the checkout, or its seeds subfolder);
(b) every author-year citation in docs/*.md and README.md has its entry in docs/references.md;
(c) documents name the papers by first author and year, not by the older internal labels
    ``seed000``, ``seed001``, ``seed003``: such a label may only appear as part of a code or file
    name (``problems/ankarali2010_fig3.toml``, ``slipoc.grids.seed000_grid``) inside code (backticks
    or a code block), in the generated parts of docs/problem-files.md and in the table of
    docs/references.md that maps the labels to the papers;
(d) every test that docs/references.md names exists.

Each rule is a function of text, exercised on examples that break it, so a broken rule cannot
pass silently.
"""

from __future__ import annotations

import pathlib
import re
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
REFERENCES = DOCS / "references.md"

# -- (a) no pointer outside the repository -------------------------------------------------------
# Written split so that this file does not itself hold the pointers it looks for.
PARENT, SHARED, SEEDS = "..", "shared", "seeds"
OUTSIDE = (f"{PARENT}/{SHARED}", f"{SHARED}/{SEEDS}")

#: Lines that still point outside and that the author of this test may not edit: ``(file, exact
#: line text)``. Only that line is exempt; any other pointer in the same file fails.
KNOWN_OUTSIDE_POINTERS: set = set()  # none left: every file cites docs/references.md


def outside_pointers(files: dict[str, bytes], exempt=frozenset()) -> list[tuple[str, int, str]]:
    """``(file, line number, line)`` of every line of ``files`` that points outside."""
    found = []
    for name, data in files.items():
        if not any(p.encode() in data for p in OUTSIDE):
            continue
        for i, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
            if any(p in line for p in OUTSIDE) and (name, line.strip()) not in exempt:
                found.append((name, i, line.strip()))
    return found


def _tracked() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [p for p in out.stdout.decode().split("\0") if p]


def test_the_outside_pointer_rule_finds_pointers():
    files = {
        "a.md": f"see {OUTSIDE[0]}/{SEEDS}/README.md\nfine\n".encode(),
        "b.py": f"x = 1  # {OUTSIDE[1]}\n".encode(),
        "c.txt": b"nothing here",
        "d.png": b"\x89PNG\x00" + OUTSIDE[0].encode() + b"\x00",
    }
    assert [(f, n) for f, n, _ in outside_pointers(files)] == [
        ("a.md", 1),
        ("b.py", 1),
        ("d.png", 1),
    ]
    exempt = {("a.md", f"see {OUTSIDE[0]}/{SEEDS}/README.md")}
    assert [f for f, _, _ in outside_pointers(files, exempt)] == ["b.py", "d.png"]
    # An exemption is for its exact line only.
    assert outside_pointers(
        {"a.md": f"see {OUTSIDE[0]}/{SEEDS}/README.md, twice\n".encode()}, exempt
    )


def test_no_tracked_file_points_outside_the_repository():
    this = pathlib.Path(__file__).resolve().relative_to(ROOT).as_posix()
    files = {}
    for name in _tracked():
        path = ROOT / name
        if name == this or not path.is_file():
            continue
        files[name] = path.read_bytes()
    found = outside_pointers(files, KNOWN_OUTSIDE_POINTERS)
    assert not found, "files point outside the repository (cite docs/references.md instead):\n" + (
        "\n".join(f"{f}:{n}: {line}" for f, n, line in found)
    )


# -- (b) author-year citations have their entry ---------------------------------------------------
LETTER = r"[^\W\d_]"
#: ``### Surname YEAR`` headings of docs/references.md.
LABEL = re.compile(rf"^### ({LETTER}[\w'-]*) ((?:19|20)\d{{2}})\s*$", re.M)
#: A capitalised word, optional co-authors ("et al.", "& Orin", ", Seyfarth & Blickhan"), a year
#: (possibly in parentheses); whitespace may include line breaks.
CITATION = re.compile(
    rf"\b(?P<name>[A-Z]{LETTER}+)"
    rf"(?P<co>(?:\s+et\s+al\.|,?\s+(?:&|and)\s+[A-Z]{LETTER}+|,\s+[A-Z]{LETTER}+)*)"
    r"\s+\(?(?P<year>(?:19|20)\d{2})\b"
)


def reference_labels(text: str) -> set[str]:
    return {f"{m.group(1)} {m.group(2)}" for m in LABEL.finditer(text)}


def citations(text: str, surnames: set[str]) -> set[str]:
    """``"Surname YEAR"`` of every citation in ``text``.

    A citation is a known surname followed by a year ("Ankarali 2010", "Geyer, Seyfarth &
    Blickhan 2005", "Arslan & Saranli (2012)"), or any name with co-authors and a year
    ("Doe et al. 2019", "Doe & Roe 2019"), which is a citation of a paper whatever its author.
    """
    found = set()
    for m in CITATION.finditer(text):
        co = m.group("co")
        if m.group("name") in surnames or "et al." in co or "&" in co or " and " in co:
            found.add(f"{m.group('name')} {m.group('year')}")
    return found


def test_the_citation_rule_finds_citations():
    labels = {"Geyer 2005", "Wensing 2013", "Ankarali 2010"}
    surnames = {label.split()[0] for label in labels}
    text = (
        "as Geyer et al. 2005 shows; Wensing & Orin (2013); Geyer, Seyfarth &\nBlickhan 2005; "
        "Ankarali\n2010's map; Geyer 2006 (wrong year); Doe et al. 2019; Roe and Poe 2001; "
        "December 2016 and Table 2 are no citations"
    )
    assert citations(text, surnames) == {
        "Geyer 2005",
        "Wensing 2013",
        "Ankarali 2010",
        "Geyer 2006",
        "Doe 2019",
        "Roe 2001",
    }
    assert citations(text, surnames) - labels == {"Geyer 2006", "Doe 2019", "Roe 2001"}
    assert reference_labels("## Papers\n\n### Geyer 2005\n\ntext\n### Wächter 2006\n") == {
        "Geyer 2005",
        "Wächter 2006",
    }


def test_every_author_year_citation_is_in_the_references():
    labels = reference_labels(REFERENCES.read_text(encoding="utf-8"))
    # The papers the docs cite today; the references may list more.
    assert {
        "Ankarali 2010",
        "Shahbazi 2017",
        "Chen 2020",
        "Geyer 2005",
        "Seyfarth 2002",
        "Wensing 2013",
        "Arslan 2012",
    } <= labels
    surnames = {label.split()[0] for label in labels}
    missing = []
    for path in [*sorted(DOCS.glob("*.md")), ROOT / "README.md"]:
        for cite in sorted(citations(path.read_text(encoding="utf-8"), surnames) - labels):
            missing.append(f"{path.relative_to(ROOT)}: {cite}")
    assert not missing, "citations without an entry (### Surname YEAR) in docs/references.md:\n" + (
        "\n".join(missing)
    )


# -- (c) no internal paper labels in the documents ------------------------------------------------
#: An internal label. Glued to a name character on either side (``seed000_grid``,
#: ``theta_to_seed003``, ``flat.SEED003``) it is part of a code or file name; on its own
#: (``seed000``, ``seed000's``, ``seed000 (13)``) it names a paper.
LABEL_WORD = re.compile(r"seed00[013]", re.I)
NAME_BEFORE = re.compile(r"[\w/.]$")
NAME_AFTER = re.compile(r"^\w")
#: Regions (``<!-- BEGIN name ... -->`` to ``<!-- END name``) exempt in one file each: generated
#: text (tests compare it with what the code generates) and the label table of the references.
EXEMPT_REGIONS = {
    "problem-files.md": ("schema_reference()", "study_reference()"),
    "references.md": ("internal labels",),
}


def _blank(text: str, start: int, end: int) -> str:
    """``text`` with ``[start, end)`` replaced by spaces (newlines kept: line numbers hold)."""
    return text[:start] + re.sub(r"[^\n]", " ", text[start:end]) + text[end:]


def _without_exempt_regions(name: str, text: str) -> str:
    for region in EXEMPT_REGIONS.get(name, ()):
        for m in re.finditer(r"^<!-- BEGIN " + re.escape(region) + r".*$", text, re.M):
            rest = text[m.end() :]
            # The region ends at its END marker, or (marker lost) at the next level-2 heading.
            ends = [
                e.start()
                for e in (
                    re.search(r"^<!-- END " + re.escape(region), rest, re.M),
                    re.search(r"^## ", rest, re.M),
                )
                if e
            ]
            text = _blank(text, m.start(), m.end() + (min(ends) if ends else len(rest)))
    return text


def _code_spans(text: str) -> list[tuple[int, int]]:
    """``(start, end)`` of fenced blocks, indented blocks and inline code spans."""
    spans = [
        (m.start(), m.end())
        for m in re.finditer(r"^[ \t]*```.*?^[ \t]*```[^\n]*$", text, re.M | re.S)
    ]
    for m in re.finditer(r"(?:^|\n\n)((?:(?: {4}|\t)[^\n]*(?:\n|$))+)", text):
        spans.append((m.start(1), m.end(1)))  # a paragraph whose every line is indented
    masked = text
    for a, b in spans:
        masked = _blank(masked, a, b)
    for para in re.finditer(
        r"(?:[^\n]|\n(?![ \t]*\n))+", masked
    ):  # inline spans stay in a paragraph
        for m in re.finditer(r"`[^`]*`", para.group(0)):
            spans.append((para.start() + m.start(), para.start() + m.end()))
    return spans


def internal_labels(name: str, text: str) -> list[tuple[int, str]]:
    """``(line number, line)`` of every use of an internal paper label that breaks rule (c)."""
    text = _without_exempt_regions(name, text)
    code = _code_spans(text)
    bad = []
    for m in LABEL_WORD.finditer(text):
        glued = bool(NAME_BEFORE.search(text[: m.start()]) or NAME_AFTER.search(text[m.end() :]))
        in_code = any(a <= m.start() < b for a, b in code)
        if not (glued and in_code):
            line = text.count("\n", 0, m.start()) + 1
            bad.append((line, text.splitlines()[line - 1].strip()))
    return bad


def test_the_internal_label_rule_finds_labels():
    ok = (
        "Run `slipoc solve problems/seed000_fig3.toml`, see `slipoc.grids.seed000_grid` and\n"
        "`theta_to_seed003` or `slipoc.control.flat.SEED003`.\n\n"
        "```bash\nslipoc solve problems/seed001_fig9.toml\n```\n\n"
        "Text.\n\n    slipoc solve problems/seed001_fig10.toml\n\nAnkarali 2010 (13).\n"
    )
    assert internal_labels("maps.md", ok) == []
    for bad in (
        "As seed000 shows.",
        "seed001's map",
        "(seed003 (1))",
        "the `seed000` map",
        "see problems/seed000_fig3.toml outside code",
        "SEED003 is the case",
        "seed000.",
        "```\nthe seed001 map\n```",
    ):
        assert internal_labels("maps.md", bad), bad
    region = (
        "<!-- BEGIN schema_reference() (generated) -->\n| seed000 (15) |\n"
        "<!-- END schema_reference() -->\nseed001 after it\n"
    )
    assert [n for n, _ in internal_labels("problem-files.md", region)] == [4]
    assert [n for n, _ in internal_labels("maps.md", region)] == [2, 4]  # exempt in one file only
    lost_end = "<!-- BEGIN study_reference() -->\nseed000 (13)\n\n## Next\nseed003\n"
    assert [n for n, _ in internal_labels("problem-files.md", lost_end)] == [5]
    labels = (
        "<!-- BEGIN internal labels -->\n| seed000 | Ankarali 2010 |\n<!-- END internal labels -->"
    )
    assert internal_labels("references.md", labels) == []
    assert internal_labels("control.md", labels)


def test_documents_name_papers_by_author_and_year():
    bad = []
    for path in sorted(DOCS.glob("*.md")):
        for line, text in internal_labels(path.name, path.read_text(encoding="utf-8")):
            bad.append(f"docs/{path.name}:{line}: {text}")
    assert not bad, (
        "name papers by first author and year (docs/references.md), not seed000/"
        "seed001/seed003:\n" + "\n".join(bad)
    )


# -- (d) the tests that docs/references.md names exist --------------------------------------------
def test_the_tests_named_in_the_references_exist():
    text = REFERENCES.read_text(encoding="utf-8")
    named = set(re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", text))
    assert len(named) >= 20
    missing = []
    for file, test in sorted(named):
        path = ROOT / file
        if not path.is_file() or not re.search(rf"^def {test}\(", path.read_text(), re.M):
            missing.append(f"{file}::{test}")
    assert not missing, "docs/references.md names tests that do not exist:\n" + "\n".join(missing)
