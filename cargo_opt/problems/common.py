"""Keys shared by every problem kind, and specs several kinds use.

Every problem file may carry ``description``, ``model`` (the robot: its
name, parameter overrides and options, checked by the robot's plugin),
``outputs`` and ``quick`` besides ``kind``; :data:`COMMON_KEYS` defines
them. :func:`number_range` (a ``{start, stop, step}`` range of numbers) and
:data:`EXECUTION` (where the points of a sweep run) are here because every
sweep reads them the same way.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

from pathlib import Path

from cargo_opt.analysis.executor import EXECUTORS, Executor, address_problem
from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.limits import MAX_WORKERS
from cargo_opt.robots.registry import DEFAULT_ROBOT, UnknownRobot, plugin
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, Record, Spec, Text, _number_hint, shape
from cargo_opt.problems.source import format_path
from cargo_opt.settings import finite_float

#: Most payloads a range may expand to (guards against a mistyped step).
MAX_RANGE_LENGTH = 10_000

#: Figure formats the report writers accept (matplotlib backends without a display).
FIGURE_FORMATS = ("png", "svg", "pdf")


def _expand_range(values: dict[str, float], at: Cursor) -> list[float]:
    """``{start, stop, step}`` -> [start, start + step, ..., ≤ stop] (stop included when on the grid)."""
    start, stop, step = values["start"], values["stop"], values["step"]
    if stop < start:
        raise at.child("stop").error(f"expected stop ≥ start = {start:g}, got {stop:g}")
    spans = (stop - start) / step  # inf when the step is tiny against the span
    if spans + 1e-9 >= MAX_RANGE_LENGTH:
        entries = f"{math.floor(spans + 1e-9) + 1}" if spans < 1e15 else "more than 1e15"
        raise at.child("step").error(f"the range has {entries} entries; at most {MAX_RANGE_LENGTH} are accepted")
    count = math.floor(spans + 1e-9) + 1
    return [round(start + i * step, 12) for i in range(count)]


def number_range(item: Number) -> Record:
    """A ``{start, stop, step}`` section expanding to a list of ``item`` values."""
    return Record({
        "start": Key(item, "first value"),
        "stop": Key(item, "last value (included when it lies on the grid)"),
        "step": Key(Number(low=0.0, low_open=True, unit=item.unit), "spacing"),
    }, convert=_expand_range)


class ParameterOverrides(Spec):
    """A mapping of a robot's parameter names to values, validated by the robot's plugin.

    Normalises to the overrides only (numbers as floats, points as lists), so
    the problem stays a record of what the user changed.
    """

    expected = "a mapping of the robot's parameter names to values (`cargo-opt info` lists Cargo's)"

    def __init__(self, robot: str = DEFAULT_ROBOT):
        self.robot = robot

    def check(self, value: Any, at: Cursor) -> dict[str, Any]:
        if value is not None and not isinstance(value, dict):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        robot = plugin(self.robot)
        names = robot.parameter_names()
        for name in value or {}:
            if not robot.accepts(name):
                close = difflib.get_close_matches(str(name), names, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise at.child(name).error(f"unknown parameter of {self.robot}; {hint}known: {', '.join(names)}")
            entries = value[name] if isinstance(value[name], list) else [value[name]]
            if any(isinstance(v, int) and not isinstance(v, bool) and finite_float(v) is None for v in entries):
                raise at.child(name).error("expected a number, got an integer beyond the floating-point range "
                                           "(about 1.8e308)")
        where = format_path(at.path)
        try:
            return robot.validate(value, where)
        except ValueError as err:  # a ParameterError: err.key is "<where>.<name>", reported at that key's line
            key = getattr(err, "key", "")
            name = key[len(where) + 1:] if where and key.startswith(where + ".") else key
            hint = _number_hint(value.get(name)) if isinstance(value, dict) and name else ""
            raise (at.child(name) if name else at).error(getattr(err, "detail", str(err)) + hint) from None

    def json_schema(self) -> dict[str, Any]:
        """Every parameter of the robot with its unit, accepted range, meaning, source and default."""
        return plugin(self.robot).json_schema()


class _ModelOptions(Spec):
    """A robot's build options, checked by its plugin (documentation of ``model.options``)."""

    expected = "a mapping of the robot's options"


