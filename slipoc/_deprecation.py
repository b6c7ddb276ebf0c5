"""Deprecated aliases of renamed public names (kept for one release, then removed).

Public names used to carry internal labels of the three implemented papers ("seed000",
"seed001", "seed003"); they now name the paper by first author and year (docs/references.md).
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any


def deprecated_alias(new: Callable[..., Any], old_name: str) -> Callable[..., Any]:
    """``new`` under its old name: the same behaviour, with a ``DeprecationWarning``."""

    @functools.wraps(new)
    def alias(*args: Any, **kwargs: Any) -> Any:
        warnings.warn(
            f"{old_name} is deprecated and will be removed in the next release; use {new.__name__}",
            DeprecationWarning,
            stacklevel=2,
        )
        return new(*args, **kwargs)

    alias.__name__ = old_name
    alias.__qualname__ = old_name
    alias.__doc__ = f"Deprecated alias of :func:`{new.__name__}` (renamed by paper)."
    return alias
