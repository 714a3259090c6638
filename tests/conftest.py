"""Shared fixtures and builders: one Cargo model per test session, a tight reference integrator,
the vibrating table's and the kicked hopper's closed-form orbits, the 100 kg reference gait, the quick
forms of the shipped problems solved once per session, and synthetic design results for the report tests.

OpenBLAS's kernel is pinned to its Haswell (AVX2) one before numpy, scipy or CasADi load it, for this
process and the commands the tests start: with the AVX-512 kernels it picks by itself on such CPUs the
last bits of the eigenvalue and matrix computations differ and IPOPT takes other paths through the
hardest NLPs, so the pin makes the suite check the same paths on every machine (docs/optimisation.md,
"Round-off and the solver's path")."""

import os

os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import contextlib
import io
import math
import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cargo_opt.analysis.gait import find_gait
from cargo_opt.report.markdown import Check
from cargo_opt.models.cargo.paper.protocol import run
from cargo_opt.hybrid import HybridSystem
from cargo_opt.hybrid.shooting import ModeSequence, OrbitGuess, Transition
from cargo_opt.models.bouncing_ball import period_one_orbits
from cargo_opt.models.cargo import CargoModel, CargoParameters
from robots.kicked_hopper import HopperParameters, closed_form_hop, hopper_system


@pytest.fixture(scope="session")
def cargo() -> CargoModel:
    """The Cargo model with the paper's parameters (100 kg payload by default)."""
    return CargoModel(CargoParameters())


def integrate_flow(flow: ca.Function, x0, p, duration: float, samples: int = 201, tol: float = 1e-13):
    """Integrate one smooth flow (t, x, p) -> ẋ with cvodes at tight tolerances.

    Returns (times, states) with states of shape (samples, nx). Used by the
    physics tests independently of the hybrid simulator.
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", flow.size1_in(1))
    pp = ca.SX.sym("p", flow.size1_in(2))
    grid = np.linspace(0.0, duration, samples)
    solver = ca.integrator("test_flow", "cvodes", {"t": t, "x": x, "p": pp, "ode": flow(t, x, pp)},
                           0.0, grid[1:], {"abstol": tol, "reltol": tol, "max_num_steps": 200000})
    states = np.asarray(solver(x0=x0, p=p)["xf"]).T
    return grid, np.vstack([np.asarray(x0, float), states])


# --- reference systems and the Cargo gait shared by the shooting, Floquet, continuation and gait tests

G, E, A, F = 9.81, 0.5, 0.011, 5.0  # one stable and one saddle period-one orbit
T = 1 / F
CARGO = dict(payload_mass=100.0, amplitude=30.0, frequency=2.6)
CARGO_PERIOD = 1 / CARGO["frequency"]


def table_orbits() -> dict[str, dict]:
    """The closed-form period-one orbits of the vibrating table, keyed 'stable' and 'saddle'."""
    orbits = sorted(period_one_orbits(G, E, A, F), key=lambda o: np.abs(o["multipliers"]).max())
    return {"stable": orbits[0], "saddle": orbits[1]}


def table_state(orbit: dict, after_impact: float) -> np.ndarray:
    """Ball state (height, velocity) a time ``after_impact`` [s] after the orbit's impact."""
    t0, u = orbit["impact_time"], orbit["velocity_after"]
    y0 = A * math.sin(2 * math.pi * F * t0)
    return np.array([y0 + u * after_impact - G * after_impact**2 / 2, u - G * after_impact])


