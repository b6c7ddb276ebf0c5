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

from .options import (
    KeyParts,
    Scaled,
    Table,  # noqa: F401  (tests/fuzz_files_strategies.py imports it here)
    _toml_value,
)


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

    def _pair(self, table: KeyParts) -> None:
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

    def _key(self) -> KeyParts:
        parts: list[str | int] = []
        while True:
            self._ws(False)
            if self.s[self.i] in "\"'":
                j = self.i
                self._string()
                parts.append(tomllib.loads("k = " + self.s[j : self.i])["k"])
            else:
                m = _BARE.match(self.s, self.i)
                if m is None:
                    raise ValueError("scanner lost its place")
                parts.append(m.group())
                self.i = m.end()
            self._ws(False)
            if self.s[self.i] != ".":
                return tuple(parts)
            self.i += 1

    def _string(self) -> None:
        s, i = self.s, self.i
        quote = s[i : i + 3] if s[i : i + 3] in ('"""', "'''") else s[i]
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

    def _value(self, path: KeyParts) -> None:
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
        else:  # a number, date, boolean: up to the next separator (the pattern matches empty)
            self.i = _SCALAR.match(self.s, self.i).end()  # type: ignore[union-attr]
