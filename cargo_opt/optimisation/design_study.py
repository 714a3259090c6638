"""A design study: the minimum-TCOT gait over a grid of design parameters × payloads, by continuation, resumable.

The question: which hip spring and which foot make the robot cheapest to
run over the payloads that matter, and what does each choice cost in speed,
stability and payload capacity? Every grid point (a *design*: values of
the grid's parameters, e.g. ``spring_stiffness`` [N m/rad] × ``foot_radius``
[m]; the other Cargo parameters as the problem sets them) gets, at every
payload, the optimum of :func:`cargo_opt.optimisation.optimum.optimise_payload`
(the minimum-TCOT NLP, its orbit, Floquet multipliers and both simulator
verdicts, :mod:`cargo_opt.optimisation.verification`).

**Continuation in the design parameters.** The protocol's start search
(runs from standstill at Eq. 17's f_nat) fails across much of the design
space (at small feet every run moves backwards; at soft springs and heavy
payloads none settles), so only the *seed* design, the grid point nearest
the problem's own parameters (Table I by default), is started that way,
payload after payload exactly as the payload sweep does
(:mod:`cargo_opt.optimisation.payload_sweep`: each payload warm-started by
the previous one's amplitude and frequency). Every other design starts its
NLP from the optimum of its *parent*, the neighbouring grid point one step
nearer the seed (along the axis where it is farthest from the seed), at the
same payload: the parent's optimal orbit (mode sequence, node states,
durations) and actuation at the new design's parameters
(``optimise_payload(..., orbit=...)``); IPOPT restores the orbit
constraints and optimises at once. When the parent has no optimum there,
the nearest-in-grid neighbour of the previous wave that has one is used;
without any, the start search runs (the neighbour's amplitude and frequency
first, then cold). A failed NLP from a carried orbit falls back to the
same search. So the branch of optima spreads over the grid in *waves* of
equal grid distance from the seed; the points of a wave are independent and
run in parallel.

**Payload capacity** of a design: from its largest payload of the list with
a verified optimum within the stability margin, the payload is raised in
``step`` kg steps (continuing the orbit again), then bisected between the
last good and the first failed payload down to ``resolution`` kg, up to
``cap`` kg. The capacity is the last good payload; the first failed one is
recorded with its status and reason (a phase-1 certificate naming the
violated constraint blocks, an unstable or unverified optimum, or an NLP
that did not converge, where the branch ends), with the active constraints
at the capacity. A design with no verified payload has no capacity, and
says why (its records' statuses).

**Resumable.** Every finished point is appended to one JSON-lines log by
:func:`cargo_opt.analysis.sweep.run_sweep` (the executors, progress bar and
resume logic of every sweep). A point carries its start (the parent's
orbit as logged), so a resumed study asks for exactly the points an
uninterrupted one would and reads the finished ones back.

**Co-design over the grid's box** (:func:`grid_co_design`): the study's
question answered by one NLP (:mod:`cargo_opt.optimisation.co_design`) over
the same payloads, NLP settings and stability margin, bounded by the grid,
started from the best grid design (:func:`best_design`), so that the two
answers compare.

Each record is ``optimise_payload``'s (``PayloadOptimum.as_dict``) plus the
design, the start used and the optimal orbit (for the next wave); the
study's tables add the direction of running, the Table II margins as
fractions of their limits and the sensitivities when the optimiser
provides them (``sensitivities`` in the record; None otherwise).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from cargo_opt.analysis.model_cache import cargo_model
from cargo_opt.analysis.protocol import Protocol
from cargo_opt.analysis.sweep import Executor, SweepResult, run_sweep
from cargo_opt.hybrid.shooting import ModeSequence, OrbitGuess, Transition
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.models.cargo.model import DESIGN_PARAMETERS
from cargo_opt.models.cargo.statics import eq17_frequency
from cargo_opt.optimisation.co_design import CoDesignOptions, CoDesignResult, Objective, co_design, default_bounds
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.optimum import PayloadOptimum, optimise_payload
from cargo_opt.optimisation.payload_sweep import WARM_AMPLITUDE_MARGIN, sweep_context, warm_start

#: Parameters a design grid may span (the model's symbolic design parameters but the payload).
GRID_PARAMETERS = tuple(name for name in DESIGN_PARAMETERS if name != "payload_mass")
#: Default grid: these factors times the problem's own value of each parameter.
DEFAULT_FACTORS = {"spring_stiffness": (0.7, 0.85, 1.0, 1.15, 1.3), "foot_radius": (0.7, 0.85, 1.0, 1.15, 1.3)}
#: Default payloads [kg].
PAYLOADS = (0.0, 50.0, 100.0, 150.0)


@dataclass(frozen=True)
class Capacity:
    """The payload-capacity search: ``step`` [kg] up from the list, bisection to ``resolution`` [kg], ``cap`` [kg]."""

    cap: float = 300.0
    step: float = 25.0
    resolution: float = 1.0


@dataclass(frozen=True)
class DesignGrid:
    """The grid: ``names`` of the design parameters and the sorted ``values`` of each."""

    names: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]

    def __post_init__(self):
        unknown = [n for n in self.names if n not in GRID_PARAMETERS]
        if unknown:
            raise ValueError(f"design parameters {unknown} cannot span a grid; these can: {', '.join(GRID_PARAMETERS)}")
        if len(self.names) != len(self.values) or not self.names or not all(self.values):
            raise ValueError("a design grid needs at least one parameter, each with at least one value")
        if any(list(v) != sorted(set(v)) for v in self.values):
            raise ValueError("the values of each design parameter must be increasing, without repeats")

    @classmethod
    def around(cls, parameters: CargoParameters, factors: dict[str, Sequence[float]] | None = None) -> "DesignGrid":
        """The grid of ``factors`` (default :data:`DEFAULT_FACTORS`) times ``parameters``' own values."""
        factors = factors or DEFAULT_FACTORS
        base = parameters.as_dict()
        return cls(tuple(factors), tuple(tuple(round(base[n] * f, 9) for f in factors[n]) for n in factors))

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.values)

    def indices(self) -> list[tuple[int, ...]]:
        return list(itertools.product(*(range(n) for n in self.shape)))

    def design(self, index: Sequence[int]) -> dict[str, float]:
        """The parameter values {name: value} of grid point ``index``."""
        return {name: float(values[i]) for name, values, i in zip(self.names, self.values, index)}

    def seed(self, parameters: CargoParameters) -> tuple[int, ...]:
        """The grid point nearest ``parameters`` (relative distance per axis)."""
        base = parameters.as_dict()
        return tuple(int(np.argmin([abs(v - base[n]) / (abs(base[n]) or 1.0) for v in values]))
                     for n, values in zip(self.names, self.values))

    def parent(self, index: Sequence[int], seed: Sequence[int]) -> tuple[int, ...] | None:
        """One grid step from ``index`` towards ``seed``, along the axis where it is farthest (None at the seed)."""
        offsets = [i - s for i, s in zip(index, seed)]
        if not any(offsets):
            return None
        axis = int(np.argmax([abs(o) for o in offsets]))
        step = list(index)
        step[axis] -= int(math.copysign(1, offsets[axis]))
        return tuple(step)

    def waves(self, seed: Sequence[int]) -> list[list[tuple[int, ...]]]:
        """The grid points by grid (Manhattan) distance from ``seed``: wave 0 is the seed."""
        distance = {index: sum(abs(i - s) for i, s in zip(index, seed)) for index in self.indices()}
        return [[i for i in self.indices() if distance[i] == d] for d in range(max(distance.values()) + 1)]

    def neighbours(self, index: Sequence[int]) -> list[tuple[int, ...]]:
        found = []
        for axis in range(len(index)):
            for delta in (-1, 1):
                step = list(index)
                step[axis] += delta
                if 0 <= step[axis] < self.shape[axis]:
                    found.append(tuple(step))
        return found


