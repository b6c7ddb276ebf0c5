"""Problem files: the TOML schema as documented dataclasses, loading and validation.

A problem file has the tables ``[model]`` (:class:`ModelSpec`),
``[simulation]`` (:class:`RunningSimulation` for ``model.type = "slip"``,
:class:`WalkingSimulation` for ``"bslip"``) and ``[output]``
(:class:`OutputSpec`); docs/problem-files.md is the reference. Each field
carries its documentation, unit and allowed values in its metadata, and that
metadata is the validation: :func:`load` and the dataclass constructors share
one code path, so a file and Python code are checked alike.

Every error is a :class:`~slipoc.errors.ProblemFileError` naming the dotted key
path (``model.k``, ``simulation.terrain[2]``) and, from a file, its line.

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
import re
import tomllib
from bisect import bisect_right
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from pathlib import Path

from .errors import ProblemFileError

__all__ = ["Problem", "ModelSpec", "RunningSimulation", "WalkingSimulation", "NeutralOffset",
           "OutputSpec", "load", "loads", "schema_reference"]


_HALF_PI = math.pi / 2


def _dotted(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


class _Bad(ProblemFileError):
    """A value failed its check; ``parts`` is the key path relative to the object checked."""

    def __init__(self, message: str, parts=()):
        self.parts, self.bare = tuple(parts), message
        super().__init__(message, key_path=_dotted(self.parts))

    def within(self, *prefix) -> "_Bad":
        return _Bad(self.bare, prefix + self.parts)


def _type_name(v) -> str:
    for types, name in ((bool, "a boolean"), (int, "an integer"), (float, "a float"),
                        (str, "a string"), ((list, tuple), "an array"), (dict, "a table")):
        if isinstance(v, types):
            return name
    return "a table" if is_dataclass(v) else f"a {type(v).__name__}"


def _got(v) -> str:
    if is_dataclass(v):
        return f"got a {type(v).__name__}"
    if isinstance(v, dict):
        return "got a table"
    return f"got {_type_name(v)} {_toml_value(v) if _writable(v) else repr(v)}"


# -- TOML output -----------------------------------------------------------------------
def _writable(v) -> bool:
    return isinstance(v, (bool, int, float, str, list, tuple))


def _toml_string(v: str) -> str:
    """A TOML basic string; non-ASCII stays literal (JSON's surrogate pairs are not TOML)."""
    out = []
    for c in v:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else
                                                 ("inf" if v > 0 else "-inf"))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, (_Schema, dict)):
        items = (v.to_dict() if isinstance(v, _Schema) else v).items()
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in items
                               if x is not None) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


# -- value kinds: what a field accepts (the validation lives here) -----------------------
class _Kind:
    """One kind of value: the type test, the range or choice check and the docs text."""

    expected = "a value"  # for "wrong type: expected ..." messages

    def matches(self, v) -> bool:
        raise NotImplementedError

    def check(self, v):
        if not self.matches(v):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        return self._value(v)

    def _value(self, v):
        return v


class _Number(_Kind):
    def __init__(self, low=-math.inf, high=math.inf, *, low_open=False, high_open=False,
                 integer=False):
        self.low, self.high, self.low_open, self.high_open = low, high, low_open, high_open
        self.integer = integer
        self.expected = "an integer" if integer else "a number"

    def matches(self, v) -> bool:
        return not isinstance(v, bool) and isinstance(v, int if self.integer else (int, float))

    def interval(self) -> str:
        def fmt(x):
            names = {math.inf: "inf", -math.inf: "-inf", _HALF_PI: "pi/2", -_HALF_PI: "-pi/2"}
            return names.get(x, f"{x:g}")
        lb = "(" if self.low_open or self.low == -math.inf else "["
        ub = ")" if self.high_open or self.high == math.inf else "]"
        return f"{lb}{fmt(self.low)}, {fmt(self.high)}{ub}"

    def _value(self, v):
        if not math.isfinite(v):
            raise _Bad(f"must be a finite number in {self.interval()}; got {v!r}")
        if v < self.low or v > self.high or (self.low_open and v == self.low) \
                or (self.high_open and v == self.high):
            raise _Bad(f"out of range: must be in {self.interval()}; got {v!r}")
        return int(v) if self.integer else float(v)

    def describe(self) -> str:
        return f"{'integer' if self.integer else 'number'} in {self.interval()}"


