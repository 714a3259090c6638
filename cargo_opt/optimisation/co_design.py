"""Co-design: the hip spring and foot that make one robot cheapest over a set of payloads, in one NLP.

Unknowns
    the shared design parameters θ (default: ``spring_stiffness`` c [N m/rad]
    and ``foot_radius`` R [m]), as ratios θ/θ_paper so that they are of
    order one for IPOPT's L-BFGS, within bounds (default 0.5-2× the model's
    stiffness and 0.25-0.7 m), and per payload one periodic gait with its own
    mode sequence, actuation (A, f) and orbit: the blocks of
    :class:`~cargo_opt.optimisation.gait_nlp.GaitBlocks`, with θ as shared
    entries of each gait's parameter vector (so that the node flows
    integrate their sensitivities too: every derivative is exact, as in the
    one-payload NLP).

Objective
    the mean TCOT over the payloads, or the worst (``objective: max``)
    through an epigraph variable t with TCOT_k ≤ t for every payload k.

Constraints
    every per-payload constraint of the minimum-TCOT NLP (orbit, mode
    sequence, Table II limits, hop height, speed) and the stability margin
    ρ_k ≤ ρ_max of :mod:`cargo_opt.optimisation.stability_margin`, its
    row over (z_k, a_k, θ). Unlike
    :func:`~cargo_opt.optimisation.min_tcot.minimise_tcot`, the margin rows
    are in the NLP from its start: the baseline optima start it and satisfy
    them, whereas the co-design optimum without them lies far outside the
    margin (unstable gaits at a different design), a poor start.

Start and baseline
    the paper's design (the model's parameters): at every payload the
    minimum-TCOT gait of the same NLP settings (start search, NLP, margin),
    whose mean (or worst) TCOT is the *baseline objective*, and whose optima
    start the joint NLP (a design study starts it instead from its best
    grid design's optima: :func:`cargo_opt.optimisation.design_study.grid_co_design`).
    ``improvement`` = (baseline − objective) / baseline.

Solve
    IPOPT with a limited-memory Hessian from the start, its SR1 update first;
    a solve that does not converge is repeated from the same start with the
    next settings of :data:`JOINT_NLP_SETTINGS` (BFGS with two memories;
    every attempt is reported).

Proof
    every payload's gait at the co-designed design (and at the paper's) is
    re-solved as an orbit (Floquet multipliers) and run by the event-driven
    simulator from standstill (:func:`cargo_opt.optimisation.verification.verify_optimum`
    with the model at that design): verified means its long run (b);
    whether the paper's 50-cycle protocol (a) passes is ``protocol_passes``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.optimisation.design_options import MAX_SPECTRAL_RADIUS, PAYLOADS, Objective
from cargo_opt.optimisation.gait_nlp import GaitBlocks
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.min_tcot import BOUNDARY_KINDS, MinTcotOptions, checked_gait
from cargo_opt.optimisation.nlp_layout import NlpLayout, VariableKind, share_actuation, worst_of
from cargo_opt.optimisation.nlp_solve import (IPOPT_KEYS, OPTIMAL, SECOND_MEMORY, SR1_UPDATE, ipopt_options,
                                              solve_layout, status_of, unscaled_measures)
from cargo_opt.optimisation.optimum import PayloadOptimum
from cargo_opt.optimisation.options import ProtocolFilter
from cargo_opt.optimisation.scenarios import ScenarioOptions, robust_optimum, scenario_objective
from cargo_opt.optimisation.verification import ProvenGait, verify_optimum
from cargo_opt.robots.interface import RunningRobot

#: Relative slack of "no higher than" between two optima: they agree to about IPOPT's tolerance, not to the
#: last digit (a co-design that stays at its start design returns the start's objective to round-off).
OBJECTIVE_TOLERANCE = 1e-6


def no_higher(objective: float, reference: float) -> bool:
    """``objective`` ≤ ``reference`` to :data:`OBJECTIVE_TOLERANCE` (relative)."""
    return objective <= reference * (1 + OBJECTIVE_TOLERANCE)


#: IPOPT settings (over the NLP's own) tried in turn for the joint NLP, each from the same start, before the
#: co-design is reported as not converged (or infeasible). Its path from the start design is long (through
#: designs where the margin rows of several gaits bind) and crosses regions of negative curvature of the
#: Lagrangian, where the BFGS update is skipped and the path crawls: the SR1 update first, then BFGS with the
#: default and a second memory (a BFGS path is sensitive to round-off: one memory can stall where another
#: passes; docs/optimisation.md).
JOINT_NLP_SETTINGS = (SR1_UPDATE, {}, SECOND_MEMORY)


@dataclass(frozen=True)
class CoDesignOptions:
    """``payloads`` [kg]; ``objective`` ``"mean"`` or ``"max"`` (:class:`Objective`); ``bounds`` {design
    parameter: (low, high)} in SI units (its names are the design; default the robot's ``design_bounds()``); ``nlp``
    the per-payload NLP settings (hop height, tolerances, ``max_spectral_radius`` ρ_max, ...); ``scenarios``
    (:class:`~cargo_opt.optimisation.scenarios.ScenarioOptions`, None: none) conditions other than the payload at
    which every payload's one torque must also hold (a robust gait per payload)."""

    payloads: tuple[float, ...] = PAYLOADS
    objective: str = Objective.MEAN.value
    bounds: dict | None = None
    nlp: MinTcotOptions = MinTcotOptions(max_spectral_radius=MAX_SPECTRAL_RADIUS)
    scenarios: ScenarioOptions | None = None

    def __post_init__(self):
        Objective(self.objective)
        if self.scenarios is not None and any(name == "payload_mass" for name, _ in self.scenarios.values):
            raise ValueError("co-design scenarios vary conditions other than the payload (the payloads are the "
                             "co-design's own)")
        if not self.payloads or len(set(self.payloads)) != len(self.payloads):
            raise ValueError(f"co-design needs distinct payloads, not {self.payloads}")
        for name, (low, high) in (self.bounds or {}).items():
            if not 0 < low <= high:
                raise ValueError(f"design bounds of {name} must satisfy 0 < low <= high, not ({low}, {high})")


@dataclass
class CoDesignGait(ProvenGait):
    """One payload's optimal gait at a design (the co-designed one, or the paper's) and its proof by simulation."""

    payload: float
    tcot: float
    actuation: dict
    p: np.ndarray
    gait: object
    verification: object = None
    conditions: dict = field(default_factory=dict)
    scenarios: list = field(default_factory=list)

    @classmethod
    def of(cls, optimum, verification=None) -> CoDesignGait:
        """The gait of a one-payload optimum (a :class:`~cargo_opt.optimisation.min_tcot.MinTcotResult`)."""
        return cls(optimum.payload_mass, optimum.tcot, optimum.actuation, optimum.p, optimum.gait, verification)

    @classmethod
    def of_robust(cls, robust) -> CoDesignGait:
        """The nominal gait of a robust optimum (:class:`~cargo_opt.optimisation.scenarios.RobustResult`) with its
        scenarios' gaits."""
        gaits = [cls(robust.payload_mass, s.tcot, robust.actuation, s.p, s.gait, s.verification, s.conditions)
                 for s in robust.scenarios]
        gaits[0].scenarios = gaits[1:]
        return gaits[0]

    def each(self) -> list[CoDesignGait]:
        """This gait and its scenarios' gaits."""
        return [self, *self.scenarios]

    @property
    def verified(self) -> bool:
        """Verified by simulation, and so is every scenario's gait."""
        return all(g.verification is not None and g.verification.verified for g in self.each())

    def as_dict(self) -> dict:
        scenarios = {"conditions": self.conditions, "scenarios": [g.as_dict() for g in self.scenarios]} \
            if self.conditions else {}
        return {**scenarios, "payload": self.payload, "tcot": self.tcot, "amplitude": self.actuation.get("amplitude"),
                "frequency": self.actuation.get("frequency"), "actuation": self.actuation,
                "spectral_radius": self.spectral_radius, "verified": self.verified, **self.proof_fields()}


@dataclass
class CoDesignResult:
    """The co-design's answer (see the module docs); ``as_dict`` has the documented JSON keys."""

    status: str
    message: str
    objective_kind: str
    design: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    objective: float = math.nan
    baseline_objective: float = math.nan
    gaits: list = field(default_factory=list)
    baseline_gaits: list = field(default_factory=list)
    active: list = field(default_factory=list)
    ipopt: dict = field(default_factory=dict)
    max_spectral_radius: float | None = None
    timings: dict = field(default_factory=dict)

    @property
    def improvement(self) -> float:
        return (self.baseline_objective - self.objective) / self.baseline_objective

    @property
    def verified(self) -> bool:
        return self.status == OPTIMAL and all(g.verified for g in self.gaits)

    def as_dict(self) -> dict:
        return {"status": self.status, "message": self.message, "objective_kind": self.objective_kind,
                "design": self.design, "design_bounds": self.bounds, "objective": self.objective,
                "baseline_objective": self.baseline_objective,
                "improvement": self.improvement if self.status == OPTIMAL else None,
                "verified": self.verified, "max_spectral_radius": self.max_spectral_radius,
                "payloads": [g.as_dict() for g in self.gaits],
                "baseline_payloads": [g.as_dict() for g in self.baseline_gaits], "active_constraints": self.active,
                "ipopt": self.ipopt, "timings": self.timings}


class CoDesignProblem:
    """The joint NLP: the design ratios, one :class:`GaitBlocks` per payload (and scenario), the mean or worst TCOT.

    ``groups`` (default: each start its own) lists, per payload, the indices
    of its starts: the nominal gait first, then its scenarios' gaits, which
    share the nominal gait's actuation; each payload's term of the objective
    is its nominal TCOT or, with ``per_payload="worst"``, the worst of
    its group (:func:`~cargo_opt.optimisation.scenarios.scenario_objective`).
    """

    def __init__(self, model, starts: list[tuple[OrbitGuess, np.ndarray]], design0: dict[str, float],
                 bounds: dict[str, tuple[float, float]], objective: str, options: MinTcotOptions,
                 groups: list[list[int]] | None = None, per_payload: str = "nominal"):
        self.model, self.options, self.objective_kind = model, options, Objective(objective)
        names = model.parameter_names
        self.names = tuple(bounds)
        values = model.parameter_values()
        self.reference = np.array([values[n] for n in self.names], float)
        self.layout = layout = NlpLayout()
        ratios = layout.add_variable(VariableKind.DESIGN, [design0[n] / r for n, r in zip(self.names, self.reference)],
                                     [bounds[n][0] / r for n, r in zip(self.names, self.reference)],
                                     [bounds[n][1] / r for n, r in zip(self.names, self.reference)],
                                     entries=tuple(f"{n} / {r:g}" for n, r in zip(self.names, self.reference)))
        shared = {n: ratios[i] * r for i, (n, r) in enumerate(zip(self.names, self.reference))}
        self.groups = groups or [[k] for k in range(len(starts))]
        self.gaits = []
        for k, (guess, p) in enumerate(starts):
            p = np.array(p, float)
            for n in self.names:
                p[names.index(n)] = design0[n]
            self.gaits.append(GaitBlocks(layout, model, guess, p, options, _gait_label(model, p, k, self.groups),
                                         shared))
        self.tcots = ca.vertcat(*[g.tcot for g in self.gaits])
        terms = []
        for group in self.groups:
            members = [self.gaits[k] for k in group]
            share_actuation(layout, members)
            terms.append((scenario_objective(layout, members, per_payload), members[0].gait))
        if self.objective_kind is Objective.MEAN:
            self.objective = ca.sum1(ca.vertcat(*[expr for expr, _ in terms])) / len(terms)
        else:
            self.objective = worst_of(layout, terms)
        self.g = layout.g()
        self._values = ca.Function("co_design_values", [layout.w], [self.tcots, self.g])

    def tcots_at(self, w: np.ndarray) -> np.ndarray:
        """Every gait's TCOT at w."""
        return np.asarray(self._values(w)[0]).ravel()

    def g_at(self, w: np.ndarray) -> np.ndarray:
        """The constraint rows at w."""
        return np.asarray(self._values(w)[1]).ravel()

    def design_at(self, w: np.ndarray) -> dict[str, float]:
        """The design {name: value} [SI] at w."""
        ratios = self.layout.of(w, VariableKind.DESIGN)
        return {n: float(v * r) for n, v, r in zip(self.names, ratios, self.reference)}

    def solve(self, settings: dict | None = None) -> dict:
        """IPOPT from the layout's guess (every gait's start at the start design), ``settings`` over the defaults."""
        return solve_layout(self.layout, self.objective, self.g, {**ipopt_options(self.options), **(settings or {})},
                            {"x0": self.layout.w0})

    def solve_with_retries(self) -> tuple[dict, list[dict]]:
        """IPOPT with each of :data:`JOINT_NLP_SETTINGS` in turn from the same guess until one ends neither
        ``not_converged`` nor ``infeasible`` (the start is feasible, the baselines' optima: IPOPT's verdict of
        infeasibility from it says where its path went, not that no design exists); the last solve and every
        attempt {settings, return_status, iterations}."""
        attempts = []
        for settings in JOINT_NLP_SETTINGS:
            raw = self.solve(settings)
            attempts.append({"settings": settings, "return_status": raw["return_status"],
                             "iterations": raw["iterations"]})
            if status_of(raw["return_status"]) not in ("not_converged", "infeasible"):
                break
        return raw, attempts


def _gait_label(model, p: np.ndarray, k: int, groups: list[list[int]]) -> str:
    """A gait's tag: its payload, and for a scenario gait its place in its payload's group."""
    payload = float(p[model.parameter_names.index("payload_mass")])
    place = next(group.index(k) for group in groups if k in group)
    return f"{payload:g} kg" + (f", scenario {place}" if place else "")


def _baselines(model, payloads, options: MinTcotOptions, protocol: Any,
               scenarios: ScenarioOptions | None = None) -> list:
    """The minimum-TCOT optimum at every payload at the model's (the paper's) design, or why there is none.

    The gait finder's, under the co-design's own constraints (the hop bound
    as asked: nothing refined for the paper's filter), each already verified;
    with ``scenarios``, each payload's robust optimum
    (:class:`~cargo_opt.optimisation.scenarios.RobustResult`).
    """
    same = dataclasses.replace(options, protocol_filter=ProtocolFilter.REPORT.value)
    found = []
    for payload in payloads:
        if scenarios is None:
            optimum = find_optimum(model, payload, same, protocol)
            found.append(optimum if optimum.optimal else f"{payload:g} kg: {optimum.status}: {optimum.message}")
        else:
            robust = robust_optimum(model, payload, scenarios, same, protocol)
            found.append(robust if robust.status == OPTIMAL else f"{payload:g} kg: {robust.status}: {robust.message}")
    return found


def _baseline_gait(baseline) -> CoDesignGait:
    """A baseline's gait at the paper's design (a robust one with its scenarios' gaits)."""
    if isinstance(baseline, PayloadOptimum):
        return CoDesignGait.of(baseline.result, baseline.verification)
    return CoDesignGait.of_robust(baseline)


def _gaits(model, problem: CoDesignProblem, raw: dict, options: MinTcotOptions, conditions: list[dict]):
    """Every payload's gait at the NLP's point (its scenarios' gaits nested in it), re-solved as a consistent orbit
    (None if one is not); ``conditions`` each start's scenario conditions ({} without scenarios)."""
    w = raw["w"]
    design = problem.design_at(w)
    payload = model.parameter_names.index("payload_mass")
    found = []
    for blocks, tcot, where in zip(problem.gaits, problem.tcots_at(w), conditions):
        p = blocks.parameters_at(w, design)
        gait, _ = checked_gait(model, blocks, w, p, raw, options)
        if not gait.success:
            return None
        found.append(CoDesignGait(float(p[payload]), float(tcot), blocks.actuation_at(w), p, gait, None, where))
    nested = []
    for group in problem.groups:
        nominal = found[group[0]]
        nominal.scenarios = [found[k] for k in group[1:]]
        nested.append(nominal)
    return nested


def _verify(model, gaits: list, protocol: Any) -> None:
    """Each gait's proof by simulation with ``model`` (at the gaits' design), its scenarios' gaits too."""
    for g in (each for gait in gaits for each in gait.each()):
        g.verification = verify_optimum(model, g.p, g.gait.orbit, g.tcot, protocol,
                                        spectral_radius=g.spectral_radius)


def _payload_objective(gait: CoDesignGait, options: CoDesignOptions) -> float:
    """One payload's term of the objective: its TCOT, or with worst-case scenarios the worst of its gaits'."""
    if options.scenarios is not None and options.scenarios.objective == "worst":
        return max(g.tcot for g in gait.each())
    return gait.tcot


def _where(gait: CoDesignGait) -> str:
    return "".join(f", {name} {value:g}" for name, value in gait.conditions.items())


def co_design(model: RunningRobot, options: CoDesignOptions | None = None, protocol: Any = None,
              start: tuple[dict[str, float], list[tuple[OrbitGuess, np.ndarray]]] | None = None) -> CoDesignResult:
    """The co-designed robot over ``options.payloads`` (see the module docs).

    ``start``: the design {name: value} [SI] within the bounds and, per
    payload in the order of ``options.payloads``, the optimal orbit and
    parameter vector at that design the joint NLP starts from (a design
    study's best grid design, so that the co-design can only improve on
    it); default the paper's design and its optima (the baselines). With
    ``options.scenarios`` every payload's gaits follow its nominal one in
    the start's list, in the order of the scenario points.
    """
    options = options or CoDesignOptions()
    protocol = protocol or model.run_settings()
    started = time.perf_counter()
    bounds = dict(model.design_bounds())
    bounds.update(options.bounds or {})
    nlp, margin = options.nlp, options.nlp.max_spectral_radius
    result = CoDesignResult("not_converged", "", options.objective, bounds=bounds, max_spectral_radius=margin)
    baselines = _baselines(model, options.payloads, nlp, protocol, options.scenarios)
    result.timings["baseline"] = time.perf_counter() - started
    failed = [b for b in baselines if isinstance(b, str)]
    if failed:
        result.status, result.message = "no_baseline", "no optimum at the paper's design: " + "; ".join(failed)
        return result
    reduce = np.mean if Objective(options.objective) is Objective.MEAN else np.max
    baseline_gaits = [_baseline_gait(b) for b in baselines]
    result.baseline_objective = float(reduce([_payload_objective(g, options) for g in baseline_gaits]))
    values = model.parameter_values()
    each = [g for gait in baseline_gaits for g in gait.each()]
    design, starts = start or ({n: float(values[n]) for n in bounds}, [(g.gait.orbit.as_guess(), g.p) for g in each])
    if len(starts) != len(each):
        raise ValueError(f"the co-design's start has {len(starts)} gaits, the baselines {len(each)}")
    groups, k = [], 0
    for gait in baseline_gaits:
        groups.append(list(range(k, k + len(gait.each()))))
        k += len(gait.each())
    scenario_kind = options.scenarios.objective if options.scenarios is not None else "nominal"
    problem = CoDesignProblem(model, starts, design, bounds, options.objective, nlp, groups, scenario_kind)
    raw, attempts = problem.solve_with_retries()
    conditions = [g.conditions for g in each]
    gaits = _gaits(model, problem, raw, nlp, conditions) if status_of(raw["return_status"]) == OPTIMAL else None
    solved = time.perf_counter()
    result.timings["nlp"] = solved - started - result.timings["baseline"]
    w = raw["w"]
    result.ipopt = {key: raw[key] for key in IPOPT_KEYS}
    result.ipopt.update(unscaled_measures(problem.layout, raw))
    result.ipopt.update(unknowns=problem.layout.nw, constraints=problem.layout.ng, attempts=attempts)
    result.status = status_of(raw["return_status"])
    result.design, result.objective = problem.design_at(w), float(raw["f"])
    result.active = problem.layout.active(w, problem.g_at(w), raw["lam_g"], raw["lam_x"])
    result.message = f"IPOPT: {raw['return_status']} after {raw['iterations']} iterations"
    if len(attempts) > 1:
        result.message += (f" (attempt {len(attempts)}; before: " + "; ".join(
            f"{a['return_status']} after {a['iterations']} iterations" for a in attempts[:-1]) + ")")
    if result.status == OPTIMAL and gaits is None:
        result.status = "inconsistent_orbit"
        result.message += "; a gait at the co-designed point does not re-solve as a consistent orbit"
    if result.status != OPTIMAL:
        return result
    result.gaits = gaits
    if any(a["kind"] in BOUNDARY_KINDS for a in result.active):
        result.message += "; an optimum lies on a boundary of its mode sequence"
    _verify(model.with_parameters(**result.design), gaits, protocol)
    result.baseline_gaits = baseline_gaits
    result.timings["verification"] = time.perf_counter() - solved
    unverified = [f"{g.payload:g} kg{_where(g)} ({'; '.join(g.verification.reasons)})"
                  for gait in gaits for g in gait.each() if not g.verification.verified]
    result.message += ("; every gait verified by simulation from standstill" if not unverified
                       else "; NOT verified: " + ", ".join(unverified))
    return result