# --- orbits as plain data (the log's form of a warm start) ------------------------------------------

def orbit_record(guess: OrbitGuess) -> dict:
    """An orbit guess as JSON-able data (mode sequence, section time [s], segment start states, durations [s])."""
    seq = guess.sequence
    return {"modes": list(seq.modes), "transitions": [[t.kind, t.guard_index, t.outcome] for t in seq.transitions],
            "forcing_period": seq.forcing_period, "periods": seq.periods, "t_section": float(guess.t_section),
            "states": np.asarray(guess.states).tolist(), "durations": np.asarray(guess.durations).tolist()}


def orbit_from_record(record: dict) -> OrbitGuess:
    """The inverse of :func:`orbit_record`."""
    transitions = tuple(Transition(k, int(g), o) for k, g, o in record["transitions"])
    sequence = ModeSequence(tuple(record["modes"]), transitions, record["forcing_period"], int(record["periods"]))
    return OrbitGuess(sequence, float(record["t_section"]), np.asarray(record["states"], float),
                      np.asarray(record["durations"], float))


# --- the workers -------------------------------------------------------------------------------------

def _design_model(context: dict, design: dict):
    return cargo_model({**context["parameters"], **design}, context["actuation"])


def _settings(context: dict) -> tuple[MinTcotOptions, Protocol]:
    return MinTcotOptions.from_dict(context["options"]), Protocol(**context["protocol"])