class _Flag(_Kind):
    expected = "a boolean (true or false)"

    def matches(self, v) -> bool:
        return isinstance(v, bool)

    def describe(self) -> str:
        return "boolean"


class _Text(_Kind):
    def __init__(self, choices=None):
        self.choices = choices
        self.expected = " or ".join(json.dumps(c) for c in choices) if choices else "a string"

    def matches(self, v) -> bool:
        return isinstance(v, str)

    def _value(self, v):
        if self.choices and v not in self.choices:
            raise _Bad(f"must be {self.expected}; got {json.dumps(v)}")
        return v

    def describe(self) -> str:
        return self.expected if self.choices else "string"


class _Array(_Kind):
    expected = "an array of numbers"

    def __init__(self, item):
        self.item = item

    def matches(self, v) -> bool:
        return isinstance(v, (list, tuple))

    def _value(self, v):
        if not v:
            raise _Bad("must not be empty")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(self.item.check(x))
            except _Bad as e:
                raise e.within(i) from None
        return tuple(out)

    def describe(self) -> str:
        return f"array of {self.item.describe().replace('number', 'numbers', 1)}"


class _Table(_Kind):
    def __init__(self, cls, other=None, hint=""):
        self.cls, self.other, self.hint = cls, other, hint  # other: where a stray key belongs
        self.expected = "a table {" + ", ".join(f"{f.name} = ..." for f in fields(cls)) + "}"

    def matches(self, v) -> bool:
        return isinstance(v, (dict, self.cls))

    def check(self, v):
        if isinstance(v, self.cls):
            return v
        if not isinstance(v, dict):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        names = [f.name for f in fields(self.cls)]
        for key in v:
            if key not in names:
                hint = ""
                if self.other is not None and key in [f.name for f in fields(self.other)]:
                    hint = self.hint
                raise _Bad(f"unknown key {json.dumps(key)}{hint}; allowed keys: "
                           + ", ".join(names), (key,))
        for f in fields(self.cls):
            if f.name not in v and f.default is MISSING:
                raise _Bad(f"required key is missing ({f.metadata['doc'].split('.')[0]})",
                           (f.name,))
        return self.cls(**v)

    def describe(self) -> str:
        return f"table (see {self.cls.__name__})"


class _AnyOf(_Kind):
    def __init__(self, *alternatives):
        self.alternatives = alternatives
        names = [a.expected for a in alternatives]
        self.expected = ", ".join(names[:-1]) + " or " + names[-1]

    def matches(self, v) -> bool:
        return any(a.matches(v) for a in self.alternatives)

    def check(self, v):
        for a in self.alternatives:
            if a.matches(v):
                return a.check(v)
        raise _Bad(f"wrong type: expected {self.expected}; {_got(v)}")

    def describe(self) -> str:
        return " or ".join(a.describe() for a in self.alternatives)


def _param(doc: str, kind, default=MISSING, unit: str = ""):
    """A schema field: ``doc`` (first sentence is the summary), ``kind``, ``unit``."""
    md = {"doc": doc, "kind": kind, "unit": unit}
    return field(metadata=md) if default is MISSING else field(default=default, metadata=md)


def _documented(cls):
    """Append a numpydoc Attributes section generated from the field metadata."""
    lines = ["", "    Attributes", "    ----------"]
    for f in fields(cls):
        md = f.metadata
        default = "required" if f.default is MISSING else f"default {_default_text(f.default)}"
        unit = f" [{md['unit']}]" if md["unit"] else ""
        lines.append(f"    {f.name} : {md['kind'].describe()}{unit}, {default}")
        lines.append(f"        {md['doc']}")
    cls.__doc__ = (cls.__doc__ or "").rstrip() + "\n" + "\n".join(lines) + "\n"
    return cls


def _default_text(v) -> str:
    return "none" if v is None else _toml_value(v)


class _Schema:
    """Validation shared by every table: each field by its kind, then cross checks."""

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.default is None:
                continue
            try:
                v = self._kind(f).check(v)
            except _Bad as e:
                raise e.within(f.name) from None
            object.__setattr__(self, f.name, v)
        for parts, message in self._cross():
            raise _Bad(message, parts)

    def _kind(self, f):
        return f.metadata["kind"]

    def _cross(self):
        return ()

    def to_dict(self) -> dict:
        """Plain dict (arrays as lists, nested tables as dicts, None kept)."""
        def plain(v):
            if isinstance(v, _Schema):
                return v.to_dict()
            return list(v) if isinstance(v, tuple) else v
        return {f.name: plain(getattr(self, f.name)) for f in fields(self)}


