"""Problem kind ``simulation``: one run of the paper's protocol at one (payload, A, f) (e.g. Fig. 4).

Keys (besides ``description``, ``model``, ``outputs``, ``quick``):
``payload`` [kg], ``amplitude`` [N m], ``frequency`` [Hz] of the hip torque
T = A·sin(2π f t), and the ``protocol`` section (cycles, analysed cycles,
clearance, tolerances). Writes ``result.json`` (classification, reason,
summary metrics with units, provenance), ``steps.csv`` (per-step metrics of
the analysed steps) and ``cycles.csv`` (per-cycle metrics of every cycle).
"""

from __future__ import annotations

import time
from pathlib import Path

from cargo_opt.analysis.model_cache import cargo_model
from cargo_opt.analysis.protocol import Protocol, run
from cargo_opt.problems.common import AMPLITUDE, FREQUENCY, PAYLOAD_MASS, PROTOCOL
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.provenance import provenance
from cargo_opt.problems.registry import ProblemKind, Solved, register
from cargo_opt.problems.schema import Key
from cargo_opt.report.jsonfile import write_json
from cargo_opt.report.run_summary import run_text, units_of, write_cycles_csv, write_steps_csv


def solve(problem: Problem, directory: Path) -> Solved:
    """Run the protocol once and write the result, the per-step and the per-cycle tables."""
    data = problem.data
    started = time.perf_counter()
    model = cargo_model(problem.parameters.as_dict())
    protocol = Protocol(**data["protocol"])
    result = run(model, data["payload"], data["amplitude"], data["frequency"], protocol)
    computed = time.perf_counter()
    files = [write_steps_csv(result, directory / "steps.csv"), write_cycles_csv(result, directory / "cycles.csv")]
    summary = result.as_dict()
    files.append(write_json(directory / "result.json", {
        "kind": problem.kind.name,
        "run": summary,
        "units": units_of(summary),
        "provenance": provenance(problem, {"model_and_run": computed - started,
                                           "tables": time.perf_counter() - computed}),
    }))
    return Solved(summary="  " + run_text(result, protocol), files=tuple(files))


KIND = register(ProblemKind(
    name="simulation",
    summary="one run of the paper's protocol: classification, summary, per-step and per-cycle metrics (Fig. 4)",
    keys={
        "payload": Key(PAYLOAD_MASS, "payload mass m_pl [kg]"),
        "amplitude": Key(AMPLITUDE, "hip torque amplitude A_hip"),
        "frequency": Key(FREQUENCY, "hip torque frequency f_hip"),
        "protocol": Key(PROTOCOL, "the paper's running protocol (Section III-D)", default=None),
    },
    solve=solve,
))
