"""Solving a ``continuation`` problem: the starting gait, the branch towards each target, its checks,
``branch.csv``/``branch.npz`` and the figures (the kind's keys: :mod:`cargo_opt.problems.continuation`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from dataclasses import dataclass
from typing import Any, ClassVar

from tqdm import tqdm

from cargo_opt.analysis.gait import Gait
from cargo_opt.hybrid.casadi_errors import last_line
from cargo_opt.hybrid.continuation import Branch, BranchPoint, continue_orbit
from cargo_opt.hybrid.continuation_options import CONTINUATION_SETTINGS, ContinuationOptions
from cargo_opt.problems.continuation import parameter_spec, parameter_unit
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.orbit_solve import (find_problem_gait, gait_title, operating_point, orbit_checks,
                                            shooting_options)
from cargo_opt.problems.registry import Solved
from cargo_opt.problems.schema import settings_values
from cargo_opt.report.arrays import write_npz
from cargo_opt.report.bifurcation import branch_panels, plot_bifurcation, plot_branch_moduli, plot_branch_plane
from cargo_opt.report.branch_summary import (Branches, BranchRun, branch_arrays, branch_text, direction_record,
                                             write_branch_csv)
from cargo_opt.report.markdown import Check
from cargo_opt.report.orbit_summary import GaitRecord, gait_text
from cargo_opt.robots.interface import RobotModel


def start_value(problem: Problem) -> float:
    """The continued parameter's value at the starting gait (the model's parameters, or the robot's own)."""
    return float(parameter_spec(problem.data).default)


# --------------------------------------------------------------------------- running the directions


def _progress_bar(start: float, target: float, unit: str, name: str):
    """A bar on stderr (terminals only) of the distance covered towards ``target``, with points and value."""
    total = abs(target - start)
    bar = tqdm(total=total, desc=f"continuation to {target:g} {unit}".rstrip(), file=sys.stderr,
               disable=not sys.stderr.isatty(), dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}]{postfix}")
    points: list[BranchPoint] = []

    def progress(point: BranchPoint) -> None:
        points.append(point)
        bar.n = min(abs(point.parameter - start), total)
        bar.set_postfix_str(f"{len(points)} points, {name} = {point.parameter:.6g}")

    return bar, points, progress


def run_direction(model: RobotModel, gait: Gait, problem: Problem, target: float,
                  options: ContinuationOptions) -> BranchRun:
    """The branch from the starting gait towards ``target``, with each point's exact metrics.

    A CasADi failure inside the continuation ends the direction with status
    ``"failed"`` and the points accepted before it.
    """
    name, unit = problem.data["parameter"], parameter_unit(problem.data)
    bar, points, progress = _progress_bar(start_value(problem), target, unit, name)
    try:
        branch = continue_orbit(model.system, gait.orbit, name, target, options, progress=progress)
    except RuntimeError as err:
        branch = Branch(name, points, [], "failed", f"the continuation stopped on an error: {last_line(err)}")
    finally:
        bar.close()
    return BranchRun(target, branch, [model.orbit_metrics(p.orbit) for p in branch.points])


def branch_checks(runs: list[BranchRun], bound: float) -> list[Check]:
    """Every point meets the residual bound and is a consistent orbit (the continuation accepts no other)."""
    points = [p for run in runs for p in run.points]
    if not points:
        return []
    worst = max(points, key=lambda p: p.orbit.residual)
    inconsistent = [p for p in points if not p.orbit.success or p.orbit.violations]
    changes = sum(e.kind == "sequence_change" for run in runs for e in run.branch.events)
    return [
        Check(f"every point of the branch meets the residual bound max |c| ≤ {bound:.1e}",
              worst.orbit.residual <= bound,
              f"largest {worst.orbit.residual:.3e} (at {runs[0].branch.parameter} = {worst.parameter:.6g}) over "
              f"{len(points)} points in {len(runs)} direction{'s' if len(runs) > 1 else ''}"),
        Check("every point's mode sequence is consistent with the hybrid system", not inconsistent,
              "; ".join(f"{p.parameter:.6g}: {'; '.join(p.orbit.violations) or p.orbit.status}" for p in inconsistent)
              or f"{len(points)} points; {changes} mode-sequence change{'s' if changes != 1 else ''} located and "
              f"re-detected by simulation"),
    ]


@dataclass(frozen=True, kw_only=True)
class ContinuationRecord(Branches):
    """The ``continuation`` kind's result: the parameter, its unit and starting value, the starting gait, and per
    direction its points, events and bifurcations (each with its ``kind`` and ``parameter_value``)."""

    KIND: ClassVar[str] = "continuation"

    parameter: str
    start: float
    start_gait: GaitRecord


def continuation_options(data: dict[str, Any]) -> ContinuationOptions:
    """The :class:`ContinuationOptions` of a validated problem (its ``continuation`` and ``shooting`` sections)."""
    return ContinuationOptions(**settings_values(data["continuation"], CONTINUATION_SETTINGS),
                               shooting=shooting_options(data["shooting"]))


def solve(problem: Problem, directory: Path) -> Solved:
    """Find the starting gait, continue it towards every target and write the branch into ``directory``."""
    targets = problem.data["to"]
    data, unit = problem.data, parameter_unit(problem.data)
    model, gait, elapsed = find_problem_gait(problem)
    started = time.perf_counter()
    options = continuation_options(data)
    runs = [run_direction(model, gait, problem, target, options) for target in targets] if gait.success else []
    continued = time.perf_counter()
    checks = orbit_checks(gait) + branch_checks(runs, options.shooting.max_residual)
    title, formats = f"{gait_title(problem, gait)}\ncontinued in {data['parameter']}", data["outputs"]["formats"]
    files: list[Path] = []
    if runs:
        units = {q.name: q.unit for q in model.metrics}
        files += [write_branch_csv(runs, directory / "branch.csv", unit, units),
                  write_npz(directory / "branch.npz", branch_arrays(runs)),
                  *plot_bifurcation(runs, unit, directory / "bifurcation", formats, f"Bifurcation diagram\n{title}",
                                    branch_panels(model)),
                  *plot_branch_moduli(runs, unit, directory / "branch_moduli", formats,
                                      f"Non-trivial multipliers along the branch\n{title}"),
                  *plot_branch_plane(runs, unit, directory / "branch_multipliers", formats,
                                     f"Floquet multipliers along the branch\n{title}")]
    record = ContinuationRecord(parameter=data["parameter"], unit=unit, start=start_value(problem),
                                start_gait=GaitRecord.of(gait, model),
                                directions=[direction_record(run, unit) for run in runs])
    summary = gait_text(gait, model, operating_point(problem)).splitlines()[0]
    if runs:
        summary += "\n" + branch_text(runs, unit)
    failed = [run for run in runs if run.branch.status == "failed"]
    failure = (f"no starting gait: {gait.status}: {gait.message}" if not gait.success else
               "; ".join(f"towards {run.target:g}: {run.branch.message}" for run in failed))
    return Solved(summary=summary, files=tuple(files), checks=tuple(checks), failure=failure, record=record,
                  timings={"gait": elapsed, "continuation": continued - started,
                           "files_and_figures": time.perf_counter() - continued})
