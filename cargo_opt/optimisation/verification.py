"""Proof of an optimum by simulation: the paper's protocol from standstill must settle onto the optimal orbit.

An NLP optimum is an orbit of a fixed mode sequence that the optimiser
found; whether the robot *runs* it is a separate question. The check runs the
paper's protocol (``analysis.protocol.run``: rest in the static equilibrium,
the optimal torque for 50 cycles, the last 25 analysed) with the
event-driven simulator, and asks three things:

1. **successful**: the protocol classifies the run as successful running
   (forward in every analysed cycle, flight with ≥ 2 mm clearance in every
   step, the Table II limits, speed ratio ≤ 1.2);
2. **converged to the optimal orbit**: at one phase of the torque cycle
   (the middle of the orbit's longest segment, far from its events:
   :func:`comparison_sample`), in each of the last ``compared_cycles``
   cycles, the simulated state is in the orbit's mode and equals the orbit's
   state there up to the forward position x_C (a free translation): every
   other coordinate within ``state_tolerance`` (1 %) of that coordinate's
   range over the orbit (the units differ: m, rad, m/s, rad/s), and the
   deviation does not grow over the compared cycles (the run converges,
   at the rate of the leading Floquet multiplier, rather than sitting near
   the orbit by chance): its largest value over the last half of them is at
   most that over the first half (complex multipliers make the convergence
   oscillate from cycle to cycle: at 100 kg the deviation went 1.7e-4,
   1.1e-4, 1.7e-4 in three cycles while shrinking 100× every 30 cycles). The simulated state at the section is integrated
   exactly to the section time from the last output sample before it;
3. **TCOT agrees**: the protocol's TCOT (the mean over the analysed steps,
   Eq. 16) is within ``tcot_tolerance`` (0.5 %) of the optimum's.

``verified`` is the conjunction; ``reasons`` lists every failed item. The
cyclic deviation D_c (Eq. 15) of an exact periodic orbit is 0; the D_c
reported for an optimum is the verifying run's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cargo_opt.analysis.protocol import Protocol, RunResult, run
from cargo_opt.hybrid.shooting import ShootingResult
from cargo_opt.hybrid.simulation import simulator_for
from cargo_opt.models.cargo.model import CargoModel

TCOT_TOLERANCE = 0.005
STATE_TOLERANCE = 0.01
COMPARED_CYCLES = 10


@dataclass
class Verification:
    """The simulator's verdict on one optimum (see the module docs)."""

    verified: bool
    successful: bool
    converged: bool
    tcot_agrees: bool
    classification: str
    reason: str
    tcot_run: float
    tcot_orbit: float
    tcot_error: float  # relative
    state_deviation: float  # at the last compared section, relative to each coordinate's range on the orbit
    cyclic_deviation: float  # D_c of the run [rad]
    reasons: list = field(default_factory=list)
    run: RunResult | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        return {key: getattr(self, key) for key in (
            "verified", "successful", "converged", "tcot_agrees", "classification", "reason", "tcot_run",
            "tcot_orbit", "tcot_error", "state_deviation", "cyclic_deviation", "reasons")}


def comparison_sample(orbit: ShootingResult) -> int:
    """Index of the orbit sample nearest the middle of its longest segment: the phase where runs are compared.

    Far from every event, so that a run a hair away from the orbit is in the
    orbit's mode there (at the orbit's own section, which can lie just
    before an event, a difference of 5e-9 in the optimum flipped the verdict).
    """
    starts = orbit.problem.node_times(orbit.durations, orbit.p)[:, 0]
    j = int(np.argmax(orbit.durations))
    middle = starts[j] + orbit.durations[j] / 2
    inside = [k for k, mode in enumerate(orbit.samples.mode) if mode == orbit.sequence.modes[j]
              and starts[j] <= orbit.samples.t[k] <= starts[j] + orbit.durations[j]]
    return min(inside, key=lambda k: abs(orbit.samples.t[k] - middle))


