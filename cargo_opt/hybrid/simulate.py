"""Event-driven simulation of a :class:`~cargo_opt.hybrid.system.HybridSystem`.

This is the reference every optimised gait is checked against, so it owns the
event logic instead of relying on CasADi's experimental integrator events
(which silently ignore rising crossings, see ``shared/design/casadi-notes.md``).

Two implementations of the same event logic, chosen by ``method``:

* ``"dop853"`` (default): the whole run in compiled C, a DOP853 integrator
  with dense output around the CasADi-generated code of the system
  (:mod:`cargo_opt.hybrid.compiled`, which describes it). Needs gcc (the
  JIT); without it, or with ``jit=False`` / ``CARGO_OPT_JIT=0``, the
  simulator falls back to ``"adams"``.
* ``"adams"`` / ``"bdf"``: CVODES windows driven from Python, described
  below (a stiff flow needs ``"bdf"``).

The CVODES path:

* **Flow.** Each mode's vector field is integrated by CVODES with adaptive
  error control (``rtol``/``atol``, on the state and, by CVODES' separate
  quadrature error test, on the quadratures). One integrator call covers a
  *window* of N = points_per_window equal intervals. Time is scaled,
  dx/dσ = h·f(t_s + h·σ, x, p) for σ ∈ [0, N], so that the window start
  t_s [s] and the interval h [s] are plain parameters and one integrator per
  mode serves every window and every location trial; the integrators are
  built on first use and cached in :class:`Simulator`, and called through
  CasADi's buffer interface. CVODES restarts at every call, so fewer, longer
  calls are both faster and more accurate: the first window of a segment
  reaches about 1.1× the mode's last duration (where the event is expected;
  on an output lattice, rounded up to whole lattice intervals that divide
  N), then windows double while nothing happens, up to ``window``.
* **Compiled evaluation.** The right-hand sides, guards and outcome maps of
  a system whose expressions are large (Cargo's) are compiled to
  machine code by gcc and cached on disk across processes
  (:mod:`cargo_opt.hybrid.jit`; see :class:`Simulator` for ``jit``); the
  results are the same floating-point numbers as with CasADi's virtual
  machine.
* **Detection.** The guards of the current mode are evaluated on the whole
  window grid by one mapped CasADi Function call and tested at once in numpy:
  a crossing in a guard's direction between two grid points, or a possible
  dip below zero between two positive grid values (a crossing and re-crossing
  inside one interval), which is checked with the cubic Hermite interpolant
  and confirmed by integrating to its minimum. Guard rates along the flow
  (``HybridSystem.guard_rate``; for force guards far costlier than the values)
  are evaluated only at the few points that need them.
* **Location.** The first crossing is located by safeguarded Newton
  iterations (first guess: the root of the cubic Hermite interpolant of the
  guard on the interval; then Newton with the guard rate, bisection when
  Newton leaves the bracket or stalls), each trial integrating from the last
  grid point, to within ``event_time_tol`` [s]. A final Newton correction
  shorter than 1/1000 of a grid interval is taken by one Runge–Kutta step
  instead of a new integration, so an event usually costs one trial.
* **Jump.** The first admissible outcome is taken, by the rule of
  :meth:`HybridSystem.select_outcome`, from one evaluation of all outcomes'
  admissibility vectors and resets (:meth:`Simulator.outcomes`); its reset
  gives the new state, and the new mode is entered (see :meth:`_Run._begin`
  for which guards fire at once on entry).
* **Termination.** ``t_final`` reached, or ``max_events``, or Zeno
  (``zeno_events`` events within ``zeno_window`` seconds), or an integrator
  failure that shorter windows do not cure, or no admissible outcome: the run
  stops with a status and a message naming time and mode, and returns
  everything computed so far.
"""

from __future__ import annotations

import math
import time
import weakref
from collections import deque
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit as _jit
from cargo_opt.hybrid.buffers import Evaluator
from cargo_opt.hybrid.compiled import (FAILURES, MAX_EVENTS, NO_OUTCOME, REACHED, ZENO, CompiledModes, Session,
                                       system_identity)
from cargo_opt.hybrid.system import HybridSystem, Mode

#: Status of a run that reached ``t_final``; anything else is a failure.
COMPLETED = "completed"


class SimulationError(RuntimeError):
    """A simulation stopped before ``t_final`` (see ``SimulationResult.status``)."""


class ZenoError(SimulationError):
    """Events accumulated in time (chattering, Zeno behaviour)."""


@dataclass(frozen=True)
class Event:
    """One discrete transition, exactly as applied by the simulator.

    ``time`` [s] is the located crossing (within ``event_time_tol``);
    ``kind`` is the guard's kind and ``guard_index`` its position in
    ``mode_before``'s guards; ``outcome`` is the outcome's label (its target
    mode when unlabelled); ``x_before`` and ``x_after`` are the states on
    either side of the reset.
    """

    time: float
    kind: str
    guard_index: int
    mode_before: str
    mode_after: str
    outcome: str
    x_before: np.ndarray
    x_after: np.ndarray


@dataclass(frozen=True)
class Segment:
    """One smooth piece of the trajectory in one mode, between two events (times in s).

    ``quadratures`` are the integrals of the system's quadratures over the
    segment, in the order of ``HybridSystem.quadrature_names``.
    """

    mode: str
    t_start: float
    t_end: float
    x_start: np.ndarray
    x_end: np.ndarray
    quadratures: np.ndarray


