"""One declaration per option: documented, typed, validated fields (the options layer).

Every option a user can set, from Python or from a problem file, is a field of a
frozen dataclass deriving from :class:`Schema`, declared once with
:func:`param`: its documentation, unit, default and allowed values (a *kind*).
The same declaration validates a Python call (``DeadbeatOptions(tol=-1)``
raises :class:`OptionError`, an :class:`~slipoc.InvalidParameterError` naming
the dotted key path) and a problem-file table (the loader adds the file and
line, :mod:`slipoc.problem`), and generates the reference docs
(:func:`documented`, docs/problem-files.md). A study's options compose the
runtime classes they configure (by inheritance or as nested tables), so no
default or range is written twice.

Kinds: :class:`Number`, :class:`Count` (an integer from 1: an empty study is an
error), :class:`Flag`, :class:`Text` (optionally a choice), :class:`Array`
(non-empty, optionally strictly increasing or without repeats), :class:`Range`
(``[lower, upper]`` with lower < upper), :class:`Table` (a nested schema),
:class:`Tagged` (a table, or an array of tables, whose ``type`` key selects
the schema), :class:`AxisOf` (a grid axis ``{low, high, n}``), :class:`AnyOf`;
an order between two fields of one table with ``param(above=, below=,
at_most=)``. A default that depends on the model is a :class:`Scaled` rule
(``Scaled("k", 0.5, 5.0)``: ``[0.5 k, 5 k]``), resolved by
:meth:`Schema.resolved` once the model is known.

This module imports nothing of slipoc but its errors, so every layer may use it.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping
from dataclasses import MISSING, Field, dataclass, field, fields, is_dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar, Self, TypeVar

from .errors import InvalidParameterError, ProblemFileError

if TYPE_CHECKING:
    import numpy as np

_HALF_PI = math.pi / 2

#: A key path: table keys (str) and array indices (int), outermost first.
KeyParts = tuple[str | int, ...]
#: What ``check_model`` and ``_cross`` yield: the offending key path and the message.
Refusals = Iterable[tuple[KeyParts, str]]


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _dotted(parts: Iterable[str | int]) -> str:
    """``model.k``, ``simulation.terrain[2]``; a key that is not a bare TOML key is quoted
    as TOML writes it (``model."a\\nb"``), so no control character reaches a message."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
            continue
        key = p if _BARE_KEY.fullmatch(p) else _toml_string(p)
        out += f".{key}" if out else key
    return out


class OptionError(ProblemFileError, InvalidParameterError):
    """An option failed its check; ``parts`` is its key path relative to the object checked.

    Both a :class:`~slipoc.ProblemFileError` (the loader adds the file and line)
    and an :class:`~slipoc.InvalidParameterError` (what a Python call raises);
    ``key_path`` (also ``name``) is the dotted path, e.g. ``"bounds.stiffness"``.
    """

    def __init__(self, message: str, parts: Iterable[str | int] = ()) -> None:
        self.parts, self.bare = tuple(parts), message
        self.key_path, self.line, self.file = _dotted(self.parts), None, None
        self.name, self.value, self.allowed = self.key_path, None, message
        # Neither base's __init__: each would pass its own arguments up the other's chain.
        Exception.__init__(self, (f"[{self.key_path}] " if self.key_path else "") + message)

    def within(self, *prefix: str | int) -> OptionError:
        return OptionError(self.bare, prefix + self.parts)


_Bad = OptionError


def _type_name(v: object) -> str:
    for types, name in (
        (bool, "a boolean"),
        (int, "an integer"),
        (float, "a float"),
        (str, "a string"),
        ((list, tuple), "an array"),
        (dict, "a table"),
    ):
        if isinstance(v, types):
            return name
    return "a table" if is_dataclass(v) else f"a {type(v).__name__}"


#: The longest value text quoted in a message (a huge or deeply nested value is cut).
_QUOTE_MAX = 80


def _got(v: object) -> str:
    if is_dataclass(v):
        return f"got a {type(v).__name__}"
    if isinstance(v, dict):
        return "got a table"
    return f"got {_type_name(v)} {_quoted(v)}"


