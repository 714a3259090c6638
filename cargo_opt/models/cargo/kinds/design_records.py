"""The records of the design kinds: ``co_design`` (one design optimised over payloads) and ``design_study`` (a grid of
designs × payloads, with the co-design over its box beside it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from cargo_opt.models.cargo.kinds.design_study_report import units
from cargo_opt.report.records import ResultRecord, quantity, unit_table

#: Units of a co-design's per-payload rows (``payloads``, ``baseline_payloads``, ``best_grid_payloads``).
PAYLOAD_ROW_UNITS = {"payload": "kg", "tcot": "", "amplitude": "N m", "frequency": "Hz", "spectral_radius": "",
                     "speed": "m/s", "hop_height": "m"}


@dataclass(frozen=True, kw_only=True)
class CoDesignRecord(ResultRecord):
    """The ``co_design`` kind's result (:meth:`~cargo_opt.optimisation.co_design.CoDesignResult.as_dict`), and,
    inside a design study, the co-design over its grid's box with the best grid design beside it."""

    KIND: ClassVar[str] = "co_design"

    status: str
    message: str
    objective_kind: str
    design: dict[str, float] = quantity(units_from="design_units")
    design_bounds: dict[str, Any] = quantity(units_from="design_units")
    objective: float | None = quantity("", "the mean (or worst) TCOT_min over the payloads")
    baseline_objective: float | None = quantity("", "the same at the paper's design")
    improvement: float | None = quantity("", "relative improvement over the paper's design")
    verified: bool
    max_spectral_radius: float | None = quantity("")
    payloads: list[dict[str, Any]] = quantity(PAYLOAD_ROW_UNITS)
    baseline_payloads: list[dict[str, Any]] = quantity(PAYLOAD_ROW_UNITS)
    active_constraints: list[Any]
    ipopt: dict[str, Any]
    timings: dict[str, Any] = quantity("s")
    sensitivities: dict[str, float] | None = None
    start: str | None = None  # in a design study: where the co-design started
    wall_time: float | None = quantity("s", default=None)
    best_grid_design: dict[str, float] | None = None
    best_grid_objective: float | None = quantity("", default=None)
    best_grid_payloads: list[dict[str, Any]] = quantity(PAYLOAD_ROW_UNITS, default_factory=list)
    #: With a ``robustness:`` section: its settings and the measured gaits, ``co_designed`` and ``paper_design``
    #: ([{payload, tcot, robustness, flat columns}]; ``design_robustness.measure_gaits``)
    robustness: dict[str, Any] | None = None
    design_units: dict[str, str] = unit_table()

    @classmethod
    def of(cls, data: dict[str, Any]) -> CoDesignRecord:
        """The record of a co-design's :meth:`as_dict` (and a study's additions), units of its design's names."""
        study_units = units()
        return cls(**data, design_units={name: study_units.get(name) for name in data["design"]})


@dataclass(frozen=True, kw_only=True)
class DesignStudyRecord(ResultRecord):
    """The ``design_study`` kind's result: the grid, the paper's design, the co-design step, a row per design
    (its payloads, capacity, means and margins), the Pareto fronts, the best designs and the sweep's bookkeeping."""

    KIND: ClassVar[str] = "design_study"

    grid: dict[str, Any] = quantity(units_from="quantity_units")
    paper_design: dict[str, float] = quantity(units_from="quantity_units")
    co_design: CoDesignRecord | None
    designs: list[dict[str, Any]] = quantity(units_from="quantity_units")
    pareto: dict[str, list[int]]  # design indices of the fronts: mean TCOT against capacity, against mean speed
    best: dict[str, Any] = quantity(units_from="quantity_units")
    sweep: dict[str, Any]
    #: The ``robustness:`` section's settings, how many optima it measured, the co-design's measured gaits, the
    #: Pareto fronts of TCOT_min against each margin and the designs compared side by side (None when off;
    #: :mod:`~cargo_opt.models.cargo.kinds.robustness_tradeoffs`); the measures themselves are in the designs'
    #: payload rows.
    robustness: dict[str, Any] | None = None
    quantity_units: dict[str, str] = unit_table()
