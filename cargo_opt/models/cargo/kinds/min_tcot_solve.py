"""Solving ``min_tcot`` and ``payload_sweep`` problems: the optimum at one payload (or the robust gait) or at
each payload, their records, checks, tables and figure (the kinds' keys:
:mod:`cargo_opt.models.cargo.kinds.min_tcot`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar
from pathlib import Path

from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.payload_sweep import PAYLOADS as DEFAULT_PAYLOADS, payload_sweep
from cargo_opt.optimisation.scenarios import robust_optimum
from cargo_opt.models.cargo.kinds.min_tcot import kind_model, options_of
from cargo_opt.models.cargo.kinds.min_tcot_report import (OPTIMUM_UNITS, ROBUST_UNITS, plot_payload_sweep, robust_text,
                                                          search_text, summary_text, write_table_csv)
from cargo_opt.models.cargo.kinds.scenario_keys import scenario_options
from cargo_opt.problems.common import refuse_earlier_log
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.records import ResultRecord, quantity
from cargo_opt.report.markdown import Check

LOG_NAME = "sweep.jsonl"


def _checks(records: list[dict], verification_is_a_check: bool) -> list[Check]:
    """Per payload: the optimum found (IPOPT, re-solved orbit); for a single payload also its verification.

    A payload sweep reports an unverified optimum (the protocol from
    standstill does not settle onto it in its 50 cycles, or settles
    elsewhere) as a flag on that payload in every table, figure and report,
    not as a failed solve: the optimisation itself succeeded. For one
    payload (``min_tcot``, ``cargo-opt min-tcot``) the verified optimum is
    the answer asked for, so there it is a check.
    """
    checks = []
    for r in records:
        label = f"{r['payload_mass']:g} kg: optimum found (IPOPT optimal, orbit re-solved and consistent)"
        checks.append(Check(label, bool(r.get("optimal")), r["message"] if not r.get("optimal") else
                            f"TCOT {r['tcot']:.5f}, {r['ipopt']['iterations']} IPOPT iterations"))
        if verification_is_a_check and r.get("optimal"):
            long = r["verification"]["long_run"]
            detail = r["message"] if not r.get("verified") else (
                f"{long['cycles']}-cycle run's TCOT within {long['tcot_error'] * 100:.3f} %, "
                f"state deviation {long['state_deviation']:.1e}; the paper's protocol "
                + ("passes" if r["protocol_passes"] else "fails"))
            checks.append(Check(f"{r['payload_mass']:g} kg: verified by a run from standstill",
                                bool(r.get("verified")), detail))
    return checks


def robust_checks(robust: dict) -> list[Check]:
    """The robust NLP solved, and every scenario's gait verified by a run from standstill at its conditions."""
    checks = [Check("robust gait found (IPOPT optimal, every scenario's orbit re-solved)",
                    robust["status"] == "optimal", robust["message"])]
    for s in robust["scenarios"]:
        conditions = ", ".join(f"{name} {value:g}" for name, value in s["conditions"].items())
        checks.append(Check(f"scenario {conditions}: verified by a run from standstill", bool(s["verified"]),
                            f"TCOT {s['tcot']:.5f}" if s["verified"] else
                            "; ".join((s["verification"] or {}).get("reasons") or [s["orbit"]])))
    return checks


@dataclass(frozen=True)
class MinTcotRecord(ResultRecord):
    """The ``min_tcot`` kind's result: the optimum at one payload
    (:meth:`~cargo_opt.optimisation.optimum.PayloadOptimum.as_dict`: the gait, its verification, IPOPT's
    statistics, the search)."""

    KIND: ClassVar[str] = "min_tcot"

    optimum: dict[str, Any] = quantity(OPTIMUM_UNITS)
    #: With scenarios, the robust gait (:meth:`~cargo_opt.optimisation.scenarios.RobustResult.as_dict` but its
    #: ``nominal``, which is ``optimum``); None without.
    robust: dict[str, Any] | None = quantity(ROBUST_UNITS, default=None)


@dataclass(frozen=True)
class PayloadSweepRecord(ResultRecord):
    """The ``payload_sweep`` kind's result: the optimum at every payload (rows as :class:`MinTcotRecord`'s
    ``optimum``), the largest payload with a verified, stable gait, and the log's bookkeeping."""

    KIND: ClassVar[str] = "payload_sweep"

    rows: list[dict[str, Any]] = quantity(OPTIMUM_UNITS)
    largest_payload_with_verified_stable_gait: float | None = quantity("kg")
    computed: int = quantity("", "payloads solved by this solve")
    reused: int = quantity("", "payloads read back from the log")
    log: str = quantity(None, "the sweep's log file")


def solve_one(problem: Problem, directory: Path) -> Solved:
    """The optimum at one payload, or with scenarios the robust gait beside it: result.json and table.csv (the
    solve adds the reports)."""
    data = problem.data
    started = time.perf_counter()
    model, options, protocol = kind_model(problem), options_of(data), Protocol(**data["protocol"])
    scenarios = scenario_options(data["optimisation"])
    if scenarios is None:
        record = MinTcotRecord(find_optimum(model, data["payload"], options, protocol).as_dict())
        checks = _checks([record.optimum], verification_is_a_check=True)
        summary = summary_text([record.optimum]) + f"\n  {record.optimum['message']}\n" + search_text(record.optimum)
    else:
        robust = robust_optimum(model, data["payload"], scenarios, options, protocol).as_dict()
        record = MinTcotRecord(robust.pop("nominal"), robust=robust)
        checks = robust_checks(robust)
        summary = robust_text(robust)
    computed = time.perf_counter()
    files = [write_table_csv([record.optimum], directory / "table.csv")]
    return Solved(summary=summary, files=tuple(files), checks=tuple(checks), record=record,
                  timings={"optimisation": computed - started, "files": time.perf_counter() - computed})


def solve_sweep(problem: Problem, directory: Path, resume: bool = False) -> Solved:
    """The optimum at every payload (resumable): log, table, figure, result.json (the solve adds the reports)."""
    data = problem.data
    log = directory / LOG_NAME
    refuse_earlier_log(log, resume, "payloads")
    started = time.perf_counter()
    payloads = data["payloads"] or list(DEFAULT_PAYLOADS)
    sweep = payload_sweep(kind_model(problem), payloads, options_of(data), Protocol(**data["protocol"]), log)
    computed = time.perf_counter()
    records = sweep.records
    formats = data["outputs"]["formats"]
    figures = plot_payload_sweep(records, directory, formats)
    files = [log, write_table_csv(records, directory / "table.csv"), *figures]
    checks = _checks(records, verification_is_a_check=False)
    largest = sweep.largest_payload()
    record = PayloadSweepRecord(rows=records, largest_payload_with_verified_stable_gait=largest,
                                computed=sweep.computed, reused=sweep.reused, log=LOG_NAME)
    conclusion = ("largest payload with a verified, stable minimum-TCOT gait: "
                  + (f"{largest:g} kg" if largest is not None else "none"))
    return Solved(summary=summary_text(records) + f"\n  {conclusion}", files=tuple(files), checks=tuple(checks),
                  record=record, timings={"sweep": computed - started,
                                          "files_and_figures": time.perf_counter() - computed})
