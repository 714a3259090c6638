"""The registry of problem kinds: how a new kind (simulation, orbit, ...) plugs in.

A kind is one :class:`ProblemKind` entry holding all of it: its name (the
value of ``kind:`` in a problem file), a one-line summary, the keys it adds
to :data:`~cargo_opt.problems.common.COMMON_KEYS`, its ``solve`` function
(which computes and writes the kind's tables and figures), the type of its
result record (:class:`~cargo_opt.report.records.ResultRecord`, what
result.json holds) and its ``page`` (the record -> the page's content, for
report.md and report.html). The keys are the kind's own module's; solve,
record and page are named "module:attribute" and imported when they are
first used (:meth:`ProblemKind.part`), so that reading, validating or
building a problem imports the kinds' key specs and nothing that solves or
draws. A module defining a built-in kind holds its entry at module level::

    KIND = ProblemKind(
        name="natural_frequency",
        summary="natural frequency against payload (Fig. 8)",
        keys={"payloads": Key(PAYLOADS, "payload masses to analyse")},
        solve="cargo_opt.models.cargo.kinds.natural_frequency_solve:solve",  # (Problem, folder) -> Solved
        record="cargo_opt.models.cargo.paper.natural_frequency:NaturalFrequencyRecord",
        page="cargo_opt.models.cargo.kinds.pages.runs:natural_frequency_page",  # (record) -> Content
    )

and is named, with its kind's name, in :data:`GENERIC_KINDS` (a kind every
robot has) or in a robot plugin's ``KINDS`` (a kind of that robot): the
registry knows every kind's name without importing anything, and imports a
kind's module the first time that kind is asked for. A kind defined
elsewhere (a script, a test) calls :func:`register`. A kind that logs its
finished work as it goes (a sweep) sets ``resumable=True``; its ``solve``
then takes ``(problem, folder, resume=...)``, and ``resume=True``
(``cargo-opt solve --resume``) continues an interrupted run.

``solve`` returns a :class:`Solved` with the kind's record and pass/fail
checks (the same :class:`~cargo_opt.report.markdown.Check` s its
``report.md`` lists); :func:`~cargo_opt.problems.loader.solve` writes them
to result.json in the common envelope and builds the pages from it;
``cargo-opt solve`` exits with ``ExitCode.SOLVE_FAILED`` when one failed,
after every file is written.

``check(data, at)`` (optional) is the kind's check of its validated data
that the schema cannot express and that needs no computation (e.g. a
continuation's targets against its starting value); it raises
``at.child(key).error(...)``. The loader runs it on the file and on its quick
form, so ``cargo-opt validate`` refuses what ``solve`` would refuse before
computing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import importlib
from typing import TYPE_CHECKING, Any
from collections.abc import Callable, Mapping

from cargo_opt.problems.common import COMMON_KEYS
from cargo_opt.problems.schema import Cursor, Key, Record, Text

if TYPE_CHECKING:
    from cargo_opt.report.markdown import Check


@dataclass(frozen=True)
class Solved:
    """What solving a problem produced: a short summary to print, the files written, the checks and the record.

    ``checks`` are the solve's own pass/fail statements about its result (none: nothing to check).
    ``failure`` is empty on success; otherwise it says why the computation
    failed for valid input (e.g. a periodic orbit the solver did not find,
    with its status): the files then hold what there is, and the command
    line exits with code 3, as for a failed check.
    """

    summary: str
    files: tuple[Path, ...]
    checks: tuple[Check, ...] = ()
    failure: str = ""
    #: The kind's :class:`~cargo_opt.report.records.ResultRecord`, which the solve writes to result.json in the
    #: envelope (kind, schema version, record, checks, provenance) before the reports are built from it.
    record: Any = None
    #: Wall-clock seconds per stage of the kind's work, for the provenance.
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def failed_checks(self) -> tuple[Check, ...]:
        return tuple(check for check in self.checks if not check.passed)


@dataclass(frozen=True)
class ProblemKind:
    """One kind of problem, whole: its schema (keys beyond the common ones), its solver, the type of its result
    record (what result.json holds) and its page (report.md and report.html, built from that record).

    ``solve``, ``record`` and ``page`` are the objects themselves or "module:attribute" names of them, imported
    on first use (:meth:`part`).
    """

    name: str
    summary: str
    keys: Mapping[str, Key]
    solve: Callable[..., Solved] | str  # (problem, output folder[, resume]) -> Solved
    record: type | str | None = None  # a ResultRecord subclass
    page: Callable[[Any], Any] | str | None = None  # (record) -> cargo_opt.report.page.model.Content
    resumable: bool = False
    check: Callable[[dict[str, Any], Cursor], None] | None = None

    def schema(self) -> Record:
        """The full record a problem file of this kind must satisfy."""
        kind = Key(Text(kind_names()), "the problem kind")
        return Record({"kind": kind, **COMMON_KEYS, **self.keys})

    def part(self, name: str) -> Any:
        """The kind's ``solve``, ``record`` or ``page`` itself (None when it has none), imported if named."""
        target = getattr(self, name)
        if not isinstance(target, str):
            return target
        module, _, attribute = target.partition(":")
        return getattr(importlib.import_module(module), attribute)


