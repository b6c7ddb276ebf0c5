"""A closed loop without Python on the actuated hopper: Chen 2020's flat-QP controller on the
actuated SLIP (Chen 2020 (2)), in C for 20 strides.

:func:`write_actuated_loop_example` writes the actuated run's C
(:func:`slipoc.sim.cstride_actuated.write_source`: the two phases' DOP853 steps and events,
their phase drivers, the ZOH run, and the controller's laws of :func:`flat_laws` generated
into it), its header ``slipoc_actuated.h``, the program ``actuated_flat_loop.c`` and the
library it links (the model's right-hand sides :data:`RHS`, with the make and CMake files).
Each stride is one call of ``slipoc_actuated_next_apex``:

* flight under the swing law of Chen 2020 (19) (speed ``w`` until the leg reaches
  ``theta_f``, then held); ``(w, theta_f)`` from the touchdown-angle optimisation
  (18)-(19) at take-off (at the start: the start apex) and every 50 ms, kept, as
  :class:`~slipoc.control.flat.FlatController` keeps them, when the status is not ok;
  touchdown where the swinging foot meets the ground with the mass descending;
* stance: the stance QP (14) (``flat_qp_function``, one linearisation of the input limits)
  at touchdown and every 50 ms (20 Hz) from the measured state, the previous plan kept
  unless the status is 0; the inputs ``u = psi(y_measured, yddot_plan)`` (Chen 2020 (6),
  tracking "flat"), saturated; take-off at zero vertical ground force with the mass rising
  (S_TO); the next apex;
* every input sampled at 1 kHz and held.

The laws are :class:`~slipoc.control.flat.FlatController`'s (its ``_StanceLaw`` and
``_FlightLaw`` expressions traced into Functions, updated as ``ScheduledLaw`` schedules
them), so the loop is the controller's receding mode in the configuration of
:func:`controller`. Built with ``make actuated_flat_loop`` or CMake; prints::

    APEX k t x y dx dy theta_s t_touchdown t_takeoff w theta_f     (%.17g)
    STATS steps rejected stance_plans failed flight_plans failed samples events

and ``FALL k code`` (a :data:`slipoc.sim.cstride_actuated.STATUS_CODES` code) when the run
fails. :func:`python_loop` runs the same loop in Python on the same generated Functions
(compiled): the Python simulator sampling them.
"""

from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from ..actuated_slip import ActuatedSLIP, FlightState
from ..control.deadbeat_function import STATUS_CODES
from ..control.flat import CHEN2020, FlatController, FlatControlOptions
from ..control.flight_function import flight_function
from ..models import actuated as M
from ..ocp.flat_qp import FlatQPOptions
from ..ocp.flat_qp_function import flat_qp_function
from ..sim import cstride_actuated as CA
from ..sim.actuated_laws import FlightView, StanceView
from . import loop_example as L
from .library import Library, write_library

#: The library the program links with (its make and CMake files): the model's right-hand
#: sides (catalog Functions; Chen 2020 (1), flight), for a state estimator on the robot.
RHS = ("actuated_stance_rhs", "actuated_flight_rhs")
#: The model (Chen 2020 s.IV: m, k, l0, g) and its target apex (height [m], speed [m/s]).
PARAMS = (CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], CHEN2020["g"])
TARGET_APEX = CHEN2020["target_apex"]
#: The start: an apex 4 cm low and 0.3 m/s slow, the leg at the passive gait's touchdown angle.
START = (0.98, 4.2)
N_STRIDES = 20
#: The ZOH period [s] and the stance re-planning rate [Hz] (Chen 2020: 1 kHz, 20 Hz).
CONTROL_PERIOD, RATE = 1e-3, 20.0


def controller() -> FlatController:
    """The :class:`~slipoc.control.flat.FlatController` the C loop is: receding mode at
    :data:`RATE`, ZOH at :data:`CONTROL_PERIOD`, one linearisation of the input limits
    (the generated QP's), no penalty fallback (the generated path keeps the previous plan
    instead), the target :data:`TARGET_APEX`; its leg the model :data:`PARAMS`."""
    leg = ActuatedSLIP(*PARAMS)
    return FlatController(
        leg,
        FlatControlOptions(
            qp=FlatQPOptions(linearization_iterations=1),
            mode="receding",
            rate=RATE,
            sim_mode="zoh",
            control_period=CONTROL_PERIOD,
            target_apex=TARGET_APEX,
            fallback=False,
        ),
    )


def start_state(ctl: FlatController) -> FlightState:
    """The start apex :data:`START`, the leg at the passive gait's touchdown angle."""
    return FlightState.apex(*START, theta=float(ctl.neutral_angle))


