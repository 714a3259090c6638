"""Robust minimum-TCOT gaits: one actuation shared by the periodic orbits at several conditions, in one NLP.

An open-loop robot cannot retune its torque to the floor or the load: the
minimum-TCOT gait at its nominal conditions sits on the hop bound, and a
little less friction or a little more payload breaks it. A *robust* gait is
one actuation (A, f) whose periodic orbit exists, meets every constraint of
the minimum-TCOT NLP and keeps the stability margin at every condition of a
set of **scenarios** (e.g. friction 0.25, 0.28, 0.31 × payload 95, 100,
105 kg: the product of the lists).

Unknowns
    per scenario k one gait's blocks (:class:`~cargo_opt.optimisation.gait_nlp.GaitBlocks`:
    its orbit, its own copy a_k of the actuation, apex offsets, node
    quadratures) at the scenario's parameter vector; gait 0 is the nominal
    conditions (the model's parameters at the asked payload), whether or not
    the scenario lists contain them.

Constraints
    every gait's own (orbit, mode sequence, named limits, hop height ≥
    ``min_hop_height`` + ``hop_margin``, speed, stability margin), and
    a_k = a_0 for every k (the rows of ``SHARED_ACTUATION``).

Objective
    the nominal gait's TCOT (``objective: nominal``), or the worst over the
    scenarios through an epigraph variable (``objective: worst``).

Solve
    IPOPT from the start. With a stability margin, as in the one-gait NLP
    (:func:`~cargo_opt.optimisation.min_tcot.minimise_tcot`), first without
    the margin rows (an answer within the margin at every scenario is the
    answer: the rows would be inactive), and only where one lies outside it
    with them, from the same start.

Start
    the nominal minimum-TCOT optimum (the gait finder's), its orbit
    re-solved by Newton at every scenario's parameters with the nominal
    actuation: a start that meets the orbit and sharing rows, so IPOPT has
    only the design rows to restore.

Proof
    every scenario's gait at the robust actuation re-solved as an orbit
    (Floquet multipliers) and run by the simulator from standstill at that
    scenario's parameters (:func:`~cargo_opt.optimisation.verification.verify_optimum`);
    the robust gait is verified when every scenario's is. The *price of
    robustness* is the nominal TCOT of the robust gait over the nominal
    optimum's, minus one.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from cargo_opt.analysis.gait import solve_gait
from cargo_opt.optimisation.design_path import PathEnd
from cargo_opt.optimisation.gait_finder import PAYLOAD, Carried, Effort, FinderOptions, design_of, find_optimum
from cargo_opt.optimisation.gait_nlp import GaitBlocks
from cargo_opt.optimisation.min_tcot import BOUNDARY_KINDS, MinTcotOptions, checked_gait
from cargo_opt.optimisation.nlp_layout import NlpLayout, share_actuation, worst_of
from cargo_opt.optimisation.nlp_solve import IPOPT_KEYS, OPTIMAL, ipopt_options, solve_layout, status_of, \
    unscaled_measures
from cargo_opt.optimisation.optimum import MARGIN_TOLERANCE, PayloadOptimum
from cargo_opt.optimisation.options import ProtocolFilter, ScenarioObjective
from cargo_opt.optimisation.verification import ProvenGait, verify_optimum
from cargo_opt.robots.interface import RunningRobot


@dataclass(frozen=True)
class ScenarioOptions:
    """``values`` ((parameter name, (value, ...)), ...) whose product is the scenarios (SI units);
    ``objective`` ``"nominal"`` or ``"worst"`` (:class:`ScenarioObjective`); ``hop_margin`` [m] added to the
    NLP's hop bound at every scenario (the success condition stays at ``min_hop_height``)."""

    values: tuple[tuple[str, tuple[float, ...]], ...]
    objective: str = ScenarioObjective.NOMINAL.value
    hop_margin: float = 0.0

    def __post_init__(self):
        ScenarioObjective(self.objective)
        if not self.values:
            raise ValueError("scenarios need at least one parameter with its values")
        for name, values in self.values:
            if not values:
                raise ValueError(f"scenario parameter {name} has no values")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"scenario values of {name} must be finite numbers, not {list(values)}")
        names = [name for name, _ in self.values]
        if len(set(names)) != len(names):
            raise ValueError(f"a scenario parameter is named twice: {names}")
        if not (math.isfinite(self.hop_margin) and self.hop_margin >= 0):
            raise ValueError(f"hop_margin must be a finite number >= 0 [m], not {self.hop_margin}")

    def check(self, model: RunningRobot) -> None:
        """ValueError for a name that is no model parameter, or one the optimiser varies (the actuation)."""
        names, actuated = model.parameter_names, model.actuator.parameters
        for name, _ in self.values:
            if name not in names:
                raise ValueError(f"scenario parameter {name!r} is not a parameter of the model's p "
                                 f"({', '.join(n for n in names if n not in actuated)})")
            if name in actuated:
                raise ValueError(f"scenario parameter {name!r} is the actuation, which the scenarios share")

    def points(self, nominal: dict[str, float]) -> list[dict[str, float]]:
        """The nominal conditions (``nominal``: the scenario parameters' nominal values) first, then every
        other point of the product of the lists, in the lists' order."""
        names = [name for name, _ in self.values]
        found = [dict(nominal)]
        for combination in itertools.product(*(values for _, values in self.values)):
            point = dict(zip(names, map(float, combination)))
            if not any(_same_point(point, seen) for seen in found):
                found.append(point)
        return found


