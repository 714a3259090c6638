"""Parameter ranges at fixed torque: the friction, payload and slope over which a gait keeps its verdicts.

From the gait's periodic orbit the branch is continued in one parameter
towards each end of its search interval (:func:`~cargo_opt.hybrid.continuation.continue_orbit`,
pseudo-arclength, the mode sequence re-detected where it changes), and
every accepted orbit is judged by both verdicts'
:func:`~cargo_opt.models.cargo.robustness.verdicts.orbit_conditions`. The
branch stops at the first orbit on which the robot no longer hops (success
fails there too: its conditions include hopping's). Each verdict's edge on
that side lies between the last orbit where all its conditions hold and
the first where one fails:

- at the branch's own event there when one lies between them (a loss of
  stability located by bisection, a fold, the mode-sequence change where a
  flight phase vanishes, the end of the branch);
- otherwise at the zero of the failing condition's margin (a condition
  crossing: the hop height reaching 2 mm, a limit reached), by regula
  falsi on orbits shot between the two; a vanishing flight's edge is the
  secant root of √(hop height) (orbits that barely leave the ground are
  ill-posed to shoot);
- at the search bound when the branch reaches it with every condition
  holding, and at the branch's last orbit when it ends for want of an
  orbit without any condition failing.

Each edge is then confirmed by the paper's protocol (from standstill, the
torque unchanged) just inside it, which must survive, and just outside,
which must fail, at an offset of a fraction of the edge's distance from the
gait's own value (the first of ``offsets`` that confirms it; a small offset
can be lost in the run's start transient, which has 25 cycles to die out
before the analysed ones).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cargo_opt.hybrid.continuation import Branch, ContinuationOptions, continue_orbit
from cargo_opt.hybrid.floquet import floquet
from cargo_opt.hybrid.shooting import (
    ShootingOptions,
    ShootingResult,
    solve_periodic_orbit,
)
from cargo_opt.models.cargo.disturbances import DisturbanceError
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.paper.orbit_metrics import orbit_metrics
from cargo_opt.models.cargo.paper.protocol import Protocol, RunResult
from cargo_opt.models.cargo.robustness.range_parameters import RANGES
from cargo_opt.models.cargo.robustness.runs import gait_run, gait_start
from cargo_opt.models.cargo.robustness.verdicts import (
    VERDICTS,
    failed,
    orbit_conditions,
    run_verdicts,
)

#: Search intervals: friction from 0.02 (above the slope's tan|γ|) to 2; payload 0-400 kg; the slope within the
#: friction cone (a thousandth inside it).
FRICTION_SEARCH = (0.02, 2.0)
PAYLOAD_SEARCH = (0.0, 400.0)
#: Branch events that place an edge where they lie between the last good and the first failing orbit.
EDGE_EVENTS = ("stability_loss", "fold", "sequence_change", "end")


@dataclass(frozen=True)
class RangeOptions:
    """``offsets``: the confirmation offsets tried, as fractions of the edge's distance from the gait's value;
    ``continuation``: the settings of each branch (its shooting sensitivities are set to the continued
    parameter alone)."""

    offsets: tuple[float, ...] = (0.02, 0.05, 0.15, 0.3, 0.5)
    continuation: ContinuationOptions = field(default_factory=lambda: ContinuationOptions(
        max_points=120, fast_iterations=6, growth=2.0, shooting=ShootingOptions(rtol=1e-10, atol=1e-10)))


def search_interval(model: CargoModel, p: np.ndarray, name: str) -> tuple[float, float]:
    """Where the range of ``name`` is looked for at parameters p (see :data:`FRICTION_SEARCH` and the others)."""
    names = model.parameter_names
    slope, friction = float(p[names.index("ground_slope")]), float(p[names.index("friction_coefficient")])
    if name == "friction_coefficient":
        return max(FRICTION_SEARCH[0], 1.001 * math.tan(abs(slope))), FRICTION_SEARCH[1]
    if name == "payload_mass":
        return PAYLOAD_SEARCH
    cone = 0.999 * math.atan(friction)
    return -cone, cone


@dataclass
class _Side:
    """One side of a range: the branch, the judged orbits (parameter, conditions per verdict), the stop value."""

    branch: Branch
    judged: list[tuple[float, dict, ShootingResult]]
    bound: float
    options: ShootingOptions


def _continue(model: CargoModel, orbit: ShootingResult, name: str, bound: float, protocol: Protocol,
              options: RangeOptions) -> _Side:
    judged: list[tuple[float, dict, ShootingResult]] = []

    def until(point) -> str | None:
        conditions = orbit_conditions(model, orbit_metrics(model, point.orbit), point.spectral_radius, protocol)
        judged.append((point.parameter, conditions, point.orbit))
        ending = failed(conditions["hopping"])
        return f"the robot stops hopping: {ending[0].name} fails" if ending else None

    index = model.parameter_names.index(name)
    shooting = ShootingOptions(**{**_fields(options.continuation.shooting), "sensitivity_parameters": (index,)})
    continuation = ContinuationOptions(**{**_fields(options.continuation), "shooting": shooting})
    start = solve_periodic_orbit(model.system, orbit.p, orbit.as_guess(), translation=orbit.translation,
                                 options=shooting)  # the branch's own nodes and tolerances
    if not start.success:
        raise RuntimeError(f"the gait's orbit does not converge with the continuation's settings: {start.message}")
    branch = continue_orbit(model.system, start, name, bound, continuation, until=until)
    return _Side(branch, judged, bound, shooting)


def _fields(options) -> dict:
    return {f: getattr(options, f) for f in options.__dataclass_fields__}


def _edge(model: CargoModel, name: str, side: _Side, verdict: str, protocol: Protocol) -> tuple[float, dict]:
    """(edge [parameter units], the limiting condition's record) of one verdict on one side (module docs)."""
    judged, branch = side.judged, side.branch
    bad = next((k for k, (_, c, _) in enumerate(judged) if failed(c[verdict])), None)
    if bad is None:
        last = judged[-1][0]
        if branch.status == "reached_stop":
            return side.bound, {"condition": "search bound", "value": side.bound, "unit": "", "bound": "",
                                "text": f"every condition holds up to the end of the searched interval, {side.bound:g}"}
        where = next((e.parameter for e in branch.events if e.kind == "end"), last)
        return where, {"condition": "branch end", "value": None, "unit": "", "bound": "", "text": branch.message}
    if bad == 0:
        failing = failed(judged[0][1][verdict])[0]
        return judged[0][0], {**failing.as_dict(), "text": "fails at the gait itself", "past": judged[0][0]}
    (lam_a, good, orbit), (lam_b, conditions, _) = judged[bad - 1], judged[bad]
    failing = failed(conditions[verdict])
    low, high = sorted((lam_a, lam_b))
    event = next((e for e in branch.events if e.kind in EDGE_EVENTS and low - 1e-12 <= e.parameter <= high + 1e-12),
                 None)
    if event is not None:
        return event.parameter, {**failing[0].as_dict(), "past": lam_b, "text": event.detail}

    def root(condition) -> float:
        before = next(c for c in good[verdict] if c.name == condition.name).margin
        return lam_a + before / (before - condition.margin) * (lam_b - lam_a)

    roots = [(abs(root(c) - lam_a), root(c), c) for c in failing]
    _, where, first = min(roots, key=lambda item: item[0])
    if first.name != "flight":  # a flight that vanishes is extrapolated: the orbits near grazing are ill-posed
        where = _crossing(model, name, orbit, verdict, first.name, (lam_a, good), (lam_b, conditions), where,
                          side.options, protocol)
    return where, {**first.as_dict(), "past": lam_b,
                   "text": f"{first.name} crosses its bound ({first.bound}) between {lam_a:.6g} and {lam_b:.6g}"}


def _crossing(model: CargoModel, name: str, orbit: ShootingResult, verdict: str, condition: str, good: tuple,
              bad: tuple, guess: float, options: ShootingOptions, protocol: Protocol, iterations: int = 4) -> float:
    """The zero of ``condition``'s margin between two branch orbits, by regula falsi on orbits shot from ``orbit``.

    Starts from the secant root ``guess``; an orbit that does not converge
    there counts as past the edge. Returns the last estimate.
    """
    index = model.parameter_names.index(name)
    (lam_a, conditions_a), (lam_b, conditions_b) = good, bad

    def margin(conditions) -> float:
        return next(c.margin for c in conditions[verdict] if c.name == condition)

    m_a, m_b, lam = margin(conditions_a), margin(conditions_b), guess
    for _ in range(iterations):
        p = orbit.p.copy()
        p[index] = lam
        shot = solve_periodic_orbit(model.system, p, orbit.as_guess(), translation=orbit.translation, options=options)
        if not shot.success:
            lam_b, m_b = lam, -abs(m_b)
        else:
            value = margin(orbit_conditions(model, orbit_metrics(model, shot), floquet(shot).spectral_radius,
                                            protocol))
            if value > 0:
                lam_a, m_a, orbit = lam, value, shot
            else:
                lam_b, m_b = lam, value
        if m_a == m_b:
            break
        lam = lam_a + m_a / (m_a - m_b) * (lam_b - lam_a)
    return lam


class _Runs:
    """Protocol runs of one gait with one parameter changed, each computed once."""

    def __init__(self, model: CargoModel, orbit: ShootingResult, protocol: Protocol):
        self.model, self.p, self.protocol = model, orbit.p, protocol
        self.start = gait_start(model, orbit)
        self.done: dict[tuple[str, float], RunResult | str] = {}

    def __call__(self, name: str, value: float) -> RunResult | str:
        """The run at ``name`` = value, or the reason there is none (a slope outside the friction cone)."""
        key = (name, float(value))
        if key not in self.done:
            try:
                self.done[key] = gait_run(self.model, self.p, self.protocol, self.start, **{name: float(value)})
            except DisturbanceError as err:
                self.done[key] = str(err)
        return self.done[key]


def _verdict_of(runs: _Runs, name: str, value: float, verdict: str) -> dict:
    result = runs(name, value)
    if isinstance(result, str):
        return {"parameter": value, "survives": False, "condition": "no run", "value": None, "text": result}
    judged = run_verdicts(runs.model, result, runs.protocol, runs.protocol.cycles - runs.protocol.analysed)[verdict]
    return {"parameter": value, "classification": result.classification, **judged.as_dict()}


def _confirm(runs: _Runs, name: str, edge: float, nominal: float, verdict: str, search: tuple[float, float],
             offsets: tuple[float, ...], at_bound: bool) -> dict:
    """Protocol runs just inside and just outside one edge (module docs)."""
    direction = math.copysign(1.0, edge - nominal) if edge != nominal else 1.0
    distance = max(abs(edge - nominal), 1e-9 * max(1.0, abs(nominal)))
    tried = {}
    for fraction in offsets:
        delta = fraction * distance
        inside = _verdict_of(runs, name, edge - direction * delta, verdict)
        if at_bound:
            return {"confirmed": inside["survives"], "offset": delta, "inside": inside, "outside": None}
        outside_value = edge + direction * delta
        if not search[0] <= outside_value <= search[1]:
            outside_value = min(max(outside_value, search[0]), search[1])
        outside = _verdict_of(runs, name, outside_value, verdict)
        tried = {"offset": delta, "inside": inside, "outside": outside}
        if inside["survives"] and not outside["survives"]:
            return {"confirmed": True, **tried}
    return {"confirmed": False, **tried}


def parameter_range(model: CargoModel, orbit: ShootingResult, name: str, protocol: Protocol | None = None,
                    options: RangeOptions | None = None) -> dict:
    """The record of one range (the module docs): ``success`` and ``hopping`` intervals [lo, hi], their limiting
    conditions and confirmations per end, the gait's own value, the search interval and the branches' ends."""
    protocol, options = protocol or Protocol(), options or RangeOptions()
    p = orbit.p
    nominal = float(p[model.parameter_names.index(name)])
    search = search_interval(model, p, name)
    runs = _Runs(model, orbit, protocol)
    sides = {end: _continue(model, orbit, name, bound, protocol, options) for end, bound in zip(("lo", "hi"), search)}
    record = {"unit": RANGES[name][1], "nominal": nominal, "search_interval": list(search),
              "branches": {end: {"status": s.branch.status, "message": s.branch.message, "points": len(s.branch.points)}
                           for end, s in sides.items()},
              "limiting_condition": {}, "confirmation": {}}
    for verdict in VERDICTS:
        ends, conditions, confirmations = [], {}, {}
        for end, side in sides.items():
            edge, condition = _edge(model, name, side, verdict, protocol)
            ends.append(edge)
            conditions[end] = {"edge": edge, **condition}
            confirmations[end] = _confirm(runs, name, edge, nominal, verdict, search, options.offsets,
                                          condition["condition"] == "search bound")
        record[verdict] = ends
        record["limiting_condition"][verdict] = conditions
        record["confirmation"][verdict] = confirmations
    return record
