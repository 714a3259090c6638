"""Multiple shooting: periodic orbits of hybrid systems against closed forms and the simulator.

* The vibrating table (forced, period T = 1/f): both period-one orbits, the
  stable one and the saddle, from perturbed guesses, match the closed form
  of :func:`period_one_orbits` (impact time and velocity) to 1e-9.
* A kicked hopper (autonomous, translation invariant): its orbit, period and
  forward shift per hop are known in closed form.
* Sequences inconsistent with the hybrid system (a guard crossed without
  firing, an outcome the system would not take) are failed orbits.
* Cargo at 100 kg, A = 30 N m, f = 2.6 Hz: the gait of a settled protocol
  run converges (residual ≤ 1e-10) and the simulation converges to it.

Builders shared with ``test_floquet.py`` live here.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from conftest import (CARGO_PERIOD, A, E, F, G, T, cargo_protocol, grid_time, hopper_orbit, kicked_hopper, state_at,
                      table_guess, table_orbits, table_state)

from cargo_opt.hybrid import Guard, HybridSystem, Outcome, make_function, simulate
from cargo_opt.hybrid.shooting import ShootingOptions, Transition, sequence_from_simulation, solve_periodic_orbit
from cargo_opt.models.bouncing_ball import bouncing_ball

# --------------------------------------------------------------------------- the vibrating table


@pytest.mark.parametrize("which, solver, nodes", [
    ("stable", "newton", 1), ("stable", "newton", 3), ("stable", "ipopt", 1), ("saddle", "newton", 2),
])
def test_table_orbit_from_a_perturbed_guess_matches_closed_form(which, solver, nodes):
    orbit = table_orbits()[which]
    system = bouncing_ball(G, E, A, F)
    guess = table_guess(orbit, 0.3, error=(2e-3, 0.05, 4e-3))
    result = solve_periodic_orbit(system, system.parameters(), guess,
                                  options=ShootingOptions(solver=solver, nodes_per_segment=nodes))
    assert result.success, result.message
    assert result.residual <= 1e-10
    assert result.iterations >= 2  # the guess was wrong
    impact = result.event_times[0]
    assert math.remainder(impact - orbit["impact_time"], T) == pytest.approx(0.0, abs=1e-9)
    after = result.nodes[1, 0]
    assert after[1] == pytest.approx(orbit["velocity_after"], abs=1e-9)
    assert after[0] == pytest.approx(A * math.sin(2 * math.pi * F * impact), abs=1e-12)  # on the table
    np.testing.assert_allclose(result.x_section, table_state(orbit, 0.3 * T), atol=1e-9)
    assert result.period == pytest.approx(T, abs=1e-14)
    assert result.shift.size == 0 and result.violations == ()


def test_table_orbit_from_a_settled_simulation_over_two_periods():
    orbit = table_orbits()["stable"]
    system = bouncing_ball(G, E, A, F)
    start = table_state(orbit, 0.1 * T) + np.array([1e-3, -0.02])
    t0 = orbit["impact_time"] + 0.1 * T
    sim = simulate(system, start, "flight", t0 + 30 * T, system.parameters(), t0=t0, output_step=T / 50)
    assert sim.ok, sim.message
    t_section = t0 + 20 * T  # on the output grid
    guess = sequence_from_simulation(sim, t_section, periods=2, period=T)
    assert guess.sequence.modes == ("flight",) * 3
    assert [tr.kind for tr in guess.sequence.transitions] == ["impact", "impact"]
    assert guess.durations.sum() == pytest.approx(2 * T)
    result = solve_periodic_orbit(system, system.parameters(), guess)
    assert result.success, result.message
    np.testing.assert_allclose(result.x_section, table_state(orbit, 0.1 * T), atol=1e-9)
    np.testing.assert_allclose(np.diff(result.event_times), T, atol=1e-9)
    # the sampled orbit covers one period, starts and ends at the section state
    assert result.samples.t[0] == t_section and result.samples.t[-1] == pytest.approx(t_section + 2 * T)
    np.testing.assert_allclose(result.samples.x[-1], result.samples.x[0], atol=1e-9)


def test_section_at_an_event_is_refused():
    orbit = table_orbits()["stable"]
    system = bouncing_ball(G, E, A, F)
    sim = simulate(system, table_state(orbit, 0.0), "flight", 5 * T, system.parameters(),
                   t0=orbit["impact_time"])
    with pytest.raises(ValueError, match="coincides with an event"):
        sequence_from_simulation(sim, sim.events[1].time, 1, T)


def test_invalid_sequences_are_refused_with_a_clear_message():
    orbit = table_orbits()["stable"]
    system = bouncing_ball(G, E, A, F)
    guess = table_guess(orbit, 0.3)
    cases = {
        "unknown modes": replace(guess.sequence, modes=("flight", "stance")),
        "3 segments need 2 transitions": replace(guess.sequence, modes=("flight", "flight", "flight")),
        "no outcome 'stick'": replace(guess.sequence, transitions=(Transition("impact", 0, "stick"),)),
        "has no guard 3": replace(guess.sequence, transitions=(Transition("impact", 3, "bounce"),)),
    }
    for message, sequence in cases.items():
        with pytest.raises(ValueError, match=message):
            solve_periodic_orbit(system, system.parameters(), replace(guess, sequence=sequence))


# --------------------------------------------------------------------------- inconsistent sequences


def table_with(guards_after_impact=(), outcomes_before_bounce=()) -> HybridSystem:
    """The vibrating table with extra guards in flight or extra outcomes tried before the bounce."""
    ball = bouncing_ball(G, E, A, F)
    flight = ball.modes["flight"]
    impact = flight.guards[0]
    impact = replace(impact, outcomes=tuple(outcomes_before_bounce) + impact.outcomes)
    mode = replace(flight, guards=(impact,) + tuple(guards_after_impact))
    return replace(ball, modes={"flight": mode}, _guard_rates={})


def test_a_guard_crossed_without_firing_makes_an_inconsistent_orbit():
    orbit = table_orbits()["stable"]
    apex = table_state(orbit, orbit["velocity_after"] / G)[0]
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    ceiling = Guard("ceiling", make_function("ceiling", t, x, p, x[0] - (apex - 0.01), "g"),
                    (Outcome("flight", make_function("stop", t, x, p, ca.vertcat(x[0], 0), "x_plus")),), +1)
    system = table_with(guards_after_impact=(ceiling,))
    result = solve_periodic_orbit(system, system.parameters(), table_guess(orbit, 0.3))
    assert not result.success and result.status == "inconsistent_sequence"
    assert result.residual <= 1e-10  # the sequence has its orbit, the hybrid system does not
    assert "not consistent" in result.message and "'ceiling' crosses" in result.message


def test_a_segment_that_starts_past_a_guard_makes_an_inconsistent_orbit():
    """A falling guard below zero all along the flight (above the apex): the simulator leaves the mode at
    once (the entry rule), so the orbit that stays in it is not the hybrid system's."""
    orbit = table_orbits()["stable"]
    apex = table_state(orbit, orbit["velocity_after"] / G)[0]
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    above = Guard("above", make_function("above", t, x, p, x[0] - (apex + 0.01), "g"),
                  (Outcome("flight", make_function("same", t, x, p, x, "x_plus")),), -1)
    system = table_with(guards_after_impact=(above,))
    result = solve_periodic_orbit(system, system.parameters(), table_guess(orbit, 0.3))
    assert result.status == "inconsistent_sequence"
    assert "'above' is" in result.message and "the mode is left at once" in result.message


