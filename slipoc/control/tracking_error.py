"""Deprecated import path: the module moved to :mod:`slipoc.closed_loop.tracking_error`.

Its rows now run deadbeat control through :func:`slipoc.closed_loop.run_closed_loop`, a
layer above ``control``, so the module moved there (README.md's architecture places this
alias in the ``closed_loop`` layer). Importing one of its names from here still works, with
a ``DeprecationWarning``, for one release; the names are the moved module's own objects (so
a sweep pickles them as before).
"""

from __future__ import annotations

import warnings
from typing import Any

from ..closed_loop import tracking_error as _moved


def __getattr__(name: str) -> Any:
    if name not in _moved.__all__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(
        f"slipoc.control.tracking_error is deprecated and will be removed in the next "
        f"release; import {name} from slipoc.closed_loop.tracking_error",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(_moved, name)
