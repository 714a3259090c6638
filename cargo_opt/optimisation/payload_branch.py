"""The minimum-TCOT optimum of one design followed in the payload: one NLP, the payload its parameter.

A capacity search (:mod:`cargo_opt.optimisation.design_capacity`) asks
for the optimum at payload after payload along one branch. Solving each
as a new problem (carrying the last optimum's orbit, building the NLP,
phase 1 where the carried orbit violates a row, the NLP without the
stability margin before the one with it) spends most of its time on
what the last solve knew already. Here the NLP is built once with the
payload as a parameter θ (``minimise_tcot(..., parametric=("payload_mass",))``)
and each new payload re-solves it, warm from the last optimum's point and
multipliers moved by a **secant predictor**: w(m) ≈ w₁ + (m − m₁)·(w₁ − w₀)/(m₁ − m₀)
through the two nearest optima on the branch (the last one alone at the
first step). Where the stability margin binds, the NLP with the margin row
is built once, at the payload where the free optimum first leaves it, and
carried from there.

**The margin as a located event**: between the last optimum within the
margin without its row (ρ₀ < ρ_max) and the first that needs it, the
payload where ρ reaches ρ_max is located by the secant of ρ(m) through
the two free optima and reported with the margin row's multiplier at the
next optimum (:attr:`PayloadBranch.events`).

Every optimum is verified as the gait finder's are
(:func:`cargo_opt.optimisation.optimum.optimum_from_start`: the run from
standstill, the paper's filter reported); the records are the finder's
(:meth:`PayloadOptimum.as_dict`), their ``search`` naming the branch step.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from cargo_opt.optimisation.gait_finder import PAYLOAD, design_of
from cargo_opt.optimisation.min_tcot import MinTcotOptions, MinTcotResult, minimise_tcot
from cargo_opt.optimisation.nlp_layout import ConstraintKind
from cargo_opt.optimisation.optimum import PayloadOptimum, optimum_from_start
from cargo_opt.robots.interface import RunningRobot

#: IPOPT iterations a step of the branch may take (a predicted step converges in a few tens; past the branch's end
#: IPOPT spends hundreds proving infeasibility, each with the margin row's cost): more ends the step as failed, and
#: the caller's step control shortens it.
STEP_ITERATIONS = 50


class PayloadBranch:
    """The optima of ``model`` at ``options`` on one branch, by payload [kg], and the events located between them.

    ``events``: [{event, payload [kg] (located), between [kg, kg], multiplier}]
    in the order found.
    """

    def __init__(self, model: RunningRobot, options: MinTcotOptions, protocol: Any):
        self.model, self.options, self.protocol = model, options, protocol
        #: the good optima (verified, within the margin) by payload: the predictor's points
        self.optima: dict[float, MinTcotResult] = {}
        self.events: list[dict] = []

    def start(self, payload: float, orbit_guess, actuation: dict, margin_binds: bool = False) -> PayloadOptimum:
        """The branch's first optimum at ``payload`` [kg] from a known optimum's orbit and actuation (a record's);
        ``margin_binds``: that optimum needed the margin row (its NLP is solved with the row at once)."""
        p0 = self.model.parameter_vector(payload_mass=payload, **actuation)
        result = minimise_tcot(self.model, orbit_guess, p0, self.options, parametric=(PAYLOAD,),
                               margin_binds=margin_binds)
        return self._verified(payload, orbit_guess, result, {"kind": "branch start", "payload_mass": payload})

    def solve(self, payload: float) -> PayloadOptimum:
        """The optimum at ``payload`` [kg], continued from the nearest good optima of the branch (module docs)."""
        below = sorted((m for m in self.optima if m < payload), key=lambda m: payload - m)
        if not below:
            raise ValueError(f"no optimum of the branch below {payload:g} kg to continue from")
        m1 = below[0]
        last = self.optima[m1]
        warm = last
        if len(below) > 1 and _same_layout(self.optima[below[1]], last):
            m0 = below[1]
            slope = (last.w - self.optima[m0].w) / (m1 - m0)
            warm = dataclasses.replace(last, w=last.w + (payload - m1) * slope)
        p0 = self.model.parameter_vector(payload_mass=payload, **last.actuation)
        step = dataclasses.replace(self.options, max_iterations=min(self.options.max_iterations, STEP_ITERATIONS))
        guess = last.gait.orbit.as_guess()
        result = minimise_tcot(self.model, guess, p0, step, warm=warm, parametric=(PAYLOAD,))
        origin = {"design": design_of(self.model), "payload_mass": m1}
        optimum = self._verified(payload, guess, result, {"kind": "branch", "from": origin,
                                                          "predictor": "secant" if warm is not last else
                                                          "last optimum"})
        if result.success:
            self._locate_margin(m1, last, result)
        return optimum

    def _verified(self, payload: float, guess, result: MinTcotResult, start: dict) -> PayloadOptimum:
        """``result`` (solved from ``guess``) verified as the finder's optima are, kept as a predictor point when
        good; its search in brief."""
        started = time.perf_counter()
        optimum = optimum_from_start(self.model, payload, result.gait.orbit.as_guess() if result.success else guess,
                                     result.p, self.options, self.protocol, start, solved=result)
        if optimum.good:
            self.optima[payload] = optimum.result
        optimum.search = {"effort": "payload branch", "starts": [{**start, "status": result.status,
                                                                  "message": result.message}],
                          "paths": [], "scan": None}
        optimum.wall_time = result.wall_time + time.perf_counter() - started
        return optimum

    def _locate_margin(self, m1: float, before: MinTcotResult, after: MinTcotResult) -> None:
        """Where the optimum first needs the margin row between ``m1`` and ``after``'s payload: ρ = ρ_max located."""
        limit = self.options.max_spectral_radius
        if limit is None or before.ipopt.get("margin_row") or not after.ipopt.get("margin_row"):
            return
        m2 = after.payload_mass
        rho1, rho2 = before.spectral_radius, after.ipopt.get("free_spectral_radius", math.nan)
        located = m1 + (limit - rho1) * (m2 - m1) / (rho2 - rho1) if math.isfinite(rho2) and rho2 > rho1 else None
        self.events.append({"event": f"the stability margin rho = {limit:g} becomes active",
                            "payload_mass": located, "between": [m1, m2],
                            "multiplier": _multiplier(after, ConstraintKind.STABILITY.name)})


def _same_layout(a: MinTcotResult, b: MinTcotResult) -> bool:
    return a.problem is b.problem and a.w is not None and b.w is not None and a.w.size == b.w.size


def _multiplier(result: MinTcotResult, kind: str) -> float | None:
    values = [a["multiplier"] for a in result.active if a["kind"] == kind]
    return float(np.max(np.abs(values))) if values else None
