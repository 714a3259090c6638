"""The ``robustness:`` section of the design kinds (``design_study``, ``co_design``): its keys and its check.

Off unless ``payloads`` lists some: the payloads [kg] whose gaits are
measured (among the kind's own), the ranges (``measures``, the torque held
fixed) and optionally ``rough_ground_sigma`` [m] for the mean hops to
failure. This module holds only the keys, so that validating a problem
imports no analysis; what is measured, and how, is
:mod:`~cargo_opt.models.cargo.kinds.design_robustness`.
"""

from __future__ import annotations

from typing import Any
from collections.abc import Sequence

from cargo_opt.models.cargo.kinds.keys import PAYLOAD_MASS
from cargo_opt.models.cargo.robustness.range_parameters import RANGE_PARAMETERS
from cargo_opt.problems.schema import Cursor, Key, ListOf, Null, Number, OneOf, Record, Text

ROBUSTNESS = Record({
    "payloads": Key(ListOf(PAYLOAD_MASS, min_length=0), "payloads [kg] whose good optima are measured, among the "
                    "study's (none: no robustness)", default=[]),
    "measures": Key(ListOf(Text(tuple(RANGE_PARAMETERS))), "the ranges measured, the torque held fixed",
                    default=["friction_range", "payload_range"]),
    "rough_ground_sigma": Key(OneOf((Null(), Number(low=0.0, low_open=True, unit="m"))),
                              "σ of the ground's height change per hop for the mean hops to failure (null: none)",
                              default=None),
})


def check_robustness(data: dict[str, Any], payloads: Sequence[float], at: Cursor) -> None:
    """The measured payloads must be among the study's."""
    for i, payload in enumerate(data["payloads"]):
        if payload not in payloads:
            raise at.child("payloads").child(i).error(
                f"expected one of the study's payloads ({', '.join(f'{m:g}' for m in payloads)}), got {payload:g}")


#: A range's two ends, in the order of its [lo, hi].
ENDS = ("lo", "hi")


def flat_column(key: str, verdict: str, end: str) -> str:
    """The flat column (points.csv, a measured payload row) of one end of one verdict's range, e.g.
    ``friction_range_success_lo``."""
    return f"{key}_{verdict}_{end}"
