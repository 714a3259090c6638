"""The minimum-TCOT gait at one payload as a nonlinear program over the actuation and the orbit.

The paper finds its most efficient gaits by brute force (a grid of protocol
runs and a filter). Here the same question is one NLP, solved by IPOPT
through CasADi with exact first derivatives.

Unknowns
    w = (z, a): the multiple-shooting unknowns z of
    :class:`~cargo_opt.hybrid.shooting.ShootingProblem` (node states, segment
    durations, shift along x_C) over the fixed mode sequence of a settled
    gait, the free actuation parameters a (A_hip [N m] and f_hip [Hz] for the
    sine; the frequency and the coefficients of a Fourier series, or any
    subset), one *apex offset* δ_k [s] per flight segment k, and per node
    interval its supply energy e_{j,i} [J] and current charge q_{j,i} [A s]
    (equal to the node integrator's quadratures by constraint).

Objective
    TCOT = Σ e_{j,i} / (m g Δx) (Eq. 16 on an exact periodic orbit: the supply
    energy over the period, Δx the shift), the quantity
    :func:`cargo_opt.analysis.gait.orbit_metrics` computes from the shooting
    problem's orbit quadratures q(z, p) (checked at the solution:
    ``tcot_gap``). The per-node unknowns are for speed: the period's energy
    as one quadrature is a dense Jacobian row, which defeats CasADi's column
    colouring (0.56 s per Jacobian at 100 kg, against 0.09 s with sparse rows,
    the shooting residual inlined so that ``cse`` shares its integrator calls
    with the quadrature rows and the event states below).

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
    * Table II limits as ``shared/design/model.md`` reads them: |φ̇_hip|·i_gear
      ≤ n_max and |φ_hip − φ_hip,rest| ≤ 0.52 rad at every node (path limits
      at sample points), cycle-mean |I| = current charge / period ≤ 8.27 A
      (a quadrature);
    * hop height: the flight segment's apex, reached δ_k after liftoff (one
      more integration from the segment's first node), has ẏ_C = 0 and
      clearance y_C − R ≥ h_min (default 2 mm): the exact maximum clearance,
      not a node sample;
    * positive speed: Δx ≥ v_min · period;
    * durations ≥ 0, actuation bounds (default: A ≥ 0, f within f_nat ± 1 Hz,
      the paper's Eq. 19 range).

Derivatives
    The node intervals are integrated by the compiled DOP853 driver with
    their variational equations (:mod:`cargo_opt.hybrid.node_flows.compiled`,
    ``integrator="compiled"``, the default), so the constraint Jacobian and
    the objective gradient are exact to the integrator tolerance, including
    the jumps of the supply power where the hip power changes sign (which
    CVODES's forward sensitivities, ``integrator="cvodes"``, miss). Measured
    at 100 kg: one constraint Jacobian 0.05 s against 0.30 s with CVODES; the whole NLP
    12–13 + 5 IPOPT iterations with the compiled flows against 25 + 9 with
    CVODES (the same TCOT_min to 2e-9). The Hessian of the Lagrangian is
    IPOPT's limited-memory (L-BFGS) approximation by default: exact second
    derivatives need second-order sensitivities through every integrator,
    available with CVODES only. Measured at 100 kg from the same start
    (CVODES): exact Hessian 18 iterations in 25.6 s, L-BFGS 13 iterations in
    2.3 s, the same optimum to 3e-9 (``hessian="exact"`` stays available).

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
    :func:`~cargo_opt.analysis.gait.orbit_metrics`. Inequality constraints
    whose multipliers are non-zero at the solution are listed as active; an
    active guard or outcome constraint means the optimum lies on a boundary
    of the mode sequence (the gait would change its sequence beyond it), and
    the result says so.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cargo_opt.analysis.gait import Gait, gait_of, solve_gait
from cargo_opt.analysis.metrics import weight
from cargo_opt.hybrid.shooting import OrbitGuess, ShootingOptions, ShootingProblem, orbit_at
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.statics import eq17_frequency
from cargo_opt.optimisation.stability_margin import StabilityMargin

#: Status of an NLP solved to IPOPT's tolerance whose optimum re-solves as a consistent orbit.
OPTIMAL = "optimal"
#: IPOPT return statuses that count as solved.
SOLVED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
HESSIANS = ("limited-memory", "exact")
#: Constraint blocks that the design asks for (relaxed in phase 1), as opposed to the orbit's physics.
DESIGN_BLOCKS = ("motor speed limit", "hip deflection limit", "cycle-mean current limit", "hop height",
                 "positive speed", "stability margin")
#: Least relative violation σ* above which phase 1 declares the design constraints infeasible.
INFEASIBLE_VIOLATION = 1e-6


@dataclass(frozen=True)
class MinTcotOptions:
    """Settings of the minimum-TCOT NLP.

    ``min_hop_height`` [m] the apex clearance bound; ``min_speed`` [m/s] the
    least mean forward speed; ``max_spectral_radius`` ρ_max, the stability
    margin constrained in the NLP (None: none; ρ < 1 is reported either way); ``free`` the actuation
    parameters optimised (None: all of the torque profile's); ``bounds``
    {name: (low, high)} overriding the default bounds of free parameters;
    ``frequency_half_width`` [Hz] the default frequency bound around f_nat
    (Eq. 17); ``nodes_per_segment`` shooting nodes per segment (path
    constraints sit at its interior nodes); ``rtol``/``atol`` of the node
    integrators; ``tolerance`` IPOPT's tol and ``constraint_tolerance`` its
    constr_viol_tol (max |c| in the shooting units); IPOPT stops early at an
    *acceptable* point after 3 iterations with dual infeasibility ≤
    ``acceptable_tolerance`` and constraint violation ≤ 10·constraint_tolerance
    (the integrators' noise floor at rtol 1e-10 keeps it from the tight
    targets at some payloads; the orbit check afterwards holds the residual
    to 1e-8 either way, re-solving by Newton where it does not); ``max_iterations``; ``hessian``
    ``"limited-memory"`` or ``"exact"``; ``integrator`` of the node intervals
    (``ShootingOptions.integrator``: ``"compiled"`` or ``"cvodes"``).

    Two nodes per segment by default: TCOT_min agrees with four nodes to
    1e-8 at 100 kg (0.151990334 against 0.151990335) at 20 % less time, and
    the consistency checks of the optimum's orbit run on a fine grid anyway.
    """

    min_hop_height: float = 0.002
    min_speed: float = 1e-6
    max_spectral_radius: float | None = None
    free: tuple[str, ...] | None = None
    bounds: tuple[tuple[str, float, float], ...] = ()
    frequency_half_width: float = 1.0
    nodes_per_segment: int = 2
    rtol: float = 1e-10
    atol: float = 1e-10
    tolerance: float = 1e-8
    constraint_tolerance: float = 1e-9
    acceptable_tolerance: float = 1e-6
    max_iterations: int = 300
    hessian: str = "limited-memory"
    integrator: str = "compiled"

    def __post_init__(self):
        if self.hessian not in HESSIANS:
            raise ValueError(f"hessian must be one of {HESSIANS}, not {self.hessian!r}")
        if self.hessian == "exact" and self.integrator == "compiled":
            raise ValueError('hessian="exact" needs second derivatives of the node flows: use integrator="cvodes"')
        if self.min_hop_height < 0:
            raise ValueError("min_hop_height must be >= 0")
        if self.max_spectral_radius is not None and not self.max_spectral_radius > 0:
            raise ValueError("max_spectral_radius must be > 0")

    @classmethod
    def from_dict(cls, values: dict) -> "MinTcotOptions":
        """The options from their ``dataclasses.asdict`` form (e.g. read back from JSON)."""
        values = dict(values)
        if values.get("free") is not None:
            values["free"] = tuple(values["free"])
        values["bounds"] = tuple(tuple(b) for b in values.get("bounds", ()))
        return cls(**values)

    def free_parameters(self, model: CargoModel) -> tuple[str, ...]:
        """The optimised actuation parameters (``free``, or all of the torque profile's)."""
        return tuple(self.free or model.actuation.parameter_names)

    def shooting_options(self, model: CargoModel) -> ShootingOptions:
        """The orbit solver's settings for this NLP: its nodes and tolerances; sensitivities of the free actuation only.

        (Every orbit the optimiser solves is at fixed values of the other
        parameters, so their sensitivities need not be integrated.)
        """
        names = model.parameter_names
        return ShootingOptions(nodes_per_segment=self.nodes_per_segment, rtol=self.rtol, atol=self.atol,
                               tolerance=self.constraint_tolerance * 1e-1, max_residual=self.constraint_tolerance * 10,
                               integrator=self.integrator,
                               sensitivity_parameters=tuple(names.index(n) for n in self.free_parameters(model)
                                                            if n in names))


@dataclass
class Constraint:
    """One named block of g(w) with its bounds."""

    name: str
    expr: ca.MX
    lower: np.ndarray
    upper: np.ndarray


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
    ``active`` the active inequality constraints [{name, value, bound,
    multiplier}], ``at_sequence_boundary`` whether one of them is a
    guard/outcome constraint, ``multipliers`` the sensitivities of TCOT_min to
    the hop-height bound [1/m] and to the current limit [1/A], from the
    constraints' multipliers (df*/db = −λ for a row ≤ b in CasADi's sign
    convention).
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
    w: np.ndarray | None = field(default=None, repr=False)
    lam_g: np.ndarray | None = field(default=None, repr=False)
    lam_x: np.ndarray | None = field(default=None, repr=False)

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
    """The NLP of one mode sequence near one converged orbit (see the module docs)."""

    def __init__(self, model: CargoModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions):
        self.model, self.options = model, options
        self.system = model.system
        self.p0 = np.asarray(p0, float)
        names = model.parameter_names
        self.free = options.free_parameters(model)
        unknown = [n for n in self.free if n not in model.actuation.parameter_names]
        if unknown:
            raise ValueError(f"free parameters {unknown} are not actuation parameters "
                             f"({', '.join(model.actuation.parameter_names)})")
        self.free_index = [names.index(n) for n in self.free]
        self.shooting = ShootingProblem(self.system, guess, self.p0, self.system.translation_invariant,
                                        options.shooting_options(model))
        seq = self.shooting.sequence
        self.flights = [j for j, mode in enumerate(seq.modes) if mode == "flight"]
        if not self.flights:
            raise ValueError(f"the mode sequence has no flight segment, so no hop height: {seq.describe()}")
        self.nz = self.shooting.layout.size
        #: the hop-height row is (clearance − h_min) / hop_scale, relative like the normalised limits [m]
        self.hop_scale = max(options.min_hop_height, 1e-3)
        self._build()

    # -- building

    def p_of(self, a: ca.MX) -> ca.MX:
        """The full parameter vector with the free actuation entries a."""
        entries = [ca.MX(float(v)) for v in self.p0]
        for k, index in enumerate(self.free_index):
            entries[index] = a[k]
        return ca.vertcat(*entries)

    def _build(self) -> None:
        sh, lay, system, model = self.shooting, self.shooting.layout, self.system, self.model
        seq, opts, n = sh.sequence, self.options, self.shooting.layout.nodes
        n_free, n_apex, n_aux = len(self.free), len(self.flights), 2 * lay.segments * lay.nodes
        w = ca.MX.sym("w", self.nz + n_free + n_apex + n_aux)
        z, a = w[:self.nz], w[self.nz:self.nz + n_free]
        apex, aux = w[self.nz + n_free:self.nz + n_free + n_apex], w[self.nz + n_free + n_apex:]
        p = self.p_of(a)
        h = z[lay.durations]
        shift = z[lay.shift][0]
        period = sh.period(p)
        starts = sh.section_time(p) + ca.vertcat(0, ca.cumsum(h))
        par = model.parameters
        qnames = system.quadrature_names
        picked = [qnames.index("supply_energy"), qnames.index("current_charge")]
        energy, charge = ca.sum1(aux[0::2]), ca.sum1(aux[1::2])
        objective = energy / (weight(model, p) * shift)
        blocks: list[Constraint] = []

        def add(name, expr, lower, upper):
            size = expr.numel()
            blocks.append(Constraint(name, expr, np.broadcast_to(lower, size).astype(float).copy(),
                                     np.broadcast_to(upper, size).astype(float).copy()))

        # the shooting residual, inlined so that its integrator calls are shared (cse) with the ones below
        add("shooting residual", sh.residual.call([z, p], True, False)[0], 0.0, 0.0)
        nodes0 = sh.z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)
        taus0 = sh.node_times(sh.z0[lay.durations], self.p0)
        quadrature_rows = []
        for j, mode in enumerate(seq.modes):
            tau = [starts[j] + i * h[j] / n for i in range(n)]
            firing = seq.transitions[j].guard_index if j < len(seq.transitions) else None
            for gi, guard in enumerate(system.modes[mode].guards):
                if n < 2:
                    break
                sign = -guard.direction if guard.direction else 1.0
                scale = max(1e-6, max(abs(float(guard.function(taus0[j, i], nodes0[j, i], self.p0)))
                                      for i in range(1, n)))
                expr = ca.vertcat(*[sign * guard.function(tau[i], z[lay.node(j, i)], p) / scale for i in range(1, n)])
                what = "firing guard" if gi == firing else "guard"
                add(f"{what} {guard.kind} stays armed in segment {j} ({mode})", expr, 0.0, np.inf)
            hip = [model.hip(tau[i], z[lay.node(j, i)], p) for i in range(n)]
            add(f"motor speed limit in segment {j}",
                ca.vertcat(*[v[1] for v in hip]) * par.gear_ratio / par.max_motor_speed, -1.0, 1.0)
            add(f"hip deflection limit in segment {j}",
                (ca.vertcat(*[v[0] for v in hip]) - par.spring_rest_angle) / par.max_hip_deflection, -1.0, 1.0)
            step = sh.flows.step(mode)
            for i in range(n):
                qf = step(x0=z[lay.node(j, i)], p=ca.vertcat(p, tau[i], h[j] / n))["qf"]
                k = 2 * (j * n + i)
                quadrature_rows.append(aux[k:k + 2] - qf[picked])
        add("node quadratures (supply energy, current charge)", ca.vertcat(*quadrature_rows), 0.0, 0.0)
        self._add_outcomes(add, z, p, starts, h)
        add("cycle-mean current limit", charge / period / par.max_continuous_current, -np.inf, 1.0)
        add("positive speed", shift - opts.min_speed * period, 0.0, np.inf)
        for k, j in enumerate(self.flights):
            x_apex = sh.flows.step("flight")(x0=z[lay.node(j, 0)], p=ca.vertcat(p, starts[j], apex[k]))["xf"]
            gap = model.contact_kinematics(starts[j] + apex[k], x_apex, p)[0]
            add(f"apex of flight segment {j} (vertical foot velocity 0)", x_apex[5], 0.0, 0.0)
            add(f"hop height (apex clearance, flight segment {j})", (gap - opts.min_hop_height) / self.hop_scale,
                0.0, np.inf)
            add(f"apex inside flight segment {j}", h[j] - apex[k], 0.0, np.inf)
        if opts.max_spectral_radius is not None:
            self.stability = StabilityMargin(sh, self.p0, self.free_index, slice(self.nz, self.nz + n_free), w.numel())
            add("stability margin (spectral radius of the monodromy)", self.stability.function(w), -np.inf,
                opts.max_spectral_radius)
        self.blocks = blocks
        self.w = w
        self.objective = objective
        self.g = ca.cse(ca.vertcat(*[b.expr for b in blocks]))
        self.lbg = np.concatenate([b.lower for b in blocks])
        self.ubg = np.concatenate([b.upper for b in blocks])
        self.functions = ca.Function("min_tcot", [w], [objective, self.g, period, shift],
                                     ["w"], ["tcot", "g", "period", "shift"])
        self.w0, self.lbw, self.ubw = self._start_and_bounds(picked)

    def _add_outcomes(self, add, z, p, starts, h) -> None:
        """Admissibility of the taken outcome, inadmissibility of the earlier ones, at every event with cases."""
        sh, lay, system = self.shooting, self.shooting.layout, self.system
        seq, n = sh.sequence, lay.nodes
        for j, transition in enumerate(seq.transitions):
            guard = system.modes[seq.modes[j]].guards[transition.guard_index]
            taken = seq.outcome_index(system, j)
            cases = [(i, o) for i, o in enumerate(guard.outcomes[:taken + 1]) if o.admissible is not None]
            if not cases:
                continue
            step = sh.flows.step(seq.modes[j])
            tau = starts[j] + (n - 1) * h[j] / n
            x_end = step(x0=z[lay.node(j, n - 1)], p=ca.vertcat(p, tau, h[j] / n))["xf"]
            x_end0 = np.asarray(step(x0=sh.z0[lay.node(j, n - 1)], p=np.concatenate(
                [self.p0, [float(sh.node_times(sh.z0[lay.durations], self.p0)[j, n - 1]),
                           sh.z0[lay.durations][j] / n]]))["xf"]).ravel()
            t_event0 = float(sh.section_time(self.p0) + np.sum(sh.z0[lay.durations][:j + 1]))
            for index, outcome in cases:
                values0 = np.asarray(outcome.admissible(t_event0, x_end0, self.p0)).ravel()
                scale = max(1e-6, float(np.max(np.abs(values0))))
                expr = outcome.admissible(starts[j + 1], x_end, p) / scale
                label = outcome.label or outcome.target
                if index == taken:
                    add(f"outcome {label} admissible at event {j} ({transition.kind})", expr, 0.0, np.inf)
                else:
                    k = int(np.argmin(values0))
                    add(f"outcome {label} inadmissible at event {j} ({transition.kind})", expr[k], -np.inf, 0.0)

    def _start_and_bounds(self, picked: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sh, lay = self.shooting, self.shooting.layout
        z0 = sh.z0
        a0 = self.p0[self.free_index]
        apex0 = [self._apex_guess(j) for j in self.flights]
        nodes0 = z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)
        taus0, h0 = sh.node_times(z0[lay.durations], self.p0), z0[lay.durations] / lay.nodes
        aux0 = [np.asarray(sh.flows.step(mode)(x0=nodes0[j, i], p=np.concatenate(
            [self.p0, [taus0[j, i], h0[j]]]))["qf"]).ravel()[picked]
            for j, mode in enumerate(sh.sequence.modes) for i in range(lay.nodes)]
        w0 = np.concatenate([z0, a0, apex0, np.concatenate(aux0)])
        lbw, ubw = np.full(w0.size, -np.inf), np.full(w0.size, np.inf)
        lbw[lay.durations] = 0.0
        defaults = self._default_bounds()
        for k, name in enumerate(self.free):
            low, high = defaults.get(name, (-np.inf, np.inf))
            lbw[self.nz + k], ubw[self.nz + k] = low, high
        lbw[self.nz + len(self.free):self.nz + len(self.free) + len(self.flights)] = 0.0
        return w0, lbw, ubw

    def _default_bounds(self) -> dict[str, tuple[float, float]]:
        payload = float(self.p0[self.model.parameter_names.index("payload_mass")])
        f_nat = eq17_frequency(self.model.parameters, payload)
        half = self.options.frequency_half_width
        bounds = {"amplitude": (0.0, np.inf), "frequency": (max(0.05, f_nat - half), f_nat + half)}
        bounds.update({name: (low, high) for name, low, high in self.options.bounds})
        return bounds

    def _apex_guess(self, j: int) -> float:
        """Time after the flight segment's start [s] of its highest node on the guess."""
        sh, lay = self.shooting, self.shooting.layout
        nodes = sh.z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)[j]
        h = sh.z0[lay.durations][j]
        sampler = sh.flows.sampler("flight", 50)
        tau = float(sh.node_times(sh.z0[lay.durations], self.p0)[j, 0])
        x = np.asarray(sampler(x0=nodes[0], p=np.concatenate([self.p0, [tau, h]]))["xf"])
        return float(h * (1 + int(np.argmax(x[1]))) / 50)

    # -- solving

    def ipopt_options(self) -> dict:
        opts = self.options
        return {"ipopt.tol": opts.tolerance, "ipopt.constr_viol_tol": opts.constraint_tolerance,
                "ipopt.max_iter": opts.max_iterations, "ipopt.hessian_approximation": opts.hessian,
                "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "error_on_fail": False,
                "ipopt.mu_strategy": "adaptive", "ipopt.acceptable_tol": opts.acceptable_tolerance,
                "ipopt.acceptable_constr_viol_tol": opts.constraint_tolerance * 10, "ipopt.acceptable_iter": 3}

    def solve(self, warm: MinTcotResult | None = None, x0: np.ndarray | None = None) -> dict:
        """Run IPOPT from the guess (or ``x0``), or warm from an earlier optimum of the same layout.

        A warm start takes the earlier optimum's point and multipliers.
        Returns the raw solution, multipliers and IPOPT's statistics.
        """
        ipopt_opts = self.ipopt_options()
        start = {"x0": self.w0 if x0 is None else x0}
        if warm is not None and warm.w is not None and warm.w.size == self.w0.size \
                and warm.lam_g.size == self.lbg.size:
            ipopt_opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                               "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-6})
            start = {"x0": warm.w, "lam_g0": warm.lam_g, "lam_x0": warm.lam_x}
        return _run_ipopt({"x": self.w, "f": self.objective, "g": self.g}, ipopt_opts, start, self.lbw, self.ubw,
                          self.lbg, self.ubg)

    def design_violation(self, w: np.ndarray) -> float:
        """Largest relative violation of the design inequalities (limits, hop height, speed) at w (≤ 0: none)."""
        return max(self.block_violations(w).values())

    def least_violation(self, x0: np.ndarray) -> dict:
        """Phase 1: min Σ_b σ_b, σ_b ≥ 0, s.t. the orbit and sequence constraints, each design block relaxed by σ_b.

        An L1 elastic problem: the σ_b are relative (the limits are
        normalised to ±1, the hop row by ``hop_scale``, the speed row in m);
        Σσ* > 0 at a solution is a local certificate that the design
        constraints cannot all hold on this mode sequence. Returns the raw
        IPOPT result with ``sigma`` (the largest σ_b) and ``violations``
        {block name: σ_b}.
        """
        design = [b for b in self.blocks if b.name.startswith(DESIGN_BLOCKS)]
        sigma = ca.MX.sym("sigma", len(design))
        rows, lower, upper, k = [], [], [], 0
        for block in self.blocks:
            if block.name.startswith(DESIGN_BLOCKS):
                if np.isfinite(block.lower).any():
                    rows.append(block.expr + sigma[k])
                    lower.append(block.lower), upper.append(np.full(block.lower.size, np.inf))
                if np.isfinite(block.upper).any():
                    rows.append(block.expr - sigma[k])
                    lower.append(np.full(block.upper.size, -np.inf)), upper.append(block.upper)
                k += 1
            else:
                rows.append(block.expr)
                lower.append(block.lower), upper.append(block.upper)
        x = ca.vertcat(self.w, sigma)
        g = ca.cse(ca.vertcat(*rows))
        excess = self.block_violations(x0)
        start = {"x0": np.concatenate([x0, [excess[b.name] + 1e-3 for b in design]])}
        raw = _run_ipopt({"x": x, "f": ca.sum1(sigma), "g": g}, self.ipopt_options(), start,
                         np.concatenate([self.lbw, np.zeros(len(design))]),
                         np.concatenate([self.ubw, np.full(len(design), np.inf)]),
                         np.concatenate(lower), np.concatenate(upper))
        values = raw["w"][self.w.numel():]
        raw["violations"] = {b.name: float(v) for b, v in zip(design, values)}
        raw["sigma"], raw["w"] = float(np.max(values)), raw["w"][:self.w.numel()]
        return raw

    def block_violations(self, w: np.ndarray) -> dict[str, float]:
        """Largest relative violation per design block at w (≤ 0: satisfied)."""
        g = np.asarray(self.functions(w)[1]).ravel()
        found, offset = {}, 0
        for block in self.blocks:
            size = block.lower.size
            if block.name.startswith(DESIGN_BLOCKS):
                values = g[offset:offset + size]
                found[block.name] = float(np.max(np.maximum(block.lower - values, values - block.upper)))
            offset += size
        return found

    def unscaled_measures(self, raw: dict) -> dict:
        """Constraint violation (max over bounds of g and w) and ‖∇f + Jᵀλ_g + λ_x‖_∞ at the solution.

        Evaluated with the very Functions IPOPT used (``nlp_jac_g``, ``nlp_grad_f``).
        """
        w, lam_g, lam_x = raw["w"], raw["lam_g"], raw["lam_x"]
        g, jac = (np.asarray(v) for v in raw["jacobian"](w, []))
        g = g.ravel()
        violation = max(float(np.max(np.maximum(self.lbg - g, 0.0), initial=0.0)),
                        float(np.max(np.maximum(g - self.ubg, 0.0), initial=0.0)),
                        float(np.max(np.maximum(self.lbw - w, 0.0), initial=0.0)),
                        float(np.max(np.maximum(w - self.ubw, 0.0), initial=0.0)))
        df = np.asarray(raw["gradient"](w, [])[1]).ravel()
        stationarity = df + jac.T @ lam_g + lam_x
        return {"constraint_violation": violation, "stationarity": float(np.max(np.abs(stationarity))),
                "max_shooting_residual": float(np.max(np.abs(g[:self.blocks[0].lower.size])))}

    def active_constraints(self, w: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                           tolerance: float = 1e-6) -> list[dict]:
        """Inequalities (and variable bounds of the actuation) with a non-zero multiplier at w."""
        g = np.asarray(self.functions(w)[1]).ravel()
        active, offset = [], 0
        scale = max(1.0, float(np.max(np.abs(lam_g)))) * tolerance
        for block in self.blocks:
            size = block.lower.size
            if not np.all(block.lower == block.upper):
                for k in range(size):
                    lam = lam_g[offset + k]
                    if abs(lam) > scale:
                        bound = block.upper[k] if lam > 0 else block.lower[k]
                        active.append({"name": block.name + (f" [{k}]" if size > 1 else ""),
                                       "value": float(g[offset + k]), "bound": float(bound),
                                       "multiplier": float(lam)})
            offset += size
        for k, name in enumerate(self.free):
            lam = lam_x[self.nz + k]
            if abs(lam) > scale:
                bound = self.ubw[self.nz + k] if lam > 0 else self.lbw[self.nz + k]
                active.append({"name": f"bound on {name}", "value": float(w[self.nz + k]), "bound": float(bound),
                               "multiplier": float(lam)})
        return active

    def block_multiplier(self, prefix: str, lam_g: np.ndarray) -> float:
        """Sum of the multipliers of the blocks whose name starts with ``prefix``."""
        offset, total = 0, 0.0
        for block in self.blocks:
            if block.name.startswith(prefix):
                total += float(np.sum(lam_g[offset:offset + block.lower.size]))
            offset += block.lower.size
        return total

    def optimum_guess(self, w: np.ndarray) -> tuple[OrbitGuess, np.ndarray]:
        """The optimum's orbit as a guess for the shooting solver, and the optimal parameter vector."""
        sh = self.shooting
        p = self.p0.copy()
        p[self.free_index] = w[self.nz:self.nz + len(self.free)]
        parts = sh.unpack(w[:self.nz])
        period = float(sh.period(p))
        seq = dataclasses.replace(sh.sequence, forcing_period=period / sh.sequence.periods)
        return OrbitGuess(seq, float(sh.section_time(p)), parts["nodes"][:, 0, :], parts["durations"]), p


