"""Robustness in the design study: parts of each good optimum's robustness record, and TCOT against margin.

The ``robustness:`` section of a ``design_study`` (its keys:
:mod:`~cargo_opt.models.cargo.kinds.design_robustness_keys`; off unless
``payloads`` lists some) names the payloads [kg] (among the study's), the ranges
(``measures``: friction_range, payload_range, slope_range; each by
:func:`~cargo_opt.models.cargo.robustness.ranges.parameter_range`, the
torque held fixed) and optionally ``rough_ground_sigma`` [m], the σ of the
ground's height change per hop at which the mean first-passage time is
computed (:func:`~cargo_opt.models.cargo.robustness.first_passage.chain_mfpt`,
the Markov chain alone: no Monte Carlo check here). Each good optimum
(verified, within the stability margin) at those payloads, and the
co-design's verified gaits there, is shot again as an orbit from its logged
one at its design and measured; the study's optima are measured as a sweep
over the study's executor, each logged in ``robustness.jsonl`` as it
finishes (``--resume`` measures only what the log lacks). Its payload row gains ``robustness`` (the
ranges' records and the chain's) and the flat columns of
:func:`flat_columns` (``friction_range_success_lo`` ... [the range's unit],
``mfpt`` [hops]) that points.csv writes. The ``co_design`` kind takes the
same section for its co-designed and baseline gaits (:func:`measure_gaits`). What the measures say about the
designs (fronts, the designs side by side, the figure) is
:mod:`~cargo_opt.models.cargo.kinds.robustness_tradeoffs`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from collections.abc import Sequence

from cargo_opt.analysis.gait import solve_gait
from cargo_opt.analysis.sweep import run_sweep
from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.models.cargo.kinds.design_robustness_keys import ENDS, flat_column
from cargo_opt.models.cargo.robustness.first_passage import ChainOptions, RoughGround, chain_mfpt
from cargo_opt.models.cargo.robustness.range_parameters import RANGE_PARAMETERS, RANGE_UNITS
from cargo_opt.models.cargo.robustness.ranges import parameter_range
from cargo_opt.models.cargo.robustness.text import VERDICTS
from cargo_opt.optimisation.design_capacity import good
from cargo_opt.optimisation.options import MinTcotOptions
from cargo_opt.optimisation.payload_sweep import sweep_context, sweep_robot

#: The study's log of the measured optima (one line per optimum, resumable).
ROBUSTNESS_LOG = "robustness.jsonl"
#: What a measured point carries of its logged optimum.
OPTIMUM_KEYS = ("payload_mass", "actuation", "orbit")


def flat_columns(spec: dict[str, Any]) -> dict[str, str]:
    """The flat quantities a measured payload row gains, with their units: each range's ends per verdict, and
    ``mfpt`` [hops] with rough ground."""
    columns = {flat_column(key, verdict, end): RANGE_UNITS[key] for key in spec["measures"] for verdict in VERDICTS
               for end in ENDS}
    if spec["rough_ground_sigma"] is not None:
        columns["mfpt"] = ""
    return columns


def measure_gait(model, gait, spec: dict[str, Any]) -> dict[str, Any]:
    """The asked parts of ``gait``'s robustness record: {measure: range record, "mfpt": chain record or None}, and
    the flat columns."""
    measured: dict[str, Any] = {key: parameter_range(model, gait.orbit, RANGE_PARAMETERS[key])
                                for key in spec["measures"]}
    flat = {flat_column(key, verdict, end): measured[key][verdict][k] for key in spec["measures"]
            for verdict in VERDICTS for k, end in enumerate(ENDS)}
    if spec["rough_ground_sigma"] is not None:
        chain = chain_mfpt(model, gait.orbit, RoughGround("height", spec["rough_ground_sigma"]), ChainOptions())
        measured["mfpt"], flat["mfpt"] = chain, chain["mfpt"]
    return {"robustness": measured, **flat}


def _record_gait(model, design: dict[str, float], record: dict):
    """The logged optimum ``record`` at ``design`` shot again as a gait from its logged orbit, and its model."""
    at = model.with_parameters(**design, payload_mass=float(record["payload_mass"]))
    p = at.parameter_vector(payload_mass=float(record["payload_mass"]), **record["actuation"])
    return at, solve_gait(at, OrbitGuess.from_record(record["orbit"]), p)


def robustness_point(context: dict, point: dict) -> dict:
    """Sweep worker: the asked parts of the robustness record (``point["spec"]``) of the optimum logged in
    ``point["optimum"]`` (payload, actuation, orbit) at ``point["design"]``, as :func:`measure_gait` gives them;
    an orbit that does not converge again gives ``{"robustness": {"failure": why}}``."""
    at, gait = _record_gait(sweep_robot(context), point["design"], point["optimum"])
    if not gait.success:
        return {"robustness": {"failure": f"the orbit did not converge again: {gait.message}"}}
    return measure_gait(at, gait, point["spec"])


def measure_study(model, study, designs: list[dict], spec: dict[str, Any], log: Path, executor) -> int:
    """Every good optimum of ``study`` at the asked payloads measured into its row of ``designs`` (grid order) by
    the sweep ``robustness_point`` over ``executor``, logged in ``log`` as it goes (a resumed solve measures only
    what the log lacks); the number measured (a row whose orbit did not converge again says why instead)."""
    targets, points = [], []  # the payload row each point's measures go into, and the points
    for index, design in zip(study.grid.indices(), designs):
        rows = {row["payload"]: row for row in design["payloads"]}
        for record in study.of_design(index):
            payload = float(record["payload_mass"])
            if payload in spec["payloads"] and good(record):
                targets.append(rows[payload])
                points.append({"design": study.grid.design(index),
                               "optimum": {key: record[key] for key in OPTIMUM_KEYS}, "spec": spec})
    context = sweep_context(model, MinTcotOptions(), model.run_settings())
    done = run_sweep(robustness_point, points, context, log, executor, description="robustness")
    measured = 0
    for row, raw in zip(targets, done.records):
        row.update(raw["result"] if raw["status"] == "ok" else {"robustness": {"failure": raw["error"]}})
        measured += "failure" not in row["robustness"]
    return measured


def measure_gaits(model, gaits: Sequence, design: dict[str, float], spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The verified gaits of a co-design (the co-designed ones, or the paper's design's baselines) at the asked
    payloads measured at ``design`` (``model`` with it): [{payload, tcot, robustness, flat columns}]."""
    return [{"payload": entry.payload, "tcot": entry.tcot,
             **measure_gait(model.with_parameters(**design, payload_mass=entry.payload), entry.gait, spec)}
            for entry in gaits if entry.payload in spec["payloads"] and entry.verified and entry.gait.success]
