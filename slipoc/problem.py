"""Problem files: the TOML schema as documented dataclasses, loading and validation.

A problem file is ``[model]`` (:class:`ModelSpec`), a ``[simulation]`` or a ``[study]``
(a registered :class:`slipoc.studies.StudyType` and its options class, :class:`StudySpec`),
and ``[output]`` (:class:`OutputSpec`); docs/problem-files.md, generated from the classes,
is the reference. :func:`load` and the classes' constructors validate through the same
declarations (:mod:`slipoc.options`), so a file and Python code are checked alike; every
error is a :class:`~slipoc.errors.ProblemFileError` with the dotted key path (``model.k``,
``simulation.terrain[2]``) and, from a file, its line. :func:`load` refuses anything but a
regular UTF-8 text file of at most :data:`MAX_FILE_BYTES` (1 MiB) before reading it.

>>> p = loads('''
... [model]
... type = "slip"
... m = 1.0
... k = 1000.0
... l0 = 1.0
... [simulation]
... apex_height = 1.3
... apex_speed = 3.0
... n_strides = 2
... touchdown_angle = "neutral"
... ''')
>>> p.model.k, p.simulation.touchdown_angle
(1000.0, 'neutral')
>>> loads(p.to_toml()) == p
True
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import tomllib
from collections.abc import Callable
from dataclasses import Field, dataclass, fields, replace
from typing import Any, ClassVar

from . import studies
from ._toml import _KeyLines, _line_for, _write_table  # tests reach slipoc.problem._KeyLines
from .actuated_slip import ActuatedSLIP
from .bslip import BSLIP
from .errors import ProblemFileError
from .models.actuated import TAKEOFF_CONDITIONS
from .models.params import SpringLegSpec
from .options import (
    AnyOf,
    Flag,
    KeyParts,
    Never,
    Number,
    OptionError,
    Refusals,
    Schema,
    Table,
    Tagged,
    Text,
    _dotted,
    _Kind,
    documented,
    param,
    reference,
)
from .slip import SLIP
from .studies import SweepSpec
from .studies.simulation import (
    NeutralOffset,
    RunningSimulation,
    WalkingSimulation,
    touchdown_angles,
)

__all__ = [
    "Problem",
    "ModelSpec",
    "RunningSimulation",
    "WalkingSimulation",
    "NeutralOffset",
    "OutputSpec",
    "StudySpec",
    "load",
    "loads",
    "schema_reference",
    "study_reference",
    "generated_docs",
    "update_docs",
    "MODEL_TYPES",
    "MAX_FILE_BYTES",
]


MODEL_TYPES = ("slip", "bslip", "actuated")


@dataclass(frozen=True, kw_only=True)
class _ModelType(Schema):
    type: str = param(
        'The model: "slip" is the damped monopedal SLIP for running '
        '(Ankarali 2010), "bslip" the bipedal SLIP for walking (Shahbazi 2017), "actuated" '
        "the actuated differentially flat SLIP (Chen 2020; keys m, k, l0, g, "
        "w_max, takeoff).",
        Text(MODEL_TYPES),
    )


@documented
@dataclass(frozen=True, kw_only=True)
class ModelSpec(SpringLegSpec, _ModelType):
    """``[model]``: which model and its parameters (checked before anything runs); the
    spring-leg parameters are :class:`~slipoc.models.params.SpringLegSpec`'s fields."""

    w_max: float | None = param(
        "Actuated model only: bound on the swing-leg angular speed (default 2 pi).",
        Number(0.0, low_open=True),
        None,
        unit="rad/s",
    )
    takeoff: str | None = param(
        'Actuated model only: the take-off condition, "vertical_force" (default, Chen 2020 '
        'S_TO), "axial_force" or "planned".',
        Text(TAKEOFF_CONDITIONS),
        None,
    )

    def _cross(self) -> Refusals:
        for key in ("b", "zeta0") if self.type == "actuated" else ("w_max", "takeoff"):
            if getattr(self, key) is not None:
                which = (
                    "the actuated model has no damper"
                    if self.type == "actuated"
                    else 'only model.type = "actuated" has it'
                )
                yield (key,), f"not a key of model.type = {json.dumps(self.type)}: {which}"
        if self.type != "actuated":
            yield from super()._cross()

    def build(self) -> SLIP | BSLIP | ActuatedSLIP:
        """The :class:`~slipoc.SLIP`, :class:`~slipoc.BSLIP` or :class:`~slipoc.ActuatedSLIP`."""
        if self.type == "actuated":
            kw = {k: getattr(self, k) for k in ("w_max", "takeoff") if getattr(self, k) is not None}
            return ActuatedSLIP(m=self.m, k=self.k, l0=self.l0, g=self.g, **kw)
        cls = SLIP if self.type == "slip" else BSLIP
        return cls(m=self.m, k=self.k, l0=self.l0, b=self.damping, g=self.g)

    def describe(self) -> dict[str, Any]:
        """The parameters used, as results.json's ``model`` table."""
        out: dict[str, Any] = {"type": self.type, "m": self.m, "k": self.k, "l0": self.l0}
        if self.type == "actuated":
            leg = self.build()
            assert isinstance(leg, ActuatedSLIP)  # model.type = "actuated" builds one
            out.update(g=self.g, w_max=leg.w_max, takeoff=leg.takeoff)
        else:
            out.update(b=self.damping, zeta0=self.damping_ratio, g=self.g)
        out["collapse_length"] = self.collapse_length
        return out


