"""A design study: the minimum-TCOT gait over a grid of design parameters × payloads, one answer per cell, resumable.

The question: which hip spring and which foot make the robot cheapest to
run over the payloads that matter, and what does each choice cost in speed,
stability and payload capacity? Every grid point (a *design*,
:mod:`cargo_opt.optimisation.design_grid`) gets, at every payload, the
answer of the gait finder (:func:`cargo_opt.optimisation.gait_finder.find_optimum`:
the minimum-TCOT NLP from several starts, its orbit, Floquet multipliers
and both simulator verdicts). The stages:

1. **The seed** (the grid point nearest the problem's own parameters, or
   the one it names), payload after payload as the payload sweep does:
   every start of the finder (the previous payload's optimum carried, the
   start scan, the path from Table I).
2. **Waves** of equal grid distance from the seed: each design and payload
   starts from the optima of its neighbours in the previous wave (all of
   them, the good ones cheapest first, each carried along a path with step
   control), and only where none gives an optimum from the start scan; the
   finder stops at the first verified optimum within the margin. Each
   point starts as soon as its inner neighbours at its payload are solved
   (``run_sweep(..., follow=...)``), not when the whole previous wave is:
   the same points from the same sources, with no worker idle at the end
   of a wave.
3. **One answer per cell** (:mod:`cargo_opt.optimisation.design_repair`):
   passes that solve a cell again from every good neighbour (and
   capacity trial) that is cheaper beyond the jump rule or holds another
   mode sequence, until no cell changes; the answer no longer depends on
   the order the grid was walked in.
4. **Payload capacity** per design (:mod:`cargo_opt.optimisation.design_capacity`),
   from its largest good payload of the list, continued along the payload;
   its trials at the study's payloads are adopted where they are better
   and the passes of 3 run again; a design whose capacity search started
   below a payload that has a good gait after them is searched again from
   there.

**Resumable.** Every finished point is appended to one JSON-lines log by
:func:`cargo_opt.analysis.sweep.run_sweep` (the executors, progress bar and
resume logic of every sweep), the capacity searches to a second one. A
point carries its starts (the source optima as logged), so a resumed study
asks for exactly the points an uninterrupted one would and reads the
finished ones back.

**Co-design over the grid's box** (:func:`grid_co_design`): the study's
question answered by one NLP (:mod:`cargo_opt.optimisation.co_design`) over
the same payloads, NLP settings and stability margin, bounded by the grid,
started from the best grid design (:func:`best_design`), so that the two
answers compare.

Each record is the finder's (``PayloadOptimum.as_dict``: the optimum, its
``branches`` and the ``search`` evidence) plus the design, the stage that
computed it and the sources carried into it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Sequence

import numpy as np

from cargo_opt.analysis.sweep import Executor, SweepResult, run_sweep
from cargo_opt.analysis.sweep_log import point_key
from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.optimisation.co_design import CoDesignOptions, CoDesignResult, co_design
from cargo_opt.optimisation.design_options import Objective
from cargo_opt.optimisation.design_capacity import Capacity, capacity_search, good
from cargo_opt.optimisation.design_grid import DesignGrid
from cargo_opt.optimisation.design_repair import (axis_neighbours, better, flagged, merged_branches, next_source,
                                                  source_key)
from cargo_opt.optimisation.design_path import PathOptions
from cargo_opt.optimisation.gait_finder import PAYLOAD, Effort, FinderOptions, carried_from, find_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.payload_branch import PayloadBranch
from cargo_opt.optimisation.payload_sweep import (WARM_AMPLITUDE_MARGIN, carried_record, sweep_context, sweep_robot,
                                                 warm_start)
from cargo_opt.robots.interface import RunningRobot
from cargo_opt.optimisation.start_scan import ScanGrid

#: Passes of the one-answer-per-cell rule at most, before and after the capacity searches each.
MAX_REPAIR_PASSES = 6
#: Solves a neighbour's optimum may take on its path into a cell of a wave: the whole step, half of it, the rest
#: (a neighbour one grid step away is reached in one solve where it is reached at all; where a branch ends just
#: short of the cell, more halving finds the same end at more cost, and the cell's other starts follow).
WAVE_PATH_SOLVES = 3


# --- the workers -------------------------------------------------------------------------------------

def _design_model(context: dict, design: dict) -> RunningRobot:
    return sweep_robot(context).with_parameters(**design)


def _settings(context: dict, model: RunningRobot) -> tuple[MinTcotOptions, Any]:
    return MinTcotOptions.from_dict(context["options"]), model.run_settings(**context["protocol"])


def source_item(record: dict) -> dict:
    """What a point carries of a source optimum: its design, payload, orbit, actuation, TCOT and sequence."""
    return {**carried_record(record), "design": dict(record["design"]), "tcot": record.get("tcot"),
            "sequence": record.get("sequence"), "optimal": True}


def design_point(context: dict, point: dict) -> dict:
    """Sweep worker: the finder's optimum at ``point["design"]`` and ``point["payload_mass"]`` from its sources.

    ``point``: ``carried`` (source items), ``hint`` (the scan's first run),
    ``effort``, ``scan`` (whether the start scan runs), ``anchor_path``
    (whether the path from Table I runs), ``path_solves`` (the solves a
    carried optimum's path may take: a capacity trial takes one, its search
    steps the payload itself), ``stage``.
    """
    model = _design_model(context, point["design"])
    options, protocol = _settings(context, model)
    carried = tuple(carried_from(model, item, item["design"], _label(item)) for item in point.get("carried", ()))
    finder = FinderOptions(effort=point["effort"], scan=ScanGrid() if point.get("scan") else None,
                           anchor_path=bool(point.get("anchor_path")),
                           path=PathOptions(max_solves=point.get("path_solves", PathOptions.max_solves)))
    optimum = find_optimum(model, point["payload_mass"], options, protocol, carried, point.get("hint"), finder)
    record = optimum.as_dict()
    record.update(design=dict(point["design"]), stage=point["stage"],
                  sources=[source_key(item) for item in point.get("carried", ())],
                  continued_from=optimum.start.get("from"))
    return record


def _label(item: dict) -> str:
    values = ", ".join(f"{name} {value:g}" for name, value in item["design"].items())
    return f"the optimum at ({values}), {item['payload_mass']:g} kg"


def capacity_point(context: dict, point: dict) -> dict:
    """Sweep worker: the payload capacity of ``point["design"]`` from ``point["from"]`` (a good record).

    The trials follow the start's branch in the payload
    (:class:`~cargo_opt.optimisation.payload_branch.PayloadBranch`); the
    finder confirms the first failed payload (:func:`capacity_search`).
    """
    design = point["design"]
    model = _design_model(context, design)
    options, protocol = _settings(context, model)
    followed: dict[str, PayloadBranch] = {}

    def finder(payload: float, last: dict) -> dict:
        return design_point(context, {"design": design, "payload_mass": payload, "stage": "capacity",
                                      "effort": Effort.FIRST.value, "carried": [source_item(last)], "scan": True,
                                      "path_solves": 1, "hint": _hint(sweep_robot(context), last, design, payload)})

    def solve(payload: float, last: dict) -> dict:
        branch = followed.get("branch")
        if branch is None or last["payload_mass"] not in branch.optima:  # the search's start, or a confirmed gait
            branch = followed["branch"] = PayloadBranch(model, options, protocol)
            if not branch.start(last["payload_mass"], OrbitGuess.from_record(last["orbit"]), last["actuation"],
                                bool((last.get("ipopt") or {}).get("margin_row"))).good:
                return finder(payload, last)
        record = branch.solve(payload).as_dict()
        record.update(design=dict(design), stage="capacity", sources=[], continued_from=record["start"].get("from"))
        return record

    search = capacity_search(Capacity(**context["capacity"]), point["from"], solve, finder)
    events = followed["branch"].events if "branch" in followed else []
    return {"design": dict(design), **search, "events": events}


def _hint(model: RunningRobot, record: dict, design: dict, payload: float) -> dict | None:
    """The scan's first run at ``design`` and ``payload`` [kg] from a source optimum: its amplitude plus the payload
    sweep's margin, its frequency scaled by the ratio of the two points' natural frequencies."""
    if record.get("amplitude") is None:
        return None

    def f_nat(values: dict, payload_mass: float) -> float:
        robot = model.with_parameters(**values)
        return robot.natural_frequency(robot.parameter_vector(payload_mass=payload_mass))

    f_from, f_to = f_nat(record["design"], record["payload_mass"]), f_nat(design, payload)
    return {"amplitude": round(record["amplitude"] + WARM_AMPLITUDE_MARGIN, 9),
            "frequency": round(record["frequency"] * f_to / f_from, 9)}


# --- the study ---------------------------------------------------------------------------------------

@dataclass
class DesignStudy:
    """Every cell's answer by (grid index, payload), every design's capacity search, and the bookkeeping.

    ``passes``: per pass of the one-answer-per-cell rule, the cells solved
    again and the cells whose answer it changed.
    """

    grid: DesignGrid
    payloads: tuple[float, ...]
    seed: tuple[int, ...]
    records: dict[tuple[tuple[int, ...], float], dict]
    capacities: dict[tuple[int, ...], dict]
    waves: int
    computed: int
    reused: int
    failed: list[dict]
    passes: list[dict] = dataclasses.field(default_factory=list)
    timings: dict = dataclasses.field(default_factory=dict)  # wall time [s] of each stage
    #: [MB] the largest peak resident memory of a process that computed one of the study's points (the grid's
    #: and the capacity's logs, reused points included; None when no record carries it: logs of before it was kept)
    worker_peak_rss_mb: float | None = None

    def of_design(self, index: tuple[int, ...]) -> list[dict]:
        return [self.records[(index, m)] for m in self.payloads]

    def neighbours(self, index: tuple[int, ...], payload: float) -> list[dict]:
        """The records of the grid neighbours of ``index`` at ``payload``."""
        return [self.records[(n, payload)] for n in self.grid.neighbours(index)]


def study_context(model: RunningRobot, options: MinTcotOptions, protocol: Any, capacity: Capacity) -> dict[str, Any]:
    """What the workers need, as plain data (the header of both logs)."""
    return {**sweep_context(model, options, protocol), "capacity": dataclasses.asdict(capacity)}


def _outcome(raw: dict, point: dict) -> dict:
    """A log record's result, or a failed record carrying the worker's error."""
    if raw["status"] == "ok":
        return raw["result"]
    return {"payload_mass": point["payload_mass"], "design": point["design"], "status": "failed",
            "message": raw["error"], "verified": False, "optimal": False, "continued_from": None,
            "stage": point["stage"], "sources": [source_key(item) for item in point.get("carried", ())]}


class _Run:
    """One study's state while it runs: its records, the logs, the executor, the counts."""

    def __init__(self, model, grid, payloads, context, log, capacity_log, executor, progress):
        self.model, self.grid, self.payloads, self.context = model, grid, payloads, context
        self.log, self.capacity_log, self.executor, self.progress = Path(log), Path(capacity_log), executor, progress
        self.records: dict = {}
        self.history: dict = {}  # every record computed for a cell
        self.capacities: dict = {}
        self.computed = self.reused = 0
        self.failed: list[dict] = []
        self.passes: list[dict] = []
        self.peak_rss_mb: float | None = None

    def evaluate(self, worker, points: list[dict], executor, description: str, follow=None,
                 total: int | None = None) -> list[dict]:
        done: SweepResult = run_sweep(worker, points, self.context,
                                      self.log if worker is design_point else self.capacity_log, executor,
                                      progress=self.progress, description=description, follow=follow, total=total)
        self.computed, self.reused = self.computed + done.computed, self.reused + done.reused
        peaks = [r["peak_rss_mb"] for r in done.records if r.get("peak_rss_mb") is not None]
        if peaks:
            self.peak_rss_mb = max(peaks + [self.peak_rss_mb or 0.0])
        self.failed.extend({"point": {k: v for k, v in r["point"].items() if k not in ("carried", "from")},
                            "error": r["error"]} for r in done.failed)
        return done.records

    def solve_cells(self, jobs: list[tuple[tuple, dict]], executor, description: str) -> list[dict]:
        """Each (cell, point) solved; every record kept in the cell's history."""
        if not jobs:
            return []
        raws = self.evaluate(design_point, [point for _, point in jobs], executor, description)
        return [self._solved(cell, raw, point) for (cell, point), raw in zip(jobs, raws)]

    def _solved(self, cell, raw: dict, point: dict) -> dict:
        """The record of ``raw`` (a log record for ``point``), kept in the cell's history."""
        record = _outcome(raw, point)
        self.history.setdefault(cell, []).append(record)
        return record

    def point(self, index, payload, sources: list[dict], stage: str, effort: str, scan: bool,
              anchor_path: bool = False) -> dict:
        design = self.grid.design(index)
        hint = _hint(self.model, sources[0], design, payload) if sources else None
        return {"design": design, "payload_mass": payload, "stage": stage, "effort": effort, "scan": scan,
                "anchor_path": anchor_path, "hint": hint, "carried": [source_item(r) for r in sources]}

    # -- stages

    def seed(self, seed: tuple[int, ...]) -> None:
        design = self.grid.design(seed)
        seed_model = self.model.with_parameters(**design)
        previous = None
        for payload in self.payloads:  # the payload sweep's own procedure, with every start of the finder
            point = self.point(seed, payload, [previous] if previous else [], "seed", Effort.ALL.value, True, True)
            point["hint"] = warm_start(seed_model, previous, payload)
            record, = self.solve_cells([((seed, payload), point)], Executor(workers=1),
                                       f"design study: seed, {payload:g} kg")
            self.records[(seed, payload)] = record
            previous = record if record.get("optimal") else previous

    def waves(self, waves: list[list[tuple[int, ...]]], seed: tuple[int, ...]) -> None:
        """Every cell beyond the seed, each from its inner neighbours' optima at its payload, started once they are
        all solved (module docs)."""
        inner = {index: [n for n in self.grid.neighbours(index) if _distance(n, seed) < _distance(index, seed)]
                 for wave in waves for index in wave}
        outer = {index: [n for n in inner if index in inner[n]] for index in inner}
        cells: dict[str, tuple] = {}

        def point_at(index, payload) -> dict:
            sources = _ranked([self.records[(n, payload)] for n in inner[index]])
            point = {**self.point(index, payload, sources, "grid", Effort.FIRST.value, True),
                     "path_solves": WAVE_PATH_SOLVES}
            cells[point_key(point)] = (index, payload)
            return point

        def follow(raw: dict) -> list[dict]:
            index, payload = cell = cells[raw["key"]]
            self.records[cell] = self._solved(cell, raw, raw["point"])
            return [point_at(n, payload) for n in outer[index]
                    if all((m, payload) in self.records for m in inner[n])]

        first = [point_at(index, payload) for index in waves[1] for payload in self.payloads] if len(waves) > 1 \
            else []
        self.evaluate(design_point, first, self.executor, "design study: grid", follow,
                      total=sum(map(len, waves[1:])) * len(self.payloads))
        order = [(index, payload) for wave in waves for index in wave for payload in self.payloads]
        self.records = {cell: self.records[cell] for cell in order}  # in wave order, whichever finished first

    def repair(self, label: str) -> None:
        """Passes of the one-answer-per-cell rule (:mod:`cargo_opt.optimisation.design_repair`) until none changes."""
        for number in range(1, MAX_REPAIR_PASSES + 1):
            adopted = self._adopt_capacity_trials()
            jobs = []
            for index in self.grid.indices():
                for payload in self.payloads:
                    cell = (index, payload)
                    record = self.records[cell]
                    axes = axis_neighbours(self.grid.values, index, lambda n, m=payload: self.records.get((n, m)))
                    if not flagged(record, axes) and not self._capacity_trial_near(index, payload):
                        continue
                    tried = {key for r in self.history.get(cell, []) for key in r.get("sources") or []}
                    source = next_source(record, self._sources(index, payload), tried)
                    if source is not None:
                        jobs.append((cell, self.point(index, payload, [source], "repair", Effort.ALL.value, False)))
            improved = 0
            for (cell, _), record in zip(jobs, self.solve_cells(jobs, self.executor,
                                                                f"design study: {label}, pass {number}")):
                improved += self._keep(cell, record)
            self.passes.append({"stage": label, "pass": number, "solved": len(jobs), "improved": improved,
                                "adopted_from_capacity": adopted})
            if not jobs:
                break

    def _sources(self, index, payload) -> list[dict]:
        """The good optima that may be carried into a cell: its neighbours' and its design's nearest capacity trial."""
        sources = [r for r in (self.records[(n, payload)] for n in self.grid.neighbours(index)) if good(r)]
        trial = self._capacity_trial_near(index, payload)
        return sources + ([trial] if trial is not None else [])

    def _capacity_trial_near(self, index, payload) -> dict | None:
        """Where the cell has no good gait but lies in the span of its design's capacity search (above the payload
        the search started from, up to the capacity): the nearest good trial.

        Below the search's start the design's own optimum there is nearer than any trial (and is not carried
        across payloads either), and a design that carries a heavy payload need not have a gait at a light one
        (the margin can exclude light payloads: docs/stability_margin.md)."""
        search = self.capacities.get(index) or {}
        if good(self.records[(index, payload)]) or search.get("capacity") is None or search["capacity"] < payload \
                or payload <= search.get("start_payload", -math.inf):
            return None
        trials = [r for r in search.get("records") or [] if good(r)]
        return min(trials, key=lambda r: abs(r["payload_mass"] - payload), default=None)

    def _adopt_capacity_trials(self) -> int:
        """Capacity trials at a study payload of their own design: the cell's answer where good and cheaper."""
        adopted = 0
        for index, search in self.capacities.items():
            for record in search.get("records") or []:
                cell = (index, record["payload_mass"])
                if cell in self.records and record is not self.records[cell]:
                    adopted += self._keep(cell, record)
        return adopted

    def _keep(self, cell, record: dict) -> int:
        """``record`` becomes the cell's answer if better (branches merged either way); 1 if it did."""
        current = self.records[cell]
        if better(record, current):
            self.records[cell] = {**record, "branches": merged_branches(record, current)}
            return 1
        self.records[cell] = {**current, "branches": merged_branches(current, record)}
        return 0

    def capacity(self, indices: list[tuple[int, ...]], description: str) -> None:
        starts = {index: max((r for r in (self.records[(index, m)] for m in self.payloads) if good(r)),
                             key=lambda r: r["payload_mass"], default=None) for index in indices}
        solvable = [index for index in indices if starts[index] is not None]
        points = [{"design": self.grid.design(index), "from": starts[index]} for index in solvable]
        for index, point, raw in zip(solvable, points, self.evaluate(capacity_point, points, self.executor,
                                                                     description)):
            self.capacities[index] = raw["result"] if raw["status"] == "ok" else {
                "design": point["design"], "capacity": None, "reached_cap": False, "active_at_capacity": [],
                "trials": [], "records": [],
                "limited_by": {"reason": f"the capacity search failed: {raw['error']}"}}
        for index in indices:
            if index not in solvable:
                self.capacities[index] = {
                    "design": self.grid.design(index), "capacity": None, "reached_cap": False,
                    "active_at_capacity": [], "trials": [], "records": [],
                    "limited_by": {"reason": "no payload of the list has a verified optimum within the stability "
                                   "margin: " + "; ".join(f"{r['payload_mass']:g} kg {r['status']}"
                                                          for r in (self.records[(index, m)] for m in self.payloads))}}

    def stale_capacities(self) -> list[tuple[int, ...]]:
        """Designs with a good payload of the list above the payload their capacity search started from."""
        stale = []
        for index, search in self.capacities.items():
            top = max((m for m in self.payloads if good(self.records[(index, m)])), default=None)
            if top is not None and (search.get("capacity") is None or top > search["capacity"]):
                stale.append(index)
        return stale


def _distance(a: Sequence[int], b: Sequence[int]) -> int:
    return sum(abs(i - j) for i, j in zip(a, b))


def _ranked(records: list[dict]) -> list[dict]:
    """The optimal records, the good ones first, each group cheapest first (the order they are carried in)."""
    optimal = [r for r in records if r and r.get("optimal") and r.get("orbit") is not None]
    return sorted(optimal, key=lambda r: (not good(r), r.get("tcot") or np.inf))


def design_study(model: RunningRobot, grid: DesignGrid, payloads: Sequence[float], options: MinTcotOptions,
                 protocol: Any, log: str | Path, capacity_log: str | Path, executor: Executor | None = None,
                 capacity: Capacity | None = None, progress: bool | None = None,
                 seed: tuple[int, ...] | None = None) -> DesignStudy:
    """Solve (or resume from the logs) every design and payload of ``model`` and every design's capacity (module
    docs). ``seed``: the grid index the continuation starts from (default: the point nearest the model's own
    parameters)."""
    spans = [s.name for s in model.parameter_specs() if s.design and s.name != PAYLOAD]
    unknown = [name for name in grid.names if name not in spans]
    if unknown:
        raise ValueError(f"{', '.join(unknown)} cannot span a design grid of {model.name} (the payload is the "
                         f"study's own axis); these can: {', '.join(spans)}")
    started = time.perf_counter()
    executor = executor or Executor()
    capacity = capacity or Capacity()
    payloads = tuple(float(m) for m in payloads)
    context = study_context(model, options, protocol, capacity)
    seed = tuple(seed) if seed is not None else grid.seed(model.parameter_values())
    run = _Run(model, grid, payloads, context, log, capacity_log, executor, progress)
    timings = {}
    run.seed(seed)
    run.waves(grid.waves(seed), seed)
    timings["grid"] = time.perf_counter() - started
    run.repair("one answer per cell")
    timings["repair"] = time.perf_counter() - started - timings["grid"]
    run.capacity(grid.indices(), "design study: payload capacity")
    run.repair("one answer per cell after the capacity searches")
    stale = run.stale_capacities()
    if stale:
        run.capacity(stale, "design study: payload capacity from a higher payload")
    timings["capacity"] = time.perf_counter() - started - timings["grid"] - timings["repair"]
    return DesignStudy(grid, payloads, seed, run.records, run.capacities, len(grid.waves(seed)), run.computed,
                       run.reused, run.failed, run.passes, timings, run.peak_rss_mb)


# --- the co-design over the grid's box ---------------------------------------------------------------

def best_design(study: DesignStudy, objective: str = Objective.MEAN.value) -> tuple[int, ...] | None:
    """The grid point with the least mean (or worst, ``objective="max"``) TCOT_min over the payloads.

    Only designs with a verified optimum within the stability margin at every
    payload compete (the designs a mean over all payloads exists for); None
    when there is none.
    """
    reduce = np.mean if Objective(objective) is Objective.MEAN else np.max
    complete = [(float(reduce([r["tcot"] for r in study.of_design(index)])), index) for index in study.grid.indices()
                if all(good(r) for r in study.of_design(index))]
    return min(complete)[1] if complete else None


def grid_co_design(study: DesignStudy, model: RunningRobot, options: MinTcotOptions, protocol: Any,
                   objective: str = Objective.MEAN.value,
                   from_best: bool = True) -> tuple[CoDesignResult, tuple[int, ...] | None]:
    """The co-design over the study's payloads within its grid's box, and the best grid design it starts from.

    The same question as the grid asks, so that the two answers compare:
    the same payloads, the same per-payload NLP ``options`` (so the same
    stability margin ``max_spectral_radius``, held by every grid optimum and
    by every co-designed gait), the design bounded by the grid's least and
    largest value of each axis (a default co-design parameter that is no
    axis held at the model's value). The joint NLP starts from
    the optima of :func:`best_design` (so, unless IPOPT fails, its objective
    is no higher than that design's), from the paper's design when no grid
    design is verified at every payload, or with ``from_best=False`` (the
    co-design as it runs on its own, for a benchmark against the grid).
    """
    grid = study.grid
    values = model.parameter_values()
    bounds = {name: (float(values[name]),) * 2 for name in model.design_bounds()}
    bounds.update({name: (axis[0], axis[-1]) for name, axis in zip(grid.names, grid.values)})
    best = best_design(study, objective)
    start = None
    if best is not None and from_best:
        design = {**{name: low for name, (low, _) in bounds.items()}, **grid.design(best)}
        at = model.with_parameters(**design)
        start = (design, [(OrbitGuess.from_record(r["orbit"]),
                           at.parameter_vector(payload_mass=r["payload_mass"], **r["actuation"]))
                          for r in study.of_design(best)])
    result = co_design(model, CoDesignOptions(study.payloads, objective, bounds, options), protocol, start)
    return result, best
