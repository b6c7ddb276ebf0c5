"""The C text of :mod:`slipoc.sim.cstride_actuated`: the actuated SLIP's ZOH run, hand-written.

Kept apart from the Python that loads it so that each reads on its own. The C follows
``slipoc.sim.actuated._Run`` in ``mode="zoh"`` with the vertical-force take-off (Chen 2020
S_TO) statement by statement: see there for the why of each step (the sampling instants
landed on, the ties found over a short backward step, the components ignored for
``_HOP`` after they fired, an input jump that crosses a condition firing it at the sampling
instant). It calls two phase drivers (:data:`slipoc.sim.cdriver.DRIVER_C`, suffixed
``_st`` and ``_fl``) compiled into the same library. ``%(NAME)s`` fields are filled by
:mod:`slipoc.sim.cstride_actuated`.
"""

from __future__ import annotations

#: The run's state, its settings and its entry points: the header a C program includes
#: (``slipoc_actuated.h``) and the library's own C starts with.
HEADER_C = r"""
#ifndef SLIPOC_ACTUATED_H
#define SLIPOC_ACTUATED_H
/* The actuated SLIP (Chen 2020 (2)) under sampled laws (ZOH), from C: see
   slipoc/sim/cstride_actuated.py and docs/codegen.md. */
#define SLIPOC_ACT_NSC %(NSC)d  /* the stance plan's size (the stance law's c) */
#define SLIPOC_ACT_NFC %(NFC)d  /* the flight plan's size (the flight law's c) */

/* Settings (slipoc_actuated_begin's cfg, SI units): m k l0 g w_max collapse_length
   control_period replan_period t_final rtol atol max_steps max_events. */
#define SLIPOC_ACT_NCFG 13

/* Return codes of slipoc_actuated_begin / _next_apex (cstride_actuated.STATUS_CODES). */
%(CODES)s

/* One run; the caller owns it (static or on its stack: nothing is allocated). */
typedef struct {
  double P[%(NP)d], period, replan, t_final, rtol, atol, h0, h_max;
  int max_steps, max_events;
  int kind, started, status, n_events, n_excl, excl[3];
  double t, t0, x[6], p[%(NP)d + 4], t_next, hop_end, foot;
  double t_upd[2], cs[SLIPOC_ACT_NSC], cf[SLIPOC_ACT_NFC];
  double t_td, t_to;
  double steps, rejected, plans[2], plans_failed[2], samples;
} slipoc_actuated;

/* Check cfg, xf0 (Chen 2020's flight state y ydot z zdot theta_s at an apex) and foot_x;
   0, or SLIPOC_ACT_BAD_INPUT. */
int slipoc_actuated_begin(slipoc_actuated *r, const double *cfg, const double *xf0,
                          double foot_x);
/* Run to the next apex: 0 there, with out = t x y dx dy theta_s (slipoc's world frame,
   theta_s Chen 2020's), the stride's touchdown and take-off times and the flight plan
   (SLIPOC_ACT_NFC values; 8 + SLIPOC_ACT_NFC in all); else the final status. */
int slipoc_actuated_next_apex(slipoc_actuated *r, double *out);
/* The counters: accepted and rejected steps, stance plans, stance plans whose status was
   not 0, flight plans, flight plans whose status was not 0, ZOH samples, events. */
void slipoc_actuated_stats(const slipoc_actuated *r, double *out);
size_t slipoc_actuated_size(void);

/* A batch: n runs of n_strides strides under cfg, from starts (n x 5, as xf0) with the
   stance feet so far at foot_x (n values; NULL: 0), each run begun afresh (its plans the
   initial ones). Per case: status (0: all n_strides apexes, else the final status or
   SLIPOC_ACT_BAD_INPUT), n_apex (apexes reached), apex (n_strides rows of next_apex's out,
   8 + SLIPOC_ACT_NFC values; NaN past the last reached) and stats (8 counters).
   work: slipoc_actuated_work_size() bytes for the laws' work arrays, aligned for a double
   (NULL: on the stack, as next_apex). Returns 0, or -1 for n < 0 or n_strides < 1. */
int slipoc_actuated_batch(int n, const double *cfg, const double *starts, const double *foot_x,
                          int n_strides, void *work, int *status, int *n_apex, double *apex,
                          double *stats);
size_t slipoc_actuated_work_size(void);
#endif
"""

