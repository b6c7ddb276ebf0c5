"""What the exact batch kernels in C share: the running stride (:mod:`slipoc.sim.cstride`,
Ankarali 2010 (1)-(2)) and the walking step (:mod:`slipoc.sim.cstride_walking`, Shahbazi
2017 s.4).

Each kernel is the phase driver (:data:`slipoc.sim.cdriver.DRIVER_C`, its event location
through the light step :func:`_light`) plus a hand-written C chain compiled into one
library with its generated Functions. This module holds the pieces that do not depend
on the model, so that the two kernels are configured (their columns, codes, reasons,
records and C text) instead of written twice: the fields every C template takes
(:func:`common_fields`), the batch entry point (:func:`entry_source`), the build and its
cache key (:func:`build`), the ctypes call (:func:`call`), the named error of a case
outside the domain (:func:`check_columns`), the result arrays (:class:`Batch`), the
reason code of a Python result (:func:`reason_code`) and the backend choice
(:func:`run`).
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, ClassVar, TypeVar

import casadi as ca
import numpy as np

from ..codegen.compile import cache_key
from ..errors import InvalidParameterError
from ..models.params import MAX_EXACT_DAMPING_RATIO
from .cdriver import _FLAGS, _library, driver_c
from .cstride_c import ENTRY_C
from .engine import Tolerances

#: The phase step limit of the Python chains (Stepper.integrate's).
MAX_STEPS = 100_000
#: The fixed iw / w arrays of the C chains (``slipoc_work``): checked against every Function.
_WORK = (64, 4096)
_B = TypeVar("_B", bound="Batch")
_L = TypeVar("_L")
_R = TypeVar("_R")  # (run's result: a Batch, or the actuated run's arrays)


def _c_list(values: Iterable[Any]) -> str:
    return ", ".join(repr(float(v)) if isinstance(v, float) else str(int(v)) for v in values)


def _light(step: ca.Function) -> ca.Function:
    """The step's ``x_next, g_next, g_dot_next`` alone, from ``x, p, h``: what the event
    location's partial steps read. The same operations as in the step (its graph
    replayed), about 28 % of its instructions: the error estimate, the interior events
    and the crossing flags are left out. Identical results (tests/test_cstride.py)."""
    sx = step.sx_in()
    out = step.call(sx)
    return ca.Function(f"{step.name()}_light", sx[:3], [out[0], out[2], out[3]])


#: The partial steps of the event location (in ``slipoc_locate`` and the bracketing of
#: ``slipoc_first_event``) through the light step: the calls of DRIVER_C they replace.
_LIGHT_CALLS = (
    ("    slipoc_step(c, x, delta);\n  } else {", "    slipoc_light(c, x, delta);\n  } else {"),
    ("      slipoc_step(c, x, delta);", "      slipoc_light(c, x, delta);"),
    ("else { slipoc_step(c, x, lo_t);", "else { slipoc_light(c, x, lo_t);"),
    ("else { slipoc_step(c, x, hi_t);", "else { slipoc_light(c, x, hi_t);"),
)
_LIGHT_C = """
/* The light step (cbatch._light) on the step's work arrays (its sizes are checked). */
static int slipoc_light(slipoc_ctx *c, const double *x, double h) {
  const casadi_real *arg[3];
  casadi_real *res[3];
  c->h = h;
  arg[0] = x; arg[1] = c->p; arg[2] = &c->h;
  res[0] = c->x_new; res[1] = c->g_new; res[2] = c->g_dot;
  return %s(arg, res, c->iw, c->w, 0);
}

static int slipoc_crosses("""


def _with_light_steps(driver: str, light: str) -> str:
    """DRIVER_C with the location's partial steps through the light step.

    A RuntimeError (at the first build, so every test of the C kernels fails) if
    DRIVER_C's text has changed so that one of the calls is not found once: a silent
    fallback to the full step would keep the results and lose a third of the speed."""
    marker = "\nstatic int slipoc_crosses("
    missing = [a for a, _ in _LIGHT_CALLS if driver.count(a) != 1]
    if marker not in driver or missing:  # a slipoc bug, not a user error
        raise RuntimeError(f"DRIVER_C changed: update cbatch._LIGHT_CALLS ({missing})")
    for a, b in _LIGHT_CALLS:
        driver = driver.replace(a, b)
    return driver.replace(marker, "\n" + _LIGHT_C % light)


def work_checks(step: ca.Function, called: list[ca.Function], light: ca.Function) -> str:
    """The C of ``slipoc_fits`` (:data:`~slipoc.sim.cstride_c.WORK_C`): every Function the
    chain calls fits the fixed work arrays :data:`_WORK` (at most 4 arguments, 5 results),
    and the light step fits the step's own (slipoc_integrate's, which it runs on)."""
    iw, w = _WORK
    checks = " ".join(
        f"{g.name()}_work(&a, &r, &iw, &w); if (a > 4 || r > 5 || iw > {iw} || w > {w}) return 0;"
        for g in [*called, light]
    )
    return checks + (
        f" {step.name()}_work(&a, &r, &iw, &w); {{ casadi_int iw2 = iw, w2 = w; "
        f"{light.name()}_work(&a, &r, &iw, &w); if (iw > iw2 || w > w2) return 0; }}"
    )


def driver_source(step: ca.Function, light: ca.Function) -> str:
    """The phase driver's C for ``step``, its event location through ``light``."""
    driver = driver_c(step, step.size1_in(0), step.size1_out(2))
    return _with_light_steps(driver, light.name())


