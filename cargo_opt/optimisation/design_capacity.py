"""The payload capacity of one design: the largest payload with a verified minimum-TCOT gait within the margin.

From the design's largest payload of the study's list with a good optimum
(verified by simulation and within the stability margin), the payload is
raised in ``step`` kg steps, then bisected between the last good and the
first failed payload down to ``resolution`` kg, up to ``cap`` kg: the
search's own step control in the payload. The trials follow the branch of
the design's optimum in the payload (the study's
:class:`~cargo_opt.optimisation.payload_branch.PayloadBranch`: one NLP with the
payload as its parameter, re-solved warm from a secant predictor, the
stability margin's onset located); where the bisection has closed in on
the first failed payload, the gait finder
(:func:`cargo_opt.optimisation.gait_finder.find_optimum`: the last good
optimum carried there, and the start scan) is asked there once more, and a
good gait it finds continues the search. The capacity
is the last good payload; the first failed one is recorded with its status
and reason (a phase-1 certificate naming the violated constraint blocks,
an unstable or unverified optimum, or a branch that could not be carried
further), with the active constraints at the capacity. Every trial is
kept: the study adopts a trial at one of its own payloads where it is
better than the grid's point there.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Capacity:
    """The payload-capacity search: ``step`` [kg] up from the list, bisection to ``resolution`` [kg], ``cap`` [kg]."""

    cap: float = 300.0
    step: float = 25.0
    resolution: float = 1.0


def good(record: dict | None) -> bool:
    """A verified optimum within the stability margin (stable at least)."""
    return bool(record) and bool(record.get("verified")) and bool(record.get("within_margin"))


def capacity_search(capacity: Capacity, start: dict, solve, confirm=None) -> dict:
    """The capacity search from ``start`` (a good record) with ``solve(payload, last_good_record) -> record``.

    ``confirm(payload, last_good_record) -> record``, when given, is asked
    once more at the first failed payload when the bisection has closed in
    on it (the gait finder's every start there, where ``solve`` follows one
    branch): a good gait it finds there continues the search from it,
    towards the nearest failed trial above (bisected and confirmed the same
    way) or, with none, in steps again.
    Returns {capacity [kg], start_payload (the start's [kg]: the trials lie
    above it), cap, reached_cap, limited_by (the first failed trial in
    brief), active_at_capacity (names), multipliers_at_capacity {name: the
    NLP's multiplier of that row at the capacity's optimum},
    trials (each in brief), records (every trial's full record, for the
    study to adopt)}.
    """
    good_record, bad = start, None
    trials, records = [], []
    if start["payload_mass"] >= capacity.cap:
        return _summary(capacity, start, good_record, None, trials, records)
    while True:
        if bad is None:
            if good_record["payload_mass"] >= capacity.cap:
                break
            payload = min(good_record["payload_mass"] + capacity.step, capacity.cap)
            record = solve(payload, good_record)
        else:
            gap = bad["payload_mass"] - good_record["payload_mass"]
            if gap > capacity.resolution * (1 + 1e-9):
                steps = max(1, round(gap / capacity.resolution / 2))
                record = solve(good_record["payload_mass"] + steps * capacity.resolution, good_record)
            elif confirm is not None and not bad.get("confirmed"):
                record = {**confirm(bad["payload_mass"], good_record), "confirmed": True}
            else:
                break
        records.append(record)
        trials.append(trial(record))
        if good(record):
            good_record = record
            if record.get("confirmed"):  # another branch where the first ended: on towards the next failure above
                above = [r for r in records if not good(r) and r["payload_mass"] > record["payload_mass"]]
                bad = min(above, key=lambda r: r["payload_mass"], default=None)
        else:
            bad = record
    return _summary(capacity, start, good_record, bad, trials, records)


def _summary(capacity: Capacity, start: dict, good_record: dict, bad: dict | None, trials: list, records: list
             ) -> dict:
    reached = bad is None and good_record["payload_mass"] >= capacity.cap * (1 - 1e-12)
    return {"capacity": good_record["payload_mass"], "start_payload": start["payload_mass"], "cap": capacity.cap,
            "reached_cap": reached,
            "limited_by": None if bad is None else trial(bad),
            "active_at_capacity": [a["name"] for a in good_record.get("active_constraints") or []],
            "multipliers_at_capacity": {a["name"]: a.get("multiplier") for a in good_record.get("active_constraints")
                                        or []},
            "trials": trials, "records": records}


def trial(record: dict) -> dict:
    """A capacity trial in brief: the payload, its verdicts and, when it failed, why."""
    return {"payload_mass": record["payload_mass"], "status": record["status"], "verified": record.get("verified"),
            "tcot": record.get("tcot"), "spectral_radius": record.get("spectral_radius"),
            "reason": None if good(record) else failure(record)}


def failure(record: dict) -> str:
    """Why a point has no verified gait within the margin: the certificate, ρ, the verification or the message."""
    if record["status"] == "infeasible":
        violated = ((record.get("ipopt") or {}).get("phase1") or {}).get("violated")
        return "phase 1: " + "; ".join(violated) if violated else record.get("message", "infeasible")
    if not record.get("optimal"):
        return record.get("message") or record["status"]
    if not record.get("stable"):
        return f"unstable: spectral radius {record['spectral_radius']:.4g}"
    if not record.get("within_margin"):
        return f"outside the stability margin: spectral radius {record['spectral_radius']:.4g}"
    return "; ".join((record.get("verification") or {}).get("reasons") or []) or record["status"]
