"""The TOML side of the problem files (:mod:`slipoc.problem`), none of it schema-specific.

* :func:`_write_table`: the TOML lines of a schema table (the values through
  :func:`slipoc.options._toml_value`, a field's unit as a trailing comment);
* :class:`_KeyLines`: the line of each dotted key path of a TOML text, so that an
  error can point into the file (:func:`_line_for`).

The declarations themselves (kinds, ``Schema``, ``param``) are :mod:`slipoc.options`.
"""

from __future__ import annotations

import re
import tomllib
from bisect import bisect_right
from collections.abc import Iterable
from dataclasses import fields
from typing import Any

from .options import KeyParts, Scaled, _toml_value


def _write_table(name: str, table: Any, lead: Iterable[tuple[str, Any]] = ()) -> list[str]:
    """The lines of the TOML table ``[name]``: the ``lead`` (key, value) pairs, then every
    field of the Schema ``table``. None values and model rules are left out (they load
    back as their defaults); a field's unit becomes a trailing comment."""
    out = [f"\n[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in lead]
    for f in fields(table):
        v = getattr(table, f.name)
        if v is not None and not isinstance(v, Scaled):
            unit = f.metadata["unit"]
            out.append(f"{f.name} = {_toml_value(v)}" + (f"  # {unit}" if unit else ""))
    return out


# -- key lines: the line of each key path of a TOML text, for error messages ---------------
def _line_for(lines: dict[KeyParts, int], parts: Iterable[str | int]) -> int | None:
    """Line of the key at ``parts``, else of the first key or table inside it (a key that
    appears only in a dotted header such as ``[a.b]``), else of its nearest enclosing key
    or table."""
    parts = tuple(parts)
    if parts and parts not in lines:
        inside = [line for key, line in lines.items() if key[: len(parts)] == parts]
        if inside:
            return min(inside)
    while parts:
        if parts in lines:
            return lines[parts]
        parts = parts[:-1]
    return None


_BARE = re.compile(r"[A-Za-z0-9_-]+")
_SCALAR = re.compile(r"[^,\]}\r\n#]*")
#: A TOML string of any of the four kinds (a multi-line one may end with one or two quotes
#: of content just before its closing delimiter), and a key part: bare or quoted.
_STRING = re.compile(
    r'"""(?:\\.|[^\\])*?"""(?:"{0,2})|\'\'\'.*?\'\'\'(?:\'{0,2})|"(?:\\.|[^"\\])*"|\'[^\']*\'',
    re.S,
)
_KEY_PART = re.compile(r'[A-Za-z0-9_-]+|"(?:\\.|[^"\\])*"|\'[^\']*\'')
#: Blank space and comments, on one line or (True) across lines.
_SPACE = {False: re.compile(r"(?:[ \t]|#[^\n]*)*"), True: re.compile(r"(?:[ \t\r\n]|#[^\n]*)*")}


class _KeyLines:
    """Line (1-based) of every key, table header and array element of a TOML text.

    Only ever run on text tomllib accepted, so it scans structure (headers,
    dotted and quoted keys, inline tables, nested and multi-line arrays,
    strings with their escapes) without re-checking syntax. ``map`` maps key
    paths (tuples; array elements by index) to lines; a gap in this scanner
    leaves lines out rather than raising, so it can never hide the real error.
    """

    def __init__(self, text: str) -> None:
        self.s, self.i = text, 0
        self.map: dict[KeyParts, int] = {}
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]
        try:
            self._document()
        except (IndexError, ValueError, AttributeError, RecursionError, tomllib.TOMLDecodeError):
            pass

    def _note(self, path: KeyParts, at: int) -> None:
        self.map.setdefault(path, bisect_right(self.starts, at))

    def _ws(self, newlines: bool) -> None:
        self.i = _SPACE[newlines].match(self.s, self.i).end()  # type: ignore[union-attr]

    def _match(self, pattern: re.Pattern[str]) -> str:
        """The text ``pattern`` matches here, stepped over (ValueError if it does not)."""
        m = pattern.match(self.s, self.i)
        if m is None:
            raise ValueError("scanner lost its place")
        self.i = m.end()
        return m.group()

    def _document(self) -> None:
        table: KeyParts = ()
        counts: dict[KeyParts, int] = {}
        while True:
            self._ws(True)
            if self.i >= len(self.s):
                return
            at, aot = self.i, self.s.startswith("[[", self.i)
            if self.s[self.i] == "[":
                self.i += 2 if aot else 1
                key = self._key()
                self.i += 2 if aot else 1
                self._note(key, at)
                if aot:  # [[x]]: the n-th element of the array of tables x
                    counts[key] = counts.get(key, -1) + 1
                    key = key + (counts[key],)
                    self._note(key, at)
                table = key
            else:
                self._pair(table)

    def _pair(self, table: KeyParts) -> None:
        at = self.i
        key = self._key()
        for j in range(1, len(key) + 1):
            self._note(table + key[:j], at)
        if self.s[self.i] != "=":
            raise ValueError("scanner lost its place")
        self.i += 1
        self._ws(False)
        self._value(table + key)

    def _key(self) -> KeyParts:
        """A dotted key and the blank space after it."""
        parts: list[str | int] = []
        while True:
            self._ws(False)
            part = self._match(_KEY_PART)
            parts.append(part if _BARE.fullmatch(part) else tomllib.loads("k = " + part)["k"])
            self._ws(False)
            if self.s[self.i] != ".":
                return tuple(parts)
            self.i += 1

    def _value(self, path: KeyParts) -> None:
        c = self.s[self.i]
        if c in "\"'":
            self._match(_STRING)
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
        else:  # a number, date, boolean: up to the next separator (the pattern matches empty)
            self._match(_SCALAR)