@documented
@dataclass(frozen=True, kw_only=True)
class OutputSpec(Schema):
    """``[output]``: where results go and which files are written."""

    dir: str | None = param(
        "Output folder, relative to the working directory (default "
        "out/<problem file stem>); the command's --out overrides it.",
        Text(),
        None,
    )
    figures: bool = param(
        "Write the figures, *.png (the command's --no-plot overrides it).", Flag(), True
    )
    csv: bool = param("Write the CSV tables (events.csv, trajectory.csv, ...).", Flag(), True)
    animation: str | None = param(
        'Also write an animation of the run on the exact model: "gif" (animation.gif, through '
        'Pillow) or "mp4" (animation.mp4, needs ffmpeg); the [simulation] files and the '
        'studies that keep a run to animate ("gait_ocp": planned and replayed, '
        '"receding_horizon": the closed-loop run). Absent: none.',
        Text(("gif", "mp4")),
        None,
    )


@dataclass(frozen=True)
class StudySpec:
    """A registered study type and its validated options: the ``[study]`` table (or, for
    the simulation types, the ``[simulation]`` table, see :meth:`Problem.spec`).

    ``type`` names a :class:`slipoc.studies.StudyType`; ``options`` is an
    instance of that type's options dataclass, which validated every other key
    of the table (nested sub-tables included) with the same key-path and line
    errors as the rest of the file.
    """

    type: str
    options: Schema

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type, **self.options.to_dict()}

    def study_type(self) -> studies.StudyType:
        return studies.get(self.type)


def _stated_in(table: str) -> dict[str, studies.StudyType]:
    """The registered study types stated by the problem-file table ``table``."""
    return {n: st for n, st in studies.load_all().items() if st.table == table}