def common_fields(
    step: ca.Function, called: list[ca.Function], light: ca.Function, codes: Sequence[str]
) -> dict[str, object]:
    """The ``%(NAME)s`` fields every chain's C takes: the work arrays and their check,
    the constants of the domain screen, and ``S_<STATUS>`` for each status code."""
    iw, w = _WORK
    return {
        "IW": iw,
        "W": w,
        "WORK_CHECKS": work_checks(step, called, light),
        "PI": repr(math.pi),
        "HALF_PI": repr(math.pi / 2),
        "MAX_ZETA": repr(MAX_EXACT_DAMPING_RATIO),
        **{f"S_{s.upper()}": i for i, s in enumerate(codes)},
    }


def entry_source(
    name: str,
    one: str,
    module: str,
    sizes: tuple[str, int, int, str],
    limit: str,
    extra: str = "",
) -> str:
    """The C batch entry point ``slipoc_<name>_batch`` (:data:`~slipoc.sim.cstride_c.
    ENTRY_C`): ``slipoc_<one>`` over every case, ``sizes`` = (the case's size, ints and
    scalars per case, the events' size per case, as C), ``limit`` the time limit's name
    [s]; ``extra`` one more argument ``"type name"`` passed on after ``max_steps``."""
    n_case, n_ints, n_scal, n_ev = sizes
    return ENTRY_C % {
        "NAME": name,
        "LIMIT": limit,
        "ONE": one,
        "MODULE": module,
        "NCASE": n_case,
        "NINTS": n_ints,
        "NSCAL": n_scal,
        "NEV": n_ev,
        "EXTRA_PARAM": f", {extra}" if extra else "",
        "EXTRA_ARG": f", {extra.split()[-1]}" if extra else "",
    }


#: A kernel's generated Functions: the step (the library's main one) and the others.
Functions = tuple[ca.Function, list[ca.Function]]


def write_source(
    directory: str | os.PathLike[str], functions: Functions, source: Callable[..., str]
) -> str:
    """Write the generated C of ``functions`` followed by ``source(*functions)`` into
    ``directory`` as one file for a build without Python; returns the file's name."""
    from ..codegen.compile import generate_source

    step, others = functions
    path = generate_source(step, directory, extra=others)
    path.write_text(path.read_text() + source(step, others))
    return path.name


def build(
    functions: Callable[[], Functions], source: Callable[..., str], kind: str, layout: str
) -> ctypes.CDLL | None:
    """The library of ``functions()`` and ``source`` of them, built once per machine
    (cache of :mod:`slipoc.codegen`, keyed by every Function, the C text and ``layout``);
    None with ``SLIPOC_NO_COMPILE=1``, without a compiler or when the build fails."""
    if os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes"):
        return None
    step, others = functions()
    text = source(step, others)
    h = hashlib.sha256(cache_key(step, _FLAGS).encode())
    for g in others:
        h.update(g.serialize().encode())
    h.update((text + layout).encode())
    return _library(step, kind, text, h.hexdigest(), others)


def bind(lib: ctypes.CDLL, name: str, pointers: int) -> Any:
    """The entry point ``name`` of ``lib`` typed: ``(n, cases, max_time, rtol, atol,
    max_steps, *pointers)`` returning int (0, or -1: a Function outgrew its work arrays)."""
    fn = lib[name]
    d, i, v = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
    fn.argtypes = [i, v, d, d, d, i, *([v] * pointers)]
    fn.restype = i
    return fn


