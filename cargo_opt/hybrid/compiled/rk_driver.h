/* The interface between the compiled integrator's driver (rk_driver.c) and Python
 * (cargo_opt/hybrid/compiled/interface.py): the run's status codes, the call structure rk_call that
 * carries a run's settings, buffers, state and counters, and the event rules, exported for tests.
 * Python reads the status codes from this file and mirrors rk_call in ctypes; the library exports
 * rk_call's size and field offsets (rk_call_fields, rk_call_size), which Python compares with its
 * mirror whenever it loads a library. */
#ifndef RK_DRIVER_H
#define RK_DRIVER_H

#include <stddef.h>

/* What rk_run returns (EVENT only internally, between a segment and its event). */
enum rk_status { REACHED = 0, EVENT = 1, LOG_FULL = 2, STEP_TOO_SMALL = -1, TOO_MANY_STEPS = -2, NOT_FINITE = -3,
                 NO_OUTCOME = -4, ZENO = -5, MAX_EVENTS = -6, NO_PROGRESS = -7 };

typedef struct {
  /* per run */
  const double *p;
  const double *lattice;              /* detection lattice (increasing), its last point t_final */
  const unsigned char *output;        /* per lattice point: is an output point */
  long n_lattice;
  double *out_t, *out_x, *out_q;      /* output rows (capacity rows each, row-major) */
  int *out_mode;
  long capacity;
  double rtol, atol, event_tol, hmax, eps, outcome_tol, t_final;
  long max_steps;                     /* per hmax of integration */
  int record_events;                  /* output both sides of every event (else: lattice outputs only) */
  long max_events, zeno_events;
  double zeno_window;
  double *zeno_ring;                  /* zeno_events times */
  /* event log (log_capacity rows) */
  long log_capacity, n_log;
  double *ev_t, *ev_x_before, *ev_x_after, *ev_q;
  int *ev_guard, *ev_before, *ev_after, *ev_outcome;
  /* state */
  int started, mode, fire;            /* fire: a guard that fires at the current point, -1 if none */
  double t;
  double *y;                          /* NY: state and segment quadratures at t */
  double *q_offset;                   /* NQ: quadratures of the completed segments */
  double *orient, *offset;            /* per guard of the current mode: orientation (+-1), detection offset */
  int *armed, *grazing, *two_sided;
  long next, next_start_output, n_out, n_events;
  /* results of a segment */
  double t_end;
  int guard;
  long steps, rejected, rhs_evals, guard_evals, switch_evals, splits, kinks;
} rk_call;

/* One field of rk_call: its name and byte offset. */
typedef struct {
  const char *name;
  size_t offset;
} rk_field;

/* rk_call's fields in declaration order, their number and sizeof(rk_call). */
extern const rk_field rk_call_fields[];
extern const size_t rk_call_field_count, rk_call_size;

/* Run from the current state to t_final, a stop (status < 0) or a full event log (LOG_FULL). */
int rk_run(rk_call *c);

/* The event rules the driver applies, exported so that tests can hold them equal to their Python
 * statement (cargo_opt.hybrid.simulation.rules.entry_rule, cargo_opt.hybrid.system.first_admissible). */
int rk_entry_rule(int ng, const int *dir, const double *g, const double *r, double tau, double eps, double *orient,
                  int *two_sided, int *armed, int *grazing, double *offset);
int rk_first_admissible(int n_out, const int *sizes, const double *adm, double tol);

/* The guard values of a mode at n points (t, x row-major n x NX) into g (n x the mode's guards). */
void rk_guard_values(int mode, long n, const double *t, const double *x, const double *p, double *g);

#endif
