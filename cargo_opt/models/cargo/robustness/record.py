"""The robustness record of one gait: its parameter ranges, its largest disturbances, its sensitivity norm.

With the torque held fixed, each margin is reported two ways (*success*:
the paper's four conditions still hold; *hopping*: the robot still hops
forward), with the condition that ends it and the runs that confirm it:

- ``friction_range``, ``payload_range`` [kg], ``slope_range`` [rad]: by
  continuation of the gait's orbit (:mod:`~cargo_opt.models.cargo.robustness.ranges`);
- ``max_step_down``, ``max_step_up`` [m], ``max_push_forward``,
  ``max_push_backward`` [m/s]: by simulation and bisection
  (:mod:`~cargo_opt.models.cargo.robustness.margins`);
- ``gait_sensitivity_norm`` for a step of the ground, from the linearised
  stride map and checked against simulated small steps
  (:mod:`~cargo_opt.models.cargo.robustness.sensitivity_norm`).

The gait is the orbit the paper's protocol settles into at a given torque
(A, f), or, without one, the minimum-TCOT gait at the payload
(:func:`~cargo_opt.optimisation.gait_finder.find_optimum`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from cargo_opt.analysis.gait import Gait, find_gait
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.robustness.margins import MarginOptions, disturbance_margins
from cargo_opt.models.cargo.robustness.range_parameters import RANGES
from cargo_opt.models.cargo.robustness.ranges import RangeOptions, parameter_range
from cargo_opt.models.cargo.robustness.sensitivity_norm import gait_sensitivity_norm
from cargo_opt.models.cargo.robustness.stride_map import stride_map


@dataclass(frozen=True)
class RobustnessOptions:
    """Settings of the ranges and of the disturbance searches; ``sensitivity_check`` simulates the small steps that
    check the sensitivity norm."""

    ranges: RangeOptions = field(default_factory=RangeOptions)
    margins: MarginOptions = field(default_factory=MarginOptions)
    sensitivity_check: bool = True


def robustness_gait(model: CargoModel, payload_mass: float, amplitude: float | None = None,
                    frequency: float | None = None) -> tuple[Gait | None, str, str]:
    """(the gait or None, where it comes from, why there is none): the protocol's orbit at (A, f), or the
    minimum-TCOT gait at the payload when neither is given."""
    if amplitude is not None and frequency is not None:
        gait = find_gait(model, payload_mass=payload_mass, amplitude=amplitude, frequency=frequency)
        source = f"the gait the protocol settles into at A = {amplitude:g} N m, f = {frequency:g} Hz"
        return (gait, source, "") if gait.success else (None, source, f"{gait.status}: {gait.message}")
    from cargo_opt.optimisation.gait_finder import (
        find_optimum,  # the optimiser is needed only here
    )
    optimum = find_optimum(model, payload_mass)
    source = f"the minimum-TCOT gait at {payload_mass:g} kg"
    if not optimum.verified:
        return None, source, f"{optimum.status}: {optimum.message}"
    return optimum.result.gait, source, ""


def gait_summary(model: CargoModel, gait: Gait, source: str) -> dict:
    """The gait the record is of: its torque, its exact per-period metrics, its stability and mode sequence."""
    names = model.parameter_names
    metrics = gait.metrics
    return {"source": source, "payload_mass": float(gait.p[names.index("payload_mass")]),
            "actuation": {n: float(gait.p[names.index(n)]) for n in model.actuation.parameter_names},
            **{key: metrics[key] for key in ("tcot", "speed", "hop_height", "period", "max_hip_deflection")},
            "spectral_radius": gait.stability.spectral_radius, "sequence": gait.orbit.sequence.describe()}


def robustness_record(model: CargoModel, gait: Gait, source: str = "", options: RobustnessOptions | None = None
                      ) -> dict:
    """The record of ``gait`` (module docs), with the wall time of each part [s]."""
    options = options or RobustnessOptions()
    started = time.perf_counter()
    record = {"gait": gait_summary(model, gait, source)}
    timings = {}
    for name, (key, _) in RANGES.items():
        began = time.perf_counter()
        record[key] = parameter_range(model, gait.orbit, name, options=options.ranges)
        timings[key] = time.perf_counter() - began
    began = time.perf_counter()
    margins = disturbance_margins(model, gait.orbit, gait.stability.spectral_radius, options.margins)
    record.update(margins["measures"])
    record["disturbance_runs"] = margins["settings"]
    timings["disturbances"] = time.perf_counter() - began
    began = time.perf_counter()
    record["gait_sensitivity_norm"] = gait_sensitivity_norm(model, stride_map(model, gait.orbit),
                                                            check=options.sensitivity_check)
    timings["gait_sensitivity_norm"] = time.perf_counter() - began
    record["timings"] = timings
    record["wall_time"] = time.perf_counter() - started
    return record
