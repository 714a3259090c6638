"""Problem kind ``design_study``: minimum-TCOT gaits over a grid of design parameters × payloads.

Keys (besides ``description``, ``model``, ``outputs``, ``quick``):
``grid`` (design parameters, each a list or a ``{start, stop, step}`` range:
``spring_stiffness`` [N m/rad], ``foot_radius`` [m], ``hip_damping``
[N m s/rad], ``friction_coefficient``; left out: spring stiffness × foot
radius at 0.7-1.3 × the model's values); ``payloads`` [kg] (default 0, 50,
100, 150); ``capacity`` (``cap``, ``step``, ``resolution`` [kg]);
``co_design`` (``objective``: mean, max or none, the co-design step after
the grid); the
minimum-TCOT sections ``optimisation`` (``protocol_filter`` defaults to
``report`` here: every optimum at the asked hop bound, as the co-design
step's), ``actuation``, ``protocol``; and
``execution`` (executor, workers, address). The method is
:mod:`cargo_opt.optimisation.design_study`.

Writes ``design_study.jsonl`` and ``capacity.jsonl`` (the resumable logs),
``points.csv`` (one row per design and payload), ``designs.csv`` (one row
per design), ``design_study.npz`` (the grid and every quantity as arrays
indexed [design axes..., payload]), ``tcot_min_maps`` and ``capacity_map``
figures and ``result.json`` (the solve adds report.md and report.html from
it). ``result.json`` holds ``grid`` (each axis by name, the payloads, the
axes with units, the shape and the seed), ``paper_design``, ``co_design``
(the co-design step: the co-design's record with the best grid design's
beside it, :func:`~cargo_opt.optimisation.design_study.grid_co_design`;
None with ``co_design: {objective: none}``), ``designs`` (in grid order, the first
axis slowest: the parameters as keys, capacity and what limits it, mean and
worst TCOT_min, mean speed, and ``payloads``: a row per payload with the
gait, its verdicts, margins, start and evidence), ``pareto`` (indices of the
designs on the fronts of mean TCOT_min against capacity and against mean
speed), ``best``, ``sweep`` (what was computed or reused, failures, the
executor), ``units``, ``checks`` and ``provenance``; docs/design_studies.md
lists every key. An existing log is never overwritten: ``cargo-opt solve
--resume`` continues it.

This module holds the kind's entry, keys and check; the study is run and
written by :mod:`~cargo_opt.models.cargo.kinds.design_study_solve`.
"""

from __future__ import annotations

import math
from typing import Any

from cargo_opt.models.cargo.model import DESIGN_PARAMETERS
from cargo_opt.optimisation.design_capacity import Capacity
from cargo_opt.optimisation.design_options import PAYLOADS as DEFAULT_PAYLOADS, Objective
from cargo_opt.models.cargo.kinds.keys import PAYLOAD_MASS, PAYLOADS, cargo_check, check_verifiable, parameter_number
from cargo_opt.models.cargo.kinds.design_robustness_keys import ROBUSTNESS, check_robustness
from cargo_opt.models.cargo.kinds.min_tcot import COMMON as MIN_TCOT_KEYS, optimisation_section
from cargo_opt.optimisation.options import ProtocolFilter
from cargo_opt.problems.common import EXECUTION, number_range
from cargo_opt.problems.limits import grid_size_problem
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, OneOf, Record, Text

#: Parameters a design grid may span (Cargo's symbolic design parameters but the payload).
GRID_PARAMETERS = tuple(name for name in DESIGN_PARAMETERS if name != "payload_mass")
#: Default grid: these factors times the problem's own value of each parameter.
DEFAULT_FACTORS = {"spring_stiffness": (0.7, 0.85, 1.0, 1.15, 1.3), "foot_radius": (0.7, 0.85, 1.0, 1.15, 1.3)}
_CAPACITY = Capacity()


def _grid(values: dict[str, Any], at: Cursor) -> dict[str, list[float]]:
    """The given axes only, each sorted without repeats (none given: the default grid)."""
    return {name: sorted(set(axis)) for name, axis in values.items() if axis is not None}


