"""Solving an ``orbit`` problem: the gait, its checks, ``orbit.csv``/``orbit.npz`` and the figures.

The kind's keys and entry are :mod:`cargo_opt.problems.orbit`; the helpers
here (the gait of a problem, its title, its checks and files) serve the
``floquet`` and ``continuation`` solves too.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from cargo_opt.analysis.gait import Gait, find_gait
from cargo_opt.hybrid.shooting import SHOOTING_SETTINGS, ShootingOptions
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.problems.schema import settings_values
from cargo_opt.report.markdown import Check
from cargo_opt.report.orbit_figures import MultiplierSet, plot_multipliers, plot_orbit
from cargo_opt.report.orbit_series import orbit_series, write_orbit_csv, write_orbit_npz
from cargo_opt.report.orbit_summary import OrbitRecord, gait_text
from cargo_opt.robots.interface import RobotModel


def shooting_options(section: dict[str, Any]) -> ShootingOptions:
    """The :class:`ShootingOptions` of a validated ``shooting`` section."""
    return ShootingOptions(**settings_values(section, SHOOTING_SETTINGS))


def find_problem_gait(problem: Problem) -> tuple[RobotModel, Gait, float]:
    """The problem's robot, its gait at the problem's parameters, and the wall time [s] it took."""
    started = time.perf_counter()
    robot = problem.robot
    gait = find_gait(robot, start=problem.data["start"], options=shooting_options(problem.data["shooting"]))
    return robot, gait, time.perf_counter() - started


def gait_title(problem: Problem, gait: Gait) -> str:
    """``cargo: payload_mass = 100, amplitude = 30, frequency = 2.6: converged, stable (ρ = 0.8)`` for titles:
    the robot and the parameters the problem sets."""
    verdict = ""
    if gait.stability is not None:
        verdict = f", {'stable' if gait.stability.stable else 'unstable'} (ρ = {gait.stability.spectral_radius:.4g})"
    return f"{operating_point(problem)}: {gait.status}{verdict}"


def operating_point(problem: Problem) -> str:
    """The robot and the parameter values the problem sets, in words."""
    model = problem.data["model"]
    values = ", ".join(f"{name} = {value:g}" for name, value in model["parameters"].items()
                       if isinstance(value, (int, float)))
    return f"{problem.robot.name}" + (f": {values}" if values else "")


def orbit_checks(gait: Gait) -> list[Check]:
    """The solve's own checks: a guess existed, the residual met its bound, the sequence is consistent."""
    orbit = gait.orbit
    if orbit is None:
        return [Check("the protocol run settles into running (it supplies the guess)", False, gait.message)]
    bound = orbit.problem.options.max_residual
    solver = f"{orbit.stats.get('solver')}: {orbit.solver_status}"
    samples = orbit.problem.options.samples_per_segment
    return [
        Check(f"the shooting residual max |c| is at most {bound:.1e}", orbit.residual <= bound,
              f"{orbit.residual:.3e} after {orbit.iterations} iterations ({solver}), largest in "
              f"{orbit.worst_constraint}"),
        Check("the mode sequence is consistent with the hybrid system", not orbit.violations,
              "; ".join(orbit.violations) or f"no guard crosses early, every event is transversal and takes the "
              f"simulator's outcome (on about {samples} samples per segment)"),
    ]


def write_orbit_files(model: RobotModel, gait: Gait, directory: Path, formats, title: str) -> list[Path]:
    """``orbit.csv``, ``orbit.npz`` and the ``orbit`` figure, when the solver returned an orbit."""
    if gait.orbit is None:
        return []
    orbit = gait.orbit
    series = orbit_series(model, orbit)
    extra = {"x_section": orbit.x_section, "durations": orbit.durations, "shift": orbit.shift,
             "nodes": orbit.nodes, "p": orbit.p}
    return [write_orbit_csv(series, directory / "orbit.csv"), write_orbit_npz(series, directory / "orbit.npz", extra),
            *plot_orbit(model, series, directory / "orbit", formats, title)]


def solve(problem: Problem, directory: Path) -> Solved:
    """Find the gait and write its orbit, multipliers and checks into ``directory`` (the solve adds the reports)."""
    model, gait, elapsed = find_problem_gait(problem)
    written = time.perf_counter()
    title, formats = gait_title(problem, gait), problem.data["outputs"]["formats"]
    files = write_orbit_files(model, gait, directory, formats, title)
    if gait.stability is not None:
        files += plot_multipliers([MultiplierSet.from_floquet("saltation matrices", gait.stability)],
                                  directory / "multipliers", formats, f"Floquet multipliers\n{title}")
    return Solved(summary=gait_text(gait, model, operating_point(problem)), files=tuple(files),
                  checks=tuple(orbit_checks(gait)), record=OrbitRecord.of(gait, model),
                  timings={"gait": elapsed, "files_and_figures": time.perf_counter() - written},
                  failure="" if gait.success else f"no periodic orbit: {gait.status}: {gait.message}")
