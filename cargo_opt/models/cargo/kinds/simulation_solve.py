"""Solving a ``simulation`` problem: the run, its record, its tables, figures and animation (the kind's keys:
:mod:`cargo_opt.models.cargo.kinds.simulation`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from cargo_opt.models.cargo.kinds.simulation import protocol_run
from cargo_opt.models.cargo.paper.animation import animate_run
from cargo_opt.models.cargo.paper.run_figures import plot_run
from cargo_opt.models.cargo.paper.run_summary import RunSummary, run_text, write_cycles_csv, write_steps_csv
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.markdown import Check
from cargo_opt.report.records import ResultRecord, quantity


@dataclass(frozen=True)
class SimulationRecord(ResultRecord):
    """The ``simulation`` kind's result: the run's summary, the protocol it ran, the cycles animated."""

    KIND: ClassVar[str] = "simulation"

    run: RunSummary
    protocol: dict[str, Any]  # the problem's validated protocol section (cycles, analysed, tolerances)
    animated_cycles: float = quantity("", "torque cycles animated in run.gif (0: none)")


def solve(problem: Problem, directory: Path) -> Solved:
    """Run the protocol once and write the result, the per-step and the per-cycle tables."""
    data = problem.data
    started = time.perf_counter()
    model, protocol, result = protocol_run(problem, keep_simulation=True)
    computed = time.perf_counter()
    files = [write_steps_csv(result, directory / "steps.csv"), write_cycles_csv(result, directory / "cycles.csv")]
    files += plot_run(result, model, directory, data["outputs"]["formats"])
    animation = data["animation"]
    if animation["cycles"] > 0:
        files.append(animate_run(result, model, directory / "run.gif", animation["cycles"], animation["fps"],
                                 slowdown=animation["slowdown"]))
    checks = [Check("the simulation ran to the end", result.classification != "failed", result.reason
                    if result.classification == "failed" else f"{protocol.cycles} torque cycles")]
    record = SimulationRecord(RunSummary(**result.as_dict()), dict(data["protocol"]), animation["cycles"])
    return Solved(summary="  " + run_text(result, protocol), files=tuple(files), checks=tuple(checks), record=record,
                  timings={"model_and_run": computed - started, "tables_and_figures": time.perf_counter() - computed})
