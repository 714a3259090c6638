"""Model-agnostic hybrid-systems machinery: system description, simulation,
shooting, Floquet analysis. Nothing here knows about Cargo."""

from cargo_opt.hybrid.simulate import (
    Event,
    Segment,
    SimulationError,
    SimulationResult,
    Simulator,
    ZenoError,
    simulate,
    simulator_for,
)
from cargo_opt.hybrid.system import Guard, HybridSystem, Mode, Outcome, make_function, saltation_matrix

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
    "saltation_matrix",
    "simulate",
    "simulator_for",
]
