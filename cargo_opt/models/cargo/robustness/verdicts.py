"""Does a gait survive? The two verdicts of a robustness margin, on a periodic orbit and on a simulated run.

Every margin is reported two ways:

- **success**: the paper's four success conditions still hold (forward
  speed in each analysed cycle, flight with a clearance of at least 2 mm in
  each step, the Table II limits, fastest/slowest cycle speed ≤ 1.2);
- **hopping**: the robot still hops forward, the physical failure being
  its end: a flight phase in every cycle, forward speed, the hip within its
  range (|φ_hip − φ_hip,rest| ≤ the Table II deflection).

On a periodic orbit (a point of a continued branch) each condition is a
:class:`Condition` with a *margin*, a number that is positive where the
condition holds and crosses zero (about linearly) at its edge, so that an
edge between two branch points is the secant root of the margin. An orbit
counts only while it is stable (spectral radius of the non-trivial
multipliers < 1): an unstable orbit is not where a run settles. On a
periodic orbit the fastest and slowest cycles are the same cycle, so the
fourth condition holds by construction. The flight's margin is the square
root of the hop height: near the end of a flight phase the apex clearance
falls with the square of the flight's duration, which itself falls about
linearly.

On a run, success is the protocol's classification; hopping is checked
over the cycles from ``from_cycle`` (the disturbance's, or the analysed
ones) on, the hip over the whole run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.paper.protocol import Protocol, RunResult, failing_condition

#: A flight whose apex clearance is below this [m] counts as gone: the branch stops there and the edge is the
#: secant root of √(hop height) (module docs).
HOP_FLOOR = 1e-6
VERDICTS = ("success", "hopping")


@dataclass(frozen=True)
class Condition:
    """One condition at one orbit: its name, the quantity's value and unit, the bound, the margin, whether it holds."""

    name: str
    value: float
    unit: str
    bound: str
    margin: float
    holds: bool

    def as_dict(self) -> dict:
        return {"condition": self.name, "value": self.value, "unit": self.unit, "bound": self.bound}


def _condition(name: str, value: float, unit: str, bound: str, margin: float, holds: bool | None = None) -> Condition:
    return Condition(name, float(value), unit, bound, float(margin), bool(margin > 0 if holds is None else holds))


def orbit_conditions(model: CargoModel, metrics: dict, spectral_radius: float, protocol: Protocol
                     ) -> dict[str, list[Condition]]:
    """The conditions of each verdict at one orbit (``metrics``: its
    :func:`~cargo_opt.models.cargo.paper.orbit_metrics.orbit_metrics`)."""
    par = model.parameters
    hop, speed = metrics["hop_height"], metrics["speed"]
    stability = _condition("stability", spectral_radius, "-", "spectral radius < 1", 1.0 - spectral_radius)
    forward = _condition("forward speed", speed, "m/s", f"> {protocol.min_speed:g} m/s", speed - protocol.min_speed)
    hip = _condition("hip deflection", metrics["max_hip_deflection"], "rad", f"<= {par.max_hip_deflection:g} rad",
                     par.max_hip_deflection - metrics["max_hip_deflection"])
    success = [stability, forward,
               _condition("hop height", hop, "m", f">= {protocol.min_clearance:g} m", protocol.clearance_margin(hop)),
               _condition("cycle-mean |current|", metrics["mean_abs_current"], "A",
                          f"<= {par.max_continuous_current:g} A",
                          par.max_continuous_current - metrics["mean_abs_current"]),
               _condition("motor speed", metrics["max_motor_speed"], "rad/s", f"<= {par.max_motor_speed:g} rad/s",
                          par.max_motor_speed - metrics["max_motor_speed"]),
               hip]
    flight = _condition("flight", hop, "m", "a flight phase in every cycle (apex clearance > 0)",
                        math.sqrt(max(hop, 0.0)), hop >= HOP_FLOOR)
    return {"success": success, "hopping": [stability, forward, flight, hip]}


def failed(conditions: list[Condition]) -> list[Condition]:
    """The conditions that do not hold."""
    return [c for c in conditions if not c.holds]


@dataclass(frozen=True)
class RunVerdict:
    """One verdict on one run: whether it survives and, if not, the condition that fails (name, value, text)."""

    survives: bool
    condition: str
    value: float | None
    text: str

    def as_dict(self) -> dict:
        return {"survives": self.survives, "condition": self.condition, "value": self.value, "text": self.text}


def run_verdicts(model: CargoModel, result: RunResult, protocol: Protocol, from_cycle: int) -> dict[str, RunVerdict]:
    """Both verdicts on a run: success by the paper's conditions, hopping over the cycles from ``from_cycle`` on."""
    if result.classification == "failed":
        success = RunVerdict(False, "simulation", None, result.reason)
    else:
        failing = failing_condition(model, result.steps, result.cycles, protocol)
        success = (RunVerdict(True, "", None, result.reason) if failing is None
                   else RunVerdict(False, failing[1], failing[2], f"{failing[0]}: {failing[3]}"))
    return {"success": success, "hopping": hopping(model, result, protocol, from_cycle)}


def hopping(model: CargoModel, result: RunResult, protocol: Protocol, from_cycle: int) -> RunVerdict:
    """Whether the run still hops forward from cycle ``from_cycle`` on (module docs), and what ends it if not."""
    if result.classification == "failed":
        return RunVerdict(False, "simulation", None, result.reason)
    limit = model.parameters.max_hip_deflection
    worst = max(result.cycles, key=lambda c: c.max_hip_deflection)
    if worst.max_hip_deflection > limit:
        return RunVerdict(False, "hip deflection", worst.max_hip_deflection,
                          f"cycle {worst.index}: hip deflection {worst.max_hip_deflection:.4g} rad > {limit:g} rad")
    for cycle in result.cycles[from_cycle:]:
        if not cycle.has_flight:
            return RunVerdict(False, "flight", 0.0, f"cycle {cycle.index} has no flight phase")
        if cycle.speed <= protocol.min_speed:
            return RunVerdict(False, "forward speed", cycle.speed,
                              f"cycle {cycle.index}: mean forward speed {cycle.speed:.4g} m/s")
    return RunVerdict(True, "", None, f"hops forward in every cycle from {from_cycle} on")

