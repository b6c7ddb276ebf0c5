"""Problem files: the TOML schema as documented dataclasses, loading and validation.

A problem file has the tables ``[model]`` (:class:`ModelSpec`), either
``[simulation]`` (``slipoc simulate``: :class:`RunningSimulation` for
``model.type = "slip"``, :class:`WalkingSimulation` for ``"bslip"``) or
``[study]`` (``slipoc solve``: :class:`StudySpec`, whose ``type`` picks a
registered :class:`slipoc.studies.StudyType` and whose other keys that type's
options dataclass validates), and ``[output]`` (:class:`OutputSpec`);
docs/problem-files.md is the reference. Each field
carries its documentation, unit and allowed values in its metadata, and that
metadata is the validation: :func:`load` and the dataclass constructors share
one code path, so a file and Python code are checked alike.

Every error is a :class:`~slipoc.errors.ProblemFileError` naming the dotted key
path (``model.k``, ``simulation.terrain[2]``) and, from a file, its line. A
problem file is a regular UTF-8 text file of at most :data:`MAX_FILE_BYTES`
(1 MiB); :func:`load` refuses anything else before reading it.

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
import math
import os
import re
import stat
import tomllib
from dataclasses import MISSING, dataclass, fields

# The generic machinery (value kinds, the writer, the key-line scanner) lives in
# _toml; _KeyLines is imported here also because tests reach it as slipoc.problem._KeyLines.
from ._toml import (
    _HALF_PI,
    _AnyOf,
    _Array,
    _Bad,
    _Count,
    _default_text,
    _documented,
    _dotted,
    _field_text,
    _Flag,
    _got,
    _KeyLines,
    _Kind,
    _line_for,
    _Never,
    _Number,
    _param,
    _Schema,
    _Table,
    _Text,
    _toml_value,
    _write_tables,
)
from .errors import ProblemFileError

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
_POSITIVE = _Number(0.0, low_open=True)
_NONNEGATIVE = _Number(0.0)
#: Dense samples at least 1 us apart: a million per simulated second is finer than any
#: figure needs, and a smaller spacing asks for more samples than memory holds.
_DENSE_DT = _Number(1e-6, 0.1)


@_documented
@dataclass(frozen=True, kw_only=True)
class NeutralOffset(_Schema):
    """``touchdown_angle = {neutral_offset = ...}``: an angle relative to the neutral one."""

    neutral_offset: float = _param(
        "Touchdown angle minus the neutral angle at the initial state (theta_td = theta_n + "
        "neutral_offset, seed000's relative angle theta_td_rel). Positive puts the foot "
        "further ahead, which brakes; seed001's alpha_rel is -neutral_offset.",
        _Number(-_HALF_PI, _HALF_PI, low_open=True, high_open=True),
        unit="rad",
    )


@_documented
@dataclass(frozen=True, kw_only=True)
class ModelSpec(_Schema):
    """``[model]``: which model and its parameters (checked before anything runs)."""

    type: str = _param(
        'The model: "slip" is the damped monopedal SLIP for running '
        '(seed000), "bslip" the bipedal SLIP for walking (seed001), "actuated" '
        "the actuated differentially flat SLIP (seed003; keys m, k, l0, g, "
        "w_max, takeoff).",
        _Text(MODEL_TYPES),
    )
    m: float = _param("Body mass.", _POSITIVE, unit="kg")
    k: float = _param("Leg stiffness (of each leg for bslip).", _POSITIVE, unit="N/m")
    l0: float = _param("Leg rest length.", _POSITIVE, unit="m")
    b: float | None = _param(
        "Leg damping coefficient. Give b or zeta0, not both; neither means a lossless leg. "
        "The leg must be underdamped: b < 2 sqrt(m k).",
        _NONNEGATIVE,
        None,
        unit="N s/m",
    )
    zeta0: float | None = _param(
        "Leg damping ratio b / (2 sqrt(m k)) (seed000's zeta0, seed001's xi0); the "
        "alternative to b. Below 1 (underdamped), the regime the seeds' maps are derived in.",
        _Number(0.0, 1.0, high_open=True),
        None,
    )
    g: float = _param("Gravitational acceleration.", _POSITIVE, 9.81, unit="m/s^2")
    w_max: float | None = _param(
        "Actuated model only: bound on the swing-leg angular speed (default 2 pi).",
        _POSITIVE,
        None,
        unit="rad/s",
    )
    takeoff: str | None = _param(
        'Actuated model only: the take-off condition, "vertical_force" (default, seed003 '
        'S_TO), "axial_force" or "planned".',
        _Text(("vertical_force", "axial_force", "planned")),
        None,
    )

    def _cross(self):
        for key in ("b", "zeta0") if self.type == "actuated" else ("w_max", "takeoff"):
            if getattr(self, key) is not None:
                which = (
                    "the actuated model has no damper"
                    if self.type == "actuated"
                    else 'only model.type = "actuated" has it'
                )
                yield (key,), f"not a key of model.type = {json.dumps(self.type)}: {which}"
        if self.b is not None and self.zeta0 is not None:
            yield ("zeta0",), "give model.b or model.zeta0, not both"
        if self.type != "actuated" and not 0.0 < self.m * self.k < math.inf:
            # The damping ratio b / (2 sqrt(m k)) and the leg's natural frequency need it.
            yield (
                ("k",),
                f"out of range: the product m k = {self.m * self.k!r} must be a positive "
                "finite number (m and k this small or large leave the damping ratio "
                "b / (2 sqrt(m k)) undefined)",
            )
            return
        if self.b is not None and self.damping_ratio >= 1.0:
            yield (
                ("b",),
                (
                    f"out of range: the leg must be underdamped, b < 2 sqrt(m k) = "
                    f"{2 * math.sqrt(self.m * self.k):.6g}; got {self.b!r}"
                ),
            )

    @property
    def damping(self) -> float:
        """The damping coefficient b [N s/m] (from b, zeta0 or 0)."""
        if self.b is not None:
            return self.b
        return 2.0 * math.sqrt(self.m * self.k) * (self.zeta0 or 0.0)

    @property
    def damping_ratio(self) -> float:
        return self.damping / (2.0 * math.sqrt(self.m * self.k))

    @property
    def collapse_length(self) -> float:
        """The facades' default collapse length 0.05 l0 [m]: the lower bound of lengths."""
        return 0.05 * self.l0

    def build(self):
        """The :class:`~slipoc.SLIP`, :class:`~slipoc.BSLIP` or :class:`~slipoc.ActuatedSLIP`."""
        if self.type == "actuated":
            from .actuated_slip import ActuatedSLIP

            kw = {k: getattr(self, k) for k in ("w_max", "takeoff") if getattr(self, k) is not None}
            return ActuatedSLIP(m=self.m, k=self.k, l0=self.l0, g=self.g, **kw)
        from .bslip import BSLIP
        from .slip import SLIP

        cls = SLIP if self.type == "slip" else BSLIP
        return cls(m=self.m, k=self.k, l0=self.l0, b=self.damping, g=self.g)

    def describe(self) -> dict:
        """The parameters used, as results.json's ``model`` table."""
        out = {"type": self.type, "m": self.m, "k": self.k, "l0": self.l0}
        if self.type == "actuated":
            leg = self.build()
            out.update(g=self.g, w_max=leg.w_max, takeoff=leg.takeoff)
        else:
            out.update(b=self.damping, zeta0=self.damping_ratio, g=self.g)
        out["collapse_length"] = self.collapse_length
        return out


