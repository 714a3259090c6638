"""What a simulation returns: the event log, the smooth segments, the output grid and the run's status."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: Status of a run that reached ``t_final``; anything else is a failure.
COMPLETED = "completed"


class SimulationError(RuntimeError):
    """A simulation stopped before ``t_final`` (see ``SimulationResult.status``)."""


class ZenoError(SimulationError):
    """Events accumulated in time (chattering, Zeno behaviour)."""


@dataclass(frozen=True)
class Event:
    """One discrete transition, exactly as applied by the simulator.

    ``time`` [s] is the located crossing (within ``event_time_tol``);
    ``kind`` is the guard's kind and ``guard_index`` its position in
    ``mode_before``'s guards; ``outcome`` is the outcome's label (its target
    mode when unlabelled); ``x_before`` and ``x_after`` are the states on
    either side of the reset.
    """

    time: float
    kind: str
    guard_index: int
    mode_before: str
    mode_after: str
    outcome: str
    x_before: np.ndarray
    x_after: np.ndarray


@dataclass(frozen=True)
class Segment:
    """One smooth piece of the trajectory in one mode, between two events (times in s).

    ``quadratures`` are the integrals of the system's quadratures over the
    segment, in the order of ``HybridSystem.quadrature_names``.
    """

    mode: str
    t_start: float
    t_end: float
    x_start: np.ndarray
    x_end: np.ndarray
    quadratures: np.ndarray


@dataclass
class SimulationResult:
    """Everything one run produced.

    ``t`` [s], ``x`` (len(t) × nx), ``mode`` and ``q`` (len(t) × nq, the
    quadratures accumulated since t0) form the output grid: t0 + k·output_step
    and t_final when ``output_step`` is given; otherwise every window grid
    point plus both sides of every event (an event time then appears twice:
    the state before, in the old mode, then the state after, in the new one).
    ``events`` and ``segments`` are the exact event log, with
    ``len(segments) == len(events) + 1``; ``t_final``, ``x_final`` and
    ``mode_final`` are where the run ended; ``quadratures`` the totals.
    ``status`` is ``"completed"``, ``"zeno"``, ``"max_events"``,
    ``"integrator_failure"`` or ``"no_admissible_outcome"``, and ``message``
    says what happened, when and in which mode. ``stats`` counts events and
    integrator calls and gives the wall time [s]; for CVODES also windows,
    location steps (integrations to trial times) and window retries after an
    integrator failure; for DOP853 steps, rejected steps (switch splits
    included), right-hand-side, guard and switching-function evaluations,
    switch splits and quadrature kinks (the two treatments of a switch in
    :mod:`cargo_opt.hybrid.compiled`).
    """

    t: np.ndarray
    x: np.ndarray
    mode: list[str]
    q: np.ndarray
    events: list[Event]
    segments: list[Segment]
    t_final: float
    x_final: np.ndarray
    mode_final: str
    quadrature_names: tuple[str, ...]
    quadratures: dict[str, float]
    status: str
    message: str
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run reached ``t_final``."""
        return self.status == COMPLETED

    def event_times(self, kind: str | None = None) -> np.ndarray:
        """Times [s] of all events, or of the events of one guard kind."""
        return np.array([e.time for e in self.events if kind is None or e.kind == kind])

    @cached_property
    def log(self) -> RunLog:
        """The run's events and segments as arrays (see :class:`RunLog`), built on first access."""
        ev, seg = self.events, self.segments
        nx, nq = self.x.shape[1], len(self.quadrature_names)
        return RunLog(
            event_time=np.array([e.time for e in ev]), event_kind=np.array([e.kind for e in ev], dtype=object),
            event_guard=np.array([e.guard_index for e in ev], dtype=int),
            event_outcome=np.array([e.outcome for e in ev], dtype=object),
            event_x_before=np.array([e.x_before for e in ev]).reshape(-1, nx),
            event_x_after=np.array([e.x_after for e in ev]).reshape(-1, nx),
            segment_mode=np.array([s.mode for s in seg], dtype=object),
            segment_start=np.array([s.t_start for s in seg]), segment_end=np.array([s.t_end for s in seg]),
            segment_x_start=np.array([s.x_start for s in seg]).reshape(-1, nx),
            segment_x_end=np.array([s.x_end for s in seg]).reshape(-1, nx),
            segment_quadratures=np.array([s.quadratures for s in seg]).reshape(len(seg), nq))  # nq may be 0

    def raise_for_status(self) -> SimulationResult:
        """Return self if the run completed; raise ZenoError or SimulationError with the message otherwise."""
        if self.status == "zeno":
            raise ZenoError(self.message)
        if not self.ok:
            raise SimulationError(self.message)
        return self



@dataclass
class RunLog:
    """A run's events and segments as arrays, one row per event or segment (times in s).

    The same numbers as :class:`Event` and :class:`Segment` (``len(segment_*)
    == len(event_*) + 1``), for post-processing that works on whole columns
    instead of per-event objects: built by :attr:`SimulationResult.log` or,
    without the objects, straight from the compiled driver's event log
    (:func:`~cargo_opt.hybrid.simulation.compiled_loop.run_batch`).
    """

    event_time: np.ndarray
    event_kind: np.ndarray  # guard kind per event (object array of str)
    event_guard: np.ndarray  # the guard's index among its mode's guards, per event
    event_outcome: np.ndarray  # the outcome's label per event (object array of str)
    event_x_before: np.ndarray  # events × nx
    event_x_after: np.ndarray
    segment_mode: np.ndarray  # mode name per segment (object array of str)
    segment_start: np.ndarray
    segment_end: np.ndarray
    segment_x_start: np.ndarray  # segments × nx
    segment_x_end: np.ndarray
    segment_quadratures: np.ndarray  # segments × nq: each segment's integrals


@dataclass
class LoggedRun:
    """A completed run's output grid (as in :class:`SimulationResult`, ``mode`` an object array of names), where
    it ended, and its :class:`RunLog`: what :func:`~cargo_opt.hybrid.simulation.compiled_loop.run_batch` returns
    instead of a SimulationResult, without per-event objects.

    ``make_log`` builds the log on first use of :attr:`log` (a short run
    read only for its samples and its end, as a hop of a rough-ground
    chain, never needs it).
    """

    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    q: np.ndarray
    x_final: np.ndarray
    mode_final: str
    quadrature_names: tuple[str, ...]
    make_log: Callable[[], RunLog] = field(repr=False, compare=False)
    stats: dict[str, float] = field(default_factory=dict)

    #: A LoggedRun is always a completed run (a stopped one is returned as its SimulationResult).
    ok = True

    @cached_property
    def log(self) -> RunLog:
        """The run's events and segments as arrays."""
        return self.make_log()