def table_guess(orbit: dict, phase: float, error: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OrbitGuess:
    """Guess of a period-one orbit with a stroboscopic section ``phase``·T after the impact.

    ``error`` = (height [m], velocity [m/s], impact time [s]) perturbs the
    section state and the guessed impact.
    """
    t_section = orbit["impact_time"] + phase * T
    state = table_state(orbit, phase * T) + np.array(error[:2])
    at_impact = table_state(orbit, 0.0)
    sequence = ModeSequence(("flight", "flight"), (Transition("impact", 0, "bounce"),), T, 1)
    durations = np.array([(1 - phase) * T + error[2], phase * T - error[2]])
    return OrbitGuess(sequence, t_section, np.array([state, at_impact]), durations)


def kicked_hopper(**values: float) -> HybridSystem:
    """The kicked point hopper (tests/robots/kicked_hopper.py, the suite's robot from a file) with ``values`` of
    its parameters (gravity, restitution, kick, drag, push)."""
    return hopper_system(HopperParameters(**values))


def hopper_orbit(system: HybridSystem) -> dict:
    """Closed-form hop of :func:`kicked_hopper`: take-off velocities, period, shift, multipliers."""
    return closed_form_hop(system.default_parameters)


@pytest.fixture(scope="session")
def reference_gait(cargo):
    """The 100 kg gait at 30 N m, 2.6 Hz found from the protocol run, with its Floquet analysis and metrics."""
    found = find_gait(cargo, **CARGO)
    assert found.success, found.message
    return found


def cargo_protocol(cargo):
    """The protocol run at 100 kg, 30 N m, 2.6 Hz with its simulation, and the model's p."""
    result = run(cargo, CARGO["payload_mass"], CARGO["amplitude"], CARGO["frequency"], keep_simulation=True)
    assert result.successful, result.reason
    return result, cargo.parameter_vector(**CARGO)


def grid_time(simulation, cycles: float) -> float:
    """The output-grid time closest to ``cycles`` torque periods (the simulated state is exact there)."""
    return float(simulation.t[np.argmin(np.abs(simulation.t - cycles * CARGO_PERIOD))])


def state_at(simulation, t: float) -> np.ndarray:
    """The simulated state at an output-grid time t."""
    index = int(np.argmin(np.abs(simulation.t - t)))
    assert abs(simulation.t[index] - t) < 1e-12
    return simulation.x[index]


# --- the heavy marker: a test whose call and setup take longer than this is marked heavy

HEAVY_SECONDS = 5.0
_unmarked_durations: dict[str, float] = {}


def pytest_runtest_logreport(report):
    if report.when in ("setup", "call") and "heavy" not in report.keywords:
        _unmarked_durations[report.nodeid] = _unmarked_durations.get(report.nodeid, 0.0) + report.duration


def pytest_terminal_summary(terminalreporter):
    """Name the unmarked tests that took longer than the threshold (a load-dependent hint, not a failure)."""
    slow = sorted(((t, n) for n, t in _unmarked_durations.items() if t > HEAVY_SECONDS), reverse=True)
    if slow:
        terminalreporter.write_sep("-", f"unmarked tests over the heavy threshold of {HEAVY_SECONDS:g} s")
        for seconds, nodeid in slow:
            terminalreporter.write_line(f"{seconds:6.1f} s  {nodeid}")


SHIPPED_PROBLEMS = sorted((Path(__file__).resolve().parents[1] / "problems").glob("*.yaml"))
#: Shipped problems whose quick form takes longer than the heavy threshold; their tests are marked heavy.
SLOW_QUICK_FORMS = {"co_design", "co_design_robust", "design_study", "design_study_robustness", "min_tcot_robust_100kg",
                    "robustness_100kg"}


def shipped_problem_params() -> list:
    """The shipped problem files as pytest parameters, the slow quick forms marked heavy."""
    return [pytest.param(p, marks=pytest.mark.heavy) if p.stem in SLOW_QUICK_FORMS else p for p in SHIPPED_PROBLEMS]


@pytest.fixture(scope="session")
def quick_solve(tmp_path_factory):
    """``solve(problem_file)``: the file's quick form solved once per test session by ``cargo-opt solve --quick``.

    Returns (exit code, stdout, output folder); later calls for the same file
    reuse the folder, so the CLI test and the report tests solve each shipped
    problem once between them.
    """
    from cargo_opt.cli import main

    solved = {}

    def solve(problem: Path):
        if problem not in solved:
            folder = tmp_path_factory.mktemp("quick") / problem.stem
            out = io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
                code = main(["solve", str(problem), "--quick", "--out", str(folder)])
            solved[problem] = (code, out.getvalue(), folder)
        return solved[problem]

    return solve


# --------------------------------------------------------------------------- synthetic result folders
# The design kinds' pages (cargo_opt/models/cargo/kinds/pages/design.py) are tested on folders holding a
# result.json written from records built here (cargo_opt/models/cargo/kinds/design_records.py).


def synthetic_provenance(kind: str) -> dict:
    """A provenance record with every key the pages read (as problems/provenance.py writes it)."""
    from cargo_opt.models.cargo import CargoParameters
    from cargo_opt.problems.provenance import versions

    text = f"kind: {kind}\ndescription: a synthetic {kind} result for the report tests\n"
    return {"problem": {"file": f"problems/{kind}.yaml", "kind": kind, "quick_form": False, "text": text,
                        "data": {"kind": kind, "description": f"a synthetic {kind} result for the report tests",
                                 "model": {"parameters": {}}}},
            "parameters": CargoParameters().as_dict(), "versions": versions(), "platform": "test",
            "created": "2026-01-01T00:00:00+00:00", "timings_s": {"study": 1.0}}


def _non_dominated(points: list[tuple[int, float, float]]) -> list[int]:
    """Indices of (index, cost, benefit) points no other point beats in both (lower cost, higher benefit)."""
    return [i for i, cost, benefit in points
            if not any(c <= cost and b >= benefit and (c, b) != (cost, benefit) for _, c, b in points)]


def design_study_result(stiffnesses: int = 7, radii: int = 7, payloads=(0.0, 50.0, 100.0, 150.0)) -> dict:
    """A design study over a stiffness × radius grid whose TCOT_min is a smooth bowl, with unverified corners."""
    k = np.linspace(1500.0, 3000.0, stiffnesses)
    r = np.linspace(0.3, 0.5, radii)
    designs = []
    for ki in k:
        for ri in r:
            rows = []
            for m in payloads:
                bowl = 0.15 + 0.2 * ((ki - 2300.0) / 1500.0) ** 2 + 0.5 * (ri - 0.42) ** 2 + 1e-4 * m
                verified = bool(bowl < 0.2 or m < 60.0)
                rows.append({"payload": m, "tcot": bowl if verified else None,
                             "speed": 0.2 - 1e-4 * m + 0.1 * (ri - 0.3) if verified else None, "verified": verified})
            carried = [row for row in rows if row["verified"]]
            designs.append({"spring_stiffness": float(ki), "foot_radius": float(ri),
                            "capacity": max(row["payload"] for row in carried) if carried else None,
                            "mean_tcot": float(np.mean([row["tcot"] for row in carried])) if carried else None,
                            "mean_speed": float(np.mean([row["speed"] for row in carried])) if carried else None,
                            "payloads": rows})
    shown = [(i, d["mean_tcot"], d) for i, d in enumerate(designs) if d["mean_tcot"] is not None]
    from dataclasses import replace

    from cargo_opt.models.cargo.kinds.design_records import DesignStudyRecord

    co = replace(co_design_record(), start="best grid design", best_grid_objective=0.15,
                 design={"spring_stiffness": float(k[stiffnesses // 2 + 1]), "foot_radius": float(r[-3])})
    record = DesignStudyRecord(
        grid={"spring_stiffness": k.tolist(), "foot_radius": r.tolist(), "payloads": list(payloads)},
        paper_design={"spring_stiffness": float(k[stiffnesses // 2]), "foot_radius": float(r[-2])},
        co_design=co, designs=designs,
        pareto={"capacity": _non_dominated([(i, c, d["capacity"]) for i, c, d in shown]),
                "speed": _non_dominated([(i, c, d["mean_speed"]) for i, c, d in shown])},
        best={}, sweep={}, quantity_units={"spring_stiffness": "N m/rad", "foot_radius": "m", "tcot": ""})
    return _envelope(record, [Check("every design was computed", True, f"{len(designs)} designs")])


def _envelope(record, checks) -> dict:
    """result.json of ``record`` (the envelope, as JSON data) with a synthetic provenance."""
    from cargo_opt.report.records import Envelope

    return json.loads(json.dumps(Envelope(record.KIND, record, checks, synthetic_provenance(record.KIND)).to_json()))


def co_design_record():
    """A co-design whose robot is cheaper than the paper's at every payload, with one unverified payload."""
    from cargo_opt.models.cargo.kinds.design_records import CoDesignRecord

    payloads = [0.0, 50.0, 100.0, 150.0]

    def rows(offset: float) -> list[dict]:
        return [{"payload": m, "tcot": 0.14 + offset + 2e-4 * m, "speed": 0.2 - offset - 1e-4 * m,
                 "amplitude": 15.0 + 0.05 * m, "frequency": 3.2 - 0.005 * m, "spectral_radius": 0.7 + 0.001 * m,
                 "verified": m < 150.0} for m in payloads]

    co, base = rows(0.0), rows(0.02)
    objective, baseline = float(np.mean([r["tcot"] for r in co])), float(np.mean([r["tcot"] for r in base]))
    return CoDesignRecord.of(dict(
        status="optimal", message="optimal", objective_kind="mean",
        design={"spring_stiffness": 2450.0, "foot_radius": 0.46}, design_bounds={}, objective=objective,
        baseline_objective=baseline, improvement=1 - objective / baseline, verified=False, max_spectral_radius=0.85,
        payloads=co, baseline_payloads=base, best_grid_payloads=rows(0.01), active_constraints=[], ipopt={},
        timings={}, sensitivities={"spring_stiffness": 1.2e-5, "foot_radius": -0.08}))


def co_design_result() -> dict:
    """result.json of :func:`co_design_record`, its checks one per payload."""
    record = co_design_record()
    return _envelope(record, [Check(f"{r['payload']:g} kg: verified by the protocol from standstill", r["verified"])
                              for r in record.payloads])


@pytest.fixture
def synthetic_folder(tmp_path):
    """``make(result)``: a result folder holding only ``result`` as result.json."""
    import json

    def make(result: dict) -> Path:
        folder = tmp_path / result["kind"]
        folder.mkdir()
        (folder / "result.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
        return folder

    return make


def result_of(path) -> dict:
    """The record of a result.json as JSON data, with the envelope's kind, schema version, checks and provenance
    beside its fields (what tests of one kind's numbers read)."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    assert set(data) == {"kind", "schema_version", "record", "checks", "provenance"}
    return {**data["record"], **{key: value for key, value in data.items() if key != "record"}}