RUN_C = r"""
/* ---- slipoc actuated ZOH run (hand-written; see slipoc/sim/cstride_actuated.py) ---- */
#include <limits.h>
#include <math.h>
#include <string.h>

#define ACT_NP %(NP)d
#define ACT_HOP 1e-7
enum { V_NONE, V_CROSSED, V_APEX, V_TRANSITION, V_END };

typedef int (*act_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

/* Work arrays of the generated Functions called here (their largest sizes). */
typedef struct {
  casadi_int iw[%(IW)d];
  casadi_real w[%(W)d];
  const casadi_real *arg[%(N_ARG)d];
  casadi_real *res[%(N_RES)d];
} act_work;

static void act_call(act_work *wk, act_fn f, const double **a, int na, double **r, int nr) {
  int i;
  for (i = 0; i < na; ++i) wk->arg[i] = a[i];
  for (i = 0; i < nr; ++i) wk->res[i] = r[i];
  f(wk->arg, wk->res, wk->iw, wk->w, 0);
}

static const int act_nx[2] = {5, 6}, act_ng[2] = {%(NG_ST)d, %(NG_FL)d}, act_nu[2] = {2, 1};
/* The watched components and directions of each phase (_Run.comps). */
static const int act_comp[2][3] = {{%(ST_C)s}, {%(FL_C)s}};
static const int act_dir[2][3] = {{%(ST_D)s}, {%(FL_D)s}};
static const act_fn act_events[2] = {%(EV_ST)s, %(EV_FL)s};
static const act_fn act_view[2] = {%(VIEW_ST)s, %(VIEW_FL)s};
static const act_fn act_step[2] = {%(STEP_ST)s, %(STEP_FL)s};

static void act_finish(slipoc_actuated *r, int status) {
  if (r->status < 0) r->status = status;
}

/* _Run._record: one more event (the state is not kept: the caller reads the apexes). */
static void act_record(slipoc_actuated *r) {
  r->n_events += 1;
  if (r->n_events > r->max_events) act_finish(r, %(S_TOO_MANY_EVENTS)d);
}

static void act_fail(slipoc_actuated *r, int status) {
  act_finish(r, status);
  act_record(r);
}

static void act_g(act_work *wk, slipoc_actuated *r, const double *x, double *g) {
  const double *a[2] = {x, r->p};
  double *o[1] = {g};
  act_call(wk, act_events[r->kind], a, 2, o, 1);
}

static const act_fn act_update[2] = {%(STANCE_UPDATE)s, %(FLIGHT_UPDATE)s};
static const act_fn act_law[2] = {%(STANCE_LAW)s, %(FLIGHT_LAW)s};
static const int act_nc[2] = {SLIPOC_ACT_NSC, SLIPOC_ACT_NFC};
static const double act_c0[2][%(NC_MAX)d] = {{%(STANCE_C0)s}, {%(FLIGHT_C0)s}};

/* _Law.block in ZOH: the law's inputs at t held from here (the block of the poly0 kit),
   the next sampling instant. The phase's plan is updated as ScheduledLaw.__call__ does (at
   the phase start and when the re-plan period has passed). 1: a non-finite input. */
static int act_sample(act_work *wk, slipoc_actuated *r, double t) {
  int k = r->kind, i, nc = act_nc[k];
  double view[16], u[2], cnew[%(NC_MAX)d], st, start, tt = t, kk, *c = k ? r->cf : r->cs;
  const double *a[4];
  double *o[2];
  r->samples += 1.0;  /* counted before the law may fail (_Run: control_samples) */
  a[0] = r->x; a[1] = r->p; o[0] = view;
  act_call(wk, act_view[k], a, 2, o, 1);
  if (view[0] == 0.0 || t >= r->t_upd[k] - 1e-12) {
    start = view[0] == 0.0 ? 1.0 : 0.0;
    a[0] = &tt; a[1] = view; a[2] = c; a[3] = &start; o[0] = cnew; o[1] = &st;
    act_call(wk, act_update[k], a, 4, o, 2);
    memcpy(c, cnew, nc * sizeof(double));
    r->t_upd[k] = t + r->replan;
    r->plans[k] += 1.0;
    if (st != 0.0) r->plans_failed[k] += 1.0;
  }
  for (i = 0; i < nc; ++i) if (!isfinite(c[i])) return 1;
  a[0] = &tt; a[1] = view; a[2] = c; o[0] = u;
  act_call(wk, act_law[k], a, 3, o, 1);
  for (i = 0; i < act_nu[k]; ++i) if (!isfinite(u[i])) return 1;
  for (i = 0; i < act_nu[k]; ++i) { r->p[ACT_NP + 2 * i] = 0.0; r->p[ACT_NP + 2 * i + 1] = u[i]; }
  kk = nearbyint((t - r->t0) / r->period);  /* Python's round: half to even */
  r->t_next = r->t0 + (kk + 1.0) * r->period;
  return 0;
}

/* _Run._phase up to its loop: 1 when the run ended there. */
static int act_phase_start(act_work *wk, slipoc_actuated *r, int kind, const double *x,
                           double t, double foot) {
  int failed, i;
  r->kind = kind; r->t = t; r->t0 = t; r->foot = foot;
  memcpy(r->x, x, act_nx[kind] * sizeof(double));
  memcpy(r->p, r->P, sizeof r->P);
  for (i = 0; i < 4; ++i) r->p[ACT_NP + i] = 0.0;
  r->p[%(I_FOOT)d] = foot; r->p[%(I_T0)d] = t; r->p[%(I_TPLAN)d] = INFINITY;
  failed = act_sample(wk, r, t);
  act_record(r);  /* the event the phase starts with: start, touchdown or take-off */
  if (failed) { act_fail(r, %(S_CONTROL_FAILED)d); return 1; }
  if (r->status >= 0) return 1;
  r->n_excl = 0; r->hop_end = -INFINITY;
  return 0;
}

/* slipoc.sim.actuated._crossed: the active components crossing from g_a to g_b. */
static int act_crossed(const int *ac, const int *ad, int n, const double *g_a,
                       const double *g_b, int fired, int *out) {
  int m = 0, j, c, d, down, up;
  if (fired >= 0) out[m++] = fired;
  for (j = 0; j < n; ++j) {
    c = ac[j]; d = ad[j];
    down = g_a[c] > 0.0 && 0.0 >= g_b[c];
    up = g_a[c] < 0.0 && 0.0 <= g_b[c];
    if (c != fired && ((d <= 0 && down) || (d >= 0 && up))) out[m++] = c;
  }
  return m;
}

static int act_has(const int *cr, int n, int c) {
  int j;
  for (j = 0; j < n; ++j) if (cr[j] == c) return 1;
  return 0;
}

/* _Run._handle (vertical-force take-off). */
static int act_handle(act_work *wk, slipoc_actuated *r, const int *cr, int n) {
  double g[8], zdot;
  if (r->kind == 1) {
    zdot = r->x[3];
    if (act_has(cr, n, %(EV_FALL)d)) { act_fail(r, %(S_FELL)d); return V_END; }
    if (act_has(cr, n, %(EV_TD)d) && zdot < 0.0) return V_TRANSITION;
    if (act_has(cr, n, %(EV_APEX)d)) { act_record(r); return V_APEX; }
    return V_CROSSED;
  }
  act_g(wk, r, r->x, g);
  zdot = g[%(EV_ZDOT)d];
  if (act_has(cr, n, %(EV_HEIGHT)d)) { act_fail(r, %(S_FELL)d); return V_END; }
  if (act_has(cr, n, %(EV_COLLAPSE)d)) { act_fail(r, %(S_LEG_COLLAPSED)d); return V_END; }
  if (act_has(cr, n, %(EV_VERTICAL)d) && zdot > 0.0) return V_TRANSITION;
  return V_CROSSED;
}

static int act_integrate(slipoc_actuated *r, const int *ac, const int *ad, int n_act,
                         const double *rise, const double *fall, double t_end, double h0,
                         double *t_out, double *x_out, int *event, int *n_acc, int *n_rej) {
  int ties[8], rec_n;
  if (r->kind == 0)
    return slipoc_integrate_st(r->x, r->p, r->t, t_end, ac, ad, n_act, rise, fall, h0, r->h_max,
                               r->rtol, r->atol, r->max_steps, t_out, x_out, event, n_acc,
                               n_rej, ties, NULL, 0, &rec_n);
  return slipoc_integrate_fl(r->x, r->p, r->t, t_end, ac, ad, n_act, rise, fall, h0, r->h_max,
                             r->rtol, r->atol, r->max_steps, t_out, x_out, event, n_acc, n_rej,
                             ties, NULL, 0, &rec_n);
}

/* One pass of _Run._phase's loop: V_NONE (go on), V_APEX (at an apex), V_END (the run
   ended) or V_TRANSITION (the phase ended at r->t, r->x). */
static int act_segment(act_work *wk, slipoc_actuated *r) {
  int k = r->kind, ng = act_ng[k], j, n_act = 0, ac[3], ad[3], code, event, n_acc, n_rej;
  int cr[4], n_cr = 0, verdict = V_NONE;
  double rise[8], fall[8], t_end, h0, t_out, x_out[6], xb[6], g_a[8], g_b[8], err, gd[8];
  double first[9], g0[8], h, tol[2] = {0.0, 0.0};
  t_end = r->t_final;
  if (r->p[%(I_TPLAN)d] < t_end) t_end = r->p[%(I_TPLAN)d];
  if (r->t_next < t_end) t_end = r->t_next;
  if (r->n_excl && r->hop_end < t_end) t_end = r->hop_end;
  for (j = 0; j < ng; ++j) { rise[j] = 0.0; fall[j] = 0.0; }
  for (j = 0; j < 3; ++j) {
    int c = act_comp[k][j];
    if (act_has(r->excl, r->n_excl, c)) continue;
    ac[n_act] = c; ad[n_act] = act_dir[k][j]; ++n_act;
    rise[c] = act_dir[k][j] >= 0; fall[c] = act_dir[k][j] <= 0;
  }
  h0 = t_end - r->t > 1e-12 ? t_end - r->t : 1e-12;
  h0 = r->h0 < h0 ? r->h0 : h0;
  code = act_integrate(r, ac, ad, n_act, rise, fall, t_end, h0, &t_out, x_out, &event, &n_acc,
                       &n_rej);
  r->steps += n_acc; r->rejected += n_rej;
  memcpy(r->x, x_out, act_nx[k] * sizeof(double));
  if (code != 0) { r->t = t_out; act_fail(r, %(S_INTEGRATION_FAILED)d); return V_END; }
  if (event >= 0) {
    const double *a[6];
    double *o[6];
    r->t = t_out;
    /* the ties: the events over a short backward step (Stepper.partial_step) */
    h = -(ACT_HOP * 1e-2);
    a[0] = r->x; a[1] = r->p; a[2] = &h; a[3] = tol; a[4] = rise; a[5] = fall;
    o[0] = xb; o[1] = &err; o[2] = g_a; o[3] = gd; o[4] = first; o[5] = g0;
    act_call(wk, act_step[k], a, 6, o, 6);
    act_g(wk, r, xb, g_a);
    act_g(wk, r, r->x, g_b);
    n_cr = act_crossed(ac, ad, n_act, g_a, g_b, ac[event], cr);
    verdict = act_handle(wk, r, cr, n_cr);
  } else {
    r->t = t_end;
    if (r->t >= r->t_final) { act_fail(r, %(S_T_FINAL)d); return V_END; }
    if (r->n_excl && r->t >= r->hop_end) r->n_excl = 0;
    if (r->t >= r->t_next) {
      act_g(wk, r, r->x, g_a);
      if (act_sample(wk, r, r->t)) { act_fail(r, %(S_CONTROL_FAILED)d); return V_END; }
      act_g(wk, r, r->x, g_b);
      n_cr = act_crossed(ac, ad, n_act, g_a, g_b, -1, cr);
      if (n_cr) verdict = act_handle(wk, r, cr, n_cr);
    }
  }
  if (r->status >= 0) return V_END;
  if (verdict == V_TRANSITION) return V_TRANSITION;
  if (verdict == V_CROSSED || verdict == V_APEX) {
    memcpy(r->excl, cr, n_cr * sizeof(int));
    r->n_excl = n_cr; r->hop_end = r->t + ACT_HOP;
  }
  return verdict == V_APEX ? V_APEX : V_NONE;
}

/* The phase change of _Run.run: touchdown (the foot where the swing leg met the ground)
   or take-off. 1 when the run ended there. */
static int act_transition(act_work *wk, slipoc_actuated *r) {
  double aux[16], xn[6], foot;
  const double *a[2];
  double *o[1];
  if (r->kind == 1) {
    a[0] = r->x; a[1] = r->p; o[0] = aux;
    act_call(wk, %(AUX_FL)s, a, 2, o, 1);
    foot = aux[%(I_FOOT_Y)d];
    a[0] = r->x; a[1] = &foot; o[0] = xn;
    act_call(wk, %(TO_STANCE)s, a, 2, o, 1);
    xn[4] = r->t; r->t_td = r->t;
    return act_phase_start(wk, r, 0, xn, r->t, foot);
  }
  foot = r->foot;
  a[0] = r->x; a[1] = &foot; o[0] = xn;
  act_call(wk, %(TO_FLIGHT)s, a, 2, o, 1);
  xn[5] = r->t; r->t_to = r->t;
  return act_phase_start(wk, r, 1, xn, r->t, foot);
}

size_t slipoc_actuated_size(void) { return sizeof(slipoc_actuated); }

int slipoc_actuated_begin(slipoc_actuated *r, const double *cfg, const double *xf0,
                          double foot_x) {
  int i, ok = 1;
  memset(r, 0, sizeof *r);
  r->status = %(S_BAD_INPUT)d;
  /* positive settings, finite but for the re-plan period (inf: at the touchdown only) */
  for (i = 0; i < SLIPOC_ACT_NCFG; ++i) ok = ok && cfg[i] > 0.0 && (i == 7 || isfinite(cfg[i]));
  /* the step and event limits: whole numbers an int holds (a cast of 1e10 is undefined) */
  for (i = 11; i < 13; ++i)
    ok = ok && cfg[i] >= 1.0 && cfg[i] <= INT_MAX && cfg[i] == floor(cfg[i]);
  for (i = 0; i < 5; ++i) ok = ok && isfinite(xf0[i]);
  ok = ok && isfinite(foot_x) && cfg[5] < cfg[2] && xf0[2] > 0.0;
  if (!ok) return %(S_BAD_INPUT)d;
  for (i = 0; i < 6; ++i) r->P[i] = cfg[i];
  r->period = cfg[6]; r->replan = cfg[7]; r->t_final = cfg[8]; r->rtol = cfg[9];
  r->atol = cfg[10]; r->max_steps = (int)cfg[11]; r->max_events = (int)cfg[12];
  r->h0 = 0.02 / sqrt(cfg[1] / cfg[0]); r->h_max = 0.5 / sqrt(cfg[1] / cfg[0]);
  memcpy(r->x, xf0, 5 * sizeof(double));
  r->x[5] = 0.0; r->foot = foot_x; r->t_td = NAN; r->t_to = NAN;
  for (i = 0; i < 2; ++i) r->t_upd[i] = -INFINITY;
  for (i = 0; i < SLIPOC_ACT_NSC; ++i) r->cs[i] = act_c0[0][i];
  for (i = 0; i < SLIPOC_ACT_NFC; ++i) r->cf[i] = act_c0[1][i];
  r->kind = 1; r->status = -1;
  return 0;
}

/* slipoc_actuated_next_apex on the work arrays wk. */
static int act_next_apex(act_work *wk, slipoc_actuated *r, double *out) {
  int v;
  double x0[6];
  if (r->status >= 0) return r->status;
  if (!r->started) {
    r->started = 1;
    memcpy(x0, r->x, sizeof x0);
    if (act_phase_start(wk, r, 1, x0, 0.0, r->foot)) return r->status;
  }
  for (;;) {
    v = act_segment(wk, r);
    if (v == V_END) return r->status;
    if (v == V_APEX) {
      out[0] = r->t; out[1] = r->x[0]; out[2] = r->x[2]; out[3] = r->x[1];
      out[4] = r->x[3]; out[5] = r->x[4]; out[6] = r->t_td; out[7] = r->t_to;
      memcpy(out + 8, r->cf, sizeof r->cf);
      return 0;
    }
    if (v == V_TRANSITION && act_transition(wk, r)) return r->status;
  }
}

int slipoc_actuated_next_apex(slipoc_actuated *r, double *out) {
  act_work wk;  /* the laws' work arrays (about 116 KB for the flat laws) */
  return act_next_apex(&wk, r, out);
}

size_t slipoc_actuated_work_size(void) { return sizeof(act_work); }

void slipoc_actuated_stats(const slipoc_actuated *r, double *out) {
  out[0] = r->steps; out[1] = r->rejected; out[2] = r->plans[0]; out[3] = r->plans_failed[0];
  out[4] = r->plans[1]; out[5] = r->plans_failed[1]; out[6] = r->samples; out[7] = r->n_events;
}

int slipoc_actuated_batch(int n, const double *cfg, const double *starts, const double *foot_x,
                          int n_strides, void *work, int *status, int *n_apex, double *apex,
                          double *stats) {
  slipoc_actuated r;  /* begun afresh for each case: no case depends on the ones before */
  const int nv = 8 + SLIPOC_ACT_NFC;
  int i, k, code;
  size_t j;
  double *rows;
  if (n < 0 || n_strides < 1) return -1;
  for (i = 0; i < n; ++i) {
    rows = apex + (size_t)i * n_strides * nv;
    for (j = 0; j < (size_t)n_strides * nv; ++j) rows[j] = NAN;
    n_apex[i] = 0;
    code = slipoc_actuated_begin(&r, cfg, starts + (size_t)i * 5, foot_x ? foot_x[i] : 0.0);
    /* next_apex writes its row only at an apex (returning 0) */
    for (k = 0; code == 0 && k < n_strides; ++k) {
      code = work ? act_next_apex((act_work *)work, &r, rows + (size_t)k * nv)
                  : slipoc_actuated_next_apex(&r, rows + (size_t)k * nv);
      if (code == 0) n_apex[i] = k + 1;
    }
    status[i] = code;
    slipoc_actuated_stats(&r, stats + (size_t)i * 8);
  }
  return 0;
}
"""