def _quoted(v: object) -> str:
    """The value as TOML text for a message, at most :data:`_QUOTE_MAX` characters."""
    try:
        text = _toml_value(v) if _writable(v) else repr(v)
    except (RecursionError, ValueError):  # nested too deep; an int too long for str()
        text = "[...]" if isinstance(v, (list, tuple)) else f"<{type(v).__name__}>"
    return text if len(text) <= _QUOTE_MAX else text[: _QUOTE_MAX - 3] + "..."


# -- TOML output -----------------------------------------------------------------------
def _writable(v: object) -> bool:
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


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, (_Schema, dict)):
        items = (v.to_dict() if isinstance(v, _Schema) else v).items()
        return (
            "{"
            + ", ".join(
                f"{k} = {_toml_value(x)}"
                for k, x in items
                if x is not None and not isinstance(x, Scaled)
            )
            + "}"
        )
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


# -- defaults that depend on the model -----------------------------------------------------
class Scaled:
    """A default that is a rule of the model: multiples of one of its parameters.

    ``Scaled("k", 0.5, 5.0)`` stands for ``(0.5 k, 5 k)``; ``Scaled("l0", 0.8)``
    for ``0.8 l0``. An options object holding a rule is complete but not yet
    numeric: :meth:`Schema.resolved` turns every rule into numbers for a given
    model (any object with the named attribute, e.g. ``SLIP`` or a model spec).
    Not a dataclass on purpose: it is a value, not a table.
    """

    __slots__ = ("of", "factors")

    def __init__(self, of: str, *factors: float) -> None:
        self.of, self.factors = of, tuple(float(f) for f in factors)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scaled) and (self.of, self.factors) == (other.of, other.factors)

    def __hash__(self) -> int:
        return hash((self.of, self.factors))

    def __repr__(self) -> str:
        return f"Scaled({self.of!r}, {', '.join(repr(f) for f in self.factors)})"

    def resolve(self, model: Any) -> float | tuple[float, ...]:
        """The rule's value for ``model``: a float for one factor, else a tuple."""
        base = float(getattr(model, self.of))
        values = tuple(f * base for f in self.factors)
        return values[0] if len(values) == 1 else values

    def __str__(self) -> str:
        parts = [f"{f:g} {self.of}" for f in self.factors]
        return parts[0] if len(parts) == 1 else "[" + ", ".join(parts) + "]"


# -- value kinds: what a field accepts (the validation lives here) -----------------------
class _Kind:
    """One kind of value: the type test, the range or choice check and the docs text."""

    expected = "a value"  # for "wrong type: expected ..." messages

    def matches(self, v: Any) -> bool:
        raise NotImplementedError

    def check(self, v: Any) -> Any:
        if not self.matches(v):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        return self._value(v)

    def _value(self, v: Any) -> Any:
        return v

    if TYPE_CHECKING:  # every concrete kind has one (the docs' "type and range" text)

        def describe(self) -> str: ...


class _Number(_Kind):
    def __init__(
        self,
        low: float = -math.inf,
        high: float = math.inf,
        *,
        low_open: bool = False,
        high_open: bool = False,
        integer: bool = False,
    ) -> None:
        self.low, self.high, self.low_open, self.high_open = low, high, low_open, high_open
        self.integer = integer
        self.expected = "an integer" if integer else "a number"

    def matches(self, v: Any) -> bool:
        return not isinstance(v, bool) and isinstance(v, int if self.integer else (int, float))

    def interval(self) -> str:
        def fmt(x: float) -> str:
            names = {math.inf: "inf", -math.inf: "-inf", _HALF_PI: "pi/2", -_HALF_PI: "-pi/2"}
            return names.get(x, f"{x:g}")

        lb = "(" if self.low_open or self.low == -math.inf else "["
        ub = ")" if self.high_open or self.high == math.inf else "]"
        return f"{lb}{fmt(self.low)}, {fmt(self.high)}{ub}"

    def _value(self, v: Any) -> Any:
        if isinstance(v, int) and not self.integer:
            try:  # a TOML integer may have any size; beyond the float range it is no number
                v = float(v)
            except OverflowError:
                raise _Bad(
                    f"out of range: must be in {self.interval()}; got {_quoted(v)}"
                ) from None
        if isinstance(v, float) and not math.isfinite(v):
            raise _Bad(f"must be a finite number in {self.interval()}; got {v!r}")
        if (
            v < self.low
            or v > self.high
            or (self.low_open and v == self.low)
            or (self.high_open and v == self.high)
        ):
            raise _Bad(f"out of range: must be in {self.interval()}; got {_quoted(v)}")
        return int(v) if self.integer else float(v)

    def describe(self) -> str:
        return f"{'integer' if self.integer else 'number'} in {self.interval()}"


