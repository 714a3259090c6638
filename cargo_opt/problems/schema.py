"""A small schema language for problem files: what each key must be, and its docs.

A schema is built from *specs*, each of which checks one value and returns
it normalised (defaults filled in, ranges expanded), or raises a
:class:`~cargo_opt.problems.errors.ProblemError` at the value's line:

- :class:`Number` — a real number, optionally an integer, in an interval, with a unit;
- :class:`Text` — a string, optionally one of a fixed set of choices;
- :class:`ListOf` — a list of values of one spec;
- :class:`Record` — a mapping with named :class:`Key` s (each with its spec, a
  doc string and a default, or required); unknown keys are rejected;
- :class:`OneOf` — alternatives told apart by their YAML shape (e.g. a list
  of payloads, or a ``{start, stop, step}`` range).

A problem kind (see :mod:`cargo_opt.problems.registry`) is a set of keys
built from these; :func:`describe` turns a record into the documentation
printed by ``cargo-opt kinds``, and every spec's :meth:`Spec.json_schema`
gives the JSON Schema (draft-07) of the values it accepts, for editors
(:mod:`cargo_opt.problems.json_schema` assembles the file). A spec's JSON
Schema accepts every value its :meth:`Spec.check` accepts; it may accept a
few more, where a check involves several keys (stop ≥ start) or is not
expressible (finite numbers only). Specs are immutable and hold no state, so
one spec object can serve every kind that needs it.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any
from collections.abc import Callable, Mapping

from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.source import Document, KeyPath, short_repr
from cargo_opt.settings import Bounds, OutOfBounds, Setting
from cargo_opt.settings import defaults as settings_defaults


@dataclass(frozen=True)
class Cursor:
    """Where in a document a value sits: the document and the key path to it."""

    document: Document
    path: KeyPath = ()

    def child(self, key: str | int) -> Cursor:
        return Cursor(self.document, self.path + (key,))

    def error(self, message: str) -> ProblemError:
        """A :class:`ProblemError` at this value's line and key path."""
        return self.document.error(self.path, message)


