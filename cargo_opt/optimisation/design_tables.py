"""A design study's tables: a row per design and payload, a row per design, the Pareto fronts (SI units)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cargo_opt.optimisation.design_capacity import failure, good
from cargo_opt.optimisation.design_repair import branch_marks
from cargo_opt.optimisation.design_study import DesignStudy

def point_row(record: dict, limits, marks: dict | None = None) -> dict:
    """One payload of one design in brief (SI units): the optimum, its verdicts, margins, start, branches, evidence.

    ``tcot`` is the TCOT_min of a verified gait within the stability margin
    (None otherwise: no gait to report); ``tcot_optimum`` the NLP optimum's
    whatever the verdict; ``margins`` of the robot's named ``limits``
    (:class:`~cargo_opt.robots.interface.NamedLimit`): (bound − value)/bound;
    ``marks`` how it relates to its neighbours'
    (:func:`cargo_opt.optimisation.design_repair.branch_marks`).
    """
    optimal = bool(record.get("optimal"))
    margins = {limit.name: limit.margin(record[limit.metric]) if optimal and record.get(limit.metric) is not None
               else None for limit in limits}
    speed = record.get("speed") if optimal else None
    return {
        "payload": record["payload_mass"], "status": record["status"],
        "verified": bool(record.get("verified")), "protocol_passes": record.get("protocol_passes"),
        "verification_cycles": record.get("verification_cycles"),
        "tcot": record["tcot"] if good(record) else None, "tcot_optimum": record.get("tcot") if optimal else None,
        "speed": speed, "direction": None if speed is None else "forwards" if speed > 0 else "backwards",
        "amplitude": record.get("amplitude") if optimal else None,
        "frequency": record.get("frequency") if optimal else None,
        "actuation": record.get("actuation") if optimal else None,
        "spectral_radius": record.get("spectral_radius") if optimal else None,
        "stable": bool(record.get("stable")), "within_margin": bool(record.get("within_margin")),
        "margins": margins, "hop_height": record.get("hop_height") if optimal else None,
        "active_constraints": [a["name"] for a in record.get("active_constraints") or []],
        "sensitivities": record.get("sensitivities"),
        "sequence": record.get("sequence") if optimal else None,
        "start": (record.get("start") or {}).get("kind"), "stage": record.get("stage"),
        "continued_from": record.get("continued_from"),
        "branches": record.get("branches") or [],
        "marks": marks or {"other_sequence": False, "jump": False},
        "verification": record.get("verification"),
        "evidence": None if good(record) else _evidence(record),
        "wall_time": record.get("wall_time"), "timings": record.get("timings"),
    }


def _evidence(record: dict) -> str:
    """Why a point has no verified gait; backward gaits the start scan found are named."""
    why = failure(record)
    backward = [b for b in record.get("branches") or [] if b.get("direction") == "backwards"]
    if not record.get("optimal") and backward:
        fastest = min(backward, key=lambda b: b["speed"])
        why += (f"; the start scan found {len(backward)} backward gait(s) (e.g. A = {fastest['amplitude']:g} N m, "
                f"f = {fastest['frequency']:.4g} Hz at {fastest['speed']:.3g} m/s): backward runners, which the "
                "minimum-TCOT problem (forward running) does not optimise")
    return why


def design_row(study: DesignStudy, index: tuple[int, ...], limits) -> dict:
    """One design: its parameters (as keys), every payload's row, mean and worst TCOT_min, capacity.

    The means (TCOT_min, speed) and the worst TCOT_min are over every
    payload of the study, so only a design verified at all of them has them
    (a mean over fewer payloads would not compare); ``mean_tcot_verified``
    is the mean over the payloads it carries.
    """
    rows = [point_row(r, limits, branch_marks(r, study.neighbours(index, r["payload_mass"])))
            for r in study.of_design(index)]
    verified = [r for r in rows if r["tcot"] is not None]
    complete = len(verified) == len(rows)
    cap = study.capacities[index]
    return {**study.grid.design(index), "index": list(index), "seed": index == study.seed,
            "capacity": cap.get("capacity"),
            "mean_tcot": float(np.mean([r["tcot"] for r in verified])) if complete else None,
            "worst_tcot": float(np.max([r["tcot"] for r in verified])) if complete else None,
            "mean_speed": float(np.mean([r["speed"] for r in verified])) if complete else None,
            "mean_tcot_verified": float(np.mean([r["tcot"] for r in verified])) if verified else None,
            "verified_payloads": [r["payload"] for r in verified],
            "capacity_reached_cap": cap.get("reached_cap"), "capacity_limited_by": cap.get("limited_by"),
            "active_at_capacity": cap.get("active_at_capacity"), "capacity_trials": cap.get("trials"),
            "multipliers_at_capacity": cap.get("multipliers_at_capacity") or {},
            "capacity_events": cap.get("events") or [],
            "payloads": rows}


def pareto_front(designs: Sequence[dict], benefit: str) -> list[int]:
    """Indices of the designs no other beats in both mean TCOT_min (lower) and ``benefit`` (higher)."""
    return non_dominated([(i, d["mean_tcot"], d[benefit]) for i, d in enumerate(designs)
                          if d["mean_tcot"] is not None and d[benefit] is not None])


def non_dominated(points: Sequence[tuple[int, float, float]]) -> list[int]:
    """The indices of the (index, cost, gain) points that no other point beats in both (cost no higher, gain no
    lower, one of them strictly)."""
    return [i for i, cost, gain in points
            if not any(c <= cost and g >= gain and (c, g) != (cost, gain) for _, c, g in points)]
