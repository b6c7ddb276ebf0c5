"""A receding-horizon loop without Python: the damped apex map under the generated N = 10 OCP.

:func:`write_ocp_loop_example` writes the C library of ``slip_ocp_damped_10`` (the
controller: the running OCP of problems/running_ocp_speed_change.toml, SQP + qrqp) and
``slip_return_map_damped`` (the plant: Ankarali 2010's damped apex map with 20 % more
damping than the OCP's model, :data:`slipoc.export.loop_example.PLANT`) with the program
``ocp_loop.c``: at each apex one OCP solve over the next 10 targets (each of the table
:data:`~slipoc.export.loop_example.TARGETS` for 20 strides), warm from the last solution
shifted by one stride as docs/codegen.md shows; the first input pair is applied; a status
above ``saturated`` keeps the last plan's input and warm start. The first solve is warm from
the nominal IPOPT solution (``ocp_loop_warm.h``). ``make ocp_loop`` or CMake (target
``ocp_loop``); the output lines are those of ``deadbeat_loop``
(:func:`~slipoc.export.loop_example.parse_loop_output`). :func:`python_ocp_loop` runs the
same loop in Python on the same generated Functions.
"""

from __future__ import annotations

import os
import pathlib

import numpy as np
import numpy.typing as npt

from .decisions import SPEED_CHANGE, ocp_layout, speed_change_ocp
from .library import Library, write_library
from .loop_example import PLANT, PLANT_STRIDE_C, TARGETS, add_program, targets_c

NAME = f"slip_ocp_damped_{SPEED_CHANGE.N}"
NAMES = (NAME, "slip_return_map_damped")
#: Strides each target of :data:`~slipoc.export.loop_example.TARGETS` is held.
HOLD = 20
#: Variables and constraints per stride of the OCP on a map (its NLP layout,
#: :func:`~slipoc.export.decisions.ocp_layout`).
X_PER_STRIDE, G_PER_STRIDE = (len(v) for v in ocp_layout(1))


