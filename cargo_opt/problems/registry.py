"""The registry of problem kinds: how a new kind (simulation, orbit, ...) plugs in.

A kind is a :class:`ProblemKind`: its name (the value of ``kind:`` in a
problem file), a one-line summary, the keys it adds to
:data:`~cargo_opt.problems.common.COMMON_KEYS`, and its ``solve`` function.
A module defining a kind calls :func:`register` at import time, e.g.::

    KIND = register(ProblemKind(
        name="natural_frequency",
        summary="natural frequency against payload (Fig. 8)",
        keys={"payloads": Key(PAYLOADS, "payload masses to analyse")},
        solve=solve,  # (Problem, output folder) -> Solved
    ))

and :mod:`cargo_opt.problems` imports the module so that the kind is known
to the loader, ``cargo-opt validate``, ``solve`` and ``kinds``. A kind that
logs its finished work as it goes (a sweep) sets ``resumable=True``; its
``solve`` then takes ``(problem, folder, resume=...)``, and ``resume=True``
(``cargo-opt solve --resume``) continues an interrupted run.

``solve`` returns a :class:`Solved` with the kind's pass/fail checks (the
same :class:`~cargo_opt.report.markdown.Check` s its ``report.md`` lists);
``cargo-opt solve`` exits with ``ExitCode.SOLVE_FAILED`` when one failed,
after every file is written.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping

from cargo_opt.problems.common import COMMON_KEYS
from cargo_opt.problems.schema import Key, Record, Text
from cargo_opt.report.markdown import Check

if TYPE_CHECKING:
    from cargo_opt.problems.loader import Problem


@dataclass(frozen=True)
class Solved:
    """What solving a problem produced: a short summary to print, the files written, and the checks.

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

    @property
    def failed_checks(self) -> tuple[Check, ...]:
        return tuple(check for check in self.checks if not check.passed)


@dataclass(frozen=True)
class ProblemKind:
    """One kind of problem: its schema (keys beyond the common ones) and its solver."""

    name: str
    summary: str
    keys: Mapping[str, Key]
    solve: Callable[..., Solved]  # (problem, output folder[, resume]) -> Solved
    resumable: bool = False

    def schema(self) -> Record:
        """The full record a problem file of this kind must satisfy."""
        kind = Key(Text(tuple(_KINDS)), "the problem kind")
        return Record({"kind": kind, **COMMON_KEYS, **self.keys})


_KINDS: dict[str, ProblemKind] = {}


def register(kind: ProblemKind) -> ProblemKind:
    """Make ``kind`` known by its name; returns it (so a module can keep a handle)."""
    if kind.name in _KINDS:
        raise ValueError(f"problem kind {kind.name!r} is already registered")
    clash = set(kind.keys) & (set(COMMON_KEYS) | {"kind"})
    if clash:
        raise ValueError(f"problem kind {kind.name!r} redefines common keys {sorted(clash)}")
    _KINDS[kind.name] = kind
    return kind


def kinds() -> tuple[ProblemKind, ...]:
    """Every registered kind, in registration order."""
    return tuple(_KINDS.values())


def kind_names() -> tuple[str, ...]:
    """The accepted values of ``kind:``."""
    return tuple(_KINDS)


def get_kind(name: str) -> ProblemKind:
    """The kind registered as ``name`` (KeyError if none)."""
    return _KINDS[name]