class _Count(_Number):
    """A count (strides, grid points, levels...): an integer from ``low`` (at least 1) up.

    A count of zero would make an empty study, so the kind cannot be declared
    with a lower bound below 1.
    """

    def __init__(self, high: float = math.inf, low: int = 1) -> None:
        if low < 1:
            raise ValueError("a count starts at 1 or more")
        super().__init__(low, high, integer=True)


class _Flag(_Kind):
    expected = "a boolean (true or false)"

    def matches(self, v: Any) -> bool:
        return isinstance(v, bool)

    def describe(self) -> str:
        return "boolean"


class _Text(_Kind):
    """A string: one of ``choices``, or one that ``pattern`` matches whole (``what`` names
    the form in the message and the docs), or any."""

    def __init__(
        self,
        choices: Collection[str] | None = None,
        *,
        pattern: re.Pattern[str] | None = None,
        what: str = "",
    ) -> None:
        self.choices, self.pattern, self.what = choices, pattern, what
        self.expected = " or ".join(json.dumps(c) for c in choices) if choices else "a string"

    def matches(self, v: Any) -> bool:
        return isinstance(v, str)

    def _value(self, v: Any) -> Any:
        if self.choices and v not in self.choices:
            raise _Bad(f"must be {self.expected}; got {json.dumps(v)}")
        if self.pattern is not None and not self.pattern.fullmatch(v):
            raise _Bad(
                f"must be {self.what or 'a string of the documented form'}; got {json.dumps(v)}"
            )
        return v

    def describe(self) -> str:
        if self.choices:
            return self.expected
        return f"string: {self.what}" if self.what else "string"


#: The word an array's description pluralises ("number", not "numbers" again).
_NUMBER = re.compile(r"\bnumber\b")


class _Array(_Kind):
    """A non-empty array whose items all have the kind ``item``.

    ``increasing``: the values must be strictly increasing (a grid's levels: no
    repeat, one order); ``distinct``: no value twice (a list of choices). The
    first offending element is named by its index, so the error points at it.
    """

    expected = "an array of numbers"

    def __init__(self, item: _Kind, *, increasing: bool = False, distinct: bool = False) -> None:
        self.item, self.increasing, self.distinct = item, increasing, distinct

    def matches(self, v: Any) -> bool:
        return isinstance(v, (list, tuple))

    def _value(self, v: Any) -> Any:
        if not v:
            raise _Bad("must not be empty")
        out: list[Any] = []
        for i, x in enumerate(v):
            try:
                out.append(self.item.check(x))
            except _Bad as e:
                raise e.within(i) from None
        for i in range(1, len(out)):
            if self.increasing and not out[i - 1] < out[i]:
                raise _Bad(
                    f"must be strictly increasing; got {_toml_value(out[i])} after "
                    f"{_toml_value(out[i - 1])}",
                    (i,),
                )
            if self.distinct and out[i] in out[:i]:
                raise _Bad(f"must not repeat a value; got {_toml_value(out[i])} twice", (i,))
        return tuple(out)

    def _constraints(self) -> str:
        return (", strictly increasing" if self.increasing else "") + (
            ", no value twice" if self.distinct else ""
        )

    def describe(self) -> str:
        return (
            "array of "
            + _NUMBER.sub("numbers", self.item.describe(), count=1)
            + self._constraints()
        )


class _Range(_Array):
    """A range pair ``[lower, upper]`` of values of kind ``item`` with lower < upper.

    A reversed or empty range is an error, never a silently reversed grid or
    an empty box.
    """

    expected = "an array [lower, upper]"

    def _value(self, v: Any) -> Any:
        if len(v) != 2:
            raise _Bad(
                f"must be [lower, upper] (two values); got {len(v)} value"
                + ("" if len(v) == 1 else "s")
            )
        lo, hi = super()._value(v)
        if not lo < hi:
            raise _Bad(f"must be [lower, upper] with lower < upper; got {_toml_value([lo, hi])}")
        return lo, hi

    def describe(self) -> str:
        return (
            f"[lower, upper] of {self.item.describe().replace('number', 'numbers', 1)}, "
            "lower < upper"
        )


