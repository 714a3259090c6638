"""The drivetrain chain of Eqs. 11–14, read as ``docs/model.md`` reads them.

- Eq. 11: T_mot = T_hip/η_gear in forward drive (T_hip·φ̇_hip > 0), else T_hip·η_gear;
  T_mot is on the hip side of the gearbox.
- Eq. 12: P_mot = T_mot·φ̇_hip.
- Eq. 13: I = T_mot/(i_gear·k_m) (the printed form omits i_gear, which would give
  hundreds of amperes) and P_el = P_mot + I²·R_mot.
- Eq. 14: P_tot = P_idle + P_comp + P_el/η_c when P_el ≥ 0, P_el·η_c when the
  motor recovers energy (the printed P_el·η_c would make COT_mech/TCOT exceed
  0.85 where the paper reports 0.64–0.70).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass
class Drivetrain:
    """Symbolic drivetrain quantities along a motion."""

    hip_power: ca.SX  # T_hip·φ̇_hip [W], mechanical power into the hip
    motor_torque: ca.SX  # T_mot [N m], hip side
    motor_power: ca.SX  # P_mot [W]
    current: ca.SX  # I [A]
    electric_power: ca.SX  # P_el [W]
    total_power: ca.SX  # P_tot [W]
    motor_speed: ca.SX  # φ̇_hip·i_gear [rad/s]


def drivetrain(hip_torque: ca.SX, hip_rate: ca.SX, par) -> Drivetrain:
    """Eqs. 11–14 for hip torque T_hip [N m] and hip angular rate φ̇_hip [rad/s]."""
    hip_power = hip_torque * hip_rate
    motor_torque = ca.if_else(hip_power > 0, hip_torque / par.gear_efficiency, hip_torque * par.gear_efficiency)
    motor_power = motor_torque * hip_rate
    current = motor_torque * par.motor_current_per_torque
    electric = motor_power + current**2 * par.motor_resistance
    supply = ca.if_else(electric >= 0, electric / par.controller_efficiency, electric * par.controller_efficiency)
    total = par.controller_idle_power + par.computer_power + supply
    return Drivetrain(
        hip_power=hip_power,
        motor_torque=motor_torque,
        motor_power=motor_power,
        current=current,
        electric_power=electric,
        total_power=total,
        motor_speed=hip_rate * par.gear_ratio,
    )