_POSITIVE = _Number(0.0, low_open=True)
_NONNEGATIVE = _Number(0.0)
_DENSE_DT = _Number(0.0, 0.1, low_open=True)


@_documented
@dataclass(frozen=True, kw_only=True)
class NeutralOffset(_Schema):
    """``touchdown_angle = {neutral_offset = ...}``: an angle relative to the neutral one."""

    neutral_offset: float = _param(
        "Touchdown angle minus the neutral angle at the initial state (theta_td = theta_n + "
        "neutral_offset, seed000's relative angle theta_td_rel). Positive puts the foot "
        "further ahead, which brakes; seed001's alpha_rel is -neutral_offset.",
        _Number(-_HALF_PI, _HALF_PI, low_open=True, high_open=True), unit="rad")


@_documented
@dataclass(frozen=True, kw_only=True)
class ModelSpec(_Schema):
    """``[model]``: which model and its parameters (checked before anything runs)."""

    type: str = _param('The model: "slip" is the damped monopedal SLIP for running '
                       '(seed000), "bslip" the bipedal SLIP for walking (seed001).',
                       _Text(("slip", "bslip")))
    m: float = _param("Body mass.", _POSITIVE, unit="kg")
    k: float = _param("Leg stiffness (of each leg for bslip).", _POSITIVE, unit="N/m")
    l0: float = _param("Leg rest length.", _POSITIVE, unit="m")
    b: float | None = _param(
        "Leg damping coefficient. Give b or zeta0, not both; neither means a lossless leg. "
        "The leg must be underdamped: b < 2 sqrt(m k).", _NONNEGATIVE, None, unit="N s/m")
    zeta0: float | None = _param(
        "Leg damping ratio b / (2 sqrt(m k)) (seed000's zeta0, seed001's xi0); the "
        "alternative to b. Below 1 (underdamped), the regime the seeds' maps are derived in.",
        _Number(0.0, 1.0, high_open=True), None)
    g: float = _param("Gravitational acceleration.", _POSITIVE, 9.81, unit="m/s^2")

    def _cross(self):
        if self.b is not None and self.zeta0 is not None:
            yield ("zeta0",), "give model.b or model.zeta0, not both"
        if self.b is not None and self.damping_ratio >= 1.0:
            yield ("b",), (f"out of range: the leg must be underdamped, b < 2 sqrt(m k) = "
                           f"{2 * math.sqrt(self.m * self.k):.6g}; got {self.b!r}")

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
        """The :class:`~slipoc.SLIP` or :class:`~slipoc.BSLIP` these parameters describe."""
        from .bslip import BSLIP
        from .slip import SLIP
        cls = SLIP if self.type == "slip" else BSLIP
        return cls(m=self.m, k=self.k, l0=self.l0, b=self.damping, g=self.g)


def _touchdown(low):
    return _AnyOf(_Number(low, _HALF_PI, low_open=True, high_open=True), _Text(("neutral",)),
                  _Table(NeutralOffset),
                  _Array(_Number(low, _HALF_PI, low_open=True, high_open=True)))


_PER_STRIDE_POSITIVE = _AnyOf(_POSITIVE, _Array(_POSITIVE))
_DENSE_DOC = ("Record dense samples (trajectory.csv and the force panel of the plot).")
_DT_DOC = ("Spacing of the dense samples. With stiffness_update, steps after the first "
           "update are sampled at the default 1e-3 s (BSLIP.simulate does not carry it yet).")


def _check_lengths(obj, n: int, count_key: str, names):
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, tuple) and len(v) != n:
            yield (name,), f"has {len(v)} values; {count_key} = {n} needs exactly one per " \
                           f"{'stride' if count_key == 'n_strides' else 'step'}"


