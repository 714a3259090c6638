"""What the robot registry needs of a robot, and a ready-made plugin for a robot whose parameters are one structure.

A *plugin* is what :func:`~cargo_opt.robots.registry.plugin` returns for a
robot's name: a module or object with the members of :class:`RobotPlugin`.
It is read before any model is built (to check a problem file, write the
JSON Schema, list the command line's options), so it should import nothing
heavy at module level; :meth:`RobotPlugin.build` makes the
:class:`~cargo_opt.robots.interface.RobotModel` itself.

Most robots declare their parameters as one frozen dataclass of
:func:`~cargo_opt.robots.parameters.spec` fields (units, meanings,
sources, ranges) and are built from an instance of it; for them
:class:`FieldsPlugin` is the whole plugin (docs/models.md walks through
one). Cargo's plugin is written by hand: its hip torque adds parameters
(``amplitude``, ``frequency``, Fourier coefficients) that are not fields of
:class:`~cargo_opt.models.cargo.parameters.CargoParameters`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol
from collections.abc import Callable, Mapping

if TYPE_CHECKING:
    from cargo_opt.problems.schema import Cursor, Record
    from cargo_opt.robots.interface import ParameterSpec, RobotModel


class RobotPlugin(Protocol):
    """The registry's view of a robot (module docs).

    ``KINDS`` names the problem kinds only this robot has, each with the
    module holding its entry ({name: module}; none for most robots).
    Optional members, read with ``getattr``: ``COMMANDS`` (command-line
    commands: name, help line,
    "module:add_function"), ``ORBIT_OPTIONS`` (options of the generic
    ``orbit`` command) and ``check_start(start, parameters, at)`` (a check
    of the gait-start settings against the parameters that needs no
    computation).
    """

    KINDS: Mapping[str, str]

    def build(self, parameters: Mapping[str, Any], options: Mapping[str, Any]) -> RobotModel:
        """The robot with these parameter overrides {name: value} and model options."""

    def parameter_names(self) -> tuple[str, ...]:
        """The names a parameter override may use (for messages and suggestions)."""

    def accepts(self, name: str) -> bool:
        """Whether ``name`` is a parameter an override may set."""

    def validate(self, parameters: Mapping[str, Any] | None, where: str = "") -> dict[str, Any]:
        """The overrides checked and normalised; a ValueError with ``key`` (the dotted path under ``where``)
        and ``detail`` (what was expected) otherwise."""

    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of the overrides: every parameter with its unit, range, meaning and default."""

    def describe(self) -> list[dict[str, Any]]:
        """One row per parameter (name, default, unit, description, source, accepted): docs/problems.md."""

    def start_spec(self) -> Record:
        """The problem-file section ``start:``: the settings of the robot's gait start."""

    def vector_names(self, parameters: Mapping[str, Any]) -> tuple[str, ...]:
        """The entries of the parameter vector p of the robot built with these overrides, in order."""

    def vector_spec(self, name: str, parameters: Mapping[str, Any]) -> ParameterSpec | None:
        """The spec of p's entry ``name``, its value under these overrides (None if p has no such entry)."""


def _resolve(target: Any) -> Any:
    """``target`` itself, or the object a "module:attribute" string names (imported on first use)."""
    if not isinstance(target, str):
        return target
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class FieldsPlugin:
    """The plugin of a robot built from one validated parameter structure.

    ``parameters``: a :class:`~cargo_opt.robots.parameters.ValidatedParameters`
    dataclass, or "module:Class" (imported when first needed, so that the
    registry stays light); ``robot``: a callable (or "module:callable")
    making the robot model from an instance of it; ``vector``: the names of
    the fields that form the parameter vector p of the robot's hybrid
    system, in order (its symbolic parameters; or "module:NAMES"); ``start``: a callable
    returning the Record of the gait start's settings (none: an empty one).
    The robot takes no model options.
    """

    parameters: Any
    robot: Any
    vector: tuple[str, ...] | str
    start: Callable[[], Record] | None = None
    KINDS: Mapping[str, str] = field(default_factory=dict)

    def build(self, parameters: Mapping[str, Any], options: Mapping[str, Any]) -> RobotModel:
        if options:
            raise ValueError(f"this robot takes no model options, got {', '.join(map(str, options))}")
        return _resolve(self.robot)(_resolve(self.parameters).from_mapping(parameters))

    def parameter_names(self) -> tuple[str, ...]:
        return tuple(_resolve(self.parameters).describe_names())

    def accepts(self, name: str) -> bool:
        return name in self.parameter_names()

    def validate(self, parameters: Mapping[str, Any] | None, where: str = "") -> dict[str, Any]:
        checked = _resolve(self.parameters).from_mapping(parameters, where=where).as_dict()
        return {name: checked[name] for name in parameters or {}}

    def json_schema(self) -> dict[str, Any]:
        return _resolve(self.parameters).json_schema()

    def describe(self) -> list[dict[str, Any]]:
        return _resolve(self.parameters).describe()

    def start_spec(self) -> Record:
        from cargo_opt.problems.schema import Record

        return self.start() if self.start is not None else Record({})

    def vector_names(self, parameters: Mapping[str, Any]) -> tuple[str, ...]:
        return tuple(_resolve(self.vector))

    def vector_spec(self, name: str, parameters: Mapping[str, Any]) -> ParameterSpec | None:
        names = self.vector_names(parameters)
        if name not in names:
            return None
        values = _resolve(self.parameters).from_mapping(parameters)
        return next(s for s in values.specs(names) if s.name == name)

    def check_start(self, start: Mapping[str, Any], parameters: Mapping[str, Any], at: Cursor) -> None:
        """Nothing to check beyond the start's own Record."""
