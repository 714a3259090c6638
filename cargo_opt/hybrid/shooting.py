"""Periodic orbits of hybrid systems by multiple shooting over a fixed mode sequence.

A periodic gait is an exact periodic orbit of the hybrid system (forced with
period T = 1/f, or autonomous), periodic modulo a free shift along the
translation-invariant coordinates (the forward position). The orbit is
described by a fixed *mode sequence*: modes m_0 … m_{S−1} joined by
*transitions* (the guard of m_j that ends segment j and the outcome taken);
a settled simulation supplies it together with the initial guess
(:func:`sequence_from_simulation`).

Unknowns
    the states X_{j,i} at the N shooting nodes of every segment j (node i
    starts at τ_{j,i} = t_j + i·h_j/N), the segment durations h_j [s] and the
    shift s along the translation-invariant coordinates, with segment start
    times t_j = t_section + Σ_{l<j} h_l.

Constraints (c(z) = 0, square: as many as unknowns)
    * continuity inside a segment: X_{j,i+1} = φ_j(X_{j,i}; τ_{j,i}, h_j/N),
      with φ_j the flow of m_j over one node interval;
    * at every transition j → j+1, the guard g_j(t_{j+1}, x_j⁻, p) = 0 at the
      segment end x_j⁻ = φ_j(X_{j,N−1}) and the reset
      X_{j+1,0} = R_j(t_{j+1}, x_j⁻, p);
    * forced (period T, k periods; the section is stroboscopic): the orbit
      starts at t_section and ends at t_section + k·T in m_0 = m_{S−1}, so
      Σ_j h_j = k·T and x_{S−1}⁻ = X_{0,0} + E·s. When the system names its
      forcing frequency parameter f, T = 1/f(p) and the section keeps its
      phase in the forcing cycle, t_section = φ·T(p) with φ fixed by the
      guess, so that c is a smooth function of f as well (continuation and
      optimisation in the frequency);
    * autonomous (T = None, period free): the orbit is cut at an event, its
      last transition closes it, g_{S−1}(t_S, x_{S−1}⁻) = 0 and
      R_{S−1}(t_S, x_{S−1}⁻) = X_{0,0} + E·s, which also fixes the phase;
    * the translation coordinates of the first node are pinned to the guess
      (the shift s is the unknown instead), so that the root is isolated.

Here E holds the unit columns of the translation-invariant indices. Guard
constraints are divided by |dg/dt| at the guessed event, so they read as
event-time errors [s] whatever units the model writes its guards in (a
contact force of 10³ N would otherwise put round-off of 1e-10 N into the
residual); every other block is in state units or seconds.

Integration
    Each node interval (τ, h) is one call of a node flow map: the mode's
    flow from τ over h, with the interval start τ and length h as inputs, so
    that event times are plain unknowns (casadi-notes: no CasADi integrator
    events; one flow map per mode over a fixed sequence). By default
    (``integrator="compiled"``) it is the compiled DOP853 driver of the
    simulator, integrating the variational equations with the state
    (:mod:`cargo_opt.hybrid.interval_flows`): the Jacobian is exact to the
    integrator tolerance, including the jumps of integrands at located
    switches, and about 6× cheaper than CVODES's. ``integrator="cvodes"``
    integrates the time-scaled flow dx/dσ = h·f(τ + h·σ, x, p), σ ∈ [0, 1],
    with CVODES (Adams by default: the mechanics are not stiff, and on the
    Cargo gait Adams solves 5–6× faster than BDF with the same forward
    sensitivities), differentiated by CasADi through forward sensitivities
    (which miss the jump terms). Either way tight tolerances (rtol = atol =
    1e-12 by default) keep the residual function smooth to far below the
    1e-10 target, and ``max_num_steps`` is capped so that a bad iterate fails
    fast instead of stalling the solver.

Solver
    ``"newton"`` (default): CasADi's ``rootfinder('newton')``, Newton steps
    J Δz = −c with CasADi's backtracking line search and a sparse direct
    solve; the Jacobian J is CasADi's AD of c, exact up to the integrator
    tolerance. From the guess of a settled (or even a barely settled)
    simulation it converges quadratically in 3–7 iterations, down to the
    integration noise floor (max |c| ≈ 1e-12 – 1e-11 with rtol = 1e-12), where
    the line search finds no further decrease and stops (CasADi then reports
    an empty status, given here as ``"line_search_stalled"``).
    ``"ipopt"``: IPOPT on the feasibility problem min 0 s.t. c(z) = 0,
    h_j ≥ 0 with a limited-memory Hessian (on a square system with a regular
    Jacobian the primal step is the Newton step whatever the Hessian). About
    twice as slow here, it adds bounds that keep every duration non-negative,
    a filter line search and a restoration phase: the choice for poor
    guesses. Either way the reported residual is max |c(z*)| re-evaluated at
    the returned point, and the orbit counts as converged when it is at most
    ``max_residual`` (1e-10), whatever the solver's own status says.

Consistency
    A solution of c(z) = 0 is a periodic orbit of the *sequence*, not yet of
    the hybrid system: afterwards every guard that should not fire is
    checked to stay on its armed side along each segment (on a sampled grid),
    the firing guard to cross in its declared direction, and the taken
    outcome to be admissible and the first admissible one (the simulator's
    rule, :meth:`HybridSystem.select_outcome`). Violations make the result a
    failed orbit with status ``"inconsistent_sequence"`` and name the
    segment, guard and size.
"""

from __future__ import annotations

import dataclasses
import math
import time
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit as _jit
from cargo_opt.hybrid.interval_flows import CompiledFlowMaps
from cargo_opt.hybrid.system import HybridSystem, Outcome

