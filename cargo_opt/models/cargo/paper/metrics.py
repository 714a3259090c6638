"""Per-step and per-cycle metrics of a Cargo run (model.md, "The paper's running protocol").

A *step* runs from one touchdown to the next (Fig. 3); a *torque cycle*
from k/f to (k+1)/f. Integrals (supply energy, hip work, losses, current
charge) come from the simulator's quadratures, integrated under error
control alongside the state, so they are exact to the integrator tolerance;
extrema over time (peak spring torque, motor speed) are taken over the
fixed output grid plus the exact event states. The foot clearance's maximum
in flight is the apex itself, between samples (:func:`apex_clearance`): an
optimum sits on the 2 mm hop bound, which the NLP enforces at the exact
apex, and a sampled maximum would fall short of it.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit
from cargo_opt.hybrid.buffers import Evaluator
from cargo_opt.hybrid.simulation import SimulationResult
from cargo_opt.models.cargo.model import CargoModel


@dataclass
class Trajectory:
    """Derived time series of one run on the simulator's output grid (plus event states)."""

    t: np.ndarray  # [s]
    mode: np.ndarray  # mode name per sample
    q_paper: np.ndarray  # the paper's q1..q4, shape (n, 4)
    gap: np.ndarray  # foot clearance y_C − R − h [m]
    gap_rate: np.ndarray  # its rate, the foot's normal velocity [m/s]
    hip_deflection: np.ndarray  # φ_hip − φ_hip,rest [rad]
    spring_torque: np.ndarray  # −c·(φ − φ_rest) [N m]
    spring_energy: np.ndarray  # [J]
    motor_speed: np.ndarray  # φ̇_hip·i_gear [rad/s]
    quadratures: np.ndarray  # accumulated since t0, shape (n, nq)


#: Sizes of the compiled maps that samples are evaluated in, the largest that fits first: a loop in compiled
#: code per chunk, and only these few libraries to compile (once per machine) whatever the number of samples.
CHUNKS = (512, 64, 8, 1)
#: What each stacked output Function evaluates at a point: the model's functions in order (see :func:`_stacked`).
#: ``points``, at event states and cycle bounds: the total COM (4), the paper's q (4), the hip (5), the energies (4)
#: and the contact (3); ``samples``, at every output sample: the paper's q, the hip, the spring energy and the
#: contact (the trajectory's series; the COM and the other energies, most of the work of ``points``, are not
#: needed there).
STACKS = {"points": ("total_com", "paper_q", "hip", "energy", "contact_kinematics"),
          "samples": ("paper_q", "hip", "spring_energy", "contact_kinematics")}


def _spring_energy(model: CargoModel, t, x, p):
    """The spring's energy [J] alone, the entry of ``model.energy`` the trajectory's series need."""
    return model.energy(t, x, p)[model.energy_names.index("spring")]


@functools.lru_cache(maxsize=8)
def _stacked(model: CargoModel, stack: str) -> ca.Function:
    """(t, x, p) -> the outputs of :data:`STACKS` ``[stack]`` stacked, at one point (SX)."""
    t, x, p = model.system.symbols()
    parts = [_spring_energy(model, t, x, p) if name == "spring_energy" else getattr(model, name)(t, x, p)
             for name in STACKS[stack]]
    return ca.Function(stack, [t, x, p], [ca.densify(ca.vertcat(*parts))], {"cse": True})


@functools.lru_cache(maxsize=32)
def _stack_evaluator(model: CargoModel, stack: str, n: int) -> Evaluator:
    """The stacked outputs of :func:`_stacked` at n points: (t (n), X (8 × n), p) -> (outputs × n).

    One map per model family (``CargoModel.family``: the design parameters
    enter through p), stack and size (one of ``CHUNKS``), the whole map
    compiled by the JIT unless it is off (the loop over the points in
    compiled code; the same floating-point results as the virtual machine),
    evaluated through buffers. Not thread-safe (shared buffers), as the
    simulator's evaluators.
    """
    mapped = _stacked(model, stack).map(f"{stack}_{n}", "serial", n, [2], [])  # p shared
    return Evaluator(jit.compile_function(mapped) if jit.enabled() else mapped, ("i0", "i1", "i2"), ("o0",))


