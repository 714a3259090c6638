/* Event-driven simulation of a hybrid system: DOP853 integration of each mode, event detection,
 * location, outcome choice, reset and mode entry, with an event log.
 *
 * Compiled with a generated header, rk_modes.h, that defines NX, NQ, MAXG, MAXS, MAXO, MAXA, SZ_ARG,
 * SZ_RES, SZ_IW, SZ_W, MAX_ATTEMPTS (tries of one step before NO_PROGRESS), the per-mode tables RHS[],
 * GUARDS[], RATES[], NG[], SWITCHES[], NS[], JUMPS[], DIR[][MAXG], the per-guard tables OUTCOMES[],
 * N_OUT[][MAXG], ADM[][MAXG][MAXO], TARGET[][MAXG][MAXO], and the tableau RK_C[16], RK_A[16][16],
 * RK_E3[13], RK_E5[13], RK_D[4][16] (Hairer's DOP853 with its 7th-order dense output); the functions
 * of the tables are CasADi-generated code in another translation unit.  See
 * cargo_opt/hybrid/compiled/__init__.py for the algorithm; this file is its C half. */
#include "rk_modes.h"
#include "rk_driver.h"

#define NY (NX + NQ)
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define CRASH_FACTOR 0.25
#define CLUSTER 1e-10  /* [s] switches this close to the first are stepped over with it */

#define RK_FIELD(name) {#name, offsetof(rk_call, name)}
const rk_field rk_call_fields[] = {
  RK_FIELD(p), RK_FIELD(lattice), RK_FIELD(output), RK_FIELD(n_lattice), RK_FIELD(out_t), RK_FIELD(out_x),
  RK_FIELD(out_q), RK_FIELD(out_mode), RK_FIELD(capacity), RK_FIELD(rtol), RK_FIELD(atol),
  RK_FIELD(event_tol), RK_FIELD(hmax), RK_FIELD(eps), RK_FIELD(outcome_tol), RK_FIELD(t_final),
  RK_FIELD(max_steps), RK_FIELD(record_events), RK_FIELD(max_events), RK_FIELD(zeno_events),
  RK_FIELD(zeno_window), RK_FIELD(zeno_ring), RK_FIELD(log_capacity), RK_FIELD(n_log), RK_FIELD(ev_t),
  RK_FIELD(ev_x_before), RK_FIELD(ev_x_after), RK_FIELD(ev_q), RK_FIELD(ev_guard), RK_FIELD(ev_before),
  RK_FIELD(ev_after), RK_FIELD(ev_outcome), RK_FIELD(started), RK_FIELD(mode), RK_FIELD(fire), RK_FIELD(t),
  RK_FIELD(y), RK_FIELD(q_offset), RK_FIELD(orient), RK_FIELD(offset), RK_FIELD(armed), RK_FIELD(grazing),
  RK_FIELD(two_sided), RK_FIELD(next), RK_FIELD(next_start_output), RK_FIELD(n_out), RK_FIELD(n_events),
  RK_FIELD(t_end), RK_FIELD(guard), RK_FIELD(steps), RK_FIELD(rejected), RK_FIELD(rhs_evals),
  RK_FIELD(guard_evals), RK_FIELD(switch_evals), RK_FIELD(splits), RK_FIELD(kinks)
};
const size_t rk_call_field_count = sizeof(rk_call_fields) / sizeof(rk_call_fields[0]);
const size_t rk_call_size = sizeof(rk_call);

/* A switch within the minimum step of t_final is not split off a step (see segment()).  Defined with
 * -DRK_SPLIT_AT_T_FINAL, it is, as before that rule: the last step is then stretched back over the
 * switch and finds it again in every retry, so that only the bound MAX_ATTEMPTS ends the step (for the
 * test of that bound). */
#ifdef RK_SPLIT_AT_T_FINAL
#define FAR_FROM_T_FINAL(c, b, min_step) 1
#else
#define FAR_FROM_T_FINAL(c, b, min_step) ((c)->t_final - (b) >= (min_step))
#endif

#define MAXK (16 * MAXS)  /* kinks of one step: each switch's sign changes between its 17 samples */

typedef struct {
  double t0, h;
  double y0[NY], y1[NY];
  double K[16][NY];
  double F[7][NY];
  int dense;
  int nk;                             /* apart modes: the quadratures' kinks inside the step */
  double kink[MAXK];
  long serial;
} rk_step;

typedef struct {                      /* a detection point */
  double t;
  long serial;                        /* the step it ends or lies in */
  long n_out;                         /* output rows once it was processed */
  double w[MAXG + 1];                 /* oriented guard values plus detection offsets */
  double o[MAXG + 1], off[MAXG + 1];  /* orientation and offset used at it */
} rk_point;

typedef struct {                      /* a grazing guard's last fall from > 0 to <= 0 (unoffset) */
  int seen;
  double a, b;                        /* the detection interval (a, b] */
  long n_out;                         /* output rows at a */
  rk_step step;                       /* b's step (t0, h, y0, K[0]: enough to rebuild it) */
} rk_fall;

typedef struct {
  rk_call *c;
  int ng;
  double last[MAXG + 1];              /* unoffset oriented guard values at the previous point */
  rk_fall fall[MAXG + 1];
  const double *arg[SZ_ARG + 1];
  double *res[SZ_RES + 1];
  cint iw[SZ_IW + 1];
  double w[SZ_W + 1];
  rk_step ring[2];
} rk_work;

static int rhs(rk_work *k, double t, const double *y, double *f) {
  k->arg[0] = &t; k->arg[1] = y; k->arg[2] = k->c->p; k->res[0] = f;
  RHS[k->c->mode](k->arg, k->res, k->iw, k->w, 0);
  k->c->rhs_evals++;
  for (int i = 0; i < NY; i++)
    if (!isfinite(f[i])) return 1;
  return 0;
}