def targets(k: int) -> npt.NDArray[np.float64]:
    """The 2N targets of decision ``k``: stride i aims at the table's entry of stride k + i."""
    N = SPEED_CHANGE.N
    return np.array([TARGETS[((k + i) // HOLD) % len(TARGETS)] for i in range(N)]).ravel()


def shift(v: npt.NDArray[np.float64], per: int) -> npt.NDArray[np.float64]:
    """``v`` shifted by one stride of ``per`` entries, the last stride kept (the C shift)."""
    return np.concatenate([v[per:], v[-per:]])


def _array(name: str, values: npt.ArrayLike) -> str:
    v = np.asarray(values, dtype=float).ravel()
    return f"static const double {name}[{v.size}] = {{{', '.join(f'{x:.17g}' for x in v)}}};"


def ocp_loop_source() -> str:
    """Text of ``ocp_loop.c``."""
    N = SPEED_CHANGE.N
    y0, v0 = SPEED_CHANGE.apex
    return f"""/* ocp_loop.c: the damped apex map under the generated N = {N} OCP, no Python.
 *
 *   ./ocp_loop [N]      N strides (default 100)
 *
 * Each stride: one solve of {NAME} at the measured apex over the next {N} targets, warm
 * from the last solution shifted by one stride; u[0], u[1] applied; then the plant
 * (slip_return_map_damped, 20 % more damping). Prints "STRIDE k y v theta k_d status".
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "{NAME}_rt.h"
#include "slip_return_map_damped_rt.h"
#include "ocp_loop_warm.h"

#define N_STRIDES {N}
{_array("PLANT", PLANT)}
{targets_c()}

static void shift(const casadi_real* from, casadi_real* to, int per, int n) {{
  memcpy(to, from + per, sizeof(casadi_real) * per * (n - 1));
  memcpy(to + per * (n - 1), from + per * (n - 1), sizeof(casadi_real) * per);
}}

int main(int argc, char** argv) {{
  static {NAME}_rt ocp;  /* static: no heap, nothing allocated per stride */
  static slip_return_map_damped_rt plant;
  long n = argc > 1 ? atol(argv[1]) : 100L, k;
  double apex[2] = {{{y0!r}, {v0!r}}}, u[2] = {{0.0, 0.0}};
  int i, status;
  if ({NAME}_rt_init(&ocp) != 0 || slip_return_map_damped_rt_init(&plant) != 0) {{
    fprintf(stderr, "init failed\\n");
    return 1;
  }}
  memcpy(ocp.in.x0, WARM_X0, sizeof WARM_X0);
  memcpy(ocp.in.lam_x0, WARM_LAM_X0, sizeof WARM_LAM_X0);
  memcpy(ocp.in.lam_g0, WARM_LAM_G0, sizeof WARM_LAM_G0);
  memset(ocp.in.terrain, 0, sizeof ocp.in.terrain);
  memcpy(plant.in.params, PLANT, sizeof PLANT);
  u[0] = WARM_X0[0]; u[1] = WARM_X0[1];
  for (k = 0; k < n; ++k) {{
    ocp.in.apex[0] = apex[0]; ocp.in.apex[1] = apex[1];
    for (i = 0; i < N_STRIDES; ++i) {{
      const double* t = TARGETS[((k + i) / {HOLD}) % {len(TARGETS)}];
      ocp.in.target[2 * i] = t[0]; ocp.in.target[2 * i + 1] = t[1];
    }}
    if ({NAME}_rt_eval(&ocp) != 0) {{ fprintf(stderr, "eval failed\\n"); return 1; }}
    status = (int)ocp.out.status[0];
    if (status <= 1) {{  /* ok or saturated: apply, and warm-start the next solve */
      u[0] = ocp.out.u[0]; u[1] = ocp.out.u[1];
      shift(ocp.out.x, ocp.in.x0, {X_PER_STRIDE}, N_STRIDES);
      shift(ocp.out.lam_x, ocp.in.lam_x0, {X_PER_STRIDE}, N_STRIDES);
      shift(ocp.out.lam_g, ocp.in.lam_g0, {G_PER_STRIDE}, N_STRIDES);
    }}
{PLANT_STRIDE_C}  }}
  {NAME}_rt_free(&ocp);
  slip_return_map_damped_rt_free(&plant);
  return 0;
}}
"""


def write_ocp_loop_example(
    out: str | os.PathLike[str], *, lib_name: str = "slipoc_ocp_loop"
) -> Library:
    """The library of :data:`NAMES` with ``ocp_loop.c``, ``ocp_loop_warm.h`` (the nominal
    warm start) and their make and CMake targets, in the folder ``out``."""
    lib = write_library(NAMES, out, lib_name=lib_name)
    out = pathlib.Path(out)
    x0, lx, lg = speed_change_ocp().warm_start()
    warm = "\n".join(
        [
            "/* ocp_loop_warm.h: the nominal IPOPT solution of the speed-change OCP, the first",
            " * solve's warm start (variables, bound and constraint multipliers). */",
            _array("WARM_X0", x0),
            _array("WARM_LAM_X0", lx),
            _array("WARM_LAM_G0", lg),
            "",
        ]
    )
    (out / "ocp_loop_warm.h").write_text(warm)
    (out / "ocp_loop.c").write_text(ocp_loop_source())
    add_program(out, "ocp_loop", lib_name)
    lib.files += ["ocp_loop.c", "ocp_loop_warm.h"]
    return lib


def python_ocp_loop(n: int, *, compiled: bool = True) -> npt.NDArray[np.float64]:
    """The loop of ``ocp_loop.c`` in Python on the same catalog Functions: the rows
    ``(k, y, v, theta, k_d, status)`` of :func:`~slipoc.export.loop_example.parse_loop_output`."""
    from ..codegen import FastCall, compile_function
    from . import catalog

    fs = [catalog.get(name) for name in NAMES]
    ocp, plant = (FastCall(compile_function(f) if compiled else f) for f in fs)
    N = SPEED_CHANGE.N
    x0, lx, lg = (np.asarray(w, dtype=float).copy() for w in speed_change_ocp().warm_start())
    apex, u = np.array(SPEED_CHANGE.apex), x0[:2].copy()
    rows = []
    for k in range(n):
        out = ocp(apex, targets(k), np.zeros(N), x0, lx, lg)
        status = int(out[2].ravel()[0])
        if status <= 1:
            u = out[0].ravel()[:2].copy()
            x0 = shift(out[5].ravel(), X_PER_STRIDE)
            lx = shift(out[6].ravel(), X_PER_STRIDE)
            lg = shift(out[7].ravel(), G_PER_STRIDE)
        rows.append([k, apex[0], apex[1], u[0], u[1], status])
        nxt = plant(apex, PLANT, [u[0], u[1], PLANT[2], 0.0])[0].ravel()
        if not np.all(np.isfinite(nxt)):
            break
        apex = nxt.copy()
    return np.array(rows).reshape(-1, 6)
