"""YAML problem files: schema, validation with file/line/key messages, and a runner per kind.

Public API: :func:`load_problem` (a validated :class:`Problem`),
:func:`solve` (run it into its output folder), :func:`load_parameters`,
:class:`ProblemError`, and the registry (:class:`ProblemKind`,
:func:`register`, :func:`kinds`) through which each kind plugs in.

The names are imported on first use (PEP 562 ``__getattr__``), so that
importing :class:`ProblemError` costs nothing: the command line's start-up
depends on it. The built-in kinds are named in the registry
(:data:`~cargo_opt.problems.registry.GENERIC_KINDS` and the robot plugins'
``KINDS``) and each kind's module is imported the first time it is asked for.
"""

import importlib

from cargo_opt.problems.errors import ProblemError as ProblemError  # re-exported

#: Where each public name is defined (a module of this package).
_PUBLIC = {"Problem": "loader", "load_parameters": "loader", "load_problem": "loader",
           "output_directory": "loader", "solve": "loader", "ProblemKind": "registry", "Solved": "registry",
           "get_kind": "registry", "kinds": "registry", "register": "registry"}

__all__ = sorted([*_PUBLIC, "ProblemError"])


def __getattr__(name: str):
    if name not in _PUBLIC:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_PUBLIC[name]}"), name)
