"""The C text of :mod:`slipoc.sim.cstride`: the whole running stride, hand-written.

Kept apart from the Python that loads it so that each reads on its own; the C follows
:func:`slipoc.sim.running.stride` statement by statement (see there for the why of
each step) and calls the phase driver :data:`slipoc.sim.cdriver.DRIVER_C` compiled
into the same library. ``%(NAME)s`` fields are filled by :mod:`slipoc.sim.cstride`.
"""

from __future__ import annotations

#: What the running and the walking stride share: the generated Functions' work arrays
#: (``%(IW)d``, ``%(W)d``, checked by ``%(WORK_CHECKS)s``), one call through them, an
#: interval test.
WORK_C = r"""
#include <math.h>
#include <string.h>

typedef int (*slipoc_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

/* Work arrays of the generated Functions, on the caller's stack (no static state: the
   entry point may run in several threads at once; sizes checked at entry). */
typedef struct { casadi_int iw[%(IW)d]; casadi_real w[%(W)d]; } slipoc_work;

static void slipoc_call(slipoc_work *wk, slipoc_fn f, const double **arg, double **res) {
  f(arg, res, wk->iw, wk->w, 0);
}

static int slipoc_in(double v, double lo, double hi) { return v >= lo && v <= hi; }

/* Work sizes of every generated Function used, checked against the fixed arrays. */
static int slipoc_fits(void) {
  casadi_int a, r, iw, w;
  %(WORK_CHECKS)s
  return 1;
}
"""

