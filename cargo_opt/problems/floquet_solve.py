"""Solving a ``floquet`` problem: the gait, its independent checks (finite differences, sections, a long
simulation), their records, ``floquet.npz`` and the figures (the kind's keys: :mod:`cargo_opt.problems.floquet`)."""

from __future__ import annotations

import time
from pathlib import Path
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from cargo_opt.analysis.gait import Gait
from cargo_opt.analysis.gait_checks import LONG_SIMULATION_SETTINGS, Convergence, LongSimulation, long_simulation
from cargo_opt.hybrid.return_map import return_map_finite_differences, return_map_jacobian
from cargo_opt.hybrid.floquet import (FiniteDifferenceMap, SectionMultipliers, multiplier_distance,
                                      multipliers_at_sections, poincare_map_finite_differences)
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.orbit_solve import (find_problem_gait, gait_title, operating_point, orbit_checks,
                                            write_orbit_files)
from cargo_opt.problems.registry import Solved
from cargo_opt.problems.schema import settings_values
from cargo_opt.report.arrays import write_npz
from cargo_opt.report.markdown import Check
from cargo_opt.report.orbit_figures import MultiplierSet, plot_convergence, plot_multipliers
from cargo_opt.report.orbit_summary import GaitRecord, complex_record, gait_text, multiplier_kinds


# --------------------------------------------------------------------------- the checks


def finite_difference_check(gait: Gait, settings: dict[str, Any]) -> tuple[FiniteDifferenceMap, list[Check], dict]:
    """The map, its two checks (monodromy entries, multipliers) and its record."""
    tolerance, bound = settings["tolerance"], settings["bound"]
    if gait.orbit.sequence.autonomous:  # the return map at the closing event: DP against its finite differences
        fd = return_map_finite_differences(gait.orbit, settings["step"], tolerance, tolerance, tolerance)
        exact, name, symbol = return_map_jacobian(gait.orbit), "return map's Jacobian", "DP"
    else:
        fd = poincare_map_finite_differences(gait.orbit, settings["step"], tolerance, tolerance, tolerance,
                                             gait.stability)
        exact, name, symbol = gait.stability.monodromy, "monodromy", "M"
    matrix_error = float(np.abs(fd.jacobian - exact).max() / np.abs(exact).max())
    distance = multiplier_distance(fd.multipliers, gait.stability.nontrivial)
    how = (f"central differences with step {settings['step']:g}, simulator tolerance {tolerance:g}"
           + (f"; {'; '.join(fd.problems)}" if fd.problems else ""))
    checks = [
        Check(f"the {name} from saltation matrices equals finite differences of the simulator's Poincaré map "
              f"to {bound:g} (relative to max |{symbol}|)", fd.ok and matrix_error <= bound,
              f"max |{symbol} − {symbol}_fd| / max |{symbol}| = {matrix_error:.2e}; {how}"),
        Check(f"the multipliers agree with the finite-difference map's to {bound:g}", fd.ok and distance <= bound,
              f"max |μ − μ_fd| = {distance:.2e} over {fd.multipliers.size} non-trivial multipliers"),
    ]
    record = {"step": fd.step, "tolerance": tolerance, "bound": bound, "matrix_error": matrix_error,
              "multiplier_distance": distance, "multipliers": [complex_record(v) for v in fd.multipliers],
              "problems": list(fd.problems)}
    return fd, checks, record