def test_an_outcome_the_system_would_not_take_makes_an_inconsistent_orbit():
    orbit = table_orbits()["stable"]
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    table_velocity = p[2] * 2 * ca.pi * p[3] * ca.cos(2 * ca.pi * p[3] * t)
    stick = Outcome("flight", make_function("stick", t, x, p, ca.vertcat(x[0], table_velocity), "x_plus"),
                    make_function("slow_enough", t, x, p, 5.0 - ca.fabs(x[1] - table_velocity), "ok"), "stick")
    system = table_with(outcomes_before_bounce=(stick,))
    result = solve_periodic_orbit(system, system.parameters(), table_guess(orbit, 0.3))
    assert result.status == "inconsistent_sequence"
    assert "outcome 'stick' precedes 'bounce' and is admissible" in result.message


# --------------------------------------------------------------------------- autonomous


def test_autonomous_hopper_orbit_from_simulation_matches_closed_form():
    system = kicked_hopper()
    exact = hopper_orbit(system)
    sim = simulate(system, [0.3, 0.2, 0.1, 0.5], "flight", 10.0, system.parameters())
    assert sim.ok, sim.message
    guess = sequence_from_simulation(sim, 2.0, periods=1, period=None)
    assert guess.sequence.autonomous and len(guess.sequence.transitions) == 1
    for solver in ("newton", "ipopt"):
        result = solve_periodic_orbit(system, system.parameters(), guess, options=ShootingOptions(solver=solver))
        assert result.success, result.message
        x0 = result.x_section
        assert x0[0] == pytest.approx(guess.states[0][0], abs=1e-14)  # pinned translation
        np.testing.assert_allclose(x0[1:], [0.0, exact["vx"], exact["vy"]], atol=1e-10)
        assert result.period == pytest.approx(exact["period"], abs=1e-10)
        assert result.shift[0] == pytest.approx(exact["shift"], abs=1e-10)
        assert result.mean_velocity[0] == pytest.approx(exact["vx"], abs=1e-10)