def _touchdown(low):
    return _AnyOf(
        _Number(low, _HALF_PI, low_open=True, high_open=True),
        _Text(("neutral",)),
        _Table(NeutralOffset),
        _Array(_Number(low, _HALF_PI, low_open=True, high_open=True)),
    )


_PER_STRIDE_POSITIVE = _AnyOf(_POSITIVE, _Array(_POSITIVE))
_DENSE_DOC = "Record dense samples (trajectory.csv and the force panel of the plot)."
_DT_DOC = (
    "Spacing of the dense samples, at least 1e-6 s. With stiffness_update, steps after the first "
    "update are sampled at the default 1e-3 s (BSLIP.simulate does not carry it yet)."
)


def _check_lengths(obj, n: int, count_key: str, names):
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, tuple) and len(v) != n:
            yield (
                (name,),
                f"has {len(v)} values; {count_key} = {n} needs exactly one per "
                f"{'stride' if count_key == 'n_strides' else 'step'}",
            )


@_documented
@dataclass(frozen=True, kw_only=True)
class RunningSimulation(_Schema):
    """``[simulation]`` for ``model.type = "slip"``: strides from an apex (seed000)."""

    apex_height: float = _param(
        "Height of the initial apex above the ground y = 0.", _POSITIVE, unit="m"
    )
    apex_speed: float = _param("Forward speed at the initial apex.", _NONNEGATIVE, unit="m/s")
    n_strides: int = _param("Number of strides (apex to apex) to simulate.", _Count(10000))
    touchdown_angle: object = _param(
        "Leg angle at touchdown, from the vertical, positive with the foot ahead: a number, "
        '"neutral" (the neutral angle of the lossless leg at the initial apex, over '
        "terrain[0]), a table {neutral_offset = ...} (relative to that neutral angle) or an "
        "array with one angle per stride.",
        _touchdown(-_HALF_PI),
        unit="rad",
    )
    decompression_stiffness: object = _param(
        "Stiffness from bottom to liftoff (default k): one value or one per stride.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="N/m",
    )
    liftoff_length: object = _param(
        "Commanded liftoff leg length (seed000 (15)), in (0.05 l0, l0]: one value or one "
        "per stride; default l0.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="m",
    )
    terrain: tuple | None = _param(
        "Ground height under each touchdown, one per stride (default all 0).",
        _Array(_Number()),
        None,
        unit="m",
    )
    dense: bool = _param(_DENSE_DOC, _Flag(), True)
    dense_dt: float = _param(
        "Spacing of the dense samples, at least 1e-6 s (finer sampling is refused: "
        "it would not fit in memory).",
        _DENSE_DT,
        0.001,
        unit="s",
    )

    @property
    def count(self) -> int:
        return self.n_strides

    def _cross(self):
        return _check_lengths(
            self,
            self.n_strides,
            "n_strides",
            ("touchdown_angle", "decompression_stiffness", "liftoff_length", "terrain"),
        )