static void guards(rk_work *k, double t, const double *y, double *g) {
  if (k->ng == 0) return;
  k->arg[0] = &t; k->arg[1] = y; k->arg[2] = k->c->p; k->res[0] = g;
  GUARDS[k->c->mode](k->arg, k->res, k->iw, k->w, 0);
  k->c->guard_evals++;
}

static void switches(rk_work *k, double t, const double *y, double *v) {
  k->arg[0] = &t; k->arg[1] = y; k->arg[2] = k->c->p; k->res[0] = v;
  SWITCHES[k->c->mode](k->arg, k->res, k->iw, k->w, 0);
  k->c->switch_evals++;
}

/* The components of step s under error control: the state only on a kinked step of a mode whose
 * quadratures are integrated apart. */
static int controlled(const rk_call *c, const rk_step *s) { return APART[c->mode] && s->nk ? NX : NY; }

static double rms(const double *v, const double *scale) {
  double s = 0;
  for (int i = 0; i < NY; i++) s += (v[i] / scale[i]) * (v[i] / scale[i]);
  return sqrt(s / NY);
}

/* Stages 2..12 and the FSAL stage of a step of h from (t0, y0) with K[0] set; returns 1 if not finite. */
static int stages(rk_work *k, double t0, const double *y0, double h, double K[16][NY], double *y1) {
  double yt[NY];
  for (int s = 1; s < 12; s++) {
    for (int i = 0; i < NY; i++) {
      double acc = 0;
      for (int j = 0; j < s; j++) acc += RK_A[s][j] * K[j][i];
      yt[i] = y0[i] + h * acc;
    }
    if (rhs(k, t0 + RK_C[s] * h, yt, K[s])) return 1;
  }
  for (int i = 0; i < NY; i++) {
    double acc = 0;
    for (int j = 0; j < 12; j++) acc += RK_A[12][j] * K[j][i];
    y1[i] = y0[i] + h * acc;
  }
  return rhs(k, t0 + h, y1, K[12]);
}

static double error_norm(const rk_step *s, double rtol, double atol, int n) {
  double e5 = 0, e3 = 0;
  for (int i = 0; i < n; i++) {
    double scale = atol + fmax(fabs(s->y0[i]), fabs(s->y1[i])) * rtol, a5 = 0, a3 = 0;
    for (int j = 0; j < 13; j++) { a5 += RK_E5[j] * s->K[j][i]; a3 += RK_E3[j] * s->K[j][i]; }
    a5 /= scale; a3 /= scale;
    e5 += a5 * a5; e3 += a3 * a3;
  }
  if (e5 == 0 && e3 == 0) return 0;
  return fabs(s->h) * e5 / sqrt((e5 + 0.01 * e3) * n);
}

/* The interpolant's coefficients (three more stages), once per step. */
static void make_dense(rk_work *k, rk_step *s) {
  if (s->dense) return;
  double yt[NY];
  for (int st = 13; st < 16; st++) {
    for (int i = 0; i < NY; i++) {
      double acc = 0;
      for (int j = 0; j < st; j++) acc += RK_A[st][j] * s->K[j][i];
      yt[i] = s->y0[i] + s->h * acc;
    }
    rhs(k, s->t0 + RK_C[st] * s->h, yt, s->K[st]);
  }
  for (int i = 0; i < NY; i++) {
    double dy = s->y1[i] - s->y0[i];
    s->F[0][i] = dy;
    s->F[1][i] = s->h * s->K[0][i] - dy;
    s->F[2][i] = 2 * dy - s->h * (s->K[12][i] + s->K[0][i]);
    for (int r = 0; r < 4; r++) {
      double acc = 0;
      for (int j = 0; j < 16; j++) acc += RK_D[r][j] * s->K[j][i];
      s->F[3 + r][i] = s->h * acc;
    }
  }
  s->dense = 1;
}

/* The first n components of the state at t in [t0, t0 + h] from the interpolant (the step's ends
 * exactly): NX where only the state matters (guards, switching functions and quadrature rates are
 * functions of t and the state); NY with the quadratures, the interpolant's, which a kinked step's are
 * not (see state_at). */
static void interpolate(rk_work *k, rk_step *s, double t, double *y, int n) {
  if (t == s->t0) { memcpy(y, s->y0, sizeof(double) * n); return; }
  if (t == s->t0 + s->h) { memcpy(y, s->y1, sizeof(double) * n); return; }
  make_dense(k, s);
  double x = (t - s->t0) / s->h;
  for (int i = 0; i < n; i++) {
    double v = 0;
    for (int j = 6; j >= 0; j--) {
      v += s->F[j][i];
      v *= ((6 - j) % 2 == 0) ? x : 1 - x;
    }
    y[i] = v + s->y0[i];
  }
}

/* Gauss-Legendre quadrature of the mode's quadrature rates over [a, b] of step s (states from its
 * interpolant), added to q. */
static void gauss(rk_work *k, rk_step *s, double a, double b, double *q) {
  double y[NY], r[NQ + 1];
  for (int n = 0; n < GAUSS; n++) {
    double t = a + (b - a) * GAUSS_X[n];
    interpolate(k, s, t, y, NX);
    k->arg[0] = &t; k->arg[1] = y; k->arg[2] = k->c->p; k->res[0] = r;
    QRATES[k->c->mode](k->arg, k->res, k->iw, k->w, 0);
    for (int j = 0; j < NQ; j++) q[j] += (b - a) * GAUSS_W[n] * r[j];
  }
}

/* The quadratures at t in [t0, t0 + h] of a kinked step: Gauss-Legendre over its pieces between kinks. */
static void kinked_quadratures(rk_work *k, rk_step *s, double t, double *q) {
  memcpy(q, s->y0 + NX, sizeof(double) * NQ);
  double a = s->t0;
  for (int j = 0; j < s->nk && s->kink[j] < t; j++) {
    gauss(k, s, a, s->kink[j], q);
    a = s->kink[j];
  }
  if (t > a) gauss(k, s, a, t, q);
}

