"""One period of a Cargo orbit as named time series: the states and what a researcher derives from them.

The shooting solver samples the converged orbit segment by segment
(``ShootingResult.samples``: each segment's start and about
``samples_per_segment`` points, an event time twice, before and after its
reset). :func:`orbit_series` evaluates the model's output Functions on
those samples, vectorised: the total COM, the foot clearance, the hip
angle, deflection, rate and torques, the motor speed and current. The same
columns go to ``orbit.csv`` and ``orbit.npz`` and into the orbit figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from cargo_opt.hybrid.shooting import ShootingResult
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.report.arrays import write_npz
from cargo_opt.report.tables import write_csv


#: Units of Cargo's state (foot-circle centre, absolute body angles, their rates).
STATE_UNITS = {"x_C": "m", "y_C": "m", "theta2": "rad", "theta1": "rad", "dx_C": "m/s", "dy_C": "m/s",
               "dtheta2": "rad/s", "dtheta1": "rad/s"}


@dataclass(frozen=True)
class OrbitSeries:
    """The orbit over one period: ``columns`` maps a name to (unit, values), one value per sample.

    ``t`` [s] starts at the section and is non-decreasing; ``mode`` names
    each sample's contact mode; ``events`` holds, per transition, its kind,
    time [s] and the index of its pre-reset sample; ``segments`` the
    (mode, start, end [s]) of every segment.
    """

    t: np.ndarray
    mode: np.ndarray
    columns: dict[str, tuple[str, np.ndarray]]
    events: tuple[tuple[str, float, int], ...]
    segments: tuple[tuple[str, float, float], ...]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name][1]


def _evaluate(function: ca.Function, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A model Function (t, x, p) on every sample; shape (n, outputs)."""
    return np.asarray(function.map(t.size)(t[None, :], x.T, p)).T


def orbit_series(model: CargoModel, orbit: ShootingResult) -> OrbitSeries:
    """States and derived quantities of ``orbit`` on its samples (SI units, angles in rad)."""
    samples, p = orbit.samples, orbit.p
    t, x = samples.t, samples.x
    mode = np.asarray(samples.mode)
    columns: dict[str, tuple[str, np.ndarray]] = {}
    for i, name in enumerate(model.system.state_names):
        columns[name] = (STATE_UNITS[name], x[:, i])
    com = _evaluate(model.total_com, t, x, p)
    for i, (name, unit) in enumerate((("com_x", "m"), ("com_y", "m"), ("com_dx", "m/s"), ("com_dy", "m/s"))):
        columns[name] = (unit, com[:, i])
    columns["foot_clearance"] = ("m", _evaluate(model.contact_kinematics, t, x, p)[:, 0])
    hip = dict(zip(model.hip_names, _evaluate(model.hip, t, x, p).T))
    columns["hip_angle"] = ("rad", hip["angle"])
    columns["hip_deflection"] = ("rad", hip["angle"] - model.parameters.spring_rest_angle)
    columns["hip_rate"] = ("rad/s", hip["rate"])
    columns["hip_torque"] = ("N m", hip["torque"])
    columns["spring_torque"] = ("N m", hip["spring_torque"])
    drive = dict(zip(model.drivetrain_names, _evaluate(model.drivetrain, t, x, p).T))
    columns["motor_speed"] = ("rad/s", drive["motor_speed"])
    columns["current"] = ("A", drive["current"])
    starts = orbit.t_section + np.concatenate([[0.0], np.cumsum(orbit.durations)])
    segments = tuple((m, float(a), float(b)) for m, a, b in zip(orbit.sequence.modes, starts[:-1], starts[1:]))
    events = []
    for transition, time in zip(orbit.sequence.transitions, orbit.event_times):
        at = np.flatnonzero(np.abs(t - time) <= 1e-9 * max(1.0, abs(time)))
        events.append((transition.kind, float(time), int(at[0])))
    return OrbitSeries(t, mode, columns, tuple(events), segments)


def _headers(series: OrbitSeries) -> list[str]:
    return ["t_s", "mode"] + [f"{name}_{unit.replace(' ', '').replace('/', '_per_')}" if unit else name
                              for name, (unit, _) in series.columns.items()]


def write_orbit_csv(series: OrbitSeries, path: Path) -> Path:
    """One row per sample: t [s], mode, then every column (the unit in its header, e.g. ``dx_C_m_per_s``)."""
    values = np.column_stack([v for _, v in series.columns.values()])
    rows = [[repr(float(t)), m, *(repr(float(v)) for v in row)] for t, m, row in zip(series.t, series.mode, values)]
    return write_csv(path, _headers(series), rows)


def write_orbit_npz(series: OrbitSeries, path: Path, extra: dict[str, np.ndarray] | None = None) -> Path:
    """``t``, ``mode``, every column, ``event_kinds``/``event_times``/``event_index``, plus ``extra`` arrays."""
    arrays = {"t": series.t, "mode": series.mode.astype(str), **{name: v for name, (_, v) in series.columns.items()},
              "event_kinds": np.array([k for k, _, _ in series.events], dtype=str),
              "event_times": np.array([t for _, t, _ in series.events]),
              "event_index": np.array([i for _, _, i in series.events], dtype=int)}
    return write_npz(path, {**arrays, **(extra or {})})
