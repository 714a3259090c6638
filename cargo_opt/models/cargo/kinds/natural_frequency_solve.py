"""Solving a ``natural_frequency`` problem: the payload table, its CSV, figure and check (the kind's keys:
:mod:`cargo_opt.models.cargo.kinds.natural_frequency`)."""

from __future__ import annotations

import time
from pathlib import Path

from cargo_opt.models.cargo.kinds.keys import cargo_parameters
from cargo_opt.models.cargo.paper.natural_frequency import NaturalFrequencyRecord, payload_sweep
from cargo_opt.models.cargo.paper.natural_frequency_figures import (plot_natural_frequency, summary_table,
                                                                     write_table_csv)
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.markdown import Check

#: The passive swing is a small-amplitude oscillation: it should run at the linearised hip frequency.
SWING_AGREEMENT = 0.02


def solve(problem: Problem, directory: Path) -> Solved:
    """Compute the payload table and write its CSV and figure into ``directory``."""
    started = time.perf_counter()
    record = NaturalFrequencyRecord.of(payload_sweep(cargo_parameters(problem), problem.data["payloads"]))
    computed = time.perf_counter()
    files = [write_table_csv(record, directory / "table.csv"),
             *plot_natural_frequency(record, directory / "natural_frequency", problem.data["outputs"]["formats"])]
    worst = max(record.rows, key=lambda row: abs(row.passive_swing / row.linearised - 1))
    deviation = abs(worst.passive_swing / worst.linearised - 1)
    checks = [Check(f"the simulated passive swing agrees with the linearised hip mode to {SWING_AGREEMENT:.0%}",
                    deviation <= SWING_AGREEMENT,
                    f"largest deviation {deviation:.2%} at {worst.payload_mass:g} kg")]
    return Solved(summary=summary_table(record), files=tuple(files), checks=tuple(checks), record=record,
                  timings={"analysis": computed - started, "table_and_figures": time.perf_counter() - computed})