/* The state at t in [t0, t0 + h]: the interpolant's, with a kinked step's quadratures from their pieces. */
static void state_at(rk_work *k, rk_step *s, double t, double *y) {
  interpolate(k, s, t, y, NY);
  if (s->nk && t != s->t0 && t != s->t0 + s->h) kinked_quadratures(k, s, t, y + NX);
}

/* Oriented value (no offset) of guard i at t on step s. */
static double oriented(rk_work *k, rk_step *s, double t, int i, double o) {
  double y[NY], g[MAXG + 1];
  interpolate(k, s, t, y, NX);
  guards(k, t, y, g);
  return o * g[i];
}

static rk_step *step_of(rk_work *k, long serial) { return &k->ring[serial & 1]; }

/* Hermite-cubic test for a dip of w below zero between two positive values (rates by central
 * differences on the interpolant); returns the relative position of the predicted minimum or -1. */
static double hermite_dip(double w0, double w1, double m0, double m1) {
  if (!(w0 > 0 && w1 > 0 && m0 < 0 && 0 < m1)) return -1;
  double b = -3 * w0 - 2 * m0 + 3 * w1 - m1, c = 2 * w0 + m0 - 2 * w1 + m1;
  double disc = sqrt(fmax(4 * b * b - 12 * c * m0, 0.0));
  double q = -(2 * b + copysign(disc, b)) / 2;
  double r1 = m0 / q, r2 = (c != 0) ? q / (3 * c) : 2.0, theta = 2.0;
  if (r1 > 0 && r1 < 1) theta = r1;
  if (r2 > 0 && r2 < 1 && r2 < theta) theta = r2;
  if (theta > 1) theta = 0.5;
  return (w0 + m0 * theta + b * theta * theta + c * theta * theta * theta < 0) ? theta : -1;
}

static double rate(rk_work *k, rk_step *s, double t, int i, double o, double span) {
  double d = 1e-4 * span, lo = fmax(t - d, s->t0), hi = fmin(t + d, s->t0 + s->h);
  return (oriented(k, s, hi, i, o) - oriented(k, s, lo, i, o)) / (hi - lo);
}

/* Probe interval (a, b] of guard i for a dip; returns the probe time (w < 0 there) or -inf. */
static double probe_dip(rk_work *k, const rk_point *a, const rk_point *b, int i) {
  rk_step *s = step_of(k, b->serial);
  double span = b->t - a->t, o = b->o[i], off = b->off[i];
  double m0 = rate(k, s, a->t, i, o, span) * span, m1 = rate(k, s, b->t, i, o, span) * span;
  double theta = hermite_dip(a->w[i], b->w[i], m0, m1);
  if (theta < 0) return -INFINITY;
  double t = a->t + theta * span;
  return (oriented(k, s, t, i, o) + off < 0) ? t : -INFINITY;
}

/* Is point m (neighbours l, r; NULL if none) a positive discrete minimum of guard i that a dip may hide? */
static int suspect(const rk_point *l, const rk_point *m, const rk_point *r, int i) {
  double w = m->w[i], change = 0;
  if (!isfinite(w) || !(w > 0)) return 0;
  if (l) { if (!(l->w[i] >= w) || !isfinite(l->w[i])) return 0; change = fmax(change, l->w[i] - w); }
  if (r) { if (!(r->w[i] >= w) || !isfinite(r->w[i])) return 0; change = fmax(change, r->w[i] - w); }
  return (l || r) && w < 2 * change;
}

/* A real step from the start of s to t (the located event), into y. */
static void step_to(rk_work *k, rk_step *s, double t, double *y) {
  double K[16][NY];
  if (t == s->t0) { memcpy(y, s->y0, sizeof(double) * NY); return; }
  if (t == s->t0 + s->h) { memcpy(y, s->y1, sizeof(double) * NY); return; }
  memcpy(K[0], s->K[0], sizeof(double) * NY);
  stages(k, s->t0, s->y0, t - s->t0, K, y);
  if (s->nk && s->kink[0] < t) kinked_quadratures(k, s, t, y + NX);  /* its stages straddle a kink */
}

/* The crossing of guard i in (a, right] on the interpolant of step s, refined by real steps.
 * Writes the state there into y and returns its time. */