@_documented
@dataclass(frozen=True, kw_only=True)
class WalkingSimulation(_Schema):
    """``[simulation]`` for ``model.type = "bslip"``: steps from a VLO (seed001 s.4)."""

    vlo_height: float = _param(
        "Height of the mass at the initial VLO (the stance leg vertical), in (0.05 l0, l0].",
        _POSITIVE,
        unit="m",
    )
    vlo_speed: float = _param("Forward speed at the initial VLO.", _POSITIVE, unit="m/s")
    vlo_vertical_speed: float = _param(
        "Vertical speed at the initial VLO.", _Number(), 0.0, unit="m/s"
    )
    n_steps: int = _param("Number of steps (VLO to VLO) to simulate.", _Count(10000))
    touchdown_angle: object = _param(
        "Swing-leg angle at touchdown from the vertical (seed001: alpha = pi/2 - angle): a "
        'number, "neutral" (the symmetric step of the lossless walker at the initial VLO '
        "height and speed), a table {neutral_offset = ...} or an array with one angle per "
        "step.",
        _touchdown(0.0),
        unit="rad",
    )
    stiffness_update: object = _param(
        "Stiffness of both legs from each step's virtual bottom on (seed001 (63)); it "
        "carries over to later steps. One value or one per step; default: no update.",
        _PER_STRIDE_POSITIVE,
        None,
        unit="N/m",
    )
    dense: bool = _param(_DENSE_DOC, _Flag(), True)
    dense_dt: float = _param(_DT_DOC, _DENSE_DT, 0.001, unit="s")

    @property
    def count(self) -> int:
        return self.n_steps

    def _cross(self):
        return _check_lengths(
            self, self.n_steps, "n_steps", ("touchdown_angle", "stiffness_update")
        )


