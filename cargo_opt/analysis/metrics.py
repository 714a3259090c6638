"""Per-step and per-cycle metrics of a Cargo run (model.md, "The paper's running protocol").

A *step* runs from one touchdown to the next (Fig. 3); a *torque cycle*
from k/f to (k+1)/f. Integrals (supply energy, hip work, losses, current
charge) come from the simulator's quadratures, integrated under error
control alongside the state, so they are exact to the integrator tolerance;
extrema over time (peak spring torque, foot clearance, motor speed) are
taken over the fixed output grid plus the exact event states.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from cargo_opt.hybrid.simulate import SimulationResult
from cargo_opt.models.cargo.model import CargoModel


@dataclass
class Trajectory:
    """Derived time series of one run on the simulator's output grid (plus event states)."""

    t: np.ndarray  # [s]
    mode: np.ndarray  # mode name per sample
    com: np.ndarray  # total COM (x, y, ẋ, ẏ) [m, m/s], shape (n, 4)
    q_paper: np.ndarray  # the paper's q1..q4, shape (n, 4)
    gap: np.ndarray  # foot clearance y_C − R [m]
    hip_deflection: np.ndarray  # φ_hip − φ_hip,rest [rad]
    spring_torque: np.ndarray  # −c·(φ − φ_rest) [N m]
    spring_energy: np.ndarray  # [J]
    motor_speed: np.ndarray  # φ̇_hip·i_gear [rad/s]
    quadratures: np.ndarray  # accumulated since t0, shape (n, nq)


@functools.lru_cache(maxsize=8)
def _sample_function(model: CargoModel, n: int) -> ca.Function:
    """(t[1×n], X[8×n], p) -> stacked COM (4), paper q (4), hip (5), energies (4), contact (3) per sample.

    One mapped Function per model and sample count, built once: a protocol
    at fixed settings always has the same number of samples.
    """
    t, x, p = model.system.symbols()
    stacked = ca.vertcat(model.total_com(t, x, p), model.paper_q(t, x, p), model.hip(t, x, p),
                         model.energy(t, x, p), model.contact_kinematics(t, x, p))
    return ca.Function("samples", [t, x, p], [stacked]).map(n)


def trajectory(model: CargoModel, result: SimulationResult, p: np.ndarray) -> Trajectory:
    """Evaluate the model's output Functions on every sample of ``result`` (vectorised)."""
    return sampled_trajectory(model, result.t, result.x, result.mode, result.q, p)


def sampled_trajectory(model: CargoModel, t: np.ndarray, x: np.ndarray, mode, quadratures: np.ndarray,
                       p: np.ndarray) -> Trajectory:
    """The derived time series at samples t [s] of states x (n × 8) in modes ``mode`` (a run or an orbit)."""
    values = np.asarray(_sample_function(model, t.size)(t, x.T, p))
    com, q_paper, hip, energy, contact = np.split(values, [4, 8, 13, 17])
    rest = model.parameters.spring_rest_angle
    return Trajectory(
        t=t,
        mode=np.asarray(mode),
        com=com.T,
        q_paper=q_paper.T,
        gap=contact[0],
        hip_deflection=hip[model.hip_names.index("angle")] - rest,
        spring_torque=hip[model.hip_names.index("spring_torque")],
        spring_energy=energy[model.energy_names.index("spring")],
        motor_speed=hip[model.hip_names.index("rate")] * model.parameters.gear_ratio,
        quadratures=quadratures,
    )


@dataclass
class StepMetrics:
    """One step, touchdown to touchdown (SI units; distances normalised where named so)."""

    t_touchdown: float
    duration: float
    length: float  # COM forward travel [m]
    speed: float  # mean COM forward speed [m/s]
    tcot: float  # ∫P_tot dt / (m g Δx)
    cot_mech: float  # ∫T_hip φ̇ dt / (m g Δx)
    duty_factor: float  # stance time / step time
    hop_height: float  # max foot clearance in the step [m]
    liftoff_angle: float  # COM velocity direction at (the first) liftoff [rad]; NaN without flight
    rolling_distance: float  # COM travel while rolling / step length
    sliding_distance: float  # COM travel while sliding / step length
    effective_foot_length: float  # R·(max θ2 − min θ2) during stance [m]
    peak_spring_torque: float  # [N m]
    peak_spring_energy: float  # [J]
    hip_energy: float  # net hip work [J]
    positive_work_share: float  # W+ / (W+ + |W−|)
    q3_touchdown: float  # the paper's q3 at touchdown [rad]
    q4_touchdown: float  # the paper's q4 at touchdown [rad]

    def as_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


def _segment_com_travel(model: CargoModel, segment, p) -> float:
    start = np.asarray(model.total_com(segment.t_start, segment.x_start, p)).ravel()
    end = np.asarray(model.total_com(segment.t_end, segment.x_end, p)).ravel()
    return float(end[0] - start[0])


