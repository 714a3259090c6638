"""Whole Cargo runs: energy accounting, tolerance convergence, the protocol's classification."""

import numpy as np
import pytest

from cargo_opt.models.cargo.paper.metrics import trajectory
from cargo_opt.models.cargo.paper.protocol import CLEARANCE_TOLERANCE, Protocol, run
from cargo_opt.models.cargo.paper.running_map import frequency_centre
from cargo_opt.hybrid.simulation import simulate
from cargo_opt.models.cargo.statics import equilibrium


def test_energy_accounting_along_a_run(cargo):
    """Hip work = ΔE_mech + damper loss + impact loss + friction loss, to 1e-6 relative."""
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    start = equilibrium(cargo, p).state
    result = simulate(cargo.system, start, "roll", 10 / 2.6, p, rtol=1e-11, atol=1e-13).raise_for_status()
    kinds = {e.kind for e in result.events}
    assert {"touchdown", "liftoff", "slip_onset_forward", "roll_onset"} <= kinds, kinds

    def energy(x):
        return float(cargo.evaluate(cargo.energy, x, p)[3])

    impact_loss = sum(energy(e.x_before) - energy(e.x_after) for e in result.events)
    q = result.quadratures
    change = energy(result.x_final) - energy(start)
    hip_work = q["hip_work"]
    balance = change + q["damper_loss"] + impact_loss + q["friction_loss"]
    assert impact_loss > 0 and q["friction_loss"] > 0 and q["damper_loss"] > 0
    assert abs(hip_work - balance) <= 1e-6 * abs(hip_work)
    # only touchdowns dissipate; the other resets are projections onto constraints
    for e in result.events:
        if e.kind != "touchdown":
            assert abs(energy(e.x_before) - energy(e.x_after)) < 1e-6


def test_tcot_and_speed_converge_with_tolerance(cargo):
    """Halving both tolerances changes TCOT and mean speed of a 50-cycle run by < 1e-4 relative."""
    coarse = run(cargo, 100.0, 30.0, 2.6, Protocol(rtol=1e-8, atol=1e-10))
    fine = run(cargo, 100.0, 30.0, 2.6, Protocol(rtol=5e-9, atol=5e-11))
    assert coarse.successful and fine.successful
    for key in ("tcot", "speed", "cot_mech"):
        assert fine.summary[key] == pytest.approx(coarse.summary[key], rel=1e-4)


def test_successful_run_metrics_are_physical(cargo):
    result = run(cargo, 100.0, 30.0, 2.6)
    s = result.summary
    assert result.classification == "successful_running", result.reason
    assert s["steps_analysed"] >= 20
    assert 0 < s["cot_mech"] < s["tcot"]  # the drivetrain loses energy
    assert 0.5 < s["cot_mech"] / s["tcot"] < 0.9  # paper: 0.64-0.70
    assert 0 < s["duty_factor"] < 1
    assert s["hop_height_min"] >= 0.002
    assert 0 < s["rolling_distance"] + s["sliding_distance"] < 1  # the rest is travelled in flight
    assert 0 < s["positive_work_share"] <= 1
    assert s["max_hip_deflection"] <= 0.52
    # the step speeds average to the cycle speed (both are COM travel over time)
    speeds = [step.speed for step in result.steps]
    assert np.mean(speeds) == pytest.approx(s["speed"], rel=0.02)


def test_the_hop_height_is_the_apex_whatever_the_output_grid(cargo):
    """A step's hop height is the clearance at the apex between samples (the cubic Hermite of the clearance and its
    rate, fourth order in the spacing): on the protocol's grid it is within a nanometre of a grid ten times finer,
    far inside the clearance tolerance, where the sampled maximum falls short by micrometres."""
    runs = [run(cargo, 100.0, 30.0, 2.6, Protocol(cycles=10, analysed=8, samples_per_cycle=n), keep_simulation=True)
            for n in (200, 2000)]
    hops = [np.array([step.hop_height for step in r.steps]) for r in runs]
    assert hops[0].size == hops[1].size >= 5
    np.testing.assert_allclose(hops[0], hops[1], rtol=0, atol=2e-9)
    assert 2e-9 < CLEARANCE_TOLERANCE
    traj = trajectory(cargo, runs[0].simulation, runs[0].p)
    for step, hop in zip(runs[0].steps, hops[1]):
        inside = (traj.t >= step.t_touchdown) & (traj.t <= step.t_touchdown + step.duration) & (traj.mode == "flight")
        assert hop - traj.gap[inside].max() > 1e-7