@dataclass
class SimulationResult:
    """Everything one run produced.

    ``t`` [s], ``x`` (len(t) × nx), ``mode`` and ``q`` (len(t) × nq, the
    quadratures accumulated since t0) form the output grid: t0 + k·output_step
    and t_final when ``output_step`` is given; otherwise every window grid
    point plus both sides of every event (an event time then appears twice:
    the state before, in the old mode, then the state after, in the new one).
    ``events`` and ``segments`` are the exact event log, with
    ``len(segments) == len(events) + 1``; ``t_final``, ``x_final`` and
    ``mode_final`` are where the run ended; ``quadratures`` the totals.
    ``status`` is ``"completed"``, ``"zeno"``, ``"max_events"``,
    ``"integrator_failure"`` or ``"no_admissible_outcome"``, and ``message``
    says what happened, when and in which mode. ``stats`` counts events and
    integrator calls and gives the wall time [s]; for CVODES also windows,
    location steps (integrations to trial times) and window retries after an
    integrator failure; for DOP853 steps, rejected steps (switch splits
    included), right-hand-side, guard and switching-function evaluations and
    switch splits.
    """

    t: np.ndarray
    x: np.ndarray
    mode: list[str]
    q: np.ndarray
    events: list[Event]
    segments: list[Segment]
    t_final: float
    x_final: np.ndarray
    mode_final: str
    quadrature_names: tuple[str, ...]
    quadratures: dict[str, float]
    status: str
    message: str
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run reached ``t_final``."""
        return self.status == COMPLETED

    def event_times(self, kind: str | None = None) -> np.ndarray:
        """Times [s] of all events, or of the events of one guard kind."""
        return np.array([e.time for e in self.events if kind is None or e.kind == kind])

    def raise_for_status(self) -> SimulationResult:
        """Return self if the run completed; raise ZenoError or SimulationError with the message otherwise."""
        if self.status == "zeno":
            raise ZenoError(self.message)
        if not self.ok:
            raise SimulationError(self.message)
        return self


# --------------------------------------------------------------------------- simulator


class Simulator:
    """Event-driven simulator of one hybrid system with fixed integrator settings.

    With ``method="dop853"`` (default) it holds the system's compiled library
    (:meth:`compiled_modes`, built or loaded on the first run); with
    ``"adams"``/``"bdf"`` one CVODES integrator per mode (over
    ``points_per_window`` intervals; windows and location trials differ only
    in the interval length, a parameter), built on first use. Either way
    repeated runs with any p, x0 and horizon reuse them.

    ``rtol``/``atol`` are the relative and absolute tolerances of the state
    and the quadratures (the error control of DOP853, CVODES' tolerances);
    ``points_per_window`` is the number of grid intervals per
    integrator call, at each of which the guards are checked (120 by
    default: with its many divisors, a window on an output lattice can cover
    nearly any whole number of lattice intervals up to 120, and fewer
    windows mean fewer CVODES restarts, ~90 µs each on a Cargo run, while a
    grid point costs ~0.5 µs; for DOP853 it sets the detection lattice
    window/points_per_window); ``method`` is ``"dop853"`` (compiled, see
    :mod:`cargo_opt.hybrid.compiled`; falls back to ``"adams"`` without the
    JIT), ``"adams"`` (Adams–Moulton with functional iteration: cheapest for
    non-stiff mechanics, the Cargo flows included, about 2.5× faster than BDF
    there) or ``"bdf"`` (BDF with Newton iteration, for stiff flows, where
    Adams fails or crawls); ``max_num_steps`` caps CVODES steps per call and
    the minimum step (1e-14 of a grid interval) makes a flow that blows up
    fail fast instead of stalling (for DOP853: steps per ``window`` of
    integration).

    ``jit`` (CVODES path) selects compiled evaluation of the flows, quadrature rates, guards
    and outcome maps (see :mod:`cargo_opt.hybrid.jit`: C code generated by CasADi,
    compiled by gcc, cached on disk across processes; the nudges, a few dozen
    calls per run, stay on the virtual machine): ``True`` compiles all of
    them, ``False`` none (CasADi's SX virtual machine), ``None`` (default)
    those with at least ``JIT_MIN_INSTRUCTIONS`` SX instructions, where the
    compiled code is worth its one-time compilation (for Cargo: the flows,
    the slip modes' quadrature rates, the guards and the outcome maps, 1.5 s
    of compilation once per machine; for a bouncing ball: none). The
    environment variable ``CARGO_OPT_JIT=0`` turns compilation off
    everywhere; a failing compiler falls back to the virtual machine with
    one logged warning. Compiled and virtual-machine evaluation give the
    same floating-point results.
    """

    #: With jit=None, Functions with at least this many SX instructions are compiled.
    JIT_MIN_INSTRUCTIONS = 200

    def __init__(self, system: HybridSystem, *, rtol: float = 1e-10, atol: float = 1e-12,
                 points_per_window: int = 120, method: str = "dop853", max_num_steps: int = 20000,
                 jit: bool | None = None):
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, not {method!r}")
        if points_per_window < 1:
            raise ValueError("points_per_window must be at least 1")
        self.system = system
        self.rtol, self.atol = rtol, atol
        self.points_per_window = int(points_per_window)
        self.method = method
        self._modes: CompiledModes | None = None
        if method == "dop853" and (jit is False or not _jit.enabled()):
            self.method = "adams"  # compiled integration needs the compiler: CVODES on the virtual machine
        self.max_num_steps = int(max_num_steps)
        self.jit = jit
        self._integrators: dict = {}  # mode, or (mode, intervals) when not points_per_window
        self._guards: dict[tuple, ca.Function] = {}  # guard, nudge and outcome Functions
        self._evaluators: dict[tuple, Evaluator] = {}
        self.compiled: set[str] = set()  # names of the Functions evaluated by compiled code

    def compiled_modes(self) -> CompiledModes | None:
        """The system's compiled library (method "dop853"), built or loaded on first use.

        None after a failed build, which falls back to CVODES (``method``
        becomes "adams") with one logged warning.
        """
        if self._modes is None and self.method == "dop853":
            try:
                self._modes = CompiledModes(self.system, identity=system_identity(self.system))
                self.compiled.add("modes")
            except Exception as err:  # noqa: BLE001 - any failure falls back to CVODES
                _jit.fallback(f"compiled integration of {self.system.name!r}", "CVODES", err)
                self.method = "adams"
        return self._modes

    def directions(self, mode: str) -> tuple[np.ndarray, np.ndarray]:
        """(two-sided flags, directions) of the guards of ``mode``, as arrays (cached)."""
        key = ("directions", mode)
        if key not in self._guards:
            guards = self.system.modes[mode].guards
            self._guards[key] = (np.array([g.direction == 0 for g in guards], dtype=bool),
                                 np.array([g.direction for g in guards], dtype=float))
        return self._guards[key]

    def _compiled(self, function: ca.Function, hot: bool = True, **options) -> ca.Function:
        """``function`` (an SX Function) compiled (see the class docstring for when), else itself.

        ``hot`` Functions (evaluated thousands of times per run) get optimised
        code (``jit.FLAGS``), the others code that compiles fast (``jit.LIGHT_FLAGS``).
        """
        if self.jit is False or not _jit.enabled():
            return function
        if self.jit is None and function.n_instructions() < self.JIT_MIN_INSTRUCTIONS:
            return function
        compiled = _jit.compile_function(function, _jit.FLAGS if hot else _jit.LIGHT_FLAGS, options=options or None)
        if compiled is not function:
            self.compiled.add(function.name())
        return compiled

    def guards(self, mode: str, n: int = 1, rates: bool = True) -> ca.Function:
        """(t, x, p) -> (values, rates) of the guards of ``mode`` at n points (rates along its flow).

        With ``rates=False`` only the values. For n > 1, t (1 × n) and x
        (nx × n) hold n points (p is shared) and every output has one column
        per point. The rates of force-like guards are large expressions
        (derivatives of constraint forces along the flow), so they are built
        with common subexpression elimination and evaluated only where needed.
        """
        key = (mode, n, rates)
        if key not in self._guards:
            if n == 1:  # values on every grid point: hot; rates only at the few points that need them
                self._guards[key] = self._compiled(self._guard_function(mode, rates), hot=not rates)
            else:  # a map of the (compiled) single-point Function: nothing more to compile
                single = self.guards(mode, 1, rates)
                self._guards[key] = single.map(f"{mode}_guards{'' if rates else '_values'}_{n}", "serial", n,
                                               [2], [])  # p shared
        return self._guards[key]

    def _guard_function(self, mode: str, rates: bool) -> ca.Function:
        system = self.system
        t, x, p = system.symbols()
        guards = system.modes[mode].guards
        outputs = [ca.vertcat(*[g.function(t, x, p) for g in guards])]
        if rates:
            outputs.append(ca.vertcat(*[system.guard_rate(mode, i)(t, x, p) for i in range(len(guards))]))
        names = ["values", "rates"][:len(outputs)]
        return ca.Function(f"{mode}_guards" + ("" if rates else "_values"), [t, x, p],
                           [ca.densify(o) for o in outputs], ["t", "x", "p"], names, {"cse": True})

    def integrator(self, mode: str, n: int | None = None) -> ca.Function:
        """CVODES integrator of ``mode`` over N = n (default points_per_window) intervals of h [s] from t_s [s].

        Inputs x0 (the state at t_s) and p = [p; t_s; h]; outputs xf
        (nx × N), the states at t_s + k·h, k = 1..N, and qf (nq × N, empty
        when the mode has no quadratures), the quadratures accumulated since
        t_s, under CVODES' quadrature error test.
        """
        key = mode if n is None or n == self.points_per_window else (mode, n)
        if key not in self._integrators:
            self._integrators[key] = self._build_integrator(self.system.modes[mode], n or self.points_per_window)
        return self._integrators[key]

    def nudge(self, mode: str) -> ca.Function:
        """(t, x, p, δ) -> (x(t + δ), ∫ quadratures) by one classical Runge–Kutta step of δ [s].

        Used only to move a located event by the last Newton correction, |δ|
        below a thousandth of a grid interval, where the step's error
        (∝ δ⁵) is far below the integration tolerance.
        """
        key = ("nudge", mode)
        if key not in self._guards:
            system, m = self.system, self.system.modes[mode]
            t, x, p = system.symbols()
            delta = ca.SX.sym("delta")
            nq = len(system.quadrature_names)

            def rates(tk, xk):
                q = m.quadratures(tk, xk, p) if m.quadratures is not None and nq else ca.SX.zeros(nq)
                return m.flow(tk, xk, p), q

            k1, l1 = rates(t, x)
            k2, l2 = rates(t + delta / 2, x + delta / 2 * k1)
            k3, l3 = rates(t + delta / 2, x + delta / 2 * k2)
            k4, l4 = rates(t + delta, x + delta * k3)
            outputs = [x + delta / 6 * (k1 + 2 * k2 + 2 * k3 + k4), delta / 6 * (l1 + 2 * l2 + 2 * l3 + l4)]
            self._guards[key] = ca.Function(  # a few dozen calls per run: not worth compiling
                f"{mode}_nudge", [t, x, p, delta], [ca.densify(o) for o in outputs], ["t", "x", "p", "delta"],
                ["x_next", "dq"], {"cse": True})
        return self._guards[key]

    def outcomes(self, mode: str, index: int) -> ca.Function:
        """(t, x, p) -> (admissibility, resets) of all outcomes of guard ``index`` of ``mode`` at once.

        ``admissibility`` stacks the outcomes' admissibility vectors (none for
        an outcome without one), ``resets`` (nx × outcomes) their post-event
        states, so that an event costs one evaluation; the choice among them
        is :meth:`HybridSystem.select_outcome`'s (see :meth:`_Run._apply`).
        """
        key = ("outcomes", mode, index)
        if key not in self._guards:
            t, x, p = self.system.symbols()
            outcomes = self.system.modes[mode].guards[index].outcomes
            checks = [o.admissible(t, x, p) for o in outcomes if o.admissible is not None]
            admissibility = ca.vertcat(*checks) if checks else ca.SX(0, 1)
            resets = ca.horzcat(*[o.reset(t, x, p) for o in outcomes])
            self._guards[key] = self._compiled(ca.Function(
                f"{mode}_guard{index}_outcomes", [t, x, p], [ca.densify(admissibility), ca.densify(resets)],
                ["t", "x", "p"], ["admissibility", "resets"], {"cse": True}), hot=False)
        return self._guards[key]

    def evaluator(self, kind: str, mode: str, n: int = 1, rates: bool = False) -> Evaluator:
        """Cached numpy evaluator of ``integrator(mode, n)`` ("flow"), ``nudge(mode)``, ``guards(mode, n, rates)``
        or ``outcomes(mode, n)`` ("outcomes", n the guard index)."""
        key = (kind, mode, n, rates)
        if key not in self._evaluators:
            if kind == "flow":  # n: the number of intervals
                self._evaluators[key] = Evaluator(self.integrator(mode, n), ("x0", "p"), ("xf", "qf"))
            elif kind == "nudge":
                self._evaluators[key] = Evaluator(self.nudge(mode), ("t", "x", "p", "delta"), ("x_next", "dq"))
            elif kind == "outcomes":
                self._evaluators[key] = Evaluator(self.outcomes(mode, n), ("t", "x", "p"),
                                                   ("admissibility", "resets"))
            else:
                outputs = ("values", "rates") if rates else ("values",)
                self._evaluators[key] = Evaluator(self.guards(mode, n, rates), ("t", "x", "p"), outputs)
        return self._evaluators[key]

    def _build_integrator(self, mode: Mode, n: int) -> ca.Function:
        system = self.system
        t, x, p = system.symbols()
        sigma, t_s, h = ca.SX.sym("sigma"), ca.SX.sym("t_s"), ca.SX.sym("h")
        scaled_time = t_s + h * sigma
        pz = ca.vertcat(p, t_s, h)
        opts = {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": self.max_num_steps,
                "min_step_size": 1e-14, "linear_multistep_method": self.method,
                "nonlinear_solver_iteration": "functional" if self.method == "adams" else "newton",
                "disable_internal_warnings": True, "show_eval_warnings": False}
        parts = {"ode": h * mode.flow(scaled_time, x, p)}
        if mode.quadratures is not None and system.quadrature_names:
            parts["quad"] = h * mode.quadratures(scaled_time, x, p)
            opts["quad_err_con"] = True  # without it CVODES quadratures can be off by percents
        # one Function per output: CVODES evaluates the state and the quadrature rates separately
        functions = {key: ca.Function(f"{system.name}_{mode.name}_{key}", [sigma, x, pz], [ca.densify(expr)],
                                      ["t", "x", "p"], [key], {"cse": True}) for key, expr in parts.items()}
        compiled = {key: self._compiled(f, enable_fd=True)  # CVODES' set-up asks for Jacobians (used by BDF only)
                    for key, f in functions.items()}
        if all(compiled[key] is functions[key] for key in parts):
            dae = {"t": sigma, "x": x, "p": pz, **parts}
        else:
            s, xx, pp = ca.MX.sym("sigma"), ca.MX.sym("x", x.numel()), ca.MX.sym("p", pz.numel())
            dae = {"t": s, "x": xx, "p": pp, **{key: f(s, xx, pp) for key, f in compiled.items()}}
        grid = [float(k) for k in range(1, n + 1)]
        name = f"{system.name}_{mode.name}" + ("" if n == self.points_per_window else f"_{n}")
        return ca.integrator(name, "cvodes", dae, 0.0, grid, opts)

    def run(self, x0, mode: str, t_final: float, p=None, *, t0: float = 0.0, output_step: float | None = None,
            window: float = 0.5, max_events: int = 10000, event_time_tol: float = 1e-10,
            zeno_events: int = 50, zeno_window: float = 1e-6, guard_zero_tol: float = 1e-9) -> SimulationResult:
        """Simulate from state ``x0`` in ``mode`` at time ``t0`` [s] to ``t_final`` [s].

        ``p`` defaults to the system's default parameters. ``output_step`` [s]
        selects a fixed output grid (guards are then checked on a lattice that
        contains it, spaced at most window/points_per_window). ``window`` [s]
        is the longest stretch one integrator call covers (CVODES; the first
        window of a segment is about 1.1× the mode's last duration), guards
        being checked at points_per_window equally spaced points of each
        window; for DOP853 it is the longest step, guards being checked at
        every step end and on the lattice of spacing at most
        window/points_per_window.
        ``event_time_tol`` [s] bounds the error of each located event time
        relative to the computed trajectory (the trajectory itself carries the
        integration error set by rtol/atol). The run stops with status
        ``"max_events"`` after ``max_events`` events and ``"zeno"`` when
        ``zeno_events`` consecutive events fall within ``zeno_window`` [s].
        ``guard_zero_tol`` (in guard units) is how close to zero a guard must
        be at mode entry to count as *at* zero (see :meth:`_Run._begin`).
        """
        system = self.system
        if mode not in system.modes:
            raise KeyError(f"{system.name}: unknown mode {mode!r}; known: {', '.join(system.modes)}")
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.size != system.nx:
            raise ValueError(f"{system.name}: x0 has {x0.size} entries, the state has {system.nx}")
        p = system.default_parameters if p is None else np.asarray(p, dtype=float).ravel()
        if p.size != system.np:
            raise ValueError(f"{system.name}: p has {p.size} entries, expected {system.np}")
        if min(window, event_time_tol, zeno_window) <= 0 or (output_step is not None and output_step <= 0):
            raise ValueError("window, event_time_tol, zeno_window and output_step must be positive")
        n = self.points_per_window
        grid = (_FreeGrid(t0, t_final, n, window / n) if output_step is None
                else _FixedGrid(t0, t_final, output_step, window / n, n))
        settings = _Settings(window, max_events, event_time_tol, zeno_events, zeno_window, guard_zero_tol)
        modes = self.compiled_modes()
        if modes is not None:
            return _run_compiled(self, modes, grid, settings, p, float(t0), x0, mode, float(t_final))
        return _Run(self, grid, settings, p).execute(float(t0), x0, mode, float(t_final))


#: Integration methods: compiled DOP853 (default), CVODES Adams–Moulton or BDF.
METHODS = ("dop853", "adams", "bdf")

_SIMULATORS: dict[int, dict[tuple, Simulator]] = {}


def simulator_for(system: HybridSystem, **options) -> Simulator:
    """The cached :class:`Simulator` of ``system`` with these constructor options.

    Cached per system object and dropped with it, so that :func:`simulate`
    builds each integrator once per system and options (a system must not be
    changed after its first simulation). A Simulator evaluates into shared
    buffers: use one per thread.
    """
    key = id(system)
    if key not in _SIMULATORS:
        _SIMULATORS[key] = {}
        weakref.finalize(system, _SIMULATORS.pop, key, None)
    cache = _SIMULATORS[key]
    options_key = tuple(sorted(options.items()))
    if options_key not in cache:
        cache[options_key] = Simulator(system, **options)
    return cache[options_key]


def simulate(system: HybridSystem, x0, mode: str, t_final: float, p=None, *, t0: float = 0.0,
             rtol: float = 1e-10, atol: float = 1e-12, output_step: float | None = None,
             max_events: int = 10000, event_time_tol: float = 1e-10, window: float = 0.5,
             points_per_window: int = 120, method: str = "dop853", max_num_steps: int = 20000,
             jit: bool | None = None,
             zeno_events: int = 50, zeno_window: float = 1e-6, guard_zero_tol: float = 1e-9) -> SimulationResult:
    """Simulate ``system`` from ``x0`` in ``mode`` over [t0, t_final] [s]; see :meth:`Simulator.run`.

    ``method``: ``"dop853"`` (compiled, default), ``"adams"`` or ``"bdf"``
    (CVODES), see :class:`Simulator`. The integrators are cached per system
    and (rtol, atol, points_per_window, method, max_num_steps, jit), so
    repeated calls cost no rebuilding.
    """
    sim = simulator_for(system, rtol=rtol, atol=atol, points_per_window=points_per_window, method=method,
                        max_num_steps=max_num_steps, jit=jit)
    return sim.run(x0, mode, t_final, p, t0=t0, output_step=output_step, window=window, max_events=max_events,
                   event_time_tol=event_time_tol, zeno_events=zeno_events, zeno_window=zeno_window,
                   guard_zero_tol=guard_zero_tol)


# --------------------------------------------------------------------------- window grids


@dataclass(frozen=True)
class _Window:
    """One integrator call: intervals of h [s] from t_s to ``times`` (output flags the output points)."""

    t_s: float
    h: float
    times: np.ndarray
    output: np.ndarray

    @property
    def n(self) -> int:
        return len(self.times)


class _FreeGrid:
    """n equal intervals per window, the last window stretched or shrunk to end at t_final.

    Every grid point is output, and so are both sides of every event.
    """

    records_events = True

    def __init__(self, t0: float, t_final: float, n: int, detect_step: float):
        self.t0, self.t_final, self.n, self.detect_step = t0, t_final, n, detect_step

    def lattice(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, output flags) of the compiled integrator: t0 + k·detect_step and t_final, all output."""
        count = max(0, math.ceil((self.t_final - self.t0) / self.detect_step - 1e-9))
        times = self.t0 + self.detect_step * np.arange(1, count + 1)
        times = np.append(times[times < self.t_final], self.t_final)
        return times, np.ones(times.size, dtype=bool)

    def next_window(self, t: float, length: float, at_most: bool = False) -> _Window:
        """The window of about ``length`` [s] starting at ``t`` (``at_most``: see _FixedGrid)."""
        last = self.t_final - t <= 1.5 * length
        h = (self.t_final - t if last else length) / self.n
        times = t + h * np.arange(1, self.n + 1)
        if last:
            times[-1] = self.t_final
        return _Window(t, h, times, np.ones(self.n, dtype=bool))

    def records_start(self, t: float) -> bool:
        """Whether the state at a segment start (t0 or just after an event) is output."""
        return True


class _FixedGrid:
    """Windows aligned to the lattice t0 + j·spacing, spacing = output_step/m ≤ the detection step.

    Every m-th lattice point and t_final are output points. Every window has
    n equal intervals. From a lattice point it covers k lattice intervals, k
    the largest divisor of n that fits the requested length and ends before
    the last lattice interval, so that every (n/k)-th grid point is a lattice
    point; off the lattice (after an event), for a request shorter than one
    lattice interval and for the last interval (which ends exactly at
    t_final), it runs to the next lattice point or for the requested length.
    """

    records_events = False

    def __init__(self, t0: float, t_final: float, output_step: float, detect_step: float, n: int):
        self.m = max(1, math.ceil(output_step / detect_step - 1e-9))
        self.spacing = output_step / self.m
        last = max(0, math.floor((t_final - t0) / self.spacing + 1e-9))
        times = t0 + self.spacing * np.arange(last + 1)
        if t_final - times[-1] > 1e-12 * max(1.0, abs(t_final)):
            times = np.append(times, t_final)
        times[-1] = max(t_final, t0)
        self.times = times
        self.n = n
        self.divisors = [k for k in range(1, n + 1) if n % k == 0]
        self.k = np.arange(1, n + 1)
        self.next_start_output = 0  # first lattice index a segment start may still output

    def _is_output(self, j):
        return (j % self.m == 0) | (j == len(self.times) - 1)

    def lattice(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, output flags) of the compiled integrator: the lattice and its output points."""
        return self.times, self._is_output(np.arange(len(self.times)))

    def next_window(self, t: float, length: float, at_most: bool = False) -> _Window:
        """The window of about ``length`` [s] starting at ``t`` (t0 ≤ t < t_final).

        Its lattice intervals are rounded up to a divisor of n (see
        :meth:`_divisor`), or down with ``at_most`` (a retry after a failure,
        which must be shorter than the failed window).
        """
        i = int(np.searchsorted(self.times, t, side="right"))  # first lattice point after t
        last = len(self.times) - 1
        aligned = self.times[i - 1] == t and i < last
        intervals = length / self.spacing
        wanted = math.floor(intervals + 1e-9) if at_most else math.ceil(intervals - 1e-9)
        wanted = min(last - i, wanted) if aligned else 0
        k = self.k
        if wanted == 0:
            end = self.times[i] if length >= self.times[i] - t else t + length
            h = (end - t) / self.n
            times = t + h * k
            times[-1] = end
            output = (k == self.n) & (end == self.times[i]) & self._is_output(i)
            return _Window(t, h, times, output)
        divisor = max(d for d in self.divisors if d <= wanted) if at_most else self._divisor(wanted, last - i)
        per = self.n // divisor  # grid intervals per lattice interval
        h = self.spacing / per
        times = t + h * k
        on_lattice = k % per == 0
        lattice = i - 1 + k // per
        times[on_lattice] = self.times[lattice[on_lattice]]
        return _Window(t, h, times, on_lattice & self._is_output(lattice))

    def _divisor(self, wanted: int, available: int) -> int:
        """Lattice intervals of a window: the smallest divisor of n ≥ wanted (n if none), at most ``available``.

        Rounding up: integrating a few lattice intervals past the expected
        event costs less than the extra window (a CVODES restart) that
        rounding down would need to reach it.
        """
        up = next((d for d in self.divisors if d >= wanted), self.n)
        return up if up <= available else max(d for d in self.divisors if d <= available)

    def records_start(self, t: float) -> bool:
        """Whether t (t0, or an event exactly on the lattice) is an output point not yet output."""
        j = int(np.searchsorted(self.times, t))
        if j < len(self.times) and self.times[j] == t and j >= self.next_start_output and self._is_output(j):
            self.next_start_output = j + 1
            return True
        return False


# --------------------------------------------------------------------------- one run


@dataclass(frozen=True)
class _Settings:
    window: float
    max_events: int
    event_time_tol: float
    zeno_events: int
    zeno_window: float
    guard_zero_tol: float


@dataclass(frozen=True)
class _Point:
    """A state on the current segment: time [s], state, segment quadratures, guard values and rates.

    ``r`` is None until the rates are needed (they can cost far more than the values).
    """

    t: float
    x: np.ndarray
    q: np.ndarray
    g: np.ndarray
    r: np.ndarray | None


class _Stop(Exception):
    """Internal: ends a run with a status and a message."""

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


class _Run:
    """State and logs of one simulation run (see the module docstring for the algorithm).

    Guards are handled through their *oriented* values w = orientation·g,
    chosen per segment so that every guard fires when w goes from > 0 to ≤ 0:
    orientation +1 for falling guards, −1 for rising ones, and for two-sided
    guards the sign they start the segment with. A guard is *armed* once w has
    been > 0 on the segment (or was at zero at entry); only armed guards fire.
    """

    #: Failing windows are retried 8× shorter down to this many event tolerances.
    MIN_FAILING_WINDOW = 100
    #: First window of a segment: this times the mode's last duration (clamped to [window/16, window]).
    LENGTH_FACTOR = 1.1

    def __init__(self, sim: Simulator, grid, settings: _Settings, p: np.ndarray):
        self.sim, self.system, self.grid, self.settings, self.p = sim, sim.system, grid, settings, p
        self.nq = len(self.system.quadrature_names)
        self.pz = np.concatenate([p, [0.0, 0.0]])  # integrator parameters: p, t_s, h
        self.out_t, self.out_x, self.out_mode, self.out_q = [], [], [], []
        self.events: list[Event] = []
        self.segments: list[Segment] = []
        self.recent_events: deque[float] = deque(maxlen=max(1, settings.zeno_events))
        self.q_done = np.zeros(self.nq)  # quadratures of the completed segments
        self.durations: dict[str, float] = {}  # last duration [s] of each mode, to size windows
        self.stats = {"windows": 0, "location_steps": 0, "retries": 0}

    # -- driver

    def execute(self, t0: float, x0: np.ndarray, mode: str, t_final: float) -> SimulationResult:
        """Run to t_final or to the first stop; always returns a result."""
        wall = time.perf_counter()
        status, message = COMPLETED, f"reached t_final = {t_final:.12g} s"
        try:
            self._cascade(self._begin(mode, t0, x0))
            while self.point.t < t_final:
                self._advance()
        except _Stop as stop:
            status, message = stop.status, str(stop)
        self._close_segment()
        self.stats.update(events=len(self.events), wall_time=time.perf_counter() - wall,
                          integrator_calls=self.stats["windows"] + self.stats["location_steps"])
        return self._result(status, message)

    def _advance(self):
        """Integrate one window; accept it up to its first event and apply that event."""
        start = self.point
        window, X, Q, G = self._integrate_window(start)
        Q = start.q[:, None] + Q
        hit = self._first_crossing(start, window.times, X, Q, G)
        accepted = window.n if hit is None else hit[0]
        self._record(window.times[:accepted], X[:, :accepted], Q[:, :accepted], window.output[:accepted])
        if hit is None:
            self.point = _Point(window.times[-1], X[:, -1], Q[:, -1], G[:, -1], None)
            self._accept_guards(G)
            span = window.times[-1] - start.t  # shorter than asked when aligning to the output grid
            remaining = self.length - span  # of the stretch asked for (where the event is expected)
            self.length = min(self.settings.window, remaining if remaining > 0.05 * span else 2 * span)
            return
        _, left, candidates = hit
        self.point = left  # the last accepted point, should the location fail
        point, index = self._locate_first(left, candidates)
        if self.grid.records_events:
            self._record([point.t], point.x[:, None], point.q[:, None], [True])
        self._cascade(index, point)

    # -- integration

    def _integrate_window(self, start: _Point):
        """(window, X, Q, G) of the next window, 8× shorter after each integrator failure.

        A mode's flow may be singular beyond its own guards (a slip mode past
        liftoff, say), where a window would otherwise fail before the event
        that ends the mode is seen. The run stops once a window shorter than
        MIN_FAILING_WINDOW event tolerances fails: the flow itself is singular
        there, as close as that.
        """
        length, retry = self.length, False
        while True:
            window = self.grid.next_window(start.t, length, at_most=retry)
            span = window.times[-1] - start.t
            try:
                X, Q = self._integrate(start, window.h, window.n)
            except _Stop:
                if span <= self.MIN_FAILING_WINDOW * self.settings.event_time_tol:
                    raise
                self.stats["retries"] += 1
                length, retry = span / 8, True
                continue
            self.stats["windows"] += 1
            G = self.sim.evaluator("guards", self.mode, window.n)(window.times, X, self.p)[0]
            return window, X, Q, G

    def _integrate(self, start: _Point, h: float, n: int):
        """States X (nx × n) and quadratures Q since start (nq × n) at start.t + k·h [s], k = 1..n.

        The integrator is called on its own, not inside an MX Function with
        the guards, because CasADi prints the inputs of a failing nested call
        to stderr, which would be noise for the failures that retries with
        shorter windows expect.
        """
        self.pz[-2:] = start.t, h
        try:
            X, Q = self.sim.evaluator("flow", self.mode, n)(start.x, self.pz)
        except RuntimeError as err:
            reason = str(err).strip().splitlines()[-1]
            hint = " (if the flow is stiff, try method='bdf')" if self.sim.method == "adams" else ""
            end = start.t + n * h
            raise _Stop("integrator_failure", f"integrator failed in mode {self.mode!r} on [{start.t:.12g}, "
                                              f"{end:.12g}] s: {reason}{hint}") from None
        return X, Q if Q.size else np.zeros((self.nq, X.shape[1]))

    def _step_to(self, start: _Point, t: float) -> _Point:
        """The point at time ``t`` [s] > start.t, with guard rates, integrating from ``start``."""
        self.stats["location_steps"] += 1
        X, Q = self._integrate(start, t - start.t, 1)  # one interval: only its end is needed
        g, r = self.sim.evaluator("guards", self.mode, rates=True)(t, X[:, -1], self.p)
        return _Point(t, X[:, -1], start.q + Q[:, -1], g.ravel(), r.ravel())

    def _nudge(self, point: _Point, t: float) -> _Point:
        """The point moved along the flow to time ``t`` [s] (close to point.t) by one Runge–Kutta step."""
        x, dq = self.sim.evaluator("nudge", self.mode)(point.t, point.x, self.p, t - point.t)
        g = self.sim.evaluator("guards", self.mode)(t, x, self.p)[0]
        return _Point(t, x.ravel(), point.q + dq.ravel(), g.ravel(), None)

    def _with_rates(self, *points: _Point) -> list[_Point]:
        """The points with their guard rates, evaluated in one call for those that lack them."""
        missing = [k for k, pt in enumerate(points) if pt.r is None]
        if not missing:
            return list(points)
        fun = self.sim.evaluator("guards", self.mode, len(missing), rates=True)
        rates = fun([points[k].t for k in missing], np.column_stack([points[k].x for k in missing]), self.p)[1]
        points = list(points)
        for column, k in enumerate(missing):
            pt = points[k]
            points[k] = _Point(pt.t, pt.x, pt.q, pt.g, rates[:, column])
        return points

    # -- segments, mode entry and jumps

    def _w(self, values: np.ndarray) -> np.ndarray:
        """Guard values (one row per guard) oriented to fire when going from > 0 to ≤ 0."""
        return self.orientation[:, None] * values if values.ndim == 2 else self.orientation * values

    def _begin(self, mode: str, t: float, x: np.ndarray) -> int | None:
        """Open a segment in ``mode`` at (t, x); return the guard that fires at once, if any.

        With τ = 10·event_time_tol [s] and ε = guard_zero_tol, a guard's rate
        ẇ is *significant* when |ẇ|·τ > ε, and the guard is *at zero* when
        |w| ≤ ε + |ẇ|·τ. A one-sided guard fires at entry when its rate is
        significant and negative and it is, or within τ will be, more than ε
        past zero: it has crossed, or is about to. One at zero that does not
        fire is armed: moving away (as the slip guard v_T = 0 just after slip
        onset), it fires when it crosses back. One at zero with an
        insignificant rate starts *grazing* (the gap at liftoff, where the
        normal velocity is zero as well): rounding and the integration error
        can put it a little below zero while the flow lifts it away, so until
        it has exceeded +ε its crossing is detected only once it is below −ε
        (and then located at zero, as any other). One clearly on the wrong
        side has to come back first. A two-sided guard never fires at entry;
        grazing, it takes the sign it has on leaving [−ε, ε] as orientation.
        The first firing guard, in declaration order, wins.
        """
        self.mode = mode
        g, r = (v.ravel() for v in self.sim.evaluator("guards", mode, 1, rates=True)(t, x, self.p))
        self.point = _Point(t, x, np.zeros(self.nq), g, r)
        self.segment_start = (t, x)
        window = self.settings.window
        expected = self.LENGTH_FACTOR * self.durations.get(mode, window)
        self.length = min(window, max(window / 16, expected))
        if self.grid.records_start(t):
            self._record([t], x[:, None], np.zeros((self.nq, 1)), [True])
        tau, eps = 10 * self.settings.event_time_tol, self.settings.guard_zero_tol
        significant = np.abs(r) * tau > eps
        at_zero = np.abs(g) <= eps + np.abs(r) * tau
        two_sided, directions = self.sim.directions(mode)
        entry_sign = np.where(np.where(at_zero, r, g) < 0, -1.0, 1.0)
        self.orientation = np.where(two_sided, entry_sign, -directions)
        w, rate = self.orientation * g, self.orientation * r
        fire = ~two_sided & significant & (rate < 0) & (w + rate * tau < -eps)
        self.armed = ~fire & ((w > 0) | at_zero)
        self.two_sided = two_sided
        self.grazing = self.armed & at_zero & ~significant
        self.grazing_offset = np.where(self.grazing, np.where(two_sided, np.inf, eps), 0.0)
        self.offset = self.grazing_offset  # added to w for detection (not location)
        self.grazing_exit = np.full(g.size, np.iinfo(np.int64).max)  # see _detection_w
        return int(np.argmax(fire)) if fire.any() else None

    def _cascade(self, index: int | None, point: _Point | None = None):
        """Apply guard ``index``'s event at ``point`` (default: the current point), then any it triggers."""
        while index is not None:
            index = self._apply(index, self.point if point is None else point)
            point = None

    def _apply(self, index: int, point: _Point) -> int | None:
        """Close the segment at ``point``, apply guard ``index``'s outcome, open the next segment."""
        self.point = point
        guard = self.system.modes[self.mode].guards[index]
        outcome, x_plus = self._select_outcome(index, guard, point)
        self._close_segment()
        self.events.append(Event(point.t, guard.kind, index, self.mode, outcome.target,
                                 outcome.label or outcome.target, point.x, x_plus))
        fires = self._begin(outcome.target, point.t, x_plus)
        self._check_event_limits(point.t)
        return fires

    def _select_outcome(self, index: int, guard, point: _Point):
        """(outcome, post-event state), see :func:`_choose_outcome`."""
        return _choose_outcome(self.sim, self.mode, index, point.t, point.x, self.p)

    def _check_event_limits(self, t: float):
        """Stop on Zeno (zeno_events events within zeno_window seconds) or after max_events."""
        recent = self.recent_events
        recent.append(t)
        if len(recent) == recent.maxlen and recent[-1] - recent[0] <= self.settings.zeno_window:
            raise _Stop("zeno", _zeno_message(list(recent), self.events[-1]))
        if len(self.events) >= self.settings.max_events:
            raise _Stop("max_events", f"max_events = {self.settings.max_events} reached at t = {t:.12g} s")

    # -- detection and location

    def _first_crossing(self, start: _Point, times: np.ndarray, X, Q, G):
        """(k, left point, [(guard, post-crossing point)]) for the first interval with a crossing, or None.

        Interval k runs from grid point k−1 (the window start for k = 0) to
        grid point k, so k also counts the grid points before it. A sign
        change in a guard's direction counts, and so does a dip below zero
        between two positive values: intervals next to a positive discrete
        minimum of a guard that is small against the neighbouring changes are
        tested with the cubic Hermite interpolant (which needs the rates at
        both ends), and a predicted dip is confirmed by integrating to it.
        """
        if G.shape[0] == 0:
            return None
        w = self._detection_w(np.hstack([start.g[:, None], G]))
        crossed = w[:, 1:] < 0  # an exact zero (a quantised gap, say) is a touch, not a crossing
        suspect = _dip_suspects(w)
        if not (crossed.any() or suspect.any()):
            return None
        armed = np.logical_or.accumulate(np.hstack([self.armed[:, None], w[:, 1:] > 0]), axis=1)[:, :-1]
        crossed &= armed
        suspect &= armed
        if start.r is not None:  # known to rise at the start: no dip in the first interval
            suspect[:, 0] &= self.orientation * start.r < 0
        for k in np.flatnonzero((crossed | suspect).any(axis=0)):
            self.offset = np.where(k + 1 >= self.grazing_exit, 0.0, self.grazing_offset)
            left = start if k == 0 else _Point(times[k - 1], X[:, k - 1], Q[:, k - 1], G[:, k - 1], None)
            right = _Point(times[k], X[:, k], Q[:, k], G[:, k], None)
            left, right = self._with_rates(left, right)
            candidates = [(i, right) for i in np.flatnonzero(crossed[:, k])]
            for i in np.flatnonzero(suspect[:, k] & ~crossed[:, k]):
                probe = self._probe_dip(i, left, right)
                if probe is not None:
                    candidates.append((i, probe))
            if candidates:
                return k, left, candidates
        return None

    def _detection_w(self, raw: np.ndarray) -> np.ndarray:
        """Oriented guard values plus detection offsets on a window (guards × points, the first its start).

        A grazing guard keeps the offset ε (∞ if two-sided) up to the first
        point where it is past +ε (outside [−ε, ε] if two-sided, whose
        orientation is then the sign there); ``grazing_exit`` keeps that index
        (beyond the window while it is still grazing).
        """
        eps = self.settings.guard_zero_tol
        self.grazing_exit = np.full(raw.shape[0], raw.shape[1])
        w = self._w(raw) + self.grazing_offset[:, None]
        for i in np.flatnonzero(self.grazing):
            oriented = self.orientation[i] * raw[i]
            outside = np.flatnonzero(np.abs(oriented) > eps if self.two_sided[i] else oriented > eps)
            if outside.size:
                j = self.grazing_exit[i] = outside[0]
                if oriented[j] < 0:
                    self.orientation[i] = -self.orientation[i]
                w[i, j:] = self.orientation[i] * raw[i, j:]
        return w

    def _accept_guards(self, G: np.ndarray):
        """After an event-free window: arm the guards that were positive, end the grazing that ended."""
        left = self.grazing_exit <= G.shape[1]
        self.grazing &= ~left
        self.grazing_offset = np.where(left, 0.0, self.grazing_offset)
        self.offset = self.grazing_offset
        self.armed |= (self._w(G) > 0).any(axis=1)

    def _probe_dip(self, i: int, left: _Point, right: _Point) -> _Point | None:
        """The point at the Hermite minimum of guard i between left and right if it is past zero there."""
        o, span = self.orientation[i], right.t - left.t
        offset = self.offset[i]
        theta = _hermite_dip(o * left.g[i] + offset, o * right.g[i] + offset, o * left.r[i] * span,
                             o * right.r[i] * span)
        if theta is None:
            return None
        probe = self._step_to(left, left.t + theta * span)
        return probe if o * probe.g[i] + offset < 0 else None

    def _locate_first(self, left: _Point, candidates):
        """(point, guard index) of the earliest located crossing among ``candidates``."""
        def chord_root(candidate):
            i, right = candidate
            w0, w1 = max(self._w(left.g)[i], 0.0), self._w(right.g)[i]
            return left.t + w0 * (right.t - left.t) / (w0 - w1) if w0 > w1 else right.t

        best = None
        for i, right in sorted(candidates, key=chord_root):
            if best is not None:
                if self._w(best[0].g)[i] >= 0:
                    continue  # guard i has not crossed yet at the earliest crossing found so far
                right = best[0]
            best = (self._locate(i, left, right), i)
        return best

    def _locate(self, i: int, left: _Point, right: _Point) -> _Point:
        """The point at guard i's crossing in (left.t, right.t], within event_time_tol [s].

        Safeguarded Newton (as Numerical Recipes' rtsafe) on the bracket
        [lo, hi], lo before the crossing and hi after it. The first trial is
        the root of the cubic Hermite interpolant of the guard on the bracket;
        then Newton steps from the latest point with the guard rate, replaced
        by bisection when they leave the bracket or do not halve the step
        before last. It returns the latest point once the Newton step from it
        is shorter than tol/2 (that close to the crossing, on either side), or
        the post-crossing end once the bracket is shorter than tol. Every
        trial integrates from ``left`` (a fresh CVODES start, the main cost);
        a Newton step shorter than 1/1000 of the interval is instead taken by
        :meth:`Simulator.nudge` from the latest point, accepted when the guard
        is then within tol/2 of its crossing.
        """
        tol = self.settings.event_time_tol
        o = self.orientation[i]
        lo, hi = left.t, right
        latest = right
        step_before_last = step = np.inf
        for iteration in range(200):
            w, rate = o * latest.g[i], o * latest.r[i]
            newton = latest.t - w / rate if rate < 0 else np.nan  # w falls through zero at the crossing
            if w == 0 or abs(newton - latest.t) <= 0.5 * tol:
                return latest
            if abs(newton - latest.t) <= 1e-3 * (right.t - left.t):
                nudged = self._nudge(latest, newton)
                if abs(o * nudged.g[i]) <= 0.5 * tol * abs(rate):
                    return nudged
            if hi.t - lo <= tol:
                return hi
            if iteration == 0:
                span = hi.t - lo
                candidate = lo + span * _hermite_root(o * left.g[i], w, o * left.r[i] * span, rate * span)
            elif (iteration < 100 and lo < newton < hi.t
                  and abs(newton - latest.t) <= 0.5 * abs(step_before_last)):
                candidate = newton
            else:
                candidate = lo + 0.5 * (hi.t - lo)
            margin = 0.25 * min(tol, hi.t - lo)
            candidate = min(max(candidate, lo + margin), hi.t - margin)
            step_before_last, step = step, candidate - latest.t
            latest = self._step_to(left, candidate)
            if o * latest.g[i] <= 0:
                hi = latest
            else:
                lo = candidate
        return hi

    # -- logs

    def _close_segment(self):
        t_start, x_start = self.segment_start
        point = self.point
        self.segments.append(Segment(self.mode, t_start, point.t, x_start, point.x, point.q))
        self.durations[self.mode] = point.t - t_start
        self.q_done = self.q_done + point.q

    def _record(self, times, X, Q, mask):
        """Append the flagged grid points; Q holds the quadratures since the segment start."""
        mask = np.asarray(mask, dtype=bool)
        count = int(mask.sum())
        if count:
            self.out_t.append(np.asarray(times)[mask])
            self.out_x.append(X[:, mask].T)
            self.out_q.append(self.q_done + Q[:, mask].T)
            self.out_mode += [self.mode] * count

    def _result(self, status: str, message: str) -> SimulationResult:
        final = self.segments[-1]
        names = self.system.quadrature_names
        return SimulationResult(
            t=np.concatenate(self.out_t), x=np.concatenate(self.out_x), mode=self.out_mode,
            q=np.concatenate(self.out_q), events=self.events, segments=self.segments,
            t_final=final.t_end, x_final=final.x_end, mode_final=final.mode, quadrature_names=names,
            quadratures=dict(zip(names, self.q_done.tolist())), status=status, message=message, stats=self.stats)


def _choose_outcome(sim: Simulator, mode: str, index: int, t: float, x: np.ndarray, p: np.ndarray,
                    tol: float = 1e-10):
    """(outcome, post-event state): the first outcome whose admissibility entries are all ≥ −tol.

    As :meth:`HybridSystem.select_outcome` (same rule, tolerance and
    message), from one evaluation of all outcomes' admissibility and resets;
    raises _Stop("no_admissible_outcome") when none holds.
    """
    guard = sim.system.modes[mode].guards[index]
    admissibility, resets = sim.evaluator("outcomes", mode, index)(t, x, p)
    admissibility = admissibility.ravel()
    start, worst = 0, []
    for k, outcome in enumerate(guard.outcomes):
        if outcome.admissible is None:
            return outcome, resets[:, k].copy()
        size = outcome.admissible.numel_out(0)
        values = admissibility[start:start + size]
        start += size
        if np.all(values >= -tol):
            return outcome, resets[:, k].copy()
        worst.append(f"{outcome.label or outcome.target}: min {values.min():.3e}")
    raise _Stop("no_admissible_outcome", f"in mode {mode!r}: guard {guard.kind!r}: no admissible outcome "
                                         f"at t={t:.9g} ({'; '.join(worst)})")


def _zeno_message(recent: list[float], last: Event) -> str:
    return (f"Zeno/chattering: {len(recent)} events within {recent[-1] - recent[0]:.3g} s up to t = "
            f"{recent[-1]:.12g} s (last: {last.kind!r}, {last.mode_before!r} -> {last.mode_after!r})")


def _run_compiled(sim: Simulator, modes: CompiledModes, grid, settings: _Settings, p: np.ndarray, t0: float,
                  x0: np.ndarray, mode: str, t_end: float) -> SimulationResult:
    """One run by the compiled library (method "dop853"): a single C call, its event log turned into the result."""
    wall = time.perf_counter()
    system, names, nx = sim.system, modes.mode_names, sim.system.nx
    lattice, output = grid.lattice()
    session = Session(modes, p, lattice, output, record_events=grid.records_events, rtol=sim.rtol, atol=sim.atol,
                      event_tol=settings.event_time_tol, hmax=settings.window, eps=settings.guard_zero_tol,
                      max_steps=sim.max_num_steps, max_events=settings.max_events,
                      zeno_events=settings.zeno_events, zeno_window=settings.zeno_window)
    code = session.run(mode, t0, x0)
    c = session.call
    events, segments = [], []
    start_t, start_x = t0, x0
    for times, guards, before, after, chosen, x_before, x_after, quadratures in session.log:
        for k in range(times.size):
            mode_before = names[before[k]]
            guard = system.modes[mode_before].guards[guards[k]]
            outcome = guard.outcomes[chosen[k]]
            t = float(times[k])
            segments.append(Segment(mode_before, start_t, t, start_x, x_before[k], quadratures[k]))
            events.append(Event(t, guard.kind, int(guards[k]), mode_before, outcome.target,
                                outcome.label or outcome.target, x_before[k], x_after[k]))
            start_t, start_x = t, x_after[k]
    final_mode, t_final = names[c.mode], float(c.t)
    x_final, q_final = session.y[:nx].copy(), session.y[nx:].copy()
    segments.append(Segment(final_mode, start_t, t_final, start_x, x_final, q_final))
    if code == REACHED:
        status, message = COMPLETED, f"reached t_final = {t_end:.12g} s"
    elif code == ZENO:
        recent = [e.time for e in events[-settings.zeno_events:]]
        status, message = "zeno", _zeno_message(recent, events[-1])
    elif code == MAX_EVENTS:
        status, message = "max_events", f"max_events = {settings.max_events} reached at t = {t_final:.12g} s"
    elif code == NO_OUTCOME:
        try:
            _choose_outcome(sim, final_mode, c.guard, t_final, x_final, p)
            raise AssertionError("the compiled and the CasADi outcome choices disagree")  # pragma: no cover
        except _Stop as stop:
            status, message = stop.status, str(stop)
    else:
        status, message = "integrator_failure", (f"integrator failed in mode {final_mode!r} at t = {t_final:.12g} s: "
                                                 f"{FAILURES.get(code, code)}")
    rows = session.rows
    labels = np.array(names, dtype=object)
    names_q = system.quadrature_names
    q_total = session.q_offset + q_final
    stats = {"integrator_calls": len(session.log) or 1, **session.stats, "events": len(events),
             "wall_time": time.perf_counter() - wall}
    return SimulationResult(
        t=np.concatenate([r[0] for r in rows]) if rows else np.zeros(0),
        x=np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, nx)),
        mode=labels[np.concatenate([r[3] for r in rows])].tolist() if rows else [],
        q=np.concatenate([r[2] for r in rows]) if rows else np.zeros((0, len(names_q))),
        events=events, segments=segments, t_final=t_final, x_final=x_final, mode_final=final_mode,
        quadrature_names=names_q, quadratures=dict(zip(names_q, q_total.tolist())), status=status, message=message,
        stats=stats)