def flat_laws(ctl: FlatController) -> CA.ZOHLaws:
    """The controller's laws as Functions (:class:`~slipoc.sim.cstride_actuated.ZOHLaws`),
    re-planned every ``1 / rate``:

    * ``actuated_flat_stance_law``: ``_StanceLaw.expression``, Chen 2020 (6) with the plan's
      accelerations at the measured flat outputs, saturated;
    * ``actuated_flat_stance_update``: ``_StanceLaw.update``, the stance QP (14)
      (:func:`~slipoc.ocp.flat_qp_function.flat_qp_function` on the controller's QP) from the
      measured state, starting from the inputs applied now; the previous plan kept unless its
      status is 0, a passive plan at a touchdown whose QP fails;
    * ``actuated_flat_flight_law``: ``_FlightLaw.expression``, Chen 2020 (19);
    * ``actuated_flat_flight_update``: ``_FlightLaw.plan``, the touchdown-angle optimisation
      (18)-(19) (:func:`~slipoc.control.flight_function.flight_function` with the
      controller's flight settings) from the measured flight state: ``(w, theta_f)`` of an
      ok plan, else the previous ones (``theta_f`` the leg's angle if there was none).
    """
    n = ctl.stance.n_params
    t, v, c = ca.SX.sym("t"), ca.SX.sym("view", len(StanceView._fields)), ca.SX.sym("c", n)
    u = ctl.stance.expression(t, StanceView(*[v[i] for i in range(v.numel())]), c)
    law = ca.Function("actuated_flat_stance_law", [t, v, c], [ca.vertcat(*u)])
    vf, cf = ca.SX.sym("view", len(FlightView._fields)), ca.SX.sym("c", 2)
    w = ctl.flight.expression(t, FlightView(*[vf[i] for i in range(vf.numel())]), cf)
    swing = ca.Function("actuated_flat_flight_law", [t, vf, cf], [w])
    p, target = (ca.DM(np.asarray(a, dtype=float)) for a in (ctl.p, ctl.target))
    qp = flat_qp_function(ctl.qp, STATUS_CODES)
    ok = STATUS_CODES["ok"]
    tm, start = ca.MX.sym("t"), ca.MX.sym("start")
    vm, cm = ca.MX.sym("view", v.numel()), ca.MX.sym("c", n)
    # The inputs applied now (_StanceLaw.current_input): the plan at its time clipped to
    # [0, T] (no overrun past T), zero for a passive plan (c0 = 0).
    t_in = cm[1] + ca.fmin(ca.fmax(tm - cm[1], 0.0), cm[2])
    u0 = ca.if_else(start > 0.5, ca.DM.zeros(2), law(t_in, vm, cm))
    xf = ca.vertcat(vm[6], vm[8], vm[7], vm[9], vm[2])  # (y, ydot, z, zdot, theta_s)
    xs = M.functions()["to_stance"](xf, vm[10])
    coefs, T, status = qp(xs, u0, p, target)[:3]
    planned = ca.vertcat(1.0, tm, T, coefs)
    kept = ca.if_else(start > 0.5, ca.vertcat(0.0, tm, 1.0, ca.DM.zeros(n - 3)), cm)
    update = ca.Function(
        "actuated_flat_stance_update",
        [tm, vm, cm, start],
        [ca.if_else(status == ok, planned, kept), status],
    )
    o = ctl.o
    plan = flight_function(
        ctl.qp_value, w_max=o.w_max, w_weight=o.w_weight, n_grid=o.n_grid,
        strike_check=ctl.leg.swing_clearance,
    )  # fmt: skip
    vfm, cfm = ca.MX.sym("view", vf.numel()), ca.MX.sym("c", 2)
    theta_s = vfm[6]
    out = plan(ca.vertcat(vfm[1], vfm[3], vfm[2], vfm[4], theta_s), p, target)
    held = ca.if_else(ca.logic_and(cfm[1] == cfm[1], ca.fabs(cfm[1]) < ca.inf), cfm[1], theta_s)
    flight_update = ca.Function(
        "actuated_flat_flight_update",
        [tm, vfm, cfm, start],
        [ca.if_else(out[4] == ok, ca.vertcat(out[1], out[0]), ca.vertcat(cfm[0], held)), out[4]],
    )
    return CA.ZOHLaws(
        law, update, swing, flight_update, 1.0 / o.rate, flight_initial=(0.0, math.nan)
    )


@dataclass
class Setup:
    """What the C loop and its Python mirror share: the controller, its laws, the run's
    settings (:meth:`~slipoc.sim.cstride_actuated.RunSettings.for_strides` for ``n``
    strides) and the start (Chen 2020's flight state)."""

    ctl: FlatController
    laws: CA.ZOHLaws
    settings: CA.RunSettings
    xf0: npt.NDArray[np.float64]


_laws: list[CA.ZOHLaws] = []


def setup(n: int = N_STRIDES) -> Setup:
    """The loop's pieces for ``n`` strides (the laws built once per process)."""
    ctl = controller()
    if not _laws:
        _laws.append(flat_laws(ctl))
    leg = ctl.leg
    settings = CA.RunSettings.for_strides(
        PARAMS, n, w_max=leg.w_max, collapse_length=leg.collapse_length,
        control_period=CONTROL_PERIOD,
    )  # fmt: skip
    return Setup(ctl, _laws[0], settings, np.asarray(start_state(ctl).seed(), dtype=float))


