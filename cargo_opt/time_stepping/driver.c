/* Time-stepping loop of cargo_opt.time_stepping (see simulator.py for the algorithm; this file is its C half).
 *
 * Linked with the CasADi-generated step map ts_step(t, x, p, dt) -> [x_E; code; Lambda_N; Lambda_T; dQ]
 * (scheme.py).  Nominal steps of length `step` on the grid t0 + k*step (the last one ends at t_final); a
 * step whose LCP has no solution (code NO_SOLUTION) is bisected and repeated, as long as the halves are
 * at least `min_step` long.  Every accepted step writes one row: its end time, state, accumulated
 * quadratures, code and impulse. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef long long casadi_int;
int ts_step(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int ts_step_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);

enum { REACHED = 0, FULL = 2, NO_SOLUTION = -1, NOT_FINITE = -3, NO_MEMORY = -8 };
#define CODE_NO_SOLUTION (-1)

typedef struct {
  const double *p;
  long nx, nq;
  double t0, step, min_step, t_final;
  long n_nominal;                     /* nominal steps from t0 to t_final */
  /* progress, carried across calls */
  long k;                             /* nominal steps completed */
  double *x;                          /* nx: state at t0 + k*step */
  double *q;                          /* nq: quadratures accumulated since t0 */
  /* rows */
  long capacity, n;
  double *out_t, *out_x, *out_q, *out_impulse;
  int *out_code;
  /* counters and the failure */
  long steps, bisections;
  double failed_t, failed_dt;
} ts_call;

/* sizeof(ts_call), and the offset of each field in declaration order into `offsets` (the ctypes mirror's check) */
long ts_layout(long *offsets) {
  const long fields[] = {
    offsetof(ts_call, p), offsetof(ts_call, nx), offsetof(ts_call, nq), offsetof(ts_call, t0),
    offsetof(ts_call, step), offsetof(ts_call, min_step), offsetof(ts_call, t_final), offsetof(ts_call, n_nominal),
    offsetof(ts_call, k), offsetof(ts_call, x), offsetof(ts_call, q), offsetof(ts_call, capacity),
    offsetof(ts_call, n), offsetof(ts_call, out_t), offsetof(ts_call, out_x), offsetof(ts_call, out_q),
    offsetof(ts_call, out_impulse), offsetof(ts_call, out_code), offsetof(ts_call, steps),
    offsetof(ts_call, bisections), offsetof(ts_call, failed_t), offsetof(ts_call, failed_dt)};
  for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) offsets[i] = fields[i];
  return (long)sizeof(ts_call);
}

typedef struct {
  const double **arg;
  double **res;
  casadi_int *iw;
  double *w;
  double *out;                        /* nx + 3 + nq */
} ts_work;

static int advance(ts_call *c, ts_work *work, double ta, double tb) {
  double dt = tb - ta;
  const long nx = c->nx, nq = c->nq;
  work->arg[0] = &ta;
  work->arg[1] = c->x;
  work->arg[2] = c->p;
  work->arg[3] = &dt;
  work->res[0] = work->out;
  ts_step(work->arg, work->res, work->iw, work->w, 0);
  c->steps++;
  const double *out = work->out;
  int code = (int)out[nx];
  if (code == CODE_NO_SOLUTION) {
    if (0.5 * dt >= c->min_step * (1 - 1e-12)) {
      c->bisections++;
      double mid = ta + 0.5 * dt;
      int status = advance(c, work, ta, mid);
      return status != REACHED ? status : advance(c, work, mid, tb);
    }
    c->failed_t = ta;
    c->failed_dt = dt;
    return NO_SOLUTION;
  }
  for (long i = 0; i < nx + 3 + nq; i++)
    if (!isfinite(out[i])) {
      c->failed_t = ta;
      c->failed_dt = dt;
      return NOT_FINITE;
    }
  memcpy(c->x, out, nx * sizeof(double));
  for (long i = 0; i < nq; i++) c->q[i] += out[nx + 3 + i];
  long r = c->n++;
  c->out_t[r] = tb;
  memcpy(c->out_x + r * nx, c->x, nx * sizeof(double));
  memcpy(c->out_q + r * nq, c->q, nq * sizeof(double));
  c->out_code[r] = code;
  c->out_impulse[2 * r] = out[nx + 1];
  c->out_impulse[2 * r + 1] = out[nx + 2];
  return REACHED;
}

/* Run from nominal step c->k to the end, or until the rows could overflow (FULL: empty them, call again). */
int ts_run(ts_call *c) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  ts_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  ts_work work;
  work.arg = malloc(sizeof(double *) * (sz_arg > 4 ? sz_arg : 4));
  work.res = malloc(sizeof(double *) * (sz_res > 1 ? sz_res : 1));
  work.iw = malloc(sizeof(casadi_int) * (sz_iw > 1 ? sz_iw : 1));
  work.w = malloc(sizeof(double) * (sz_w > 1 ? sz_w : 1));
  work.out = malloc(sizeof(double) * (c->nx + 3 + c->nq));
  if (!work.arg || !work.res || !work.iw || !work.w || !work.out) return NO_MEMORY;
  long most = 1;                      /* rows one nominal step can write */
  for (double dt = c->step; 0.5 * dt >= c->min_step * (1 - 1e-12); dt *= 0.5) most *= 2;
  int status = REACHED;
  while (c->k < c->n_nominal) {
    if (c->n + most > c->capacity) {
      status = FULL;
      break;
    }
    double ta = c->t0 + c->k * c->step;
    double tb = c->k + 1 == c->n_nominal ? c->t_final : c->t0 + (c->k + 1) * c->step;
    status = advance(c, &work, ta, tb);
    if (status != REACHED) break;
    c->k++;
  }
  free(work.arg);
  free(work.res);
  free(work.iw);
  free(work.w);
  free(work.out);
  return status;
}
