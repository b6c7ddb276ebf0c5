"""A closed loop without Python: Ankarali 2010's damped apex map under the deadbeat controller.

:func:`write_loop_example` writes, next to the C library of the two generated Functions
(``slip_deadbeat_damped``, the controller, and ``slip_return_map_damped``, the plant), the
program ``deadbeat_loop.c``: ``n`` strides, each a deadbeat decision (Ankarali 2010 s.5.2)
at the measured apex for the current target, warm-started with the previous decision, then
one stride of the damped apex return map (Ankarali 2010 (3)-(17)) as the plant. The plant's
leg has 20 % more damping than the controller's model, so the controller keeps correcting;
the target changes every 50 strides, through a table of 8 apexes (integer arithmetic, so
C and Python step through the same targets). Built with ``make deadbeat_loop`` or CMake
(target ``deadbeat_loop``); prints one line a stride::

    STRIDE k y v theta k_d status        (%.17g; y, v the apex the decision was made at)

:func:`python_loop` runs the same loop in Python on the same Functions (compiled from
the same generated code, or interpreted), for the comparison of the tests.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .library import Library, write_library

#: The Functions the loop calls: the controller, then the plant.
NAMES = ("slip_deadbeat_damped", "slip_return_map_damped")
#: The controller's model (slipoc.models.running.RunningParams: m, k, l0, b, g, collapse
#: length; zeta0 = 0.1) and the plant's (the same leg with 20 % more damping).
MODEL = (1.0, 1500.0, 1.0, 0.2 * math.sqrt(1500.0), 9.81, 0.05)
PLANT = (1.0, 1500.0, 1.0, 0.24 * math.sqrt(1500.0), 9.81, 0.05)
#: The target apexes (height [m], speed [m/s]), 50 strides each, in turn.
TARGETS = (
    (1.6, 3.0),
    (1.65, 3.4),
    (1.55, 3.8),
    (1.7, 3.2),
    (1.5, 2.6),
    (1.6, 2.9),
    (1.75, 3.6),
    (1.58, 3.1),
)
HOLD = 50
#: The input box (touchdown angle [rad], k_d [N/m]) and the decision tolerance [m, m/s].
LOWER, UPPER, TOL = (0.0, 750.0), (1.2, 7500.0), 1e-9
START = (1.6, 3.0)
#: The first stride's warm start (touchdown angle, k_d).
GUESS = (0.1, 1500.0)


#: The end of each stride of both C loops (this one and ocp_loop_example's): print the
#: decision, run the plant's stride (slip_return_map_damped), stop on a fall.
PLANT_STRIDE_C = r"""    printf("STRIDE %ld %.17g %.17g %.17g %.17g %d\n",
           k, apex[0], apex[1], u[0], u[1], status);
    plant.in.apex[0] = apex[0]; plant.in.apex[1] = apex[1];
    plant.in.inputs[0] = u[0]; plant.in.inputs[1] = u[1];
    plant.in.inputs[2] = PLANT[2]; plant.in.inputs[3] = 0.0;
    if (slip_return_map_damped_rt_eval(&plant) != 0) {
      fprintf(stderr, "eval failed\n");
      return 1;
    }
    if (!isfinite(plant.out.apex_next[0]) || !isfinite(plant.out.apex_next[1])) {
      printf("FALL %ld\n", k);
      break;
    }
    apex[0] = plant.out.apex_next[0]; apex[1] = plant.out.apex_next[1];
"""


def _c_array(name: str, values: npt.ArrayLike) -> str:
    """A C array of the doubles ``values`` (flattened), each to the last bit."""
    vals = ", ".join(repr(float(v)) for v in np.ravel(values))
    return f"static const double {name}[{np.size(values)}] = {{{vals}}};"


def targets_c() -> str:
    """The C table :data:`TARGETS` (every loop example steps through it)."""
    table = ", ".join(f"{{{y!r}, {v!r}}}" for y, v in TARGETS)
    return f"static const double TARGETS[{len(TARGETS)}][2] = {{{table}}};"


def constants_c() -> str:
    """The C tables both deadbeat loops read: model, plant, input box and targets."""
    return f"""{_c_array("MODEL", MODEL)}
{_c_array("PLANT", PLANT)}
{_c_array("LOWER", LOWER)}
{_c_array("UPPER", UPPER)}
{targets_c()}"""


def control_c() -> tuple[str, str]:
    """The controller's part of both deadbeat loops' ``main``: its setup (model, box,
    tolerance), and the opening of the stride loop up to the decision ``u`` (warm from the
    previous one; kept when the status is worse than saturated)."""
    setup = f"""  memcpy(ctl.in.params, MODEL, sizeof MODEL);
  memcpy(ctl.in.lower, LOWER, sizeof LOWER);
  memcpy(ctl.in.upper, UPPER, sizeof UPPER);
  ctl.in.tol[0] = {TOL!r};