if TYPE_CHECKING:
    from cargo_opt.hybrid.simulate import SimulationResult

#: Status of a solved and consistent orbit.
CONVERGED = "converged"
SOLVERS = ("newton", "ipopt")
INTEGRATORS = ("cvodes", "compiled")


# --------------------------------------------------------------------------- sequence and guess


@dataclass(frozen=True)
class Transition:
    """The event that ends a segment: guard ``guard_index`` of the segment's mode, outcome ``outcome``.

    ``kind`` is the guard's kind (for messages); ``outcome`` is the outcome's
    label, or its target mode when unlabelled (as in ``simulate.Event``).
    """

    kind: str
    guard_index: int
    outcome: str


@dataclass(frozen=True)
class ModeSequence:
    """A fixed hybrid execution: modes m_0 … m_{S−1} and the transitions between them.

    Forced orbits (``forcing_period`` T [s]) span ``periods`` = k forcing
    periods from a stroboscopic section inside m_0 back to it, so
    m_{S−1} = m_0 and there are S − 1 transitions. Autonomous orbits
    (``forcing_period`` None) start just after an event and close with it:
    S transitions, the last one from m_{S−1} back to m_0; ``periods`` then
    only records how many recurrences of that event the orbit spans.
    """

    modes: tuple[str, ...]
    transitions: tuple[Transition, ...]
    forcing_period: float | None
    periods: int = 1

    @property
    def autonomous(self) -> bool:
        return self.forcing_period is None

    @property
    def segments(self) -> int:
        return len(self.modes)

    def describe(self) -> str:
        """One line such as ``roll -slip_onset_forward[slip_forward]-> slip_forward -liftoff[flight]-> ...``."""
        parts = [self.modes[0]]
        for j, transition in enumerate(self.transitions):
            parts.append(f"-{transition.kind}[{transition.outcome}]-> {self.modes[(j + 1) % self.segments]}")
        return " ".join(parts)

    def outcome(self, system: HybridSystem, j: int) -> Outcome:
        """The :class:`Outcome` object of transition ``j``."""
        return system.modes[self.modes[j]].guards[self.transitions[j].guard_index].outcomes[
            self.outcome_index(system, j)]

    def outcome_index(self, system: HybridSystem, j: int) -> int:
        """Position of transition ``j``'s outcome in its guard's outcome list."""
        transition = self.transitions[j]
        guard = system.modes[self.modes[j]].guards[transition.guard_index]
        target = self.modes[(j + 1) % self.segments]
        for index, outcome in enumerate(guard.outcomes):
            if (outcome.label or outcome.target) == transition.outcome and outcome.target == target:
                return index
        raise ValueError(f"transition {j} ({transition.kind}): guard has no outcome {transition.outcome!r} "
                         f"into {target!r}")

    def validate(self, system: HybridSystem) -> None:
        """Raise ``ValueError`` naming the first inconsistency with ``system``."""
        if self.periods < 1:
            raise ValueError("a mode sequence spans at least one period")
        if self.forcing_period is not None and not self.forcing_period > 0:
            raise ValueError(f"forcing period must be positive, got {self.forcing_period}")
        unknown = [m for m in self.modes if m not in system.modes]
        if unknown:
            raise ValueError(f"{system.name}: unknown modes {unknown}; known: {', '.join(system.modes)}")
        expected = self.segments if self.autonomous else self.segments - 1
        if len(self.transitions) != expected:
            raise ValueError(f"{self.segments} segments need {expected} transitions, got {len(self.transitions)}")
        if not self.autonomous and self.modes[-1] != self.modes[0]:
            raise ValueError(f"a forced orbit ends in the mode it starts in ({self.modes[0]!r}), "
                             f"not {self.modes[-1]!r}")
        for j, transition in enumerate(self.transitions):
            guards = system.modes[self.modes[j]].guards
            if not 0 <= transition.guard_index < len(guards):
                raise ValueError(f"transition {j}: mode {self.modes[j]!r} has no guard {transition.guard_index}")
            if guards[transition.guard_index].kind != transition.kind:
                raise ValueError(f"transition {j}: guard {transition.guard_index} of {self.modes[j]!r} is "
                                 f"{guards[transition.guard_index].kind!r}, not {transition.kind!r}")
            self.outcome_index(system, j)


@dataclass(frozen=True)
class OrbitGuess:
    """A mode sequence with an initial guess: segment start states (S × nx) and durations h_j [s].

    ``t_section`` [s] is the start time of segment 0 (the stroboscopic
    section of a forced orbit; the closing event's time of an autonomous one).
    """

    sequence: ModeSequence
    t_section: float
    states: np.ndarray
    durations: np.ndarray


