"""The phase integrator of :class:`~slipoc.sim.engine.Stepper` as a small C driver.

:meth:`Stepper.integrate` is a Python loop around the fused DOP853 step
Function: step-size control, the in-step event check (the step Function's
``first`` output), bracketing with exact partial steps, safeguarded Newton
location, the recheck of every other monitored event at the located state and
the ties. Per accepted step the loop costs a few microseconds of Python, far
more than the compiled step itself. Here the same loop is written once in C
(:data:`DRIVER_C`, hand-written, ~200 lines) and compiled *into the same
library* as the generated step Function, so a whole phase is one call.

The C code follows the Python loop statement by statement (same comparisons,
same constants, same order of floating-point operations), so the two agree to
round-off (tests/test_cdriver.py: every state and event time of random running
and walking strides, Python against C). The Python loop stays the reference and
the fallback: :func:`compiled_phase` returns None without a compiler, and
recording dense output (``record=True``) stays in Python.

On request (``keep_steps``) the driver also records every accepted step ``(t_i, h_i,
x_i)``, the located partial step last, into a buffer of :data:`REC_STEPS` steps: the
input of the forward sensitivities (:mod:`slipoc.sim.variational`), so a stride with
derivatives integrates in C as a plain one does; the plain call passes no buffer.

Status codes of ``slipoc_integrate`` (C): 0 the phase ended (event or
``t_max``), 1 step size underflow, 2 too many rejected steps, 3 step limit.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import subprocess
from collections.abc import Callable, Sequence
from typing import TypeVar

import casadi as ca
import numpy as np

from ..codegen.compile import DEFAULT_FLAGS, build_library, cache_dir, cache_key, compiler
from .engine import _M, PhaseOutcome, event_spec

_T = TypeVar("_T")
#: A phase's event spec as C arrays: the arrays, their addresses, the component count.
_CSpec = tuple[tuple[np.ndarray, ...], tuple[int, ...], int]

#: Failure reasons by status code (the Python loop's wording).
FAILURES = {
    1: "step size underflow",
    2: "more than {max_steps} rejected steps (a non-finite or stiff right-hand side)",
    3: "step limit ({max_steps} steps) reached: the dynamics are too stiff for the explicit "
    "integrator",
}

_LAYOUT = "slipoc-cdriver/2"
#: The most accepted steps of one phase the driver records (for the sensitivities,
#: :mod:`slipoc.sim.variational`); a longer phase is recorded by the Python loop.
REC_STEPS = 4096  # bump when DRIVER_C changes: it is part of the cache key

DRIVER_C = r"""
/* ---- slipoc phase driver (hand-written; see slipoc/sim/cdriver.py) ---- */
#include <math.h>
#include <string.h>

#define SLIPOC_M %(M)d
#define SLIPOC_ORDER_EXP (-1.0 / 8.0)

typedef struct {
  int nx, ng;
  const double *p, *tol, *rise, *fall;
  const casadi_real *arg[%(N_ARG)d];
  casadi_real *res[%(N_RES)d];
  casadi_int *iw;
  casadi_real *w;
  double h, *x_new, *err, *g_new, *g_dot, *first, *g_start;
} slipoc_ctx;

/* One DOP853 step of length h from x: fills x_new, err, g_new, g_dot, first, g_start. */
static int slipoc_step(slipoc_ctx *c, const double *x, double h) {
  c->h = h;
  c->arg[0] = x; c->arg[1] = c->p; c->arg[2] = &c->h; c->arg[3] = c->tol;
  c->arg[4] = c->rise; c->arg[5] = c->fall;
  c->res[0] = c->x_new; c->res[1] = c->err; c->res[2] = c->g_new; c->res[3] = c->g_dot;
  c->res[4] = c->first; c->res[5] = c->g_start;
  return %(STEP)s(c->arg, c->res, c->iw, c->w, 0);
}

static int slipoc_crosses(double a, double b, int d) {
  return (d >= 0 && a < 0.0 && 0.0 <= b) || (d <= 0 && a > 0.0 && 0.0 >= b);
}