def _infeasible(model: CargoModel, problem: MinTcotProblem, phase1: dict, options: MinTcotOptions,
                started: float) -> MinTcotResult:
    """The result of a phase 1 that proved the design constraints infeasible: the least violation and where."""
    w = phase1["w"]
    guess, p = problem.optimum_guess(w)
    worst = [f"{name} (relative violation {value:.3g})" for name, value in phase1["violations"].items()
             if value > INFEASIBLE_VIOLATION]
    message = (f"no orbit of this mode sequence meets the design constraints; phase 1 (IPOPT "
               f"{phase1['return_status']}, {phase1['iterations']} iterations) ends at a least relative violation of "
               f"{phase1['sigma']:.4g} in: " + ", ".join(worst or ["(none named)"]))
    ipopt = {key: phase1[key] for key in ("return_status", "iterations", "primal_infeasibility",
                                          "dual_infeasibility", "solve_time")}
    ipopt.update(hessian=options.hessian, unknowns=int(w.size), constraints=int(problem.lbg.size),
                 phase1={"sigma": phase1["sigma"], "violated": worst})
    actuation = {name: float(w[problem.nz + k]) for k, name in enumerate(problem.free)}
    result = MinTcotResult(float(p[model.parameter_names.index("payload_mass")]), "infeasible", message, math.nan,
                           actuation, p, ipopt, problem.shooting.sequence.describe(), w=w)
    result.wall_time = time.perf_counter() - started
    return result