@_documented
@dataclass(frozen=True, kw_only=True)
class OutputSpec(_Schema):
    """``[output]``: where results go and which files are written."""

    dir: str | None = _param(
        "Output folder, relative to the working directory (default "
        "out/<problem file stem>); the command's --out overrides it.",
        _Text(),
        None,
    )
    figures: bool = _param(
        "Write trajectory.png (the command's --no-plot overrides it).", _Flag(), True
    )
    csv: bool = _param("Write events.csv and trajectory.csv.", _Flag(), True)


@dataclass(frozen=True)
class StudySpec:
    """``[study]``: a registered study type and its validated options.

    ``type`` names a :class:`slipoc.studies.StudyType`; ``options`` is an
    instance of that type's options dataclass, which validated every other key
    of the table (nested sub-tables included) with the same key-path and line
    errors as the rest of the file.
    """

    type: str
    options: object

    def to_dict(self) -> dict:
        return {"type": self.type, **self.options.to_dict()}

    def study_type(self):
        from . import studies

        return studies.get(self.type)


class _StudyKind(_Kind):
    """The ``[study]`` table: ``type`` picks the options dataclass for the other keys."""

    expected = "a table with type = <a registered study> and its options"

    def matches(self, v) -> bool:
        return isinstance(v, (dict, StudySpec))

    def check(self, v):
        if isinstance(v, StudySpec):
            return v
        if not isinstance(v, dict):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        from . import studies

        known = studies.load_all()
        names = ", ".join(json.dumps(n) for n in sorted(known))
        if "type" not in v:
            raise _Bad(f"required key is missing (the study type, one of {names})", ("type",))
        name = v["type"]
        if not isinstance(name, str):
            raise _Bad(f"wrong type: expected a string, {_got(name)}", ("type",))
        if name not in known:
            raise _Bad(f"unknown study type {json.dumps(name)}; known: {names}", ("type",))
        rest = {key: x for key, x in v.items() if key != "type"}
        return StudySpec(name, _Table(known[name].options).check(rest))

    def describe(self) -> str:
        return "table (type = a registered study, then its options)"