class _Table(_Kind):
    def __init__(
        self, cls: type[_Schema], other: type[_Schema] | None = None, hint: str = ""
    ) -> None:
        self.cls, self.other, self.hint = cls, other, hint  # other: where a stray key belongs
        self.expected = "a table {" + ", ".join(f"{f.name} = ..." for f in fields(cls)) + "}"

    def matches(self, v: Any) -> bool:
        return isinstance(v, (dict, self.cls))

    def check(self, v: Any) -> Any:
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
                raise _Bad(
                    f"unknown key {json.dumps(key)}{hint}; allowed keys: " + ", ".join(names),
                    (key,),
                )
        for f in fields(self.cls):
            if f.name not in v and f.default is MISSING:
                raise _Bad(
                    f"required key is missing ({f.metadata['doc'].split('.')[0]})", (f.name,)
                )
        return self.cls(**v)

    def describe(self) -> str:
        return f"table (see {self.cls.__name__})"


class _AnyOf(_Kind):
    def __init__(self, *alternatives: _Kind) -> None:
        self.alternatives = alternatives
        names = [a.expected for a in alternatives]
        self.expected = ", ".join(names[:-1]) + " or " + names[-1]

    def matches(self, v: Any) -> bool:
        return any(a.matches(v) for a in self.alternatives)

    def check(self, v: Any) -> Any:
        for a in self.alternatives:
            if a.matches(v):
                return a.check(v)
        raise _Bad(f"wrong type: expected {self.expected}; {_got(v)}")

    def describe(self) -> str:
        return " or ".join(a.describe() for a in self.alternatives)


class _Never(_Kind):
    """A key that is not allowed in this context (the message says why)."""

    def __init__(self, message: str) -> None:
        self.message = message
        self.expected = "nothing"

    def matches(self, v: Any) -> bool:
        return True

    def check(self, v: Any) -> Any:
        raise _Bad(self.message)

    def describe(self) -> str:
        return "not allowed here"


class _Tagged(_Kind):
    """A table whose ``type`` key selects its schema, or (``many``) an array of such tables.

    ``choices`` maps each ``type`` value to a :class:`Schema` class. In a problem
    file, ``many`` is an array of tables (``[[study.constraint]]``); each element's
    errors name its index (``study.constraint[2].lower``), and the loader adds its
    line. A table may also be given as an instance of one of the classes. ``choices``
    may be a function that returns the mapping, asked when a value is checked (a registry
    filled on import, such as the study types); ``what`` names the tag in messages.
    ``into``, if given, is a class built as ``into(tag, table)`` from each checked table,
    for a value that must keep its tag (the ``[study]`` table's :class:`slipoc.problem.StudySpec`);
    an instance of it is taken as already checked.
    """

    def __init__(
        self,
        choices: Mapping[str, type[_Schema]] | Callable[[], Mapping[str, type[_Schema]]],
        *,
        many: bool = False,
        key: str = "type",
        what: str = "",
        into: type | None = None,
    ) -> None:
        self._choices, self.many, self.key, self.what = choices, many, key, what or key
        self.into = into

    @property
    def choices(self) -> dict[str, type[_Schema]]:
        return dict(self._choices() if callable(self._choices) else self._choices)

    @property
    def expected(self) -> str:  # type: ignore[override]  # a class attribute of _Kind
        one = "a table with " + self.key + " = " + " or ".join(map(json.dumps, self.choices))
        return f"an array of tables, each {one[2:]}" if self.many else one

    def _done(self) -> tuple[type, ...]:
        """The types of an already checked table: ``into``, else the choices' classes."""
        return (self.into,) if self.into is not None else tuple(self.choices.values())

    def matches(self, v: Any) -> bool:
        if self.many:
            return isinstance(v, (list, tuple))
        return isinstance(v, (dict, *self._done()))

    def _one(self, v: Any) -> Any:
        if isinstance(v, self._done()):
            return v
        if not isinstance(v, dict):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        if self.key not in v:
            raise _Bad(
                f"required key is missing: {self.key} = "
                + " or ".join(json.dumps(c) for c in self.choices),
                (self.key,),
            )
        tag, choices = v[self.key], self.choices
        if not isinstance(tag, str) or tag not in choices:  # [] or {} is no key either
            raise _Bad(
                f"unknown {self.what} {json.dumps(tag)}; one of "
                + ", ".join(json.dumps(c) for c in choices),
                (self.key,),
            )
        rest = _Table(choices[tag]).check({k: x for k, x in v.items() if k != self.key})
        return rest if self.into is None else self.into(tag, rest)

    def check(self, v: Any) -> Any:
        if not self.matches(v):
            raise _Bad(f"wrong type: expected {self.expected}, {_got(v)}")
        if not self.many:
            return self._one(v)
        out = []
        for i, item in enumerate(v):
            try:
                out.append(self._one(item))
            except _Bad as e:
                raise e.within(i) from None
        return tuple(out)

    def describe(self) -> str:
        names = ", ".join(json.dumps(c) for c in self.choices)
        return (
            f"array of tables selected by {self.key} ({names})"
            if self.many
            else f"table selected by {self.key} ({names})"
        )