"""
    decide = f"""  for (k = 0; k < n; ++k) {{
    const double* target = TARGETS[(k / {HOLD}) % {len(TARGETS)}];
    for (i = 0; i < 2; ++i) {{ ctl.in.apex[i] = apex[i]; ctl.in.target[i] = target[i]; }}
    /* StrideInputs: the warm start (previous decision), liftoff length l0, flat ground */
    ctl.in.inputs[0] = u[0]; ctl.in.inputs[1] = u[1];
    ctl.in.inputs[2] = MODEL[2]; ctl.in.inputs[3] = 0.0;
    if (slip_deadbeat_damped_rt_eval(&ctl) != 0) {{ fprintf(stderr, "eval failed\\n"); return 1; }}
    status = (int)ctl.out.status[0];
    if (status <= 2) {{ u[0] = ctl.out.u[0]; u[1] = ctl.out.u[1]; }}  /* else keep u */
"""
    return setup, decide


#: The declarations of both deadbeat loops' ``main`` (the controller's struct first).
MAIN_DECLS_C = f"""  /* static: no heap, nothing allocated per stride */
  static slip_deadbeat_damped_rt ctl;
  long n = argc > 1 ? atol(argv[1]) : 1000L, k;
  double apex[2] = {{{START[0]!r}, {START[1]!r}}}, u[2] = {{{GUESS[0]!r}, {GUESS[1]!r}}};
  int i, status;
"""


def loop_source() -> str:
    """Text of ``deadbeat_loop.c``."""
    setup, decide = control_c()
    return f"""/* deadbeat_loop.c: the damped apex map under the deadbeat controller, no Python.
 *
 *   ./deadbeat_loop [N]      N strides (default 1000)
 *
 * Each stride: the deadbeat decision at the apex (slip_deadbeat_damped, warm from the
 * previous one), then the plant (slip_return_map_damped, 20 % more damping). The target
 * changes every {HOLD} strides. Prints "STRIDE k y v theta k_d status" (%.17g) per stride
 * and "FALL k" if the plant's stride fails.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "slip_deadbeat_damped_rt.h"
#include "slip_return_map_damped_rt.h"

{constants_c()}

int main(int argc, char** argv) {{
{MAIN_DECLS_C}  static slip_return_map_damped_rt plant;
  if (slip_deadbeat_damped_rt_init(&ctl) != 0 || slip_return_map_damped_rt_init(&plant) != 0) {{
    fprintf(stderr, "init failed\\n");
    return 1;
  }}
{setup}  memcpy(plant.in.params, PLANT, sizeof PLANT);
{decide}{PLANT_STRIDE_C}  }}
  slip_deadbeat_damped_rt_free(&ctl);
  slip_return_map_damped_rt_free(&plant);
  return 0;
}}
"""


def write_loop_example(out: str | os.PathLike[str], *, lib_name: str = "slipoc_loop") -> Library:
    """The library of :data:`NAMES` (:func:`~slipoc.export.library.write_library`) with
    ``deadbeat_loop.c`` and its make and CMake targets, in the folder ``out``."""
    lib = write_library(NAMES, out, lib_name=lib_name)
    out = pathlib.Path(out)
    (out / "deadbeat_loop.c").write_text(loop_source())
    add_program(out, "deadbeat_loop", lib_name)
    lib.files.append("deadbeat_loop.c")
    return lib


def add_program(out: pathlib.Path, name: str, lib_name: str, sources: tuple[str, ...] = ()) -> None:
    """Targets for the program ``name.c`` (with the further C files ``sources``) linked to
    the library, appended to the library's Makefile and CMakeLists.txt in ``out`` (the
    loop examples use it)."""
    objs = " ".join([f"{name}.o", *(f[:-2] + ".o" for f in sources)])
    with open(out / "Makefile", "a") as fh:
        fh.write(
            f"\n{name}: {objs} lib{lib_name}.a\n"
            f"\t$(CC) $(CFLAGS) -o $@ {objs} lib{lib_name}.a $(LDLIBS)\n"
        )
    srcs = " ".join([f"{name}.c", *sources])
    with open(out / "CMakeLists.txt", "a") as fh:
        fh.write(
            f"add_executable({name} {srcs})\ntarget_link_libraries({name} PRIVATE {lib_name})\n"
        )


def parse_loop_output(text: str) -> npt.NDArray[np.float64]:
    """``(n, 6)`` rows ``(k, y, v, theta, k_d, status)`` of ``deadbeat_loop``'s stdout."""
    rows = [
        [float(v) for v in line.split()[1:]]
        for line in text.splitlines()
        if line.startswith("STRIDE ")
    ]
    return np.array(rows).reshape(-1, 6)


def python_loop(n: int, *, compiled: bool = True) -> npt.NDArray[np.float64]:
    """The loop of ``deadbeat_loop.c`` in Python on the same catalog Functions (compiled
    from the same generated code, or interpreted): the rows of :func:`parse_loop_output`."""
    from ..codegen import FastCall, compile_function
    from . import catalog

    f = catalog.get(NAMES[1])
    plant = FastCall(compile_function(f) if compiled else f)
    return run_loop(n, lambda apex, u: plant(apex, PLANT, [u[0], u[1], PLANT[2], 0.0])[0].ravel(),
                    compiled=compiled)  # fmt: skip


def run_loop(
    n: int,
    plant: Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64]], npt.NDArray[np.float64]],
    *,
    compiled: bool = True,
) -> npt.NDArray[np.float64]:
    """``n`` strides of the deadbeat controller (``slip_deadbeat_damped``, compiled or
    interpreted) on ``plant(apex, u) -> next apex`` (NaN: a fall, which ends the loop),
    as the C loops run them: the rows of :func:`parse_loop_output`."""
    from ..codegen import FastCall, compile_function
    from . import catalog

    f = catalog.get(NAMES[0])
    ctl = FastCall(compile_function(f) if compiled else f)
    apex, u = np.array(START), np.array(GUESS)
    rows = []
    for k in range(n):
        target = TARGETS[(k // HOLD) % len(TARGETS)]
        inputs = [u[0], u[1], MODEL[2], 0.0]
        out = ctl(apex, target, MODEL, inputs, LOWER, UPPER, TOL)
        status = int(out[1].ravel()[0])
        if status <= 2:
            u = out[0].ravel().copy()
        rows.append([k, apex[0], apex[1], u[0], u[1], status])
        nxt = plant(apex, u)
        if not np.all(np.isfinite(nxt)):
            break
        apex = nxt.copy()
    return np.array(rows).reshape(-1, 6)
