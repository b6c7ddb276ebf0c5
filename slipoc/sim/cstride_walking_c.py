"""The C text of :mod:`slipoc.sim.cstride_walking`: the whole walking step, hand-written,
and its tables (:func:`tables`) from :mod:`slipoc.sim.walking`'s own.

Kept apart from the Python that loads it, as :mod:`slipoc.sim.cstride_c` is for the
running stride; the C follows :func:`slipoc.sim.walking.step` statement by statement
(see there for the why of each step: Shahbazi 2017 s.4, the touchdown (56), the
hind-leg liftoff (57), the stiffness update (63) at the virtual bottom) and calls the
phase driver :data:`slipoc.sim.cdriver.DRIVER_C` compiled into the same library.
``%(NAME)s`` fields are filled by :mod:`slipoc.sim.cstride_walking`, the tables
(``%(TABLES)s``: event specs, start checks, failures by event) from
:mod:`slipoc.sim.walking`'s own. :data:`DISPATCH_C` puts the phases' own steps
(:func:`slipoc.sim.cstride_walking.phase_step`) behind the one step name the driver calls.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from ..models import walking as W
from . import walking as S
from .cbatch import _c_list
from .cstride_c import WORK_C
from .engine import event_spec

STEP_C = (
    WORK_C
    + r"""
/* ---- slipoc walking step (hand-written; see slipoc/sim/cstride_walking.py) ---- */
#define NW 22   /* event record: t x y dx dy c_h c_f, then models.walking.RECORD (15) */
#define NEW 7   /* records: vlo touchdown virtual_bottom midpoint liftoff vlo_next failure */
#define NCW 13  /* case: vlo_height vlo_speed vlo_vertical_speed params(6) inputs(2) grounds(2) */
#define FEET %(FEET)d  /* 1: the fore foot on its own ground (models.walking.rhs_feet) */
#define RE 7    /* the record's E; l_h at RE + 1, l_f at RE + 5 */

/* A phase's events (engine.event_spec): components, directions, rise/fall masks. */
typedef struct { const int *c, *d; const double *rise, *fall; int n; } slipoc_spec;
/* A start check (models.walking.StartCheck): component, sign, slack, status, reason. */
typedef int slipoc_check[5];
/* A stiffness update (63) from the virtual-bottom record (NW values): k' [N/m], or NaN
   for an answer that is no stiffness (the step then ends no_liftoff). */
typedef double (*slipoc_update_fn)(const double *record);

%(TABLES)s

/* walking._event: the record of state s (the hind foot's frame, its ground at hh) at t
   under phase vector p, in the world frame. */
static void slipoc_wevent(slipoc_work *wk, double hh, double t, const double *s,
                          const double *p, double *out) {
  const double *arg[2] = {s, p};
  double *res[1] = {out + RE};
  int i;
  slipoc_call(wk, %(RECORD)s, arg, res);
  out[0] = t; memcpy(out + 1, s, 4 * sizeof(double));
  if (hh != 0.0) { out[2] = s[1] + hh; out[RE] = out[RE] + p[0] * p[4] * hh; }
  out[5] = p[%(I_CH)d]; out[6] = p[%(I_CF)d];
  /* the values _event leaves out: a swing leg's, the AT-SLIP state in single stance */
  for (i = 1; i < 5; ++i) if (out[5] == 0.0) out[RE + i] = NAN;
  for (i = 5; i < 9; ++i) if (out[6] == 0.0) out[RE + i] = NAN;
  for (i = 11; i < 14; ++i) if (out[5] == 0.0 || out[6] == 0.0) out[RE + i] = NAN;
  out[RE + 14] = NAN;
}

/* models.walking.start_failure: the first check that holds at (s, p), else 0. */
static int slipoc_lost(slipoc_work *wk, const double *s, const double *p,
                       const slipoc_check *chk, int n, int *status, int *reason) {
  double g[%(NG)d], gd[%(NG)d], slack = %(LENGTH_SLACK)s * p[1] * p[2], value, rate;
  const double *arg[2] = {s, p};
  double *res[2] = {g, gd};
  int i;
  slipoc_call(wk, %(RATES)s, arg, res);
  for (i = 0; i < n; ++i) {
    value = chk[i][1] * g[chk[i][0]]; rate = chk[i][1] * gd[chk[i][0]];
    if (value < -(chk[i][2] ? slack : 0.0) || (value <= 0.0 && rate < 0.0)) {
      *status = chk[i][3]; *reason = chk[i][4];
      return 1;
    }
  }
  return 0;
}

