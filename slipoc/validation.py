"""Validation of scalar inputs, shared by every public entry point.

One helper so that every message has the same shape: the parameter's name, the
allowed range and the value received.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from numbers import Real
from typing import Any

from .errors import InvalidParameterError

#: The numerical domain of the spring-leg models (docs/conventions.md, "Numerical domain"):
#: every dimensional input is at most this large in magnitude, in SI units. Nine orders of
#: magnitude beyond legged locomotion either way; past them float64 cannot hold what a
#: stride computes (kinetic energy m v^2 overflows at v ~ 1e154, the touchdown time of a
#: fall from 1e19 m swallows the stance time, m k underflows for tiny m and k).
MAX_MAGNITUDE = 1.0e9
#: The smallest positive model parameter (m, k, l0, g) in SI units, for the same reason.
MIN_PARAMETER = 1.0e-9


def _fmt(v: float) -> str:
    if v == math.inf:
        return "inf"
    if v == -math.inf:
        return "-inf"
    return f"{v:g}"


def check_real(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a finite float inside the interval, else raise.

    Parameters
    ----------
    name : str
        Name shown in the error (``"k"``, ``"model.k"``).
    value : real
        The value to check. NaN and +-inf are always rejected.
    low, high : float
        Interval bounds; ``low_open``/``high_open`` make them strict.

    Raises
    ------
    InvalidParameterError
        With the allowed range in the message, e.g. ``k must be a finite real
        number in (0, inf); got -1.0``.
    """
    lb = "(" if low_open or low == -math.inf else "["
    ub = ")" if high_open or high == math.inf else "]"
    allowed = f"a finite real number in {lb}{_fmt(low)}, {_fmt(high)}{ub}"
    if isinstance(value, bool) or not isinstance(value, Real):
        try:
            import numpy as np  # numpy scalars are Real already; 0-d arrays are not

            if isinstance(value, np.ndarray) and value.shape == ():
                value = value.item()  # then checked like any value (a 0-d str array is no number)
                if isinstance(value, bool) or not isinstance(value, Real):
                    raise InvalidParameterError(name, value, allowed)
            else:
                raise InvalidParameterError(name, value, allowed)
        except ImportError:  # pragma: no cover - numpy is a hard dependency
            raise InvalidParameterError(name, value, allowed) from None
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range (10**400): not a finite real
        raise InvalidParameterError(name, value, allowed) from None
    if not math.isfinite(v):
        raise InvalidParameterError(name, value, allowed)
    if v < low or (low_open and v == low) or v > high or (high_open and v == high):
        raise InvalidParameterError(name, value, allowed)
    return v


def check_positive(name: str, value: object) -> float:
    """A finite real number in (0, inf)."""
    return check_real(name, value, 0.0, low_open=True)


def check_nonnegative(name: str, value: object) -> float:
    """A finite real number in [0, inf)."""
    return check_real(name, value, 0.0)


def check_choice(name: str, value: object, choices: Collection[str]) -> str:
    """One of a fixed set of strings (a string: ``array in choices`` would be ambiguous)."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidParameterError(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value  # a str, one of the choices


def check_bounded(
    name: str,
    value: Any,
    low: float = -MAX_MAGNITUDE,
    high: float = MAX_MAGNITUDE,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """:func:`check_real` on the interval intersected with the numerical domain.

    The domain is ``[-MAX_MAGNITUDE, MAX_MAGNITUDE]`` (docs/conventions.md,
    "Numerical domain"); a bound beyond it is replaced by the domain's, closed.
    """
    if low < -MAX_MAGNITUDE:
        low, low_open = -MAX_MAGNITUDE, False
    if high > MAX_MAGNITUDE:
        high, high_open = MAX_MAGNITUDE, False
    return check_real(name, value, low, high, low_open=low_open, high_open=high_open)


def check_declared(schema: Any, name: str, value: object) -> float:
    """:func:`check_real` on the range that the field ``name`` of the options class
    ``schema`` declares (its :class:`~slipoc.options.Number` kind): a Python argument checked
    against the one declaration a problem file is checked against, with this module's
    messages (and its numpy scalars)."""
    kind = schema.__dataclass_fields__[name].metadata["kind"]
    return check_real(
        name, value, kind.low, kind.high, low_open=kind.low_open, high_open=kind.high_open
    )


def check_parameter(name: str, value: object) -> float:
    """A positive model parameter in ``[MIN_PARAMETER, MAX_MAGNITUDE]`` (SI units)."""
    return check_real(name, value, MIN_PARAMETER, MAX_MAGNITUDE)


def check_count(name: str, value: object, minimum: int = 1) -> int:
    """An integer (Python or numpy, not a bool) ``>= minimum``, returned as an ``int``."""
    import numpy as np

    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or value < minimum
    ):
        raise InvalidParameterError(name, value, f"an integer >= {minimum}")
    return int(value)


def as_finite_real(value: object) -> float | None:
    """``value`` as a float if :func:`check_real` accepts it (a finite real number), else None.

    For values that user code returns (a control, a stiffness update), where a bad
    one is a status rather than an exception.
    """
    try:
        return check_real("value", value)
    except InvalidParameterError:
        return None