def test_the_apex_of_a_ballistic_flight_is_found_between_its_samples():
    from cargo_opt.models.cargo.paper.metrics import Trajectory, apex_clearance
    t = np.linspace(0.0, 0.1, 11)  # samples every 10 ms, the apex at 47.3 ms between two of them
    gap, rate = 0.004 - 4.905 * (t - 0.0473) ** 2, -9.81 * (t - 0.0473)
    empty = np.zeros((t.size, 0))
    traj = Trajectory(t, np.array(["flight"] * t.size), empty, gap, rate, gap, gap, gap, gap, empty)
    assert gap.max() < 0.004 - 3e-5
    assert apex_clearance(traj, np.array([0]), np.array([t.size]))[0] == pytest.approx(0.004, abs=1e-15)
    # in stance nothing is refined: a range without a flight sample has no clearance
    traj.mode[:] = "roll"
    assert apex_clearance(traj, np.array([0]), np.array([t.size]))[0] == -np.inf


def test_robot_at_rest_is_in_place_swinging(cargo):
    result = run(cargo, 100.0, 0.0, 2.6, Protocol(cycles=6, analysed=3))
    assert result.classification == "in_place_swinging"
    # the robot stays exactly in its equilibrium: the deflection is the static one
    p = cargo.parameter_vector(payload_mass=100.0)
    static = abs(equilibrium(cargo, p).hip_angle - cargo.parameters.spring_rest_angle)
    assert result.summary["max_hip_deflection"] == pytest.approx(static, abs=1e-9)


@pytest.mark.parametrize("payload", [0.0, 100.0, 200.0])
def test_passive_swing_matches_linearisation(cargo, payload):
    """The simulated free swing (the paper's Fig. 8 method) agrees with the linearised hip mode."""
    from cargo_opt.models.cargo.paper.natural_frequency import passive_swing_frequency
    from cargo_opt.models.cargo.statics import linearised_frequencies

    p = cargo.parameter_vector(payload_mass=payload)
    eq = equilibrium(cargo, p)
    swing = passive_swing_frequency(cargo, eq, p)
    assert swing == pytest.approx(linearised_frequencies(cargo, eq, p).hip_frequency, rel=0.01)


def _short_hop_point(cargo):
    """(A [N m], f [Hz], p) at 150 kg, f_nat − 0.1 Hz, where plastic touchdowns into slip would need λ_N < 0."""
    frequency = frequency_centre(cargo.parameters, 150.0, "eq17") - 0.1
    return 50.0, frequency, cargo.parameter_vector(payload_mass=150.0, amplitude=50.0, frequency=frequency)


def test_a_touchdown_into_a_pulling_contact_lifts_off_at_once(cargo):
    """Every touchdown enters stance with λ_N ≥ 0, or lifts off at the same instant (the ground cannot pull)."""
    amplitude, frequency, p = _short_hop_point(cargo)
    events = run(cargo, 150.0, amplitude, frequency, keep_simulation=True).simulation.events
    lifted = 0
    for event, after in zip(events, events[1:]):
        if event.kind != "touchdown":
            continue
        normal = float(cargo.evaluate(cargo.contact_forces[event.mode_after], event.x_after, p, event.time)[0])
        if normal < 0:
            assert after.kind == "liftoff" and after.time == event.time, (event.time, normal)
            lifted += 1
    assert lifted > 0  # the point has such touchdowns


def test_short_hops_agree_with_time_stepping(cargo):
    """The same point by the paper's time stepping: the same class and steps, hop heights within its
    first-order error (the foot sinks in by about v_N·h at touchdown, h = 0.5 ms)."""
    amplitude, frequency, _ = _short_hop_point(cargo)
    event_driven = run(cargo, 150.0, amplitude, frequency)
    stepped = run(cargo, 150.0, amplitude, frequency, Protocol(method="time_stepping"))
    assert event_driven.classification == stepped.classification == "unsteady_running"
    hops = [np.sort([s.hop_height for s in r.steps]) for r in (event_driven, stepped)]
    assert hops[0].size == hops[1].size
    assert np.sum(hops[0] < 0.002) == np.sum(hops[1] < 0.002) > 0
    assert np.max(np.abs(hops[0] - hops[1])) < 1e-3