_ORDER: dict[str, tuple[str, Callable[[Any, Any], bool]]] = {
    "above": (">", lambda a, b: a > b),
    "below": ("<", lambda a, b: a < b),
    "at_most": ("<=", lambda a, b: a <= b),
}


def _param(
    doc: str,
    kind: _Kind,
    default: Any = MISSING,
    unit: str = "",
    *,
    above: str | None = None,
    below: str | None = None,
    at_most: str | None = None,
) -> Any:
    """A schema field: ``doc`` (first sentence is the summary), ``kind``, ``unit``.

    ``above``, ``below``, ``at_most`` name another field of the same table that
    this one must be greater than, less than, or at most: a range given as two
    keys (``height_max`` with ``above="height_min"``) or a count bounded by
    another (``steady_strides`` with ``at_most="n_strides"``). The check runs
    after every field has passed its own kind, and the error names this key.
    """
    order = tuple(
        (rel, other)
        for rel, other in (("above", above), ("below", below), ("at_most", at_most))
        if other
    )
    md = {"doc": doc, "kind": kind, "unit": unit, "order": order}
    return field(metadata=md) if default is MISSING else field(default=default, metadata=md)


def _field_of(cls: type[_Schema], name: str, default: Any = MISSING) -> Any:
    """The field ``name`` of the Schema ``cls``, for another table to compose by reference.

    Its documentation, kind, unit and order relations are ``cls``'s, and so is its
    default unless the composing table gives its own (a study that reproduces a
    paper's figure with that figure's setting). A study that passes a field on to
    the runtime class it configures declares it this way instead of again.
    """
    f = cls.__dataclass_fields__[name]
    default = f.default if default is MISSING else default
    if default is MISSING:
        return field(metadata=f.metadata)
    return field(default=default, metadata=f.metadata)


def rule_of(cls: type, name: str) -> Scaled:
    """The model rule that the field ``name`` of ``cls`` declares as its default, for code
    that builds on the declared rule (``rule_of(InputBounds, "stiffness").factors``)
    instead of writing its numbers again; a TypeError if the default is not a rule."""
    rule = {f.name: f.default for f in fields(cls)}[name]
    if not isinstance(rule, Scaled):
        raise TypeError(f"{cls.__name__}.{name}: the default is not a model rule")
    return rule


def per_stride(value: Any, n: int) -> list[Any]:
    """The ``n`` values of an option given as one value (or None) for every stride or step,
    or as an array of one value per stride (a tuple once validated)."""
    return list(value) if isinstance(value, tuple) else [value] * n


def count_mismatches(table: _Schema, names: Iterable[str], n: int, needs: str) -> Refusals:
    """``(key parts, message)`` of each field of ``table`` named in ``names`` that is given
    as an array whose length is not the ``n`` strides or steps it is for; ``needs`` ends
    the message (``"needs one per stride (3)"``)."""
    for name in names:
        v = getattr(table, name)
        if isinstance(v, tuple) and len(v) != n:
            yield (name,), f"has {len(v)} values; {needs}"