typedef struct { double rtol, atol; int max_steps, phases, steps; } slipoc_run;

/* walking._integrate through the driver: the event position, -1 at the time limit, or
   -1 - code for a driver failure (code 1-3, cdriver.FAILURES). */
static int slipoc_wphase(slipoc_run *r, const double *x0, const double *p, double t0,
                         double t1, const slipoc_spec *sp, double omega, double *t, double *x,
                         int *ties) {
  int event, n_acc, n_rej, rec_n, code;
  code = slipoc_integrate(x0, p, t0, t1, sp->c, sp->d, sp->n, sp->rise, sp->fall,
                          0.02 / omega, 0.5 / omega, r->rtol, r->atol, r->max_steps, t, x,
                          &event, &n_acc, &n_rej, ties, NULL, 0, &rec_n);
  r->phases += 1; r->steps += n_acc;
  return code ? -1 - code : event;
}

/* A failed phase's (status, reason): its time limit (timeout: the status and reason it
   gives), a driver failure, an event. */
static void slipoc_failed(int e, const int *timeout, const int (*fail)[2], int *status,
                          int *reason) {
  if (e == -1) { *status = timeout[0]; *reason = timeout[1]; }
  else if (e < -1) { *status = %(S_INTEGRATION_FAILED)d; *reason = %(R_FAIL)d - 2 - e; }
  else { *status = fail[e][0]; *reason = fail[e][1]; }
}

/* The extras walking._event keeps are finite (the contact flags choose the legs'). */
static int slipoc_finite(const double *r) {
  int i;
  for (i = 0; i < 5; ++i) if (!isfinite(r[i])) return 0;
  if (!isfinite(r[RE]) || !isfinite(r[RE + 9]) || !isfinite(r[RE + 10])) return 0;
  for (i = 1; i < 5; ++i) if (r[5] != 0.0 && !isfinite(r[RE + i])) return 0;
  for (i = 5; i < 9; ++i) if (r[6] != 0.0 && !isfinite(r[RE + i])) return 0;
  for (i = 11; i < 14; ++i) if (r[5] != 0.0 && r[6] != 0.0 && !isfinite(r[RE + i])) return 0;
  return 1;
}

/* results.StepResult.violations: 1 when an ok step breaks an invariant. */
static int slipoc_wviolates(const double *ev, const double *scal, double l0) {
  static const int main_[4] = {0, 1, 4, 5};
  const double *td = ev + NW, *lo = ev + 4 * NW, *nx = ev + 5 * NW;
  int j;
  for (j = 0; j < 6; ++j) {
    const double *r = ev + j * NW;
    if (isnan(r[0])) continue;
    if (!slipoc_finite(r) || !(r[3] > 0.0)) return 1;
  }
  for (j = 1; j < 4; ++j) if (ev[main_[j] * NW] < ev[main_[j - 1] * NW]) return 1;
  if (td[RE + 1] > l0 * (1 + 1e-9) || td[RE + 5] > l0 * (1 + 1e-9)) return 1;
  if (!(0.0 < scal[0])) return 1;
  if (!isfinite(ev[RE]) || !isfinite(scal[2]) || !isfinite(td[RE]) || !isfinite(lo[RE]))
    return 1;
  if (!isfinite(scal[3]) || !isfinite(scal[4]) || !isfinite(nx[RE])) return 1;
  return 0;
}

/* The domain of BSLIP(...).step (slipoc.bslip): 0 inside, else the first bad column + 1
   (stiffness_update NaN: no update). */