static double locate(rk_work *k, rk_step *s, double a, double right, int i, double o, double *y) {
  double tol = k->c->event_tol, lo = a, hi = right;
  double wlo = oriented(k, s, lo, i, o), whi = oriented(k, s, hi, i, o);
  if (!(wlo > 0)) {  /* at or below zero at a (entered at zero): the first falling zero after a */
    int found = 0;
    double prev = lo, wprev = wlo;
    for (int j = 1; j <= 8 && !found; j++) {
      double tj = a + (right - a) * j / 8, wj = oriented(k, s, tj, i, o);
      if (wprev > 0 && wj <= 0) { lo = prev; wlo = wprev; hi = tj; whi = wj; found = 1; }
      prev = tj; wprev = wj;
    }
    /* a short rise right after a (a small hop): halve the distance to a until above zero */
    double outer = a + (right - a) / 8, wouter = oriented(k, s, outer, i, o);
    for (int j = 1; j <= 50 && !found && wouter <= 0; j++) {
      double tj = a + (outer - a) * 0.5, wj = oriented(k, s, tj, i, o);
      if (!(tj > a)) break;
      if (wj > 0) { lo = tj; wlo = wj; hi = outer; whi = wouter; found = 1; }
      outer = tj; wouter = wj;
    }
    if (!found) {  /* never above zero: the first point below it */
      for (int it = 0; it < 200 && hi - lo > tol; it++) {  /* bounded: tol may be below the spacing of t */
        double mid = 0.5 * (lo + hi);
        if (oriented(k, s, mid, i, o) < 0) hi = mid; else lo = mid;
      }
      step_to(k, s, hi, y);
      return hi;
    }
  }
  /* Illinois on the interpolant: wlo > 0 >= whi */
  int side = 0;
  for (int it = 0; it < 100 && hi - lo > 0.25 * tol; it++) {
    double t = hi - whi * (hi - lo) / (whi - wlo);
    if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
    double w = oriented(k, s, t, i, o);
    if (w <= 0) {
      hi = t; whi = w;
      if (side == -1) wlo *= 0.5;
      side = -1;
      if (w == 0) break;
    } else {
      lo = t; wlo = w;
      if (side == 1) whi *= 0.5;
      side = 1;
    }
  }
  double slope = (oriented(k, s, hi, i, o) - oriented(k, s, lo, i, o)) / (hi - lo);
  double t = (hi > lo && slope < 0) ? lo - oriented(k, s, lo, i, o) / slope : hi;
  if (!(t > a && t <= right)) t = hi;
  /* refine on the computed trajectory: real steps from the step start, Newton with the secant slope */
  for (int it = 0; it < 8; it++) {
    double g[MAXG + 1];
    step_to(k, s, t, y);
    guards(k, t, y, g);
    double w = o * g[i];
    if (!(slope < 0) || fabs(w) <= 0.5 * tol * fabs(slope)) break;
    double next = t - w / slope;
    if (!(next > a)) next = a + 0.5 * (t - a);
    if (next > right) next = right;
    if (fabs(next - t) <= 0.5 * tol) { t = next; step_to(k, s, t, y); break; }
    t = next;
  }
  return t;
}

enum { SAMPLES = 16 };

/* The switching functions at SAMPLES + 1 points tk of step s's interpolant (s0: those at its start). */
static void sample_switches(rk_work *k, rk_step *s, const double *s0, double tk[SAMPLES + 1],
                            double v[SAMPLES + 1][MAXS + 1]) {
  double y[NY];
  for (int q = 0; q <= SAMPLES; q++) {  /* the ends and the interior samples */
    tk[q] = q == SAMPLES ? s->t0 + s->h : s->t0 + s->h * q / SAMPLES;
    if (q == 0) { memcpy(v[0], s0, sizeof(double) * NS[k->c->mode]); continue; }
    interpolate(k, s, tk[q], y, NX);
    switches(k, tk[q], y, v[q]);
  }
}

/* The sign change of switching function j on step s's interpolant between lo (oriented value wlo > 0)
 * and hi (whi <= 0), located to ~1e-13 s: Illinois, then bisection (a jumping switch); the bracket
 * [*lo, *hi] (the old sign holds at *lo). */
static void switch_zero(rk_work *k, rk_step *s, int j, double o, double *lo, double *hi, double wlo, double whi) {
  double y[NY], u[MAXS + 1], tol = 1e-13 * fmax(1.0, fabs(*hi));
  int side = 0;
  for (int it = 0; it < 200 && *hi - *lo > tol; it++) {
    double t = it < 30 ? *hi - whi * (*hi - *lo) / (whi - wlo) : 0.5 * (*lo + *hi);
    if (!(t > *lo && t < *hi)) t = 0.5 * (*lo + *hi);
    interpolate(k, s, t, y, NX);
    switches(k, t, y, u);
    double w = o * u[j];
    if (w <= 0) { *hi = t; whi = w; if (side == -1) wlo *= 0.5; side = -1; }
    else { *lo = t; wlo = w; if (side == 1) whi *= 0.5; side = 1; }
  }
}

/* Does switching function j change sign between samples q and q + 1 (a zero sample keeps the sign)? */
static int sign_change(double v[SAMPLES + 1][MAXS + 1], int q, int j) {
  return v[q][j] != 0 && (v[q][j] > 0) != (v[q + 1][j] > 0);
}

/* The first sign change of a switching function on the (attempted) step s, sampled at SAMPLES + 1
 * points of its interpolant (the end excluded unless with_end) and located between two of them:
 * returns 1 and its bracket [*before, *after] (the old sign holds at *before, the new one at *after,
 * ~1e-13 s apart), 0 if none changes; sign[j] is the new sign of each switch stepped over with it
 * (0 for the others). s0 holds the switching functions at the step start. */
static int switch_time(rk_work *k, rk_step *s, const double *s0, int with_end, double *before, double *after,
                       double *sign) {
  double v[SAMPLES + 1][MAXS + 1], tk[SAMPLES + 1], los[MAXS + 1], his[MAXS + 1];
  int ns = NS[k->c->mode], found = 0, crossed[MAXS + 1] = {0};
  sample_switches(k, s, s0, tk, v);
  int last = with_end ? SAMPLES : SAMPLES - 1;
  for (int j = 0; j < ns; j++) {
    int q = 0;
    while (q < last && !sign_change(v, q, j)) q++;
    if (q == last) continue;
    double o = v[q][j] > 0 ? 1 : -1;
    los[j] = tk[q]; his[j] = tk[q + 1];
    switch_zero(k, s, j, o, &los[j], &his[j], o * v[q][j], o * v[q + 1][j]);
    crossed[j] = 1;
    if (!found || los[j] < *before) { *before = los[j]; found = 1; }
  }
  /* past every switch located together with the first (coinciding switching functions) */
  *after = *before;
  for (int j = 0; j < ns; j++) {
    sign[j] = 0;
    if (crossed[j] && los[j] <= *before + CLUSTER) {
      sign[j] = v[0][j] > 0 ? -1 : 1;
      if (his[j] > *after) *after = his[j];
    }
  }
  return found;
}

