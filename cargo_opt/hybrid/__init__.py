"""Model-agnostic hybrid-systems machinery: system description, simulation,
shooting, Floquet analysis. Nothing here knows about Cargo."""

from cargo_opt.hybrid.system import Guard, HybridSystem, Mode, Outcome, make_function, saltation_matrix

__all__ = ["Guard", "HybridSystem", "Mode", "Outcome", "make_function", "saltation_matrix"]
