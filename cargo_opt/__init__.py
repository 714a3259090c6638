"""cargo_opt: optimal design and periodic-orbit analysis of hopping robots.

The first subject is *Cargo*, a one-legged parallel-elastic hopper. One hybrid
flight/stance model, built symbolically in CasADi (:mod:`cargo_opt.models.cargo`),
serves the simulator, the periodic-orbit solver and the optimiser through the
model-agnostic interface of :mod:`cargo_opt.hybrid`.
"""

__version__ = "0.1.0"