/* Stepper._locate: partial-step length in [lo, hi] where component comp crosses zero. */
static double slipoc_locate(slipoc_ctx *c, const double *x, double lo, double hi,
                            double g_a, double g_b, int comp, double *g_out, double *x_out) {
  double delta, g_lo, tol, g, gd, nw;
  int it;
  if (g_b == 0.0 || g_a == 0.0) {
    delta = g_b == 0.0 ? hi : lo;
    slipoc_step(c, x, delta);
  } else {
    g_lo = g_a;
    delta = lo + (hi - lo) * g_a / (g_a - g_b);
    tol = 4e-16 * (hi > 1.0 ? hi : 1.0) + 1e-17;
    for (it = 0; it < 60; ++it) {
      slipoc_step(c, x, delta);
      g = c->g_new[comp]; gd = c->g_dot[comp];
      if (g == 0.0) break;
      if ((g < 0.0) == (g_lo < 0.0)) { lo = delta; g_lo = g; } else { hi = delta; }
      nw = gd != 0.0 ? delta - g / gd : 0.5 * (lo + hi);
      if (!(lo < nw && nw < hi)) nw = 0.5 * (lo + hi);
      if (fabs(nw - delta) <= tol || hi - lo <= tol) break;
      delta = nw;
    }
  }
  memcpy(g_out, c->g_new, c->ng * sizeof(double));
  memcpy(x_out, c->x_new, c->nx * sizeof(double));
  return delta;
}

/* Stepper._first_event. Returns the position k in comps of the event, or -1. */
static int slipoc_first_event(slipoc_ctx *c, const double *x, double h, const int *comps,
                              const int *dirs, int n_comp, const double *first,
                              const double *g0, const double *g_end, double *delta_out,
                              double *x_ev, int *ties) {
  int ng = c->ng, nx = c->nx, j = (int)first[ng], k, kk, cc, d, best = -1, earlier, round;
  double lo_t = j * h / SLIPOC_M, hi_t = (j + 1) * h / SLIPOC_M, a, b, blo, bhi, ba, bb;
  double g_lo_all[ng], g_hi_all[ng], g_ev[ng], g_try[ng], x_try[nx], best_d = 0.0, e_d = 0.0;
  double g_e[ng], x_e[nx];
  if (j == 0) memcpy(g_lo_all, g0, ng * sizeof(double));
  else { slipoc_step(c, x, lo_t); memcpy(g_lo_all, c->g_new, ng * sizeof(double)); }
  if (j + 1 == SLIPOC_M) memcpy(g_hi_all, g_end, ng * sizeof(double));
  else { slipoc_step(c, x, hi_t); memcpy(g_hi_all, c->g_new, ng * sizeof(double)); }
  for (k = 0; k < n_comp; ++k) {
    cc = comps[k]; d = dirs[k];
    if ((int)first[cc] != j) continue;
    a = g_lo_all[cc]; b = g_hi_all[cc];
    if (slipoc_crosses(a, b, d)) { blo = lo_t; bhi = hi_t; ba = a; bb = b; }
    else if (slipoc_crosses(g0[cc], b, d)) { blo = 0.0; bhi = hi_t; ba = g0[cc]; bb = b; }
    else if (slipoc_crosses(a, g_end[cc], d)) { blo = lo_t; bhi = h; ba = a; bb = g_end[cc]; }
    else continue;
    double dl = slipoc_locate(c, x, blo, bhi, ba, bb, cc, g_try, x_try);
    if (best < 0 || dl < best_d) {
      best = k; best_d = dl;
      memcpy(g_ev, g_try, ng * sizeof(double)); memcpy(x_ev, x_try, nx * sizeof(double));
    }
  }
  if (best < 0) return -1;
  k = best;
  for (round = 0; round < n_comp; ++round) {
    earlier = -1;
    for (kk = 0; kk < n_comp; ++kk) ties[kk] = 0;
    for (kk = 0; kk < n_comp; ++kk) {
      cc = comps[kk]; d = dirs[kk];
      if (kk != k && slipoc_crosses(g0[cc], g_ev[cc], d)) {
        double dl = slipoc_locate(c, x, 0.0, best_d, g0[cc], g_ev[cc], cc, g_try, x_try);
        if (!(dl < best_d * (1.0 - 1e-12))) ties[kk] = 1;
        else if (earlier < 0 || dl < e_d) {
          earlier = kk; e_d = dl;
          memcpy(g_e, g_try, ng * sizeof(double)); memcpy(x_e, x_try, nx * sizeof(double));
        }
      }
    }
    if (earlier < 0) break;
    best_d = e_d; k = earlier;
    memcpy(g_ev, g_e, ng * sizeof(double)); memcpy(x_ev, x_e, nx * sizeof(double));
  }
  *delta_out = best_d;
  return k;
}