@_documented
@dataclass(frozen=True, kw_only=True)
class RunningSimulation(_Schema):
    """``[simulation]`` for ``model.type = "slip"``: strides from an apex (seed000)."""

    apex_height: float = _param("Height of the initial apex above the ground y = 0.",
                                _POSITIVE, unit="m")
    apex_speed: float = _param("Forward speed at the initial apex.", _NONNEGATIVE, unit="m/s")
    n_strides: int = _param("Number of strides (apex to apex) to simulate.",
                            _Number(1, 10000, integer=True))
    touchdown_angle: object = _param(
        'Leg angle at touchdown, from the vertical, positive with the foot ahead: a number, '
        '"neutral" (the neutral angle of the lossless leg at the initial apex, over '
        'terrain[0]), a table {neutral_offset = ...} (relative to that neutral angle) or an '
        'array with one angle per stride.', _touchdown(-_HALF_PI), unit="rad")
    decompression_stiffness: object = _param(
        "Stiffness from bottom to liftoff (default k): one value or one per stride.",
        _PER_STRIDE_POSITIVE, None, unit="N/m")
    liftoff_length: object = _param(
        "Commanded liftoff leg length (seed000 (15)), in (0.05 l0, l0]: one value or one "
        "per stride; default l0.", _PER_STRIDE_POSITIVE, None, unit="m")
    terrain: tuple | None = _param("Ground height under each touchdown, one per stride "
                                   "(default all 0).", _Array(_Number()), None, unit="m")
    dense: bool = _param(_DENSE_DOC, _Flag(), True)
    dense_dt: float = _param("Spacing of the dense samples.", _DENSE_DT, 0.001, unit="s")

    @property
    def count(self) -> int:
        return self.n_strides

    def _cross(self):
        return _check_lengths(self, self.n_strides, "n_strides",
                              ("touchdown_angle", "decompression_stiffness", "liftoff_length",
                               "terrain"))


@_documented
@dataclass(frozen=True, kw_only=True)
class WalkingSimulation(_Schema):
    """``[simulation]`` for ``model.type = "bslip"``: steps from a VLO (seed001 s.4)."""

    vlo_height: float = _param("Height of the mass at the initial VLO (the stance leg "
                               "vertical), in (0.05 l0, l0].", _POSITIVE, unit="m")
    vlo_speed: float = _param("Forward speed at the initial VLO.", _POSITIVE, unit="m/s")
    vlo_vertical_speed: float = _param("Vertical speed at the initial VLO.", _Number(), 0.0,
                                       unit="m/s")
    n_steps: int = _param("Number of steps (VLO to VLO) to simulate.",
                          _Number(1, 10000, integer=True))
    touchdown_angle: object = _param(
        'Swing-leg angle at touchdown from the vertical (seed001: alpha = pi/2 - angle): a '
        'number, "neutral" (the symmetric step of the lossless walker at the initial VLO '
        'height and speed), a table {neutral_offset = ...} or an array with one angle per '
        'step.', _touchdown(0.0), unit="rad")
    stiffness_update: object = _param(
        "Stiffness of both legs from each step's virtual bottom on (seed001 (63)); it "
        "carries over to later steps. One value or one per step; default: no update.",
        _PER_STRIDE_POSITIVE, None, unit="N/m")
    dense: bool = _param(_DENSE_DOC, _Flag(), True)
    dense_dt: float = _param(_DT_DOC, _DENSE_DT, 0.001, unit="s")

    @property
    def count(self) -> int:
        return self.n_steps

    def _cross(self):
        return _check_lengths(self, self.n_steps, "n_steps",
                              ("touchdown_angle", "stiffness_update"))


@_documented
@dataclass(frozen=True, kw_only=True)
class OutputSpec(_Schema):
    """``[output]``: where results go and which files are written."""

    dir: str | None = _param("Output folder, relative to the working directory (default "
                             "out/<problem file stem>); the command's --out overrides it.",
                             _Text(), None)
    figures: bool = _param("Write trajectory.png (the command's --no-plot overrides it).",
                           _Flag(), True)
    csv: bool = _param("Write events.csv and trajectory.csv.", _Flag(), True)