@documented
@dataclass(frozen=True, kw_only=True)
class Problem(Schema):
    """A whole problem file: ``[model]``, ``[simulation]`` or ``[study]``, and ``[output]``."""

    model: ModelSpec = param("The model and its parameters.", Table(ModelSpec))
    simulation: RunningSimulation | WalkingSimulation | None = param(
        "The simulation: the registered simulation type of model.type "
        "(RunningSimulation or WalkingSimulation).",
        # The registry picks one by model.type when a file is checked (_kind); naming the two
        # here keeps this module from importing every study module when it is imported.
        AnyOf(Table(RunningSimulation), Table(WalkingSimulation)),
        None,
    )
    study: StudySpec | None = param(
        "The study (slipoc solve): a controller run, an OCP or a seed "
        "case study; type picks the registered StudyType.",
        Tagged(
            lambda: {n: st.options for n, st in _stated_in("study").items()},
            what="study type",
            into=StudySpec,
        ),
        None,
    )
    sweep: SweepSpec | None = param(
        "Where the study's grid runs ([sweep] scheduler).", Table(SweepSpec), None
    )
    output: OutputSpec = param("Output options.", Table(OutputSpec), OutputSpec())

    # Set by loads(); class variables, so that they are not schema fields.
    file: ClassVar[str | None] = None
    _lines: ClassVar[dict[KeyParts, int]] = {}

    def _kind(self, f: Field[Any]) -> _Kind:
        if f.name != "simulation":
            kind: _Kind = f.metadata["kind"]
            return kind
        t, sims = self.model.type, list(_stated_in("simulation").values())
        mine = [st.options for st in sims if t in st.models]
        if not mine:
            return Never(
                f"model.type = {json.dumps(t)} has no [simulation] table: state its "
                "studies in a [study] table (slipoc solve)"
            )
        other = next((st.options for st in sims if t not in st.models), None)
        return Table(mine[0], other, f' with model.type = "{t}" (it is a key of the other model)')

    def spec(self) -> StudySpec:
        """The registered study type this file runs and its options, whichever table
        (``[study]`` or ``[simulation]``) states it."""
        if self.study is not None:
            sweep = self.sweep.scheduler if self.sweep is not None else None
            # (a study without the key refuses [sweep] in _cross)
            if sweep is None or getattr(self.study.options, "scheduler", sweep) == sweep:
                return self.study
            return StudySpec(self.study.type, replace(self.study.options, scheduler=sweep))
        assert self.simulation is not None  # _cross refuses a file with neither table
        t = self.model.type
        name = next(n for n, st in _stated_in("simulation").items() if t in st.models)
        return StudySpec(name, self.simulation)

    def _cross(self) -> Refusals:
        if self.simulation is None and self.study is None:
            need = "a [simulation] table (slipoc simulate) or a [study] table (slipoc solve)"
            yield ("simulation",), f"{need} is required"
            return
        if self.simulation is not None and self.study is not None:
            yield ("study",), "give a [simulation] or a [study] table, not both"
            return
        table, spec = ("study" if self.study is not None else "simulation"), self.spec()
        st = spec.study_type()
        if self.model.type not in st.models:
            yield (
                (table, "type"),
                f"study {json.dumps(st.name)} needs model.type in "
                + ", ".join(json.dumps(t) for t in st.models)
                + f"; got {json.dumps(self.model.type)}",
            )
        check = getattr(spec.options, "check_model", None)
        for parts, message in check(self.model) if check else ():
            yield (table, *parts), message
        if self.sweep is not None and self.sweep.scheduler is not None:
            if self.study is None or not hasattr(self.study.options, "scheduler"):
                yield (
                    ("sweep", "scheduler"),
                    f"study {json.dumps(st.name)} does not run its grid on a Dask cluster "
                    "(only the viability studies do)",
                )
            elif self.study.options.scheduler is not None:
                yield (
                    ("sweep", "scheduler"),
                    "give [sweep] scheduler or [study] scheduler, not both",
                )
        if self.output.animation is not None and table != "simulation" and not st.animates:
            # Refused here, at load: a study that ran for minutes must not fail at its end.
            kept = ", ".join(json.dumps(n) for n, t in studies.load_all().items() if t.animates)
            yield (
                ("output", "animation"),
                f"an animation of a [simulation] or of a study that keeps a run ({kept}); "
                f"study {json.dumps(st.name)} keeps none to animate",
            )
        if self.output.animation == "mp4" and shutil.which("ffmpeg") is None:
            yield ("output", "animation"), '"gif": "mp4" needs ffmpeg on the PATH'

    @property
    def running(self) -> bool:
        return self.model.type == "slip"

    def error(self, parts: KeyParts, message: str) -> ProblemFileError:
        """A :class:`ProblemFileError` for the key at ``parts``, with its file line."""
        return ProblemFileError(message, _dotted(parts), _line_for(self._lines, parts), self.file)

    def touchdown_angles(self, model: Any = None) -> tuple[tuple[float, ...], float | None]:
        """``simulation.touchdown_angle`` resolved: (one angle per stride, neutral angle).

        :func:`slipoc.studies.simulation.touchdown_angles` on ``model`` (default
        ``self.model.build()``); its refusals become ProblemFileErrors with the line.
        """
        if self.simulation is None:
            raise self.error(("simulation",), "this file has no [simulation] table")
        try:
            return touchdown_angles(self.simulation, model or self.model.build())
        except OptionError as e:
            raise self.error(("simulation", *e.parts), e.bare) from None

    def with_option(self, key: str, value: Any, flag: str) -> Problem:
        """This problem with its study's option ``key`` set to ``value``: a command-line
        ``flag`` that overrides the file's key (and is echoed in results.json as the key
        is). A study without the key, or a value it refuses, is a ProblemFileError."""
        spec, where = self.spec(), ("study", "type") if self.study else ("simulation",)
        if key not in {f.name for f in fields(spec.options)}:
            raise self.error(
                where,
                f"{flag} sets [study] {key}, which study {json.dumps(spec.type)} does not "
                f"have (only the studies that run their grid on a Dask cluster do)",
            )
        try:
            options = replace(spec.options, **{key: value})
        except OptionError as e:
            raise self.error((where[0], *e.parts), f"{flag}: {e.bare}") from None
        # the flag overrides [sweep] as it does the [study] key: the one value left is its
        sweep = None if key in {f.name for f in fields(SweepSpec)} else self.sweep
        problem = replace(self, study=StudySpec(spec.type, options), sweep=sweep)
        object.__setattr__(problem, "file", self.file)
        object.__setattr__(problem, "_lines", self._lines)
        return problem

    def to_toml(self) -> str:
        """The problem as TOML text that :func:`loads` reads back to an equal Problem."""
        out = ["# slipoc problem file", *_write_table("model", self.model)]
        if self.study is None:
            out += _write_table("simulation", self.simulation)
        else:
            out += _write_table("study", self.study.options, (("type", self.study.type),))
        if self.sweep is not None:
            out += _write_table("sweep", self.sweep)
        return "\n".join(out + _write_table("output", self.output)) + "\n"