def sequence_from_simulation(result: SimulationResult, t_start: float, periods: int = 1,
                             period: float | None = None) -> OrbitGuess:
    """The mode sequence and guess of ``periods`` periods of a (settled) simulation from ``t_start`` [s].

    Forced (``period`` = T [s]): the events in (t_start, t_start + k·T) give
    the transitions, the segments cut at both ends the start states and
    durations. The state at t_start is the simulated one when t_start is on
    the output grid, otherwise interpolated linearly within its segment
    (good enough for a guess). t_start must not coincide with an event.

    Autonomous (``period`` None): the orbit starts just after the first
    event at or after t_start and closes at the ``periods``-th recurrence of
    the same event (same mode, guard and outcome).
    """
    if periods < 1:
        raise ValueError("periods must be at least 1")
    if period is None:
        return _autonomous_guess(result, t_start, periods)
    t_end = t_start + periods * period
    if t_end > result.t_final * (1 + 1e-12) or t_start < result.segments[0].t_start:
        raise ValueError(f"[{t_start:.9g}, {t_end:.9g}] s is not inside the simulated "
                         f"[{result.segments[0].t_start:.9g}, {result.t_final:.9g}] s")
    close = 1e-9 * max(1.0, abs(t_end))
    if any(abs(e.time - t) < close for e in result.events for t in (t_start, t_end)):
        raise ValueError(f"the section t = {t_start:.9g} s coincides with an event; choose another phase")
    events = [e for e in result.events if t_start < e.time < t_end]
    segments = [s for s in result.segments if s.t_end > t_start and s.t_start < t_end]
    if len(segments) != len(events) + 1:
        raise ValueError(f"{len(events)} events but {len(segments)} segments in the window: a zero-length "
                         f"segment or an incomplete event log")
    x0 = _state_at(result, segments[0], t_start)
    starts = [x0] + [e.x_after for e in events]
    times = [t_start] + [e.time for e in events] + [t_end]
    sequence = ModeSequence(tuple(s.mode for s in segments),
                            tuple(Transition(e.kind, e.guard_index, e.outcome) for e in events), period, periods)
    return OrbitGuess(sequence, float(t_start), np.array(starts), np.diff(times))


def _autonomous_guess(result: SimulationResult, t_start: float, periods: int) -> OrbitGuess:
    events = [e for e in result.events if e.time >= t_start]
    if not events:
        raise ValueError(f"no event after t = {t_start:.9g} s to cut an autonomous orbit at")
    key = (events[0].mode_before, events[0].guard_index, events[0].outcome)
    recurrences = [i for i, e in enumerate(events) if (e.mode_before, e.guard_index, e.outcome) == key]
    if len(recurrences) <= periods:
        raise ValueError(f"the event {events[0].kind!r} recurs only {len(recurrences) - 1} times after "
                         f"t = {t_start:.9g} s; need {periods}")
    cycle = events[1:recurrences[periods] + 1]
    starts = [events[0].x_after] + [e.x_after for e in cycle[:-1]]
    times = [events[0].time] + [e.time for e in cycle]
    sequence = ModeSequence(tuple(e.mode_before for e in cycle),
                            tuple(Transition(e.kind, e.guard_index, e.outcome) for e in cycle), None, periods)
    return OrbitGuess(sequence, float(events[0].time), np.array(starts), np.diff(times))


def _state_at(result: SimulationResult, segment, t: float) -> np.ndarray:
    """State at time t inside ``segment``: a grid sample of its mode if there is one, else interpolated."""
    inside = np.flatnonzero((result.t > segment.t_start) & (result.t < segment.t_end)
                            & (np.asarray(result.mode) == segment.mode))
    times = np.concatenate([[segment.t_start], result.t[inside], [segment.t_end]])
    states = np.vstack([segment.x_start, result.x[inside], segment.x_end])
    return np.array([np.interp(t, times, column) for column in states.T])


# --------------------------------------------------------------------------- integrators


@dataclass(frozen=True)
class ShootingOptions:
    """Settings of the shooting solver.

    ``nodes_per_segment`` N ≥ 1 shooting nodes per segment (equal node
    intervals); ``rtol``/``atol`` integrator tolerances of every node interval
    (state and forward sensitivities); ``method`` ``"adams"`` or ``"bdf"``;
    ``max_num_steps`` caps the steps per node interval; ``solver``
    ``"newton"`` or ``"ipopt"`` (see the module docs); ``tolerance`` the
    solver's target max |c| (the rootfinder's abstol, IPOPT's tol and
    constr_viol_tol); ``max_residual`` the largest max |c| accepted as
    converged; ``max_iterations`` of the solver; ``guard_tolerance`` and
    ``admissibility_tolerance`` (relative to max(1, the function's largest
    magnitude on the orbit)) for the consistency checks; ``samples_per_segment``
    sampled points per segment for the guard checks and ``ShootingResult.samples``;
    ``integrator`` ``"compiled"`` (default: the compiled DOP853 driver with
    variational equations, :class:`~cargo_opt.hybrid.interval_flows.CompiledFlowMaps`,
    ~6× cheaper Jacobians, exact across the drivetrain's jumps) or ``"cvodes"``
    (``method`` then applies); ``sensitivity_parameters`` (compiled only)
    the indices of the parameters whose sensitivities the node flows
    integrate, None for all: derivatives in the others come out as zero, so
    only a caller that holds them constant may restrict them (the optimiser,
    to its free actuation).
    """

    nodes_per_segment: int = 1
    rtol: float = 1e-12
    atol: float = 1e-12
    method: str = "adams"
    max_num_steps: int = 20000
    solver: str = "newton"
    tolerance: float = 1e-12
    max_residual: float = 1e-10
    max_iterations: int = 50
    guard_tolerance: float = 1e-8
    admissibility_tolerance: float = 1e-8
    samples_per_segment: int = 100
    integrator: str = "compiled"
    sensitivity_parameters: tuple[int, ...] | None = None

    def __post_init__(self):
        if self.nodes_per_segment < 1:
            raise ValueError("nodes_per_segment must be at least 1")
        if self.method not in ("adams", "bdf"):
            raise ValueError(f"method must be 'adams' or 'bdf', not {self.method!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, not {self.solver!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, not {self.integrator!r}")
        if self.samples_per_segment < 2:
            raise ValueError("samples_per_segment must be at least 2")