/* An attempted step of a mode whose quadratures are integrated apart, before its error test (which
 * leaves a kinked step's quadratures out): its quadratures' kinks (every sign change of a switching
 * function between the SAMPLES + 1 samples of its interpolant, located there, in order) and, if it has
 * any, its end's quadratures from the pieces between them (the stages' quadrature rule straddles them). */
static void find_kinks(rk_work *k, rk_step *s) {
  double v[SAMPLES + 1][MAXS + 1], tk[SAMPLES + 1], s0[MAXS + 1];
  int ns = NS[k->c->mode];
  s->nk = 0;
  if (ns == 0) return;
  switches(k, s->t0, s->y0, s0);
  sample_switches(k, s, s0, tk, v);
  for (int q = 0; q < SAMPLES; q++)
    for (int j = 0; j < ns; j++) {
      if (!sign_change(v, q, j)) continue;
      double o = v[q][j] > 0 ? 1 : -1, lo = tk[q], hi = tk[q + 1];
      switch_zero(k, s, j, o, &lo, &hi, o * v[q][j], o * v[q + 1][j]);
      int at = s->nk++;
      while (at > 0 && s->kink[at - 1] > lo) { s->kink[at] = s->kink[at - 1]; at--; }
      s->kink[at] = lo;
    }
  if (s->nk) kinked_quadratures(k, s, s->t0 + s->h, s->y1 + NX);
}

/* Evaluate guards at p->t (in step s; prev: the point before, NULL at the segment start) from
 * state y and update the grazing state; fills p's w, o, off. */
static void detect_values(rk_work *k, rk_point *p, const rk_point *prev, rk_step *s, const double *y) {
  rk_call *c = k->c;
  double g[MAXG + 1];
  guards(k, p->t, y, g);
  for (int i = 0; i < k->ng; i++) {
    if (c->grazing[i]) {
      double v = c->orient[i] * g[i];
      int outside = c->two_sided[i] ? fabs(v) > c->eps : v > c->eps;
      if (outside) {
        c->grazing[i] = 0;
        c->offset[i] = 0;
        if (v < 0) c->orient[i] = -c->orient[i];
      } else if (prev && ((k->last[i] > 0 && v <= 0) || (k->last[i] >= 0 && v < 0))) {
        /* fell through zero (from it, at mode entry) unseen by the offset test */
        rk_fall *f = &k->fall[i];
        f->seen = 1; f->a = prev->t; f->b = p->t; f->n_out = prev->n_out;
        f->step.t0 = s->t0; f->step.h = s->h; f->step.dense = 0; f->step.nk = 0;
        memcpy(f->step.y0, s->y0, sizeof(double) * NY);
        memcpy(f->step.K[0], s->K[0], sizeof(double) * NY);
      }
      k->last[i] = v;
    }
    p->o[i] = c->orient[i];
    p->off[i] = c->offset[i];
    p->w[i] = c->orient[i] * g[i] + c->offset[i];
  }
}

static void write_output(rk_call *c, double t, const double *y) {
  if (c->n_out >= c->capacity) return;
  long r = c->n_out++;
  c->out_t[r] = t;
  c->out_mode[r] = c->mode;
  memcpy(c->out_x + r * NX, y, sizeof(double) * NX);
  for (int j = 0; j < NQ; j++) c->out_q[r * NQ + j] = c->q_offset[j] + y[NX + j];
}

static double initial_step(rk_work *k, double t, const double *y, const double *f0, double span) {
  rk_call *c = k->c;
  double scale[NY], y1[NY], f1[NY], d[NY];
  for (int i = 0; i < NY; i++) scale[i] = c->atol + fabs(y[i]) * c->rtol;
  double d0 = rms(y, scale), d1 = rms(f0, scale);
  double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  h0 = fmin(h0, span);
  for (int i = 0; i < NY; i++) y1[i] = y[i] + h0 * f0[i];
  if (rhs(k, t + h0, y1, f1)) return h0 * 0.01;
  for (int i = 0; i < NY; i++) d[i] = f1[i] - f0[i];
  double d2 = rms(d, scale) / h0, h1;
  if (d1 <= 1e-15 && d2 <= 1e-15) h1 = fmax(1e-6, h0 * 1e-3);
  else h1 = pow(0.01 / fmax(d1, d2), 1.0 / 8);
  /* at least 1000 minimum steps: a state near zero would otherwise give a step below it */
  double floor = 1e4 * (nextafter(t, INFINITY) - t);
  return fmin(fmax(fmin(100 * h0, h1), floor), c->hmax);
}

/* Integrate the current mode from (c->t, c->y) to its first event (EVENT: c->guard, the state there
 * in c->y at c->t_end) or t_final (REACHED), or a failure (the last accepted point). */
