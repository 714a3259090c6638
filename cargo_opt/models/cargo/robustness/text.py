"""A gait's robustness record in words and one table (``cargo-opt robustness``)."""

from __future__ import annotations

from cargo_opt.report.tables import text_table

#: The record's margins in the order printed: ranges first, then the largest disturbances.
MEASURES = ("friction_range", "payload_range", "slope_range", "max_step_down", "max_step_up", "max_push_forward",
            "max_push_backward")
VERDICTS = ("success", "hopping")


def measured_keys(spec: dict) -> list[str]:
    """The margins a design study's ``robustness:`` section ``spec`` measures: its ranges, and ``mfpt`` (mean hops
    to failure) with rough ground."""
    return [*spec["measures"], *(["mfpt"] if spec["rough_ground_sigma"] is not None else [])]


def _value(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(f"{v:.5g}" for v in value) + "]"
    return f"{value:.4g}"


def limits_text(measure: dict, verdict: str) -> str:
    """The limiting condition(s) of one verdict: 'lo: ..., hi: ...' for a range."""
    limits = measure["limiting_condition"][verdict]
    if "condition" in limits:
        return limits["condition"]
    return ", ".join(f"{end}: {limits[end]['condition']}" for end in ("lo", "hi"))


def unconfirmed(measure: dict) -> list[str]:
    """The edges of a measure ('success lo', 'hopping', ...) that their runs do not confirm."""
    missing = []
    for verdict in VERDICTS:
        checks = measure["confirmation"][verdict]
        ends = {"": checks} if "confirmed" in checks else checks
        missing += [f"{verdict} {end}".strip() for end, check in ends.items() if not check["confirmed"]]
    return missing


def confirmed_text(measure: dict) -> str:
    """'yes' when every edge of both verdicts is confirmed by its runs, else the ones that are not."""
    missing = unconfirmed(measure)
    return "yes" if not missing else "not: " + ", ".join(missing)


def robustness_text(record: dict) -> str:
    """The gait, the table of margins, the sensitivity norm and any rough-ground times, in lines."""
    gait = record["gait"]
    torque = ", ".join(f"{name} {value:.5g}" for name, value in gait["actuation"].items())
    lines = [f"robustness of {gait['source']} ({torque}): TCOT {gait['tcot']:.4f}, speed {gait['speed']:.4f} m/s, "
             f"hop {gait['hop_height'] * 1e3:.3f} mm, spectral radius {gait['spectral_radius']:.4f}"]
    rows = [[key, record[key]["unit"], _value(record[key]["success"]), _value(record[key]["hopping"]),
             limits_text(record[key], "success"), limits_text(record[key], "hopping"),
             confirmed_text(record[key])]
            for key in MEASURES]
    lines.append(text_table(["margin", "unit", "success", "hopping", "limit (success)", "limit (hopping)",
                             "confirmed by runs"], rows, "  "))
    runs = record["disturbance_runs"]
    lines.append(f"  disturbances in the first flight of cycle {runs['cycle']} of a run started on the gait, "
                 f"{runs['cycles_after']} cycles after it; {runs['runs']} runs")
    norm = record["gait_sensitivity_norm"]
    check = norm.get("simulated")
    simulated = (" (simulated steps: " + ", ".join(f"{name} {value:.4g}" for name, value in check["norms"].items())
                 + ")") if check else ""
    lines.append(f"  gait sensitivity norm for a step of the ground: step time {norm['norms']['step_time']:.4g} s/m, "
                 f"step length {norm['norms']['step_length']:.4g} over {norm['cycles']} steps{simulated}")
    for rough in record.get("rough_ground", []):
        chain, check = rough["chain"], rough.get("monte_carlo")
        text = (f"  rough ground ({rough['kind']}, sigma {rough['sigma']:g} {rough['unit']}): mean hops to failure "
                f"{chain['mfpt']:.4g} by the Markov chain")
        if check:
            text += (f", {check['mfpt']:.4g} by Monte Carlo (95 % interval [{check['ci95'][0]:.4g}, "
                     f"{check['ci95'][1]:.4g}], {check['runs']} runs)")
        lines.append(text)
    lines.append(f"  wall time {record['wall_time']:.1f} s")
    return "\n".join(lines)
