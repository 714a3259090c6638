"""The fixed mode sequence of a periodic orbit and its initial guess, cut from a settled simulation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cargo_opt.hybrid.system import HybridSystem, Outcome

if TYPE_CHECKING:
    from cargo_opt.hybrid.simulation import LoggedRun, RunLog, SimulationResult


@dataclass(frozen=True)
class Transition:
    """The event that ends a segment: guard ``guard_index`` of the segment's mode, outcome ``outcome``.

    ``kind`` is the guard's kind (for messages); ``outcome`` is the outcome's
    label, or its target mode when unlabelled (as in ``simulation.Event``).
    """

    kind: str
    guard_index: int
    outcome: str


@dataclass(frozen=True)
class ModeSequence:
    """A fixed hybrid execution: modes m_0 … m_{S−1} and the transitions between them.

    Forced orbits (``forcing_period`` T [s]) span ``periods`` = k forcing
    periods from a stroboscopic section inside m_0 back to it, so
    m_{S−1} = m_0 and there are S − 1 transitions. Autonomous orbits
    (``forcing_period`` None) start just after an event and close with it:
    S transitions, the last one from m_{S−1} back to m_0; ``periods`` then
    only records how many recurrences of that event the orbit spans.
    """

    modes: tuple[str, ...]
    transitions: tuple[Transition, ...]
    forcing_period: float | None
    periods: int = 1

    @property
    def autonomous(self) -> bool:
        return self.forcing_period is None

    @property
    def segments(self) -> int:
        return len(self.modes)

    def describe(self) -> str:
        """One line such as ``roll -slip_onset_forward[slip_forward]-> slip_forward -liftoff[flight]-> ...``."""
        parts = [self.modes[0]]
        for j, transition in enumerate(self.transitions):
            parts.append(f"-{transition.kind}[{transition.outcome}]-> {self.modes[(j + 1) % self.segments]}")
        return " ".join(parts)

    def outcome(self, system: HybridSystem, j: int) -> Outcome:
        """The :class:`Outcome` object of transition ``j``."""
        return system.modes[self.modes[j]].guards[self.transitions[j].guard_index].outcomes[
            self.outcome_index(system, j)]

    def outcome_index(self, system: HybridSystem, j: int) -> int:
        """Position of transition ``j``'s outcome in its guard's outcome list."""
        transition = self.transitions[j]
        guard = system.modes[self.modes[j]].guards[transition.guard_index]
        target = self.modes[(j + 1) % self.segments]
        for index, outcome in enumerate(guard.outcomes):
            if outcome.name == transition.outcome and outcome.target == target:
                return index
        raise ValueError(f"transition {j} ({transition.kind}): guard has no outcome {transition.outcome!r} "
                         f"into {target!r}")

    def validate(self, system: HybridSystem) -> None:
        """Raise ``ValueError`` naming the first inconsistency with ``system``."""
        if self.periods < 1:
            raise ValueError("a mode sequence spans at least one period")
        if self.forcing_period is not None and not self.forcing_period > 0:
            raise ValueError(f"forcing period must be positive, got {self.forcing_period}")
        unknown = [m for m in self.modes if m not in system.modes]
        if unknown:
            raise ValueError(f"{system.name}: unknown modes {unknown}; known: {', '.join(system.modes)}")
        expected = self.segments if self.autonomous else self.segments - 1
        if len(self.transitions) != expected:
            raise ValueError(f"{self.segments} segments need {expected} transitions, got {len(self.transitions)}")
        if not self.autonomous and self.modes[-1] != self.modes[0]:
            raise ValueError(f"a forced orbit ends in the mode it starts in ({self.modes[0]!r}), "
                             f"not {self.modes[-1]!r}")
        for j, transition in enumerate(self.transitions):
            guards = system.modes[self.modes[j]].guards
            if not 0 <= transition.guard_index < len(guards):
                raise ValueError(f"transition {j}: mode {self.modes[j]!r} has no guard {transition.guard_index}")
            if guards[transition.guard_index].kind != transition.kind:
                raise ValueError(f"transition {j}: guard {transition.guard_index} of {self.modes[j]!r} is "
                                 f"{guards[transition.guard_index].kind!r}, not {transition.kind!r}")
            self.outcome_index(system, j)


@dataclass(frozen=True)
class OrbitGuess:
    """A mode sequence with an initial guess: segment start states (S × nx) and durations h_j [s].

    ``t_section`` [s] is the start time of segment 0 (the stroboscopic
    section of a forced orbit; the closing event's time of an autonomous one).
    """

    sequence: ModeSequence
    t_section: float
    states: np.ndarray
    durations: np.ndarray

    def as_record(self) -> dict:
        """This guess as JSON-able data (modes, transitions, periods, section time [s], start states, durations [s])."""
        seq = self.sequence
        return {"modes": list(seq.modes),
                "transitions": [[t.kind, t.guard_index, t.outcome] for t in seq.transitions],
                "forcing_period": seq.forcing_period, "periods": seq.periods, "t_section": float(self.t_section),
                "states": np.asarray(self.states).tolist(), "durations": np.asarray(self.durations).tolist()}

    @classmethod
    def from_record(cls, record: dict) -> OrbitGuess:
        """The inverse of :meth:`as_record`."""
        transitions = tuple(Transition(k, int(g), o) for k, g, o in record["transitions"])
        sequence = ModeSequence(tuple(record["modes"]), transitions, record["forcing_period"],
                                int(record["periods"]))
        return cls(sequence, float(record["t_section"]), np.asarray(record["states"], float),
                   np.asarray(record["durations"], float))


def sequence_from_simulation(result: SimulationResult | LoggedRun, t_start: float, periods: int = 1,
                             period: float | None = None) -> OrbitGuess:
    """The mode sequence and guess of ``periods`` periods of a (settled) simulation from ``t_start`` [s].

    ``result``: a SimulationResult or a batch's LoggedRun (its samples and
    its :class:`~cargo_opt.hybrid.simulation.RunLog`, read alike).
    Forced (``period`` = T [s]): the events in (t_start, t_start + k·T) give
    the transitions, the segments cut at both ends the start states and
    durations. The state at t_start is the simulated one when t_start is on
    the output grid, otherwise interpolated linearly within its segment
    (good enough for a guess). t_start must not coincide with an event.

    Autonomous (``period`` None): the orbit starts just after the first
    event at or after t_start and closes at the ``periods``-th recurrence of
    the same event (same mode, guard and outcome).
    """
    if periods < 1:
        raise ValueError("periods must be at least 1")
    log = result.log
    if period is None:
        return _autonomous_guess(log, t_start, periods)
    t_end = t_start + periods * period
    first, last = float(log.segment_start[0]), float(log.segment_end[-1])
    if t_end > last * (1 + 1e-12) or t_start < first:
        raise ValueError(f"[{t_start:.9g}, {t_end:.9g}] s is not inside the simulated [{first:.9g}, {last:.9g}] s")
    close = 1e-9 * max(1.0, abs(t_end))
    times = log.event_time
    if np.any(np.abs(times - t_start) < close) or np.any(np.abs(times - t_end) < close):
        raise ValueError(f"the section t = {t_start:.9g} s coincides with an event; choose another phase")
    events = np.flatnonzero((times > t_start) & (times < t_end))
    segments = np.flatnonzero((log.segment_end > t_start) & (log.segment_start < t_end))
    if len(segments) != len(events) + 1:
        raise ValueError(f"{len(events)} events but {len(segments)} segments in the window: a zero-length "
                         f"segment or an incomplete event log")
    x0 = _state_at(result, log, segments[0], t_start)
    starts = [x0] + [log.event_x_after[e] for e in events]
    cut = [t_start] + [float(times[e]) for e in events] + [t_end]
    sequence = ModeSequence(tuple(str(log.segment_mode[k]) for k in segments), _transitions(log, events), period,
                            periods)
    return OrbitGuess(sequence, float(t_start), np.array(starts), np.diff(cut))


def _transitions(log: RunLog, events) -> tuple[Transition, ...]:
    """The transitions of the log's ``events`` (indices), in order."""
    return tuple(Transition(str(log.event_kind[e]), int(log.event_guard[e]), str(log.event_outcome[e]))
                 for e in events)


