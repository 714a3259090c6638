"""Model-agnostic hybrid-systems machinery: system description, simulation,
shooting, Floquet analysis. Nothing here knows about Cargo."""

from cargo_opt.hybrid.simulation import (
    Event,
    Segment,
    SimulationError,
    SimulationResult,
    Simulator,
    ZenoError,
    simulate,
    simulator_for,
)
from cargo_opt.hybrid.system import (Guard, HybridSystem, Mode, Outcome, make_function, saltation_function,
                                     saltation_matrix)

__all__ = [
    "Event",
    "Guard",
    "HybridSystem",
    "Mode",
    "Outcome",
    "Segment",
    "SimulationError",
    "SimulationResult",
    "Simulator",
    "ZenoError",
    "make_function",
    "saltation_function",
    "saltation_matrix",
    "simulate",
    "simulator_for",
]

from cargo_opt.hybrid.floquet import FloquetResult, floquet  # noqa: E402
from cargo_opt.hybrid.shooting import (  # noqa: E402
    ModeSequence,
    OrbitGuess,
    ShootingOptions,
    ShootingResult,
    Transition,
    sequence_from_simulation,
    solve_periodic_orbit,
)

__all__ += [
    "FloquetResult",
    "ModeSequence",
    "OrbitGuess",
    "ShootingOptions",
    "ShootingResult",
    "Transition",
    "floquet",
    "sequence_from_simulation",
    "solve_periodic_orbit",
]
