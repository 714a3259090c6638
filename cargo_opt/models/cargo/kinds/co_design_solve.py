"""Solving a ``co_design`` problem: the co-design's options, its checks, and its record, table and figure (the
kind's keys: :mod:`cargo_opt.models.cargo.kinds.co_design`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from cargo_opt.models.cargo.kinds.co_design import design_bounds
from cargo_opt.models.cargo.kinds.co_design_report import plot_tcot, summary_text, write_table_csv
from cargo_opt.models.cargo.kinds.design_records import CoDesignRecord
from cargo_opt.models.cargo.kinds.design_robustness import measure_gaits
from cargo_opt.models.cargo.kinds.min_tcot import kind_model, options_of
from cargo_opt.models.cargo.kinds.scenario_keys import scenario_options
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.optimisation.co_design import CoDesignOptions, co_design, no_higher
from cargo_opt.optimisation.design_options import PAYLOADS as DEFAULT_PAYLOADS
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.markdown import Check


def co_design_checks(record: CoDesignRecord) -> list[Check]:
    """The joint NLP solved, its objective no higher than the baseline's, and every gait verified."""
    optimal = record.status == "optimal"
    checks = [Check("co-design NLP solved (IPOPT optimal, every gait re-solved as a consistent orbit)", optimal,
                    record.message)]
    if optimal:
        checks.append(Check("co-designed objective no higher than at the paper's design",
                            no_higher(record.objective, record.baseline_objective),
                            f"{record.objective:.6g} against {record.baseline_objective:.6g}"))
        for row in record.payloads:
            reasons = "; ".join((row["verification"] or {}).get("reasons") or [])
            checks.append(Check(f"{row['payload']:g} kg: the co-designed gait is verified by simulation",
                                row["verified"], reasons or "settles onto the orbit, TCOT agrees"))
    return checks


def co_design_options(data: dict[str, Any]) -> CoDesignOptions:
    """The :class:`CoDesignOptions` of a validated co-design problem (with scenarios: robust gaits)."""
    return CoDesignOptions(payloads=tuple(data["payloads"] or DEFAULT_PAYLOADS), objective=data["objective"],
                           bounds=design_bounds(data), nlp=options_of(data),
                           scenarios=scenario_options(data["optimisation"]))


def solve(problem: Problem, directory: Path) -> Solved:
    """The co-design: result.json, table.csv and the TCOT figure (the solve adds the reports); with a
    ``robustness:`` section the margins of the co-designed and the paper's design's gaits."""
    data = problem.data
    started = time.perf_counter()
    model = kind_model(problem)
    result = co_design(model, co_design_options(data), Protocol(**data["protocol"]))
    spec = data["robustness"]
    robust = None if not spec["payloads"] or result.status != "optimal" else {
        "settings": spec, "co_designed": measure_gaits(model, result.gaits, result.design, spec),
        "paper_design": measure_gaits(model, result.baseline_gaits, {}, spec)}
    record = CoDesignRecord.of({**result.as_dict(), "robustness": robust})
    computed = time.perf_counter()
    figures = plot_tcot(record, directory, data["outputs"]["formats"]) if record.payloads else ()
    files = [write_table_csv(record, directory / "table.csv"), *figures]
    return Solved(summary=summary_text(record), files=tuple(files), checks=tuple(co_design_checks(record)),
                  record=record, timings={"co_design": computed - started, "files": time.perf_counter() - computed})