def _continued(context: dict, design: dict, payload: float, start: dict | None) -> PayloadOptimum:
    """The optimum at ``design`` and ``payload`` [kg] from ``start`` (an orbit carried over, or a search hint)."""
    model = _design_model(context, design)
    options, protocol = _settings(context)
    if start is None or start.get("orbit") is None:
        return optimise_payload(model, payload, options, protocol, (start or {}).get("hint"))
    p0 = model.parameter_vector(payload_mass=payload, **start["actuation"])
    return optimise_payload(model, payload, options, protocol, start.get("hint"),
                            orbit=(orbit_from_record(start["orbit"]), p0))


def _record(optimum: PayloadOptimum, design: dict, start: dict | None) -> dict:
    record = optimum.as_dict()
    record["design"] = dict(design)
    record["continued_from"] = (start or {}).get("from")
    if optimum.optimal:
        record["orbit"] = orbit_record(optimum.result.gait.orbit.as_guess())
    return record


def design_point(context: dict, point: dict) -> dict:
    """Sweep worker: the optimum at ``point["design"]`` and ``point["payload_mass"]`` from ``point["start"]``."""
    optimum = _continued(context, point["design"], point["payload_mass"], point.get("start"))
    return _record(optimum, point["design"], point.get("start"))


def _good(record: dict | None) -> bool:
    """A verified optimum within the stability margin (stable at least)."""
    return bool(record) and bool(record.get("verified")) and bool(record.get("within_margin"))


def capacity_point(context: dict, point: dict) -> dict:
    """Sweep worker: the payload capacity of ``point["design"]`` from its best listed payload (module docs)."""
    capacity = Capacity(**context["capacity"])
    design, good = point["design"], point["from"]
    trials, bad = [], None
    while True:
        if bad is None:
            if good["payload_mass"] >= capacity.cap:
                break
            payload = min(good["payload_mass"] + capacity.step, capacity.cap)
        else:
            gap = bad["payload_mass"] - good["payload_mass"]
            if gap <= capacity.resolution * (1 + 1e-9):
                break
            steps = max(1, round(gap / capacity.resolution / 2))
            payload = good["payload_mass"] + steps * capacity.resolution
        start = start_from(context["parameters"], good, design, payload)
        record = _record(_continued(context, design, payload, start), design, start)
        trials.append(_trial(record))
        if _good(record):
            good = record
        else:
            bad = record
    return {"design": dict(design), "capacity": good["payload_mass"], "cap": capacity.cap,
            "reached_cap": bad is None, "limited_by": None if bad is None else _trial(bad),
            "active_at_capacity": [a["name"] for a in good.get("active_constraints") or []], "trials": trials}