@_documented
@dataclass(frozen=True, kw_only=True)
class Problem(_Schema):
    """A whole problem file: ``[model]``, ``[simulation]`` or ``[study]``, and ``[output]``."""

    model: ModelSpec = _param("The model and its parameters.", _Table(ModelSpec))
    simulation: object = _param(
        "The simulation (slipoc simulate): RunningSimulation or WalkingSimulation by model.type.",
        _AnyOf(_Table(RunningSimulation), _Table(WalkingSimulation)),
        None,
    )
    study: object = _param(
        "The study (slipoc solve): a controller run, an OCP or a seed "
        "case study; type picks the registered StudyType.",
        _StudyKind(),
        None,
    )
    output: OutputSpec = _param("Output options.", _Table(OutputSpec), OutputSpec())

    # Set by loads(), deliberately not annotated: they are not schema fields.
    file = None
    _lines = {}

    def _kind(self, f):
        if f.name != "simulation":
            return f.metadata["kind"]
        pair = (RunningSimulation, WalkingSimulation)
        t = self.model.type
        if t == "actuated":
            return _Never(
                'model.type = "actuated" has no [simulation] table: state its '
                "studies in a [study] table (slipoc solve)"
            )
        return _Table(
            *(pair if t == "slip" else pair[::-1]),
            hint=f' with model.type = "{t}" (it is a key of the other model)',
        )

    def _cross(self):
        if self.simulation is None and self.study is None:
            yield (
                ("simulation",),
                (
                    "a [simulation] table (slipoc simulate) or a [study] "
                    "table (slipoc solve) is required"
                ),
            )
            return
        if self.simulation is not None and self.study is not None:
            yield ("study",), "give a [simulation] or a [study] table, not both"
            return
        if self.study is not None:
            st = self.study.study_type()
            if self.model.type not in st.models:
                yield (
                    ("study", "type"),
                    f"study {json.dumps(st.name)} needs model.type in "
                    + ", ".join(json.dumps(t) for t in st.models)
                    + f"; got {json.dumps(self.model.type)}",
                )
            check = getattr(self.study.options, "check_model", None)
            for parts, message in check(self.model) if check else ():
                yield ("study",) + tuple(parts), message
            return
        sim, lo, l0 = self.simulation, self.model.collapse_length, self.model.l0
        name = "liftoff_length" if self.model.type == "slip" else "vlo_height"
        v = getattr(sim, name)
        for i, x in enumerate(v if isinstance(v, tuple) else (v,)):
            if x is not None and not lo < x <= l0:
                yield (
                    ("simulation", name) + ((i,) if isinstance(v, tuple) else ()),
                    f"out of range: must be in ({lo:g}, {l0:g}] (0.05 model.l0, "
                    f"model.l0]; got {x!r}",
                )

    @property
    def running(self) -> bool:
        return self.model.type == "slip"

    def error(self, parts, message: str) -> ProblemFileError:
        """A :class:`ProblemFileError` for the key at ``parts``, with its file line."""
        return ProblemFileError(message, _dotted(parts), _line_for(self._lines, parts), self.file)

    def touchdown_angles(self, model=None) -> tuple[tuple[float, ...], float | None]:
        """Resolve ``simulation.touchdown_angle``: (one angle per stride, neutral angle).

        The neutral angle (None unless asked for) is computed once, on ``model``
        (default ``self.model.build()``); a missing one is a ProblemFileError.
        """
        sim, n = self.simulation, self.simulation.count
        ta = sim.touchdown_angle
        if isinstance(ta, tuple):
            return ta, None
        if isinstance(ta, float):
            return (ta,) * n, None
        model = self.model.build() if model is None else model
        if self.running:
            hg = sim.terrain[0] if sim.terrain else 0.0
            neutral = model.neutral_angle(sim.apex_height, sim.apex_speed, hg)
            where = (
                f"apex height {sim.apex_height:g} m (ground {hg:g} m), speed {sim.apex_speed:g} m/s"
            )
        else:
            neutral = model.neutral_angle(sim.vlo_height, sim.vlo_speed)
            where = f"VLO height {sim.vlo_height:g} m, speed {sim.vlo_speed:g} m/s"
        if not math.isfinite(neutral):
            raise self.error(
                ("simulation", "touchdown_angle"),
                f"no neutral touchdown angle exists at {where}; give the angle as a number",
            )
        theta = neutral + (ta.neutral_offset if isinstance(ta, NeutralOffset) else 0.0)
        low = -_HALF_PI if self.running else 0.0
        if not low < theta < _HALF_PI:
            raise self.error(
                ("simulation", "touchdown_angle", "neutral_offset"),
                f"out of range: the neutral angle {neutral:.6g} plus the offset "
                f"is {theta:.6g} rad, outside ({low:g}, pi/2)",
            )
        return (theta,) * n, neutral

    def to_toml(self) -> str:
        """The problem as TOML text that :func:`loads` reads back to an equal Problem."""
        if self.study is None:
            return _write_tables(self, ("model", "simulation", "output"), "# slipoc problem file")
        text = _write_tables(self, ("model",), "# slipoc problem file")
        lines = ["", "[study]", f"type = {_toml_value(self.study.type)}"]
        opts = self.study.options
        for f in fields(opts):
            v = getattr(opts, f.name)
            if v is not None:
                unit = f.metadata.get("unit", "") if f.metadata else ""
                lines.append(f"{f.name} = {_toml_value(v)}" + (f"  # {unit}" if unit else ""))
        return text + "\n".join(lines) + "\n" + _write_tables(self, ("output",), "")[1:]