#: The kinds every robot has, by name, with the module holding each one's entry, in the order ``cargo-opt kinds``
#: lists them; the built-in robots' own kinds follow (their plugins' ``KINDS``, :mod:`cargo_opt.robots.registry`).
GENERIC_KINDS = {"orbit": "cargo_opt.problems.orbit", "floquet": "cargo_opt.problems.floquet",
                 "continuation": "cargo_opt.problems.continuation"}


def built_in_kinds() -> dict[str, str]:
    """Every built-in kind's name and the module of its entry: the generic ones, then each built-in robot's."""
    from cargo_opt.robots.registry import BUILT_IN, plugin

    return {**GENERIC_KINDS, **{name: module for robot in BUILT_IN for name, module in plugin(robot).KINDS.items()}}


#: The kinds registered with :func:`register` (defined outside the package's modules), in registration order.
_KINDS: dict[str, ProblemKind] = {}
#: The built-in kinds whose modules were imported, by name.
_LOADED: dict[str, ProblemKind] = {}


def _built_in(name: str) -> ProblemKind:
    """The built-in kind ``name``, its module imported on the first call: the module-level entry of that name."""
    if name not in _LOADED:
        module = importlib.import_module(built_in_kinds()[name])
        _LOADED[name] = _own_keys(next(value for value in vars(module).values()
                                       if isinstance(value, ProblemKind) and value.name == name))
    return _LOADED[name]


def _own_keys(kind: ProblemKind) -> ProblemKind:
    """``kind``, unless its keys redefine a common one (ValueError)."""
    clash = set(kind.keys) & (set(COMMON_KEYS) | {"kind"})
    if clash:
        raise ValueError(f"problem kind {kind.name!r} redefines common keys {sorted(clash)}")
    return kind


def register(kind: ProblemKind) -> ProblemKind:
    """Make ``kind`` known by its name; returns it (so a module can keep a handle)."""
    if kind.name in kind_names():
        raise ValueError(f"problem kind {kind.name!r} is already registered")
    _KINDS[kind.name] = _own_keys(kind)
    return kind


def kinds() -> tuple[ProblemKind, ...]:
    """Every kind, the built-in ones first (each one's module imported), then the registered ones."""
    return tuple(get_kind(name) for name in kind_names())


def kind_names() -> tuple[str, ...]:
    """The accepted values of ``kind:`` (no kind's module is imported)."""
    built_in = built_in_kinds()
    return tuple(built_in) + tuple(name for name in _KINDS if name not in built_in)


def get_kind(name: str) -> ProblemKind:
    """The kind registered as ``name`` (KeyError if none)."""
    return _KINDS[name] if name in _KINDS else _built_in(name)


def read_result(source: str | Path | Mapping[str, Any]):
    """The typed record of a result.json (its path, or the parsed envelope ``{kind, schema_version, record, checks,
    provenance}``): the record type of its kind's entry, read back by
    :meth:`~cargo_opt.report.records.ResultRecord.from_json` (a RecordError for another schema version or a
    record of another shape; KeyError for a kind this installation does not know)."""
    import json

    data = json.loads(Path(source).read_text(encoding="utf-8")) if isinstance(source, (str, Path)) else source
    return get_kind(data["kind"]).part("record").from_json(data)