def _trial(record: dict) -> dict:
    """A capacity trial in brief: the payload, its verdicts and, when it failed, why."""
    return {"payload_mass": record["payload_mass"], "status": record["status"], "verified": record.get("verified"),
            "tcot": record.get("tcot"), "spectral_radius": record.get("spectral_radius"),
            "reason": None if _good(record) else _failure(record)}


def _failure(record: dict) -> str:
    """Why a point has no verified gait within the margin: the certificate, ρ, the verification or the message."""
    if record["status"] == "infeasible":
        violated = ((record.get("ipopt") or {}).get("phase1") or {}).get("violated")
        return "phase 1: " + "; ".join(violated) if violated else record.get("message", "infeasible")
    if not record.get("optimal"):
        return record.get("message") or record["status"]
    if not record.get("stable"):
        return f"unstable: spectral radius {record['spectral_radius']:.4g}"
    if not record.get("within_margin"):
        return f"outside the stability margin: spectral radius {record['spectral_radius']:.4g}"
    return "; ".join((record.get("verification") or {}).get("reasons") or []) or record["status"]


def start_from(parameters: dict, record: dict | None, design: dict, payload: float) -> dict | None:
    """The start at ``design`` and ``payload`` [kg] carried over from an optimum's ``record`` (None without one).

    ``parameters``: the study's other Cargo parameters. The start holds the
    optimum's orbit and actuation and, as the fallback search's hint, its
    amplitude plus the payload sweep's margin at its frequency scaled by the
    ratio of the two points' Eq. 17 f_nat.
    """
    if not record or not record.get("optimal") or record.get("orbit") is None:
        return None
    hint = None
    if record.get("amplitude") is not None:
        f_from = eq17_frequency(CargoParameters.from_mapping({**parameters, **record["design"]}),
                                record["payload_mass"])
        f_to = eq17_frequency(CargoParameters.from_mapping({**parameters, **design}), payload)
        hint = {"amplitude": round(record["amplitude"] + WARM_AMPLITUDE_MARGIN, 9),
                "frequency": round(record["frequency"] * f_to / f_from, 9)}
    return {"from": {"design": record["design"], "payload_mass": record["payload_mass"]}, "orbit": record["orbit"],
            "actuation": record["actuation"], "hint": hint}


# --- the study ---------------------------------------------------------------------------------------

@dataclass
class DesignStudy:
    """Every record of the study, by (grid index, payload), and per design its capacity search."""

    grid: DesignGrid
    payloads: tuple[float, ...]
    seed: tuple[int, ...]
    records: dict[tuple[tuple[int, ...], float], dict]
    capacities: dict[tuple[int, ...], dict]
    waves: int
    computed: int
    reused: int
    failed: list[dict]
    timings: dict = dataclasses.field(default_factory=dict)  # wall time [s] of the grid's waves and the capacities

    def of_design(self, index: tuple[int, ...]) -> list[dict]:
        return [self.records[(index, m)] for m in self.payloads]


def study_context(parameters: CargoParameters, actuation: dict, options: MinTcotOptions, protocol: Protocol,
                  capacity: Capacity) -> dict[str, Any]:
    """What the workers need, as plain data (the header of both logs)."""
    return {**sweep_context(parameters, actuation, options, protocol), "capacity": dataclasses.asdict(capacity)}


def _outcome(raw: dict, point: dict) -> dict:
    """A log record's result, or a failed record carrying the worker's error."""
    if raw["status"] == "ok":
        return raw["result"]
    return {"payload_mass": point["payload_mass"], "design": point["design"], "status": "failed",
            "message": raw["error"], "verified": False, "optimal": False, "continued_from": None}