# -- loading ---------------------------------------------------------------------------
#: The largest problem file :func:`load` reads, in bytes (1 MiB). Problem files are
#: hand-written tables of a few kilobytes; the limit keeps a wrong path (a device,
#: a log, a data file) from being read into memory.
MAX_FILE_BYTES = 1 << 20


def load(path: str | os.PathLike[str]) -> Problem:
    """Read and validate a problem file; raises :class:`ProblemFileError`.

    The file must be a regular file (not a folder, device or pipe) of at most
    :data:`MAX_FILE_BYTES` bytes of UTF-8 text; both are checked before any of
    it is read. A symbolic link is followed.
    """
    name = str(path)

    def refuse(message: str, line: int | None = None) -> ProblemFileError:
        return ProblemFileError(message, "", line, name)

    try:
        info = os.stat(path)
    except OSError as e:
        raise refuse(f"cannot read the problem file: {e.strerror or e}") from None
    _check_file_kind(info, refuse)
    try:
        # O_NONBLOCK: if the path was swapped for a pipe after the stat, opening it
        # must not wait for a writer; fstat then sees what was really opened.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
        with os.fdopen(fd, "rb") as fh:
            _check_file_kind(os.fstat(fh.fileno()), refuse)
            data = fh.read(MAX_FILE_BYTES + 1)  # one byte more shows a file that grew
    except OSError as e:
        raise refuse(f"cannot read the problem file: {e.strerror or e}") from None
    if len(data) > MAX_FILE_BYTES:
        raise refuse(f"the problem file is larger than the limit of {MAX_FILE_BYTES} bytes (1 MiB)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise refuse(
            f"not a UTF-8 text file (byte 0x{data[e.start]:02x} at offset "
            f"{e.start}); problem files are TOML text in UTF-8",
            data.count(b"\n", 0, e.start) + 1,
        ) from None
    return loads(text, file=name)


def _check_file_kind(info: os.stat_result, refuse: Callable[[str], ProblemFileError]) -> None:
    if stat.S_ISDIR(info.st_mode):
        raise refuse("is a folder, not a problem file")
    if not stat.S_ISREG(info.st_mode):
        raise refuse(
            "not a regular file (a device, pipe or socket); a problem file is a TOML text file"
        )
    if info.st_size > MAX_FILE_BYTES:
        raise refuse(
            f"the problem file has {info.st_size} bytes, more than the limit of "
            f"{MAX_FILE_BYTES} bytes (1 MiB); it is not read"
        )