def _same_point(a: dict[str, float], b: dict[str, float]) -> bool:
    return all(math.isclose(a[name], b[name], rel_tol=1e-12, abs_tol=1e-12) for name in a)


@dataclass
class ScenarioGait(ProvenGait):
    """One scenario's gait at the robust actuation, with its proof by simulation."""

    conditions: dict
    tcot: float
    p: np.ndarray
    gait: Any
    verification: Any = None

    @property
    def verified(self) -> bool:
        return self.verification is not None and self.verification.verified

    def as_dict(self) -> dict:
        return {"conditions": self.conditions, "tcot": self.tcot, "spectral_radius": self.spectral_radius,
                "verified": self.verified, **self.proof_fields()}


@dataclass
class RobustResult:
    """The robust gait (see the module docs); ``as_dict`` has the documented JSON keys (SI units)."""

    payload_mass: float
    status: str
    message: str
    objective_kind: str
    hop_margin: float = 0.0
    actuation: dict = field(default_factory=dict)
    objective: float = math.nan
    nominal_tcot: float = math.nan
    nominal: PayloadOptimum | None = None
    scenarios: list = field(default_factory=list)
    active: list = field(default_factory=list)
    ipopt: dict = field(default_factory=dict)
    max_spectral_radius: float | None = None
    timings: dict = field(default_factory=dict)

    @property
    def tcot(self) -> float:
        """The nominal gait's TCOT at the robust actuation."""
        return self.scenarios[0].tcot if self.scenarios else math.nan

    @property
    def price_of_robustness(self) -> float:
        """The robust gait's nominal TCOT over the nominal optimum's, minus one."""
        return self.tcot / self.nominal_tcot - 1.0

    @property
    def verified(self) -> bool:
        return self.status == OPTIMAL and bool(self.scenarios) and all(s.verified for s in self.scenarios)

    def as_dict(self) -> dict:
        optimal = self.status == OPTIMAL
        return {"payload_mass": self.payload_mass, "status": self.status, "message": self.message,
                "objective_kind": self.objective_kind, "hop_margin": self.hop_margin,
                "amplitude": self.actuation.get("amplitude"), "frequency": self.actuation.get("frequency"),
                "actuation": self.actuation, "tcot": self.tcot if optimal else None,
                "objective": self.objective if optimal else None, "verified": self.verified,
                "nominal_tcot": self.nominal_tcot,
                "price_of_robustness": self.price_of_robustness if optimal else None,
                "max_spectral_radius": self.max_spectral_radius,
                "scenarios": [s.as_dict() for s in self.scenarios], "active_constraints": self.active,
                "nominal": self.nominal.as_dict() if self.nominal is not None else None,
                "ipopt": self.ipopt, "timings": self.timings}


def scenario_objective(layout: NlpLayout, gaits: list, objective: str) -> ca.MX:
    """The objective over one set of scenario gaits (the nominal first): the nominal TCOT, or the worst."""
    if ScenarioObjective(objective) is ScenarioObjective.NOMINAL:
        return gaits[0].tcot
    return worst_of(layout, [(g.tcot, g.gait) for g in gaits], gait=gaits[0].gait)