def shape(value: Any) -> str:
    """The YAML name of a value's type, for messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return short_repr(value)


class Spec:
    """What one value must be. Subclasses set :attr:`expected` and implement :meth:`check`."""

    expected: str = "a value"
    #: A mapping of settings: absent, it is checked as an empty one (its own defaults apply), as a Record is.
    section: bool = False
    #: A custom section's keys as a Record, for the documentation only (``kinds``, docs/problems.md).
    outline: Record | None = None

    def check(self, value: Any, at: Cursor) -> Any:
        """``value`` normalised, or a :class:`ProblemError` raised at ``at``."""
        raise NotImplementedError

    def matches(self, value: Any) -> bool:
        """Whether ``value`` has this spec's YAML shape (used by :class:`OneOf`)."""
        return True

    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of the accepted values. This default (for a custom spec that defines none)
        accepts any value and only states the expectation, so it never flags a valid file."""
        return {"description": self.expected}


class Number(Bounds, Spec):
    """A finite real number in an interval (:class:`~cargo_opt.settings.Bounds`: the one definition of the bounds
    and their message); ``unit`` is shown in messages and docs."""

    def matches(self, value: Any) -> bool:
        return not isinstance(value, (dict, list))

    def check(self, value: Any, at: Cursor) -> float | int:
        try:
            return self.read(value)
        except OutOfBounds as err:
            got = err.got if err.number else shape(value) + _number_hint(value)
            raise at.error(f"expected {self.expected}, got {got}") from None

    def json_schema(self) -> dict[str, Any]:
        schema: dict[str, Any] = {"type": "integer" if self.integer else "number", "description": self.expected}
        if self.low is not None:
            schema["exclusiveMinimum" if self.low_open else "minimum"] = self.low
        if self.high is not None:
            schema["exclusiveMaximum" if self.high_open else "maximum"] = self.high
        return schema


def _number_hint(value: Any) -> str:
    """Why a number-looking text was not read as a number (YAML 1.1 needs '1.0e+3', not '1e3')."""
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return ""
        if math.isfinite(number):
            return f" (YAML reads {value} as text; write {number!r} or {number:.1e})"
    return ""


@dataclass(frozen=True)
class Text(Spec):
    """A non-empty string, optionally one of ``choices``."""

    choices: tuple[str, ...] = ()

    @property
    def expected(self) -> str:
        return f"one of: {', '.join(self.choices)}" if self.choices else "a text"

    def matches(self, value: Any) -> bool:
        return not isinstance(value, (dict, list))

    def check(self, value: Any, at: Cursor) -> str:
        if not isinstance(value, str) or not value.strip():
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError as err:  # "\ud800" in YAML: a lone surrogate, no file or terminal can show it
            raise at.error(f"expected text that can be written as UTF-8, got the lone surrogate "
                           f"U+{ord(value[err.start]):04X} at character {err.start + 1}") from None
        if self.choices and value not in self.choices:
            close = difflib.get_close_matches(value, self.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise at.error(f"expected {self.expected}, got {value!r}{hint}")
        return value

    def json_schema(self) -> dict[str, Any]:
        if self.choices:
            return {"enum": list(self.choices)}
        return {"type": "string", "pattern": r"\S"}  # not empty, not only blanks


@dataclass(frozen=True)
class ListOf(Spec):
    """A list of at least ``min_length`` values of spec ``item``."""

    item: Spec
    min_length: int = 1

    @property
    def expected(self) -> str:
        return f"a list, each entry {self.item.expected}"

    def matches(self, value: Any) -> bool:
        return isinstance(value, list)

    def check(self, value: Any, at: Cursor) -> list:
        if not isinstance(value, list):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        if len(value) < self.min_length:
            entries = "entry" if self.min_length == 1 else "entries"
            raise at.error(f"expected {self.expected}, with at least {self.min_length} {entries}; got {len(value)}")
        return [self.item.check(v, at.child(i)) for i, v in enumerate(value)]

    def json_schema(self) -> dict[str, Any]:
        return {"type": "array", "items": self.item.json_schema(), "minItems": self.min_length}


#: Marks a :class:`Key` without default: the key must be given.
REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key of a :class:`Record`: its spec, what it means, and its default.

    ``default=REQUIRED`` makes the key mandatory; ``default=None`` makes it
    optional with no value (the runner decides, e.g. a default output folder).
    An optional key whose spec is a :class:`Record` (a section) needs no
    default: when absent it is read as an empty section, so the defaults of
    its own keys apply.
    """

    spec: Spec
    doc: str
    default: Any = REQUIRED

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def status(self) -> str:
        """``required``, ``optional section``, ``optional`` (no value) or ``default <YAML value>``."""
        if self.required:
            return "required"
        if isinstance(self.spec, Record):
            return "optional section"
        return "optional" if self.default is None else f"default {yaml_text(self.default)}"

    def json_schema(self) -> dict[str, Any]:
        """The spec's schema with this key's meaning as its description, and its default."""
        schema = self.spec.json_schema()
        what = "" if isinstance(self.spec, Record) else f"; {self.spec.expected}"
        schema["description"] = self.doc + what
        if not self.required and self.default is not None:
            schema["default"] = copy.deepcopy(self.default)
        return schema


