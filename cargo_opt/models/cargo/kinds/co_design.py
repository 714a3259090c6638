"""Problem kind ``co_design``: the spring and foot that make the robot cheapest over a set of payloads, in one NLP.

Keys (besides ``description``, ``model``, ``outputs``, ``quick``):
``payloads`` (a list or a ``{start, stop, step}`` range, default 0, 50,
100, 150 kg); ``objective`` (``mean`` or ``max`` TCOT_min over the
payloads); ``design`` (per design parameter its ``low`` and ``high`` bound;
default 0.5-2× the model's spring stiffness and 0.25-0.7 m foot radius);
``optimisation`` (the per-payload NLP's settings as for ``min_tcot``, with
the stability margin ``max_spectral_radius`` on by default); ``actuation``
and ``protocol`` as for ``min_tcot``; ``robustness`` (payloads, measures,
rough_ground_sigma, as for ``design_study``) measures the co-designed and
the paper's design's gaits. Writes ``result.json`` (the keys of
:meth:`~cargo_opt.optimisation.co_design.CoDesignResult.as_dict`, checks,
provenance), ``table.csv`` and the figure ``co_design_tcot.<format>``; the
solve adds ``report.md``/``report.html``
(:mod:`cargo_opt.models.cargo.kinds.pages.design`). See :mod:`cargo_opt.optimisation.co_design`.

This module holds the kind's entry, keys and check; the co-design is solved
and written by :mod:`~cargo_opt.models.cargo.kinds.co_design_solve`.
"""

from __future__ import annotations

from typing import Any

from cargo_opt.models.cargo.parameters import CargoParameters
from cargo_opt.models.cargo.robot import FOOT_RADIUS_BOUNDS, STIFFNESS_FACTORS, design_bounds as default_design_bounds
from cargo_opt.optimisation.design_options import MAX_SPECTRAL_RADIUS, PAYLOADS as DEFAULT_PAYLOADS, Objective
from cargo_opt.models.cargo.kinds.keys import PAYLOADS, cargo_check, check_verifiable, parameter_number
from cargo_opt.models.cargo.kinds.design_robustness_keys import ROBUSTNESS, check_robustness
from cargo_opt.models.cargo.kinds.scenario_keys import SCENARIO_KEYS, check_scenarios
from cargo_opt.models.cargo.kinds.min_tcot import COMMON as MIN_TCOT_KEYS, optimisation_section
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, Record, Text


def _bounds(name: str, default: str) -> Key:
    spec = parameter_number(name)
    return Key(Record({"low": Key(spec, "least value", default=None), "high": Key(spec, "largest value",
                                                                                  default=None)}),
               f"bounds of the {name.replace('_', ' ')} (default {default}; a bound given alone keeps the other's "
               "default)", default=None)


DESIGN = Record({
    "spring_stiffness": _bounds("spring_stiffness", f"{STIFFNESS_FACTORS[0]:g}-{STIFFNESS_FACTORS[1]:g}x the model's"),
    "foot_radius": _bounds("foot_radius", f"{FOOT_RADIUS_BOUNDS[0]:g}-{FOOT_RADIUS_BOUNDS[1]:g} m"),
})

#: The per-payload NLP's keys with the margin on; without ``protocol_filter``: the joint NLP's
#: gaits are its optima at the asked hop bound, each verified as ``protocol_filter: report`` does.
CO_DESIGN_OPTIMISATION = Record({**optimisation_section({"max_spectral_radius": MAX_SPECTRAL_RADIUS},
                                                       without=("protocol_filter",)).keys, **SCENARIO_KEYS})


def design_bounds(data: dict[str, Any]) -> dict[str, tuple[float, float]] | None:
    """The design bounds of validated ``data``: each given bound, the default beside a bound given alone (None:
    every default)."""
    given = {name: spec for name, spec in data["design"].items() if spec["low"] is not None or spec["high"] is not None}
    if not given:
        return None
    defaults = default_design_bounds(CargoParameters.from_mapping(data["model"]["parameters"]))
    return {name: (defaults[name][0] if spec["low"] is None else spec["low"],
                   defaults[name][1] if spec["high"] is None else spec["high"]) for name, spec in given.items()}


def check_design(data: dict[str, Any], root: Cursor) -> None:
    """The kind's check: payloads whose runs can be computed, each design parameter's bounds (a bound given alone
    against the other's default) in order, so that ``validate`` refuses what the co-design would; scenarios that
    leave the payload alone."""
    check_verifiable(data, root)
    check_scenarios(data["optimisation"], root.child("optimisation"), refused=("payload_mass",))
    check_robustness(data["robustness"], data["payloads"] or list(DEFAULT_PAYLOADS), root.child("robustness"))
    for name, (low, high) in (design_bounds(data) or {}).items():
        if not low < high:
            given = data["design"][name]
            key = "high" if given["high"] is not None else "low"
            raise root.child("design").child(name).child(key).error(
                f"expected low < high, got low {low:g} and high {high:g}"
                + ("" if given["low"] is not None and given["high"] is not None else " (the other bound's default)"))


KIND = ProblemKind(
    name="co_design",
    summary="the spring stiffness and foot radius minimising the mean (or worst) TCOT_min over payloads, one NLP",
    keys={"payloads": Key(PAYLOADS, "payload masses [kg] (default 0, 50, 100, 150)", default=None),
          "objective": Key(Text(tuple(o.value for o in Objective)), "minimise the mean or the worst TCOT_min",
                           default=Objective.MEAN.value),
          "design": Key(DESIGN, "bounds of the co-designed parameters", default=None),
          **MIN_TCOT_KEYS,
          "optimisation": Key(CO_DESIGN_OPTIMISATION, "the per-payload NLP's settings (stability margin on)",
                              default=None),
          "robustness": Key(ROBUSTNESS, "friction, payload or slope ranges and the mean hops to failure of the "
                                        "co-designed and the paper's design's verified gaits, torque held fixed",
                            default=None)},
    solve="cargo_opt.models.cargo.kinds.co_design_solve:solve",
    record="cargo_opt.models.cargo.kinds.design_records:CoDesignRecord",
    page="cargo_opt.models.cargo.kinds.pages.design:co_design_page",
    check=cargo_check(check_design),
)
