"""Problem kind ``natural_frequency``: Eq. 17 and the linearised model against payload (Fig. 8).

Keys (besides ``description``, ``model``, ``outputs``): ``payloads``, a
list of payload masses [kg] or a ``{start, stop, step}`` range. Writes
``table.csv``, ``result.json`` (numbers and provenance),
``natural_frequency.<format>`` and ``report.md`` into the output folder.
"""

from __future__ import annotations

import time
from pathlib import Path

from cargo_opt.analysis.natural_frequency import COLUMNS, payload_sweep
from cargo_opt.problems.common import PAYLOADS
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.provenance import provenance, provenance_lines
from cargo_opt.problems.registry import ProblemKind, Solved, register
from cargo_opt.problems.schema import Key
from cargo_opt.report.jsonfile import write_json
from cargo_opt.report.natural_frequency import plot_natural_frequency, report_markdown, summary_table, write_table_csv


def solve(problem: Problem, directory: Path) -> Solved:
    """Compute the payload table and write every output file into ``directory``."""
    started = time.perf_counter()
    analyses = payload_sweep(problem.parameters, problem.data["payloads"])
    computed = time.perf_counter()
    files = [write_table_csv(analyses, directory / "table.csv")]
    figures = plot_natural_frequency(analyses, directory / "natural_frequency", problem.data["outputs"]["formats"])
    files += figures
    record = provenance(problem, {"analysis": computed - started, "table_and_figures": time.perf_counter() - computed})
    files.append(write_json(directory / "result.json", {
        "kind": problem.kind.name,
        "columns": [{"name": c.name, "unit": c.unit, "description": c.description} for c in COLUMNS],
        "rows": [a.row() for a in analyses],
        "provenance": record,
    }))
    embedded = next((f.name for f in figures if f.suffix in (".png", ".svg")), None)
    report = report_markdown(f"Natural frequency against payload ({problem.file.name})", problem.description, analyses, embedded,
                             provenance_lines(record))
    report_path = directory / "report.md"
    report_path.write_text(report, encoding="utf-8")
    files.append(report_path)
    return Solved(summary=summary_table(analyses), files=tuple(files))


KIND = register(ProblemKind(
    name="natural_frequency",
    summary="natural frequency of the standing robot against payload: Eq. 17 and the linearised model (Fig. 8)",
    keys={"payloads": Key(PAYLOADS, "payload masses to analyse [kg]")},
    solve=solve,
))
