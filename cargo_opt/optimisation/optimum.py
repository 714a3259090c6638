"""The verified minimum-TCOT gait at one payload from one start: NLP, orbit checks, simulator proof.

Steps (each documented in its module):

1. **NLP** (:func:`cargo_opt.optimisation.min_tcot.minimise_tcot`) from an
   orbit guess (a settled protocol run's cycle, or an optimum carried over
   from a neighbouring design or payload); where starts come from and how
   the optima of several starts are compared is the gait finder's
   (:mod:`cargo_opt.optimisation.gait_finder`).
2. **Proof** (:func:`cargo_opt.optimisation.verification.verify_optimum`): runs
   from standstill at the optimal actuation, (a) the paper's protocol and
   (b) a run as long as the orbit's spectral radius asks; verified means (b).

**Hop height at the bound.** The optimum's steady orbit sits on the hop
bound (2 mm by default: lower hops cost less). The protocol, however, checks
every analysed step of the *transient* from standstill, and when the
transient approaches the orbit from below, cycles 26-50 still hop slightly
less than the orbit (at 100 kg: 1.98 mm against 2.00 mm, a transient of
ρ^26 ≈ 1 % at spectral radius 0.85), so the paper's filter calls the run
unsteady although it converges to the optimum. Such an optimum is not the
answer to the paper's question (the cheapest gait that *passes the filter
from standstill*), so the NLP is re-solved, warm-started at the last optimum,
with the hop bound raised by twice the shortfall the run showed, at most
``MAX_REFINEMENTS`` times (the same NLP, its hop rows' bound moved: its rows
and IPOPT's Functions are not built again, see
:func:`~cargo_opt.optimisation.min_tcot.minimise_tcot`). Every bound tried, with its TCOT and why it was
raised, is recorded (``refinements``); the record's ``min_hop_height`` is
the bound of the reported optimum. The refinement serves the paper's filter
(a), and only where (a)'s run has settled onto the orbit (state and TCOT
agree) so that the hop height is all the filter objects to: a run still far
from a slowly attracting orbit after 50 cycles (light payloads) says nothing
about the orbit's hop height, and that optimum is reported at the asked
bound, verified or not by (b). Any other failure of the proof is not
refined: it is reported (``verified: false`` or ``protocol_passes: false``
with the reasons). With ``protocol_filter="report"`` nothing is refined:
the optimum is the NLP's at the asked bound and (a)'s verdict is reported
beside it (a design study compares designs, and its co-design, at the same
constraints this way).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.robots.interface import RunningRobot
from cargo_opt.optimisation.min_tcot import MinTcotOptions, MinTcotResult, minimise_tcot
from cargo_opt.optimisation.nlp_layout import ConstraintKind
from cargo_opt.optimisation.options import ProtocolFilter
from cargo_opt.optimisation.verification import Verification, verify_optimum

#: Re-solves with a raised hop bound when the protocol's transient hops below the bound.
MAX_REFINEMENTS = 3
#: How far the re-solved orbit's ρ may exceed ρ_max and still be within the margin: where the margin row
#: is active, IPOPT meets it to its constraint tolerance and the re-solved Floquet ρ differs from the
#: NLP's by the integrators' noise (both far below this).
MARGIN_TOLERANCE = 1e-6


@dataclass
class PayloadOptimum:
    """Everything about the minimum-TCOT gait at one payload (see the module docs).

    ``status``: ``"verified"`` (optimal and proven by the simulator),
    ``"unverified"`` (optimal, but the simulator check failed: ``verification``
    says why), ``"no_start"`` (no start to solve from: no protocol run of
    the scan settles into a forward gait and no optimum could be carried
    in), or the NLP's failure status (``"infeasible"``, ``"not_converged"``,
    ``"inconsistent_orbit"``). ``start`` says where the reported optimum
    started; the gait finder adds ``branches`` (every distinct optimum it
    found, the cheapest first) and ``search`` (every start it tried, the
    scan's runs, the continuation paths: the evidence behind "no gait").
    """

    payload_mass: float
    status: str
    message: str
    f_nat: float
    result: MinTcotResult | None = None
    verification: Verification | None = None
    start: dict = field(default_factory=dict)
    refinements: list = field(default_factory=list)
    max_spectral_radius: float | None = None
    wall_time: float = 0.0
    timings: dict = field(default_factory=dict)
    branches: list = field(default_factory=list)
    search: dict = field(default_factory=dict)

    @property
    def optimal(self) -> bool:
        return self.result is not None and self.result.success

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    @property
    def stable(self) -> bool:
        return self.optimal and self.result.gait.stability.stable

    @property
    def within_margin(self) -> bool:
        """Stable, and ρ ≤ ρ_max (to :data:`MARGIN_TOLERANCE`) when a stability margin was asked for."""
        if not self.stable:
            return False
        return self.max_spectral_radius is None or \
            self.result.spectral_radius <= self.max_spectral_radius + MARGIN_TOLERANCE

    @property
    def good(self) -> bool:
        """Verified by simulation and within the stability margin: a gait the design can be credited with."""
        return self.verified and self.within_margin

    def as_dict(self) -> dict:
        """JSON-ready record: the keys the CLI prints and the sweep table holds (SI units)."""
        record = {"payload_mass": self.payload_mass, "status": self.status, "message": self.message,
                  "verified": self.verified, "optimal": self.optimal, "f_nat": self.f_nat, "start": self.start,
                  "refinements": self.refinements, "wall_time": self.wall_time, "timings": self.timings,
                  "branches": self.branches, "search": self.search}
        result = self.result
        if result is None:
            return record
        metrics = result.metrics
        ver = self.verification
        record.update({
            "tcot": result.tcot if result.success else None,
            "cot_mech": metrics.get("cot_mech"),
            "speed": metrics.get("speed"),
            "amplitude": result.actuation.get("amplitude"),
            "frequency": result.actuation.get("frequency"),
            "actuation": result.actuation,
            "hop_height": metrics.get("hop_height"),
            "min_hop_height": self.refinements[-1]["min_hop_height"] if self.refinements else None,
            "mean_abs_current": metrics.get("mean_abs_current"),
            "max_motor_speed": metrics.get("max_motor_speed"),
            "max_hip_deflection": metrics.get("max_hip_deflection"),
            "duty_factor": metrics.get("duty_factor"),
            "period": metrics.get("period"),
            "tcot_gap": metrics.get("tcot_gap"),
            "cyclic_deviation": ver.cyclic_deviation if ver else None,
            "spectral_radius": result.spectral_radius if result.success else None,
            "stable": self.stable,
            "within_margin": self.within_margin,
            "max_spectral_radius": self.max_spectral_radius,
            "multipliers": result.multipliers,
            "floquet_multipliers": ([[float(m.real), float(m.imag)] for m in result.gait.stability.nontrivial]
                                    if result.success else None),
            "active_constraints": result.active,
            "at_sequence_boundary": result.at_sequence_boundary,
            "sequence": result.sequence,
            "ipopt": result.ipopt,
            "protocol_passes": ver.protocol_passes if ver else None,
            "verification_cycles": ver.long_run.cycles if ver else None,
            "verification": ver.as_dict() if ver else None,
            "orbit": result.gait.orbit.as_guess().as_record() if result.success else None,
        })
        if result.sensitivities is not None:
            record.update(sensitivity_record(result.sensitivities))
        return record


def sensitivity_record(sensitivities: dict) -> dict:
    """The record's sensitivity keys: ``sensitivities`` {θ: dTCOT_min/dθ}, ``amplitude_sensitivities`` and
    ``frequency_sensitivities`` {θ: dA*/dθ, df*/dθ} (SI units per unit of θ), ``sensitivity_analysis`` (the
    active set they hold on, every free parameter's derivatives, the chain-rule check, notes)."""
    actuation = sensitivities["actuation"]
    return {"sensitivities": sensitivities["tcot"],
            "amplitude_sensitivities": actuation.get("amplitude"),
            "frequency_sensitivities": actuation.get("frequency"),
            "sensitivity_analysis": {key: sensitivities[key] for key in (
                "active_set", "null_space", "actuation", "tcot_by_chain_rule", "notes")}}


def optimum_from_start(model: RunningRobot, payload_mass: float, guess: OrbitGuess, p: np.ndarray,
                       options: MinTcotOptions, protocol: Any, start: dict | None = None,
                       solved: MinTcotResult | None = None) -> PayloadOptimum:
    """The verified minimum-TCOT gait at ``payload_mass`` [kg] from one start: ``guess`` at parameters p.

    The NLP from the guess (or ``solved``, its result when already
    computed), then the proof by simulation and, with
    ``protocol_filter="refine"``, the hop-bound re-solves (module docs).
    ``start`` describes where the guess came from (kept in the record).
    Searching for starts, and choosing among the optima of several, is the
    gait finder's (:mod:`cargo_opt.optimisation.gait_finder`).
    """
    started = time.perf_counter()
    f_nat = model.natural_frequency(model.parameter_vector(payload_mass=payload_mass))
    start = dict(start or {})
    bound = options.min_hop_height
    refinements, result = [], None
    timings = {"nlp": 0.0, "verification": 0.0}
    for attempt in range(MAX_REFINEMENTS + 1):
        solve_started = time.perf_counter()
        if attempt == 0 and solved is not None:
            result = solved
            timings["nlp"] += solved.wall_time
        else:
            result = minimise_tcot(model, guess, p, dataclasses.replace(options, min_hop_height=bound), warm=result)
        timings["nlp"] += time.perf_counter() - solve_started
        step = {"min_hop_height": bound, "status": result.status, "tcot": result.tcot,
                "iterations": result.ipopt["iterations"]}
        refinements.append(step)
        if not result.success:
            return PayloadOptimum(payload_mass, result.status, result.message, f_nat, result, None, start,
                                  refinements, options.max_spectral_radius, time.perf_counter() - started, timings)
        check_started = time.perf_counter()
        verification = verify_optimum(model, result.p, result.gait.orbit,
                                      result.tcot, protocol, spectral_radius=result.spectral_radius)
        timings["verification"] += time.perf_counter() - check_started
        step["verified"], step["protocol_passes"] = verification.verified, verification.protocol_passes
        hop_min = verification.run.summary.get("hop_height_min", math.nan)
        shortfall, low = protocol.min_clearance - hop_min, math.isfinite(hop_min) and not protocol.clears(hop_min)
        hop_active = any(a["kind"] == ConstraintKind.HOP_HEIGHT.name for a in result.active)
        settled = verification.converged and verification.tcot_agrees  # (a)'s run is on the orbit
        refine = options.protocol_filter == ProtocolFilter.REFINE
        if not refine or verification.protocol_passes or not (hop_active and low and settled) \
                or attempt == MAX_REFINEMENTS:
            break
        step["reason"] = (f"the protocol's transient hops {shortfall * 1e3:.3g} mm below the "
                          f"{protocol.min_clearance * 1e3:g} mm filter; re-solving with the bound raised by twice that")
        bound += 2 * shortfall
    status = "verified" if verification.verified else "unverified"
    long = verification.long_run
    message = result.message + (f"; verified by a {long.cycles}-cycle run from standstill" if verification.verified
                                else "; NOT verified: " + "; ".join(verification.reasons))
    message += (f"; the paper's {protocol.cycles}-cycle protocol passes" if verification.protocol_passes
                else "; the paper's protocol does not pass: " + "; ".join(verification.protocol_reasons))
    return PayloadOptimum(payload_mass, status, message, f_nat, result, verification, start, refinements,
                          options.max_spectral_radius, time.perf_counter() - started, timings)
