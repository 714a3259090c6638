"""Solving a ``robustness`` problem: the gait, its measures and rough ground, the record, checks and figures (the
kind's keys: :mod:`cargo_opt.models.cargo.kinds.robustness`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.kinds.robustness_report import plot_first_passage, plot_margins
from cargo_opt.models.cargo.parameters import CargoParameters
from cargo_opt.models.cargo.plugin import torque_values
from cargo_opt.models.cargo.robustness.first_passage import (KINDS as ROUGH_KINDS, ChainOptions, RoughGround,
                                                             rough_ground)
from cargo_opt.models.cargo.robustness.margins import MEASURES as DISTURBANCES
from cargo_opt.models.cargo.robustness.range_parameters import RANGES
from cargo_opt.models.cargo.robustness.record import robustness_gait, robustness_record
from cargo_opt.models.cargo.robustness.sensitivity_norm import INDICATORS
from cargo_opt.models.cargo.robustness.text import MEASURES, VERDICTS, robustness_text, unconfirmed
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import Solved
from cargo_opt.report.markdown import Check
from cargo_opt.report.records import ResultRecord, quantity

#: The sensitivity norm must agree with the simulated small steps to this relative difference.
NORM_TOLERANCE = 0.05


def _unit(unit: str) -> str:
    """A unit of the robustness modules as result.json writes it ("" for a ratio)."""
    return "" if unit == "-" else unit


#: Units of the measures, from the modules that compute them.
MEASURE_UNITS = {**{key: _unit(unit) for key, unit in RANGES.values()},
                 **{key: _unit(unit) for key, (_, _, unit) in DISTURBANCES.items()}}
#: Units of the gait's summary (``gait_summary``).
GAIT_UNITS = {"payload_mass": "kg", "tcot": "", "speed": "m/s", "hop_height": "m", "period": "s",
              "max_hip_deflection": "rad", "spectral_radius": ""}


def _measure(key: str) -> Any:
    return quantity(MEASURE_UNITS[key], "success and hopping (an interval [lo, hi] or a size), their limiting "
                                        "conditions and confirming runs", default=None)


@dataclass(frozen=True, kw_only=True)
class RobustnessRecord(ResultRecord):
    """The ``robustness`` kind's result: the record of
    :func:`~cargo_opt.models.cargo.robustness.record.robustness_record` and the rough ground's first-passage
    times; without a gait, only ``failure`` (the measures are None)."""

    KIND: ClassVar[str] = "robustness"

    gait: dict[str, Any] | None = quantity(GAIT_UNITS, "the gait measured", default=None)
    friction_range: dict[str, Any] | None = _measure("friction_range")
    payload_range: dict[str, Any] | None = _measure("payload_range")
    slope_range: dict[str, Any] | None = _measure("slope_range")
    max_step_down: dict[str, Any] | None = _measure("max_step_down")
    max_step_up: dict[str, Any] | None = _measure("max_step_up")
    max_push_forward: dict[str, Any] | None = _measure("max_push_forward")
    max_push_backward: dict[str, Any] | None = _measure("max_push_backward")
    disturbance_runs: dict[str, Any] | None = quantity({"moment": "s", "clearance_at_moment": "m"}, default=None)
    gait_sensitivity_norm: dict[str, Any] | None = quantity(
        {"norms": {name: _unit(unit) for name, unit in INDICATORS.items()}}, "for a step of the ground",
        default=None)
    rough_ground: list[dict[str, Any]] = quantity(None, "per σ: the chain's and Monte Carlo's mean hops to failure "
                                                        "(σ in each entry's unit)", default_factory=list)
    timings: dict[str, float] = quantity("s", default_factory=dict)
    wall_time: float | None = quantity("s", default=None)
    failure: str = ""


def _torque(parameters: dict[str, Any]) -> tuple[float | None, float | None]:
    torque = torque_values(parameters)
    return torque.get("amplitude"), torque.get("frequency")


def _checks(record: dict[str, Any]) -> list[Check]:
    """Each margin confirmed by its runs, the sensitivity norm against simulated steps, each chain against Monte
    Carlo."""
    checks = []
    for key in MEASURES:
        missing = unconfirmed(record[key])
        checks.append(Check(f"{key}: every edge confirmed by a run just inside (survives) and just outside (fails)",
                            not missing, "not confirmed: " + ", ".join(missing) if missing else
                            f"both verdicts ({', '.join(VERDICTS)})"))
    simulated = record["gait_sensitivity_norm"].get("simulated")
    if simulated:
        worst = max(simulated["relative_difference"].values())
        checks.append(Check(f"the gait sensitivity norm agrees with simulated small steps to "
                            f"{NORM_TOLERANCE * 100:g} %", worst <= NORM_TOLERANCE,
                            f"largest relative difference {worst:.2e}"))
    for rough in record["rough_ground"]:
        if "monte_carlo" in rough:
            check = rough["monte_carlo"]
            checks.append(Check(f"rough ground ({rough['kind']}, sigma {rough['sigma']:g} {rough['unit']}): the "
                                "chain's mean hops to failure lies in the Monte Carlo 95 % interval",
                                rough["chain_within_ci"], f"chain {rough['chain']['mfpt']:.4g}, Monte Carlo "
                                f"[{check['ci95'][0]:.4g}, {check['ci95'][1]:.4g}] ({check['runs']} runs)"))
    return checks


def solve(problem: Problem, directory: Path) -> Solved:
    """The gait, its record and rough ground; result.json's record, the figures (the solve adds the pages)."""
    data = problem.data
    parameters = dict(data["model"]["parameters"])
    amplitude, frequency = _torque(parameters)
    fields = {name: value for name, value in parameters.items() if name not in torque_values(parameters)}
    started = time.perf_counter()
    model = cargo_model(CargoParameters.from_mapping(fields).as_dict())
    gait, source, failure = robustness_gait(model, model.parameters.payload_mass, amplitude, frequency)
    if gait is None:
        record = RobustnessRecord(failure=f"no gait to measure ({source}): {failure}")
        return Solved(summary="  " + record.failure, files=(), record=record, failure=record.failure,
                      checks=(Check("the gait to measure exists", False, record.failure),),
                      timings={"gait": time.perf_counter() - started})
    found = time.perf_counter()
    measured = robustness_record(model, gait, source)
    recorded = time.perf_counter()
    spec = data["rough_ground"]
    chain = ChainOptions(**spec["chain"])
    measured["rough_ground"] = [rough_ground(model, gait.orbit, RoughGround(kind, sigma), spec["runs"], chain)
                                for kind in ROUGH_KINDS for sigma in spec[kind]]
    computed = time.perf_counter()
    formats = data["outputs"]["formats"]
    files = [*plot_margins(measured, directory / "robustness_margins", formats)]
    if measured["rough_ground"]:
        files += plot_first_passage(measured["rough_ground"], directory / "first_passage", formats)
    return Solved(summary=robustness_text(measured), files=tuple(files), checks=tuple(_checks(measured)),
                  record=RobustnessRecord(**measured),
                  timings={"gait": found - started, "record": recorded - found, "rough_ground": computed - recorded,
                           "figures": time.perf_counter() - computed})