static int slipoc_wscreen(const double *c) {
  const double B = 1e9, P = 1e-9, HALF_PI = %(HALF_PI)s, ku = c[10];
  double m = c[3], k = c[4], l0 = c[5], b = c[6], g = c[7], lmin = c[8];
  if (!slipoc_in(m, P, B)) return 4;
  if (!slipoc_in(k, P, B)) return 5;
  if (!slipoc_in(l0, P, B)) return 6;
  if (!(b >= 0.0 && isfinite(b))) return 7;
  if (!slipoc_in(g, P, B)) return 8;
  if (!(lmin > 0.0 && lmin < l0)) return 9;
  if (!slipoc_in(c[11], -B, B)) return 12;
  if (!slipoc_in(c[12], -B, B)) return 13;
  if (!slipoc_in(c[0], -B, B) || !(c[0] - c[11] > lmin && c[0] - c[11] <= l0)) return 1;
  if (!(c[1] > 0.0 && c[1] <= B)) return 2;
  if (!slipoc_in(c[2], -B, B)) return 3;
  if (!(c[9] > 0.0 && c[9] < HALF_PI)) return 10;
  if (!isnan(ku) && !slipoc_in(ku, P, B)) return 11;
  /* models.walking.damping_ratio of k and of the update */
  if (!(b / (2.0 * sqrt(m) * sqrt(k)) <= %(MAX_ZETA)s)) return 7;
  if (!isnan(ku) && !(b / (2.0 * sqrt(m) * sqrt(ku)) <= %(MAX_ZETA)s)) return 7;
  return 0;
}

/* One step (walking.step on level ground, the stiffness update from the column or the
   callback, then results.checked); see slipoc/sim/cstride_walking.py for the codes. ints = (status,
   reason, failure_phase, phases, steps); scal = (x_fore, stiffness_after_bottom, E_min,
   E_spring_hind_lo, E_lo_after); ev = NEW records of NW values (NaN: not reached). */