static int segment(rk_call *c) {
  rk_work k;
  k.c = c;
  k.ng = NG[c->mode];
  c->guard = -1;
  rk_point pts[3];  /* the newest three detection points, pts[2] the newest */
  int npts = 0;
  long serial = 0, steps = 0;
  rk_step *s = step_of(&k, serial);
  double t = c->t;
  memcpy(s->y0, c->y, sizeof(double) * NY);
  if (rhs(&k, t, s->y0, s->K[0])) { c->t_end = t; return NOT_FINITE; }
  long lo = 0, hi = c->n_lattice;  /* the first lattice point after t */
  while (lo < hi) { long mid = (lo + hi) / 2; if (c->lattice[mid] <= t) lo = mid + 1; else hi = mid; }
  c->next = lo;
  long max_steps = c->max_steps * (long)fmax(1.0, ceil((c->t_final - t) / c->hmax));
  double h = initial_step(&k, t, s->y0, s->K[0], c->t_final - t);
  /* the segment start is the first detection point */
  pts[2].t = t; pts[2].serial = 0; pts[2].n_out = c->n_out;
  for (int i = 0; i < k.ng; i++) k.fall[i].seen = 0;
  detect_values(&k, &pts[2], NULL, s, s->y0);
  npts = 1;
  int status = REACHED, rejected = 0;
  /* a located switch ahead: steps end at its old side (before) until they reach it, then restart at its
   * new side (past); sign[j]: the new sign of each switch stepped over there (0 for the others) */
  int pending = 0;
  double before = 0, past = 0, sign[MAXS + 1];
  while (t < c->t_final) {
    /* one accepted step [t, t + h] */
    double min_step = 10 * (nextafter(t, INFINITY) - t), s0[MAXS + 1];
    int have_s0 = 0, corrections = 0, reached = 0;
    for (long attempts = 0;; attempts++) {
      if (attempts >= MAX_ATTEMPTS) { status = NO_PROGRESS; break; }
      if (h > c->hmax) h = c->hmax;
      if (h < min_step) { status = STEP_TOO_SMALL; break; }
      double t1 = t + h;
      if (pending && t1 >= before - min_step) t1 = before;
      if (t1 >= c->t_final || c->t_final - t1 < min_step) t1 = c->t_final;
      int at_switch = pending && t1 == before;
      s->t0 = t; s->h = t1 - t; s->dense = 0; s->nk = 0; s->serial = serial;
      if (stages(&k, t, s->y0, s->h, s->K, s->y1)) {
        h = s->h * CRASH_FACTOR; rejected = 1; c->rejected++;
        continue;
      }
      if (APART[c->mode]) find_kinks(&k, s);
      double err = error_norm(s, c->rtol, c->atol, controlled(c, s));
      if (NS[c->mode] > 0 && !APART[c->mode]) {
        double v[MAXS + 1];
        if (!have_s0) { switches(&k, t, s->y0, s0); have_s0 = 1; }
        switches(&k, t1, s->y1, v);
        if (at_switch) {
          if (err >= 1 && corrections < 4) {
            /* the real step went past a switch the interpolant put after it: back off by a secant step */
            double back = 0;
            for (int j = 0; j < NS[c->mode]; j++)
              if (sign[j] != 0 && sign[j] * v[j] > 0) {
                double slope = (v[j] - s0[j]) / (t1 - t);
                if (slope != 0) back = fmax(back, 2 * fabs(v[j] / slope));
              }
            if (back > 0 && back <= CLUSTER && t1 - back > t + min_step) {
              before = t1 - back; h = before - t; corrections++; c->rejected++;
              continue;
            }
          }
        }
        {
          /* a switch inside (before the pending one): steps end just before it, so that their stages
           * lie on one branch and their interpolants are smooth. Not one within min_step of t_final:
           * a step ending there is stretched to t_final (past the switch, so it would be found again
           * in every retry); it is the run's end, and the stages' last ~1e-15 s on the new branch are
           * negligible. */
          double b = 0, a = 0, sg[MAXS + 1];  /* b, a: set when switch_time finds one */
          if (switch_time(&k, s, s0, !at_switch, &b, &a, sg)
              && b > t + min_step && a < t1 && a - b <= CLUSTER && FAR_FROM_T_FINAL(c, b, min_step)) {
            pending = 1; before = b; past = a;
            memcpy(sign, sg, sizeof(double) * NS[c->mode]);
            h = before - t; c->rejected++; c->splits++;
            continue;
          }
        }
      }
      if (err < 1) {
        double factor = err == 0 ? MAX_FACTOR : fmin(MAX_FACTOR, SAFETY * pow(err, -1.0 / 8));
        if (rejected) factor = fmin(1.0, factor);
        h = s->h * factor;
        rejected = 0;
        reached = at_switch;
        break;
      }
      h = s->h * fmax(MIN_FACTOR, SAFETY * pow(err, -1.0 / 8));
      rejected = 1; c->rejected++;
    }
    if (status != REACHED) break;
    c->steps++;
    c->kinks += s->nk;
    if (++steps > max_steps) { status = TOO_MANY_STEPS; break; }
    double t1 = s->t0 + s->h;
    /* detection points in (t, t1]: the lattice points there, and t1 */
    int done = 0;
    while (!done) {
      double tp;
      int lattice = c->next < c->n_lattice && c->lattice[c->next] <= t1;
      if (lattice) tp = c->lattice[c->next];
      else { tp = t1; done = 1; }
      if (lattice && tp == t1) done = 1;
      pts[0] = pts[1]; pts[1] = pts[2];
      if (npts < 3) npts++;
      rk_point *p = &pts[2];
      double y[NY];
      int output = lattice && c->output[c->next];
      if (output) state_at(&k, s, tp, y);
      else interpolate(&k, s, tp, y, NX);  /* for the guards only */
      p->t = tp; p->serial = serial;
      if (lattice) {
        if (output) write_output(c, tp, y);
        c->next++;
      }
      p->n_out = c->n_out;
      if (k.ng == 0) continue;
      detect_values(&k, p, &pts[1], s, y);
      rk_point *left = &pts[1], *before = npts == 3 ? &pts[0] : NULL;
      /* an earlier interval first: a dip hidden beside the previous point */
      double best = INFINITY;
      int best_guard = -1;  /* candidate[i]: 1 in (before, left], 2 in (left, p] */
      double right_end[MAXG + 1];
      int candidate[MAXG + 1];
      for (int i = 0; i < k.ng; i++) {
        candidate[i] = 0;
        if (c->armed[i] && p->w[i] < 0) { candidate[i] = 2; right_end[i] = p->t; }
      }
      for (int i = 0; i < k.ng; i++) {
        if (!suspect(before, left, p, i)) continue;
        if (before) {
          double probe = probe_dip(&k, before, left, i);
          if (probe > -INFINITY) { candidate[i] = 1; right_end[i] = probe; continue; }
        }
        if (!candidate[i]) {
          double probe = probe_dip(&k, left, p, i);
          if (probe > -INFINITY) { candidate[i] = 2; right_end[i] = probe; }
        }
      }
      if (tp == c->t_final)  /* the last point has one neighbour */
        for (int i = 0; i < k.ng; i++)
          if (!candidate[i] && suspect(left, p, NULL, i)) {
            double probe = probe_dip(&k, left, p, i);
            if (probe > -INFINITY) { candidate[i] = 2; right_end[i] = probe; }
          }
      int interval = 0;
      for (int i = 0; i < k.ng; i++)
        if (candidate[i] && (interval == 0 || candidate[i] < interval)) interval = candidate[i];
      if (interval == 0) {
        for (int i = 0; i < k.ng; i++)
          if (p->w[i] > 0) c->armed[i] = 1;
        continue;
      }
      rk_point *a = interval == 1 ? before : left, *b = interval == 1 ? left : p;
      rk_step *sb = step_of(&k, b->serial);
      double ybest[NY] = {0}, ytry[NY];  /* ybest: set by the first candidate located */
      long n_out = a->n_out;
      for (int i = 0; i < k.ng; i++) {
        if (candidate[i] != interval) continue;
        rk_fall *f = &k.fall[i];
        double te;
        if (c->grazing[i] && f->seen && f->b <= a->t) {  /* its zero lies before a: locate it there */
          f->step.dense = 0;
          stages(&k, f->step.t0, f->step.y0, f->step.h, f->step.K, f->step.y1);
          if (APART[c->mode]) find_kinks(&k, &f->step);
          te = locate(&k, &f->step, f->a, f->b, i, b->o[i], ytry);
          if (te < best) n_out = f->n_out;
        } else {
          te = locate(&k, sb, a->t, right_end[i], i, b->o[i], ytry);
          if (te < best) n_out = a->n_out;
        }
        if (te < best) { best = te; best_guard = i; memcpy(ybest, ytry, sizeof(double) * NY); }
      }
      c->n_out = n_out;
      while (c->next > 0 && c->lattice[c->next - 1] > best) c->next--;
      c->t_end = best;
      c->guard = best_guard;
      memcpy(c->y, ybest, sizeof(double) * NY);
      return EVENT;
    }
    /* the next step starts at t1 (first stage: the last one of this step) or, after a switch, just
     * past it (the state moved there by an Euler step of ~1e-13 s, the first stage on the new branch) */
    rk_step *n = step_of(&k, serial + 1);
    int restart = reached;
    if (restart) pending = 0;
    if (restart && past < c->t_final && past - t1 <= CLUSTER) {
      /* widen the gap (up to CLUSTER) until the moved state shows every stepped-over switch's new sign */
      double first = past;
      for (int widen = 0;; widen++) {
        double v[MAXS + 1];
        int ok = 1;
        for (int i = 0; i < NY; i++) n->y0[i] = s->y1[i] + (past - t1) * s->K[12][i];
        switches(&k, past, n->y0, v);
        for (int j = 0; j < NS[c->mode]; j++)
          if (sign[j] != 0 && !(sign[j] * v[j] > 0)) ok = 0;
        if (ok) break;
        double wider = t1 + 2 * (past - t1);
        if (wider - t1 > CLUSTER || wider >= c->t_final || widen >= 64) {  /* a switch that does not go through */
          past = first;
          for (int i = 0; i < NY; i++) n->y0[i] = s->y1[i] + (past - t1) * s->K[12][i];
          break;
        }
        past = wider;
      }
      t1 = past;
      if (JUMPS[c->mode]) {
        /* the state's jump at the switch stepped over (sensitivities): one, that of the first switch
         * crossed, since its rates' difference holds the jump of every switch crossed with it (and
         * a switching function can appear more than once) */
        double d[NY * (MAXS + 1)], t0 = s->t0 + s->h;
        k.arg[0] = &t0; k.arg[1] = s->y1; k.arg[2] = &t1; k.arg[3] = n->y0; k.arg[4] = c->p; k.res[0] = d;
        JUMPS[c->mode](k.arg, k.res, k.iw, k.w, 0);
        for (int j = 0; j < NS[c->mode]; j++)
          if (sign[j] != 0) {
            for (int i = 0; i < NY; i++) n->y0[i] += d[j * NY + i];
            break;
          }
      }
      if (rhs(&k, t1, n->y0, n->K[0])) { status = NOT_FINITE; t = t1; s = n; break; }
    } else {
      memcpy(n->y0, s->y1, sizeof(double) * NY);
      memcpy(n->K[0], s->K[12], sizeof(double) * NY);
    }
    serial++;
    s = n;
    t = t1;
  }
  c->t_end = t;
  memcpy(c->y, s->y0, sizeof(double) * NY);
  if (status == REACHED && t >= c->t_final) return REACHED;
  return status;
}