@_documented
@dataclass(frozen=True, kw_only=True)
class Problem(_Schema):
    """A whole problem file: ``[model]``, ``[simulation]`` and ``[output]``."""

    model: ModelSpec = _param("The model and its parameters.", _Table(ModelSpec))
    simulation: object = _param("The simulation: RunningSimulation or WalkingSimulation "
                                "by model.type.",
                                _AnyOf(_Table(RunningSimulation), _Table(WalkingSimulation)))
    output: OutputSpec = _param("Output options.", _Table(OutputSpec), OutputSpec())

    # Set by loads(), deliberately not annotated: they are not schema fields.
    file = None
    _lines = {}

    def _kind(self, f):
        if f.name != "simulation":
            return f.metadata["kind"]
        pair = (RunningSimulation, WalkingSimulation)
        t = self.model.type
        return _Table(*(pair if t == "slip" else pair[::-1]),
                      hint=f' with model.type = "{t}" (it is a key of the other model)')

    def _cross(self):
        sim, lo, l0 = self.simulation, self.model.collapse_length, self.model.l0
        name = "liftoff_length" if self.model.type == "slip" else "vlo_height"
        v = getattr(sim, name)
        for i, x in enumerate(v if isinstance(v, tuple) else (v,)):
            if x is not None and not lo < x <= l0:
                yield (("simulation", name) + ((i,) if isinstance(v, tuple) else ()),
                       f"out of range: must be in ({lo:g}, {l0:g}] (0.05 model.l0, "
                       f"model.l0]; got {x!r}")

    @property
    def running(self) -> bool:
        return self.model.type == "slip"

    def error(self, parts, message: str) -> ProblemFileError:
        """A :class:`ProblemFileError` for the key at ``parts``, with its file line."""
        return ProblemFileError(message, _dotted(parts), _line_for(self._lines, parts),
                                self.file)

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
            where = f"apex height {sim.apex_height:g} m (ground {hg:g} m), speed " \
                    f"{sim.apex_speed:g} m/s"
        else:
            neutral = model.neutral_angle(sim.vlo_height, sim.vlo_speed)
            where = f"VLO height {sim.vlo_height:g} m, speed {sim.vlo_speed:g} m/s"
        if not math.isfinite(neutral):
            raise self.error(("simulation", "touchdown_angle"),
                             f"no neutral touchdown angle exists at {where}; give the "
                             "angle as a number")
        theta = neutral + (ta.neutral_offset if isinstance(ta, NeutralOffset) else 0.0)
        low = -_HALF_PI if self.running else 0.0
        if not low < theta < _HALF_PI:
            raise self.error(("simulation", "touchdown_angle", "neutral_offset"),
                             f"out of range: the neutral angle {neutral:.6g} plus the offset "
                             f"is {theta:.6g} rad, outside ({low:g}, pi/2)")
        return (theta,) * n, neutral

    def to_toml(self) -> str:
        """The problem as TOML text that :func:`loads` reads back to an equal Problem."""
        out = ["# slipoc problem file"]
        for table in ("model", "simulation", "output"):
            obj = getattr(self, table)
            out.append(f"\n[{table}]")
            for f in fields(obj):
                v = getattr(obj, f.name)
                if v is not None:
                    unit = f.metadata["unit"]
                    out.append(f"{f.name} = {_toml_value(v)}" + (f"  # {unit}" if unit else ""))
        return "\n".join(out) + "\n"


# -- loading ---------------------------------------------------------------------------
def load(path) -> Problem:
    """Read and validate a problem file; raises :class:`ProblemFileError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ProblemFileError(f"cannot read the problem file: {e}", file=str(path)) from None
    return loads(text, file=str(path))


def loads(text: str, file: str | None = None) -> Problem:
    """Parse and validate problem-file text (``file`` is only used in messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"at line (\d+)", str(e))
        line = int(m.group(1)) if m else max(1, len(text.splitlines()))
        raise ProblemFileError(f"TOML syntax error: {e}", "", line, file) from None
    lines = _KeyLines(text).map
    try:
        problem = _Table(Problem).check(data)
    except _Bad as e:
        raise ProblemFileError(e.bare, _dotted(e.parts), _line_for(lines, e.parts),
                               file) from None
    object.__setattr__(problem, "file", file)
    object.__setattr__(problem, "_lines", lines)
    return problem


def _line_for(lines: dict, parts) -> int | None:
    """Line of the key at ``parts``, else of its nearest enclosing key or table."""
    parts = tuple(parts)
    while parts:
        if parts in lines:
            return lines[parts]
        parts = parts[:-1]
    return None


_BARE = re.compile(r"[A-Za-z0-9_-]+")
_SCALAR = re.compile(r"[^,\]}\r\n#]*")


