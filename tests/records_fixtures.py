"""Records of every kind built in memory (no solve), for the round-trip and page tests: one factory a kind."""

from __future__ import annotations

import math


def natural_frequency():
    from cargo_opt.models.cargo.paper.natural_frequency import NaturalFrequencyRecord, NaturalFrequencyRow

    def row(mass: float, linearised: float) -> NaturalFrequencyRow:
        return NaturalFrequencyRow(payload_mass=mass, eq17=2.6, eq17_with_motor=2.5, linearised=linearised,
                                   linearised_rocking=0.4, passive_swing=2.6, theta1=0.01, theta2=-0.02, q3=1.7)

    return NaturalFrequencyRecord((row(0.0, 4.4), row(100.0, math.nan)))


def co_design():
    from conftest import co_design_record

    return co_design_record()


def design_study():
    from conftest import design_study_result

    from cargo_opt.models.cargo.kinds.design_records import DesignStudyRecord

    return DesignStudyRecord.from_json(design_study_result(3, 3, (0.0, 50.0)))


def payload_sweep():
    from cargo_opt.models.cargo.kinds.min_tcot_solve import PayloadSweepRecord

    return PayloadSweepRecord(rows=[{"payload_mass": 0.0, "tcot": 0.14, "hop_height": 0.01, "verified": True}],
                              largest_payload_with_verified_stable_gait=0.0, computed=1, reused=0, log="sweep.jsonl")


def robustness():
    """A record with every key the kind writes, numbers made up (no computation): ranges around the gait's value,
    success inside hopping, one range end unconfirmed."""
    from cargo_opt.models.cargo.kinds.robustness_solve import RobustnessRecord

    def edge(condition: str, value) -> dict:
        return {"condition": condition, "value": value, "text": f"{condition} ends it"}

    def confirmed(ok: bool = True) -> dict:
        return {"confirmed": ok, "inside": {"survives": True}, "outside": {"survives": not ok}}

    def span(unit, nominal, success, hopping, unconfirmed=False):
        return {"unit": unit, "nominal": nominal, "success": success, "hopping": hopping,
                "limiting_condition": {v: {"lo": edge("hop height", 0.0019), "hi": edge("branch end", None)}
                                       for v in ("success", "hopping")},
                "confirmation": {"success": {"lo": confirmed(), "hi": confirmed(not unconfirmed)},
                                 "hopping": {"lo": confirmed(), "hi": confirmed()}}}

    def size(unit, success, hopping):
        return {"unit": unit, "success": success, "hopping": hopping,
                "limiting_condition": {"success": edge("speed ratio", 1.201), "hopping": edge("forward speed", -0.1)},
                "confirmation": {"success": confirmed(), "hopping": confirmed()}}

    return RobustnessRecord(
        gait={"source": "a made-up gait", "payload_mass": 100.0, "actuation": {"amplitude": 30.0, "frequency": 2.6},
              "tcot": 0.2, "speed": 0.2, "hop_height": 0.01, "period": 0.385, "max_hip_deflection": 0.28,
              "spectral_radius": 0.8, "sequence": "roll -> flight -> roll"},
        friction_range=span("-", 0.28, [0.12, 0.9], [0.1, 0.9], unconfirmed=True),
        payload_range=span("kg", 100.0, [91.7, 115.5], [89.9, 117.3]),
        slope_range=span("rad", 0.0, [-0.05, 0.1], [-0.05, 0.1]),
        max_step_down=size("m", 0.0042, 0.041), max_step_up=size("m", 0.0038, 0.01),
        max_push_forward=size("m/s", 0.034, 0.48), max_push_backward=size("m/s", 0.033, 0.38),
        disturbance_runs={"cycle": 5, "cycles_after": 44, "moment": 2.1, "clearance_at_moment": 0.01, "runs": 80},
        gait_sensitivity_norm={"cycles": 62, "units": {"step_time": "s/m", "step_length": "-"},
                               "norms": {"step_time": 1.64, "step_length": 3.58},
                               "simulated": {"size": 1e-5, "norms": {"step_time": 1.64, "step_length": 3.58},
                                             "relative_difference": {"step_time": 1e-7, "step_length": 1e-7}}},
        rough_ground=[{"kind": "height", "sigma": s, "unit": "m",
                       "chain": {"mfpt": mfpt, "system_mfpt": 0.95 * mfpt},
                       "monte_carlo": {"mfpt": 1.02 * mfpt, "ci95": [0.9 * mfpt, 1.1 * mfpt], "runs": 200},
                       "chain_within_ci": True} for s, mfpt in ((0.0035, 40.0), (0.004, 24.0), (0.0045, 17.0))],
        timings={"friction_range": 4.5}, wall_time=13.0)


#: kind -> a factory of a record of that kind.
RECORDS = {"natural_frequency": natural_frequency, "co_design": co_design, "design_study": design_study,
           "payload_sweep": payload_sweep, "robustness": robustness}
