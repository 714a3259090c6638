"""Static equilibrium, calibration and natural frequencies against the paper and closed forms."""

import math

import numpy as np
import pytest

from cargo_opt.models.cargo import CargoModel, CargoParameters, ParameterError
from cargo_opt.models.cargo.statics import (
    calibrate_hip_angle_offset,
    eq17_frequency,
    equilibrium,
    linearised_frequencies,
)


def test_calibration_reproduces_model_md_constant():
    assert calibrate_hip_angle_offset(CargoParameters()) == pytest.approx(1.6962, abs=5e-5)


def test_equilibrium_at_100kg_matches_paper_fixed_point(cargo):
    eq = equilibrium(cargo, cargo.parameter_vector(payload_mass=100.0))
    assert eq.state[3] == pytest.approx(-0.022, abs=1e-4)  # the calibration: q4* = θ1*
    assert eq.q_paper[2] == pytest.approx(1.655, abs=0.005)  # q3* falls out, not fitted
    assert eq.q_paper[3] == pytest.approx(-0.022, abs=1e-4)
    assert abs(eq.com_offset) < 1e-12  # COM over the contact point
    assert eq.normal_force == pytest.approx(CargoParameters().total_mass * 9.81, rel=1e-12)
    assert abs(eq.tangential_force) < 1e-9


@pytest.mark.parametrize("payload", [0.0, 50.0, 150.0, 200.0])
def test_equilibrium_is_at_rest(cargo, payload):
    p = cargo.parameter_vector(payload_mass=payload)
    eq = equilibrium(cargo, p)
    acceleration = cargo.evaluate(cargo.flow["roll"], eq.state, p)[4:]
    assert np.max(np.abs(acceleration)) < 1e-10
    assert abs(eq.com_offset) < 1e-12


def test_unloaded_robot_balanced_in_reference_posture(cargo):
    """model.md: at 0 kg and θ1 = θ2 = 0 the COM lies within 2 mm of the contact vertical."""
    p = cargo.parameter_vector(payload_mass=0.0)
    x = cargo.state((0.0, 0.42, 0.0, 0.0))
    pts = cargo.evaluate(cargo.points, x, p)
    com = pts[:, cargo.point_names.index("total_com")]
    contact = pts[:, cargo.point_names.index("contact")]
    assert abs(com[0] - contact[0]) < 0.002
    payload_point = pts[:, cargo.point_names.index("payload")]
    assert abs(payload_point[0] - contact[0]) < 0.003  # "in line with the COM and the contact point"
    standing = equilibrium(cargo, p)
    assert standing.com[1] == pytest.approx(CargoParameters().rest_leg_length, abs=0.005)  # L_leg,rest


def test_eq17_at_100kg():
    par = CargoParameters()
    assert eq17_frequency(par, 100.0) == pytest.approx(2.633, abs=0.002)
    assert eq17_frequency(par, 100.0, with_motor_inertia=True) == pytest.approx(2.572, abs=0.002)


def test_linearised_hip_mode_near_eq17(cargo):
    """The full model's hip mode lies near Eq. 17 at 100 kg (Fig. 8: close at high payloads)."""
    p = cargo.parameter_vector(payload_mass=100.0)
    modes = linearised_frequencies(cargo, equilibrium(cargo, p), p)
    assert modes.frequencies[0] < modes.frequencies[1]
    assert modes.hip_frequency == pytest.approx(eq17_frequency(CargoParameters(), 100.0, True), rel=0.05)
    assert 0 < modes.rocking_frequency < modes.hip_frequency


@pytest.mark.parametrize("payload", [0.0, 100.0, 200.0])
def test_locked_hip_rocks_like_rigid_body_on_circular_foot(cargo, payload):
    """Very stiff hip spring: the rocking mode is a rigid body rolling on a circle.

    Closed form: ω² = m g (R − h) / (J_c + m h²), with h the COM height above
    the ground and J_c the body's inertia about its COM at equilibrium.
    """
    p = cargo.parameter_vector(payload_mass=payload, spring_stiffness=1e9)
    eq = equilibrium(cargo, p)
    par = CargoParameters()
    pts = cargo.evaluate(cargo.points, eq.state, p)
    names = cargo.point_names
    com = pts[:, names.index("total_com")]
    bodies = [("lower_body_com", par.lower_body_mass, par.lower_body_inertia_com),
              ("upper_body_com", par.upper_body_mass, par.upper_body_inertia_com),
              ("payload", payload, 0.0)]
    mass = sum(m for _, m, _ in bodies)
    inertia = sum(j + m * np.sum((pts[:, names.index(n)] - com) ** 2) for n, m, j in bodies)
    h = com[1]
    omega = math.sqrt(mass * 9.81 * (0.42 - h) / (inertia + mass * h**2))
    modes = linearised_frequencies(cargo, eq, p)
    assert modes.rocking_frequency == pytest.approx(omega / (2 * math.pi), rel=1e-5)


def test_foot_radius_below_com_height_is_unstable():
    """Tumbler effect: with R_foot below the COM height the standing posture cannot be stable."""
    model = CargoModel(CargoParameters())
    p = model.parameter_vector(payload_mass=100.0, foot_radius=0.25)
    eq = equilibrium(model, p, guess=(0.04, -0.02))
    modes = linearised_frequencies(model, eq, p)
    assert np.isnan(modes.frequencies).any()


@pytest.mark.parametrize("override, key", [
    ({"payload_mass": -1.0}, "payload_mass"),
    ({"foot_radius": 0.0}, "foot_radius"),
    ({"spring_stiffness": -5}, "spring_stiffness"),
    ({"gear_efficiency": 1.5}, "gear_efficiency"),
    ({"controller_efficiency": 0.0}, "controller_efficiency"),
    ({"upper_body_mass": "heavy"}, "upper_body_mass"),
    ({"no_such_thing": 1.0}, "no_such_thing"),
    ({"payload_point": [0.1]}, "payload_point"),
])
def test_impossible_parameters_rejected(override, key):
    with pytest.raises(ParameterError) as info:
        CargoParameters.from_mapping(override, where="model.parameters")
    assert info.value.key == f"model.parameters.{key}"
    message = str(info.value)
    assert key in message
    assert "range" in message or "expected" in message or "unknown" in message


def test_overrides_apply_and_keep_the_rest():
    par = CargoParameters.from_mapping({"payload_mass": 25, "spring_stiffness": 3000.0})
    assert par.payload_mass == 25.0 and par.spring_stiffness == 3000.0
    assert par.foot_radius == CargoParameters().foot_radius
