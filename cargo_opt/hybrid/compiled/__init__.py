"""Compiled event-driven simulation of a hybrid system (the simulator's default method, "dop853").

One shared library per system (built by gcc, cached on disk by
:func:`cargo_opt.hybrid.jit.cached_library`) holds, for every mode, the
CasADi-generated C code of its flow with the quadrature rates appended
((t, x, p) → [ẋ; q̇]), its switching functions, guard values and guard
rates, and for every guard its outcomes' admissibility and resets; and a
driver (``rk_driver.c`` beside this file, its interface with Python in
``rk_driver.h``) that runs a whole simulation in
one call, returning to Python only at the end (or every
``Session.LOG_CAPACITY`` events):

* **Steps.** Dormand–Prince 8(5,3) (Hairer's DOP853; the tableau from
  scipy's ``dop853_coefficients``), error control on the state and the
  segment's quadratures (scaled by atol + rtol·|y|, as scipy's DOP853;
  the state alone on a kinked step, below),
  FSAL, Hairer's automatic first step at every segment start, steps of at
  most ``hmax`` [s] (the simulator's ``window``); a step whose stages are
  not finite (a flow singular past its mode's guards) is retried 4× shorter.
* **Switches.** The arguments of the non-smooth operations in a mode's
  right-hand side (comparisons of ``if_else``, ``fabs``, ``fmax``, ...;
  :func:`switching_functions`) are checked at 17 points of every attempted
  step's interpolant. Two treatments:

  - *Quadratures apart* (the default, for a mode whose flow is smooth, so
    that every switch is its quadratures': Cargo's drivetrain efficiency
    branches, the |I| of the charge): every sign change is located on the
    interpolant (a *kink*); a step with kinks keeps only the state under
    the error control and takes its quadratures, at its end and wherever
    they are read inside it (outputs, events), from 6-point Gauss–Legendre
    rules over the pieces between its kinks, with the state from the
    interpolant. A step without kinks keeps its quadratures under the error
    control (their integrands are smooth on it); a kink costs no rejection.
  - *Steps split* (``Simulator(quadratures_apart=False)``, and always for a
    flow that switches and a variational system's): at the first sign change
    steps end just before the switch (all stages on one branch) until they
    reach it, and the next step starts just past it (within 1e-10 s, the
    state moved by an Euler step). A switch within the minimum step (10
    ulps) of t_final is not split off: the last step ends at t_final.
* **Detection.** Guard values at every step end and at every point of the
  *detection lattice* (the output grid refined to the detection step), the
  states there from the step's 7th-order dense output (three extra stages).
  The guard logic is the CVODES path's
  (:class:`cargo_opt.hybrid.simulation.cvodes_loop._Run`):
  oriented values, arming, grazing offsets and their exit (a grazing guard
  detected below −ε is located at its last fall through zero, which may lie
  in an earlier interval), a crossing = an armed guard < 0; a positive
  discrete minimum that is small against its neighbouring changes is tested
  for a hidden dip with the cubic Hermite interpolant (guard rates by central
  differences on the dense output) and confirmed at the predicted minimum.
* **Location.** Between two detection points of one step, by the Illinois
  method on the dense output, then *refined on the computed trajectory*:
  real DOP853 steps from the step's start to the estimate, Newton corrections
  with the bracket's secant slope until the guard is within event_time_tol/2
  of its zero, so the event state is a step's result, not an interpolation.
* **No endless loops.** Every loop is bounded: a step tried
  ``MAX_ATTEMPTS`` times without being accepted ends the run
  ("integrator_failure", no progress), as do a step below 10 ulps of t
  and more than max_num_steps steps per window.
* **Jumps.** The first admissible outcome
  (:func:`cargo_opt.hybrid.system.first_admissible`), its reset, the new
  mode's entry by the entry rule (:func:`cargo_opt.hybrid.simulation.rules.entry_rule`;
  guards that fire at once cascade), the Zeno and max_events limits, and one event-log row per event; the messages are
  built in Python from the log
  (:func:`cargo_opt.hybrid.simulation.compiled_loop.run_compiled`).
* **Outputs.** Each output lattice point is written (state from the dense
  output, quadratures plus the completed segments') with its mode; rows past
  a located event are dropped; with ``record_events`` both sides of every
  event too.

The package: :mod:`~cargo_opt.hybrid.compiled.library` generates a
system's code and builds or loads its library (:class:`CompiledModes`),
:mod:`~cargo_opt.hybrid.compiled.interface` is the ctypes side of
``rk_driver.h`` (status codes, the call structure, checked against the
library's own layout on load), :mod:`~cargo_opt.hybrid.compiled.session`
runs one simulation through a library (:class:`Session`; the simulator's runs share one
:class:`~cargo_opt.hybrid.compiled.session.Workspace` of buffers per library).

Floating-point results are not the CVODES path's (a different integrator);
both are checked against the same closed forms in the tests, and against
each other on Cargo (tests/test_compiled_integrator.py).
"""

from cargo_opt.hybrid.compiled.interface import (FAILURES, LOG_FULL, MAX_ATTEMPTS, MAX_EVENTS, NO_OUTCOME, REACHED,
                                                 ZENO)
from cargo_opt.hybrid.compiled.library import CompiledModes, switching_functions, system_identity
from cargo_opt.hybrid.compiled.session import Session

__all__ = ["FAILURES", "LOG_FULL", "MAX_ATTEMPTS", "MAX_EVENTS", "NO_OUTCOME", "REACHED", "ZENO",
           "CompiledModes", "Session", "switching_functions", "system_identity"]
