"""Solving a ``running_map`` problem: the map's runs (resumable), its record, checks, tables and figures (the kind's
keys: :mod:`cargo_opt.models.cargo.kinds.running_map`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from cargo_opt.models.cargo.kinds.keys import cargo_parameters
from cargo_opt.models.cargo.kinds.running_map import PAPER_GRID
from cargo_opt.models.cargo.paper.maps import plot_running_map
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.models.cargo.paper.run_summary import units_of
from cargo_opt.models.cargo.paper.running_map import MapGrid, centred_frequencies, frequency_centre, running_map
from cargo_opt.models.cargo.paper.running_map_figures import summary_text, write_map_csv, write_map_npz
from cargo_opt.problems.common import executor_of, refuse_earlier_log
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.markdown import Check
from cargo_opt.report.records import ResultRecord, quantity, unit_table

#: The resumable log in the output folder.
LOG_NAME = "map.jsonl"


@dataclass(frozen=True)
class MapGridRecord(ResultRecord):
    """The map's grid of hip torque amplitudes and frequencies (sorted, without repeats)."""

    amplitudes: list[float] = quantity("N m")
    frequencies: list[float] = quantity("Hz")
    centre: float | None = quantity("Hz", "the frequency a centred grid is centred on (None: listed)")


@dataclass(frozen=True)
class RunningMapRecord(ResultRecord):
    """The ``running_map`` kind's result: the grid, the protocol, the runs per motion pattern and the paper's
    numbers (:meth:`~cargo_opt.models.cargo.paper.running_map.RunningMap.summary`), the sweep's bookkeeping."""

    KIND: ClassVar[str] = "running_map"

    payload_mass: float = quantity("kg")
    grid: MapGridRecord
    protocol: dict[str, Any]  # the problem's validated protocol section
    summary: dict[str, Any] = quantity(units_from="run_units")
    sweep: dict[str, Any]  # runs, computed, reused, failed points, executor, log file
    run_units: dict[str, str] = unit_table()


def map_grid(problem: Problem) -> tuple[MapGrid, float | None]:
    """The grid of the problem (sorted, without repeats) and the frequency it is centred on [Hz], if any."""
    spec = problem.data["grid"] or PAPER_GRID
    frequencies, centre = spec["frequencies"], None
    if isinstance(frequencies, dict):
        centre = frequency_centre(cargo_parameters(problem), problem.data["payload"], frequencies["centre"])
        frequencies = centred_frequencies(centre, frequencies["half_width"], frequencies["step"])
    return MapGrid(tuple(sorted(set(spec["amplitudes"]))), tuple(sorted(set(frequencies)))), centre


def solve(problem: Problem, directory: Path, resume: bool = False) -> Solved:
    """Run (or resume) the map and write every output file into ``directory``."""
    data = problem.data
    log = directory / LOG_NAME
    refuse_earlier_log(log, resume, "runs")
    grid, centre = map_grid(problem)
    protocol = Protocol(**data["protocol"])
    executor = executor_of(data["execution"])
    started = time.perf_counter()
    result = running_map(cargo_parameters(problem), data["payload"], grid, protocol, log, executor, centre=centre)
    computed = time.perf_counter()
    formats = data["outputs"]["formats"]
    figures = plot_running_map(result, directory, formats)
    files = [log, write_map_csv(result, directory / "map.csv"), write_map_npz(result, directory / "map.npz"),
             *figures]
    sweep = result.sweep
    failed_runs = [r["result"] for r in sweep.records
                   if r["status"] == "ok" and r["result"]["classification"] == "failed"]
    first = failed_runs[0] if failed_runs else None
    checks = [Check("every grid point was computed", not sweep.failed,
                    f"{len(sweep.failed)} of {len(sweep.records)} points failed" if sweep.failed
                    else f"{len(sweep.records)} points"),
              # as `simulate` exits 3 for a failed run: an integrator that gave up is no point of the map
              Check("every run ran to the end (no simulation failed)", not failed_runs,
                    f"{len(failed_runs)} runs failed, the first at A = {first['amplitude']:g} N m, f = "
                    f"{first['frequency']:g} Hz: {first['reason']}" if first else "no run failed")]
    record = RunningMapRecord(
        payload_mass=result.payload_mass, grid=MapGridRecord(list(grid.amplitudes), list(grid.frequencies),
                                                             result.centre),
        protocol=dict(data["protocol"]), summary=result.summary(),
        sweep={"runs": len(sweep.records), "computed": sweep.computed, "reused": sweep.reused,
               "failed": [{"point": r["point"], "error": r["error"]} for r in sweep.failed],
               "executor": executor.describe(), "log": LOG_NAME},
        run_units=units_of(("payload_mass", "amplitude", "frequency", *result.metric_names)))
    return Solved(summary=summary_text(result), files=tuple(files), checks=tuple(checks), record=record,
                  timings={"map": computed - started, "files_and_figures": time.perf_counter() - computed})