def _source(grid: DesignGrid, index: tuple[int, ...], seed: tuple[int, ...], payload: float,
            records: dict) -> dict | None:
    """The optimum to continue from: the parent's at this payload, else another solved neighbour's nearer the seed."""
    distance = sum(abs(i - s) for i, s in zip(index, seed))
    candidates = [grid.parent(index, seed)] + [n for n in grid.neighbours(index)
                                               if sum(abs(i - s) for i, s in zip(n, seed)) == distance - 1]
    for candidate in candidates:
        record = records.get((candidate, payload))
        if record and record.get("optimal"):
            return record
    return None


def design_study(parameters: CargoParameters, grid: DesignGrid, payloads: Sequence[float], options: MinTcotOptions,
                 protocol: Protocol, log: str | Path, capacity_log: str | Path, actuation: dict | None = None,
                 executor: Executor | None = None, capacity: Capacity | None = None,
                 progress: bool | None = None) -> DesignStudy:
    """Solve (or resume from the logs) the optimum at every design and payload, then every design's capacity."""
    started = time.perf_counter()
    actuation = actuation or {"profile": "sine"}
    executor = executor or Executor()
    capacity = capacity or Capacity()
    payloads = tuple(float(m) for m in payloads)
    context = study_context(parameters, actuation, options, protocol, capacity)
    base = parameters.as_dict()
    seed = grid.seed(parameters)
    waves = grid.waves(seed)
    records: dict = {}
    computed = reused = 0
    failed: list[dict] = []

    def evaluate(worker, points, how, description) -> list[dict]:
        nonlocal computed, reused
        done: SweepResult = run_sweep(worker, points, context, log if worker is design_point else capacity_log, how,
                                      progress=progress, description=description)
        computed, reused = computed + done.computed, reused + done.reused
        failed.extend({"point": {k: v for k, v in r["point"].items() if k != "start"}, "error": r["error"]}
                      for r in done.failed)
        return done.records

    seed_design = grid.design(seed)
    seed_parameters = CargoParameters.from_mapping({**base, **seed_design})
    previous = None
    for payload in payloads:  # the seed: the payload sweep's own procedure
        point = {"design": seed_design, "payload_mass": payload,
                 "start": {"hint": warm_start(seed_parameters, previous, payload)}}
        record = _outcome(evaluate(design_point, [point], Executor(workers=1),
                                   f"design study: seed, {payload:g} kg")[0], point)
        records[(seed, payload)] = record
        previous = record if record.get("optimal") else previous
    for number, wave in enumerate(waves[1:], 1):
        points, keys = [], []
        for index in wave:
            design = grid.design(index)
            for payload in payloads:
                start = start_from(base, _source(grid, index, seed, payload, records), design, payload)
                points.append({"design": design, "payload_mass": payload, "start": start})
                keys.append((index, payload))
        for key, point, raw in zip(keys, points, evaluate(design_point, points, executor,
                                                           f"design study: wave {number}/{len(waves) - 1}")):
            records[key] = _outcome(raw, point)
    waves_done = time.perf_counter()
    indices = grid.indices()
    best = {index: max((r for r in (records[(index, m)] for m in payloads) if _good(r)),
                       key=lambda r: r["payload_mass"], default=None) for index in indices}
    solvable = [index for index in indices if best[index] is not None]
    points = [{"design": grid.design(index), "from": best[index]} for index in solvable]
    capacities = {}
    for index, point, raw in zip(solvable, points, evaluate(capacity_point, points, executor,
                                                            "design study: payload capacity")):
        capacities[index] = raw["result"] if raw["status"] == "ok" else {
            "design": point["design"], "capacity": None, "reached_cap": False, "active_at_capacity": [], "trials": [],
            "limited_by": {"reason": f"the capacity search failed: {raw['error']}"}}
    for index in indices:
        if index not in capacities:
            capacities[index] = {"design": grid.design(index), "capacity": None, "reached_cap": False,
                                 "limited_by": {"reason": "no payload of the list has a verified optimum within the "
                                                "stability margin: " + "; ".join(
                                                    f"{r['payload_mass']:g} kg {r['status']}"
                                                    for r in (records[(index, m)] for m in payloads))},
                                 "active_at_capacity": [], "trials": []}
    return DesignStudy(grid, payloads, seed, records, capacities, len(waves), computed, reused, failed,
                       {"grid": waves_done - started, "capacity": time.perf_counter() - waves_done})


