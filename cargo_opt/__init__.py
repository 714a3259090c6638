"""cargo_opt: optimal design and periodic-orbit analysis of hopping robots.

The first subject is *Cargo*, a one-legged parallel-elastic hopper. One hybrid
flight/stance model, built symbolically in CasADi (:mod:`cargo_opt.models.cargo`),
serves the simulator, the periodic-orbit solver and the optimiser through the
model-agnostic interface of :mod:`cargo_opt.hybrid`.

The public API is the names below, importable from ``cargo_opt`` itself
(``from cargo_opt import CargoModel, run_protocol, find_gait``) and listed with
their purpose in ``docs/api.md``. They are resolved on first use (PEP 562), so
``import cargo_opt`` stays cheap: the command line imports only what a
subcommand needs.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Public name -> (module, attribute in it). One table, read by __getattr__,
#: __dir__, the API test and docs/api.md.
API: dict[str, tuple[str, str]] = {
    # robots: the interface every model implements, and the registry of models
    "RobotModel": ("cargo_opt.robots.interface", "RobotModel"),
    "robot_model": ("cargo_opt.robots.registry", "robot_model"),
    # the model
    "CargoParameters": ("cargo_opt.models.cargo", "CargoParameters"),
    "CargoModel": ("cargo_opt.models.cargo", "CargoModel"),
    "equilibrium": ("cargo_opt.models.cargo.statics", "equilibrium"),
    "eq17_frequency": ("cargo_opt.models.cargo.statics", "eq17_frequency"),
    "linearised_frequencies": ("cargo_opt.models.cargo.statics", "linearised_frequencies"),
    # the paper's protocol and maps
    "Protocol": ("cargo_opt.models.cargo.paper.protocol", "Protocol"),
    "RunResult": ("cargo_opt.models.cargo.paper.protocol", "RunResult"),
    "run_protocol": ("cargo_opt.models.cargo.paper.protocol", "run"),
    "paper_grid": ("cargo_opt.models.cargo.paper.running_map", "paper_grid"),
    "MapGrid": ("cargo_opt.models.cargo.paper.running_map", "MapGrid"),
    "running_map": ("cargo_opt.models.cargo.paper.running_map", "running_map"),
    # gaits as periodic orbits, their stability and continuation
    "find_gait": ("cargo_opt.analysis.gait", "find_gait"),
    "Gait": ("cargo_opt.analysis.gait", "Gait"),
    "orbit_metrics": ("cargo_opt.models.cargo.paper.orbit_metrics", "orbit_metrics"),
    "energy_budget": ("cargo_opt.models.cargo.paper.energy_budget", "energy_budget"),
    "ShootingOptions": ("cargo_opt.hybrid.shooting", "ShootingOptions"),
    "solve_periodic_orbit": ("cargo_opt.hybrid.shooting", "solve_periodic_orbit"),
    "floquet": ("cargo_opt.hybrid.floquet", "floquet"),
    "poincare_map_finite_differences": ("cargo_opt.hybrid.floquet", "poincare_map_finite_differences"),
    "ContinuationOptions": ("cargo_opt.hybrid.continuation", "ContinuationOptions"),
    "continue_orbit": ("cargo_opt.hybrid.continuation", "continue_orbit"),
    # optimisation
    "MinTcotOptions": ("cargo_opt.optimisation.min_tcot", "MinTcotOptions"),
    "find_optimum": ("cargo_opt.optimisation.gait_finder", "find_optimum"),
    "FinderOptions": ("cargo_opt.optimisation.gait_finder", "FinderOptions"),
    "payload_sweep": ("cargo_opt.optimisation.payload_sweep", "payload_sweep"),
    "verify_optimum": ("cargo_opt.optimisation.verification", "verify_optimum"),
    "cycle_deviations": ("cargo_opt.optimisation.verification", "cycle_deviations"),
    "DesignGrid": ("cargo_opt.optimisation.design_study", "DesignGrid"),
    "Capacity": ("cargo_opt.optimisation.design_study", "Capacity"),
    "design_study": ("cargo_opt.optimisation.design_study", "design_study"),
    "Executor": ("cargo_opt.analysis.executor", "Executor"),
    "CoDesignOptions": ("cargo_opt.optimisation.co_design", "CoDesignOptions"),
    "co_design": ("cargo_opt.optimisation.co_design", "co_design"),
    "ScenarioOptions": ("cargo_opt.optimisation.scenarios", "ScenarioOptions"),
    "robust_optimum": ("cargo_opt.optimisation.scenarios", "robust_optimum"),
    # robustness of a gait
    "robustness_gait": ("cargo_opt.models.cargo.robustness.record", "robustness_gait"),
    "robustness_record": ("cargo_opt.models.cargo.robustness.record", "robustness_record"),
    "robustness_text": ("cargo_opt.models.cargo.robustness.text", "robustness_text"),
    "RoughGround": ("cargo_opt.models.cargo.robustness.first_passage", "RoughGround"),
    "chain_mfpt": ("cargo_opt.models.cargo.robustness.first_passage", "chain_mfpt"),
    "rough_ground": ("cargo_opt.models.cargo.robustness.first_passage", "rough_ground"),
    # figures
    "plot_run": ("cargo_opt.models.cargo.paper.run_figures", "plot_run"),
    "plot_tcot_maps": ("cargo_opt.models.cargo.kinds.design_study_report", "plot_tcot_maps"),
    "BranchRun": ("cargo_opt.report.branch_summary", "BranchRun"),
    "plot_bifurcation": ("cargo_opt.report.bifurcation", "plot_bifurcation"),
    "MultiplierSet": ("cargo_opt.report.orbit_figures", "MultiplierSet"),
    "plot_multipliers": ("cargo_opt.report.orbit_figures", "plot_multipliers"),
    # problem files
    "load_problem": ("cargo_opt.problems", "load_problem"),
    "solve_problem": ("cargo_opt.problems", "solve"),
    "read_result": ("cargo_opt.problems.registry", "read_result"),
}

__all__ = ["API", "__version__", *API]


def __getattr__(name: str):
    try:
        module, attribute = API[name]
    except KeyError:
        raise AttributeError(f"module 'cargo_opt' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(API))