# --------------------------------------------------------------------------- Hermite cubics
#
# On an interval of relative position θ ∈ [0, 1] with end values w0, w1 and end
# slopes (rate × interval length) m0, m1, the cubic Hermite interpolant is
# p(θ) = w0 + m0 θ + b θ² + c θ³ with the coefficients below.


def _hermite_coefficients(w0, w1, m0, m1):
    return -3 * w0 - 2 * m0 + 3 * w1 - m1, 2 * w0 + m0 - 2 * w1 + m1


_NINE = np.linspace(0.0, 1.0, 9)


def _hermite_root(w0: float, w1: float, m0: float, m1: float) -> float:
    """θ ∈ [0, 1] of the first falling zero of the Hermite cubic going from w0 to w1 ≤ 0.

    Usually w0 > 0: the first sign change among nine equally spaced samples
    is refined by Newton steps kept inside it (bisection otherwise); a cubic
    has at most three zeros, so only two within 1/8 of each other could be
    confused. With w0 ≤ 0 (a guard armed at zero on mode entry, rising
    first) the zero where it falls back may lie arbitrarily close to 0, so
    all real zeros are computed and the first falling one is taken.
    """
    b, c = _hermite_coefficients(w0, w1, m0, m1)
    if w0 <= 0:
        roots = np.roots([c, b, m0, w0])
        roots = roots.real[(np.abs(roots.imag) <= 1e-9 * np.abs(roots)) & (roots.real > 0) & (roots.real <= 1)]
        falling = roots[m0 + 2 * b * roots + 3 * c * roots**2 <= 0]
        return float(falling.min()) if falling.size else 0.0
    theta = _NINE
    values = w0 + theta * (m0 + theta * (b + theta * c))
    k = int(np.argmax(values <= 0))
    lo, hi = float(theta[k - 1]), float(theta[k])
    x = lo + values[k - 1] * (hi - lo) / (values[k - 1] - values[k])
    for _ in range(30):
        value, slope = w0 + x * (m0 + x * (b + x * c)), m0 + x * (2 * b + 3 * c * x)
        lo, hi = (x, hi) if value > 0 else (lo, x)
        step = x - value / slope if slope != 0 else lo - 1.0
        following = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(following - x) <= 1e-14:
            return following
        x = following
    return x


