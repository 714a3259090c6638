"""Shared fixtures and builders: one Cargo model per test session, a tight reference integrator,
the vibrating table's and the kicked hopper's closed-form orbits, and the 100 kg reference gait."""

import math

import casadi as ca
import numpy as np
import pytest

from cargo_opt.analysis.protocol import run
from cargo_opt.hybrid import Guard, HybridSystem, Mode, Outcome, make_function
from cargo_opt.hybrid.shooting import ModeSequence, OrbitGuess, Transition
from cargo_opt.models.bouncing_ball import period_one_orbits
from cargo_opt.models.cargo import CargoModel, CargoParameters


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


def kicked_hopper(gravity: float = 9.81, restitution: float = 0.6, kick: float = 2.0, drag: float = 0.5,
                  push: float = 0.4) -> HybridSystem:
    """A point hopper on flat ground: autonomous and invariant to its forward position.

    State (x, y, v_x, v_y); flight ẍ = 0, ÿ = −g; touchdown y = 0 falling;
    the reset keeps x, puts y = 0 and sets v_x⁺ = a·v_x + b, v_y⁺ = −e·v_y + c
    (``drag`` a, ``push`` b, ``restitution`` e, ``kick`` c). Its hop is
    v_y* = c/(1 − e), v_x* = b/(1 − a), period 2v_y*/g, forward shift
    v_x*·period, with the Poincaré multipliers a and e.
    """
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 4), ca.SX.sym("p", 5)
    flow = make_function("hop_flow", t, x, p, ca.vertcat(x[2], x[3], 0, -p[0]), "xdot")
    gap = make_function("hop_gap", t, x, p, x[1], "gap")
    reset = make_function("hop_reset", t, x, p, ca.vertcat(x[0], 0, p[3] * x[2] + p[4], -p[1] * x[3] + p[2]),
                          "x_plus")
    mode = Mode("flight", flow, (Guard("touchdown", gap, (Outcome("flight", reset, label="hop"),), -1),))
    return HybridSystem("kicked_hopper", ("x", "y", "v_x", "v_y"),
                        ("gravity", "restitution", "kick", "drag", "push"),
                        np.array([gravity, restitution, kick, drag, push]), {"flight": mode},
                        translation_invariant=(0,))


def hopper_orbit(system: HybridSystem) -> dict:
    """Closed-form hop of :func:`kicked_hopper`: take-off velocities, period, shift, multipliers."""
    g, e, c, a, b = system.default_parameters
    vy, vx = c / (1 - e), b / (1 - a)
    return {"vx": vx, "vy": vy, "period": 2 * vy / g, "shift": vx * 2 * vy / g, "multipliers": (a, e)}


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
