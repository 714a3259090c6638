"""Starts for the minimum-TCOT NLP from protocol runs: an amplitude × frequency scan around the natural frequency.

The NLP needs a periodic orbit of the right mode sequence to start from. A
run from standstill that settles into a gait supplies one: one forcing
period of its last cycles (the robot's ``run_from_rest`` and
``settled_guess``: Cargo's are the paper's protocol). A single amplitude
ladder at the natural frequency (Cargo: Eq. 17's f_nat, the paper's
resonance estimate) misses much of the design space: the band of torque
frequencies in which the robot settles into running is narrow at low
amplitude and not always centred on f_nat (soft springs and large feet run
a few per cent above it), so the scan covers f_nat × ``frequency_factors``
at every amplitude of ``amplitudes`` [N m].

A run is a *gait* when its analysed cycles show a periodic motion the NLP
can start from:

* forwards: successful running, or a run that breaks a Table II limit or
  hops below the protocol's clearance only (the NLP holds both), with
  flight in every analysed cycle;
* backwards: every analysed cycle moves backwards (the paper labels it
  in-place swinging) with flight in every cycle, a *backward runner*.

Each gait's guess is cut over one torque period, or two where one period
does not close (a period-two gait). Gaits are grouped by direction and mode
sequence (the NLP's combinatorial choice: different sequences are
different branches of optima); within a group the runs are ranked by their
TCOT, the cheapest first (the nearest to the group's optimum). The scan
costs only protocol runs; orbits are shot by the caller for the groups it
uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from typing import Any

from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.robots.interface import RunningRobot

#: Default scan: amplitudes [N m] (the paper's grid ends at 55) and torque frequencies as factors of f_nat.
AMPLITUDES = (20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0)
FREQUENCY_FACTORS = (1.0, 1.05, 0.95, 1.1, 0.9)
FORWARDS, BACKWARDS = "forwards", "backwards"


@dataclass(frozen=True)
class ScanGrid:
    """The runs of a scan: ``amplitudes`` [N m] × f_nat·``frequency_factors`` [Hz], factors in the order run."""

    amplitudes: tuple[float, ...] = AMPLITUDES
    frequency_factors: tuple[float, ...] = FREQUENCY_FACTORS

    def __post_init__(self):
        if not self.amplitudes or not self.frequency_factors:
            raise ValueError("a start scan needs at least one amplitude and one frequency factor")
        if min(self.amplitudes) <= 0 or min(self.frequency_factors) <= 0:
            raise ValueError("start-scan amplitudes and frequency factors must be positive")

    def points(self, f_nat: float) -> list[tuple[float, float]]:
        """(amplitude [N m], frequency [Hz]) in run order: frequency by frequency, amplitudes rising."""
        return [(float(a), float(k * f_nat)) for k in self.frequency_factors for a in self.amplitudes]


@dataclass
class ScanStart:
    """One gait of the scan: its run's actuation, verdict and TCOT, and the orbit guess cut from it."""

    amplitude: float
    frequency: float
    classification: str
    direction: str
    tcot: float
    guess: OrbitGuess = field(repr=False)
    p: np.ndarray = field(repr=False)


@dataclass
class StartGroup:
    """The scan's gaits of one direction and mode sequence, the cheapest run first."""

    direction: str
    sequence: str
    periods: int
    starts: list[ScanStart]

    @property
    def key(self) -> tuple[str, str, int]:
        return self.direction, self.sequence, self.periods


@dataclass
class ScanResult:
    """Every run of a scan in brief (``tries``) and its gaits by group, forward groups first, cheapest first."""

    tries: list[dict]
    groups: list[StartGroup]

    def forward(self) -> list[StartGroup]:
        return [g for g in self.groups if g.direction == FORWARDS]

    def backward(self) -> list[StartGroup]:
        return [g for g in self.groups if g.direction == BACKWARDS]


def direction_of(run_result: Any, protocol: Any) -> str | None:
    """The direction in which a run's analysed cycles settle into a gait the NLP can start from (None: no gait)."""
    cycles = run_result.cycles[-protocol.analysed:]
    if not cycles or not all(c.has_flight for c in cycles):
        return None
    if run_result.classification in ("successful_running", "limits_exceeded") or (
            run_result.classification == "unsteady_running" and "foot clearance below" in run_result.reason):
        return FORWARDS
    if all(c.speed < -protocol.min_speed for c in cycles):
        return BACKWARDS
    return None


def _guess(model: RunningRobot, run_result: Any, protocol: Any) -> tuple[OrbitGuess | None, str]:
    """One forcing period of the settled run as a closed mode sequence, else two; None and why if neither closes."""
    why = ""
    for periods in (1, 2):
        try:
            guess = model.settled_guess(run_result, protocol, periods)
            guess.sequence.validate(model.system)
            return guess, ""
        except ValueError as err:
            why = str(err)
    return None, why


def scan_starts(model: RunningRobot, payload_mass: float, protocol: Any, grid: ScanGrid | None = None,
                first: tuple[float, float] | None = None, stop_at_first: bool = False) -> ScanResult:
    """Protocol runs over ``grid`` at ``payload_mass`` [kg]; the gaits they settle into, grouped (module docs).

    ``first`` (amplitude [N m], frequency [Hz]), e.g. a neighbouring
    optimum's, is run before the grid. ``stop_at_first``: end the scan at
    the first forward gait (a quick start where one is enough).
    """
    grid = grid or ScanGrid()
    p = model.parameter_vector(payload_mass=payload_mass)
    points = ([first] if first else []) + grid.points(model.natural_frequency(p))
    ps = [model.actuated(p, float(amplitude), float(frequency)) for amplitude, frequency in points]
    # one batch of every run, or one run at a time where the scan may end at its first gait
    runs = (model.run_from_rest(q, protocol, keep_simulation=True) for q in ps) if stop_at_first else \
        model.runs_from_rest(ps, protocol, keep_simulation=True)
    tries, groups = [], {}
    for (amplitude, frequency), result in zip(points, runs):
        direction = direction_of(result, protocol)
        guess, why = _guess(model, result, protocol) if direction else (None, "")
        tries.append({"amplitude": float(amplitude), "frequency": float(frequency),
                      "classification": result.classification, "reason": result.reason,
                      "speed": result.summary.get("speed"), "direction": direction if guess else None,
                      "sequence": guess.sequence.describe() if guess else None,
                      "message": (f"{result.classification}: {result.reason}" if not direction else
                                  f"a {direction} gait, {guess.sequence.periods} torque period(s)" if guess else
                                  f"a {direction} gait whose cut does not close: {why}")})
        if guess is None:
            continue
        start = ScanStart(float(amplitude), float(frequency), result.classification, direction,
                          abs(float(result.summary.get("tcot", np.nan))), guess, result.p)
        key = (direction, guess.sequence.describe(), guess.sequence.periods)
        groups.setdefault(key, StartGroup(*key, [])).starts.append(start)
        if stop_at_first and direction == FORWARDS:
            break
    for group in groups.values():
        group.starts.sort(key=lambda s: (not np.isfinite(s.tcot), s.tcot))
    ordered = sorted(groups.values(), key=lambda g: (g.direction != FORWARDS, g.starts[0].tcot))
    return ScanResult(tries, ordered)
