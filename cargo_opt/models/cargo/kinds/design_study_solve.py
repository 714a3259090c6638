"""Running a ``design_study`` problem: the study (resumable), its co-design step and robustness, its record,
checks, tables and figures (the kind's keys: :mod:`cargo_opt.models.cargo.kinds.design_study`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from cargo_opt.models.cargo import CargoParameters
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.optimisation.co_design import no_higher
from cargo_opt.optimisation.design_capacity import Capacity
from cargo_opt.optimisation.design_grid import DesignGrid
from cargo_opt.optimisation.design_options import PAYLOADS as DEFAULT_PAYLOADS, Objective
from cargo_opt.optimisation.design_study import DesignStudy, design_study, grid_co_design
from cargo_opt.optimisation.design_tables import design_row, pareto_front
from cargo_opt.models.cargo.kinds.co_design_solve import co_design_checks
from cargo_opt.models.cargo.kinds.design_study import DEFAULT_FACTORS, NO_CO_DESIGN
from cargo_opt.models.cargo.kinds.keys import cargo_parameters
from cargo_opt.problems.common import executor_of, refuse_earlier_log
from cargo_opt.problems.loader import Problem
from cargo_opt.models.cargo.kinds.min_tcot import kind_model, options_of
from cargo_opt.problems.registry import Solved
from cargo_opt.models.cargo.kinds.co_design_report import headline
from cargo_opt.models.cargo.kinds.design_study_report import (plot_capacity_map, plot_tcot_maps, summary_text, units,
                                                              write_designs_csv, write_points_csv, write_study_npz)
from cargo_opt.models.cargo.kinds.design_records import CoDesignRecord, DesignStudyRecord
from cargo_opt.models.cargo.kinds.design_robustness import ROBUSTNESS_LOG, flat_columns, measure_gaits, measure_study
from cargo_opt.models.cargo.kinds.robustness_tradeoffs import plot_tcot_against_margin, tradeoffs
from cargo_opt.report.markdown import Check

LOG_NAME = "design_study.jsonl"
#: The axes of the report page's maps (always in result.json's grid, as one value when not a grid axis).
MAP_AXES = ("spring_stiffness", "foot_radius")
CAPACITY_LOG_NAME = "capacity.jsonl"
#: The per-payload quantities of the best grid design's rows beside the co-design's (the co-design page's keys).
BEST_GRID_KEYS = ("payload", "tcot", "speed", "amplitude", "frequency", "spectral_radius", "verified",
                  "protocol_passes")


def study_grid(problem: Problem) -> DesignGrid:
    """The problem's design grid (its given axes, or the default around the model's parameters)."""
    axes = problem.data["grid"]
    if not axes:
        return DesignGrid.around(cargo_parameters(problem).as_dict(), DEFAULT_FACTORS)
    return DesignGrid(tuple(axes), tuple(tuple(axes[name]) for name in axes))


def solve(problem: Problem, directory: Path, resume: bool = False) -> Solved:
    """Run (or resume) the study and write its files into ``directory`` (the solve adds the reports)."""
    data = problem.data
    log, capacity_log = directory / LOG_NAME, directory / CAPACITY_LOG_NAME
    refuse_earlier_log(log, resume, "points")
    grid = study_grid(problem)
    payloads = data["payloads"] or list(DEFAULT_PAYLOADS)
    executor = executor_of(data["execution"])
    parameters = cargo_parameters(problem)
    model = kind_model(problem)
    study = design_study(model, grid, payloads, options_of(data), Protocol(**data["protocol"]), log, capacity_log,
                         executor, Capacity(**data["capacity"]))
    grid_done = time.perf_counter()
    objective = data["co_design"]["objective"]
    co_designed = None if objective == NO_CO_DESIGN else grid_co_design(
        study, model, options_of(data), Protocol(**data["protocol"]), objective)
    computed = time.perf_counter()
    # the page's maps span spring stiffness x foot radius: one left out of the grid is its one fixed value
    fixed = {n: parameters.as_dict()[n] for n in MAP_AXES if n not in grid.names}
    designs = [{**fixed, **design_row(study, index, model.limits)} for index in grid.indices()]
    formats = data["outputs"]["formats"]
    figures = (*plot_tcot_maps(study, parameters, directory, formats),
               *plot_capacity_map(study, designs, parameters, directory, formats))
    robust_spec = data["robustness"]
    columns = flat_columns(robust_spec) if robust_spec["payloads"] else {}
    robust = None
    if robust_spec["payloads"]:
        paper = _paper_design(grid, parameters)
        robust = _robustness(model, study, designs, None if co_designed is None else co_designed[0], robust_spec,
                             paper, directory, executor, tuple(columns))
        figures += plot_tcot_against_margin(designs, paper, robust["co_design"],
                                            robust_spec, robust["fronts"], directory / "tcot_against_margin", formats)
    robust_done = time.perf_counter()
    files = [log, capacity_log, *([directory / ROBUSTNESS_LOG] if robust is not None else []),
             write_points_csv(designs, grid.names, directory / "points.csv", tuple(columns)),
             write_designs_csv(designs, grid.names, directory / "designs.csv"),
             write_study_npz(study, designs, directory / "design_study.npz"), *figures]
    points = len(designs) * len(study.payloads)
    checks = [Check("every design and payload was computed", not study.failed,
                    f"{len(study.failed)} points failed" if study.failed else f"{points} points, {len(designs)} "
                    "capacity searches")]
    if robust is not None:
        failed = [", ".join(f"{n} = {d[n]:g}" for n in grid.names) + f", {row['payload']:g} kg" for d in designs
                  for row in d["payloads"] if "failure" in (row.get("robustness") or {})]
        checks.append(Check("robustness: every good optimum at the asked payloads measured", not failed,
                            "its orbit did not converge again at " + "; ".join(failed) if failed else
                            f"{robust['measured']} optima and {len(robust['co_design'])} co-designed gaits"))
    best = _best(designs, grid.names)
    entry = None if co_designed is None else _co_design_entry(*co_designed, study, designs, computed - grid_done)
    if entry is not None:
        checks += co_design_checks(entry)
        if entry.best_grid_objective is not None and entry.status == "optimal":
            checks.append(Check("co-designed objective no higher than the best grid design's (same payloads, box and "
                                "stability margin)", no_higher(entry.objective, entry.best_grid_objective),
                                f"{entry.objective:.6g} against {entry.best_grid_objective:.6g}"))
    record = DesignStudyRecord(
        grid={**{n: [v] for n, v in fixed.items()}, **{n: list(v) for n, v in zip(grid.names, grid.values)},
                 "payloads": list(study.payloads),
                 "parameters": [{"name": n, "unit": units()[n], "values": list(v)} for n, v in zip(grid.names,
                                                                                                grid.values)],
                 "shape": list(grid.shape), "seed": grid.design(study.seed), "seed_index": list(study.seed)},
        paper_design=_paper_design(grid, parameters),
        co_design=entry,
        designs=designs,
        pareto={"capacity": pareto_front(designs, "capacity"), "speed": pareto_front(designs, "mean_speed")},
        best=best,
        robustness=robust,
        sweep={"points": points, "computed": study.computed, "reused": study.reused, "waves": study.waves,
               "failed": study.failed, "executor": executor.describe(), "logs": [LOG_NAME, CAPACITY_LOG_NAME],
               "worker_peak_rss_mb": study.worker_peak_rss_mb},
        quantity_units={**units(), **columns})
    summary = summary_text(designs, grid.names, best) + ("" if entry is None else "\n  " + headline(entry))
    return Solved(summary=summary, files=tuple(files), checks=tuple(checks), record=record,
                  timings={**{f"study_{k}": v for k, v in study.timings.items()}, "co_design": computed - grid_done,
                           "robustness": robust_done - computed,
                           "files_and_figures": time.perf_counter() - robust_done})


def _robustness(model, study: DesignStudy, designs: list[dict], co_designed, spec: dict[str, Any],
                paper: dict[str, float], directory: Path, executor, columns: tuple[str, ...]) -> dict[str, Any]:
    """result.json's ``robustness``: the study's good optima measured into ``designs`` (logged), the co-design's
    verified gaits (``co_designed``: its result, or None), and the trade-off's fronts and compared robots."""
    measured = measure_study(model, study, designs, spec, directory / ROBUSTNESS_LOG, executor)
    gaits = [] if co_designed is None else measure_gaits(model, co_designed.gaits, co_designed.design, spec)
    return {"settings": spec, "measured": measured, "co_design": gaits,
            **tradeoffs(designs, paper, None if co_designed is None else co_designed.design, gaits, spec, columns)}


