"""A gait OCP as one declared table: what a problem file's ``[study]`` states.

:class:`GaitStudy` holds everything :class:`~.builder.GaitOCP` takes, declared
once (its own settings are :class:`~.settings.GaitOCPOptions`'s fields), with
the terrain, the stones and the ``[[study.cost]]`` / ``[[study.constraint]]``
catalog tables (:mod:`.catalog`). :func:`build` turns it into an OCP and
:func:`solve` solves it and replays the plan on the exact model. A bad value
is an :class:`~slipoc.options.OptionError` naming its key path; the
problem-file loader adds the file and line.

Example (the ``[study]`` table of a problem file, as the loader reads it)::

    strides = ["exact", "exact", "exact", "exact"]
    start = {y = 1.6, dx = 3.0}
    terrain = {type = "steps", segments = [[-1.0, 3.2, 0.0], [3.5, 30.0, 0.0]]}
    stones = "auto"
    [[cost]]
    type = "apex_tracking"
    speed = 3.0
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from ...options import (
    AnyOf,
    Array,
    Count,
    Number,
    OptionError,
    Schema,
    Table,
    Tagged,
    Text,
    documented,
    param,
)
from .builder import GaitOCP
from .catalog import CONSTRAINTS, COSTS, Entry, apply_catalog, tag
from .settings import GaitOCPOptions
from .solution import GaitSolution
from .terrain import Flat, PiecewiseLinear, Steps

if TYPE_CHECKING:
    from ...bslip import BSLIP
    from ...results import Run
    from ...slip import SLIP

_NAMES = ("exact", "geyer", "damped", "improved", "um", "pb")


@documented
@dataclass(frozen=True, kw_only=True)
class Start(Schema):
    """``start = {y = ..., dx = ...}``: the initial apex (running) or VLO (walking)."""

    y: float = param("Height (world frame).", Number(0.0, low_open=True), unit="m")
    dx: float = param("Forward speed.", Number(0.0), unit="m/s")
    dy: float = param("Vertical speed at a VLO (a running apex has 0).", Number(), 0.0, unit="m/s")
    x: float = param("Horizontal position.", Number(), 0.0, unit="m")


@documented
@dataclass(frozen=True, kw_only=True)
class FlatSpec(Entry):
    """``terrain = {type = "flat", height = ...}``."""

    type: str = tag("flat")

    height: float = param("Ground height.", Number(), 0.0, unit="m")

    def make(self) -> Flat:
        return Flat(self.height)


@documented
@dataclass(frozen=True, kw_only=True)
class LinearSpec(Entry):
    """``terrain = {type = "piecewise_linear", points = [[x, h], ...]}`` (x increasing)."""

    type: str = tag("piecewise_linear")

    points: tuple = param("The profile's points [x, h].", Array(Array(Number())), unit="m")

    def make(self) -> PiecewiseLinear:
        return PiecewiseLinear(self.points)


@documented
@dataclass(frozen=True, kw_only=True)
class StepsSpec(Entry):
    """``terrain = {type = "steps", segments = [[x_start, x_end, h], ...]}``: stepping stones."""

    type: str = tag("steps")

    segments: tuple = param("The stones [x_start, x_end, height].", Array(Array(Number())),
                            unit="m")  # fmt: skip
    gap_depth: float = param("Depth of a gap below the lowest stone.",
                             Number(0.0, low_open=True), 1.0, unit="m")  # fmt: skip

    def make(self) -> Steps:
        return Steps(self.segments, self.gap_depth)


TERRAINS: dict[str, type[Entry]] = {
    "flat": FlatSpec,
    "piecewise_linear": LinearSpec,
    "steps": StepsSpec,
}


@documented
@dataclass(frozen=True, kw_only=True)
class GaitStudy(GaitOCPOptions):
    """A gait OCP as a problem file states it; the OCP's own settings are GaitOCPOptions'."""

    strides: Any = param(
        "The stride count (each of `transcription`) or one transcription name per stride.",
        AnyOf(Count(200), Array(Text(_NAMES))),
    )
    start: Start = param("The initial node.", Table(Start))
    terrain: Any = param("The ground profile h(x) (default flat at 0).", Tagged(TERRAINS), None)
    stones: Any = param(
        'Stone index per stride, or "auto" (the best of `candidates` heuristic choices).',
        AnyOf(Text(("auto",)), Array(Number(0, integer=True))),
        None,
    )
    stone_margin: float = param("Least distance of a foot from a stone's edge.", Number(0.0),
                                0.0, unit="m")  # fmt: skip
    candidates: int = param('Stone assignments tried with stones = "auto".', Count(50), 3)
    cost: tuple = param("Cost terms (the catalog).", Tagged(COSTS, many=True), ())
    constraint: tuple = param("Constraints (the catalog).", Tagged(CONSTRAINTS, many=True), ())

    def to_dict(self) -> dict[str, Any]:
        """Plain dict; each cost and constraint table with its ``type``."""
        d = super().to_dict()
        d.update(cost=[c.to_dict() for c in self.cost],
                 constraint=[c.to_dict() for c in self.constraint])  # fmt: skip
        return d


#: The study key of what the builder names in its error (``InvalidParameterError.name``).
_KEYS = {
    "stones": "stones",
    "stone": "stones",
    "stone_margin": "stone_margin",
    "terrain": "terrain",
    "segments": "terrain",
    "points": "terrain",
    "gap_depth": "terrain",
    "height": "terrain",
    "stride": "strides",
    "strides": "strides",
    "map": "strides",
}


def _root(name: str) -> str:
    return str(name).split("[")[0].split(".")[0]


def build(study: GaitStudy, leg: SLIP | BSLIP) -> GaitOCP:
    """The OCP a :class:`GaitStudy` states, for the model ``leg``."""
    names = {f.name for f in fields(GaitOCPOptions)}
    options = GaitOCPOptions(**{n: getattr(study, n) for n in names})
    try:
        ocp = GaitOCP(
            leg, list(study.strides) if isinstance(study.strides, tuple) else study.strides,
            terrain=study.terrain.make() if study.terrain is not None else None,
            stones=study.stones, stone_margin=study.stone_margin, options=options,
        )  # fmt: skip
    except OptionError:
        raise
    except ValueError as e:  # a value the builder refuses (e.g. stones without Steps)
        raise OptionError(str(e), (_KEYS.get(_root(getattr(e, "name", "")), "strides"),)) from None
    s = study.start
    try:
        ocp.set_start(y=s.y, dx=s.dx, x=s.x, dy=s.dy)
    except ValueError as e:
        raise OptionError(str(e), ("start",)) from None
    apply_catalog(ocp, study.cost, study.constraint)
    return ocp


def solve(
    study: GaitStudy, leg: SLIP | BSLIP, *, dense: bool = False
) -> tuple[GaitOCP, GaitSolution, Run]:
    """``(ocp, solution, replay)``: the study's OCP solved and its plan run on the exact model."""
    ocp = build(study, leg)
    sol: GaitSolution = (
        ocp.solve_footholds(study.candidates) if study.stones == "auto" else ocp.solve()
    )
    return ocp, sol, sol.replay(dense=dense)
