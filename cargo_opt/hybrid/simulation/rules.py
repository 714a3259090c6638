"""The event rules of a simulation, stated once: both loops follow them (the compiled driver in C).

Guards are handled through their *oriented* values w = orientation·g,
chosen per segment so that every guard fires when w goes from > 0 to ≤ 0:
orientation +1 for falling guards (direction −1), −1 for rising ones, and
for two-sided guards the sign they start the segment with.

* **Entry** (:func:`entry_rule`): on entering a mode, each guard's
  orientation, whether it fires at once, is armed or grazing, and its
  detection offset.
* **Arming and crossing.** A guard is *armed* once w has been > 0 on the
  segment (or was at zero at entry); an armed guard whose w is < 0 at a
  detection point has crossed (an exact zero is a touch, not a crossing). A
  grazing guard adds its offset ε (∞ if two-sided) to w for detection until
  it has been past +ε (outside [−ε, ε] if two-sided; its orientation is then
  the sign there), and is located at its zero as any other.
* **Outcome** (:func:`choose_outcome`): the event takes the first admissible
  outcome (:func:`cargo_opt.hybrid.system.first_admissible`), its reset gives
  the new state; guards of the new mode that fire at once cascade.
* **Limits** (:func:`is_zeno`): a run stops on Zeno, ``zeno_events`` events
  within ``zeno_window`` seconds, and after ``max_events`` events.

The compiled driver exports its entry and outcome rules
(``rk_entry_rule``, ``rk_first_admissible`` in rk_driver.c), and
tests/test_event_rules.py holds them equal to the functions here; the CVODES
loop calls these functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cargo_opt.hybrid.system import first_admissible, outcome_violations

if TYPE_CHECKING:
    from cargo_opt.hybrid.simulation.functions import CvodesFunctions
    from cargo_opt.hybrid.simulation.results import Event


@dataclass(frozen=True)
class RunSettings:
    """The settings of one run (see :meth:`Simulator.run`): window [s], limits and tolerances."""

    window: float
    max_events: int
    event_time_tol: float
    zeno_events: int
    zeno_window: float
    guard_zero_tol: float


class Stop(Exception):
    """Ends a run with a status (see ``SimulationResult.status``) and a message."""

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class GuardEntry:
    """The guards of a mode just entered, one entry each (see :func:`entry_rule`)."""

    orientation: np.ndarray  # ±1.0
    two_sided: np.ndarray  # bool
    armed: np.ndarray  # bool
    grazing: np.ndarray  # bool
    offset: np.ndarray  # detection offset, in guard units: ε, ∞ (two-sided) or 0
    fire: int | None  # the guard that fires at once, if any


def entry_rule(g: np.ndarray, r: np.ndarray, directions: np.ndarray, tau: float, eps: float) -> GuardEntry:
    """The entry rule for a mode's guards with values ``g`` and rates ``r`` (along its flow) at entry.

    ``directions`` are the guards' (−1, 0, +1), ``tau`` [s] the look-ahead
    (10·event_time_tol) and ``eps`` the guard zero tolerance. A guard's rate
    ẇ is *significant* when |ẇ|·τ > ε, and the guard is *at zero* when
    |w| ≤ ε + |ẇ|·τ. A one-sided guard fires at entry when it is clearly
    past zero (w < 0 and not at zero), whatever its rate, and when its rate
    is significant and negative and within τ it will be more than ε past
    zero: it is about to cross. A one-sided guard bounds its mode's domain
    w ≥ 0 (a stance mode's λ_N ≥ 0 and friction cone, flight's gap ≥ 0), so
    a mode entered clearly outside it is left at once through that guard:
    a plastic touchdown into slip whose normal force would have to pull
    (λ_N < 0) lifts off again at the same instant, as the contact problem
    at the post-impact velocity demands, instead of holding the contact
    until λ_N has come back to zero. This cannot chatter: every firing at
    once needs its mode entered clearly outside its domain, and such a
    cascade happens at one instant, so it either ends in a mode whose
    guards hold or is stopped by the Zeno limit; after that liftoff the
    foot is on the ground with zero normal velocity, where the touchdown
    guard grazes (below) and fires only after a flight. One at zero that
    does not fire is armed: moving away (as the slip guard v_T = 0 just
    after slip onset), it fires when it crosses back. One at zero with an
    insignificant rate starts *grazing* (the gap at liftoff, where the
    normal velocity is zero as well): rounding and the integration error
    can put it a little below zero while the flow lifts it away, so until
    it has exceeded +ε its crossing is detected only once it is below −ε
    (and then located at zero, as any other). A two-sided guard (a
    crossing in either direction, with no domain side) never fires at
    entry; grazing, it takes the sign it has on leaving [−ε, ε] as
    orientation. The first firing guard, in declaration order, wins.
    """
    directions = np.asarray(directions, dtype=float)
    two_sided = directions == 0
    significant = np.abs(r) * tau > eps
    at_zero = np.abs(g) <= eps + np.abs(r) * tau
    entry_sign = np.where(np.where(at_zero, r, g) < 0, -1.0, 1.0)
    orientation = np.where(two_sided, entry_sign, -directions)
    w, rate = orientation * g, orientation * r
    fire = ~two_sided & (((w < 0) & ~at_zero) | (significant & (rate < 0) & (w + rate * tau < -eps)))
    armed = ~fire & ((w > 0) | at_zero)
    grazing = armed & at_zero & ~significant
    offset = np.where(grazing, np.where(two_sided, np.inf, eps), 0.0)
    return GuardEntry(orientation, two_sided, armed, grazing, offset, int(np.argmax(fire)) if fire.any() else None)


def is_zeno(recent: list[float], zeno_events: int, zeno_window: float) -> bool:
    """Whether the last ``zeno_events`` event times [s] (``recent``, oldest first) fall within ``zeno_window`` [s]."""
    count = max(1, zeno_events)
    return len(recent) >= count and recent[-1] - recent[-count] <= zeno_window


def choose_outcome(functions: CvodesFunctions, mode: str, index: int, t: float, x: np.ndarray, p: np.ndarray):
    """(outcome, post-event state) of guard ``index`` of ``mode`` at (t, x): the first admissible outcome.

    From one evaluation of all outcomes' admissibility and resets; raises
    Stop("no_admissible_outcome") when none holds, with the message of
    :meth:`HybridSystem.select_outcome`.
    """
    guard = functions.system.modes[mode].guards[index]
    admissibility, resets = functions.evaluator("outcomes", mode, index)(t, x, p)
    admissibility, values, start = admissibility.ravel(), [], 0
    for outcome in guard.outcomes:
        size = 0 if outcome.admissible is None else outcome.admissible.numel_out(0)
        values.append(None if outcome.admissible is None else admissibility[start:start + size])
        start += size
    chosen = first_admissible(values)
    if chosen is None:
        raise Stop("no_admissible_outcome", f"in mode {mode!r}: guard {guard.kind!r}: no admissible outcome "
                                             f"at t={t:.9g} ({outcome_violations(guard, values)})")
    return guard.outcomes[chosen], resets[:, chosen].copy()


def zeno_message(recent: list[float], last: Event) -> str:
    """The message of a run stopped by Zeno: the last events' times and the last event."""
    return (f"Zeno/chattering: {len(recent)} events within {recent[-1] - recent[0]:.3g} s up to t = "
            f"{recent[-1]:.12g} s (last: {last.kind!r}, {last.mode_before!r} -> {last.mode_after!r})")
