"""Problem kind ``robustness``: the robustness record of one gait of Cargo, with its torque held fixed.

Keys (besides ``description``, ``outputs``, ``quick``): ``model`` (Cargo
and its parameters; ``payload_mass`` [kg] and, together or not at all, the
sine's ``amplitude`` [N m] and ``frequency`` [Hz]: the gait the paper's
protocol settles into at that torque; without them the minimum-TCOT gait at
the payload, as ``cargo-opt robustness`` does) and ``rough_ground``
(``height``: standard deviations σ [m] of the ground's change at every
hop; ``friction``: σ of the friction coefficient drawn per hop; ``runs``:
the Monte Carlo runs that check each chain; ``chain``: the Markov chain's
grid and draws). The record is :func:`~cargo_opt.models.cargo.robustness.record.robustness_record`
with the first-passage times of :func:`~cargo_opt.models.cargo.robustness.first_passage.rough_ground`,
in result.json as
:class:`~cargo_opt.models.cargo.kinds.robustness_solve.RobustnessRecord`; the figures ``robustness_margins``
(every margin as bars, success solid over hopping light, each labelled
with the conditions that end it) and, with rough ground, ``first_passage``
(mean hops to failure against σ); the page tables the margins.

Its checks: each margin's edges are confirmed by the runs just inside
(survives) and just outside (fails); the sensitivity norm agrees with the
simulated small steps to 5 %; each chain's mean first-passage time lies in
its Monte Carlo interval. docs/robustness.md explains each measure.

This module holds the kind's entry and keys; the measures are computed and
drawn by :mod:`~cargo_opt.models.cargo.kinds.robustness_solve`.
"""

from __future__ import annotations

from typing import Any

from cargo_opt.models.cargo.plugin import torque_values
from cargo_opt.models.cargo.robustness.first_passage import ChainOptions
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, Record

#: The Markov chain's default settings (the ``chain:`` keys' defaults).
_CHAIN = ChainOptions()


def _check(data: dict[str, Any], root: Cursor) -> None:
    """Cargo, the sine's amplitude and frequency together or not at all, nothing else of the torque."""
    model = root.child("model")
    if data["model"]["name"] != "cargo":
        raise model.child("name").error(f"this kind is Cargo's: expected cargo, got {data['model']['name']!r}")
    parameters = data["model"]["parameters"]
    other = [name for name in torque_values(parameters) if name not in ("amplitude", "frequency")]
    if other:
        raise model.child("parameters").child(other[0]).error(
            "the gait's torque is the sine's amplitude and frequency (or, without both, the minimum-TCOT gait)")
    if ("amplitude" in parameters) != ("frequency" in parameters):
        given = "amplitude" if "amplitude" in parameters else "frequency"
        raise model.child("parameters").child(given).error(
            "amplitude and frequency go together (without both: the minimum-TCOT gait at the payload)")


_SIGMA = Number(low=0.0, low_open=True)
CHAIN = Record({
    "points": Key(Number(low=3, high=15, integer=True), "grid values per rolling coordinate",
                  default=_CHAIN.points),
    "reach": Key(Number(low=0.0, low_open=True, high=10.0), "the grid's radius [pilot standard deviations]",
                 default=_CHAIN.reach),
    "nodes": Key(Number(low=1, high=25, integer=True), "equal-probability draws per grid state", default=_CHAIN.nodes),
    "pilot": Key(Number(low=10, high=10_000, integer=True), "hops of the pilot simulation that scales the grid",
                 default=_CHAIN.pilot),
})
ROUGH_GROUND = Record({
    "height": Key(ListOf(Number(low=0.0, low_open=True, unit="m"), min_length=0),
                  "standard deviations σ of the ground's height change at every hop", default=[]),
    "friction": Key(ListOf(_SIGMA, min_length=0), "standard deviations σ of the friction coefficient drawn per "
                    "hop", default=[]),
    "runs": Key(Number(low=0, high=10_000, integer=True), "Monte Carlo runs that check each chain (0: none)",
                default=200),
    "chain": Key(CHAIN, "the Markov chain on the stride map", default=None),
})

KIND = ProblemKind(
    name="robustness",
    summary="one gait's friction, payload and slope ranges, largest steps and pushes, sensitivity norm and hops to "
            "failure on rough ground, with its torque held fixed",
    keys={"rough_ground": Key(ROUGH_GROUND, "ground drawn anew at every hop: the mean first-passage time by a "
                                            "Markov chain, checked by Monte Carlo", default=None)},
    solve="cargo_opt.models.cargo.kinds.robustness_solve:solve",
    record="cargo_opt.models.cargo.kinds.robustness_solve:RobustnessRecord",
    page="cargo_opt.models.cargo.kinds.pages.robustness:robustness_page",
    check=_check,
)
