"""The plain numpy/scipy baseline (benchmarks/scipy_baseline.py) against the CasADi model.

Two independent implementations of model.md: hand-derived closed-form
equations of motion in numpy, and CasADi's symbolic Lagrangian. They must
agree to round-off at random states and parameters, and the baseline's
simulator must keep the physical invariants.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scipy_baseline as sb  # noqa: E402

from cargo_opt.models.cargo.statics import equilibrium  # noqa: E402

DESIGN = ("payload_mass", "spring_stiffness", "foot_radius", "hip_damping", "friction_coefficient")


def random_cases(n, seed=0):
    """(t [s], x, parameter dict) with random states, torque and design parameters."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        values = dict(amplitude=rng.uniform(-60, 60), frequency=rng.uniform(1.0, 4.0),
                      payload_mass=rng.uniform(0, 200), spring_stiffness=rng.uniform(1000, 4000),
                      foot_radius=rng.uniform(0.3, 0.6), hip_damping=rng.uniform(0, 3),
                      friction_coefficient=rng.uniform(0.1, 0.8))
        q = (rng.normal(), values["foot_radius"] + rng.uniform(-0.01, 0.3), *rng.uniform(-0.8, 0.8, 2))
        x = np.concatenate([q, rng.normal(scale=2.0, size=4)])
        yield rng.uniform(0, 10), x, values


def close(a, b, tol=1e-10):
    """Agreement to ``tol`` relative to the size of the quantity."""
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    np.testing.assert_allclose(a, b, rtol=tol, atol=tol * max(1.0, np.max(np.abs(b))))


def test_mass_matrix_bias_and_mode_dynamics_match_casadi(cargo):
    for t, x, values in random_cases(25):
        p = cargo.parameter_vector(**values)
        base = sb.Cargo(**values)
        M, h = base.mass_and_bias(t, x)
        close(M, cargo.evaluate(cargo.mass_matrix, x, p, t))
        close(h, cargo.evaluate(cargo.bias, x, p, t))
        for mode in sb.MODES:
            acc, lam_n, lam_t = base.accelerations(mode, t, x)
            close(acc, cargo.evaluate(cargo.flow[mode], x, p, t)[4:])
            close([lam_n, lam_t], cargo.evaluate(cargo.contact_forces[mode], x, p, t))
        for mode in sb.SLIP_SIGN.keys() | {"roll"}:
            u, lam_n, lam_t = base.impact(mode, x)
            close(np.concatenate([u, [lam_n, lam_t]]), cargo.evaluate(cargo.impact[mode], x, p, t))
        close(base.energy(x), cargo.evaluate(cargo.energy, x, p, t)[3])
        close(base.com(x), cargo.evaluate(cargo.total_com, x, p, t)[:2])
        total, hip = base.supply_power(t, x)
        drive = cargo.evaluate(cargo.drivetrain, x, p, t)
        close([total, hip], drive[[cargo.drivetrain_names.index("total_power"),
                                   cargo.drivetrain_names.index("hip_power")]])


@pytest.mark.parametrize("payload", [0.0, 100.0, 200.0])
def test_equilibrium_matches_statics(cargo, payload):
    x = sb.equilibrium(payload)
    reference = equilibrium(cargo, cargo.parameter_vector(payload_mass=payload)).state
    np.testing.assert_allclose(x, reference, rtol=0, atol=1e-9)
    if payload == 100.0:  # model.md's calibration: θ1* = −0.022 rad
        assert abs(x[3] + 0.022) < 1e-5


def stepwise_energy(result, base):
    return np.concatenate([[base.energy(z) for z in zs] for _, _, zs in result["steps"]])


def test_energy_conserved_in_flight_without_torque_and_damping():
    base = sb.Cargo(amplitude=0.0, hip_damping=0.0)
    x0 = np.array([0.0, 3.0, 0.1, -0.2, 0.3, 1.5, 2.0, -3.0])
    res = sb.simulate(100.0, 0.0, 2.6, 0.6, rtol=1e-11, atol=1e-13, x0=x0, mode="flight", record_steps=True,
                      hip_damping=0.0)
    assert res["t_events"] == [] and res["final_mode"] == "flight"
    energies = stepwise_energy(res, base)
    assert np.max(np.abs(energies - energies[0])) <= 1e-9 * abs(energies[0])
    assert abs(res["hip_work"]) < 1e-12  # no torque, no hip work


def test_energy_conserved_rolling_and_balanced_by_hip_work():
    x0 = sb.equilibrium(100.0)
    x0[3] += 0.05  # deflect the hip: the robot rocks and bounces on its foot
    res = sb.simulate(100.0, 0.0, 2.6, 1.0, rtol=1e-11, atol=1e-13, x0=x0, record_steps=True, hip_damping=0.0)
    assert res["t_events"] == []  # stays rolling
    energies = stepwise_energy(res, sb.Cargo(hip_damping=0.0))
    assert np.max(np.abs(energies - energies[0])) <= 1e-9 * abs(energies[0])
    # with torque (no damping, still rolling): ΔE_mech = ∫T_hip φ̇ dt
    res = sb.simulate(100.0, 5.0, 2.6, 1.0, rtol=1e-11, atol=1e-13, x0=x0, record_steps=True, hip_damping=0.0)
    assert res["t_events"] == []
    energies = stepwise_energy(res, sb.Cargo(hip_damping=0.0))
    assert abs(energies[-1] - energies[0] - res["hip_work"]) < 1e-7


def test_events_converge_with_tolerance():
    """A running start (all event kinds of a gait) is the same hybrid path at two tolerances."""
    coarse = sb.simulate(100.0, 30.0, 2.6, 3.0, rtol=1e-8, atol=1e-10)
    fine = sb.simulate(100.0, 30.0, 2.6, 3.0, rtol=1e-11, atol=1e-13)
    kinds = {e[1] for e in fine["t_events"]}
    assert {"touchdown", "liftoff", "slip_onset_forward", "roll_onset"} <= kinds
    assert [e[1:] for e in coarse["t_events"]] == [e[1:] for e in fine["t_events"]]
    times = np.array([[a[0], b[0]] for a, b in zip(coarse["t_events"], fine["t_events"])])
    assert np.max(np.abs(times[:, 0] - times[:, 1])) < 1e-7
    for e in fine["t_events"]:  # the hybrid structure: touchdown only from flight, etc.
        assert (e[1] == "touchdown") == (e[2] == "flight")


def test_events_consistent_with_casadi_hybrid_description(cargo):
    """At every baseline event, the CasADi guard of that kind is at zero and selects the same outcome."""
    res = sb.simulate(100.0, 30.0, 2.6, 3.0, rtol=1e-10, atol=1e-12)
    p = cargo.parameter_vector(amplitude=30.0, frequency=2.6, payload_mass=100.0)
    system = cargo.system
    for (t, kind, before, after), (x_before, x_after) in zip(res["t_events"], res["event_states"]):
        guard = next(g for g in system.modes[before].guards if g.kind == kind)
        assert abs(float(guard.function(t, x_before, p))) < 1e-5, (t, kind)
        outcome = system.select_outcome(guard, t, x_before, p)
        assert outcome.target == after, (t, kind, outcome.target, after)
        close(x_after, np.asarray(outcome.reset(t, x_before, p)).ravel(), tol=1e-9)