@dataclass(frozen=True)
class Record(Spec):
    """A mapping with the given keys; unknown keys are errors, missing ones get defaults.

    ``convert(values, at)`` (optional) turns the checked mapping into the
    normalised value and may raise ``at.error`` for checks that involve
    several keys (e.g. stop ≥ start). A YAML section left empty (null)
    counts as an empty mapping.
    """

    keys: Mapping[str, Key]
    convert: Callable[[dict, Cursor], Any] | None = None
    section = True

    @property
    def expected(self) -> str:
        return f"a mapping with keys {', '.join(self.keys)}"

    def matches(self, value: Any) -> bool:
        return isinstance(value, dict)

    def check(self, value: Any, at: Cursor) -> Any:
        value = {} if value is None else value
        if not isinstance(value, dict):
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        for name in value:
            if name not in self.keys:
                close = difflib.get_close_matches(name, self.keys, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise at.child(name).error(f"unknown key; {hint}expected one of: {', '.join(self.keys)}")
        result = {}
        for name, key in self.keys.items():
            if name in value:
                result[name] = key.spec.check(value[name], at.child(name))
            elif key.required:
                raise at.child(name).error(f"required key missing: {key.doc} ({key.spec.expected})")
            elif key.spec.section:  # an absent section is an empty one: its own defaults apply
                result[name] = key.spec.check(None, at.child(name))
            else:
                result[name] = copy.deepcopy(key.default)
        return self.convert(result, at) if self.convert else result

    def json_schema(self) -> dict[str, Any]:
        required = [name for name, key in self.keys.items() if key.required]
        schema: dict[str, Any] = {"type": "object" if required else ["object", "null"],  # an empty section is null
                                  "properties": {name: key.json_schema() for name, key in self.keys.items()},
                                  "additionalProperties": False}
        if required:
            schema["required"] = required
        return schema


@dataclass(frozen=True)
class Null(Spec):
    """``null``: the word for "none" where a setting may be switched off (e.g. no stability margin)."""

    meaning: str = "none"

    @property
    def expected(self) -> str:
        return f"null ({self.meaning})"

    def matches(self, value: Any) -> bool:
        return value is None

    def check(self, value: Any, at: Cursor) -> None:
        if value is not None:
            raise at.error(f"expected {self.expected}, got {shape(value)}")
        return None

    def json_schema(self) -> dict[str, Any]:
        return {"type": "null", "description": self.expected}


@dataclass(frozen=True)
class OneOf(Spec):
    """The first alternative whose YAML shape matches the value checks it."""

    alternatives: tuple[Spec, ...]

    @property
    def expected(self) -> str:
        return "either " + "; or ".join(spec.expected for spec in self.alternatives)

    def check(self, value: Any, at: Cursor) -> Any:
        for spec in self.alternatives:
            if spec.matches(value):
                return spec.check(value, at)
        raise at.error(f"expected {self.expected}, got {shape(value)}")

    def json_schema(self) -> dict[str, Any]:
        # anyOf, not oneOf: a value two alternatives accept is still valid (check takes the first)
        return {"anyOf": [spec.json_schema() for spec in self.alternatives]}


def describe(record: Record, indent: str = "  ") -> list[str]:
    """Documentation lines of a record's keys, nested records indented beneath."""
    lines = []
    for name, key in record.keys.items():
        lines.append(f"{indent}{name} ({key.status}): {key.doc}; {key.spec.expected}")
        for nested in records_in(key.spec):
            lines.extend(describe(nested, indent + "    "))
    return lines


def records_in(spec: Spec) -> list[Record]:
    """The records a spec is made of (itself, or inside lists and alternatives)."""
    if isinstance(spec, Record):
        return [spec]
    if spec.outline is not None:
        return [spec.outline]
    if isinstance(spec, ListOf):
        return records_in(spec.item)
    if isinstance(spec, OneOf):
        return [record for alternative in spec.alternatives for record in records_in(alternative)]
    return []


def yaml_text(value: Any) -> str:
    """``value`` as it would be written in a problem file, on one line (``[png, svg]``, ``1.0e-08``)."""
    import yaml  # only where a file's text is written (docs, descriptions): building a problem does not need it

    return yaml.safe_dump(value, default_flow_style=True, width=10_000).removesuffix("\n").removesuffix("\n...")


def setting_spec(setting: Setting, high: float | None = None) -> Spec:
    """The spec of a :class:`~cargo_opt.settings.Setting` row: its choices or its bounds (``high`` a tighter upper
    bound the problem files impose), null accepted where the row is optional."""
    if setting.choices:
        spec: Spec = Text(setting.choices)
    else:
        bounds = setting.bounds if high is None else dataclasses.replace(setting.bounds, high=high)
        spec = Number(**dataclasses.asdict(bounds))
    return OneOf((Null(), spec)) if setting.optional else spec


def settings_section(table: Mapping[str, Setting], options: type, names: tuple[str, ...] | None = None, *,
                     defaults: Mapping[str, Any] | None = None, highs: Mapping[str, float] | None = None,
                     convert: Callable[[dict, Cursor], Any] | None = None) -> Record:
    """The problem-file section of the settings ``names`` (default: every row of ``table``) of the dataclass
    ``options``: each key named by its row (its ``key``, else the field's name), with the row's meaning and spec
    and the dataclass's default, or ``defaults[name]`` where the kind has its own; ``highs`` {name: bound} are
    the problem files' tighter upper bounds (:mod:`~cargo_opt.problems.limits`)."""
    own, caps, fields_ = defaults or {}, highs or {}, settings_defaults(options)
    return Record({table[name].key or name: Key(setting_spec(table[name], caps.get(name)), table[name].description,
                                                default=own.get(name, fields_[name]))
                   for name in (names or tuple(table))}, convert=convert)


def settings_values(section: Mapping[str, Any], table: Mapping[str, Setting]) -> dict[str, Any]:
    """A validated section of :func:`settings_section` as the dataclass's keyword arguments (fields by name)."""
    return {name: section[setting.key or name] for name, setting in table.items() if (setting.key or name) in section}