static void slipoc_wstep(slipoc_work *wk, const double *c, double mpt, double rtol,
                         double atol, int max_steps, slipoc_update_fn update, int *ints,
                         double *scal, double *ev) {
  double m = c[3], k = c[4], l0 = c[5], g = c[7], th = c[9], ku = c[10], hh = c[11];
  double hf = c[12], y0 = hh != 0.0 ? c[0] - hh : c[0];
  double p[%(NP)d], s[4], s_td[4], x[4], x_lo[4], rec[NW], omega, om, o2, t_max, y_td, cth;
  double t_td, t, t1, t_lo = 0.0, t_end, k_new;
  double *r_vlo = ev, *r_td = ev + NW, *r_vb = ev + 2 * NW, *r_mid = ev + 3 * NW;
  double *r_lo = ev + 4 * NW, *r_nx = ev + 5 * NW, *r_f = ev + 6 * NW;
  int ties[%(NG)d], e, i, marks = 3, comp, hit_mid, hit_vb, lifted = 0, valid;
  int status = -1, reason = 0, phase = -1;
  slipoc_run r;
  r.rtol = rtol; r.atol = atol; r.max_steps = max_steps; r.phases = 0; r.steps = 0;
  for (i = 0; i < NEW * NW; ++i) ev[i] = NAN;
  ints[0] = %(S_OK)d; ints[1] = 0; ints[2] = -1; ints[3] = 0; ints[4] = 0;
  for (i = 0; i < 5; ++i) scal[i] = NAN;
  if (slipoc_wscreen(c)) { ints[0] = %(S_BAD_INPUT)d; ints[1] = %(R_BAD_INPUT)d; return; }
  scal[1] = k;
  /* walking.time_scale */
  omega = sqrt(2.0 * k / m); o2 = sqrt(g / l0);
  if (o2 > omega) omega = o2;
  valid = isfinite(omega) && omega > 0.0 && isfinite(20.0 * %(PI)s / omega) &&
          0.02 / omega > 0.0;
  t_max = mpt > 0.0 ? mpt : valid ? 20.0 * %(PI)s / omega + 5.0 : INFINITY;
  y_td = l0 * cos(th);
  if (FEET) y_td += hf - hh;  /* the swing tip reaches the fore foot's ground */
  p[0] = m; p[1] = k; p[2] = l0; p[3] = c[6]; p[4] = g; p[%(I_XH)d] = 0.0;
  p[%(I_XF)d] = 0.0; p[%(I_CH)d] = 1.0; p[%(I_CF)d] = 0.0; p[%(I_YTD)d] = y_td; p[10] = c[8];
  if (FEET) p[%(NP)d - 1] = hf - hh;
  s[0] = 0.0; s[1] = y0; s[2] = c[1]; s[3] = c[2];
  slipoc_wevent(wk, hh, 0.0, s, p, r_vlo);
  cth = cos(th);
  if (FEET)  /* models.walking.vlo_energy at rest at the touchdown height, + m g hh */
    scal[2] = 0.5 * m * (0.0 * 0.0 + 0.0 * 0.0) + 0.5 * k * ((l0 - y_td) * (l0 - y_td)) +
              m * g * y_td + m * g * hh;
  else  /* models.walking.min_vlo_energy, + m g hh */
    scal[2] = m * g * l0 * cth + 0.5 * k * (l0 * l0) * ((1.0 - cth) * (1.0 - cth)) + m * g * hh;
  if (!valid) { status = %(S_INTEGRATION_FAILED)d; reason = %(R_NO_TIME_SCALE)d; goto done; }
  if (slipoc_lost(wk, s, p, ss1_start, %(N_SS1_START)d, &status, &reason)) {
    phase = 0; memcpy(r_f, r_vlo, NW * sizeof(double));
    goto done;
  }
  /* SS1 on the hind leg until the swing leg's tip reaches the ground (56). */
  if (FEET && y0 < y_td - 1e-12) {  /* the swing tip starts below the fore foot's ground */
    status = %(S_NO_TOUCHDOWN)d; reason = %(R_BELOW_GROUND)d;
    phase = 0; memcpy(r_f, r_vlo, NW * sizeof(double));
    goto done;
  }
  if (fabs(y0 - y_td) <= 1e-12 && c[2] <= 0.0) { t_td = 0.0; memcpy(s_td, s, sizeof s); }
  else {
    e = slipoc_wphase(&r, s, p, 0.0, t_max, &ss1, omega, &t1, x, ties);
    if (e != 0) {
      slipoc_failed(e, timeouts[0], ss1_fail, &status, &reason);
      phase = 1; slipoc_wevent(wk, hh, t1, x, p, r_f);
      goto done;
    }
    t_td = t1; memcpy(s_td, x, sizeof s_td);
  }
  p[%(I_XF)d] = s_td[0] + l0 * sin(th); p[%(I_CF)d] = 1.0;
  scal[0] = p[%(I_XF)d];
  slipoc_wevent(wk, hh, t_td, s_td, p, r_td);
  /* walking.double_stance */
  if (slipoc_lost(wk, s_td, p, ds_start, %(N_DS_START)d, &status, &reason)) {
    phase = 2; slipoc_wevent(wk, hh, t_td, s_td, p, r_f);
  } else {
    memcpy(s, s_td, sizeof s); t = t_td; t_end = t + t_max; om = omega;
    for (;;) {
      const slipoc_spec *sp = &ds_specs[marks];
      e = slipoc_wphase(&r, s, p, t, t_end, sp, om, &t1, x, ties);
      if (e < 0) {
        slipoc_failed(e, timeouts[1], ds_fail, &status, &reason);
        phase = 2; slipoc_wevent(wk, hh, t1, x, p, r_f);
        break;
      }
      comp = sp->c[e];
      hit_mid = comp == %(EV_MID)d; hit_vb = comp == %(EV_VBOTTOM)d;
      for (i = 0; i < sp->n; ++i) {
        if (ties[i] && sp->c[i] == %(EV_MID)d) hit_mid = 1;
        if (ties[i] && sp->c[i] == %(EV_VBOTTOM)d) hit_vb = 1;
      }
      if (hit_mid || hit_vb) {
        slipoc_wevent(wk, hh, t1, x, p, rec);
        if (hit_mid) { marks &= ~1; memcpy(r_mid, rec, sizeof rec); }
        if (hit_vb) {
          marks &= ~2; memcpy(r_vb, rec, sizeof rec);
          k_new = update ? update(rec) : ku;
          if (update && isnan(k_new)) {
            status = %(S_NO_LIFTOFF)d; reason = %(R_BAD_UPDATE)d;
            phase = 2; memcpy(r_f, rec, sizeof rec);
            break;
          }
          if (!isnan(k_new)) {  /* Shahbazi 2017 (63) */
            p[1] = k_new; o2 = sqrt(k_new / p[0]);
            if (o2 > om) om = o2;
          }
        }
      }
      if (comp == %(EV_MID)d || comp == %(EV_VBOTTOM)d) {
        memcpy(s, x, sizeof s); t = t1;
        continue;
      }
      if (e == 0) {
        slipoc_wevent(wk, hh, t1, x, p, r_lo); lifted = 1; t_lo = t1; memcpy(x_lo, x, sizeof x);
      } else {
        status = ds_fail[e][0]; reason = ds_fail[e][1];
        phase = 2; slipoc_wevent(wk, hh, t1, x, p, r_f);
      }
      break;
    }
  }
  scal[1] = p[1];
  if (!lifted) goto done;
  /* walking._liftoff_energies */
  scal[3] = 0.5 * p[1] * ((l0 - r_lo[RE + 1]) * (l0 - r_lo[RE + 1]));
  scal[4] = r_lo[RE] - scal[3];
  /* SS2 on the fore leg until the mass is above it (the next VLO). */
  p[%(I_CH)d] = 0.0;
  if (slipoc_lost(wk, x_lo, p, ss2_start, %(N_SS2_START)d, &status, &reason)) {
    phase = 3; slipoc_wevent(wk, hh, t_lo, x_lo, p, r_f);
    goto done;
  }
  e = slipoc_wphase(&r, x_lo, p, t_lo, t_lo + t_max, &ss2, omega, &t1, x, ties);
  if (e != 0) {
    slipoc_failed(e, timeouts[2], ss2_fail, &status, &reason);
    phase = 3; slipoc_wevent(wk, hh, t1, x, p, r_f);
    goto done;
  }
  slipoc_wevent(wk, hh, t1, x, p, r_nx);
done:
  if (status >= 0) { ints[0] = status; ints[1] = reason; ints[2] = phase; }
  else if (slipoc_wviolates(ev, scal, l0)) {
    ints[0] = %(S_INVALID_RESULT)d; ints[1] = %(R_INVARIANT)d;
  }
  ints[3] = r.phases; ints[4] = r.steps;
}