# --------------------------------------------------------------------------- Cargo


@pytest.fixture(scope="module")
def protocol(cargo):
    return cargo_protocol(cargo)


def test_cargo_gait_from_a_settled_simulation_converges(cargo, protocol):
    run_result, p = protocol
    sim = run_result.simulation
    t_section = grid_time(sim, 45)
    guess = sequence_from_simulation(sim, t_section, 1, CARGO_PERIOD)
    assert guess.sequence.modes == ("roll", "slip_forward", "flight", "slip_forward", "roll")
    assert [tr.kind for tr in guess.sequence.transitions] == [
        "slip_onset_forward", "liftoff", "touchdown", "roll_onset"]
    result = solve_periodic_orbit(cargo.system, p, guess)
    assert result.success, result.message
    assert result.residual <= 1e-10
    assert result.iterations <= 15  # quadratic to the noise floor, then line-search steps
    assert result.period == pytest.approx(CARGO_PERIOD, abs=1e-14)
    # the orbit is the simulated gait, to the simulation's accuracy at 45 cycles
    np.testing.assert_allclose(result.event_times, [e.time for e in sim.events
                                                    if t_section < e.time < t_section + CARGO_PERIOD], atol=1e-4)
    # forward speed: the shift of x_C per period, the protocol's mean COM speed over its last 25 cycles
    assert result.mean_velocity[0] == pytest.approx(run_result.summary["speed"], rel=1e-3)
    # touchdown lands on the ground, flight clears it
    touchdown = result.nodes[3, 0]
    assert touchdown[1] == pytest.approx(cargo.parameters.foot_radius, abs=1e-14)
    flight = np.array(result.samples.mode) == "flight"
    assert result.samples.x[flight, 1].max() > cargo.parameters.foot_radius + 1e-3


def test_cargo_orbit_does_not_depend_on_the_number_of_nodes(cargo, protocol):
    run_result, p = protocol
    guess = sequence_from_simulation(run_result.simulation, grid_time(run_result.simulation, 45), 1,
                                     CARGO_PERIOD)
    one = solve_periodic_orbit(cargo.system, p, guess)
    three = solve_periodic_orbit(cargo.system, p, guess, options=ShootingOptions(nodes_per_segment=3))
    assert one.success and three.success, (one.message, three.message)
    segments = len(one.durations)
    assert (one.stats["unknowns"], three.stats["unknowns"]) == (segments * 8 + segments + 1,
                                                                segments * 3 * 8 + segments + 1)
    np.testing.assert_allclose(three.x_section, one.x_section, atol=1e-9)
    np.testing.assert_allclose(three.durations, one.durations, atol=1e-10)


def test_long_simulation_from_standstill_converges_to_the_shooting_orbit(cargo, protocol):
    """The protocol's 50 cycles from standstill end 6e-6 from the orbit (the slowest multiplier is
    0.80, so a deviation shrinks by 0.8 per cycle); 30 more cycles of the same run bring it below 1e-6."""
    run_result, p = protocol
    sim = run_result.simulation
    guess = sequence_from_simulation(sim, grid_time(sim, 45), 1, CARGO_PERIOD)
    orbit = solve_periodic_orbit(cargo.system, p, guess)
    assert orbit.success, orbit.message
    distance = [np.abs(state_at(sim, grid_time(sim, k)) - orbit.x_section)[1:].max() for k in (30, 40, 50)]
    assert distance[0] > distance[1] > distance[2]
    more = simulate(cargo.system, sim.x_final, sim.mode_final, sim.t_final + 30 * CARGO_PERIOD, p,
                    t0=sim.t_final, rtol=1e-10, atol=1e-12)
    assert more.ok, more.message
    assert more.mode_final == orbit.sequence.modes[0]
    assert np.abs(more.x_final - orbit.x_section)[1:].max() <= 1e-6


def test_cargo_gait_from_an_unsettled_guess_with_either_solver(cargo, protocol):
    run_result, p = protocol
    sim = run_result.simulation
    reference = solve_periodic_orbit(cargo.system, p, sequence_from_simulation(sim, grid_time(sim, 45), 1,
                                                                               CARGO_PERIOD))
    early = sequence_from_simulation(sim, grid_time(sim, 5), 1, CARGO_PERIOD)
    for solver in ("newton", "ipopt"):
        result = solve_periodic_orbit(cargo.system, p, early, options=ShootingOptions(solver=solver))
        assert result.success, result.message
        np.testing.assert_allclose(result.x_section[1:], reference.x_section[1:], atol=1e-8)