def _autonomous_guess(log: RunLog, t_start: float, periods: int) -> OrbitGuess:
    events = np.flatnonzero(log.event_time >= t_start)
    if not events.size:
        raise ValueError(f"no event after t = {t_start:.9g} s to cut an autonomous orbit at")

    def key(e):  # an event's mode before it (the segment it ends), guard and outcome
        return str(log.segment_mode[e]), int(log.event_guard[e]), str(log.event_outcome[e])

    recurrences = [i for i, e in enumerate(events) if key(e) == key(events[0])]
    if len(recurrences) <= periods:
        raise ValueError(f"the event {log.event_kind[events[0]]!r} recurs only {len(recurrences) - 1} times after "
                         f"t = {t_start:.9g} s; need {periods}")
    cycle = events[1:recurrences[periods] + 1]
    starts = [log.event_x_after[events[0]]] + [log.event_x_after[e] for e in cycle[:-1]]
    times = [float(log.event_time[events[0]])] + [float(log.event_time[e]) for e in cycle]
    sequence = ModeSequence(tuple(str(log.segment_mode[e]) for e in cycle), _transitions(log, cycle), None, periods)
    return OrbitGuess(sequence, float(log.event_time[events[0]]), np.array(starts), np.diff(times))


def _state_at(result: SimulationResult | LoggedRun, log: RunLog, segment: int, t: float) -> np.ndarray:
    """State at time t inside the log's ``segment``: a grid sample of its mode if there is one, else interpolated."""
    t_start, t_end, mode = log.segment_start[segment], log.segment_end[segment], log.segment_mode[segment]
    inside = np.flatnonzero((result.t > t_start) & (result.t < t_end) & (np.asarray(result.mode) == mode))
    times = np.concatenate([[t_start], result.t[inside], [t_end]])
    states = np.vstack([log.segment_x_start[segment], result.x[inside], log.segment_x_end[segment]])
    return np.array([np.interp(t, times, column) for column in states.T])