"""
)


def _named(name: str, like: ca.Function) -> ca.Function:
    """``like`` under another name: what the driver's C templates read of a step (its
    name and sizes), for the hand-written dispatcher of :data:`DISPATCH_C` that stands
    for the phases' steps (never generated itself)."""
    sx = like.sx_in()
    return ca.Function(name, sx, like.call(sx), like.name_in(), like.name_out())


#: The step and light step the phase driver calls: the phase's own
#: (:func:`phase_step`), chosen by the contact flags of ``p`` (``arg[1]``), which the
#: chain sets for each phase; a work query answers the largest of the three.
DISPATCH_C = r"""
/* ---- the phases' steps behind one name (hand-written; slipoc/sim/cstride_walking.py) ---- */
/* casadi's helpers in the generated part above are exported, so a compiler building
   position-independent code must assume another library may replace them, and keeps a
   call (spilling every register) for each x * x, |x|, fmin and fmax of the steps: hidden,
   they are inlined. The same operations, about 14 %% fewer instructions per step. */
#if defined(__GNUC__)
casadi_real casadi_sq(casadi_real x) __attribute__((visibility("hidden")));
casadi_real casadi_fabs(casadi_real x) __attribute__((visibility("hidden")));
casadi_real casadi_fmin(casadi_real x, casadi_real y) __attribute__((visibility("hidden")));
casadi_real casadi_fmax(casadi_real x, casadi_real y) __attribute__((visibility("hidden")));
#endif
static int slipoc_wphase_of(const casadi_real *p) {
  return p[%(I_CH)d] == 0.0 ? 2 : p[%(I_CF)d] == 0.0 ? 0 : 1;
}
%(ONE)s
"""
_ONE_C = r"""
int %(NAME)s(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
             int mem) {
  switch (slipoc_wphase_of(arg[1])) {
    case 0: return %(F0)s(arg, res, iw, w, mem);
    case 1: return %(F1)s(arg, res, iw, w, mem);
    default: return %(F2)s(arg, res, iw, w, mem);
  }
}

int %(NAME)s_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                  casadi_int *sz_w) {
  casadi_int s[3][4], *out[4];
  int i, j;
  out[0] = sz_arg; out[1] = sz_res; out[2] = sz_iw; out[3] = sz_w;
  %(F0)s_work(&s[0][0], &s[0][1], &s[0][2], &s[0][3]);
  %(F1)s_work(&s[1][0], &s[1][1], &s[1][2], &s[1][3]);
  %(F2)s_work(&s[2][0], &s[2][1], &s[2][2], &s[2][3]);
  for (j = 0; j < 4; ++j)
    for (*out[j] = s[0][j], i = 1; i < 3; ++i) if (s[i][j] > *out[j]) *out[j] = s[i][j];
  return 0;
}
"""


