"""Every physical quantity of the Cargo model, in one validated structure.

Defaults are Table I and Table II of the seed paper plus the reconstruction
constants of ``docs/model.md``; SI units and radians throughout.
Any subset can be overridden from a mapping (e.g. a YAML problem file);
unknown keys and impossible values are rejected with a message naming the key
and the accepted range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cargo_opt.robots.parameters import FRACTION, NON_NEGATIVE, POSITIVE, ParameterError, ValidatedParameters
from cargo_opt.robots.parameters import spec as _spec

__all__ = ["FRACTION", "NON_NEGATIVE", "POSITIVE", "CargoParameters", "ParameterError"]


@dataclass(frozen=True)
class CargoParameters(ValidatedParameters):
    """Table I/II quantities and the geometric reconstruction of model.md.

    Points given in body frames: ``e1`` is the upper-body frame (origin at the
    hip H, x-axis along the upper body); ``e2`` is the lower-body frame (origin
    at the foot reference point F, aligned with the world at θ2 = 0).
    """

    # masses and inertias
    upper_body_mass: float = _spec(19.287, "kg", "m1, upper body (without payload)", "Table I", **POSITIVE)
    lower_body_mass: float = _spec(13.687, "kg", "m2, lower body (leg and foot)", "Table I", **POSITIVE)
    payload_mass: float = _spec(100.0, "kg", "m_pl, point mass at the payload point", "Table I (0..200)", **NON_NEGATIVE)
    upper_body_inertia_hip: float = _spec(2.890, "kg m^2", "J_1,hj, upper body inertia about the hip", "Table I", **POSITIVE)
    lower_body_inertia_hip: float = _spec(0.627, "kg m^2", "J_2,hj, lower body inertia about the hip", "Table I", **POSITIVE)
    motor_inertia_hip: float = _spec(0.396, "kg m^2", "J_mot,hj, reflected motor inertia, energy 1/2 J (dphi_hip)^2", "Table I", **NON_NEGATIVE)
    # geometry
    upper_body_com: tuple[float, float] = _spec((0.355, 0.002), "m", "upper body COM in e1", "Table I", length=2)
    lower_body_com: tuple[float, float] = _spec((-0.171, 0.308), "m", "lower body COM in e2", "Table I", length=2)
    payload_point: tuple[float, float] = _spec((0.229, -0.043), "m", "payload point P in e1", "Table I", length=2)
    hip_length: float = _spec(0.441, "m", "l_hip, distance F to hip H", "Table I", **POSITIVE)
    foot_angle: float = _spec(2.123, "rad", "phi_foot, direction of H from F in e2", "Table I", low=0.0, high=math.pi)
    foot_radius: float = _spec(0.42, "m", "R_foot, radius of the foot circle", "Table I", **POSITIVE)
    rest_leg_length: float = _spec(0.36, "m", "L_leg,rest, contact point to COM (informational)", "Table I", **POSITIVE)
    # hip: spring, damper
    spring_stiffness: float = _spec(2276.0, "N m/rad", "c, hip spring stiffness", "Table I", **POSITIVE)
    hip_damping: float = _spec(1.3, "N m s/rad", "d, hip damping", "Table I", **NON_NEGATIVE)
    spring_rest_angle: float = _spec(1.763, "rad", "phi_hip,rest, hip angle with the spring at rest", "Table I", low=0.0, high=2 * math.pi)
    hip_angle_offset: float = _spec(1.6962, "rad", "phi_hip0, hip angle at theta1 = theta2 = 0", "model.md calibration", low=0.0, high=2 * math.pi)
    # ground contact
    friction_coefficient: float = _spec(0.28, "-", "mu, Coulomb friction (static = dynamic)", "Table I", **NON_NEGATIVE)
    normal_restitution: float = _spec(0.0, "-", "epsilon_N; only plastic impacts (0) are modelled", "Table I", low=0.0, high=0.0)
    tangential_restitution: float = _spec(0.0, "-", "epsilon_T; only plastic impacts (0) are modelled", "Table I", low=0.0, high=0.0)
    gravity: float = _spec(9.81, "m/s^2", "g", "standard", **POSITIVE)
    # drivetrain (Eqs. 11-14 as model.md reads them)
    gear_ratio: float = _spec(148.0, "-", "i_gear", "Table I", **POSITIVE)
    gear_efficiency: float = _spec(0.95, "-", "eta_gear", "Table I", **FRACTION)
    motor_torque_constant: float = _spec(0.0302, "N m/A", "k_m", "Table I", **POSITIVE)
    motor_resistance: float = _spec(0.3, "ohm", "R_mot", "Table I", **NON_NEGATIVE)
    controller_efficiency: float = _spec(0.9, "-", "eta_c", "Sec. II-C", **FRACTION)
    controller_idle_power: float = _spec(2.0, "W", "P_idle, motor controller idle (the text; Table I swaps the labels)", "Sec. II-C", **NON_NEGATIVE)
    computer_power: float = _spec(0.1, "W", "P_comp, on-board computer", "Sec. II-C", **NON_NEGATIVE)
    # limits of the prototype (Table II)
    max_motor_speed: float = _spec(1257.0, "rad/s", "n_max, |dphi_hip| * i_gear", "Table II", **POSITIVE)
    max_continuous_current: float = _spec(8.27, "A", "I_mot,max, bound on the cycle mean of |I|", "Table II", **POSITIVE)
    max_hip_deflection: float = _spec(0.52, "rad", "|phi_hip - phi_hip,rest| bound", "Table II", **POSITIVE)

    # derived quantities -------------------------------------------------
    @property
    def total_mass(self) -> float:
        """m = m1 + m2 + m_pl [kg]."""
        return self.upper_body_mass + self.lower_body_mass + self.payload_mass

    @property
    def upper_body_inertia_com(self) -> float:
        """Upper body inertia about its own COM [kg m²] (parallel-axis theorem)."""
        x, y = self.upper_body_com
        return self.upper_body_inertia_hip - self.upper_body_mass * (x * x + y * y)

    @property
    def hip_point(self) -> tuple[float, float]:
        """Hip H in e2 [m]: l_hip·(cos φ_foot, sin φ_foot)."""
        return (self.hip_length * math.cos(self.foot_angle), self.hip_length * math.sin(self.foot_angle))

    @property
    def lower_body_inertia_com(self) -> float:
        """Lower body inertia about its own COM [kg m²] (parallel-axis theorem)."""
        hx, hy = self.hip_point
        cx, cy = self.lower_body_com
        return self.lower_body_inertia_hip - self.lower_body_mass * ((cx - hx) ** 2 + (cy - hy) ** 2)

    @property
    def motor_current_per_torque(self) -> float:
        """I / T_mot [A/(N m)], with T_mot on the hip side: 1/(i_gear·k_m)."""
        return 1.0 / (self.gear_ratio * self.motor_torque_constant)


def eq17_frequency(parameters: CargoParameters, payload_mass: float | None = None,
                   with_motor_inertia: bool = False) -> float:
    """Eq. 17, f = √(c/J)/(2π) [Hz], J = J_1,hj + m_pl·|r_pl|² (+ J_mot,hj)."""
    payload = parameters.payload_mass if payload_mass is None else payload_mass
    inertia = parameters.upper_body_inertia_hip + payload * sum(r * r for r in parameters.payload_point)
    if with_motor_inertia:
        inertia += parameters.motor_inertia_hip
    return math.sqrt(parameters.spring_stiffness / inertia) / (2 * math.pi)