def step_metrics(model: CargoModel, result: SimulationResult, traj: Trajectory, p: np.ndarray,
                 t_from: float) -> list[StepMetrics]:
    """Metrics of every complete step that starts at or after ``t_from`` [s]."""
    names = result.quadrature_names
    index = {n: names.index(n) for n in names}
    weight = float(p[model.parameter_names.index("payload_mass")] + model.parameters.upper_body_mass
                   + model.parameters.lower_body_mass) * model.parameters.gravity
    radius = float(p[model.parameter_names.index("foot_radius")])
    touchdowns = [e for e in result.events if e.kind == "touchdown"]
    steps = []
    for first, second in zip(touchdowns, touchdowns[1:]):
        if first.time < t_from:
            continue
        segments = [s for s in result.segments if s.t_start >= first.time and s.t_end <= second.time]
        quad = np.sum([s.quadratures for s in segments], axis=0)
        com_start = np.asarray(model.total_com(first.time, first.x_after, p)).ravel()
        com_end = np.asarray(model.total_com(second.time, second.x_before, p)).ravel()
        length = float(com_end[0] - com_start[0])
        duration = second.time - first.time
        stance = [s for s in segments if s.mode != "flight"]
        roll = sum(_segment_com_travel(model, s, p) for s in segments if s.mode == "roll")
        slide = sum(_segment_com_travel(model, s, p) for s in segments if s.mode.startswith("slip"))
        in_step = (traj.t >= first.time) & (traj.t <= second.time)
        flight = in_step & (traj.mode == "flight")
        stance_samples = in_step & (traj.mode != "flight")
        theta2 = np.concatenate([traj.q_paper[stance_samples, 2]] + [
            [model.parameters.hip_angle_offset - s.x_start[2], model.parameters.hip_angle_offset - s.x_end[2]]
            for s in stance])
        liftoffs = [e for e in result.events if e.kind == "liftoff" and first.time <= e.time <= second.time]
        if liftoffs:
            v = np.asarray(model.total_com(liftoffs[0].time, liftoffs[0].x_after, p)).ravel()[2:]
            liftoff_angle = float(np.arctan2(v[1], v[0]))
        else:
            liftoff_angle = float("nan")
        q_touchdown = model.evaluate(model.paper_q, first.x_before, p, first.time)
        work = quad[index["hip_work"]]
        positive = quad[index["positive_hip_work"]]
        absolute = 2 * positive - work
        steps.append(StepMetrics(
            t_touchdown=first.time,
            duration=duration,
            length=length,
            speed=length / duration,
            tcot=quad[index["supply_energy"]] / (weight * length),
            cot_mech=work / (weight * length),
            duty_factor=sum(s.t_end - s.t_start for s in stance) / duration,
            hop_height=float(traj.gap[flight].max()) if flight.any() else 0.0,
            liftoff_angle=liftoff_angle,
            rolling_distance=roll / length,
            sliding_distance=slide / length,
            effective_foot_length=radius * float(np.ptp(theta2)) if theta2.size else 0.0,
            peak_spring_torque=float(np.abs(traj.spring_torque[in_step]).max()),
            peak_spring_energy=float(traj.spring_energy[in_step].max()),
            hip_energy=float(work),
            positive_work_share=float(positive / absolute) if absolute > 0 else float("nan"),
            q3_touchdown=float(q_touchdown[2]),
            q4_touchdown=float(q_touchdown[3]),
        ))
    return steps


@dataclass
class CycleMetrics:
    """One torque cycle [k/f, (k+1)/f]."""

    index: int
    speed: float  # mean COM forward speed [m/s]
    has_flight: bool
    mean_abs_current: float  # cycle mean of |I| [A]
    max_motor_speed: float  # [rad/s]
    max_hip_deflection: float  # max |φ − φ_rest| [rad]

    def as_dict(self) -> dict:
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v) if k != "index" else int(v))
                for k, v in asdict(self).items()}


def cycle_metrics(result: SimulationResult, traj: Trajectory, frequency: float, cycles: int) -> list[CycleMetrics]:
    """Metrics of each of the ``cycles`` torque cycles (the output grid must contain k/f)."""
    period = 1.0 / frequency
    current_index = result.quadrature_names.index("current_charge")
    flights = [(s.t_start, s.t_end) for s in result.segments if s.mode == "flight"]
    out = []
    for k in range(cycles):
        start, end = k * period, (k + 1) * period
        i0 = _sample_at(traj.t, start)
        i1 = _sample_at(traj.t, end)
        window = slice(i0, i1 + 1)
        out.append(CycleMetrics(
            index=k,
            speed=float(traj.com[i1, 0] - traj.com[i0, 0]) / period,
            has_flight=any(a < end and b > start for a, b in flights),
            mean_abs_current=float(traj.quadratures[i1, current_index] - traj.quadratures[i0, current_index]) / period,
            max_motor_speed=float(np.abs(traj.motor_speed[window]).max()),
            max_hip_deflection=float(np.abs(traj.hip_deflection[window]).max()),
        ))
    return out


def _sample_at(times: np.ndarray, t: float) -> int:
    """Index of the grid sample at time ``t`` (the last one where an event doubles it)."""
    i = int(np.searchsorted(times, t + 1e-9 * max(1.0, abs(t)), side="right")) - 1
    if i < 0 or abs(times[i] - t) > 1e-7 * max(1.0, abs(t)):
        raise ValueError(f"time {t:.9g} s is not on the output grid")
    return i