def dispatch(step: ca.Function, others: list[ca.Function]) -> tuple[str, ca.Function, ca.Function]:
    """The dispatcher's C (:data:`DISPATCH_C`) of the phases' steps and light steps of
    :func:`slipoc.sim.cstride_walking._functions` (``step``, ``others``), and the two
    Functions whose names and sizes the driver's templates take (the step, the light)."""
    steps, lights = [step, *others[2:4]], others[4:7]
    base = step.name().rsplit("_", 1)[0]
    one = _named(f"{base}_phase", steps[1])
    light = _named(f"{base}_phase_light", lights[1])
    for fn in (*steps, *lights):  # the driver's argument arrays hold every phase's
        if fn.sz_arg() > 6 or fn.sz_res() > 6:  # a slipoc bug, not a user error
            raise RuntimeError(f"{fn.name()}: more than 6 arguments or results")
    text = "".join(
        _ONE_C % {"NAME": named.name(), **{f"F{i}": g.name() for i, g in enumerate(group)}}
        for named, group in ((one, steps), (light, lights))
    )
    c = DISPATCH_C % {"I_CH": W.I_CH, "I_CF": W.I_CF, "ONE": text}
    return c, one, light


def _spec(name: str, events: list[tuple[int, int]]) -> str:
    comps, rise, fall = event_spec(events, len(W.EVENTS))
    return (
        f"static const int {name}_c[] = {{{_c_list(c for c, _ in comps)}}}, "
        f"{name}_d[] = {{{_c_list(d for _, d in comps)}}};\n"
        f"static const double {name}_rise[] = {{{_c_list(map(float, rise))}}}, "
        f"{name}_fall[] = {{{_c_list(map(float, fall))}}};\n"
    )


def _struct(name: str, n: int) -> str:
    return f"{{{name}_c, {name}_d, {name}_rise, {name}_fall, {n}}}"


def tables(status_codes: Sequence[str], reasons: Sequence[str]) -> str:
    """The C tables of :data:`~slipoc.sim.cstride_walking_c.STEP_C` from
    :mod:`slipoc.sim.walking`'s: the phases' event specs (double stance with each subset
    of its marks, by bit: 1 the midpoint, 2 the virtual bottom), the start checks, the
    failures by event position and the time limits' statuses, in the codes of
    ``status_codes`` and ``reasons`` (:mod:`slipoc.sim.cstride_walking`'s)."""
    mid, vb = S._DS_MARKS
    ds = {0: S._DS, 1: S._DS + [mid], 2: S._DS + [vb], 3: S._DS + [mid, vb]}
    text = _spec("ss1", S._SS1) + _spec("ss2", S._SS2)
    text += "".join(_spec(f"ds{b}", spec) for b, spec in ds.items())
    text += f"static const slipoc_spec ss1 = {_struct('ss1', len(S._SS1))};\n"
    text += f"static const slipoc_spec ss2 = {_struct('ss2', len(S._SS2))};\n"
    structs = ", ".join(_struct(f"ds{b}", len(spec)) for b, spec in ds.items())
    text += f"static const slipoc_spec ds_specs[4] = {{{structs}}};\n"
    for name, checks in (("ss1", W.SS1_START), ("ds", W.DS_START), ("ss2", W.SS2_START)):
        rows = ", ".join(
            f"{{{W.EVENTS.index(c.event)}, {c.sign}, {int(c.slack)}, "
            f"{status_codes.index(c.status)}, {reasons.index(c.reason)}}}"
            for c in checks
        )
        text += f"static const slipoc_check {name}_start[] = {{{rows}}};\n"
    for name, fails, n in (
        ("ss1", S._SS1_FAIL, len(S._SS1)),
        ("ds", S._DS_FAIL, len(S._DS)),
        ("ss2", S._SS2_FAIL, len(S._SS2)),
    ):
        rows = ", ".join(
            "{-1, -1}"
            if k not in fails
            else f"{{{status_codes.index(fails[k][0])}, {reasons.index(fails[k][1])}}}"
            for k in range(n)
        )
        text += f"static const int {name}_fail[][2] = {{{rows}}};\n"
    rows = ", ".join(f"{{{status_codes.index(s)}, {reasons.index(r)}}}" for s, r in S._TIMEOUTS)
    return text + f"static const int timeouts[3][2] = {{{rows}}};\n"