def loop_source(n: int = N_STRIDES) -> str:
    """Text of ``actuated_flat_loop.c``."""
    s = setup(n)
    return f"""/* actuated_flat_loop.c: Chen 2020's actuated SLIP, flat-QP controller, no Python.
 *
 *   ./actuated_flat_loop [N]      N strides (default {n})
 *
 * Each stride is one call, slipoc_actuated_next_apex: flight under the swing law of Chen 2020
 * (19) planned by the touchdown-angle optimisation (18)-(19) at take-off (at the start: the
 * start apex) and at 20 Hz, touchdown, the stance QP (14) at touchdown and at 20 Hz, the
 * inputs (6) sampled at 1 kHz and held, take-off at zero vertical force, the next apex.
 * Prints "APEX k t x y dx dy theta_s t_td t_to w theta_f" (%.17g; w, theta_f the flight plan
 * in force at the apex), "FALL k code" if the run fails, then "STATS" and the counters.
 */
#include <stdio.h>
#include <stdlib.h>
#include "slipoc_actuated.h"

/* the run's settings (m k l0 g w_max collapse_length period replan t_final rtol atol
   max_steps max_events) and its start (Chen 2020's y ydot z zdot theta_s, at an apex) */
{L._c_array("CFG", s.settings.vector(s.laws))}
{L._c_array("XF0", s.xf0)}

int main(int argc, char** argv) {{
  static slipoc_actuated run;  /* static: no heap, nothing allocated per stride */
  long n = argc > 1 ? atol(argv[1]) : {n}L, k;
  double out[8 + SLIPOC_ACT_NFC], stats[8];
  int code, i;
  if (slipoc_actuated_begin(&run, CFG, XF0, 0.0) != 0) {{
    fprintf(stderr, "bad input\\n");
    return 1;
  }}
  for (k = 1; k <= n; ++k) {{
    code = slipoc_actuated_next_apex(&run, out);
    if (code != 0) {{ printf("FALL %ld %d\\n", k, code); break; }}
    printf("APEX %ld", k);
    for (i = 0; i < 8 + SLIPOC_ACT_NFC; ++i) printf(" %.17g", out[i]);
    printf("\\n");
  }}
  slipoc_actuated_stats(&run, stats);
  printf("STATS");
  for (i = 0; i < 8; ++i) printf(" %.17g", stats[i]);
  printf("\\n");
  return 0;
}}
"""


def write_actuated_loop_example(
    out: str | os.PathLike[str], *, lib_name: str = "slipoc_actuated_loop", n: int = N_STRIDES
) -> Library:
    """The library of the model's right-hand sides (:data:`RHS`,
    :func:`~slipoc.export.library.write_library`: its make and CMake files), the actuated
    run's C and header (:func:`slipoc.sim.cstride_actuated.write_source`, with the laws of
    :func:`flat_laws`) and ``actuated_flat_loop.c`` with its make and CMake targets, in the
    folder ``out``."""
    lib = write_library(RHS, out, lib_name=lib_name)
    out = pathlib.Path(out)
    run_c, header = CA.write_source(out, setup(n).laws)
    (out / "actuated_flat_loop.c").write_text(loop_source(n))
    L.add_program(out, "actuated_flat_loop", lib_name, (run_c,))
    lib.files += [run_c, header, "actuated_flat_loop.c"]
    return lib


#: The columns of an apex row of :func:`parse_output` and :func:`python_loop`.
COLUMNS = ("k", *CA.APEX_VALUES, "w", "theta_f")


def parse_output(text: str) -> tuple[npt.NDArray[np.float64], dict[str, float]]:
    """The apex rows (:data:`COLUMNS`) and the counters of the program's stdout."""
    rows, stats = [], {}
    for line in text.splitlines():
        head, *vals = line.split()
        if head == "APEX":
            rows.append([float(v) for v in vals])
        elif head == "STATS":
            stats = dict(zip(CA.STATS, map(float, vals), strict=True))
    return np.array(rows).reshape(-1, len(COLUMNS)), stats


def python_loop(
    n: int = N_STRIDES, *, backend: str = "python"
) -> tuple[npt.NDArray[np.float64], CA.ApexRun]:
    """The loop of ``actuated_flat_loop.c`` in Python on the same generated Functions
    (compiled): through :func:`slipoc.sim.actuated.simulate` (``backend="python"``) or the
    compiled run (``"c"``); the rows of :func:`parse_output` and the run."""
    s = setup(n)
    r = CA.run(s.laws, s.settings, s.xf0, n, backend=backend)
    k = np.arange(len(r.apex))[:, None]
    return np.hstack([k, r.apex, r.plans])[1:], r
