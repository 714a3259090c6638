"""Solving the shooting problem: Newton or IPOPT, then the orbit at the solution with its checks."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cargo_opt.hybrid.casadi_errors import last_line
from cargo_opt.hybrid.shooting.checks import check_guards, check_outcomes
from cargo_opt.hybrid.shooting.problem import ShootingOptions, ShootingProblem
from cargo_opt.hybrid.shooting.sequence import ModeSequence, OrbitGuess
from cargo_opt.hybrid.system import HybridSystem

#: Status of a solved and consistent orbit.
CONVERGED = "converged"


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
        return _SolverRun(problem.z0, f"error: {last_line(err)}", 0)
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
        return _SolverRun(problem.z0, f"error: {last_line(err)}", 0)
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
        violations += check_guards(problem, pieces, starts, p) + check_outcomes(problem, ends, starts, p)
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