# --- the co-design over the grid's box ---------------------------------------------------------------

def best_design(study: DesignStudy, objective: str = Objective.MEAN.value) -> tuple[int, ...] | None:
    """The grid point with the least mean (or worst, ``objective="max"``) TCOT_min over the payloads.

    Only designs with a verified optimum within the stability margin at every
    payload compete (the designs a mean over all payloads exists for); None
    when there is none.
    """
    reduce = np.mean if Objective(objective) is Objective.MEAN else np.max
    complete = [(float(reduce([r["tcot"] for r in study.of_design(index)])), index) for index in study.grid.indices()
                if all(_good(r) for r in study.of_design(index))]
    return min(complete)[1] if complete else None


def grid_co_design(study: DesignStudy, parameters: CargoParameters, options: MinTcotOptions, protocol: Protocol,
                   actuation: dict | None = None, objective: str = Objective.MEAN.value,
                   from_best: bool = True) -> tuple[CoDesignResult, tuple[int, ...] | None]:
    """The co-design over the study's payloads within its grid's box, and the best grid design it starts from.

    The same question as the grid asks, so that the two answers compare:
    the same payloads, the same per-payload NLP ``options`` (so the same
    stability margin ``max_spectral_radius``, held by every grid optimum and
    by every co-designed gait), the design bounded by the grid's least and
    largest value of each axis (a default co-design parameter that is no
    axis held at its value in ``parameters``). The joint NLP starts from
    the optima of :func:`best_design` (so, unless IPOPT fails, its objective
    is no higher than that design's), from the paper's design when no grid
    design is verified at every payload, or with ``from_best=False`` (the
    co-design as it runs on its own, for a benchmark against the grid).
    """
    grid = study.grid
    bounds = {name: (float(getattr(parameters, name)),) * 2 for name in default_bounds(parameters)}
    bounds.update({name: (values[0], values[-1]) for name, values in zip(grid.names, grid.values)})
    best = best_design(study, objective)
    start = None
    if best is not None and from_best:
        design = {**{name: low for name, (low, _) in bounds.items()}, **grid.design(best)}
        model = cargo_model({**parameters.as_dict(), **design}, actuation or {"profile": "sine"})
        start = (design, [(orbit_from_record(r["orbit"]),
                           model.parameter_vector(payload_mass=r["payload_mass"], **r["actuation"]))
                          for r in study.of_design(best)])
    result = co_design(parameters, CoDesignOptions(study.payloads, objective, bounds, options), protocol, actuation,
                       start)
    return result, best


# --- tables ------------------------------------------------------------------------------------------

#: Table II limits: (record metric, CargoParameters limit) of each margin.
LIMITS = {"motor_speed": ("max_motor_speed", "max_motor_speed"),
          "hip_deflection": ("max_hip_deflection", "max_hip_deflection"),
          "mean_current": ("mean_abs_current", "max_continuous_current")}