/* The entry rule for the ng guards of a mode entered with guard values g and rates r: orientation,
 * two-sidedness, arming, grazing and detection offset of each; returns the guard that fires at once, or
 * -1.  tau [s] is the look-ahead (10 event_tol), eps the guard zero tolerance.  Stated in Python by
 * cargo_opt.hybrid.simulation.rules.entry_rule; a test holds the two equal. */
int rk_entry_rule(int ng, const int *dir, const double *g, const double *r, double tau, double eps, double *orient,
                  int *two_sided, int *armed, int *grazing, double *offset) {
  int fire = -1;
  for (int i = 0; i < ng; i++) {
    int both = dir[i] == 0, significant = fabs(r[i]) * tau > eps;
    int at_zero = fabs(g[i]) <= eps + fabs(r[i]) * tau;
    double o = both ? (((at_zero ? r[i] : g[i]) < 0) ? -1.0 : 1.0) : -(double)dir[i];
    double w = o * g[i], rate = o * r[i];
    int fires = !both && ((w < 0 && !at_zero) || (significant && rate < 0 && w + rate * tau < -eps));
    orient[i] = o;
    two_sided[i] = both;
    armed[i] = !fires && (w > 0 || at_zero);
    grazing[i] = armed[i] && at_zero && !significant;
    offset[i] = grazing[i] ? (both ? INFINITY : eps) : 0;
    if (fires && fire < 0) fire = i;
  }
  return fire;
}