def call(
    fn: Any,
    cases: np.ndarray,
    shapes: tuple[int, int, tuple[int, int]],
    max_time: float | None,
    tolerances: Tolerances,
    max_steps: int,
    *extra: object,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One call of a bound entry point on ``cases``: the ints (transposed: one row a
    code), the scalars ``(n, shapes[1])`` and the events ``(n, *shapes[2])``; ``extra``
    goes before the output arrays."""
    c = np.ascontiguousarray(cases, dtype=float)
    n = len(c)
    ints = np.empty((n, shapes[0]), dtype=np.intc)
    scal = np.empty((n, shapes[1]))
    ev = np.empty((n, *shapes[2]))
    limit = math.nan if max_time is None else float(max_time)
    code = fn(n, c.ctypes.data, limit, tolerances.rtol, tolerances.atol, max_steps, *extra,
              ints.ctypes.data, scal.ctypes.data, ev.ctypes.data)  # fmt: skip
    if code:
        raise RuntimeError(f"{fn.__name__}: a generated Function outgrew its work arrays")
    return ints.T.copy(), scal, ev


def columns(cases: np.ndarray, names: Sequence[str], arg: str = "cases") -> dict[str, np.ndarray]:
    """The columns of an ``(n, len(names))`` case array by name (an
    :class:`~slipoc.errors.InvalidParameterError` naming the argument ``arg`` for another
    shape)."""
    c = np.asarray(cases, dtype=float)
    if c.ndim != 2 or c.shape[1] != len(names):
        raise InvalidParameterError(arg, c.shape, f"an (n, {len(names)}) array")
    return {n: c[:, j] for j, n in enumerate(names)}


def check_columns(
    col: Mapping[str, np.ndarray],
    ok: Mapping[str, np.ndarray],
    order: Iterable[str],
    call: str,
    arg: str = "cases",
) -> None:
    """Raise :class:`~slipoc.errors.InvalidParameterError` naming the first column of
    ``order`` (then case, as ``<arg>[i].<column>``) where ``ok`` is false: outside the
    domain of ``call``. A check that is not a column (the damping ratio) names the damping
    ``b``'s value."""
    for name in order:
        bad: np.ndarray = np.flatnonzero(~ok[name]) if name in ok else np.zeros(0, int)
        if len(bad):
            i = int(bad[0])
            value = col[name][i] if name in col else col["b"][i]
            raise InvalidParameterError(
                f"{arg}[{i}].{name}", value, f"inside the domain of {call} (its docstring)"
            )


class Batch:
    """The arrays of a batch of results: what the two kernels' result classes share.

    A subclass (a dataclass) names its status codes and records, its int fields with the
    value of a case that did not get there (:attr:`INTS`) and the trailing shapes of its
    float fields (:attr:`SHAPES`, a scalar per case when absent)."""

    STATUS_CODES: ClassVar[tuple[str, ...]]
    RECORDS: ClassVar[tuple[str, ...]]
    INTS: ClassVar[dict[str, int]]
    SHAPES: ClassVar[dict[str, tuple[int, ...]]]
    status: np.ndarray
    events: np.ndarray

    @classmethod
    def empty(cls: type[_B], n: int) -> _B:
        """``n`` cases that got nowhere (NaN values)."""
        arrays = {
            f.name: np.full(n, cls.INTS[f.name], dtype=np.intc)
            if f.name in cls.INTS
            else np.full((n, *cls.SHAPES.get(f.name, ())), math.nan)
            for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        }
        return cls(**arrays)

    def status_names(self) -> np.ndarray:
        """The statuses as strings."""
        names: np.ndarray = np.asarray(self.STATUS_CODES)[self.status]
        return names

    def record(self, name: str) -> np.ndarray:
        """The values of one record of :attr:`RECORDS`, one row a case."""
        return self.events[:, self.RECORDS.index(name)]


def fill_records(
    out: Batch, i: int, result: object, values: Callable[[Any], Sequence[float]]
) -> None:
    """Row ``i`` of ``out.events`` from the Python result's event states (``values``:
    an event state as a record)."""
    for j, name in enumerate(out.RECORDS):
        ev = getattr(result, name)
        if ev is not None:
            out.events[i, j] = values(ev)


def reason_code(
    reasons: Sequence[str], status: str, reason: str, invariant: str, prefixes: Mapping[str, str]
) -> int:
    """The code of ``reasons`` of a Python result's ``reason``: ``invariant``'s for an
    invalid result, a reason with numbers in it by its start (``prefixes``: reason ->
    start), the others as they read with the step limit :data:`MAX_STEPS` (0: none). A
    reason the table does not hold is an error, never a result whose reason is lost."""
    if status == "invalid_result":
        return reasons.index(invariant)
    for code, text in enumerate(reasons):
        head = prefixes.get(text)
        if (
            reason.startswith(head)
            if head is not None
            else reason == text.format(max_steps=MAX_STEPS)
        ):
            return code
    # The C reports every failure by its code, so a Python reason without one would be a
    # batch whose reasons differ by backend.
    raise ValueError(f"no code for the reason {reason!r} (status {status!r})")


def run(
    cases: np.ndarray,
    backend: str,
    check: Callable[[np.ndarray], None],
    compiled: Callable[[], _L | None],
    in_c: Callable[[_L, np.ndarray], _R],
    in_python: Callable[[np.ndarray], _R],
) -> _R:
    """A batch through the ``backend``: ``"c"`` (``in_c`` on the ``compiled()`` library,
    ``in_python`` without one) or ``"python"``; the cases are checked first."""
    if backend not in ("c", "python"):
        raise InvalidParameterError("backend", backend, "'c' or 'python'")
    c = np.ascontiguousarray(cases, dtype=float)
    check(c)
    lib = compiled() if backend == "c" else None
    return in_c(lib, c) if lib is not None else in_python(c)


__all__ = [
    "MAX_STEPS",
    "Batch",
    "bind",
    "build",
    "call",
    "check_columns",
    "columns",
    "common_fields",
    "driver_source",
    "entry_source",
    "fill_records",
    "reason_code",
    "run",
    "work_checks",
    "write_source",
]
