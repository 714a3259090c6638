"""The drivetrain chain of Eqs. 11–14 as model.md reads them."""

import numpy as np
import pytest

from cargo_opt.models.cargo import CargoParameters


def drive(cargo, torque_phase, hip_rate):
    """Drivetrain outputs at a state with hip rate ``hip_rate`` and T_hip = 10·sin(phase)."""
    p = cargo.parameter_vector(amplitude=10.0, frequency=1.0)
    x = cargo.state((0.0, 0.42, 0.0, 0.0), (0.0, 0.0, 0.0, hip_rate))
    values = cargo.evaluate(cargo.drivetrain, x, p, t=torque_phase / (2 * np.pi))
    return dict(zip(cargo.drivetrain_names, values))


def test_forward_and_back_drive(cargo):
    par = CargoParameters()
    forward = drive(cargo, np.pi / 2, 2.0)  # T = 10 N m, φ̇ = 2 rad/s: motor drives
    assert forward["hip_power"] == pytest.approx(20.0)
    assert forward["motor_torque"] == pytest.approx(10.0 / par.gear_efficiency)
    current = 10.0 / par.gear_efficiency / (par.gear_ratio * par.motor_torque_constant)
    assert forward["current"] == pytest.approx(current)
    electric = forward["motor_torque"] * 2.0 + current**2 * par.motor_resistance
    assert forward["electric_power"] == pytest.approx(electric)
    assert forward["total_power"] == pytest.approx(2.1 + electric / par.controller_efficiency)
    assert forward["motor_speed"] == pytest.approx(2.0 * par.gear_ratio)

    back = drive(cargo, np.pi / 2, -2.0)  # the load drives the motor: energy recovered
    assert back["motor_torque"] == pytest.approx(10.0 * par.gear_efficiency)
    electric = back["motor_torque"] * -2.0 + back["current"] ** 2 * par.motor_resistance
    assert electric < 0
    assert back["total_power"] == pytest.approx(2.1 + electric * par.controller_efficiency)


def test_current_limit_reading_of_model_md(cargo):
    """A 55 N m sine in forward drive has a cycle-mean |I| of 8.25 A, 56 N m gives 8.40 A (model.md)."""
    par = CargoParameters()
    times = np.linspace(0.0, 1.0, 4001)[:-1]
    for amplitude, expected in ((55.0, 8.25), (56.0, 8.40)):
        p = cargo.parameter_vector(amplitude=amplitude, frequency=1.0)
        hip_rates = np.sin(2 * np.pi * times)  # in phase with the torque: forward drive throughout
        states = np.zeros((8, times.size))
        states[1], states[7] = 0.42, hip_rates
        values = np.asarray(cargo.drivetrain.map(times.size)(times, states, p))
        mean_current = np.mean(np.abs(values[cargo.drivetrain_names.index("current")]))
        assert mean_current == pytest.approx(expected, abs=0.01)
        assert (mean_current > par.max_continuous_current) == (amplitude > 55)
