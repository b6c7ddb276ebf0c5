"""Named symbolic handles of a gait OCP: states at events, per-stride inputs, errors.

Every handle wraps casadi SX expressions of the NLP's decision variables and
parameters, so a user writes constraints and costs with them as with
``casadi.Opti`` (``ocp.subject_to(ocp.apex[3].y >= 1.2)``). A handle names
its fields (``.t .x .y .dx .dy`` of an event, ``.touchdown_angle`` of the
inputs) and stacks them with ``.vector``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TypeVar, overload

import casadi as ca

from ...errors import InvalidParameterError, SlipocError


class UnknownQuantityError(InvalidParameterError):
    """A quantity name, stride index or field the OCP does not know.

    ``name`` is the quantity as asked; ``allowed`` lists what there is.
    """


class UnavailableQuantityError(SlipocError, ValueError):
    """A quantity the stride's transcription does not have (the leg force inside a map stride).

    ``quantity`` names it and ``stride`` is the stride index; the message says which
    transcription would have it.
    """

    def __init__(self, quantity: str, stride: int, transcription: str, has_it: str) -> None:
        self.quantity, self.stride, self.transcription = quantity, stride, transcription
        super().__init__(
            f"{quantity} of stride {stride} is not available: stride {stride} is a "
            f"{transcription!r} stride ({has_it})"
        )


#: Fields of an event state in the world frame: time [s], mass position [m], velocity [m/s].
EVENT_FIELDS = ("t", "x", "y", "dx", "dy")
#: Extra fields of an exact stance event: leg length [m], angle [rad] and their rates.
POLAR_FIELDS = ("r", "theta", "rdot", "thetadot")


@dataclass
class Handle:
    """Named SX expressions: ``handle.<field>`` and ``handle.vector`` (fields in order)."""

    label: str
    values: dict[str, ca.SX] = field(default_factory=dict)
    #: What a transcription needs besides the fields (the walker's carried stiffness).
    context: dict = field(default_factory=dict, repr=False)

    def __getattr__(self, name: str) -> ca.SX:
        if name.startswith("__"):  # copy, pickle and hasattr probes stay AttributeErrors
            raise AttributeError(name)
        values = self.__dict__.get("values", {})
        if name in values:
            return values[name]
        raise UnknownQuantityError(
            f"{self.__dict__.get('label', '?')}.{name}", name, f"one of {sorted(values)}"
        )

    def __getitem__(self, name: str) -> ca.SX:
        return self.__getattr__(name)

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(self.values)

    @property
    def vector(self) -> ca.SX:
        return ca.vertcat(*self.values.values())

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def __repr__(self) -> str:
        return f"<{self.label}: {', '.join(self.values)}>"


#: What a :class:`Handles` holds: a :class:`Handle` or an SX (the ground heights).
_Item = TypeVar("_Item")


class Handles(Sequence[_Item]):
    """An indexable list of handles whose bad index is an :class:`UnknownQuantityError`.

    An item that is None is unavailable: reading it raises ``missing[i]``.
    """

    def __init__(
        self,
        label: str,
        items: Sequence[_Item | None],
        missing: dict[int, Exception] | None = None,
    ) -> None:
        self.label, self._items, self._missing = label, items, missing or {}

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[_Item]:
        return (self[i] for i in range(len(self)))

    @overload
    def __getitem__(self, i: int) -> _Item: ...
    @overload
    def __getitem__(self, i: slice) -> list[_Item]: ...
    def __getitem__(self, i: int | slice) -> _Item | list[_Item]:
        if isinstance(i, slice):
            return [self[j] for j in range(len(self))[i]]
        if isinstance(i, bool) or not isinstance(i, int) or not -len(self) <= i < len(self):
            raise UnknownQuantityError(
                f"{self.label}[{i}]", i, f"an integer index in [0, {len(self) - 1}]"
            )
        item = self._items[i]
        if item is None:
            raise self._missing[i % len(self)]
        return item


def stack(handles: Sequence[Handle], name: str) -> ca.SX:
    """One field of every handle as a column (``stack(ocp.apex, "y")``)."""
    return ca.vertcat(*(h[name] for h in handles))
