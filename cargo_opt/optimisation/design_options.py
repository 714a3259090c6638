"""The design optimisers' defaults and choices that their problem kinds' keys name too.

The payloads of a default co-design and design study, what a co-design
minimises over them (:class:`Objective`) and its stability margin, apart
from the optimisers (:mod:`~cargo_opt.optimisation.co_design`,
:mod:`~cargo_opt.optimisation.design_study`) so that validating a problem
imports no NLP machinery.
"""

from __future__ import annotations

import enum

#: Payloads [kg] of the default co-design and design study.
PAYLOADS = (0.0, 50.0, 100.0, 150.0)
#: Default stability margin ρ_max of every payload's gait.
MAX_SPECTRAL_RADIUS = 0.95


class Objective(str, enum.Enum):
    """What the co-design minimises over the payloads."""

    MEAN = "mean"  # the mean TCOT_min
    MAX = "max"  # the worst TCOT_min, through an epigraph variable
