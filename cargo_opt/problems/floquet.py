"""Problem kind ``floquet``: one gait's Floquet analysis, with independent checks of its multipliers.

Keys: those of the ``orbit`` kind (``model`` with the gait's parameters,
``start``, ``shooting``), and three checks, each a section of its own:

``finite_differences`` (default on)
    the map from saltation matrices against central differences of the
    event-driven simulator's Poincaré map, entry by entry (relative to its
    largest entry) and multiplier by multiplier: for a forced orbit the
    monodromy M against the stroboscopic map (one period simulated from
    each perturbed section state at tight tolerance), for an autonomous
    one the return map's Jacobian DP against the map from one closing
    event to the next (a walker's stride map);
``sections``
    a forced orbit re-solved with its section moved by each offset
    (fractions of the period): the non-trivial multipliers must not change
    (an autonomous orbit's section is its closing event: skipped);
``long_simulation`` (default on; stable gaits only)
    a simulation for many periods must reach the orbit (distance at the
    section): a forced orbit's from the robot's rest state (Cargo: the
    protocol's standstill), and its last period the orbit's TCOT (robots
    with a cost of transport); an autonomous orbit's from its section
    state displaced along the leading mode.

Writes ``result.json`` (the orbit record, the multipliers with their
eigenvectors, the monodromy, every check's numbers), ``floquet.npz`` (the
same arrays), ``orbit.csv``/``orbit.npz``, the figures ``orbit``,
``multipliers`` (every set of multipliers in the complex plane) and
``convergence`` (the long simulation's distance against cycles, with ρⁿ),
and ``report.md``. A failed orbit solve writes what it has and exits 3 (a failed solve).

This module holds the kind's entry and keys; the checks and files are
computed by :mod:`cargo_opt.problems.floquet_solve`.
"""

from __future__ import annotations

from typing import Any

from cargo_opt.analysis.gait_checks import LONG_SIMULATION_SETTINGS, LongSimulation
from cargo_opt.problems.limits import MAX_LONG_SIMULATION_CYCLES
from cargo_opt.problems.orbit import GAIT_KEYS, check_gait
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, Record, Spec, settings_section, shape


class Flag(Spec):
    """``true`` or ``false``."""

    expected = "true or false"

    def matches(self, value: Any) -> bool:
        return isinstance(value, bool)

    def check(self, value: Any, at: Cursor) -> bool:
        if not isinstance(value, bool):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        return value


_POSITIVE = Number(low=0.0, low_open=True)

FINITE_DIFFERENCES = Record({
    "enabled": Key(Flag(), "run the check", default=True),
    "step": Key(_POSITIVE, "state perturbation of the central differences (SI units)", default=3e-5),
    "tolerance": Key(_POSITIVE, "the simulator's rtol, atol and event-time tolerance", default=1e-12),
    "bound": Key(_POSITIVE, "largest accepted |M − M_fd| / max |M| and |μ − μ_fd|", default=1e-5),
})

SECTIONS = Record({
    "offsets": Key(ListOf(Number(low=0.0, high=1.0, high_open=True), min_length=0),
                   "section offsets from the orbit's section, as fractions of the period (empty: no check)",
                   default=[0.25, 0.5, 0.75]),
    "bound": Key(_POSITIVE, "largest accepted change of a non-trivial multiplier", default=1e-8),
})

#: ``long_simulation:``: the check's switch, then every setting of :class:`LongSimulation` from its row (periods
#: capped by the input limits).
LONG_SIMULATION = Record({
    "enabled": Key(Flag(), "run the check (stable gaits only)", default=True),
    **settings_section(LONG_SIMULATION_SETTINGS, LongSimulation, highs={"cycles": MAX_LONG_SIMULATION_CYCLES}).keys,
})


KIND = ProblemKind(
    name="floquet",
    summary="one gait's Floquet multipliers, checked against finite differences of the simulator, other "
            "sections and a long simulation",
    keys={
        **GAIT_KEYS,
        "finite_differences": Key(FINITE_DIFFERENCES, "check M against the simulator's Poincaré map", default=None),
        "sections": Key(SECTIONS, "check that the multipliers do not depend on the section", default=None),
        "long_simulation": Key(LONG_SIMULATION, "check that a simulation from standstill reaches the orbit",
                               default=None),
    },
    solve="cargo_opt.problems.floquet_solve:solve",
    record="cargo_opt.problems.floquet_solve:FloquetRecord",
    page="cargo_opt.report.page.kinds.gait:floquet_page",
    check=check_gait,
)
