"""The exception tree of slipoc (DESIGN.md, error policy).

Every exception slipoc raises on purpose derives from :class:`SlipocError`.
Invalid input also derives from :class:`ValueError`, so ``except ValueError``
works as users expect. Gait failures (the mass hits the ground, ...) are never
exceptions: they are results with a ``status``.
"""

from __future__ import annotations


class SlipocError(Exception):
    """Root of every error slipoc raises."""


class InvalidParameterError(SlipocError, ValueError):
    """A parameter or input is outside its allowed range (or NaN/inf).

    The message names the parameter and the allowed range.
    """

    def __init__(self, name: str, value, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{name} must be {allowed}; got {value!r}")


class ProblemFileError(SlipocError, ValueError):
    """A problem file is malformed: unknown key, wrong type, value out of range.

    ``key_path`` is the dotted path of the offending key (``"model.k"``);
    ``line`` is its 1-based line in the file where it could be found.
    """

    def __init__(self, message: str, key_path: str = "", line: int | None = None,
                 file: str | None = None):
        self.key_path = key_path
        self.line = line
        self.file = file
        where = file or ""
        if line is not None:
            where = f"{where}:{line}" if where else f"line {line}"
        prefix = f"{where}: " if where else ""
        key = f"[{key_path}] " if key_path else ""
        super().__init__(f"{prefix}{key}{message}")


class SolveError(SlipocError):
    """A solve (QP, OCP, controller step) failed and the caller asked to raise."""
