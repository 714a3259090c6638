"""The rules of a run that both loops share: its settings, how it stops, which outcome an event takes.

Both simulation loops follow the same event rules (the compiled driver,
rk_driver.c, in C): a run stops with a :class:`Stop` (status and message);
an event takes the first admissible outcome (:func:`choose_outcome`); Zeno
stops a run when ``zeno_events`` events fall within ``zeno_window`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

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


def choose_outcome(functions: CvodesFunctions, mode: str, index: int, t: float, x: np.ndarray, p: np.ndarray,
                    tol: float = 1e-10):
    """(outcome, post-event state): the first outcome whose admissibility entries are all ≥ −tol.

    As :meth:`HybridSystem.select_outcome` (same rule, tolerance and
    message), from one evaluation of all outcomes' admissibility and resets;
    raises Stop("no_admissible_outcome") when none holds.
    """
    guard = functions.system.modes[mode].guards[index]
    admissibility, resets = functions.evaluator("outcomes", mode, index)(t, x, p)
    admissibility = admissibility.ravel()
    start, worst = 0, []
    for k, outcome in enumerate(guard.outcomes):
        if outcome.admissible is None:
            return outcome, resets[:, k].copy()
        size = outcome.admissible.numel_out(0)
        values = admissibility[start:start + size]
        start += size
        if np.all(values >= -tol):
            return outcome, resets[:, k].copy()
        worst.append(f"{outcome.label or outcome.target}: min {values.min():.3e}")
    raise Stop("no_admissible_outcome", f"in mode {mode!r}: guard {guard.kind!r}: no admissible outcome "
                                         f"at t={t:.9g} ({'; '.join(worst)})")


def zeno_message(recent: list[float], last: Event) -> str:
    """The message of a run stopped by Zeno: the last events' times and the last event."""
    return (f"Zeno/chattering: {len(recent)} events within {recent[-1] - recent[0]:.3g} s up to t = "
            f"{recent[-1]:.12g} s (last: {last.kind!r}, {last.mode_before!r} -> {last.mode_after!r})")