def point_row(record: dict, parameters: CargoParameters) -> dict:
    """One payload of one design in brief (SI units): the optimum, its verdicts, margins, start, evidence.

    ``tcot`` is the TCOT_min of a verified gait within the stability margin
    (None otherwise: no gait to report); ``tcot_optimum`` the NLP optimum's
    whatever the verdict.
    """
    optimal = bool(record.get("optimal"))
    limits = parameters.as_dict()
    margins = {name: (1 - record[metric] / limits[limit]) if optimal and record.get(metric) is not None else None
               for name, (metric, limit) in LIMITS.items()}
    speed = record.get("speed") if optimal else None
    origin = record.get("continued_from")
    return {
        "payload": record["payload_mass"], "status": record["status"],
        "verified": bool(record.get("verified")), "protocol_passes": record.get("protocol_passes"),
        "verification_cycles": record.get("verification_cycles"),
        "tcot": record["tcot"] if _good(record) else None, "tcot_optimum": record.get("tcot") if optimal else None,
        "speed": speed, "direction": None if speed is None else "forwards" if speed > 0 else "backwards",
        "amplitude": record.get("amplitude") if optimal else None,
        "frequency": record.get("frequency") if optimal else None,
        "actuation": record.get("actuation") if optimal else None,
        "spectral_radius": record.get("spectral_radius") if optimal else None,
        "stable": bool(record.get("stable")), "within_margin": bool(record.get("within_margin")),
        "margins": margins, "hop_height": record.get("hop_height") if optimal else None,
        "active_constraints": [a["name"] for a in record.get("active_constraints") or []],
        "sensitivities": record.get("sensitivities"),
        "start": "search" if origin is None else "continued",
        "continued_from": origin,
        "verification": record.get("verification"),
        "evidence": None if _good(record) else _evidence(record),
        "wall_time": record.get("wall_time"), "timings": record.get("timings"),
    }


def _evidence(record: dict) -> str:
    """Why a point has no verified gait; a start search whose every run moved backwards says so."""
    why = _failure(record)
    speeds = [t["speed"] for t in (record.get("start") or {}).get("tries") or [] if t.get("speed") is not None]
    if not record.get("optimal") and speeds and all(v < 0 for v in speeds):
        why += (f"; every run of the start search that ran its cycles moves backwards (mean speeds "
                f"{min(speeds):.3g} to {max(speeds):.3g} m/s): a backward runner, which the forward-speed NLP "
                "does not optimise")
    return why


def design_row(study: DesignStudy, index: tuple[int, ...], parameters: CargoParameters) -> dict:
    """One design: its parameters (as keys), every payload's row, mean and worst TCOT_min, capacity.

    The means (TCOT_min, speed) and the worst TCOT_min are over every
    payload of the study, so only a design verified at all of them has them
    (a mean over fewer payloads would not compare); ``mean_tcot_verified``
    is the mean over the payloads it carries.
    """
    rows = [point_row(r, parameters) for r in study.of_design(index)]
    good = [r for r in rows if r["tcot"] is not None]
    complete = len(good) == len(rows)
    cap = study.capacities[index]
    return {**study.grid.design(index), "index": list(index), "seed": index == study.seed,
            "capacity": cap.get("capacity"),
            "mean_tcot": float(np.mean([r["tcot"] for r in good])) if complete else None,
            "worst_tcot": float(np.max([r["tcot"] for r in good])) if complete else None,
            "mean_speed": float(np.mean([r["speed"] for r in good])) if complete else None,
            "mean_tcot_verified": float(np.mean([r["tcot"] for r in good])) if good else None,
            "verified_payloads": [r["payload"] for r in good],
            "capacity_reached_cap": cap.get("reached_cap"), "capacity_limited_by": cap.get("limited_by"),
            "active_at_capacity": cap.get("active_at_capacity"), "capacity_trials": cap.get("trials"),
            "payloads": rows}


def pareto_front(designs: Sequence[dict], benefit: str) -> list[int]:
    """Indices of the designs no other beats in both mean TCOT_min (lower) and ``benefit`` (higher)."""
    shown = [(i, d["mean_tcot"], d[benefit]) for i, d in enumerate(designs)
             if d["mean_tcot"] is not None and d[benefit] is not None]
    return [i for i, cost, gain in shown
            if not any(c <= cost and g >= gain and (c, g) != (cost, gain) for _, c, g in shown)]