class ScenarioProblem:
    """The joint NLP: one :class:`GaitBlocks` per scenario, their actuation shared, the nominal or worst TCOT."""

    def __init__(self, model: RunningRobot, starts: list[tuple[Any, np.ndarray]], labels: list[str],
                 objective: str, options: MinTcotOptions):
        self.model, self.options = model, options
        self.layout = layout = NlpLayout()
        self.gaits = [GaitBlocks(layout, model, guess, p, options, label)
                      for (guess, p), label in zip(starts, labels)]
        share_actuation(layout, self.gaits)
        self.tcots = ca.vertcat(*[g.tcot for g in self.gaits])
        self.objective = scenario_objective(layout, self.gaits, objective)
        self.g = layout.g()
        self._values = ca.Function("scenario_values", [layout.w], [self.tcots, self.g])

    def tcots_at(self, w: np.ndarray) -> np.ndarray:
        """Every scenario's TCOT at w."""
        return np.asarray(self._values(w)[0]).ravel()

    def g_at(self, w: np.ndarray) -> np.ndarray:
        """The constraint rows at w."""
        return np.asarray(self._values(w)[1]).ravel()

    def solve(self) -> dict:
        """IPOPT from the layout's guess (every scenario's orbit at the nominal actuation)."""
        return solve_layout(self.layout, self.objective, self.g, ipopt_options(self.options), {"x0": self.layout.w0})


def _label(conditions: dict[str, float]) -> str:
    return ", ".join(f"{name} {value:g}" for name, value in conditions.items())


def _solve_into(result: RobustResult, model: RunningRobot, starts: list, points: list[dict], objective: str,
                nlp: MinTcotOptions) -> None:
    """The joint NLP under ``nlp`` from ``starts``: its status, torque, objective, active set and (optimal) every
    scenario's gait re-solved as an orbit, into ``result``; ``inconsistent_orbit`` where one does not re-solve."""
    problem = ScenarioProblem(model, starts, [_label(point) for point in points], objective, nlp)
    raw = problem.solve()
    w = raw["w"]
    result.ipopt = {key: raw[key] for key in IPOPT_KEYS}
    result.ipopt.update(unscaled_measures(problem.layout, raw))
    result.ipopt.update(unknowns=problem.layout.nw, constraints=problem.layout.ng,
                        margin_row=nlp.max_spectral_radius is not None)
    result.status = status_of(raw["return_status"])
    result.message = f"IPOPT: {raw['return_status']} after {raw['iterations']} iterations"
    result.actuation = problem.gaits[0].actuation_at(w)
    result.objective = float(raw["f"])
    result.active = problem.layout.active(w, problem.g_at(w), raw["lam_g"], raw["lam_x"])
    if result.status != OPTIMAL:
        return
    for blocks, point, tcot in zip(problem.gaits, points, problem.tcots_at(w)):
        p = blocks.parameters_at(w)
        gait, _ = checked_gait(model, blocks, w, p, raw, nlp)
        result.scenarios.append(ScenarioGait(point, float(tcot), p, gait))
    broken = [s for s in result.scenarios if not s.gait.success]
    if broken:
        result.status = "inconsistent_orbit"
        result.message += "; no consistent orbit at " + "; ".join(_label(s.conditions) for s in broken)


def _scenario_start(model: RunningRobot, nominal: PayloadOptimum, point: dict[str, float], options: MinTcotOptions,
                    protocol: Any) -> tuple[Any, np.ndarray] | str:
    """One scenario's start (orbit guess, parameter vector), or why there is none.

    The nominal orbit re-solved by Newton at the scenario's parameters with
    the nominal actuation (a start that meets the sharing rows); where the
    nominal actuation has no orbit of that mode sequence there (less
    friction can end its slip phase elsewhere), the scenario's own
    minimum-TCOT optimum, carried from the nominal one along a path
    (:func:`~cargo_opt.optimisation.gait_finder.find_optimum` with that
    start alone): IPOPT then restores the sharing rows.
    """
    names = model.parameter_names
    p = np.asarray(nominal.result.p, float).copy()
    for name, value in point.items():
        p[names.index(name)] = value
    guess = nominal.result.gait.orbit.as_guess()
    gait = solve_gait(model, guess, p, options.shooting_options(model))
    if gait.success:
        return gait.orbit.as_guess(), p
    design = {name: value for name, value in point.items() if name != PAYLOAD}
    payload = point.get(PAYLOAD, nominal.payload_mass)
    carried = Carried("the nominal optimum", PathEnd(design_of(model), nominal.payload_mass), guess,
                      dict(nominal.result.actuation))
    own = find_optimum(model.with_parameters(**design) if design else model, payload,
                       dataclasses.replace(options, max_spectral_radius=None), protocol, carried=(carried,),
                       finder=FinderOptions(effort=Effort.FIRST.value, scan=None, anchor_path=False))
    if not own.optimal:
        return (f"the nominal actuation has no orbit of its mode sequence there ({gait.message.split(':')[0]}), "
                f"and the nominal optimum carried there ends {own.status}: {own.message}")
    return own.result.gait.orbit.as_guess(), np.asarray(own.result.p, float)