class _KeyLines:
    """Line (1-based) of every key, table header and array element of a TOML text.

    Only ever run on text tomllib accepted, so it scans structure (headers,
    dotted and quoted keys, inline tables, nested and multi-line arrays,
    strings with their escapes) without re-checking syntax. ``map`` maps key
    paths (tuples; array elements by index) to lines; a gap in this scanner
    leaves lines out rather than raising, so it can never hide the real error.
    """

    def __init__(self, text: str):
        self.s, self.i, self.map = text, 0, {}
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]
        try:
            self._document()
        except (IndexError, ValueError, AttributeError, tomllib.TOMLDecodeError):
            pass

    def _note(self, path, at: int):
        self.map.setdefault(path, bisect_right(self.starts, at))

    def _ws(self, newlines: bool):
        s = self.s
        while self.i < len(s):
            c = s[self.i]
            if c in " \t" or (newlines and c in "\r\n"):
                self.i += 1
            elif c == "#":
                j = s.find("\n", self.i)
                self.i = len(s) if j < 0 else j
            else:
                return

    def _document(self):
        table, counts = (), {}
        while True:
            self._ws(True)
            if self.i >= len(self.s):
                return
            at, aot = self.i, self.s.startswith("[[", self.i)
            if self.s[self.i] == "[":
                self.i += 2 if aot else 1
                key = self._key()
                self._ws(False)
                self.i += 2 if aot else 1
                self._note(key, at)
                if aot:  # [[x]]: the n-th element of the array of tables x
                    counts[key] = counts.get(key, -1) + 1
                    key = key + (counts[key],)
                    self._note(key, at)
                table = key
            else:
                self._pair(table)

    def _pair(self, table):
        at = self.i
        key = self._key()
        for j in range(1, len(key) + 1):
            self._note(table + key[:j], at)
        self._ws(False)
        if self.s[self.i] != "=":
            raise ValueError("scanner lost its place")
        self.i += 1
        self._ws(False)
        self._value(table + key)

    def _key(self) -> tuple:
        parts = []
        while True:
            self._ws(False)
            if self.s[self.i] in "\"'":
                j = self.i
                self._string()
                parts.append(tomllib.loads("k = " + self.s[j:self.i])["k"])
            else:
                m = _BARE.match(self.s, self.i)
                parts.append(m.group())
                self.i = m.end()
            self._ws(False)
            if self.s[self.i] != ".":
                return tuple(parts)
            self.i += 1

    def _string(self):
        s, i = self.s, self.i
        quote = s[i:i + 3] if s[i:i + 3] in ('"""', "'''") else s[i]
        basic = quote[0] == '"'
        i += len(quote)
        while not s.startswith(quote, i):
            i += 2 if basic and s[i] == "\\" else 1
            if i > len(s):
                raise ValueError("unterminated string")
        i += len(quote)
        if len(quote) == 3:  # a multi-line string may end with one or two quotes of content
            for _ in range(2):
                if i < len(s) and s[i] == quote[0]:
                    i += 1
        self.i = i

    def _value(self, path):
        c = self.s[self.i]
        if c in "\"'":
            self._string()
        elif c == "[":
            self.i += 1
            n = 0
            while True:
                self._ws(True)
                if self.s[self.i] == "]":
                    self.i += 1
                    return
                before = self.i
                self._note(path + (n,), self.i)
                self._value(path + (n,))
                self._ws(True)
                if self.s[self.i] == ",":
                    self.i += 1
                if self.i == before:
                    raise ValueError("scanner lost its place")
                n += 1
        elif c == "{":
            self.i += 1
            while True:
                self._ws(True)
                if self.s[self.i] == "}":
                    self.i += 1
                    return
                if self.s[self.i] == ",":
                    self.i += 1
                    continue
                self._pair(path)
        else:
            self.i = _SCALAR.match(self.s, self.i).end()


# -- the reference text of docs/problem-files.md -------------------------------------------
def schema_reference() -> str:
    """Markdown tables of every problem-file table (docs/problem-files.md embeds them)."""
    sections = [("[model]", ModelSpec), ('[simulation] with model.type = "slip"',
                                          RunningSimulation),
                ('[simulation] with model.type = "bslip"', WalkingSimulation),
                ("touchdown_angle = {neutral_offset = ...}", NeutralOffset),
                ("[output]", OutputSpec)]
    out = []
    for title, cls in sections:
        out += [f"### {title}", "", "| key | type and range | unit | default | meaning |",
                "| --- | --- | --- | --- | --- |"]
        for f in fields(cls):
            md = f.metadata
            default = "required" if f.default is MISSING else f"`{_default_text(f.default)}`"
            out.append(f"| `{f.name}` | {md['kind'].describe()} | {md['unit'] or '-'} | "
                       f"{default} | {md['doc']} |")
        out.append("")
    return "\n".join(out)
