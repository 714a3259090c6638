"""YAML problem files: schema, validation with file/line/key messages, and a runner per kind.

Public API: :func:`load_problem` (a validated :class:`Problem`),
:func:`solve` (run it into its output folder), :func:`load_parameters`,
:class:`ProblemError`, and the registry (:class:`ProblemKind`,
:func:`register`, :func:`kinds`) through which each kind plugs in. The
built-in kinds are imported here so that they are registered.
"""

from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.loader import Problem, load_parameters, load_problem, output_directory, solve
from cargo_opt.problems.registry import ProblemKind, Solved, get_kind, kinds, register
from cargo_opt.problems import natural_frequency, running_map, simulation  # noqa: F401  (register the kinds)
from cargo_opt.problems import floquet, orbit  # noqa: F401  (register the kinds)
from cargo_opt.problems import min_tcot  # noqa: F401  (register min_tcot and payload_sweep)
from cargo_opt.problems import continuation  # noqa: F401  (register the kind)
from cargo_opt.problems import design_study  # noqa: F401  (register the kind)

__all__ = ["Problem", "ProblemError", "ProblemKind", "Solved", "get_kind", "kinds", "load_parameters",
           "load_problem", "output_directory", "register", "solve"]