def robust_optimum(model: RunningRobot, payload_mass: float, scenarios: ScenarioOptions,
                   options: MinTcotOptions | None = None, protocol: Any = None,
                   nominal: PayloadOptimum | None = None) -> RobustResult:
    """The robust minimum-TCOT gait of ``model`` at ``payload_mass`` [kg] over ``scenarios`` (module docs).

    ``nominal``: the nominal optimum at this payload if already known (default:
    the gait finder's under ``options``, at the NLP's own hop bound like the
    robust gait: nothing refined for the paper's 50-cycle filter, so that the
    price of robustness compares like with like).
    """
    options = options or MinTcotOptions()
    protocol = protocol or model.run_settings()
    scenarios.check(model)
    started = time.perf_counter()
    result = RobustResult(float(payload_mass), "no_nominal", "", scenarios.objective, scenarios.hop_margin,
                          max_spectral_radius=options.max_spectral_radius)
    nominal = nominal or find_optimum(model, payload_mass,
                                      dataclasses.replace(options, protocol_filter=ProtocolFilter.REPORT.value),
                                      protocol)
    result.nominal = nominal
    result.timings["nominal"] = time.perf_counter() - started
    if not nominal.optimal:
        result.message = f"no nominal optimum at {payload_mass:g} kg to start from: {nominal.status}: " \
                         f"{nominal.message}"
        return result
    result.nominal_tcot = float(nominal.result.tcot)
    names = model.parameter_names
    p_nominal = np.asarray(nominal.result.p, float)
    points = scenarios.points({name: float(p_nominal[names.index(name)]) for name, _ in scenarios.values})
    nlp = dataclasses.replace(options, min_hop_height=options.min_hop_height + scenarios.hop_margin,
                              sensitivities=())
    starts = []
    for point in points:
        start = _scenario_start(model, nominal, point, nlp, protocol)
        if isinstance(start, str):
            result.status, result.message = "no_start", f"no start at {_label(point)}: {start}"
            return result
        starts.append(start)
    margin = nlp.max_spectral_radius
    built = time.perf_counter()
    if margin is not None:  # as in the one-gait NLP: without the margin rows first, with them where they bind
        free = dataclasses.replace(nlp, max_spectral_radius=None)
        _solve_into(result, model, starts, points, scenarios.objective, free)
        within = result.status == OPTIMAL and all(s.spectral_radius <= margin + MARGIN_TOLERANCE
                                                  for s in result.scenarios)
        if within:
            result.message += f"; within the stability margin {margin:g} unconstrained"
        else:
            result.scenarios = []
            _solve_into(result, model, starts, points, scenarios.objective, nlp)
    else:
        _solve_into(result, model, starts, points, scenarios.objective, nlp)
    solved = time.perf_counter()
    result.timings.update(build=built - started - result.timings["nominal"], nlp=solved - built)
    if result.status != OPTIMAL:
        return result
    if any(a["kind"] in BOUNDARY_KINDS for a in result.active):
        result.message += "; an optimum lies on a boundary of its mode sequence"
    for s in result.scenarios:
        s.verification = verify_optimum(model, s.p, s.gait.orbit, s.tcot, protocol,
                                        spectral_radius=s.spectral_radius)
    result.timings["verification"] = time.perf_counter() - solved
    unverified = [f"{_label(s.conditions)} ({'; '.join(s.verification.reasons)})"
                  for s in result.scenarios if not s.verified]
    result.message += (f"; every one of the {len(result.scenarios)} scenarios verified by simulation from standstill"
                       if not unverified else "; NOT verified: " + ", ".join(unverified))
    return result
