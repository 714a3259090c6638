"""The reference hybrid system (ball on a vibrating table): its closed forms are right."""

import math

import numpy as np
import pytest
import scipy.optimize

from cargo_opt.models.bouncing_ball import bouncing_ball, impact_times, period_one_orbits

G, E, A, F = 9.81, 0.5, 0.011, 5.0  # a stable and an unstable period-one orbit


def exact_map(t, u):
    """Impact-to-impact map by root finding on the flight-time equation (independent of the closed form)."""
    omega = 2 * math.pi * F
    z = lambda s: A * math.sin(omega * s)  # noqa: E731
    zdot = lambda s: A * omega * math.cos(omega * s)  # noqa: E731
    gap = lambda tau: z(t) + u * tau - G * tau**2 / 2 - z(t + tau)  # noqa: E731
    taus = np.linspace(1e-4, 3 * u / G, 4000)
    values = np.array([gap(s) for s in taus])
    first = np.flatnonzero(values < 0)[0]
    tau = scipy.optimize.brentq(gap, taus[first - 1], taus[first], xtol=1e-15)
    t1 = t + tau
    return t1, zdot(t1) - E * ((u - G * tau) - zdot(t1))


def test_period_one_orbit_is_a_fixed_point_with_closed_form_multipliers():
    orbits = period_one_orbits(G, E, A, F)
    assert len(orbits) == 2
    radii = sorted(np.abs(o["multipliers"]).max() for o in orbits)
    assert radii[0] < 1 < radii[1]  # one stable, one saddle
    for orbit in orbits:
        t0, u0 = orbit["impact_time"], orbit["velocity_after"]
        t1, u1 = exact_map(t0, u0)
        assert t1 - t0 == pytest.approx(1 / F, abs=1e-10)
        assert u1 == pytest.approx(u0, abs=1e-9)
        h = 1e-6
        jac = np.empty((2, 2))
        for j, (dt, du) in enumerate(((h, 0.0), (0.0, h))):
            plus = np.array(exact_map(t0 + dt, u0 + du))
            minus = np.array(exact_map(t0 - dt, u0 - du))
            jac[:, j] = (plus - minus) / (2 * h)
        numeric = np.sort_complex(np.linalg.eigvals(jac))
        closed = np.sort_complex(orbit["multipliers"])
        np.testing.assert_allclose(numeric, closed, atol=1e-5)
        assert np.prod(closed).real == pytest.approx(E**2, rel=1e-9)  # area contraction of the impact law


def test_still_table_impact_times_closed_form():
    times = impact_times(1.0, 0.0, G, 0.8, 3)
    first = math.sqrt(2 / G)
    assert times[0] == pytest.approx(first)
    assert times[1] - times[0] == pytest.approx(2 * 0.8 * G * first / G)


def test_system_description():
    system = bouncing_ball(table_amplitude=A, table_frequency=F, restitution=E)
    assert system.nx == 2 and system.parameter_names[1] == "restitution"
    p = system.parameters()
    x_minus = np.array([A * math.sin(2 * math.pi * F * 0.01), -1.0])
    guard = system.modes["flight"].guards[0]
    x_plus = np.asarray(guard.outcomes[0].reset(0.01, x_minus, p)).ravel()
    table_velocity = A * 2 * math.pi * F * math.cos(2 * math.pi * F * 0.01)
    # Newton's law relative to the moving table
    assert x_plus[1] - table_velocity == pytest.approx(-E * (x_minus[1] - table_velocity))