STRIDE_C = (
    WORK_C
    + r"""
/* ---- slipoc running stride (hand-written; see slipoc/sim/cstride.py) ---- */
#define NV 12   /* event record: t x y dx dy r theta rdot thetadot E E_spring leg_force */
#define NEV 5   /* records: touchdown bottom liftoff apex failure_state */
#define NC 12   /* case: apex_height apex_speed params(6) inputs(4) */

/* running._event: the record of stance state xs (cart overrides its Cartesian state). */
static void slipoc_event(slipoc_work *wk, double t, const double *xs, const double *p,
                         double fx, double fy, const double *cart, double *out) {
  double c4[4], en, sp, fo, grf[2];
  const double *arg[4] = {xs, p, &fx, &fy};
  double *res[5] = {c4, &en, &sp, &fo, grf};
  slipoc_call(wk, %(EVENT_STATE)s, arg, res);
  if (cart) memcpy(c4, cart, sizeof c4);
  out[0] = t; memcpy(out + 1, c4, sizeof c4); memcpy(out + 5, xs, 4 * sizeof(double));
  out[9] = en; out[10] = sp; out[11] = fo;
}

/* Python's float ** 2 is libm's pow(x, 2.0), which is not always x * x (1 ulp apart on 31 of
   seed000's strides); the compiler would turn a direct pow(x, 2.0) into x * x, so the call
   goes through a pointer it cannot see through. */
static double (*volatile slipoc_pow)(double, double) = pow;

/* models.running.mechanical_energy of a flight state (x, y, dx, 0), same operations (Python
   floats: ** is pow). */
static double slipoc_flight_energy(const double *p, double y, double dx) {
  return 0.5 * p[0] * (slipoc_pow(dx, 2.0) + slipoc_pow(0.0, 2.0)) + p[0] * p[4] * y +
         0.5 * p[1] * slipoc_pow(0.0, 2.0);
}

/* The domain of SLIP(...).stride (slipoc.slip): 0 inside, else the first bad column + 1. */
static int slipoc_screen(const double *c) {
  const double B = 1e9, P = 1e-9, HALF_PI = %(HALF_PI)s;
  double m = c[2], k = c[3], l0 = c[4], b = c[5], g = c[6], rmin = c[7], kd = c[9];
  if (!(c[0] > 0.0 && c[0] <= B)) return 1;
  if (!slipoc_in(c[1], 0.0, B)) return 2;
  if (!slipoc_in(m, P, B)) return 3;
  if (!slipoc_in(k, P, B)) return 4;
  if (!slipoc_in(l0, P, B)) return 5;
  if (!slipoc_in(b, 0.0, B)) return 6;
  if (!slipoc_in(g, P, B)) return 7;
  if (!(rmin > 0.0 && rmin < l0)) return 8;
  if (!(c[8] > -HALF_PI && c[8] < HALF_PI)) return 9;
  if (!slipoc_in(kd, P, B)) return 10;
  if (!(c[10] > rmin && c[10] <= l0)) return 11;
  if (!slipoc_in(c[11], -B, B)) return 12;
  if (b / (2.0 * sqrt(m * k)) > %(MAX_ZETA)s || b / (2.0 * sqrt(m * kd)) > %(MAX_ZETA)s)
    return 6;
  return 0;
}

static const int comp_c[] = {%(COMP_C)s}, comp_d[] = {%(COMP_D)s};
static const double comp_rise[] = {%(COMP_RISE)s}, comp_fall[] = {%(COMP_FALL)s};
static const double comp_fall_hop[] = {%(COMP_FALL_HOP)s};
static const int dec_c[] = {%(DEC_C)s}, dec_d[] = {%(DEC_D)s};
static const double dec_rise[] = {%(DEC_RISE)s}, dec_fall[] = {%(DEC_FALL)s};
static const double dec_fall_hop[] = {%(DEC_FALL_HOP)s};
/* Failure (status, reason) by event position: compression, decompression (-1: none). */
static const int comp_fail[][2] = {{-1, -1}, {%(S_FELL)d, 4}, {%(S_LEG_COLLAPSED)d, 5},
                                   {%(S_BACKWARD)d, 6}};
static const int dec_fail[][2] = {{-1, -1}, {-1, -1}, {%(S_NO_LIFTOFF)d, 7},
                                  {%(S_FELL)d, 8}, {%(S_LEG_COLLAPSED)d, 9}, {%(S_BACKWARD)d, 10}};

/* results.StrideResult.violations: 1 when an ok stride breaks an invariant. */
static int slipoc_violates(const double *ev, const double *start, double st, double e0,
                           double theta, double l0) {
  const double *td = ev, *lo = ev + 2 * NV;
  int i, j, hop;
  static const int used[4][NV] = {{1,1,1,1,1,1,1,1,1,1,1,1}, {1,1,1,1,1,1,1,1,1,1,1,1},
                                  {1,1,1,1,1,1,1,1,1,1,1,1}, {1,1,1,1,1,0,0,0,0,1,0,0}};
  for (i = 0; i < 6; ++i) if (!isfinite(start[i])) return 1;
  for (j = 0; j < 4; ++j)
    for (i = 0; i < NV; ++i) if (used[j][i] && !isfinite(ev[j * NV + i])) return 1;
  if (td[0] < start[0]) return 1;
  for (j = 1; j < 4; ++j) if (ev[j * NV] < ev[(j - 1) * NV]) return 1;
  hop = td[3] == 0.0 && theta == 0.0;
  if (td[3] < 0.0) return 1;
  for (j = 1; j < 4; ++j) {
    double dx = ev[j * NV + 3];
    if (hop ? fabs(dx) > 1e-12 : !(dx > 0.0)) return 1;
  }
  if (!(lo[4] > 0.0)) return 1;
  if (td[5] > l0 * (1 + 1e-9)) return 1;
  if (!(st > 0.0)) return 1;
  /* energies: E_apex0, E_td, E_lo, E_spring_lo, E_lo_body, E_apex */
  if (!isfinite(e0) || !isfinite(lo[9] - lo[10])) return 1;
  return 0;
}

/* One stride (running.stride, then results.checked); see slipoc/sim/cstride.py for the
   codes. ints = (status, reason, liftoff_by, steps); scal = (stance_time, foot_x,
   E_apex0, gap); ev = NEV records of NV values (NaN: not reached). */
static void slipoc_stride(slipoc_work *wk, const double *c, double mst, double rtol,
                          double atol, int max_steps, int *ints, double *scal, double *ev) {
  double ya = c[0], va = c[1], theta = c[8], kd = c[9], r_lo = c[10], hg = c[11];
  const double *params = c + 2, *inputs = c + 8;
  double m = params[0], k = params[1], p[7], pc[7], td[7], xs_td[4], x_m[4], gv[6];
  double omega, t_max, h0, h_max, gap, t_td, foot_x, start[6], cart[4];
  double t_c, x_c[4], t_d, x_d[4], *rec_td = ev, *rec_b = ev + NV, *rec_lo = ev + 2 * NV;
  double *rec_ap = ev + 3 * NV, *rec_f = ev + 4 * NV, ap[4], lo_c[4];
  int i, code, event, n_acc, n_rej, rec_n, ties[6], motion, status = -1, reason = 0, it;
  const double *arg[4];
  double *res[2];
  for (i = 0; i < NEV * NV; ++i) ev[i] = NAN;
  ints[0] = %(S_OK)d; ints[1] = 0; ints[2] = -1; ints[3] = 0;
  scal[0] = NAN; scal[1] = NAN; scal[2] = NAN; scal[3] = NAN;
  if (slipoc_screen(c)) { ints[0] = %(S_BAD_INPUT)d; ints[1] = 17; return; }
  omega = sqrt((kd > k ? kd : k) / m);
  t_max = mst > 0.0 ? mst : 20.0 * %(PI)s / sqrt((kd < k ? kd : k) / m) + 10.0;
  p[0] = params[0]; p[1] = params[1]; p[2] = params[2]; p[3] = params[3]; p[4] = params[4];
  p[5] = r_lo; p[6] = params[5];
  start[0] = 0.0; start[1] = 0.0; start[2] = ya; start[3] = va; start[4] = 0.0;
  start[5] = slipoc_flight_energy(p, ya, va);
  scal[2] = start[5];
  h0 = 0.02 / omega; h_max = 0.5 / omega;
  arg[0] = &ya; arg[1] = &va; arg[2] = params; arg[3] = inputs;
  res[0] = td; res[1] = xs_td;
  slipoc_call(wk, %(TOUCHDOWN)s, arg, res);
  gap = td[0]; t_td = td[1]; foot_x = td[6];
  scal[3] = gap;
  /* models.running.forward_motion_at_touchdown: 0 monitor, 1 backward, 2 hop */
  motion = (va < 0.0 || (va == 0.0 && theta > 0.0)) ? 1 : (va == 0.0 && theta == 0.0) ? 2 : 0;
  /* models.running.stride_status, stages 1-3 */
  if (gap < 0.0) {
    ints[0] = %(S_NO_TOUCHDOWN)d; ints[1] = 1;
    memcpy(rec_f, start, 5 * sizeof(double)); rec_f[9] = start[5];
    return;
  }
  scal[1] = foot_x;
  cart[0] = td[2]; cart[1] = td[3]; cart[2] = td[4]; cart[3] = td[5];
  slipoc_event(wk, t_td, xs_td, p, foot_x, hg, cart, rec_td);
  if (xs_td[2] >= 0.0) { status = %(S_NO_TOUCHDOWN)d; reason = 2; }
  else if (motion == 1) { status = %(S_BACKWARD)d; reason = 3; }
  if (status >= 0) {
    ints[0] = status; ints[1] = reason; memcpy(rec_f, rec_td, NV * sizeof(double));
    return;
  }
  memcpy(x_m, xs_td, sizeof x_m);
  if (motion == 0) { /* running._match_forward_speed */
    arg[0] = x_m; arg[1] = p; res[0] = gv;
    for (it = 0; it < 256; ++it) {
      slipoc_call(wk, %(EVENTS)s, arg, res);
      if (va > 0.0 ? gv[%(EV_DX)d] > 0.0 : gv[%(EV_DX)d] >= 0.0) break;
      x_m[3] = nextafter(x_m[3], -INFINITY);
    }
  }
  /* Compression: touchdown to bottom. */
  code = slipoc_integrate(x_m, p, t_td, t_td + t_max, comp_c, comp_d, motion == 0 ? 4 : 3,
                          comp_rise, motion == 0 ? comp_fall : comp_fall_hop, h0, h_max, rtol,
                          atol, max_steps, &t_c, x_c, &event, &n_acc, &n_rej, ties, NULL, 0,
                          &rec_n);
  ints[3] = n_acc;
  if (code != 0 || event != 0) {
    if (code != 0) { status = %(S_INTEGRATION_FAILED)d; reason = 11 + code; }
    else if (event < 0) { status = %(S_NO_LIFTOFF)d; reason = 11; }
    else { status = comp_fail[event][0]; reason = comp_fail[event][1]; }
    ints[0] = status; ints[1] = reason;
    slipoc_event(wk, t_c, x_c, p, foot_x, hg, NULL, rec_f);
    return;
  }
  slipoc_event(wk, t_c, x_c, p, foot_x, hg, NULL, rec_b);
  memcpy(pc, p, sizeof pc);
  p[1] = kd;
  if (x_c[0] >= r_lo) { /* liftoff at the bottom: rdot = 0 by definition */
    x_c[2] = 0.0;
    slipoc_event(wk, t_c, x_c, pc, foot_x, hg, NULL, rec_b);
    t_d = t_c; memcpy(x_d, x_c, sizeof x_d); event = 1; n_acc = 0;
  } else {
    code = slipoc_integrate(x_c, p, t_c, t_c + t_max, dec_c, dec_d, motion == 0 ? 6 : 5,
                            dec_rise, motion == 0 ? dec_fall : dec_fall_hop, h0, h_max, rtol,
                            atol, max_steps, &t_d, x_d, &event, &n_acc, &n_rej, ties, NULL, 0,
                            &rec_n);
    if (code != 0) event = -2 - code;
  }
  ints[3] += n_acc;
  if (event != 0 && event != 1) {
    if (event <= -3) { status = %(S_INTEGRATION_FAILED)d; reason = 11 + (-2 - event); }
    else if (event < 0) { status = %(S_NO_LIFTOFF)d; reason = 11; }
    else { status = dec_fail[event][0]; reason = dec_fail[event][1]; }
    ints[0] = status; ints[1] = reason;
    slipoc_event(wk, t_d, x_d, p, foot_x, hg, NULL, rec_f);
    return;
  }
  ints[2] = event;
  slipoc_event(wk, t_d, x_d, p, foot_x, hg, NULL, rec_lo);
  scal[0] = t_d - t_td;
  if (rec_lo[4] <= 0.0) {
    ints[0] = %(S_NO_FLIGHT)d; ints[1] = 15; memcpy(rec_f, rec_lo, NV * sizeof(double));
    return;
  }
  lo_c[0] = rec_lo[1]; lo_c[1] = rec_lo[2]; lo_c[2] = rec_lo[3]; lo_c[3] = rec_lo[4];
  arg[0] = lo_c; arg[1] = p; res[0] = ap;
  slipoc_call(wk, %(APEX)s, arg, res);
  rec_ap[0] = rec_lo[0] + ap[0]; rec_ap[1] = ap[1]; rec_ap[2] = ap[2]; rec_ap[3] = ap[3];
  rec_ap[4] = 0.0; rec_ap[9] = slipoc_flight_energy(p, ap[2], ap[3]);
  if (slipoc_violates(ev, start, scal[0], start[5], theta, params[2])) {
    ints[0] = %(S_INVALID_RESULT)d; ints[1] = 16;
  }
}

"""
)

#: The batch entry point of a chain (filled by :func:`slipoc.sim.cbatch.entry_source`): every
#: case through the chain's one-case function, each on its rows of the arrays.
ENTRY_C = r"""
/* The batch entry point: n cases of %(NCASE)s values each (see slipoc/sim/%(MODULE)s.py).
   Returns 0, or -1 when a generated Function needs more work memory than reserved. */
int slipoc_%(NAME)s_batch(int n, const double *cases, double %(LIMIT)s, double rtol,
    double atol, int max_steps%(EXTRA_PARAM)s, int *ints, double *scal, double *ev) {
  int i;
  slipoc_work wk;
  if (!slipoc_fits()) return -1;
  for (i = 0; i < n; ++i)
    slipoc_%(ONE)s(&wk, cases + (size_t)i * %(NCASE)s, %(LIMIT)s, rtol, atol,
        max_steps%(EXTRA_ARG)s, ints + (size_t)i * %(NINTS)d, scal + (size_t)i * %(NSCAL)d,
        ev + (size_t)i * %(NEV)s);
  return 0;
}
"""
