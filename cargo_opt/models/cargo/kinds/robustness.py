"""Problem kind ``robustness``: the robustness record of one gait of Cargo, with its torque held fixed.

Keys (besides ``description``, ``outputs``, ``quick``): ``model`` (Cargo
and its parameters; ``payload_mass`` [kg] and, together or not at all, the
sine's ``amplitude`` [N m] and ``frequency`` [Hz]: the gait the paper's
protocol settles into at that torque; without them the minimum-TCOT gait at
the payload, as ``cargo-opt robustness`` does) and ``rough_ground``
(``height``: standard deviations σ [m] of the ground's change at every
hop; ``friction``: σ of the friction coefficient drawn per hop; ``runs``:
the Monte Carlo runs that check each chain; ``chain``: the Markov chain's
grid and draws). The record is :func:`~cargo_opt.models.cargo.robustness.record.robustness_record`
with the first-passage times of :func:`~cargo_opt.models.cargo.robustness.first_passage.rough_ground`,
in result.json as :class:`RobustnessRecord`; the figures ``robustness_margins``
(every margin as bars, success solid over hopping light, each labelled
with the conditions that end it) and, with rough ground, ``first_passage``
(mean hops to failure against σ); the page tables the margins.

Its checks: each margin's edges are confirmed by the runs just inside
(survives) and just outside (fails); the sensitivity norm agrees with the
simulated small steps to 5 %; each chain's mean first-passage time lies in
its Monte Carlo interval. docs/robustness.md explains each measure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.kinds.pages.robustness import robustness_page
from cargo_opt.models.cargo.kinds.robustness_report import plot_first_passage, plot_margins
from cargo_opt.models.cargo.parameters import CargoParameters
from cargo_opt.models.cargo.plugin import torque_values
from cargo_opt.models.cargo.robustness.first_passage import (KINDS as ROUGH_KINDS, ChainOptions, RoughGround,
                                                             rough_ground)
from cargo_opt.models.cargo.robustness.margins import MEASURES as DISTURBANCES
from cargo_opt.models.cargo.robustness.ranges import RANGES
from cargo_opt.models.cargo.robustness.record import robustness_gait, robustness_record
from cargo_opt.models.cargo.robustness.sensitivity_norm import INDICATORS
from cargo_opt.models.cargo.robustness.text import MEASURES, VERDICTS, robustness_text, unconfirmed
from cargo_opt.problems.loader import Problem
from cargo_opt.problems.registry import ProblemKind, Solved
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, Record
from cargo_opt.report.markdown import Check
from cargo_opt.report.records import ResultRecord, quantity

#: The sensitivity norm must agree with the simulated small steps to this relative difference.
NORM_TOLERANCE = 0.05
_CHAIN = ChainOptions()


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


def _check(data: dict[str, Any], root: Cursor) -> None:
    """Cargo, the sine's amplitude and frequency together or not at all, nothing else of the torque."""
    model = root.child("model")
    if data["model"]["name"] != "cargo":
        raise model.child("name").error(f"this kind is Cargo's: expected cargo, got {data['model']['name']!r}")
    parameters = data["model"]["parameters"]
    other = [name for name in torque_values(parameters) if name not in ("amplitude", "frequency")]
    if other:
        raise model.child("parameters").child(other[0]).error(
            "the gait's torque is the sine's amplitude and frequency (or, without both, the minimum-TCOT gait)")
    if ("amplitude" in parameters) != ("frequency" in parameters):
        given = "amplitude" if "amplitude" in parameters else "frequency"
        raise model.child("parameters").child(given).error(
            "amplitude and frequency go together (without both: the minimum-TCOT gait at the payload)")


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
    chain = ChainOptions(**{**spec["chain"], "seed": _CHAIN.seed})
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


_SIGMA = Number(low=0.0, low_open=True)
CHAIN = Record({
    "points": Key(Number(low=3, high=15, integer=True), "grid values per rolling coordinate",
                  default=_CHAIN.points),
    "reach": Key(Number(low=0.0, low_open=True, high=10.0), "the grid's radius [pilot standard deviations]",
                 default=_CHAIN.reach),
    "nodes": Key(Number(low=1, high=25, integer=True), "equal-probability draws per grid state", default=_CHAIN.nodes),
    "pilot": Key(Number(low=10, high=10_000, integer=True), "hops of the pilot simulation that scales the grid",
                 default=_CHAIN.pilot),
})
ROUGH_GROUND = Record({
    "height": Key(ListOf(Number(low=0.0, low_open=True, unit="m"), min_length=0),
                  "standard deviations σ of the ground's height change at every hop", default=[]),
    "friction": Key(ListOf(_SIGMA, min_length=0), "standard deviations σ of the friction coefficient drawn per "
                    "hop", default=[]),
    "runs": Key(Number(low=0, high=10_000, integer=True), "Monte Carlo runs that check each chain (0: none)",
                default=200),
    "chain": Key(CHAIN, "the Markov chain on the stride map", default=None),
})

KIND = ProblemKind(
    name="robustness",
    summary="one gait's friction, payload and slope ranges, largest steps and pushes, sensitivity norm and hops to "
            "failure on rough ground, with its torque held fixed",
    keys={"rough_ground": Key(ROUGH_GROUND, "ground drawn anew at every hop: the mean first-passage time by a "
                                            "Markov chain, checked by Monte Carlo", default=None)},
    solve=solve,
    record=RobustnessRecord,
    page=robustness_page,
    check=_check,
)