def _field_text(f: Field[Any]) -> str:
    """The "type and range" text of a field: its kind, then its order relations."""
    out = f.metadata["kind"].describe()
    for rel, other in f.metadata.get("order", ()):
        out += f", {_ORDER[rel][0]} {other}"
    return out


_S = TypeVar("_S", bound="_Schema")


def _documented(cls: type[_S]) -> type[_S]:
    """Append a numpydoc Attributes section generated from the field metadata."""
    lines = [
        "",
        "    Validated on construction: a value its field does not allow raises",
        "    :class:`~slipoc.options.OptionError` (an :class:`~slipoc.InvalidParameterError`",
        "    naming the key path).",
        "",
        "    Attributes",
        "    ----------",
    ]
    for f in fields(cls):
        md = f.metadata
        default = "required" if f.default is MISSING else f"default {_default_text(f.default)}"
        unit = f" [{md['unit']}]" if md["unit"] else ""
        lines.append(f"    {f.name} : {_field_text(f)}{unit}, {default}")
        lines.append(f"        {md['doc']}")
    cls.__doc__ = (cls.__doc__ or "").rstrip() + "\n" + "\n".join(lines) + "\n"
    return cls


def _reference(cls: type[_S], title: str, *, path: str = "", intro: str = "") -> str:
    """Markdown reference of the table ``cls``: a ``title`` line, ``intro`` (if any), and
    a row per field (key, type and range, unit, default, meaning). With ``path`` (the
    table's key path, e.g. ``"study"``), every table nested in it follows, once each,
    under ``#### path.key (Class)``; docs/problem-files.md is made of these."""
    head = [
        "| key | type and range | unit | default | meaning |",
        "| --- | --- | --- | --- | --- |",
    ]
    out = [title, intro or ""] + head
    for f in fields(cls):
        md = f.metadata
        default = "required" if f.default is MISSING else f"`{_default_text(f.default)}`"
        out.append(
            f"| `{f.name}` | {_field_text(f)} | {md['unit'] or '-'} | {default} | {md['doc']} |"
        )
    out.append("")
    seen: set[type] = set()

    def nested(table: type[_Schema], where: str) -> None:
        for f in fields(table):
            kind = f.metadata["kind"]
            for k in (kind, *getattr(kind, "alternatives", ())):
                subs = [("", getattr(k, "cls", None))]
                if isinstance(k, _Tagged):  # each table a `type` selects, under its tag
                    subs = [(f" {k.key} = {json.dumps(t)}", c) for t, c in k.choices.items()]
                for tag, sub in subs:
                    if sub is not None and sub not in seen:
                        seen.add(sub)
                        title = f"#### {where}.{f.name}{tag} ({sub.__name__})"
                        out.append(_reference(sub, title, intro=_summary(sub) if tag else ""))
                        nested(sub, f"{where}.{f.name}")

    if path:
        nested(cls, path)
    return "\n".join(out)


def _summary(cls: type) -> str:
    """The first paragraph of a class docstring, on one line (a Tagged table's meaning)."""
    text = (cls.__doc__ or "").split("\n\n")[0]
    return " ".join(text.split())


def _default_text(v: object) -> str:
    if isinstance(v, Scaled):
        return str(v)
    return "none" if v is None else _toml_value(v)