class FlowMaps:
    """Time-scaled flows of every mode over one node interval, as CasADi Functions.

    ``step(mode)``: (x0, p_aug) -> xf, the state after σ ∈ [0, 1] of
    dx/dσ = h·f(τ + h·σ, x, p) with p_aug = (p, τ, h), and qf, the system's
    quadratures integrated over the interval (when it has any); ``transition_matrix``
    adds the state-transition matrix ∂xf/∂x0; ``sampler(mode, n)`` returns the
    states at σ = 1/n, 2/n, …, 1. Built on first use and cached. Holds the
    mode flows, not the system, so that the per-system cache can drop it.
    """

    def __init__(self, system: HybridSystem, rtol: float, atol: float, method: str, max_num_steps: int):
        self.name, self.nx, self.np = system.name, system.nx, system.np
        self.flows = {name: mode.flow for name, mode in system.modes.items()}
        self.quadratures = {name: mode.quadratures for name, mode in system.modes.items()}
        self.nq = len(system.quadrature_names)
        self.opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_num_steps,
                     "linear_multistep_method": method,
                     "nonlinear_solver_iteration": "newton" if method == "bdf" else "functional",
                     "disable_internal_warnings": True, "show_eval_warnings": False}
        if self.nq:  # the integrands have kinks (|I|, positive parts): unchecked, they are off by 1e-5
            self.opts["quad_err_con"] = True
        self._cache: dict[tuple, ca.Function] = {}

    def _dae(self, mode: str) -> dict:
        x, p = ca.SX.sym("x", self.nx), ca.SX.sym("p", self.np)
        tau, h, sigma = ca.SX.sym("tau"), ca.SX.sym("h"), ca.SX.sym("sigma")
        t = tau + h * sigma
        dae = {"t": sigma, "x": x, "p": ca.vertcat(p, tau, h), "ode": h * self.flows[mode](t, x, p)}
        if self.nq:
            rates = self.quadratures[mode]
            dae["quad"] = h * rates(t, x, p) if rates is not None else ca.SX.zeros(self.nq)
        return dae

    def sampler(self, mode: str, n: int = 1) -> ca.Function:
        key = ("sample", mode, n)
        if key not in self._cache:
            grid = [k / n for k in range(1, n + 1)]
            self._cache[key] = ca.integrator(f"{self.name}_{mode}_{n}", "cvodes", self._dae(mode), 0.0, grid,
                                             self.opts)
        return self._cache[key]

    def step(self, mode: str) -> ca.Function:
        return self.sampler(mode, 1)

    def transition_matrix(self, mode: str) -> ca.Function:
        key = ("stm", mode)
        if key not in self._cache:
            x0, p_aug = ca.MX.sym("x0", self.nx), ca.MX.sym("p_aug", self.np + 2)
            xf = self.step(mode)(x0=x0, p=p_aug)["xf"]
            self._cache[key] = ca.Function(f"stm_{mode}", [x0, p_aug], [xf, ca.jacobian(xf, x0)],
                                           ["x0", "p_aug"], ["xf", "stm"])
        return self._cache[key]


_FLOWS: dict[int, dict[tuple, FlowMaps]] = {}


def clear_flow_caches(system: HybridSystem) -> None:
    """Forget the values and Jacobians the compiled node flows of ``system`` keep (see ``CompiledFlowMaps.clear``)."""
    for flows in _FLOWS.get(id(system), {}).values():
        if isinstance(flows, CompiledFlowMaps):
            flows.clear()


def flow_maps(system: HybridSystem, options: ShootingOptions) -> FlowMaps | CompiledFlowMaps:
    """The cached node-interval flows of ``system`` with the integrator settings of ``options``.

    Cached per system object and dropped with it (as ``simulate.simulator_for``).
    ``integrator="compiled"`` falls back to CVODES, with one warning, where
    compilation is off (``CARGO_OPT_JIT=0``) or fails.
    """
    compiled = options.integrator == "compiled"
    key = (options.integrator, options.rtol, options.atol, None if compiled else options.method, options.max_num_steps,
           options.sensitivity_parameters if compiled else None)
    if id(system) not in _FLOWS:
        _FLOWS[id(system)] = {}
        weakref.finalize(system, _FLOWS.pop, id(system), None)
    per_system = _FLOWS[id(system)]
    if key not in per_system:
        flows = None
        if compiled and _jit.enabled():
            try:
                flows = CompiledFlowMaps(system, options.rtol, options.atol, options.max_num_steps,
                                         options.sensitivity_parameters)
            except Exception as err:  # noqa: BLE001 - any failure falls back to CVODES, as the simulator's
                _jit.fallback(f"compiled node flows of {system.name!r}", "CVODES", err)
        per_system[key] = flows or FlowMaps(system, options.rtol, options.atol, options.method, options.max_num_steps)
    return per_system[key]


# --------------------------------------------------------------------------- the shooting problem


@dataclass(frozen=True)
class _Layout:
    """Positions of the unknowns in z = (X_{0,0}, …, X_{S−1,N−1}, h_0, …, h_{S−1}, s)."""

    segments: int
    nodes: int
    nx: int
    shifts: int

    @property
    def size(self) -> int:
        return self.segments * self.nodes * self.nx + self.segments + self.shifts

    def node(self, j: int, i: int) -> slice:
        start = (j * self.nodes + i) * self.nx
        return slice(start, start + self.nx)

    @property
    def durations(self) -> slice:
        start = self.segments * self.nodes * self.nx
        return slice(start, start + self.segments)

    @property
    def shift(self) -> slice:
        return slice(self.durations.stop, self.size)