def loads(text: str, file: str | None = None) -> Problem:
    """Parse and validate problem-file text (``file`` is only used in messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"at line (\d+)", str(e))
        line = int(m.group(1)) if m else max(1, len(text.splitlines()))
        raise ProblemFileError(f"TOML syntax error: {e}", "", line, file) from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise ProblemFileError(
            f"values nested deeper than {MAX_DEPTH} arrays or tables", "", None, file
        ) from None
    lines = _KeyLines(text).map
    deep = _too_deep(data)
    if deep is not None:
        raise ProblemFileError(
            f"nested deeper than {MAX_DEPTH} arrays or tables (problem files nest a few)",
            _dotted(deep),
            _line_for(lines, deep),
            file,
        )
    try:
        problem = Table(Problem).check(data)
    except OptionError as e:
        raise ProblemFileError(e.bare, _dotted(e.parts), _line_for(lines, e.parts), file) from None
    object.__setattr__(problem, "file", file)
    object.__setattr__(problem, "_lines", lines)
    return problem


#: The deepest nesting of arrays and tables a problem file may have. Problem files nest a
#: few levels; the limit keeps the validators (which recurse) from a RecursionError.
MAX_DEPTH = 32


def _too_deep(data: Any) -> KeyParts | None:
    """The key path of the first value nested deeper than :data:`MAX_DEPTH`, else None."""
    todo: list[tuple[KeyParts, Any]] = [((), data)]
    while todo:
        parts, v = todo.pop()
        if len(parts) > MAX_DEPTH:
            return parts[:MAX_DEPTH]
        if isinstance(v, dict):
            todo.extend((parts + (k,), x) for k, x in v.items())
        elif isinstance(v, list):
            todo.extend((parts + (i,), x) for i, x in enumerate(v))
    return None


# -- the reference text of docs/problem-files.md -------------------------------------------
def schema_reference() -> str:
    """Markdown tables of every problem-file table (docs/problem-files.md embeds them)."""
    sections: list[tuple[str, type[Schema]]] = [("[model]", ModelSpec)]
    for st in _stated_in("simulation").values():
        models = " or ".join(json.dumps(t) for t in st.models)
        sections.append((f"[simulation] with model.type = {models}", st.options))
    sections += [
        ("touchdown_angle = {neutral_offset = ...}", NeutralOffset),
        ("[sweep]", SweepSpec),
        ("[output]", OutputSpec),
    ]
    return "\n".join(reference(cls, f"### {title}") for title, cls in sections)


def study_reference(name: str) -> str:
    """Markdown tables of the ``[study]`` table of the registered study type ``name``:
    its options class, then every nested table (``[study.bounds]``...)."""
    st = studies.get(name)
    intro = f"{st.summary} (model.type: {', '.join(st.models)}; options class "
    intro += f"`{st.options.__name__}`).\n"
    return reference(st.options, f'### [study] type = "{name}"', path="study", intro=intro)


def generated_docs() -> dict[str, str]:
    """The generated regions of docs/problem-files.md: marker name -> its text.

    ``schema_reference()`` holds every table of a problem file but ``[study]``;
    ``study_reference()`` the ``[study]`` table of every registered study type, in
    the registry's order. The document keeps each between ``<!-- BEGIN name ...
    -->`` and ``<!-- END name -->`` lines (:func:`update_docs` rewrites them).
    """

    return {
        "schema_reference()": schema_reference(),
        "study_reference()": "\n".join(study_reference(n) for n in _stated_in("study")),
    }


def update_docs(text: str) -> str:
    """``text`` (docs/problem-files.md) with every generated region regenerated.

    A region whose BEGIN or END marker is missing or given twice is an error
    (ValueError), never a document silently left half generated.
    """
    for name, body in generated_docs().items():
        begin = re.findall(rf"^<!-- BEGIN {re.escape(name)}.*-->$", text, re.M)
        end = f"<!-- END {name} -->"
        if len(begin) != 1 or text.count(end) != 1:
            raise ValueError(f"docs: the region {name} needs one BEGIN and one END marker")
        head, rest = text.split(begin[0] + "\n", 1)
        _, tail = rest.split(end, 1)
        text = head + begin[0] + "\n" + body.rstrip("\n") + "\n" + end + tail
    return text