class ModelSection(Spec):
    """``model:``: the robot by ``name`` (default cargo; a built-in name, an installed entry point, or a ``.py``
    file relative to the problem file), its parameter overrides (checked by the robot's plugin) and options."""

    section = True
    expected = "a mapping with `name` (the robot), `parameters` (overrides) and `options`"
    KEYS = ("name", "parameters", "options")

    def check(self, value: Any, at: Cursor) -> dict[str, Any]:
        value = {} if value is None else value
        if not isinstance(value, dict):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        for key in value:
            if key not in self.KEYS:
                raise at.child(key).error(f"unknown key; expected one of {', '.join(self.KEYS)}")
        name = Text().check(value.get("name", DEFAULT_ROBOT), at.child("name"))
        if name.endswith(".py") and not Path(name).is_absolute():
            name = str((Path(at.document.file).resolve().parent / name).resolve())
        try:
            plugin(name)
        except UnknownRobot as err:
            raise at.child("name").error(str(err)) from None
        options = value.get("options") or {}
        if not isinstance(options, dict):
            raise at.child("options").error(f"expected a mapping of the robot's options, got {shape(options)}")
        return {"name": name, "parameters": ParameterOverrides(name).check(value.get("parameters"),
                                                                           at.child("parameters")),
                "options": options}

    @property
    def outline(self) -> Record:
        from cargo_opt.robots.registry import BUILT_IN

        return Record({
            "name": Key(Text(), "the robot: " + ", ".join(BUILT_IN) + ", an installed entry point of the group "
                        "cargo_opt.models, or a .py file (relative to the problem file) defining `plugin`",
                        default=DEFAULT_ROBOT),
            "parameters": Key(ParameterOverrides(), "overrides of the robot's parameters by name, in SI units "
                              "(`cargo-opt info` lists Cargo's; the walker has `slope` [rad])", default=None),
            "options": Key(_ModelOptions(), "the robot's build options (Cargo: `actuation: {profile: sine | "
                           "fourier, harmonics: K}`)", default=None)})

    def json_schema(self) -> dict[str, Any]:
        from cargo_opt.robots.registry import BUILT_IN

        def named(robot: str) -> dict[str, Any]:  # the default robot also when no name is given
            name = {"properties": {"name": {"const": robot}}, "required": ["name"]}
            return {"anyOf": [name, {"not": {"required": ["name"]}}]} if robot == DEFAULT_ROBOT else name

        return {"type": ["object", "null"], "additionalProperties": False,
                "properties": {"name": {"type": "string", "description": "the robot: " + ", ".join(BUILT_IN)
                                        + ", an entry point of cargo_opt.models, or a .py file",
                                        "default": DEFAULT_ROBOT},
                               "parameters": {"type": ["object", "null"]},
                               "options": {"type": ["object", "null"]}},
                "allOf": [{"if": named(robot),
                           "then": {"properties": {"parameters": ParameterOverrides(robot).json_schema()}}}
                          for robot in BUILT_IN]}


MODEL = ModelSection()

OUTPUTS = Record({
    "directory": Key(Text(), "output folder, relative to the working directory (default results/<file stem>)",
                     default=None),
    "formats": Key(ListOf(Text(FIGURE_FORMATS)), "figure formats to write", default=["png", "svg"]),
})

class QuickOverrides(Spec):
    """The ``quick`` section: keys of the same file with reduced values (checked in the merged file).

    :func:`~cargo_opt.problems.loader.load_problem` merges it over the file
    (sections key by key, anything else replaced) when asked for the quick
    form, and validates that form whenever it validates the file.
    """

    expected = "a mapping of this file's keys to the values of its quick form"

    def check(self, value: Any, at: Cursor) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        for name in ("kind", "quick"):
            if name in value:
                raise at.child(name).error("the quick form cannot change this key")
        return value

    def json_schema(self) -> dict[str, Any]:
        return {"type": "object", "propertyNames": {"not": {"enum": ["kind", "quick"]}}}


COMMON_KEYS = {
    "description": Key(Text(), "what the problem is for (shown by `cargo-opt list`)", default=None),
    "model": Key(MODEL, "the robot model: its name (default cargo), parameter overrides and options",
                 default=None),
    "outputs": Key(OUTPUTS, "where and how results are written", default=None),
    "quick": Key(QuickOverrides(), "reduced settings that `cargo-opt solve --quick` (and the tests) apply, "
                 "e.g. `quick: {protocol: {cycles: 8, analysed: 4}}`", default=None),
}

def _execution(values: dict[str, Any], at: Cursor) -> dict[str, Any]:
    if values["address"] is not None and values["executor"] != "dask":
        raise at.child("address").error("an address is only used by `executor: dask`")
    if values["address"] is not None and address_problem(values["address"]):
        raise at.child("address").error(address_problem(values["address"]))
    return values


EXECUTION = Record({
    "executor": Key(Text(EXECUTORS), "where the points run: local processes, or a dask cluster", default="local"),
    "workers": Key(Number(low=1, high=MAX_WORKERS, integer=True),
                   "worker processes (default: all cores; for dask without an "
                   "address, the size of the LocalCluster started for the run)", default=None),
    "address": Key(Text(), "dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: start a LocalCluster)",
                   default=None),
}, convert=_execution)


def executor_of(execution: dict[str, Any]) -> Executor:
    """The sweep executor of a validated ``execution`` section."""
    return Executor(kind=execution["executor"], workers=execution["workers"], address=execution["address"])


def refuse_earlier_log(log, resume: bool, entries: str) -> None:
    """Raise a ProblemError when a sweep's ``log`` from an earlier solve exists and ``--resume`` was not given.

    ``entries`` names what the log holds (``"runs"``, ``"payloads"``), for the message.
    """
    if log.exists() and not resume:
        raise ProblemError(f"{log} holds the {entries} of an earlier solve: pass --resume to continue it (finished "
                           f"{entries} are kept), or remove it or choose another --out to start afresh")