def section_deviations(model: CargoModel, run_result: RunResult, orbit: ShootingResult, p: np.ndarray,
                       protocol: Protocol, compared_cycles: int = COMPARED_CYCLES) -> list[float]:
    """Per compared cycle: max_i |x_sim,i(t_k) − x_orbit,i| / range_i over the non-translation coordinates.

    t_k: the comparison phase (:func:`comparison_sample`) in cycle k.

    range_i is coordinate i's range over the orbit's samples; inf when the
    run is in another mode at the section (or the short run to it fails).
    """
    sim = run_result.simulation
    period = 1.0 / float(p[model.parameter_names.index("frequency")])
    index = comparison_sample(orbit)
    phase = orbit.samples.t[index] % period
    keep = [i for i in range(model.system.nx) if i not in orbit.translation]
    target = orbit.samples.x[index, keep]
    samples = orbit.samples.x[:, keep]
    scale = np.maximum(samples.max(axis=0) - samples.min(axis=0), 1e-12)
    mode0 = orbit.samples.mode[index]
    simulator = simulator_for(model.system, rtol=protocol.rtol, atol=protocol.atol)
    deviations = []
    for k in range(protocol.cycles - compared_cycles, protocol.cycles):
        t_k = k * period + phase
        before = int(np.searchsorted(sim.t, t_k, side="right")) - 1
        if before < 0 or t_k > sim.t_final:
            return [math.inf]
        step = simulator.run(sim.x[before], sim.mode[before], t_k, p, t0=float(sim.t[before]))
        if not step.ok or step.mode[-1] != mode0:
            return [math.inf]
        deviations.append(float(np.max(np.abs(step.x[-1][keep] - target) / scale)))
    return deviations


def verify_optimum(model: CargoModel, payload_mass: float, actuation: dict, p: np.ndarray, orbit: ShootingResult,
                   tcot_orbit: float, protocol: Protocol | None = None, tcot_tolerance: float = TCOT_TOLERANCE,
                   state_tolerance: float = STATE_TOLERANCE) -> Verification:
    """Run the protocol at the optimal actuation and compare it with the optimal orbit (see the module docs)."""
    protocol = protocol or Protocol()
    values = dict(actuation)
    amplitude = values.pop("amplitude", 0.0)
    frequency = values.pop("frequency")
    result = run(model, payload_mass, amplitude, frequency, protocol, keep_simulation=True, **values)
    successful = result.successful
    tcot_run = float(result.summary.get("tcot", math.nan))
    error = abs(tcot_run - tcot_orbit) / tcot_orbit if math.isfinite(tcot_run) else math.inf
    deviations = section_deviations(model, result, orbit, p, protocol) if result.simulation.ok else [math.inf]
    deviation = deviations[-1]
    half = len(deviations) // 2
    growing = half > 0 and max(deviations[half:]) > max(deviations[:half])
    converged = deviation <= state_tolerance and not growing
    agrees = error <= tcot_tolerance
    reasons = []
    if not successful:
        reasons.append(f"the protocol run is {result.classification.replace('_', ' ')}: {result.reason}")
    if not converged:
        reasons.append("the run does not settle onto the optimal orbit: " + (
            f"state deviation at the section {deviation:.3g} of the orbit's range > {state_tolerance:g}"
            if math.isfinite(deviation) and not growing else
            f"the deviation at the section grows: at most {max(deviations[:half]):.3g} in the first "
            f"{half} compared cycles, {max(deviations[half:]):.3g} in the last {len(deviations) - half}" if growing
            else "at the section it is in another contact mode than the orbit"))
    if not agrees:
        reasons.append(f"the run's TCOT {tcot_run:.6g} differs from the optimum's {tcot_orbit:.6g} by "
                       f"{error * 100:.3g} % > {tcot_tolerance * 100:g} %")
    return Verification(successful and converged and agrees, successful, converged, agrees, result.classification,
                        result.reason, tcot_run, tcot_orbit, error, deviation,
                        float(result.summary.get("cyclic_deviation", math.nan)), reasons, result)