# -- loading ---------------------------------------------------------------------------
#: The largest problem file :func:`load` reads, in bytes (1 MiB). Problem files are
#: hand-written tables of a few kilobytes; the limit keeps a wrong path (a device,
#: a log, a data file) from being read into memory.
MAX_FILE_BYTES = 1 << 20


def load(path) -> Problem:
    """Read and validate a problem file; raises :class:`ProblemFileError`.

    The file must be a regular file (not a folder, device or pipe) of at most
    :data:`MAX_FILE_BYTES` bytes of UTF-8 text; both are checked before any of
    it is read. A symbolic link is followed.
    """
    name = str(path)

    def refuse(message, line=None):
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


def _check_file_kind(info, refuse):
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
        problem = _Table(Problem).check(data)
    except _Bad as e:
        raise ProblemFileError(e.bare, _dotted(e.parts), _line_for(lines, e.parts), file) from None
    object.__setattr__(problem, "file", file)
    object.__setattr__(problem, "_lines", lines)
    return problem


#: The deepest nesting of arrays and tables a problem file may have. Problem files nest a
#: few levels; the limit keeps the validators (which recurse) from a RecursionError.
MAX_DEPTH = 32


def _too_deep(data) -> tuple | None:
    """The key path of the first value nested deeper than :data:`MAX_DEPTH`, else None."""
    todo = [((), data)]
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
    sections = [
        ("[model]", ModelSpec),
        ('[simulation] with model.type = "slip"', RunningSimulation),
        ('[simulation] with model.type = "bslip"', WalkingSimulation),
        ("touchdown_angle = {neutral_offset = ...}", NeutralOffset),
        ("[output]", OutputSpec),
    ]
    out = []
    for title, cls in sections:
        out += _table_section(f"### {title}", cls)
    return "\n".join(out)


def _table_section(title: str, cls) -> list[str]:
    out = [
        title,
        "",
        "| key | type and range | unit | default | meaning |",
        "| --- | --- | --- | --- | --- |",
    ]
    for f in fields(cls):
        md = f.metadata
        default = "required" if f.default is MISSING else f"`{_default_text(f.default)}`"
        out.append(
            f"| `{f.name}` | {_field_text(f)} | {md['unit'] or '-'} | {default} | {md['doc']} |"
        )
    return out + [""]


def study_reference(name: str) -> str:
    """Markdown tables of the ``[study]`` table of the registered study type ``name``.

    The options dataclass first, then every nested table (``[study.bounds]``...).
    """
    from . import studies

    st = studies.get(name)
    out = _table_section(f'### [study] type = "{name}"', st.options)
    out[1] = (
        f"{st.summary} (model.type: {', '.join(st.models)}; options class "
        f"`{st.options.__name__}`).\n"
    )
    seen = set()

    def nested(cls, path):
        for f in fields(cls):
            kinds = [f.metadata["kind"]]
            kinds += list(getattr(kinds[0], "alternatives", ()))
            for k in kinds:
                sub = getattr(k, "cls", None)
                if sub is not None and sub not in seen:  # each table class once
                    seen.add(sub)
                    out.extend(_table_section(f"#### {path}.{f.name} ({sub.__name__})", sub))
                    nested(sub, f"{path}.{f.name}")

    nested(st.options, "study")
    return "\n".join(out)


def generated_docs() -> dict[str, str]:
    """The generated regions of docs/problem-files.md: marker name -> its text.

    ``schema_reference()`` holds every table of a problem file but ``[study]``;
    ``study_reference()`` the ``[study]`` table of every registered study type, in
    the registry's order. The document keeps each between ``<!-- BEGIN name ...
    -->`` and ``<!-- END name -->`` lines (:func:`update_docs` rewrites them).
    """
    from . import studies

    return {
        "schema_reference()": schema_reference(),
        "study_reference()": "\n".join(study_reference(n) for n in studies.load_all()),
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