/* Stepper.integrate without recording. Returns 0 (ended), 1, 2 or 3 (failures). */
/* Records accepted step i as rec[i (nx + 2) + (0, 1, 2..)] = (t_i, h_i, x_i) while i < rec_cap
   (rec may be NULL: nothing is recorded); *rec_n counts every accepted step. */
static void slipoc_record(double *rec, int rec_cap, int *rec_n, int nx, double t, double h,
                          const double *x) {
  if (rec && *rec_n < rec_cap) {
    double *r = rec + (size_t)(*rec_n) * (nx + 2);
    r[0] = t; r[1] = h; memcpy(r + 2, x, nx * sizeof(double));
  }
  *rec_n += 1;
}

int slipoc_integrate(const double *x0, const double *p, double t0, double t_max,
                     const int *comps, const int *dirs, int n_comp, const double *rise,
                     const double *fall, double h0, double h_max, double rtol, double atol,
                     int max_steps, double *t_out, double *x_out, int *event_out,
                     int *n_acc_out, int *n_rej_out, int *ties, double *rec, int rec_cap,
                     int *rec_n) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  %(STEP)s_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  slipoc_ctx c;
  int nx = %(NX)d, ng = %(NG)d, n_acc = 0, n_rej = 0, last, k;
  casadi_int iw[sz_iw > 0 ? sz_iw : 1];
  casadi_real w[sz_w > 0 ? sz_w : 1];
  double tol[2] = {rtol, atol}, x[nx], x_new[nx], err[1], g_new[ng], g_dot[ng];
  double first[ng + 1], g_start[ng], fcopy[ng + 1], g0c[ng], gec[ng], x_ev[nx];
  double t = t0, h = h0 < h_max ? h0 : h_max, e, delta, f;
  c.nx = nx; c.ng = ng; c.p = p; c.tol = tol; c.rise = rise; c.fall = fall; c.iw = iw; c.w = w;
  c.x_new = x_new; c.err = err; c.g_new = g_new; c.g_dot = g_dot; c.first = first;
  c.g_start = g_start;
  memcpy(x, x0, nx * sizeof(double));
  *event_out = -1;
  *rec_n = 0;
  for (k = 0; k < n_comp; ++k) ties[k] = 0;
  for (;;) {
    last = 0;
    if (t + h >= t_max) { h = t_max - t; last = 1; }
    if (h <= 1e-15 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) {
      *t_out = t; memcpy(x_out, x, nx * sizeof(double));
      *n_acc_out = n_acc; *n_rej_out = n_rej;
      return last ? 0 : 1;
    }
    slipoc_step(&c, x, h);
    e = err[0];
    if (!(e <= 1.0)) {
      n_rej += 1;
      if (e != e || e == INFINITY) h *= 0.25;
      else { f = 0.9 * pow(e, SLIPOC_ORDER_EXP); h *= f > 0.2 ? f : 0.2; }
      if (n_rej > max_steps) {
        *t_out = t; memcpy(x_out, x, nx * sizeof(double));
        *n_acc_out = n_acc; *n_rej_out = n_rej;
        return 2;
      }
      continue;
    }
    n_acc += 1;
    if (first[ng] < (double)SLIPOC_M) {
      memcpy(fcopy, first, (ng + 1) * sizeof(double));
      memcpy(g0c, g_start, ng * sizeof(double));
      memcpy(gec, g_new, ng * sizeof(double));
      k = slipoc_first_event(&c, x, h, comps, dirs, n_comp, fcopy, g0c, gec, &delta, x_ev,
                             ties);
      if (k >= 0) {
        slipoc_record(rec, rec_cap, rec_n, nx, t, delta, x);
        *t_out = t + delta; memcpy(x_out, x_ev, nx * sizeof(double));
        *event_out = k; *n_acc_out = n_acc; *n_rej_out = n_rej;
        return 0;
      }
      for (k = 0; k < n_comp; ++k) ties[k] = 0;
      slipoc_step(&c, x, h);  /* restore the accepted step's outputs */
    }
    slipoc_record(rec, rec_cap, rec_n, nx, t, h, x);
    memcpy(x, x_new, nx * sizeof(double));
    t += h;
    if (last || n_acc >= max_steps) {
      *t_out = t; memcpy(x_out, x, nx * sizeof(double));
      *n_acc_out = n_acc; *n_rej_out = n_rej;
      return last ? 0 : 3;
    }
    f = 0.9 * pow(e > 1e-30 ? e : 1e-30, SLIPOC_ORDER_EXP);
    f = f > 0.2 ? f : 0.2;
    f = f < 5.0 ? f : 5.0;
    h = h * f;
    h = h < h_max ? h : h_max;
  }
}
"""


TANGENT_C = r"""
/* ---- slipoc tangent pass (hand-written; see slipoc/sim/cdriver.py) ---- */
#include <string.h>