def _hermite_dip(w0: float, w1: float, m0: float, m1: float) -> float | None:
    """θ ∈ (0, 1) of the minimum of the Hermite cubic if it dips below zero between w0, w1 > 0, else None.

    A dip needs the guard falling at the start (m0 < 0) and rising at the
    end (m1 > 0); p'(θ) = m0 + 2bθ + 3cθ² then has exactly one root in (0, 1).
    """
    if not (w0 > 0 and w1 > 0 and m0 < 0 < m1):
        return None
    b, c = _hermite_coefficients(w0, w1, m0, m1)
    disc = math.sqrt(max(4 * b * b - 12 * c * m0, 0.0))
    q = -(2 * b + math.copysign(disc, b)) / 2  # stable quadratic formula; q ≠ 0 as m0 < 0 < m1
    roots = [m0 / q] + ([q / (3 * c)] if c != 0 else [])
    theta = min((r for r in roots if 0 < r < 1), default=0.5)
    return theta if w0 + m0 * theta + b * theta**2 + c * theta**3 < 0 else None


def _dip_suspects(w: np.ndarray) -> np.ndarray:
    """Intervals (guards × n) next to a positive discrete minimum of w that could hide a dip below zero.

    ``w`` (guards × (n+1)) holds oriented guard values at the window start
    and its n grid points. A point is a discrete minimum when no neighbour is
    lower (window ends have one neighbour); it is suspect when positive and
    smaller than twice the larger change to a neighbour, so that a dip to zero
    within one interval is plausible. Both intervals next to it are flagged.
    Infinite values (grazing two-sided guards) are never suspect.
    """
    with np.errstate(invalid="ignore"):  # ∞ − ∞
        step = w[:, 1:] - w[:, :-1]
        change = np.abs(step)
        if np.all(w.min(axis=1) >= 2 * change.max(axis=1)):  # the usual case: far from zero everywhere
            return np.zeros(step.shape, dtype=bool)
        minimum = w > 0
        minimum[:, 1:] &= step <= 0  # not above the previous point
        minimum[:, :-1] &= step >= 0  # not above the next one
        if not minimum.any():
            return np.zeros(step.shape, dtype=bool)
        nearby = np.empty(w.shape)
        nearby[:, 0], nearby[:, -1] = change[:, 0], change[:, -1]
        np.maximum(change[:, :-1], change[:, 1:], out=nearby[:, 1:-1])
        suspect = minimum & (w < 2 * nearby)
    return suspect[:, :-1] | suspect[:, 1:]