class ShootingProblem:
    """The square system c(z; p) = 0 of one mode sequence near one guess (see the module docs).

    Built from an :class:`OrbitGuess`: ``z0`` is the guess as a vector
    (interior nodes by integrating each guessed segment from its start state,
    the shift from the guessed orbit's end), ``pin`` the values the
    translation coordinates of the first node are pinned to (the guess's).
    Each guard constraint is divided by |dg/dt| along the flow at the guessed
    event, g_j / |ġ_j|, so that it reads as the event-time error [s] it
    implies to first order, whatever the units the model writes the guard in
    (a contact force in N, a velocity in m/s); every other block is in state
    units or seconds. ``residual(z, p)`` is the CasADi Function of c, and
    ``blocks`` names its consecutive parts as (name, length).
    """

    def __init__(self, system: HybridSystem, guess: OrbitGuess, p: np.ndarray, translation: tuple[int, ...],
                 options: ShootingOptions):
        sequence = guess.sequence
        sequence.validate(system)
        if any(not 0 <= i < system.nx for i in translation):
            raise ValueError(f"translation indices {translation} outside the state (nx = {system.nx})")
        if guess.states.shape != (sequence.segments, system.nx) or guess.durations.shape != (sequence.segments,):
            raise ValueError(f"the guess needs {sequence.segments} start states of {system.nx} entries and "
                             f"{sequence.segments} durations")
        self.system, self.sequence = system, sequence
        self.section_phase = float(guess.t_section) / sequence.forcing_period if not sequence.autonomous else None
        self.fixed_section_time = float(guess.t_section)
        self.translation = tuple(translation)
        self.pin = np.asarray(guess.states[0], float)[list(self.translation)]
        self.options = options
        self.flows = flow_maps(system, options)
        self.layout = _Layout(sequence.segments, options.nodes_per_segment, system.nx, len(translation))
        self.outcomes = [sequence.outcome(system, j) for j in range(len(sequence.transitions))]
        self.z0, ends = self._initial(guess, p)
        self.guard_scales = self._guard_scales(guess, ends, p)
        self.residual, self.blocks, self.quadratures = self._build()

    # -- forcing period and section time (numeric or symbolic in p)

    def period(self, p):
        """Orbit period k·T [s] of a forced sequence at parameters p: T = 1/f(p) when the system names f."""
        forcing = self.system.forcing_period(p)
        return self.sequence.periods * (self.sequence.forcing_period if forcing is None else forcing)

    def section_time(self, p):
        """t_section [s] at parameters p: the guess's phase φ times T(p), or the guess's time."""
        forcing = None if self.sequence.autonomous else self.system.forcing_period(p)
        return self.fixed_section_time if forcing is None else self.section_phase * forcing

    # -- the guess

    def _initial(self, guess: OrbitGuess, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z0 and the integrated end state of every guessed segment (S × nx)."""
        lay, seq = self.layout, self.sequence
        z = np.zeros(lay.size)
        starts = self.section_time(p) + np.concatenate([[0.0], np.cumsum(guess.durations)])
        ends = []
        for j, mode in enumerate(seq.modes):
            h = guess.durations[j] / lay.nodes
            x = np.asarray(guess.states[j], float)
            for i in range(lay.nodes):
                z[lay.node(j, i)] = x
                x = self._integrate(mode, x, p, starts[j] + i * h, h)
            ends.append(x)
        z[lay.durations] = guess.durations
        index = list(self.translation)
        x0 = guess.states[0]
        if seq.autonomous:
            closing = np.asarray(self.outcomes[-1].reset(starts[-1], ends[-1], p)).ravel()
            z[lay.shift] = closing[index] - x0[index]
        else:
            z[lay.shift] = ends[-1][index] - x0[index]
        return z, np.array(ends)

    def _guard_scales(self, guess: OrbitGuess, ends: np.ndarray, p: np.ndarray) -> np.ndarray:
        """1 / |dg_j/dt| [s per guard unit] at every guessed event; a grazing guess is an error."""
        times = self.section_time(p) + np.cumsum(guess.durations)
        scales = []
        for j, transition in enumerate(self.sequence.transitions):
            rate = abs(float(self.system.guard_rate(self.sequence.modes[j], transition.guard_index)(
                times[j], ends[j], p)))
            if not rate > 0:
                raise ValueError(f"transition {j} ({transition.kind}): the guessed event grazes (dg/dt = 0)")
            scales.append(1.0 / rate)
        return np.array(scales)

    def _integrate(self, mode: str, x: np.ndarray, p: np.ndarray, tau: float, h: float) -> np.ndarray:
        """State after one node interval of length h [s] from (τ, x) in ``mode``."""
        return np.asarray(self.flows.step(mode)(x0=x, p=np.concatenate([p, [tau, h]]))["xf"]).ravel()

    # -- symbolic construction

    def _build(self) -> tuple[ca.Function, list[tuple[str, int]], ca.Function]:
        """c(z, p), its blocks [(name, length)] in order, and the orbit's quadratures q(z, p)."""
        lay, seq, system = self.layout, self.sequence, self.system
        z, p = ca.MX.sym("z", lay.size), ca.MX.sym("p", system.np)
        h = z[lay.durations]
        shift = self._embed(z[lay.shift])
        starts = self.section_time(p) + ca.vertcat(0, ca.cumsum(h))  # t_0 … t_S
        parts: list[tuple[str, ca.MX]] = []
        totals = ca.MX.zeros(len(system.quadrature_names))
        for j, mode in enumerate(seq.modes):
            x_end, q_segment = self._segment(parts, z, p, j, mode, starts[j], h[j])
            totals += q_segment
            if j < len(seq.transitions):
                guard = system.modes[mode].guards[seq.transitions[j].guard_index]
                reset = self.outcomes[j].reset(starts[j + 1], x_end, p)
                closing = j == seq.segments - 1
                x_next = z[lay.node(0 if closing else j + 1, 0)]
                event_time_error = self.guard_scales[j] * guard.function(starts[j + 1], x_end, p)
                parts.append((f"guard {j} ({guard.kind})", event_time_error))
                parts.append((f"reset {j} ({guard.kind})", reset - x_next - (shift if closing else 0)))
            else:
                parts.append(("periodicity", x_end - z[lay.node(0, 0)] - shift))
        if not seq.autonomous:
            parts.append(("total duration", ca.sum1(h) - self.period(p)))
        if self.translation:
            pinned = z[lay.node(0, 0)][list(self.translation)]
            parts.append(("pinned translation", pinned - ca.DM(self.pin)))
        blocks = [(name, expr.numel()) for name, expr in parts]
        residual = ca.vertcat(*[expr for _, expr in parts])
        return (ca.Function("shooting_residual", [z, p], [residual], ["z", "p"], ["c"]), blocks,
                ca.Function("orbit_quadratures", [z, p], [totals], ["z", "p"], ["q"]))

    def _segment(self, parts, z, p, j: int, mode: str, t_start, h):
        """Continuity constraints of segment j; returns its integrated end state and quadratures."""
        lay, step = self.layout, self.flows.step(mode)
        n = lay.nodes
        totals = 0
        for i in range(n):
            out = step(x0=z[lay.node(j, i)], p=ca.vertcat(p, t_start + i * h / n, h / n))
            x_end = out["xf"]
            if self.system.quadrature_names:
                totals = totals + out["qf"]
            if i < n - 1:
                parts.append((f"continuity {j}.{i}", z[lay.node(j, i + 1)] - x_end))
        return x_end, totals

    def _embed(self, shift):
        """E·s: the shift placed in the translation-invariant coordinates."""
        full = ca.MX.zeros(self.system.nx)
        for k, index in enumerate(self.translation):
            full[index] = shift[k]
        return full

    # -- numbers

    def unpack(self, z: np.ndarray) -> dict:
        """Node states (S × N × nx), durations (S) and shift from z."""
        lay = self.layout
        nodes = np.asarray(z[:lay.durations.start]).reshape(lay.segments, lay.nodes, lay.nx)
        return {"nodes": nodes, "durations": np.asarray(z[lay.durations]), "shift": np.asarray(z[lay.shift])}

    def node_times(self, durations: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Start times τ_{j,i} [s] of every node interval (S × N) at parameters p."""
        starts = self.section_time(p) + np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        return starts[:, None] + np.arange(self.layout.nodes)[None, :] * (durations / self.layout.nodes)[:, None]

    def worst_block(self, c: np.ndarray) -> str:
        """Name of the constraint block holding the largest |c| entry."""
        ends = np.cumsum([length for _, length in self.blocks])
        return self.blocks[int(np.searchsorted(ends, int(np.argmax(np.abs(c))), side="right"))][0]


# --------------------------------------------------------------------------- solving


@dataclass(frozen=True)
class OrbitSamples:
    """The orbit sampled over one period: times [s], states (n × nx) and mode names.

    Each segment contributes its start state and ``samples_per_segment``
    points; an event time appears twice, before (old mode) and after (new
    mode) the reset, as in the simulator's output.
    """

    t: np.ndarray
    x: np.ndarray
    mode: tuple[str, ...]


@dataclass
class ShootingResult:
    """A periodic orbit found by multiple shooting, or why none was.

    ``status``: ``"converged"`` (solved to ``max_residual`` and consistent),
    ``"not_converged"`` (the solver stopped above it, or failed),
    ``"inconsistent_sequence"`` (solved, but a guard that must not fire
    crosses, the firing guard grazes, or an outcome is not the one the
    hybrid system takes; ``violations`` lists them). ``residual`` is
    max |c(z*)| (guards as event-time errors [s], see the module docs),
    ``worst_constraint`` the block it sits in; ``iterations`` and
    ``solver_status`` come from the solver. ``nodes`` (S × N × nx) are the
    node states, ``durations`` h_j [s], ``event_times`` [s] the transition
    times (S − 1 forced, S autonomous, the last one closing the orbit),
    ``segment_ends`` (S × nx) the integrated states just before each
    transition (the last forced one: the state at t_section + k·T before the
    shift is removed), ``shift`` the translation per orbit period along
    ``translation`` indices, ``period`` Σ h_j [s]. ``samples`` is the orbit over
    one period for plotting. ``quadratures`` are the system's quadratures
    integrated over the orbit period (one entry per
    ``system.quadrature_names``), ``z`` the solution vector of the shooting
    problem. ``stats`` holds the solver name, the number of unknowns and the
    wall times [s] of setup, solve and checks.
    """

    status: str
    message: str
    residual: float
    worst_constraint: str
    iterations: int
    solver_status: str
    sequence: ModeSequence
    t_section: float
    p: np.ndarray
    translation: tuple[int, ...]
    nodes: np.ndarray
    durations: np.ndarray
    event_times: np.ndarray
    segment_ends: np.ndarray
    shift: np.ndarray
    samples: OrbitSamples
    violations: tuple[str, ...]
    quadratures: np.ndarray
    z: np.ndarray
    stats: dict = field(default_factory=dict)
    problem: ShootingProblem | None = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        return self.status == CONVERGED

    @property
    def x_section(self) -> np.ndarray:
        """The state at the section (start of segment 0)."""
        return self.nodes[0, 0]

    @property
    def period(self) -> float:
        """Orbit period [s] (k·T for a forced orbit of k periods)."""
        return float(np.sum(self.durations))

    @property
    def mean_velocity(self) -> np.ndarray:
        """Shift per unit time along the translation coordinates [m/s for a position]."""
        return self.shift / self.period

    def as_guess(self) -> OrbitGuess:
        """This orbit as the guess of another solve (other parameters, or a rebuilt problem)."""
        return OrbitGuess(self.sequence, self.t_section, self.nodes[:, 0].copy(), self.durations.copy())

    def raise_for_status(self) -> ShootingResult:
        """Return self when converged, else raise RuntimeError with the message."""
        if not self.success:
            raise RuntimeError(self.message)
        return self


def solve_periodic_orbit(system: HybridSystem, p, guess: OrbitGuess, *, translation: tuple[int, ...] | None = None,
                         options: ShootingOptions | None = None) -> ShootingResult:
    """Find the periodic orbit of ``guess.sequence`` near ``guess`` for parameters ``p``.

    ``translation`` defaults to ``system.translation_invariant``; the orbit
    is periodic modulo a shift along those state indices. The orbit counts
    as converged when max |c| ≤ ``options.max_residual`` and it is consistent
    with the hybrid system (see the module docs); a failed solve is a result
    with its status and message, not an exception. An invalid sequence or
    guess raises ``ValueError``.
    """
    options = options or ShootingOptions()
    translation = system.translation_invariant if translation is None else tuple(translation)
    p = np.asarray(p, dtype=float).ravel()
    started = time.perf_counter()
    problem = ShootingProblem(system, guess, p, translation, options)
    built = time.perf_counter()
    run = _SOLVE[options.solver](problem, p)
    solved = time.perf_counter()
    result = orbit_at(problem, run.z, p, run.status, run.iterations)
    result.stats = {"solver": options.solver, "unknowns": problem.layout.size, "setup_time": built - started,
                    "solve_time": solved - built, "check_time": time.perf_counter() - solved}
    return result


def orbit_at(problem: ShootingProblem, z: np.ndarray, p: np.ndarray, solver_status: str = "given",
             iterations: int = 0) -> ShootingResult:
    """The orbit of ``problem`` at the point z for parameters p, with its status and consistency checks.

    What :func:`solve_periodic_orbit` returns after its solver; also the way
    a caller that solved c(z, p) = 0 itself (continuation) gets a checked
    :class:`ShootingResult`. ``solver_status`` and ``iterations`` are only
    recorded.
    """
    p = np.asarray(p, dtype=float).ravel()
    options = problem.options
    result = _assemble(problem, _SolverRun(np.asarray(z, float).ravel(), solver_status, iterations), p)
    if not result.residual <= options.max_residual:
        result.status = "not_converged"
        result.message = (f"{options.solver} stopped ({solver_status}) after {iterations} iterations at residual "
                          f"{result.residual:.3e} > {options.max_residual:.1e}, largest in "
                          f"{result.worst_constraint}")
    elif result.violations:
        result.status = "inconsistent_sequence"
        result.message = ("the mode sequence is not consistent with the hybrid system: "
                          + "; ".join(result.violations))
    else:
        result.status = CONVERGED
        result.message = (f"converged: residual {result.residual:.3e} after {iterations} iterations "
                          f"({options.solver}: {solver_status})")
    return result


@dataclass(frozen=True)
class _SolverRun:
    """What a solver returned: the point, its status string and its iteration count."""

    z: np.ndarray
    status: str
    iterations: int


def _solve_newton(problem: ShootingProblem, p: np.ndarray) -> _SolverRun:
    """Newton with line search (CasADi rootfinder)."""
    opts = problem.options
    solver = ca.rootfinder("shooting", "newton", problem.residual,
                           {"abstol": opts.tolerance, "max_iter": opts.max_iterations, "error_on_fail": False})
    try:
        z = np.asarray(solver(problem.z0, p)).ravel()
    except RuntimeError as err:
        return _SolverRun(problem.z0, f"error: {err}", 0)
    stats = solver.stats()
    return _SolverRun(z, stats["return_status"] or "line_search_stalled", int(stats["iter_count"]))


def _solve_ipopt(problem: ShootingProblem, p: np.ndarray) -> _SolverRun:
    """IPOPT on min 0 s.t. c(z) = 0, h ≥ 0."""
    opts = problem.options
    z, q = ca.MX.sym("z", problem.layout.size), ca.MX.sym("p", problem.system.np)
    solver = ca.nlpsol("shooting", "ipopt", {"x": z, "p": q, "f": 0, "g": problem.residual(z, q)}, {
        "ipopt.tol": opts.tolerance, "ipopt.constr_viol_tol": opts.tolerance,
        "ipopt.max_iter": opts.max_iterations, "ipopt.hessian_approximation": "limited-memory",
        "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "error_on_fail": False})
    lower = np.full(problem.layout.size, -np.inf)
    lower[problem.layout.durations] = 0.0
    n_c = problem.layout.size
    try:
        sol = solver(x0=problem.z0, p=p, lbx=lower, ubx=np.inf, lbg=np.zeros(n_c), ubg=np.zeros(n_c))
    except RuntimeError as err:
        return _SolverRun(problem.z0, f"error: {err}", 0)
    stats = solver.stats()
    return _SolverRun(np.asarray(sol["x"]).ravel(), stats["return_status"], int(stats["iter_count"]))


_SOLVE = {"newton": _solve_newton, "ipopt": _solve_ipopt}


def _assemble(problem: ShootingProblem, run: _SolverRun, p: np.ndarray) -> ShootingResult:
    """The result at the solver's point: residual, arrays, sampled orbit, consistency checks (status left open)."""
    seq, z, parts = problem.sequence, run.z, problem.unpack(run.z)
    nodes, durations = parts["nodes"], parts["durations"]
    c = np.asarray(problem.residual(z, p)).ravel()
    finite = bool(np.all(np.isfinite(c)))
    residual = float(np.max(np.abs(c))) if finite else math.inf
    starts = problem.section_time(p) + np.concatenate([[0.0], np.cumsum(durations)])
    if not seq.autonomous:
        seq = dataclasses.replace(seq, forcing_period=problem.period(p) / seq.periods)
    pieces = [_sample_segment(problem, j, nodes[j], starts[j], durations[j], p, starts[j + 1])
              for j in range(seq.segments)]
    ends = np.array([x[-1] for _, x in pieces])
    violations = [f"segment {j} has a negative duration {h:.3e} s" for j, h in enumerate(durations) if h < 0]
    if finite and not violations:
        violations += _check_guards(problem, pieces, starts, p) + _check_outcomes(problem, ends, starts, p)
    quadratures = np.asarray(problem.quadratures(z, p)).ravel() if finite else np.full(
        len(problem.system.quadrature_names), np.nan)
    samples = OrbitSamples(np.concatenate([t for t, _ in pieces]), np.vstack([x for _, x in pieces]),
                           tuple(mode for mode, (t, _) in zip(seq.modes, pieces) for _ in t))
    return ShootingResult(
        status="", message="", residual=residual,
        worst_constraint=problem.worst_block(c) if finite else "non-finite residual", iterations=run.iterations,
        solver_status=run.status, sequence=seq, t_section=float(starts[0]), p=p,
        translation=problem.translation, nodes=nodes, durations=durations,
        event_times=starts[1:len(seq.transitions) + 1], segment_ends=ends, shift=parts["shift"],
        samples=samples, violations=tuple(violations), quadratures=quadratures, z=np.asarray(z, float),
        problem=problem)


def _sample_segment(problem: ShootingProblem, j: int, nodes: np.ndarray, t_start: float, duration: float,
                    p: np.ndarray, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and states of segment j: its start and about ``samples_per_segment`` points up to its end t_end."""
    n = problem.layout.nodes
    per_node = max(1, math.ceil(problem.options.samples_per_segment / n))
    h = duration / n
    sampler = problem.flows.sampler(problem.sequence.modes[j], per_node)
    times, states = [np.array([t_start])], [nodes[0][None, :]]
    for i in range(n):
        tau = t_start + i * h
        states.append(np.asarray(sampler(x0=nodes[i], p=np.concatenate([p, [tau, h]]))["xf"]).T)
        times.append(tau + h * np.arange(1, per_node + 1) / per_node)
    times = np.concatenate(times)
    times[-1] = t_end  # the next segment's start time exactly (τ + h can differ from it by an ulp)
    return times, np.vstack(states)


def _check_guards(problem: ShootingProblem, pieces, starts: np.ndarray, p: np.ndarray) -> list[str]:
    """Violations of the guard logic along every segment (see the module docs).

    With the oriented guard w = −direction·g (> 0 on the armed side; a
    two-sided guard is oriented by its sign of largest magnitude on the
    segment), a guard is armed once w ≥ −tol (the simulator's rule: w > 0 on
    the segment, or at zero at entry), and an armed guard below −tol is a
    missed event; tol = guard_tolerance·max(1, max |g| on the segment). The
    firing guard is exempt at the segment's last sample, where w = 0, and
    must arrive there with dw/dt < 0 (no grazing).
    """
    system, seq, opts = problem.system, problem.sequence, problem.options
    found = []
    for j, (mode, (t, x)) in enumerate(zip(seq.modes, pieces)):
        firing = seq.transitions[j].guard_index if j < len(seq.transitions) else None
        for index, guard in enumerate(system.modes[mode].guards):
            values = np.asarray(guard.function.map(len(t))(t[None, :], x.T, p)).ravel()
            orientation = -guard.direction if guard.direction else np.sign(values[np.argmax(np.abs(values))])
            w = orientation * values
            tol = opts.guard_tolerance * max(1.0, float(np.max(np.abs(values))))
            checked = w[1:-1] if index == firing else w[1:]
            armed = np.logical_or.accumulate(np.concatenate([[w[0] >= -tol], checked >= -tol]))[1:]
            missed = armed & (checked < -tol)
            if missed.any():
                k = int(np.argmax(missed))
                found.append(f"segment {j} ({mode}): guard {guard.kind!r} crosses to {checked[k]:.3e} at "
                             f"t = {t[1 + k]:.9g} s, before the segment ends")
            if index == firing:
                rate = orientation * float(system.guard_rate(mode, index)(starts[j + 1], x[-1], p))
                if not rate < 0:
                    found.append(f"segment {j} ({mode}): guard {guard.kind!r} reaches zero with rate "
                                 f"{rate:+.3e} (grazing or the wrong direction)")
    return found


def _check_outcomes(problem: ShootingProblem, ends: np.ndarray, starts: np.ndarray, p: np.ndarray) -> list[str]:
    """The taken outcome is admissible and no earlier outcome of its guard is (the simulator's choice)."""
    system, seq, tol = problem.system, problem.sequence, problem.options.admissibility_tolerance
    found = []
    for j, transition in enumerate(seq.transitions):
        guard = system.modes[seq.modes[j]].guards[transition.guard_index]
        taken = seq.outcome_index(system, j)
        for index, outcome in enumerate(guard.outcomes[:taken + 1]):
            if outcome.admissible is None:
                ok, worst = True, math.inf
            else:
                values = np.asarray(outcome.admissible(starts[j + 1], ends[j], p)).ravel()
                worst = float(values.min())
                ok = worst >= -tol * max(1.0, float(np.max(np.abs(values))))
            label = outcome.label or outcome.target
            if index == taken and not ok:
                found.append(f"transition {j} ({transition.kind}): outcome {label!r} is not admissible "
                             f"(min {worst:.3e})")
            elif index < taken and ok:
                found.append(f"transition {j} ({transition.kind}): outcome {label!r} precedes "
                             f"{transition.outcome!r} and is admissible, so the system takes it instead")
    return found