/* The variational step over n recorded steps rec[i (nx + 2) + (0, 1, 2..)] = (t_i, h_i,
   x_i): S <- Phi_x S + Phi_p P in place; phi_h gets the last step's dPhi/dh. */
int slipoc_tangent_pass(const double *rec, int n, const double *p, const double *P,
                        double *S, double *phi_h) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  %(FN)s_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  casadi_int iw[sz_iw > 0 ? sz_iw : 1];
  casadi_real w[sz_w > 0 ? sz_w : 1];
  const casadi_real *arg[%(N_ARG)d];
  casadi_real *res[%(N_RES)d];
  double s_next[%(NS)d];
  int i, code;
  for (i = 0; i < n; ++i) {
    const double *r = rec + (size_t)i * (%(NX)d + 2);
    arg[0] = r + 2; arg[1] = p; arg[2] = r + 1; arg[3] = S; arg[4] = P;
    res[0] = s_next; res[1] = phi_h;
    code = %(FN)s(arg, res, iw, w, 0);
    if (code) return code;
    memcpy(S, s_next, sizeof(s_next));
  }
  return 0;
}
"""


class CompiledTangent:
    """The tangent pass of :func:`slipoc.sim.variational.phase_tangent` in C: the
    variational step Function over a phase's recorded steps (``PhaseOutcome.record``),
    one call a phase. Built by :func:`compiled_tangent`."""

    def __init__(self, lib: ctypes.CDLL, nx: int, nz: int):
        self._fn = lib.slipoc_tangent_pass
        v = ctypes.c_void_p
        self._fn.argtypes = [v, ctypes.c_int, v, v, v, v]
        self._fn.restype = ctypes.c_int
        self.nx, self.nz = nx, nz
        self._jh = np.empty(nx)

    def propagate(
        self, rec: np.ndarray, p: np.ndarray, S: np.ndarray, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``(S after the steps, dPhi/dh of the last step)`` from ``S`` (nx x nz) under
        ``P = dp/dz``; None when the generated Function reports an error."""
        rec = np.ascontiguousarray(rec, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        Pf = np.asfortranarray(P, dtype=float)
        Sf = np.array(S, dtype=float, order="F")
        code = self._fn(
            rec.ctypes.data, len(rec), p.ctypes.data, Pf.ctypes.data, Sf.ctypes.data,
            self._jh.ctypes.data,
        )  # fmt: skip
        return None if code else (Sf, self._jh.copy())


class CompiledPhase:
    """``Stepper.integrate`` (without recording) through the compiled C driver.

    Built by :func:`compiled_phase`; ``integrate`` takes the same arguments and
    returns the same :class:`~slipoc.sim.engine.PhaseOutcome`.
    """

    def __init__(self, lib: ctypes.CDLL, nx: int, ng: int):
        self._fn = lib.slipoc_integrate
        d, i, v = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
        # Arrays go as raw addresses of buffers allocated once: ctypes' pointer casts cost
        # more than the C call itself.
        self._fn.argtypes = [v, v, d, d, v, v, i, v, v, d, d, d, d, i, v, v, v, v, v, v, v, i, v]
        self._fn.restype = i
        self.nx, self.ng = nx, ng
        self._specs: dict[tuple[tuple[int, int], ...], _CSpec] = {}
        self._x, self._x_out = np.empty(nx), np.empty(nx)
        self._p: np.ndarray | None = None
        self._t = np.empty(1)
        self._ints = np.zeros(4, dtype=np.intc)  # event, accepted, rejected, recorded
        self._rec = np.empty((REC_STEPS, nx + 2))  # (t_i, h_i, x_i) of the accepted steps
        self._ties = np.zeros(max(ng, 1), dtype=np.intc)
        ad = lambda a: a.ctypes.data  # noqa: E731
        self._addr = (ad(self._x), ad(self._x_out), ad(self._t), ad(self._ties))
        self._int_addr = tuple(ad(self._ints) + k * self._ints.itemsize for k in range(4))

    def _spec(self, events: Sequence[tuple[int, int]]) -> _CSpec:
        """The engine's event spec (:func:`~slipoc.sim.engine.event_spec`), as C arrays."""
        key = tuple(events)
        spec = self._specs.get(key)
        if spec is None:
            comps, rise, fall = event_spec(events, self.ng)
            arrays = (
                np.array([c for c, _ in comps], dtype=np.intc),
                np.array([d for _, d in comps], dtype=np.intc),
                rise,
                fall,
            )
            spec = self._specs[key] = (arrays, tuple(a.ctypes.data for a in arrays), len(comps))
        return spec

    def integrate(
        self,
        x0: Sequence[float] | np.ndarray,
        p: Sequence[float] | np.ndarray,
        t0: float,
        t_max: float,
        events: Sequence[tuple[int, int]],
        *,
        h0: float,
        h_max: float,
        rtol: float = 1e-10,
        atol: float = 1e-12,
        max_steps: int = 100_000,
        keep_steps: bool = False,
    ) -> PhaseOutcome | None:
        """The phase; with ``keep_steps`` also its accepted steps ``(t_i, x_i, h_i)`` in
        ``outcome.steps`` (the Python loop's record), or None when they exceed
        :data:`REC_STEPS` (the caller then records in Python)."""
        _, (a_comps, a_dirs, a_rise, a_fall), n_comp = self._spec(events)
        self._x[:] = x0
        if self._p is None or self._p.size != len(p):
            self._p = np.empty(len(p))
        self._p[:] = p
        ax, ax_out, at, aties = self._addr
        aev, aacc, arej, arec = self._int_addr
        code = self._fn(
            ax, self._p.ctypes.data, float(t0), float(t_max), a_comps, a_dirs, n_comp,
            a_rise, a_fall, float(h0), float(h_max), float(rtol), float(atol), int(max_steps),
            at, ax_out, aev, aacc, arej, aties, self._rec.ctypes.data if keep_steps else None,
            REC_STEPS, arec,
        )  # fmt: skip
        ev, acc, rej, n_rec = (int(v) for v in self._ints)
        if keep_steps and n_rec > REC_STEPS:
            return None
        rows = self._rec[:n_rec].copy() if keep_steps else None
        record = [(r[0], r[2:], r[1]) for r in rows] if rows is not None else []
        event = ev if code == 0 and ev >= 0 else None
        ties = (
            tuple(int(k) for k in np.nonzero(self._ties[:n_comp])[0]) if event is not None else ()
        )
        return PhaseOutcome(
            float(self._t[0]),
            self._x_out.copy(),
            event,
            acc,
            rej,
            failed=code != 0,
            failure=FAILURES[code].format(max_steps=max_steps) if code else "",
            ties=ties,
            steps=record,
            record=rows,
        )


_loaded: dict[str, CompiledPhase] = {}
_loaded_tangents: dict[str, CompiledTangent] = {}


_FLAGS = (*DEFAULT_FLAGS, "-std=c99")


def _key(fn: ca.Function) -> str:
    """The content key of ``fn``'s library with a hand-written part: the layout is hashed
    in (the file name holds the first 24 digits)."""
    return hashlib.sha256((cache_key(fn, _FLAGS) + _LAYOUT).encode()).hexdigest()


def _library(
    fn: ca.Function, kind: str, source: str, key: str, extra: Sequence[ca.Function] = ()
) -> ctypes.CDLL | None:
    """``fn``'s generated C (and ``extra``'s) with the hand-written ``source`` as one cached
    library; None without a compiler or when compiling fails."""
    flags = _FLAGS
    target = cache_dir() / f"{fn.name()}_{kind}_{key[:24]}.so"
    if not target.exists():
        cc = compiler()
        if cc is None:
            return None
        try:
            build_library(fn, target, cc, flags, extra_source=source, extra=extra)
        except (OSError, subprocess.CalledProcessError):
            return None
    return ctypes.CDLL(str(target))


def _compiled(
    fn: ca.Function,
    kind: str,
    source: str,
    make: Callable[[ctypes.CDLL], _T],
    loaded: dict[str, _T],
) -> _T | None:
    """``make(library)`` of ``fn`` with ``source``, cached in ``loaded`` by content key;
    None when compiling is disabled or fails."""
    if os.environ.get("SLIPOC_NO_COMPILE", "") in ("1", "true", "yes"):
        return None
    key = _key(fn)
    if key not in loaded:
        lib = _library(fn, kind, source, key)
        if lib is None:
            return None
        loaded[key] = make(lib)
    return loaded[key]


def compiled_tangent(fn: ca.Function, nx: int, nz: int) -> CompiledTangent | None:
    """The tangent pass compiled with the variational step ``fn``
    (:func:`slipoc.sim.variational.tangent_function`), cached; None without a compiler."""
    source = TANGENT_C % {
        "FN": fn.name(),
        "N_ARG": max(fn.sz_arg(), 5),
        "N_RES": max(fn.sz_res(), 2),
        "NS": nx * nz,
        "NX": nx,
    }
    make = lambda lib: CompiledTangent(lib, nx, nz)  # noqa: E731
    return _compiled(fn, "tangent", source, make, _loaded_tangents)


#: The driver's own C names: a library with two phase models (the actuated SLIP's stance
#: and flight, slipoc.sim.cstride_actuated) holds one driver per model, these names suffixed.
_DRIVER_NAMES = re.compile(r"\bslipoc_(ctx|step|crosses|locate|first_event|record|integrate)\b")


def driver_c(step_function: ca.Function, nx: int, ng: int, suffix: str = "") -> str:
    """:data:`DRIVER_C` for ``step_function`` (a Stepper's) with ``nx`` states and ``ng``
    event functions: the phase driver's C, as every library that runs phases holds it.
    With ``suffix`` its names end in ``_<suffix>`` (``slipoc_integrate_<suffix>``), so that
    drivers over different steps can share one library; without, the text is unchanged."""
    text = DRIVER_C % {
        "M": _M,
        "N_ARG": max(step_function.sz_arg(), 6),
        "N_RES": max(step_function.sz_res(), 6),
        "STEP": step_function.name(),
        "NX": nx,
        "NG": ng,
    }
    return _DRIVER_NAMES.sub(rf"slipoc_\1_{suffix}", text) if suffix else text


def compiled_phase(step_function: ca.Function, nx: int, ng: int) -> CompiledPhase | None:
    """The C driver compiled with ``step_function`` (a Stepper's), cached; None without a
    compiler or when compiling fails (the Python loop is then used)."""
    source = driver_c(step_function, nx, ng)
    make = lambda lib: CompiledPhase(lib, nx, ng)  # noqa: E731
    return _compiled(step_function, "driver", source, make, _loaded)


__all__ = [
    "CompiledPhase",
    "CompiledTangent",
    "compiled_phase",
    "compiled_tangent",
    "DRIVER_C",
    "TANGENT_C",
    "FAILURES",
]