class _Schema:
    """Validation shared by every table: each field by its kind, then cross checks."""

    if TYPE_CHECKING:  # set by @dataclass on every subclass (what fields() reads)
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if (v is None and f.default is None) or isinstance(v, Scaled):
                continue  # None where None is the default; a model rule (resolved later)
            try:
                v = self._kind(f).check(v)
            except _Bad as e:
                raise e.within(f.name) from None
            object.__setattr__(self, f.name, v)
        for f in fields(self):
            for rel, other in f.metadata.get("order", ()):
                v, w = getattr(self, f.name), getattr(self, other)
                if v is None or w is None or isinstance(v, Scaled) or isinstance(w, Scaled):
                    continue
                if not _ORDER[rel][1](v, w):
                    raise _Bad(
                        f"must be {_ORDER[rel][0]} {other} = {_toml_value(w)}; got "
                        f"{_toml_value(v)}",
                        (f.name,),
                    )
        for parts, message in self._cross():
            raise _Bad(message, parts)

    def _kind(self, f: Field[Any]) -> _Kind:
        return f.metadata["kind"]

    def _cross(self) -> Refusals:
        return ()

    def resolved(self, model: Any) -> Self:
        """A copy with every :class:`Scaled` rule, here and in nested tables, made numeric.

        The resolved values are validated by their fields' kinds like any value,
        so a rule that gives an out-of-range number for this model is an error.
        """
        changes: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Scaled):
                changes[f.name] = v.resolve(model)
            elif isinstance(v, _Schema):
                changes[f.name] = v.resolved(model)
        return replace(self, **changes) if changes else self

    def shared(self, cls: type[_Schema]) -> dict[str, Any]:
        """This table's values of the fields it shares with ``cls`` (by name): what a study
        passes on to the runtime class it composes, e.g. ``cls(**study.shared(cls))``."""
        mine = self.__dataclass_fields__
        return {f.name: getattr(self, f.name) for f in fields(cls) if f.name in mine}

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (arrays as lists, nested tables as dicts, None kept)."""

        def plain(v: Any) -> Any:
            if hasattr(v, "to_dict"):  # nested tables and the [study] spec
                return v.to_dict()
            if isinstance(v, Scaled):  # a model rule: "the default", as a file omits it
                return None
            return list(v) if isinstance(v, tuple) else v

        return {f.name: plain(getattr(self, f.name)) for f in fields(self)}


@_documented
@dataclass(frozen=True, kw_only=True)
class _Axis(_Schema):
    """A grid axis ``{low = ..., high = ..., n = ...}``: n evenly spaced values, both ends
    included; n = 1 is the single value low (then high must equal low)."""

    low: float = _param("First value.", _Number())
    high: float = _param("Last value: above low (equal to it when n = 1).", _Number())
    n: int = _param("Number of values.", _Count(1000))

    def _cross(self) -> Iterator[tuple[KeyParts, str]]:
        # A reversed axis used to run as a reversed grid, and n = 1 with low < high
        # silently dropped high: both are refused.
        if self.n == 1 and self.high != self.low:
            yield (
                ("high",),
                (
                    f"must equal low = {_toml_value(self.low)} when n = 1 (one "
                    f"value); got {_toml_value(self.high)}"
                ),
            )
        elif self.n > 1 and not self.low < self.high:
            yield (
                ("high",),
                (
                    f"must be > low = {_toml_value(self.low)} for n = {self.n} "
                    f"values; got {_toml_value(self.high)}"
                ),
            )

    def values(self, small_n: int | None = None) -> np.ndarray:
        """The axis values (at most ``small_n`` of them, ends kept), a numpy array."""
        import numpy as np

        n = self.n if small_n is None else min(self.n, small_n)
        return np.linspace(self.low, self.high, n) if n > 1 else np.array([self.low])


_Axis.__name__ = _Axis.__qualname__ = "Axis"  # the name the docs and messages show


class _AxisOf(_Table):
    """A grid axis table (:class:`_Axis`) whose ``low`` and ``high`` have the kind ``item``
    (so every grid value is one the study accepts)."""

    def __init__(self, item: _Kind) -> None:
        super().__init__(_Axis)
        self.item = item

    def check(self, v: Any) -> Any:
        axis = super().check(v)
        for name in ("low", "high"):
            try:
                self.item.check(getattr(axis, name))
            except _Bad as e:
                raise e.within(name) from None
        return axis

    def describe(self) -> str:
        return "table {low, high, n} (see Axis) of " + self.item.describe().replace(
            "number", "numbers", 1
        )


# -- the public names -------------------------------------------------------------------------
Schema = _Schema
param = _param
field_of = _field_of
reference = _reference
documented = _documented
Number = _Number
Count = _Count
Flag = _Flag
Text = _Text
Array = _Array
Range = _Range
Table = _Table
Tagged = _Tagged
Axis = _Axis
AxisOf = _AxisOf
AnyOf = _AnyOf
Never = _Never

__all__ = [
    "Schema",
    "param",
    "field_of",
    "reference",
    "documented",
    "Number",
    "Count",
    "Flag",
    "Text",
    "Array",
    "Range",
    "Table",
    "Tagged",
    "Axis",
    "AxisOf",
    "AnyOf",
    "Never",
    "Scaled",
    "rule_of",
    "per_stride",
    "count_mismatches",
    "OptionError",
    "KeyParts",
    "Refusals",
]