/* The outcome rule: the first of n_out outcomes whose admissibility entries (sizes[o] of them, in turn
 * in adm; none: always admissible) are all >= -tol, or -1.  Stated in Python by
 * cargo_opt.hybrid.system.first_admissible; a test holds the two equal. */
int rk_first_admissible(int n_out, const int *sizes, const double *adm, double tol) {
  for (int o = 0, start = 0; o < n_out; o++) {
    int ok = 1;
    for (int j = 0; j < sizes[o]; j++) if (!(adm[start + j] >= -tol)) ok = 0;
    if (ok) return o;
    start += sizes[o];
  }
  return -1;
}

/* Enter c->mode at (t, c->y): output the start if it is one, set the guards' orientation, arming and
 * grazing by the entry rule; returns the guard that fires at once, or -1. */
static int enter(rk_work *k, double t) {
  rk_call *c = k->c;
  int m = c->mode, ng = NG[m];
  double *y = c->y;
  for (int j = 0; j < NQ; j++) y[NX + j] = 0;
  if (c->record_events) write_output(c, t, y);
  else {
    long lo = 0, hi = c->n_lattice;  /* the first lattice point at or after t */
    while (lo < hi) { long mid = (lo + hi) / 2; if (c->lattice[mid] < t) lo = mid + 1; else hi = mid; }
    if (lo < c->n_lattice && c->lattice[lo] == t && lo >= c->next_start_output && c->output[lo]) {
      write_output(c, t, y);
      c->next_start_output = lo + 1;
    }
  }
  if (ng == 0) return -1;
  double g[MAXG + 1], r[MAXG + 1];
  k->ng = ng;
  guards(k, t, y, g);
  k->arg[0] = &t; k->arg[1] = y; k->arg[2] = c->p; k->res[0] = r;
  RATES[m](k->arg, k->res, k->iw, k->w, 0);
  return rk_entry_rule(ng, DIR[m], g, r, 10 * c->event_tol, c->eps, c->orient, c->two_sided, c->armed, c->grazing,
                       c->offset);
}

/* Apply guard g's event at the current point: the first admissible outcome's reset, the event log,
 * the next mode's entry, then the Zeno and max_events limits. */
static int apply(rk_work *k, int g) {
  rk_call *c = k->c;
  int m = c->mode, slot = m * MAXG + g;
  if (c->n_log >= c->log_capacity) return LOG_FULL;
  double adm[MAXA + 1], resets[NX * MAXO + 1], t = c->t;
  k->arg[0] = &t; k->arg[1] = c->y; k->arg[2] = c->p; k->res[0] = adm; k->res[1] = resets;
  OUTCOMES[slot](k->arg, k->res, k->iw, k->w, 0);
  int chosen = rk_first_admissible(N_OUT[m][g], ADM[m][g], adm, c->outcome_tol);
  if (chosen < 0) { c->guard = g; return NO_OUTCOME; }
  long e = c->n_log++;
  c->ev_t[e] = t; c->ev_guard[e] = g; c->ev_before[e] = m; c->ev_outcome[e] = chosen;
  c->ev_after[e] = TARGET[m][g][chosen];
  memcpy(c->ev_x_before + e * NX, c->y, sizeof(double) * NX);
  memcpy(c->ev_x_after + e * NX, resets + chosen * NX, sizeof(double) * NX);
  memcpy(c->ev_q + e * NQ, c->y + NX, sizeof(double) * NQ);
  for (int j = 0; j < NQ; j++) c->q_offset[j] += c->y[NX + j];
  memcpy(c->y, resets + chosen * NX, sizeof(double) * NX);
  c->mode = TARGET[m][g][chosen];
  c->fire = enter(k, t);
  long n = ++c->n_events, z = c->zeno_events;
  c->zeno_ring[(n - 1) % z] = t;
  if (n >= z && t - c->zeno_ring[n % z] <= c->zeno_window) return ZENO;
  if (n >= c->max_events) return MAX_EVENTS;
  return 0;
}

/* Run from the current state to t_final, a stop (status < 0) or a full event log (LOG_FULL: call
 * again after emptying it). The first call enters c->mode at (c->t, c->y). */
int rk_run(rk_call *c) {
  rk_work k;
  k.c = c;
  if (!c->started) {
    c->started = 1;
    c->fire = enter(&k, c->t);
  }
  for (;;) {
    if (c->fire >= 0) {
      int fire = c->fire, status = apply(&k, fire);
      if (status != 0) return status;
      continue;
    }
    if (c->t >= c->t_final) return REACHED;
    int status = segment(c);
    c->t = c->t_end;
    if (status != EVENT) return status;
    if (c->record_events) write_output(c, c->t, c->y);
    c->fire = c->guard;
  }
}

/* The guards of mode at n points (t[i], x[i * NX ...]) into g[i * NG[mode] ...], by the simulator's own code:
 * the checks of a solved orbit's samples (cargo_opt.hybrid.shooting.checks). */
void rk_guard_values(int mode, long n, const double *t, const double *x, const double *p, double *g) {
  rk_call c;
  rk_work k;
  memset(&c, 0, sizeof c);
  c.p = p;
  c.mode = mode;
  k.c = &c;
  k.ng = NG[mode];
  for (long i = 0; i < n; i++) guards(&k, t[i], x + i * NX, g + i * NG[mode]);
}