GRID = Record({name: Key(OneOf((ListOf(parameter_number(name)), number_range(parameter_number(name)))),
                         f"values of {name} (a list or a range)", default=None) for name in GRID_PARAMETERS},
              convert=_grid)

CAPACITY = Record({
    "cap": Key(PAYLOAD_MASS, "the capacity search stops at this payload [kg]", default=_CAPACITY.cap),
    "step": Key(Number(low=0.0, low_open=True, unit="kg"), "payload step of the search upwards",
                default=_CAPACITY.step),
    "resolution": Key(Number(low=0.0, low_open=True, unit="kg"), "the bisection stops at this payload gap",
                      default=_CAPACITY.resolution),
})

#: ``co_design.objective``: a co-design objective, or this word for no co-design step.
NO_CO_DESIGN = "none"
CO_DESIGN = Record({
    "objective": Key(Text((*(o.value for o in Objective), NO_CO_DESIGN)),
                     "after the grid, co-design over the same payloads within the grid's box under the same NLP "
                     "settings and stability margin, minimising the mean or the worst TCOT_min (none: no co-design)",
                     default=Objective.MEAN.value),
})
#: The NLP's keys, every optimum at the asked hop bound by default (``protocol_filter: report``): designs and
#: the co-design step compare at the same constraints; ``refine`` reproduces the payload sweep's optima.
STUDY_OPTIMISATION = optimisation_section({"protocol_filter": ProtocolFilter.REPORT.value})


def check_study(data: dict[str, Any], root: Cursor) -> None:
    """The kind's check: payloads whose runs can be computed, the study's size (designs × payloads) and a capacity
    cap no lower than a listed payload (the search starts above the largest one: a lower cap would be reported as
    reached by a larger capacity)."""
    check_verifiable(data, root)
    payloads = data["payloads"] or list(DEFAULT_PAYLOADS)
    designs = math.prod(len(axis) for axis in (data["grid"] or DEFAULT_FACTORS).values())
    problem = grid_size_problem(designs * len(payloads), f"points ({designs} designs x {len(payloads)} payloads)")
    if problem:
        raise root.child("grid" if data["grid"] else "payloads").error(problem)
    check_robustness(data["robustness"], payloads, root.child("robustness"))
    cap = data["capacity"]["cap"]
    if cap < max(payloads):
        raise root.child("capacity").child("cap").error(
            f"expected a cap of at least the largest payload, {max(payloads):g} kg, got {cap:g} kg")


KIND = ProblemKind(
    name="design_study",
    summary="minimum-TCOT gaits over a design grid (spring stiffness x foot radius) x payloads, continued along the "
            "grid, verified by simulation, with payload capacity; resumable",
    keys={
        "grid": Key(GRID, "the design grid: values per design parameter (left out: spring_stiffness x foot_radius at "
                    "0.7-1.3 x the model's values)", default=None),
        "payloads": Key(PAYLOADS, "payload masses [kg] (default 0, 50, 100, 150)", default=None),
        "capacity": Key(CAPACITY, "the payload-capacity search per design", default=None),
        "co_design": Key(CO_DESIGN, "the co-design step after the grid (on by default: mean TCOT_min)", default=None),
        **MIN_TCOT_KEYS,
        "optimisation": Key(STUDY_OPTIMISATION, "the NLP's settings (by default every optimum at the asked hop "
                            "bound, the paper's filter reported beside it, as in the co-design step)", default=None),
        "execution": Key(EXECUTION, "where the points are computed", default=None),
        "robustness": Key(ROBUSTNESS, "friction, payload or slope ranges and the mean hops to failure of each good "
                          "optimum at some payloads, and TCOT_min against them (off by default)", default=None),
    },
    solve="cargo_opt.models.cargo.kinds.design_study_solve:solve",
    record="cargo_opt.models.cargo.kinds.design_records:DesignStudyRecord",
    page="cargo_opt.models.cargo.kinds.pages.design:design_study_page",
    resumable=True,
    check=cargo_check(check_study),
)