def _evaluate_points(model: CargoModel, t: np.ndarray, x: np.ndarray, p: np.ndarray, stack: str = "points"
                     ) -> np.ndarray:
    """The stacked outputs of ``stack`` (outputs × n) at n points t [s] (n), x (n × 8), in chunks of the
    ``CHUNKS`` sizes."""
    out, start = [], 0
    while start < t.size:
        size = next(c for c in CHUNKS if c <= t.size - start)
        out.append(_stack_evaluator(model.family, stack, size)(t[start:start + size], x[start:start + size].T, p)[0])
        start += size
    return np.hstack(out) if out else np.zeros((_stacked(model.family, stack).size1_out(0), 0))


def trajectory(model: CargoModel, result: SimulationResult, p: np.ndarray) -> Trajectory:
    """Evaluate the model's output Functions on every sample of ``result`` (vectorised)."""
    return sampled_trajectory(model, result.t, result.x, result.mode, result.q, p)


def sampled_trajectory(model: CargoModel, t: np.ndarray, x: np.ndarray, mode, quadratures: np.ndarray,
                       p: np.ndarray) -> Trajectory:
    """The derived time series at samples t [s] of states x (n × 8) in modes ``mode`` (a run or an orbit)."""
    values = _evaluate_points(model, t, x, p, "samples")
    q_paper, hip, spring_energy, contact = np.split(values, [4, 9, 10])
    rest = model.parameters.spring_rest_angle
    return Trajectory(
        t=t,
        mode=np.asarray(mode),
        q_paper=q_paper.T,
        gap=contact[0],
        gap_rate=contact[1],
        hip_deflection=hip[model.hip_names.index("angle")] - rest,
        spring_torque=hip[model.hip_names.index("spring_torque")],
        spring_energy=spring_energy[0],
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


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index ranges [lo_k, hi_k) as a padded matrix: (indices (k × L), valid (k × L)), L the longest range.

    Reductions along the rows of ``values[indices]`` (invalid entries
    filled) take each range's entries in their order, as a loop over the
    range would.
    """
    width = int(np.max(hi - lo, initial=0))
    indices = lo[:, None] + np.arange(width)
    valid = indices < hi[:, None]
    return np.where(valid, indices, 0), valid


def _range_max(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, where=None, fill=-np.inf) -> np.ndarray:
    """Per range [lo_k, hi_k): the greatest of ``values`` (where ``where`` holds), ``fill`` if none."""
    indices, valid = _ranges(lo, hi)
    if where is not None:
        valid &= where[indices]
    return np.max(np.where(valid, values[indices], fill), axis=1, initial=fill)


def apex_clearance(traj: Trajectory, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per sample range [lo_k, hi_k): the greatest foot clearance in flight [m], at the apex itself; -inf
    where the range has no flight sample.

    The sampled maximum is refined on the interval between the two flight
    samples around it where the clearance's rate changes sign: the cubic
    Hermite through both samples' clearance and rate (exact values of the
    flow, so the error is of fourth order in the sample spacing) has its
    maximum there. A maximum at a range's or a flight's end stays the sample.
    """
    flight = traj.mode == "flight"
    indices, valid = _ranges(lo, hi)
    valid &= flight[indices]
    values = np.where(valid, traj.gap[indices], -np.inf)
    if values.shape[1] == 0:  # every range empty
        return np.full(lo.size, -np.inf)
    rows, column = np.arange(lo.size), np.argmax(values, axis=1)
    best, k = values[rows, column], indices[rows, column]
    i0 = np.where(traj.gap_rate[k] > 0, k, k - 1)
    i1 = i0 + 1
    inside = np.isfinite(best) & (i0 >= lo) & (i1 < hi)
    i0, i1 = np.clip(i0, 0, traj.t.size - 1), np.clip(i1, 0, traj.t.size - 1)
    inside &= flight[i0] & flight[i1] & (traj.t[i1] > traj.t[i0])
    inside &= (traj.gap_rate[i0] >= 0) & (traj.gap_rate[i1] <= 0)
    step = traj.t[i1] - traj.t[i0]
    refined = _hermite_maximum(traj.gap[i0], traj.gap[i1], traj.gap_rate[i0] * step, traj.gap_rate[i1] * step)
    return np.where(inside, np.maximum(best, refined), best)


def _hermite_maximum(g0: np.ndarray, g1: np.ndarray, v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
    """The maximum over s in [0, 1] of the cubic Hermite with values g0, g1 and derivatives v0, v1 (by s).

    Its critical points are the roots of 3a s² + 2b s + c; the maximum is at
    one of them (clipped into [0, 1]) or an end, so the largest of the four
    values is it.
    """
    a, b, c = 2 * g0 - 2 * g1 + v0 + v1, -3 * g0 + 3 * g1 - 2 * v0 - v1, v0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = -(b + np.copysign(np.sqrt(np.maximum(b * b - 3 * a * c, 0.0)), b))
        roots = [np.nan_to_num(q / (3 * a)), np.nan_to_num(c / q)]
    cubic = [a * s ** 3 + b * s ** 2 + c * s + g0 for s in (np.clip(r, 0.0, 1.0) for r in roots)]
    return np.maximum(np.maximum(g0, g1), np.maximum(*cubic))


def _range_sum(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, where=None) -> np.ndarray:
    """Per range [lo_k, hi_k): the sum of ``values`` rows (where ``where`` holds), added in order from 0.

    In order, one entry after the other (no pairwise summation), so that
    each sum is the one a loop over the range gives, to the last bit.
    """
    indices, valid = _ranges(lo, hi)
    if where is not None:
        valid &= where[indices]
    total = np.zeros((lo.size, *values.shape[1:]))
    for j in range(indices.shape[1]):
        mask = valid[:, j].reshape(-1, *([1] * (values.ndim - 1)))
        total = total + np.where(mask, values[indices[:, j]], 0.0)
    return total


def step_metrics(model: CargoModel, result, traj: Trajectory, p: np.ndarray, t_from: float) -> list[StepMetrics]:
    """Metrics of every complete step that starts at or after ``t_from`` [s].

    ``result``: a SimulationResult or a
    :class:`~cargo_opt.hybrid.simulation.LoggedRun` (its ``log`` is read).
    Computed over whole columns of the event log, segments and samples (no
    loop over samples or events); the point evaluations (COM at the
    touchdowns, segment ends and liftoffs, the paper's q at touchdown) are
    one vectorised call.
    """
    log, names = result.log, result.quadrature_names
    robot_weight = float(model.weight(p))
    radius = float(p[model.parameter_names.index("foot_radius")])
    offset = model.parameters.hip_angle_offset
    touchdown = log.event_kind == "touchdown"
    td_time = log.event_time[touchdown]
    td_before, td_after = log.event_x_before[touchdown], log.event_x_after[touchdown]
    first = np.flatnonzero(td_time[:-1] >= t_from)
    if first.size == 0:
        return []
    a, b = td_time[first], td_time[first + 1]
    # segments of a step: start at or after its first touchdown, end at or before its second (a contiguous range)
    lo = np.searchsorted(log.segment_start, a, side="left")
    hi = np.searchsorted(log.segment_end, b, side="right")
    kinds = {m: (m == "roll", m.startswith("slip"), m != "flight") for m in set(log.segment_mode)}
    roll, slip, stance = (np.array([kinds[m][j] for m in log.segment_mode], dtype=bool) for j in range(3))
    liftoff = log.event_kind == "liftoff"
    lift_time, lift_after = log.event_time[liftoff], log.event_x_after[liftoff]
    # a step's liftoff: the first at or after its first touchdown, if before its second
    if lift_time.size:
        k = np.minimum(np.searchsorted(lift_time, a, side="left"), lift_time.size - 1)
        has_liftoff = (lift_time[k] >= a) & (lift_time[k] <= b)
    else:
        k, has_liftoff = np.zeros(a.size, dtype=int), np.zeros(a.size, dtype=bool)
    n, ns = a.size, log.segment_start.size
    states = np.vstack([td_after[first], td_before[first + 1], td_before[first], log.segment_x_start,
                        log.segment_x_end, lift_after[k[has_liftoff]]])
    times = np.concatenate([a, b, a, log.segment_start, log.segment_end, lift_time[k[has_liftoff]]])
    values = _evaluate_points(model, times, states, p)
    com_x, q_paper = values[0], values[4:8]
    spring_torque = values[8 + model.hip_names.index("spring_torque")]
    spring_energy = values[13 + model.energy_names.index("spring")]
    seg_com_start, seg_com_end = com_x[3 * n:3 * n + ns], com_x[3 * n + ns:3 * n + 2 * ns]
    quad = _range_sum(log.segment_quadratures, lo, hi)
    length = com_x[n:2 * n] - com_x[:n]
    duration = b - a
    travel = seg_com_end - seg_com_start
    rolled, slid = _range_sum(travel, lo, hi, roll), _range_sum(travel, lo, hi, slip)
    stance_time = _range_sum(log.segment_end - log.segment_start, lo, hi, stance)
    # the samples of a step: from its first touchdown to its second, both included
    i0 = np.searchsorted(traj.t, a, side="left")
    i1 = np.searchsorted(traj.t, b, side="right")
    flight = traj.mode == "flight"
    theta2 = traj.q_paper[:, 2]
    ends = offset - np.concatenate([log.segment_x_start[:, 2], log.segment_x_end[:, 2]])
    ends_stance = np.concatenate([stance, stance])
    theta_lo, theta_hi = np.concatenate([lo, lo + ns]), np.concatenate([hi, hi + ns])
    theta_max = np.maximum(_range_max(theta2, i0, i1, ~flight),
                           np.maximum(*np.split(_range_max(ends, theta_lo, theta_hi, ends_stance), 2)))
    theta_min = -np.maximum(_range_max(-theta2, i0, i1, ~flight),
                            np.maximum(*np.split(_range_max(-ends, theta_lo, theta_hi, ends_stance), 2)))
    has_theta = np.isfinite(theta_max)
    gap = apex_clearance(traj, i0, i1)
    torque = np.maximum(_range_max(np.abs(traj.spring_torque), i0, i1),
                        np.maximum(np.abs(spring_torque[:n]), np.abs(spring_torque[n:2 * n])))
    energy = np.maximum(_range_max(traj.spring_energy, i0, i1), np.maximum(spring_energy[:n], spring_energy[n:2 * n]))
    velocity = values[2:4, 3 * n + 2 * ns:]
    liftoff_angle = np.full(n, np.nan)
    liftoff_angle[has_liftoff] = np.arctan2(velocity[1], velocity[0])
    work, positive = quad[:, names.index("hip_work")], quad[:, names.index("positive_hip_work")]
    absolute = 2 * positive - work
    with np.errstate(divide="ignore", invalid="ignore"):
        tcot = quad[:, names.index("supply_energy")] / (robot_weight * length)
        cot_mech = work / (robot_weight * length)
        share = np.where(absolute > 0, positive / absolute, np.nan)
        columns = zip(a, duration, length, length / duration, tcot, cot_mech, stance_time / duration,
                      np.where(np.isfinite(gap), gap, 0.0), liftoff_angle, rolled / length, slid / length,
                      np.where(has_theta, radius * (theta_max - theta_min), 0.0), torque, energy, work, share,
                      q_paper[2, 2 * n:3 * n], q_paper[3, 2 * n:3 * n])
    return [StepMetrics(*map(float, row)) for row in columns]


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


def cycle_metrics(model: CargoModel, result, traj: Trajectory, p: np.ndarray, frequency: float, cycles: int
                  ) -> list[CycleMetrics]:
    """Metrics of each of the ``cycles`` torque cycles (the output grid must contain k/f), over whole columns.

    ``result``: a SimulationResult or a
    :class:`~cargo_opt.hybrid.simulation.LoggedRun` (its ``log`` and its
    samples' states are read: the COM at the cycle bounds, one vectorised
    call at p).
    """
    period = 1.0 / frequency
    log, current_index = result.log, result.quadrature_names.index("current_charge")
    bounds = _samples_at(traj.t, np.arange(cycles + 1) * period)
    com_x = _evaluate_points(model, traj.t[bounds], result.x[bounds], p)[0]
    i0, i1 = bounds[:-1], bounds[1:]
    start, end = np.arange(cycles) * period, np.arange(1, cycles + 1) * period
    flight = log.segment_mode == "flight"
    a, b = log.segment_start[flight], log.segment_end[flight]
    has_flight = np.any((a[None, :] < end[:, None]) & (b[None, :] > start[:, None]), axis=1)
    speed = (com_x[1:] - com_x[:-1]) / period
    current = (traj.quadratures[i1, current_index] - traj.quadratures[i0, current_index]) / period
    motor = _range_max(np.abs(traj.motor_speed), i0, i1 + 1)
    deflection = _range_max(np.abs(traj.hip_deflection), i0, i1 + 1)
    return [CycleMetrics(k, float(v), bool(f), float(c), float(m), float(d))
            for k, (v, f, c, m, d) in enumerate(zip(speed, has_flight, current, motor, deflection))]


def _samples_at(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Indices of the grid samples at times ``t`` (the last one where an event doubles it)."""
    i = np.searchsorted(times, t + 1e-9 * np.maximum(1.0, np.abs(t)), side="right") - 1
    off = (i < 0) | (np.abs(times[np.maximum(i, 0)] - t) > 1e-7 * np.maximum(1.0, np.abs(t)))
    if np.any(off):
        raise ValueError(f"time {t[np.argmax(off)]:.9g} s is not on the output grid")
    return i
