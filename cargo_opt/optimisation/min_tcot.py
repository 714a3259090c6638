"""The minimum-TCOT gait at one payload as a nonlinear program over the actuation and the orbit.

The paper finds its most efficient gaits by brute force (a grid of protocol
runs and a filter). Here the same question is one NLP, solved by IPOPT
through CasADi with exact first derivatives, assembled from named blocks
(:mod:`cargo_opt.optimisation.nlp_layout`; one gait's blocks:
:mod:`cargo_opt.optimisation.gait_nlp`; settings:
:mod:`cargo_opt.optimisation.options`).

Unknowns
    w = (z, a, δ, e, q): the multiple-shooting unknowns z of
    :class:`~cargo_opt.hybrid.shooting.ShootingProblem` (node states, segment
    durations, shift along x_C) over the fixed mode sequence of a settled
    gait, the free actuation parameters a (A_hip [N m] and f_hip [Hz] for the
    sine; the frequency and the coefficients of a Fourier series, or any
    subset), one *apex offset* δ_k [s] per flight segment k, and per node
    interval its supply energy e_{j,i} [J] and current charge q_{j,i} [A s]
    (equal to the node integrator's quadratures by constraint). The model
    parameters named in ``MinTcotOptions.sensitivities`` enter as NLP
    parameters θ (:mod:`cargo_opt.optimisation.sensitivities`).

Objective
    TCOT = Σ e_{j,i} / (m g Δx) (Eq. 16 on an exact periodic orbit: the supply
    energy over the period, Δx the shift), the quantity
    :meth:`cargo_opt.robots.interface.RobotModel.orbit_metrics` computes from the shooting
    problem's orbit quadratures q(z, p) (checked at the solution:
    ``tcot_gap``). The per-node unknowns are for speed: the period's energy
    as one quadrature is a dense Jacobian row, which defeats CasADi's column
    colouring; with sparse rows, and the shooting residual inlined so that
    ``cse`` shares its integrator calls with the quadrature rows and the
    event states below, a Jacobian is several times cheaper.

Constraints
    * c(z, p(a)) = 0: continuity, guards at the events, resets, periodicity
      and total duration 1/f (the forcing period and the section phase follow
      f, so c is smooth in every actuation parameter);
    * physical mode sequence (the conditions the shooting solver only checks
      afterwards): every guard of every segment stays on its armed side at the
      interior nodes (foot clearance ≥ 0 in flight, normal force ≥ 0 and the
      friction cone in stance, the sign of the slip velocity in slip), each
      guard scaled by its largest magnitude on the guess; at every event with
      outcome cases, the taken outcome is admissible at the state just before
      the event (the last node interval integrated once more), and every
      earlier outcome stays inadmissible in the entry that excludes it at the
      guess (the simulator takes the first admissible outcome);
    * the robot's named limits: its path limits at every node (Cargo's Table
      II: |φ̇_hip|·i_gear ≤ n_max, |φ_hip − φ_hip,rest| ≤ the largest hip
      deflection) and its period-mean limits through quadratures (Cargo's
      cycle-mean |I| = current charge / period ≤ the continuous current);
    * hop height: the flight segment's apex, reached δ_k after liftoff (one
      more integration from the segment's first node), has the robot's apex
      state at 0 (Cargo: ẏ_C) and its clearance (Cargo: y_C − R) ≥ h_min
      (default 2 mm): the exact maximum clearance, not a node sample;
    * positive speed: Δx ≥ v_min · period;
    * durations ≥ 0, actuation bounds (default: A ≥ 0, f within the robot's
      natural frequency ± 1 Hz: for Cargo Eq. 17's f_nat, the paper's Eq. 19
      range).

Derivatives
    The node intervals are integrated by the compiled DOP853 driver with
    their variational equations (:mod:`cargo_opt.hybrid.node_flows.compiled`,
    ``integrator="compiled"``, the default), so the constraint Jacobian and
    the objective gradient are exact to the integrator tolerance, including
    the jumps of the supply power where the hip power changes sign (which
    CVODES's forward sensitivities, ``integrator="cvodes"``, miss). The
    Hessian of the Lagrangian is IPOPT's limited-memory (L-BFGS)
    approximation by default: exact second derivatives need second-order
    sensitivities through every integrator, available with CVODES only, at
    a much higher cost per iteration (``hessian="exact"`` stays available).
    Timings: ``benchmarks/bench_min_tcot.py`` and ``docs/optimisation.md``.

Stability
    With ``max_spectral_radius`` ρ_max, the row ρ(M(z, a)) ≤ ρ_max: the
    spectral radius of the saltation monodromy built on the NLP's unknowns,
    the orbit's Floquet monodromy on the feasible set
    (:mod:`cargo_opt.optimisation.stability_margin`: its exact gradient in
    every unknown from second-order variational equations). Either way the re-solved
    optimum's Floquet multipliers (``hybrid.floquet``, from the saltation
    matrices) are computed, and ``stable`` / ``within_margin`` say whether
    ρ < 1 and ρ ≤ ρ_max.

After the solve
    The NLP's point is checked as an orbit at the optimal parameters
    (:func:`~cargo_opt.hybrid.shooting.orbit_at`: the shooting residual
    within 10·constraint_tolerance, the consistency checks of the mode
    sequence on a fine grid); where it is not one, it seeds
    :func:`~cargo_opt.hybrid.shooting.solve_periodic_orbit` (Newton) at the
    optimal parameters instead. Then Floquet and
    :meth:`~cargo_opt.robots.interface.RobotModel.orbit_metrics`. Inequality constraints
    whose multipliers are non-zero at the solution are listed as active; an
    active guard or outcome constraint (a *boundary* block kind) means the
    optimum lies on a boundary of the mode sequence (the gait would change
    its sequence beyond it), and the result says so.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cargo_opt.analysis.gait import Gait, gait_of, solve_gait
from cargo_opt.hybrid.shooting import OrbitGuess, orbit_at
from cargo_opt.hybrid.node_flows.compiled import INTEGRATION_FAILED
from cargo_opt.robots.interface import LimitKind, RobotModel
from cargo_opt.optimisation.gait_nlp import GaitBlocks
from cargo_opt.optimisation.nlp_layout import ConstraintKind, NlpLayout, VariableKind
from cargo_opt.optimisation.nlp_solve import (IPOPT_KEYS, OPTIMAL, SECOND_MEMORY, ipopt_options, run_ipopt,
                                              solve_layout, status_of, unscaled_measures, warm_start_options)
from cargo_opt.optimisation.options import Hessian, MinTcotOptions
from cargo_opt.optimisation.phase_one import PhaseOneStop
from cargo_opt.optimisation.sensitivities import optimum_sensitivities

__all__ = ["MinTcotOptions", "MinTcotProblem", "MinTcotResult", "minimise_tcot", "Hessian",
           "OPTIMAL", "BOUNDARY_KINDS"]

#: Largest violation of the NLP's rows at a warm start (IPOPT's primal infeasibility at its first iterate) from
#: which a warm solve that stalls or is declared infeasible is solved again cold from the same point: in two
#: design studies none of the 48 such retries from a point violating the rows by more than this converged (the
#: largest violation of one that did: 0.39), and 19 of the 69 from closer did (docs/optimisation.md, "Phase 1
#: and a stalled solve").
RETRY_START_VIOLATION = 0.5
#: Least relative violation σ* above which phase 1 declares the design constraints infeasible.
INFEASIBLE_VIOLATION = 1e-6
#: Names of the constraint kinds that keep the mode sequence (an active one: the optimum is on its boundary).
BOUNDARY_KINDS = frozenset(kind.name for kind in ConstraintKind if kind.boundary)
#: Settings a solve of a built NLP may change without building it again: the hop rows' bound and IPOPT's
#: iteration limit (a path step's NLP, capped at the path's iterations, is re-solved at the target's).
RESOLVE_SETTINGS = ("min_hop_height", "max_iterations")


@dataclass
class MinTcotResult:
    """The NLP's outcome at one payload.

    ``status``: ``"optimal"`` (IPOPT solved, the optimum re-solves as a
    consistent periodic orbit), ``"infeasible"`` (IPOPT found the constraints
    infeasible, or restoration failed), ``"not_converged"`` (iteration limit
    or another IPOPT failure), ``"inconsistent_orbit"`` (solved, but the
    optimum does not re-solve as a consistent orbit of the hybrid system).
    ``ipopt`` holds IPOPT's return status, iterations, final primal
    infeasibility (constraint violation) and dual infeasibility (first-order
    optimality) as IPOPT measures them (scaled), and the unscaled ones
    recomputed here. ``actuation`` the optimal free parameters,
    ``p`` the full parameter vector, ``tcot`` the NLP objective,
    ``metrics``/``gait`` the re-solved orbit's (with Floquet ``stability``),
    ``active`` the active inequality constraints [{name, kind, gait, value,
    bound, multiplier}], ``at_sequence_boundary`` whether one of them is a
    guard/outcome constraint, ``multipliers`` the sensitivities of TCOT_min to
    the hop-height bound [1/m] and to the current limit [1/A], from the
    constraints' multipliers (df*/db = −λ for a row ≤ b in CasADi's sign
    convention), ``sensitivities`` the derivatives of the optimum in the
    model parameters of ``MinTcotOptions.sensitivities``
    (:func:`cargo_opt.optimisation.sensitivities.optimum_sensitivities`),
    ``problem`` the :class:`MinTcotProblem` it was solved on (a re-solve of it
    at another hop bound moves that problem's bound, not this result's numbers).
    """

    payload_mass: float
    status: str
    message: str
    tcot: float
    actuation: dict
    p: np.ndarray
    ipopt: dict
    sequence: str
    active: list = field(default_factory=list)
    at_sequence_boundary: bool = False
    multipliers: dict = field(default_factory=dict)
    gait: Gait | None = None
    wall_time: float = 0.0
    timings: dict = field(default_factory=dict)
    sensitivities: dict | None = None
    w: np.ndarray | None = field(default=None, repr=False)
    lam_g: np.ndarray | None = field(default=None, repr=False)
    lam_x: np.ndarray | None = field(default=None, repr=False)
    problem: MinTcotProblem | None = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        return self.status == OPTIMAL

    @property
    def metrics(self) -> dict:
        return self.gait.metrics if self.gait is not None else {}

    @property
    def spectral_radius(self) -> float:
        return self.gait.stability.spectral_radius if self.gait is not None and self.gait.stability else math.nan


class MinTcotProblem:
    """The NLP of one mode sequence near one converged orbit (see the module docs): one gait's blocks and its TCOT."""

    def __init__(self, model: RobotModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions,
                 parametric: tuple[str, ...] = ()):
        self.model, self.options, self.parametric = model, options, tuple(parametric)
        #: the hop bound the hop rows were built with, (clearance − h_built)/hop_scale ≥ 0 (:meth:`solve_as`)
        self.built_hop_height = options.min_hop_height
        p0 = np.asarray(p0, float)
        names = model.parameter_names
        self.layout = layout = NlpLayout()
        unknown = [n for n in options.sensitivities + self.parametric if n not in names]
        if unknown:
            raise ValueError(f"sensitivities or parameters asked for {unknown}, which are not model parameters "
                             f"({', '.join(names)})")
        theta = {name: layout.add_parameter(name, p0[names.index(name)])
                 for name in dict.fromkeys(options.sensitivities + self.parametric)}
        payload = float(p0[names.index("payload_mass")])
        self.gait = GaitBlocks(layout, model, guess, p0, options, f"{payload:g} kg", theta)
        self.shooting, self.free, self.free_index = self.gait.shooting, self.gait.free, self.gait.free_index
        self.nz, self.hop_scale, self.stability = self.gait.nz, self.gait.hop_scale, self.gait.stability
        self.w, self.objective, self.g = layout.w, self.gait.tcot, layout.g()
        self.w0, self.lbw, self.ubw = layout.w0, layout.lbw, layout.ubw
        #: IPOPT Functions of this NLP by their options (a re-solve at another hop bound builds none)
        self.solvers: dict = {}
        self.functions = ca.Function("min_tcot", [self.w, layout.theta],
                                     [self.objective, self.g, self.gait.period, self.gait.shift],
                                     ["w", "theta"], ["tcot", "g", "period", "shift"])

    @property
    def p0(self) -> np.ndarray:
        """The parameter vector the NLP is solved at (its free actuation entries the start's)."""
        return self.gait.p0

    @property
    def lbg(self) -> np.ndarray:
        return self.layout.lbg

    @property
    def ubg(self) -> np.ndarray:
        return self.layout.ubg

    def serves(self, model: RobotModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions,
               parametric: tuple[str, ...] = ()) -> bool:
        """Whether this is the NLP that (model, guess, p0, options, parametric) would build but for the start, the
        :data:`RESOLVE_SETTINGS` and the values of the ``parametric`` parameters: the same model, mode sequence and
        other options, p0 the same outside the free actuation and those parameters."""
        fixed = np.ones(self.p0.size, bool)
        fixed[self.free_index] = False
        fixed[[self.model.parameter_names.index(name) for name in self.parametric]] = False
        same = dataclasses.replace(options, **{name: getattr(self.options, name) for name in RESOLVE_SETTINGS})
        return (model is self.model and tuple(parametric) == self.parametric
                and guess.sequence.describe() == self.shooting.sequence.describe()
                and same == self.options and np.array_equal(np.asarray(p0, float)[fixed], self.p0[fixed]))

    def solve_as(self, options: MinTcotOptions, p0: np.ndarray) -> None:
        """Solve from now on with ``options`` (which it :meth:`serves`) at p0: IPOPT's settings, the hop rows held
        at clearance ≥ ``options.min_hop_height``, the parametric parameters at p0's values."""
        self.options = options
        self.layout.set_lower(ConstraintKind.HOP_HEIGHT,
                              (options.min_hop_height - self.built_hop_height) / self.hop_scale)
        self.gait.move_to(p0)

    def values(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """TCOT, the constraint rows g, the period [s] and the shift [m] at w (and θ at its value)."""
        out = self.functions(w=w, theta=np.array(self.layout.theta0))
        return {key: np.asarray(value).ravel() for key, value in out.items()}

    # -- solving

    def solve(self, warm: MinTcotResult | None = None, x0: np.ndarray | None = None,
              settings: dict | None = None) -> dict:
        """Run IPOPT from the guess (or ``x0``), or warm from an earlier optimum of the same layout, ``settings``
        over the options' own.

        A warm start takes the earlier optimum's point and multipliers.
        Returns the raw solution, multipliers and IPOPT's statistics.
        """
        options = {**ipopt_options(self.options), **(settings or {})}
        start = {"x0": self.w0 if x0 is None else x0}
        if self.fits(warm):
            options.update(warm_start_options())
            start = {"x0": warm.w, "lam_g0": warm.lam_g, "lam_x0": warm.lam_x}
        return solve_layout(self.layout, self.objective, self.g, options, start, self.solvers)

    def fits(self, warm: MinTcotResult | None) -> bool:
        """Whether ``warm`` is an optimum of this layout (same unknowns and rows) that a solve can start from."""
        return warm is not None and warm.w is not None and warm.w.size == self.w0.size \
            and warm.lam_g.size == self.lbg.size

    def design_violation(self, w: np.ndarray) -> float:
        """Largest relative violation of the design inequalities (limits, hop height, speed) at w (≤ 0: none)."""
        return max(self.block_violations(w).values())

    def block_violations(self, w: np.ndarray) -> dict[str, float]:
        """Largest relative violation per design block at w (≤ 0: satisfied), by the block's label."""
        return self.layout.violations(self.values(w)["g"])

    def least_violation(self, x0: np.ndarray) -> dict:
        """Phase 1: min Σ_b σ_b, σ_b ≥ 0, s.t. the orbit and sequence constraints, each design block relaxed by σ_b.

        An L1 elastic problem: the σ_b are relative (the limits are
        normalised to ±1, the hop row by ``hop_scale``, the speed row in m);
        Σσ* > 0 at a solution is a local certificate that the design
        constraints cannot all hold on this mode sequence. It ends sooner
        where Σσ stalls (:class:`~cargo_opt.optimisation.phase_one.PhaseOneStop`).
        Returns the raw IPOPT result with ``sigma`` (the largest σ_b),
        ``violations`` {block label: σ_b} and ``stalled``.
        """
        layout = self.layout
        design = [b for b in layout.constraints if b.kind.design]
        sigma = ca.MX.sym("sigma", len(design))
        rows, lower, upper, k = [], [], [], 0
        for block, expr in layout.pairs():
            if block.kind.design:
                if np.isfinite(block.lower).any():
                    rows.append(expr + sigma[k])
                    lower.append(block.lower), upper.append(np.full(block.size, np.inf))
                if np.isfinite(block.upper).any():
                    rows.append(expr - sigma[k])
                    lower.append(np.full(block.size, -np.inf)), upper.append(block.upper)
                k += 1
            else:
                rows.append(expr)
                lower.append(block.lower), upper.append(block.upper)
        nlp = {"x": ca.vertcat(self.w, sigma), "f": ca.sum1(sigma), "g": ca.cse(ca.vertcat(*rows))}
        if layout.parameter_names:
            nlp["p"] = layout.theta
        excess = self.block_violations(x0)
        start = {"x0": np.concatenate([x0, [excess[b.label] + 1e-3 for b in design]])}
        lbg, ubg = np.concatenate(lower), np.concatenate(upper)
        stop = PhaseOneStop(layout.nw + len(design), lbg.size)
        raw = run_ipopt(nlp, {**ipopt_options(self.options), "iteration_callback": stop}, start,
                        np.concatenate([self.lbw, np.zeros(len(design))]),
                        np.concatenate([self.ubw, np.full(len(design), np.inf)]), lbg, ubg,
                        np.array(layout.theta0) if layout.parameter_names else None)
        values = raw["w"][layout.nw:]
        raw["violations"] = {b.label: float(v) for b, v in zip(design, values)}
        raw["sigma"], raw["w"] = float(np.max(values)), raw["w"][:layout.nw]
        raw["stalled"] = stop.stalled
        return raw

    def active_constraints(self, w: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                           tolerance: float = 1e-6) -> list[dict]:
        """Inequalities (and variable bounds of the actuation) with a non-zero multiplier at w."""
        return self.layout.active(w, self.values(w)["g"], lam_g, lam_x, tolerance)

    def multipliers(self, lam_g: np.ndarray) -> dict[str, float]:
        """dTCOT_min/dh_min [1/m] and the derivative in each period-mean limit's bound (Cargo:
        ``dtcot_dmax_mean_current`` [1/A]), from the multipliers of their rows."""
        found = {"dtcot_dmin_hop_height": -self.layout.multiplier(lam_g, ConstraintKind.HOP_HEIGHT) / self.hop_scale}
        for limit in self.model.limits:
            if limit.kind is LimitKind.MEAN:
                found[f"dtcot_dmax_{limit.name}"] = -self.layout.multiplier(lam_g, ConstraintKind.MEAN_LIMIT,
                                                                            limit=limit.name) / limit.bound
        return found

    def optimum_guess(self, w: np.ndarray) -> tuple[OrbitGuess, np.ndarray]:
        """The optimum's orbit as a guess for the shooting solver, and the optimal parameter vector."""
        p = self.gait.parameters_at(w)
        return self.gait.orbit_guess_at(w, p), p


def _infeasible(model: RobotModel, problem: MinTcotProblem, phase1: dict, options: MinTcotOptions,
                started: float) -> MinTcotResult:
    """The result of a phase 1 that proved the design constraints infeasible: the least violation and where."""
    w = phase1["w"]
    guess, p = problem.optimum_guess(w)
    worst = [f"{name} (relative violation {value:.3g})" for name, value in phase1["violations"].items()
             if value > INFEASIBLE_VIOLATION]
    message = (f"no orbit of this mode sequence meets the design constraints; phase 1 (IPOPT "
               f"{phase1['return_status']}, {phase1['iterations']} iterations) ends at a least relative violation of "
               f"{phase1['sigma']:.4g} in: " + ", ".join(worst or ["(none named)"]))
    ipopt = {key: phase1[key] for key in IPOPT_KEYS}
    ipopt.update(hessian=options.hessian, unknowns=int(w.size), constraints=int(problem.lbg.size),
                 phase1={"sigma": phase1["sigma"], "violated": worst})
    result = MinTcotResult(float(p[model.parameter_names.index("payload_mass")]), "infeasible", message, math.nan,
                           problem.gait.actuation_at(w), p, ipopt, problem.shooting.sequence.describe(), w=w)
    result.wall_time = time.perf_counter() - started
    return result


def checked_gait(model: RobotModel, gait: GaitBlocks, w: np.ndarray, p: np.ndarray, raw: dict,
                 options: MinTcotOptions) -> tuple[Gait, str]:
    """The NLP point's orbit of ``gait`` at p as a consistent gait: checked there, else re-solved by Newton from it.

    Returns the gait (``success`` False if neither holds) and how it was found.
    """
    z = gait.layout.of(w, VariableKind.SHOOTING, gait=gait.gait)
    found = gait_of(model, orbit_at(gait.shooting, z, p, raw["return_status"], raw["iterations"]))
    if found.success:
        return found, "checked at the NLP's point"
    # not within the residual bound there, or inconsistent: Newton from it
    return solve_gait(model, gait.orbit_guess_at(w, p), p, options.shooting_options(model)), "re-solved"


def minimise_tcot(model: RobotModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions | None = None,
                  warm: MinTcotResult | None = None, parametric: tuple[str, ...] = (),
                  margin_binds: bool = False) -> MinTcotResult:
    """:func:`_minimise_tcot`, a node interval the integrator cannot take (a start far outside the model's
    range, e.g. a payload of 10⁵ kg) reported as a failed solve (``"integration_failed"``) instead of raised."""
    started = time.perf_counter()
    try:
        return _minimise_tcot(model, guess, p0, options, warm, parametric, margin_binds)
    except RuntimeError as err:  # CasADi prefixes the node flow's own message with where it passed it on
        reason = re.search(rf"\S+ interval from t = [^\n]*{INTEGRATION_FAILED}[^\n]*", str(err))
        if reason is None:
            raise
        payload = float(p0[model.parameter_names.index("payload_mass")])
        result = MinTcotResult(payload, "integration_failed",
                               f"a node interval could not be integrated: {reason.group(0)}", math.nan, {},
                               np.asarray(p0, float), {}, guess.sequence.describe())
        result.wall_time = time.perf_counter() - started
        return result


def _minimise_tcot(model: RobotModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions | None = None,
                   warm: MinTcotResult | None = None, parametric: tuple[str, ...] = (),
                   margin_binds: bool = False) -> MinTcotResult:
    """The minimum-TCOT gait of ``guess``'s mode sequence, from ``guess`` at parameters p0 (see the module docs).

    The guess need not be an exact orbit (a settled simulation's cycle will
    do): IPOPT restores feasibility and optimises at once. ``warm``, an
    earlier optimum of the same sequence and layout (e.g. at a nearby bound),
    starts IPOPT at its point and multipliers; where it was solved on the
    very NLP these arguments describe but for the hop bound or IPOPT's
    iteration limit (the hop-bound re-solve of
    :func:`~cargo_opt.optimisation.optimum.optimum_from_start`, from a
    path's last step too), that NLP is solved again, its hop rows' bound
    moved (:meth:`MinTcotProblem.serves`), instead of being built anew.

    With a stability margin (unless ``warm`` was solved with it), the NLP is
    first solved without it (from ``warm`` if given); an optimum within the
    margin is the answer (the row would be inactive); for one outside it the
    NLP with the margin starts from ``guess`` again, not from that optimum
    (a free optimum can sit where an event grazes, e.g. the Fourier torque's
    touchdown at zero approach speed, where the saltation matrix and hence ρ
    are not differentiable and IPOPT did not converge from it). A free
    optimum that is no consistent orbit (its touchdown, say, entering a
    stance that would need a pulling normal force, which the entry rule
    leaves at once) has no spectral radius to hold against the margin and
    is not the NLP with the margin's start either, so that NLP is solved
    from ``guess`` as well; its optimum is checked the same way.

    ``parametric``: model parameters that enter the NLP as parameters θ
    (as ``options.sensitivities`` do, without the sensitivities computed),
    so that a solve at other values of them, from ``warm`` solved on this
    NLP, solves it again instead of building it anew: a continuation in the
    payload (:mod:`cargo_opt.optimisation.design_capacity`).

    ``margin_binds``: the caller knows that the optimum without the margin
    lies outside it here (``guess`` is an optimum at these parameters that
    needed the row), so the NLP with the margin is solved at once, from
    ``guess`` as it would be after the free NLP, which is skipped.

    With ``options.sensitivities``, an optimal result carries the optimum's
    derivatives in those parameters
    (:func:`cargo_opt.optimisation.sensitivities.optimum_sensitivities`).
    """
    options = options or MinTcotOptions()
    free = None
    if options.max_spectral_radius is not None and not margin_binds \
            and not (warm is not None and warm.ipopt.get("margin_row")):
        free = minimise_tcot(model, guess, p0, dataclasses.replace(options, max_spectral_radius=None), warm,
                             parametric)
        if free.success and free.spectral_radius <= options.max_spectral_radius:
            free.message += f"; within the stability margin {options.max_spectral_radius:g} unconstrained"
            return free
        if not free.success and free.status != "inconsistent_orbit":
            return free
    started = time.perf_counter()
    reused = warm is not None and warm.problem is not None and warm.problem.serves(model, guess, p0, options,
                                                                                    parametric)
    if reused:
        problem = warm.problem
        problem.solve_as(options, p0)
    else:
        problem = MinTcotProblem(model, guess, p0, options, parametric)
    built = time.perf_counter()
    phase1 = None
    if not problem.fits(warm):  # e.g. the optimum without the margin row: no start for the NLP with it
        warm = None
    if warm is None and problem.design_violation(problem.w0) > 0:
        phase1 = problem.least_violation(problem.w0)
        if status_of(phase1["return_status"]) == OPTIMAL and phase1["sigma"] > INFEASIBLE_VIOLATION:
            return _infeasible(model, problem, phase1, options, started)
    x0 = None if phase1 is None else phase1["w"]
    raw = problem.solve(warm, x0)
    retried = None  # how the second attempt differs, and how the first ended
    ended = status_of(raw["return_status"])
    if ended == "not_converged" and phase1 is not None and phase1["sigma"] <= INFEASIBLE_VIOLATION:
        # phase 1 met the design rows (stalled or not), but at a point from which the NLP stalls: where on the
        # feasible set phase 1 lands is sensitive to round-off in the start (docs/optimisation.md); the NLP once
        # more from the start itself, IPOPT's own restoration phase taking care of its violation
        retried = (f"from the start, without phase 1; before: {raw['return_status']} after {raw['iterations']} "
                   "iterations from phase 1's point")
        raw = problem.solve(None, None)
    elif warm is not None and ended in ("not_converged", "infeasible") \
            and raw["start_infeasibility"] <= RETRY_START_VIOLATION:
        # a warm start that stalls or that IPOPT's own restoration calls infeasible (the earlier optimum's
        # multipliers can lead IPOPT astray, and its path is sensitive to round-off, as the co-design's: its verdict
        # says where that path went, not that no gait exists) is solved once more cold with a second L-BFGS memory,
        # from the same point, before the NLP is reported as it ended, unless that point is far from the rows (or
        # IPOPT could not evaluate it: no first iterate, a NaN start violation, which no retry has recovered from); a
        # cold solve that stalls is reported as it is (a second memory from the same cold start hardly ever ends
        # elsewhere: docs/optimisation.md)
        retried = f"a second L-BFGS memory; before: {raw['return_status']} after {raw['iterations']} iterations"
        raw = problem.solve(None, warm.w if reused else x0, SECOND_MEMORY)
    solved = time.perf_counter()
    w, lam_g, lam_x = raw["w"], raw["lam_g"], raw["lam_x"]
    ipopt = {key: raw[key] for key in IPOPT_KEYS}
    ipopt.update(unscaled_measures(problem.layout, raw))
    ipopt.update(hessian=options.hessian, margin_row=options.max_spectral_radius is not None,
                 unknowns=int(w.size), constraints=int(problem.lbg.size))
    if free is not None and free.success:
        ipopt["free_spectral_radius"] = free.spectral_radius  # the optimum without the row, outside the margin
    p = problem.gait.parameters_at(w)
    payload = float(p[model.parameter_names.index("payload_mass")])
    status = status_of(raw["return_status"])
    active = problem.active_constraints(w, lam_g, lam_x)
    boundary = any(a["kind"] in BOUNDARY_KINDS for a in active)
    attempt = f" (attempt 2, {retried})" if retried else ""
    message = f"IPOPT: {raw['return_status']} after {raw['iterations']} iterations{attempt}"
    result = MinTcotResult(payload, status, message,
                           raw["f"], problem.gait.actuation_at(w), p, ipopt, problem.shooting.sequence.describe(),
                           active, boundary, problem.multipliers(lam_g), w=w, lam_g=lam_g, lam_x=lam_x,
                           problem=problem)
    checked = time.perf_counter()
    if status == OPTIMAL:
        gait, how = checked_gait(model, problem.gait, w, p, raw, options)
        result.gait = gait
        if not gait.success:
            result.status = "inconsistent_orbit"
            result.message += f"; the optimum does not re-solve as a consistent orbit: {gait.message}"
        else:
            result.metrics["tcot_gap"] = abs(gait.metrics["tcot"] - raw["f"]) / gait.metrics["tcot"]
            result.message += (f"; orbit {how} ({gait.orbit.message}); {gait.stability.verdict}")
            if boundary:
                result.message += "; the optimum lies on a boundary of the mode sequence"
    if phase1 is not None:
        result.ipopt["phase1"] = {key: phase1[key] for key in ("sigma", "return_status", "stalled", "iterations",
                                                               "solve_time")}
    result.timings = {"build": built - started, "ipopt": raw["solve_time"], "measures": checked - solved,
                      "orbit_checks": time.perf_counter() - checked}
    if options.sensitivities and result.success:
        sensed = time.perf_counter()
        result.sensitivities = optimum_sensitivities(problem, raw)
        result.timings["sensitivities"] = time.perf_counter() - sensed
    result.wall_time = time.perf_counter() - started
    return result
