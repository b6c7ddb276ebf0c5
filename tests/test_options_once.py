"""One declaration per option (issue 10): no option, default or range is written twice.

Two scans:

* every options table (the problem-file tables, every registered study's options, the
  runtime option classes they compose and every table nested in them): a field that
  two unrelated tables declare with the same name, default and allowed values is one
  option written twice. A study composes a runtime field by inheriting it or with
  ``options.field_of`` (then the two share their kind and documentation objects);
  a study-specific setting of the same name with its own meaning is listed in
  :data:`SAME_NAME_OTHER_MEANING` with the reason.
* the source of the option and study layers: a bound written as a multiple of the
  model's stiffness (``0.5 * w.k``) is a rule of the model and belongs in a ``Scaled``
  default, declared once.
"""

from __future__ import annotations

import dataclasses
import re
from itertools import combinations
from pathlib import Path

import pytest

from slipoc import problem as P
from slipoc import studies
from slipoc.control.deadbeat import DeadbeatOptions
from slipoc.control.flat import FlatControlOptions
from slipoc.control.walking import EnergyRegulatorOptions, TouchdownPolicyOptions
from slipoc.models.inputs import InputBounds
from slipoc.ocp.flat_qp import FlatQPOptions
from slipoc.ocp.multiple_shooting import OCPWeights, RunningOCPOptions, TrackingWeights
from slipoc.ocp.walking import WalkingOCPOptions
from slipoc.options import MISSING, Count, Scaled, Schema, Table, documented, field_of, param

ROOT = Path(__file__).resolve().parents[1]

RUNTIME = [
    DeadbeatOptions,
    InputBounds,
    RunningOCPOptions,
    OCPWeights,
    TrackingWeights,
    WalkingOCPOptions,
    TouchdownPolicyOptions,
    EnergyRegulatorOptions,
    FlatQPOptions,
    FlatControlOptions,
]

#: Field names that tables use for different things (so equal defaults are no duplicate).
SAME_NAME_OTHER_MEANING = {
    "n_strides": "the strides of each study's own runs",
    "n_steps": "the steps in a row each walking study counts as stable",
    "dense": "whether a simulation or a study's exact run records dense samples",
    "example": "each walking figure's own example run",
    "energies": "each walking figure's energy levels (Shahbazi 2017 Figs. 9 and 10)",
    "vlo_height": "each walking figure's grid of initial VLO heights",
    "target_height": "each flat study's target apex (Chen 2020 s.IV)",
    "target_speed": "each flat study's target apex (Chen 2020 s.IV)",
    "apex_height": "each flat study's initial apex",
    "apex_speed": "each flat study's initial apex",
    "tol": "each solver's own tolerance (the deadbeat Newton's, the QP solver's)",
    "weight": "each gait-OCP cost term's own weight, in its term's unit (1/s, 1/J)",
}


def tables():
    roots = [P.Problem] + [st.options for st in studies.load_all().values()] + RUNTIME
    seen: list = []

    def visit(cls):
        if cls in seen:
            return
        seen.append(cls)
        for f in dataclasses.fields(cls):
            kind = f.metadata["kind"]
            for k in (kind, *getattr(kind, "alternatives", ())):
                if isinstance(k, Table):
                    visit(k.cls)
                for sub in getattr(k, "choices", {}).values() if hasattr(k, "many") else ():
                    visit(sub)

    for cls in roots:
        visit(cls)
    return seen


def same_declaration(f, g) -> bool:
    """Whether ``g`` is ``f`` (inherited) or takes it by reference (options.field_of)."""
    return f is g or (
        f.metadata["kind"] is g.metadata["kind"] and f.metadata["doc"] is g.metadata["doc"]
    )


def written_twice(classes) -> list[str]:
    found = []
    for a, b in combinations(classes, 2):
        fa = {f.name: f for f in dataclasses.fields(a)}
        for g in dataclasses.fields(b):
            f = fa.get(g.name)
            if f is None or same_declaration(f, g) or g.name in SAME_NAME_OTHER_MEANING:
                continue
            if (
                f.default is not MISSING
                and f.default == g.default
                and f.metadata["kind"].describe() == g.metadata["kind"].describe()
            ):
                found.append(
                    f"{a.__name__}.{f.name} and {b.__name__}.{g.name}: the same "
                    f"option written twice (default {f.default!r})"
                )
    return found


def test_no_option_is_declared_twice():
    found = written_twice(tables())
    assert not found, "\n".join(found)


def test_the_scan_finds_an_option_written_again():
    @documented
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Again(Schema):
        """A study that writes the deadbeat iteration limit again."""

        max_iter: int = param("Newton iterations.", Count(1000), 30)

    @documented
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class ByReference(Schema):
        """A study that takes it by reference."""

        max_iter: int = field_of(DeadbeatOptions, "max_iter")

    assert written_twice([DeadbeatOptions, Again]) != []
    assert written_twice([DeadbeatOptions, ByReference]) == []


def test_every_model_dependent_default_is_a_rule():
    rules = [f for cls in RUNTIME for f in dataclasses.fields(cls) if isinstance(f.default, Scaled)]
    names = {(f.default.of, f.default.factors) for f in rules}
    assert ("k", (0.5, 5.0)) in names and ("k", (0.5, 10.0)) in names
    assert ("k", (0.5, 2.0)) in names


#: A non-zero number times the model's stiffness or rest length, closed by "," or ")":
#: a bound (``0 * k`` is a zero of k's type, no bound).
MULTIPLE_OF_MODEL = re.compile(
    r"(?<![\w.])(?!0(?:\.0*)?\s*\*)\d+(?:\.\d+)?\s*\*\s*(?:\w+\.)?(?:k|l0)\b\s*[,)]"
)


@pytest.mark.parametrize(
    "path",
    sorted(
        [
            *(ROOT / "slipoc" / "studies").glob("*.py"),
            *(ROOT / "slipoc" / "control").glob("*.py"),
            ROOT / "slipoc" / "ocp" / "walking.py",
            ROOT / "slipoc" / "ocp" / "multiple_shooting.py",
            ROOT / "slipoc" / "problem.py",
        ]
    ),
    ids=lambda p: p.name,
)
def test_no_bound_is_written_as_a_multiple_of_the_model(path):
    hits = [
        f"{path.name}:{i}: {line.strip()}"
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if MULTIPLE_OF_MODEL.search(line) and not line.lstrip().startswith("#")
    ]
    assert not hits, "a model rule written by hand (declare it as a Scaled default):\n" + "\n".join(
        hits
    )


def test_the_source_scan_can_fail():
    assert MULTIPLE_OF_MODEL.search("kb = (0.5 * w.k, 10.0 * w.k)")
    assert MULTIPLE_OF_MODEL.search("rb = (0.8 * leg.l0, leg.l0)")
    assert not MULTIPLE_OF_MODEL.search("E = 0.5 * k * x**2")
    assert not MULTIPLE_OF_MODEL.search('{"k_t": 0 * k, "b_t": 0 * k}')