def section_check(gait: Gait, settings: dict[str, Any]) -> tuple[list[SectionMultipliers], list[Check], dict]:
    """The re-solved orbits at every offset, the check that their multipliers agree, and its record."""
    offsets, bound = settings["offsets"], settings["bound"]
    moved = multipliers_at_sections(gait.orbit, offsets, reference=gait.stability)
    if not moved:
        return moved, [], {"offsets": [], "bound": bound, "results": []}
    failed = [f"offset {m.offset:g}: {m.status} ({m.message})" for m in moved if m.status != "converged"]
    worst = max(m.distance for m in moved)
    detail = (f"max change {worst:.2e} over offsets {', '.join(f'{m.offset:g}' for m in moved)} of the period"
              + (f"; {'; '.join(failed)}" if failed else ""))
    checks = [Check(f"the non-trivial multipliers do not depend on the section (to {bound:g})",
                    not failed and worst <= bound, detail)]
    record = {"offsets": list(offsets), "bound": bound, "max_distance": worst,
              "results": [{"offset": m.offset, "t_section": m.t_section, "status": m.status, "message": m.message,
                           "distance": m.distance, "multipliers": [complex_record(v) for v in m.nontrivial]}
                          for m in moved]}
    return moved, checks, record


def convergence_check(model, gait: Gait, settings: LongSimulation) -> tuple[Convergence, list[Check], dict]:
    """The long simulation, its checks (distance; TCOT where the gait has one) and its record."""
    run = long_simulation(model, gait, settings)
    bound, tcot_bound = settings.distance, settings.tcot
    hint = "" if run.distance <= bound else (f" (contraction {run.rate:.4g} per period: more cycles would get "
                                             f"closer)")
    periods = "torque cycles" if not gait.orbit.sequence.autonomous else "returns to the section"
    checks = [
        Check(f"a long simulation from {run.start} converges to the orbit (distance at the section ≤ {bound:g})",
              run.ok and run.distance <= bound,
              (run.message or f"{run.distance:.2e} after {run.cycles[-1]:.4g} {periods} at rtol {run.rtol:g}; "
               f"contraction {run.rate:.4f} per period against the spectral radius "
               f"{gait.stability.spectral_radius:.4f}") + hint),
    ]
    if np.isfinite(run.tcot_orbit):
        checks.append(Check(f"its last period's TCOT equals the orbit's to {tcot_bound:g} (relative)",
                            run.ok and run.tcot_error <= tcot_bound,
                            f"simulated {run.tcot:.9f}, orbit {run.tcot_orbit:.9f}: relative difference "
                            f"{run.tcot_error:.1e}"))
    record = {"cycles": settings.cycles, "start": run.start, "rtol": run.rtol, "atol": run.atol,
              "distance": run.distance,
              "distance_bound": bound, "tcot": run.tcot, "tcot_orbit": run.tcot_orbit, "tcot_error": run.tcot_error,
              "tcot_bound": tcot_bound, "rate": run.rate, "message": run.message,
              "section_cycles": run.cycles.tolist(), "distances": run.distances.tolist()}
    return run, checks, record


# --------------------------------------------------------------------------- records and files


@dataclass(frozen=True, kw_only=True)
class FloquetRecord(GaitRecord):
    """The ``floquet`` kind's result: the gait, and under ``floquet`` the multipliers with their eigenvectors, M
    and DP (:func:`eigen_record`), the independent checks' numbers and the checks not run (``skipped``)."""

    KIND: ClassVar[str] = "floquet"

    floquet: dict[str, Any]


def eigen_record(gait: Gait) -> dict[str, Any]:
    """The multipliers with their eigenvectors (columns of M's eigendecomposition), M and DP."""
    stability = gait.stability
    vectors = stability.eigenvectors
    return {
        "state_names": list(gait.orbit.problem.system.state_names),
        "multipliers": [{**complex_record(value), "kind": kind,
                         "eigenvector": {"real": vectors[:, i].real.tolist(), "imag": vectors[:, i].imag.tolist()}}
                        for i, (value, kind) in enumerate(zip(stability.multipliers, multiplier_kinds(stability)))],
        "monodromy": stability.monodromy.tolist(),
        "poincare_jacobian": stability.poincare_jacobian.tolist(),
        "reduced_states": list(stability.reduced_states),
        "section_time": stability.section_time,
    }


