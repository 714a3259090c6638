"""The exact per-period numbers of a Cargo orbit: cost of transport, speed, hop height, limit maxima.

Integrals (supply energy, hip work, current charge) are the shooting
integrators' quadratures over one period, the distance is the orbit's shift
along x_C (on a periodic orbit the COM travels exactly as far as the
contact point's reference), and extrema (motor speed, spring torque, hip
deflection) are taken over the orbit's samples plus its event states, the
clearance at the exact apex (:func:`~cargo_opt.models.cargo.paper.metrics.apex_clearance`).
"""

from __future__ import annotations

import numpy as np

from cargo_opt.hybrid.shooting import ShootingResult
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.paper.metrics import apex_clearance, sampled_trajectory


def orbit_metrics(model: CargoModel, orbit: ShootingResult) -> dict:
    """Exact per-period numbers of a Cargo orbit (SI units; see the module docs).

    ``tcot`` = ∫P_supply dt / (m g Δx) (Eq. 16), ``cot_mech`` = ∫T_hip φ̇ dt /
    (m g Δx), ``speed`` = Δx / period [m/s], ``mean_abs_current`` [A] the
    period mean of |I|, ``hop_height`` [m] the largest foot clearance in
    flight (0 without flight), ``duty_factor`` the stance share of the
    period, ``max_motor_speed`` [rad/s], ``max_hip_deflection`` [rad],
    ``peak_spring_torque`` [N m].
    """
    p = orbit.p
    names = model.system.quadrature_names
    quad = dict(zip(names, orbit.quadratures))
    samples = orbit.samples
    traj = sampled_trajectory(model, samples.t, samples.x, samples.mode,
                              np.zeros((samples.t.size, len(names))), p)
    distance = float(orbit.shift[0])
    period = orbit.period
    weight_distance = float(model.weight(p)) * distance
    flight = traj.mode == "flight"
    stance_time = float(sum(h for h, m in zip(orbit.durations, orbit.sequence.modes) if m != "flight"))
    return {
        "tcot": quad["supply_energy"] / weight_distance,
        "cot_mech": quad["hip_work"] / weight_distance,
        "speed": distance / period,
        "period": period,
        "step_length": distance,
        "supply_energy": quad["supply_energy"],
        "hip_work": quad["hip_work"],
        "mean_abs_current": quad["current_charge"] / period,
        "hop_height": float(apex_clearance(traj, np.array([0]), np.array([samples.t.size]))[0]) if flight.any()
        else 0.0,
        "duty_factor": stance_time / period,
        "max_motor_speed": float(np.abs(traj.motor_speed).max()),
        "max_hip_deflection": float(np.abs(traj.hip_deflection).max()),
        "peak_spring_torque": float(np.abs(traj.spring_torque).max()),
    }