def _co_design_entry(result, best: tuple[int, ...] | None, study: DesignStudy, designs: list[dict],
                     wall_time: float) -> CoDesignRecord:
    """result.json's ``co_design``: the co-design's record, where it started, its wall time [s] and the best grid
    design (its parameters, objective and per-payload rows in the co-design's keys) beside it."""
    row = None if best is None else designs[study.grid.indices().index(best)]
    reduce = "mean_tcot" if result.objective_kind == Objective.MEAN.value else "worst_tcot"
    return CoDesignRecord.of({
        **result.as_dict(), "start": "paper's design" if best is None else "best grid design", "wall_time": wall_time,
        "best_grid_design": None if best is None else study.grid.design(best),
        "best_grid_objective": None if row is None else row[reduce],
        "best_grid_payloads": [] if row is None else [{k: r[k] for k in BEST_GRID_KEYS} for r in row["payloads"]]})


def _paper_design(grid: DesignGrid, parameters: CargoParameters) -> dict[str, float]:
    """The model's own values of the grid's parameters and the map axes (Table I unless overridden)."""
    values = parameters.as_dict()
    return {name: values[name] for name in dict.fromkeys((*MAP_AXES, *grid.names))}


def _best(designs: list[dict], names) -> dict[str, Any]:
    """The designs with the least mean and the least worst TCOT_min over the payloads, and the largest capacity."""
    def pick(key: str, better) -> dict | None:
        chosen = better((d for d in designs if d[key] is not None), key=lambda d: d[key], default=None)
        return None if chosen is None else {k: chosen[k] for k in (*names, "mean_tcot", "worst_tcot", "capacity")}

    return {"mean": pick("mean_tcot", min), "worst": pick("worst_tcot", min), "capacity": pick("capacity", max)}
