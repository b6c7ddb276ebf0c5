"""A closed loop without Python on the exact plant: the running SLIP's exact stride (Ankarali
2010 (1)-(2), DOP853 with event location, in C) under the deadbeat controller.

:func:`write_exact_loop_example` writes the C library of the generated controller
(``slip_deadbeat_damped``, Ankarali 2010 s.5.2 on the analytic damped map (3)-(17)), the
exact stride's C (:func:`slipoc.sim.cstride.write_source`: the generated DOP853 step and
event Functions with the hand-written phase driver and stride, as
:mod:`slipoc.sim.cstride` compiles them) and the program ``exact_deadbeat_loop.c``: each
stride a deadbeat decision at the measured apex (warm from the previous one), then one
exact stride (``slipoc_stride_batch`` on one case) of a leg with 20 % more damping than the
controller's model. The loop of :mod:`slipoc.export.loop_example` (its targets, model,
plant, start and box) with the exact stride in place of the map, so the controller meets
both the approximation of its map and the mismatched leg. Built with
``make exact_deadbeat_loop`` or CMake; prints per stride::

    STRIDE k y v theta k_d status        (%.17g; y, v the apex the decision was made at)

and ``FALL k status`` when the exact stride fails (its :data:`~slipoc.sim.cstride.
STATUS_CODES`). :func:`python_exact_loop` runs the same loop in Python on the same
compiled pieces (the controller Function and :func:`slipoc.sim.cstride.stride_batch`).
"""

from __future__ import annotations

import os
import pathlib

import numpy as np
import numpy.typing as npt

from ..sim import cstride
from ..sim.engine import Tolerances
from . import loop_example as L
from .library import Library, write_library

#: The exact stride's integrator tolerances (the Python simulator's defaults) and phase step
#: limit (the one :func:`slipoc.sim.cstride.stride_batch` passes).
TOLERANCES = Tolerances()
MAX_STEPS = cstride._MAX_STEPS
#: The index of the apex record in a stride's events, and of y, dx in a record.
_APEX, _Y, _DX = (
    cstride.RECORDS.index("apex"),
    cstride.VALUES.index("y"),
    cstride.VALUES.index("dx"),
)


def loop_source() -> str:
    """Text of ``exact_deadbeat_loop.c``."""
    setup, decide = L.control_c()
    nv = len(cstride.VALUES)
    return f"""/* exact_deadbeat_loop.c: the exact running SLIP under deadbeat control, no Python.
 *
 *   ./exact_deadbeat_loop [N]      N strides (default 1000)
 *
 * Each stride: the deadbeat decision at the apex (slip_deadbeat_damped, warm from the
 * previous one), then one exact stride (slipoc_stride_batch, DOP853 with event location)
 * of a leg with 20 % more damping. The target changes every {L.HOLD} strides. Prints
 * "STRIDE k y v theta k_d status" (%.17g) per stride and "FALL k status" if a stride fails.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "slip_deadbeat_damped_rt.h"

/* The exact stride (slipoc/sim/cstride.py, docs/codegen.md): n cases of 12 values. */
int slipoc_stride_batch(int n, const double *cases, double max_stance_time, double rtol,
                        double atol, int max_steps, int *ints, double *scal, double *ev);

{L.constants_c()}

int main(int argc, char** argv) {{
{L.MAIN_DECLS_C}  static double ev[{len(cstride.RECORDS)} * {nv}];
  double scal[4], stride_case[12];
  int ints[4];
  if (slip_deadbeat_damped_rt_init(&ctl) != 0) {{ fprintf(stderr, "init failed\\n"); return 1; }}
{setup}{decide}    printf("STRIDE %ld %.17g %.17g %.17g %.17g %d\\n",
           k, apex[0], apex[1], u[0], u[1], status);
    /* the case: apex, the plant's leg (m k l0 b g collapse), inputs (theta k_d l0 ground) */
    stride_case[0] = apex[0]; stride_case[1] = apex[1];
    memcpy(stride_case + 2, PLANT, sizeof PLANT);
    stride_case[8] = u[0]; stride_case[9] = u[1];
    stride_case[10] = PLANT[2]; stride_case[11] = 0.0;
    if (slipoc_stride_batch(1, stride_case, NAN, {TOLERANCES.rtol!r}, {TOLERANCES.atol!r},
                            {MAX_STEPS}, ints, scal, ev) != 0) {{
      fprintf(stderr, "stride failed\\n");
      return 1;
    }}
    if (ints[0] != 0) {{ printf("FALL %ld %d\\n", k, ints[0]); break; }}
    apex[0] = ev[{_APEX * nv + _Y}]; apex[1] = ev[{_APEX * nv + _DX}];
  }}
  slip_deadbeat_damped_rt_free(&ctl);
  return 0;
}}
"""


def write_exact_loop_example(
    out: str | os.PathLike[str], *, lib_name: str = "slipoc_exact_loop"
) -> Library:
    """The controller's library (:func:`~slipoc.export.library.write_library`), the exact
    stride's C (:func:`slipoc.sim.cstride.write_source`) and ``exact_deadbeat_loop.c`` with
    its make and CMake targets, in the folder ``out``."""
    lib = write_library(L.NAMES[:1], out, lib_name=lib_name)
    out = pathlib.Path(out)
    stride_c = cstride.write_source(out)
    (out / "exact_deadbeat_loop.c").write_text(loop_source())
    L.add_program(out, "exact_deadbeat_loop", lib_name, (stride_c,))
    lib.files += [stride_c, "exact_deadbeat_loop.c"]
    return lib


def python_exact_loop(n: int) -> npt.NDArray[np.float64]:
    """The loop of ``exact_deadbeat_loop.c`` in Python: the compiled controller and
    :func:`slipoc.sim.cstride.stride_batch` on one case a stride; the rows of
    :func:`slipoc.export.loop_example.parse_loop_output`."""

    def plant(apex: npt.NDArray[np.float64], u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        case = np.array([[apex[0], apex[1], *L.PLANT, u[0], u[1], L.PLANT[2], 0.0]])
        out = cstride.stride_batch(case, tolerances=TOLERANCES)
        if out.status[0] != 0:
            return np.full(2, np.nan)
        return out.events[0, _APEX, [_Y, _DX]]

    return L.run_loop(n, plant)
