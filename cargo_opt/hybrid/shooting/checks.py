"""Consistency of a solved orbit with the hybrid system: guards that must not fire, the firing guard, outcomes.

A solution of c(z) = 0 is a periodic orbit of the mode sequence; these
checks make it one of the hybrid system (see :mod:`cargo_opt.hybrid.shooting`).
Each returns its violations as messages naming segment, guard and size.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from cargo_opt.hybrid.simulation import simulator_for
from cargo_opt.hybrid.system import is_admissible

if TYPE_CHECKING:
    from cargo_opt.hybrid.shooting.problem import ShootingProblem


def check_guards(problem: ShootingProblem, pieces, starts: np.ndarray, p: np.ndarray) -> list[str]:
    """Violations of the guard logic along every segment (see the module docs).

    With the oriented guard w = −direction·g (> 0 inside the mode's domain;
    a two-sided guard is oriented by its sign of largest magnitude on the
    segment), every sample must have w ≥ −tol, tol =
    guard_tolerance·max(1, max |g| on the segment): below it later on, the
    guard has crossed (a missed event); below it at the segment's start,
    the mode is entered clearly outside its domain, and the simulator's
    entry rule (:func:`~cargo_opt.hybrid.simulation.rules.entry_rule`) leaves
    it at once through that guard. The firing guard is exempt at the
    segment's last sample, where w = 0, and must arrive there with dw/dt < 0
    (no grazing).
    """
    system, seq, opts = problem.system, problem.sequence, problem.options
    compiled = simulator_for(system).compiled_modes()  # the simulator's library: its guards in compiled code
    found = []
    for j, (mode, (t, x)) in enumerate(zip(seq.modes, pieces)):
        firing = seq.transitions[j].guard_index if j < len(seq.transitions) else None
        every = compiled.guard_values(mode, t, x, p) if compiled is not None else None
        for index, guard in enumerate(system.modes[mode].guards):
            values = (every[:, index] if every is not None
                      else np.asarray(guard.function.map(len(t))(t[None, :], x.T, p)).ravel())
            orientation = -guard.direction if guard.direction else np.sign(values[np.argmax(np.abs(values))])
            w = orientation * values
            tol = opts.guard_tolerance * max(1.0, float(np.max(np.abs(values))))
            checked = w[:-1] if index == firing else w
            missed = checked < -tol
            if missed[0]:
                found.append(f"segment {j} ({mode}): guard {guard.kind!r} is {checked[0]:.3e} at the segment's "
                             f"start, t = {t[0]:.9g} s: the mode is left at once")
            elif missed.any():
                k = int(np.argmax(missed))
                found.append(f"segment {j} ({mode}): guard {guard.kind!r} crosses to {checked[k]:.3e} at "
                             f"t = {t[k]:.9g} s, before the segment ends")
            if index == firing:
                rate = orientation * float(system.guard_rate(mode, index)(starts[j + 1], x[-1], p))
                if not rate < 0:
                    found.append(f"segment {j} ({mode}): guard {guard.kind!r} reaches zero with rate "
                                 f"{rate:+.3e} (grazing or the wrong direction)")
    return found


def check_outcomes(problem: ShootingProblem, ends: np.ndarray, starts: np.ndarray, p: np.ndarray) -> list[str]:
    """The taken outcome is admissible and no earlier outcome of its guard is (the outcome rule,
    :func:`~cargo_opt.hybrid.system.first_admissible`, with a tolerance relative to the values)."""
    system, seq, tol = problem.system, problem.sequence, problem.options.admissibility_tolerance
    found = []
    for j, transition in enumerate(seq.transitions):
        guard = system.modes[seq.modes[j]].guards[transition.guard_index]
        taken = seq.outcome_index(system, j)
        for index, outcome in enumerate(guard.outcomes[:taken + 1]):
            values, worst, scale = None, math.inf, 1.0
            if outcome.admissible is not None:
                values = np.asarray(outcome.admissible(starts[j + 1], ends[j], p)).ravel()
                worst, scale = float(values.min()), max(1.0, float(np.max(np.abs(values))))
            ok = is_admissible(values, tol * scale)
            label = outcome.name
            if index == taken and not ok:
                found.append(f"transition {j} ({transition.kind}): outcome {label!r} is not admissible "
                             f"(min {worst:.3e})")
            elif index < taken and ok:
                found.append(f"transition {j} ({transition.kind}): outcome {label!r} precedes "
                             f"{transition.outcome!r} and is admissible, so the system takes it instead")
    return found
