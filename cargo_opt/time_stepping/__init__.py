"""The paper's simulation method: Moreau's midpoint rule with a one-point contact LCP (Section III-A).

A second simulator of the same model, beside the event-driven one of
:mod:`cargo_opt.hybrid`: :mod:`~cargo_opt.time_stepping.scheme` is the step
(midpoint rule, the 8-case LCP) for any system declared as a
:class:`ContactSystem`; :mod:`~cargo_opt.time_stepping.simulator` runs it
on a fixed step grid with bisection, compiled, and returns the event-driven
simulator's result type. Nothing here knows about Cargo.
"""

from cargo_opt.time_stepping.scheme import CASES, CONTACT_MODES, ContactSystem, step_function
from cargo_opt.time_stepping.simulator import (DEFAULT_MIN_STEP, DEFAULT_STEP, TimeSteppingSimulator,
                                               simulator_for)

__all__ = ["CASES", "CONTACT_MODES", "ContactSystem", "DEFAULT_MIN_STEP", "DEFAULT_STEP", "TimeSteppingSimulator",
           "simulator_for", "step_function"]