def floquet_arrays(gait: Gait, fd: FiniteDifferenceMap | None, moved: list[SectionMultipliers],
                   run: Convergence | None) -> dict[str, np.ndarray]:
    """The arrays of floquet.npz (section multipliers padded with NaN where a solve failed)."""
    stability = gait.stability
    arrays = {"monodromy": stability.monodromy, "multipliers": stability.multipliers,
              "eigenvectors": stability.eigenvectors, "nontrivial": stability.nontrivial,
              "poincare_jacobian": stability.poincare_jacobian}
    if fd is not None:
        arrays.update(fd_jacobian=fd.jacobian, fd_multipliers=fd.multipliers)
    if moved:
        table = np.full((len(moved), stability.nontrivial.size), np.nan, dtype=complex)
        for row, m in zip(table, moved):
            row[:m.nontrivial.size] = m.nontrivial
        arrays.update(section_offsets=np.array([m.offset for m in moved]), section_multipliers=table)
    if run is not None:
        arrays.update(long_cycles=run.cycles, long_distances=run.distances)
    return arrays


def solve(problem: Problem, directory: Path) -> Solved:
    """Find the gait, run the enabled checks and write every output into ``directory``."""
    model, gait, elapsed = find_problem_gait(problem)
    found = time.perf_counter()
    data = problem.data
    checks = orbit_checks(gait)
    records: dict[str, Any] = {"skipped": {}}
    fd, moved, run = None, [], None
    if gait.success:
        if data["finite_differences"]["enabled"]:
            fd, more, records["finite_differences"] = finite_difference_check(gait, data["finite_differences"])
            checks += more
        else:
            records["skipped"]["finite_differences"] = "disabled in the problem file"
        if gait.orbit.sequence.autonomous:
            records["skipped"]["sections"] = ("an autonomous orbit's section is its closing event; other sections "
                                              "are checked for forced orbits")
        else:
            moved, more, records["sections"] = section_check(gait, data["sections"])
            checks += more
        if not data["long_simulation"]["enabled"]:
            records["skipped"]["long_simulation"] = "disabled in the problem file"
        elif not gait.stability.stable:
            records["skipped"]["long_simulation"] = "the orbit is unstable, so a simulation does not approach it"
        else:
            settings = LongSimulation(**settings_values(data["long_simulation"], LONG_SIMULATION_SETTINGS))
            run, more, records["long_simulation"] = convergence_check(model, gait, settings)
            checks += more
    computed = time.perf_counter()
    title, formats = gait_title(problem, gait), data["outputs"]["formats"]
    files = write_orbit_files(model, gait, directory, formats, title)
    if gait.stability is not None:
        zeros = gait.stability.zero_multipliers
        sets = [MultiplierSet.from_floquet("saltation matrices", gait.stability)]
        if fd is not None:
            sets.append(MultiplierSet.nontrivial("finite differences of the simulator", fd.multipliers, zeros))
        sets += [MultiplierSet.nontrivial(f"section moved by {m.offset:g} T", m.nontrivial, zeros)
                 for m in moved if m.nontrivial.size]
        files += plot_multipliers(sets, directory / "multipliers", formats, f"Floquet multipliers\n{title}")
        files.append(write_npz(directory / "floquet.npz", floquet_arrays(gait, fd, moved, run)))
    if run is not None and run.distances.size:
        files += plot_convergence(run.cycles, run.distances, gait.stability.spectral_radius,
                                  data["long_simulation"]["distance"], directory / "convergence", formats,
                                  f"A long simulation approaching the orbit\n{title}")
    floquet_record = {**(eigen_record(gait) if gait.stability is not None else {}), **records}
    summary = gait_text(gait, model, operating_point(problem)) + "\n" + "\n".join(
        f"  {'pass' if c.passed else 'FAIL'}: {c.name} ({c.detail})" for c in checks)
    return Solved(summary=summary, files=tuple(files), checks=tuple(checks),
                  record=FloquetRecord.of(gait, model, floquet=floquet_record),
                  timings={"gait": elapsed, "checks": computed - found,
                           "files_and_figures": time.perf_counter() - computed},
                  failure="" if gait.success else f"no periodic orbit: {gait.status}: {gait.message}")