def _run_ipopt(nlp: dict, options: dict, start: dict, lbx, ubx, lbg, ubg) -> dict:
    """One IPOPT solve: point, multipliers, IPOPT's status and its own final infeasibilities, the Functions it used."""
    solver = ca.nlpsol("min_tcot", "ipopt", nlp, options)
    started = time.perf_counter()
    sol = solver(**start, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    iterations = stats.get("iterations", {})
    return {"w": np.asarray(sol["x"]).ravel(), "lam_g": np.asarray(sol["lam_g"]).ravel(),
            "lam_x": np.asarray(sol["lam_x"]).ravel(), "f": float(sol["f"]),
            "return_status": stats["return_status"], "iterations": int(stats["iter_count"]),
            "primal_infeasibility": float(iterations["inf_pr"][-1]) if iterations.get("inf_pr") else math.nan,
            "dual_infeasibility": float(iterations["inf_du"][-1]) if iterations.get("inf_du") else math.nan,
            "solve_time": time.perf_counter() - started, "options": options,
            "jacobian": solver.get_function("nlp_jac_g"), "gradient": solver.get_function("nlp_grad_f")}


def _status(return_status: str) -> str:
    if return_status in SOLVED_STATUSES:
        return OPTIMAL
    if return_status in ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"):
        return "infeasible"
    return "not_converged"


def minimise_tcot(model: CargoModel, guess: OrbitGuess, p0: np.ndarray, options: MinTcotOptions | None = None,
                  warm: MinTcotResult | None = None) -> MinTcotResult:
    """The minimum-TCOT gait of ``guess``'s mode sequence, starting from ``guess`` at parameters p0 (see the module docs).

    The guess need not be an exact orbit (a settled simulation's cycle will
    do): IPOPT restores feasibility and optimises at once. ``warm``, an
    earlier optimum of the same sequence and layout (e.g. at a nearby bound),
    starts IPOPT at its point and multipliers.

    With a stability margin (unless ``warm`` was solved with it), the NLP is
    first solved without it (from ``warm`` if given); an optimum within the
    margin is the answer (the row would be inactive); for one outside it the
    NLP with the margin starts from ``guess`` again, not from that optimum
    (a free optimum can sit where an event grazes, e.g. the Fourier torque's
    touchdown at zero approach speed, where the saltation matrix and hence ρ
    are not differentiable and IPOPT did not converge from it).
    """
    options = options or MinTcotOptions()
    if options.max_spectral_radius is not None and not (warm is not None and warm.ipopt.get("margin_row")):
        free = minimise_tcot(model, guess, p0, dataclasses.replace(options, max_spectral_radius=None), warm)
        if not free.success or free.spectral_radius <= options.max_spectral_radius:
            if free.success:
                free.message += f"; within the stability margin {options.max_spectral_radius:g} unconstrained"
            return free
    started = time.perf_counter()
    problem = MinTcotProblem(model, guess, p0, options)
    built = time.perf_counter()
    phase1 = None
    if warm is None and problem.design_violation(problem.w0) > 0:
        phase1 = problem.least_violation(problem.w0)
        if _status(phase1["return_status"]) == OPTIMAL and phase1["sigma"] > INFEASIBLE_VIOLATION:
            return _infeasible(model, problem, phase1, options, started)
    raw = problem.solve(warm, None if phase1 is None else phase1["w"])
    solved = time.perf_counter()
    w, lam_g, lam_x = raw["w"], raw["lam_g"], raw["lam_x"]
    measures = problem.unscaled_measures(raw)
    ipopt = {key: raw[key] for key in ("return_status", "iterations", "primal_infeasibility", "dual_infeasibility",
                                       "solve_time")}
    ipopt.update(measures)
    ipopt["hessian"] = options.hessian
    ipopt["margin_row"] = options.max_spectral_radius is not None
    ipopt["unknowns"] = int(w.size)
    ipopt["constraints"] = int(problem.lbg.size)
    guess, p = problem.optimum_guess(w)
    actuation = {name: float(w[problem.nz + k]) for k, name in enumerate(problem.free)}
    payload = float(p[model.parameter_names.index("payload_mass")])
    status = _status(raw["return_status"])
    active = problem.active_constraints(w, lam_g, lam_x)
    boundary = any(a["name"].startswith(("guard", "firing guard", "outcome")) for a in active)
    multipliers = {"dtcot_dmin_hop_height": -problem.block_multiplier("hop height", lam_g) / problem.hop_scale,
                   "dtcot_dmax_current": -problem.block_multiplier("cycle-mean current", lam_g)
                   / model.parameters.max_continuous_current}
    result = MinTcotResult(payload, status, f"IPOPT: {raw['return_status']} after {raw['iterations']} iterations",
                           raw["f"], actuation, p, ipopt, problem.shooting.sequence.describe(), active, boundary,
                           multipliers, w=w, lam_g=lam_g, lam_x=lam_x)
    checked = time.perf_counter()
    if status == OPTIMAL:
        gait = gait_of(model, orbit_at(problem.shooting, w[:problem.nz], p, raw["return_status"], raw["iterations"]))
        how = "checked at the NLP's point"
        if not gait.success:  # not within the residual bound there, or inconsistent: Newton from it
            gait, how = solve_gait(model, guess, p, options.shooting_options(model)), "re-solved"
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
        result.ipopt["phase1"] = {"sigma": phase1["sigma"], "return_status": phase1["return_status"],
                                  "iterations": phase1["iterations"], "solve_time": phase1["solve_time"]}
    result.timings = {"build": built - started, "ipopt": raw["solve_time"], "measures": checked - solved,
                      "orbit_checks": time.perf_counter() - checked}
    result.wall_time = time.perf_counter() - started
    return result
