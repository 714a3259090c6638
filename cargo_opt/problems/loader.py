"""Loading a problem file: YAML with line marks -> schema of its kind -> :class:`Problem`.

A file may carry a ``quick`` section: the same keys with reduced values
(fewer torque cycles, a tiny grid) so that every shipped problem also runs
in seconds, for ``cargo-opt solve --quick`` and the tests. Its *quick form*
is the file with that section merged over it (sections key by key, any
other value replaced); it is validated whenever the file is, with errors at
the lines of the quick section, and solved into ``results/<stem>_quick/``
by default so that it never mixes with the full run's results.

Besides its kind's schema, every file (and its quick form) passes the checks
that need no computation, so that ``cargo-opt validate`` refuses what
``solve`` would: the kind's own ``check`` (see
:class:`~cargo_opt.problems.registry.ProblemKind`), a payload given twice
(``payload`` and ``model.parameters.payload_mass``).

Also loads plain parameter files (a mapping of a robot's parameter
overrides, as ``--parameters`` takes) with the same error reporting,
and runs a problem into its output folder, which it holds for the time of
the solve (:mod:`cargo_opt.problems.folder_lock`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from cargo_opt.problems.common import ParameterOverrides
from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.folder_lock import locked
from cargo_opt.problems.registry import ProblemKind, Solved, get_kind, kind_names, kinds
from cargo_opt.problems.schema import Cursor, Text, shape
from cargo_opt.problems.source import CommandLine, Document, KeyPath


@dataclass(frozen=True)
class Problem:
    """A validated problem file: its normalised data (defaults filled, ranges expanded) and its text."""

    file: Path
    text: str
    kind: ProblemKind
    data: dict[str, Any]
    quick: bool = False  # the quick form (the ``quick`` section applied)

    @property
    def name(self) -> str:
        """The file's stem, which names the default output folder."""
        return self.file.stem

    def with_data(self, **entries: Any) -> Problem:
        """A copy with some top-level entries of the validated data replaced (e.g. command-line overrides)."""
        return dataclasses.replace(self, data={**self.data, **entries})

    @property
    def description(self) -> str:
        return self.data["description"] or ""

    @cached_property
    def robot(self):
        """The problem's robot (:class:`~cargo_opt.robots.interface.RobotModel`): ``model``'s name, parameter
        overrides and options."""
        from cargo_opt.robots.registry import robot_model

        model = self.data["model"]
        return robot_model(model["name"], model["parameters"], model["options"])


def load_problem(path: str | Path, quick: bool = False) -> Problem:
    """Read and validate a problem file (and its quick form); any mistake raises one :class:`ProblemError`.

    ``quick``: return the quick form (a :class:`ProblemError` if the file has no ``quick`` section).
    """
    from cargo_opt.problems.yaml_reader import read_document  # PyYAML only where a file is read

    document = read_document(path)
    root = Cursor(document)
    if not isinstance(document.data, dict):
        got = "an empty file" if document.data is None else shape(document.data)
        raise root.error(f"expected a mapping of keys, starting with `kind: <{'|'.join(kind_names())}>`, got {got}")
    if "kind" not in document.data:
        raise root.child("kind").error(f"required key missing: the problem kind, one of: {', '.join(kind_names())}")
    kind = get_kind(Text(kind_names()).check(document.data["kind"], root.child("kind")))
    data = _validated(kind, document.data, root)
    quick_data = _quick_form(document, kind) if data["quick"] is not None else None
    if quick and quick_data is None:
        raise root.child("quick").error("the file has no quick section, so it has no quick form (--quick)")
    return Problem(file=Path(path), text=document.text, kind=kind, data=quick_data if quick else data, quick=quick)


def command_problem(command: str, kind: str, data: dict[str, Any], options: dict[KeyPath, str]) -> Problem:
    """The in-memory problem of ``kind`` that ``command`` builds from its options, validated by the same code as a
    file of that kind (its schema, defaults and checks); a mistake is one :class:`ProblemError` naming the option
    that set the value (``options`` {key path: ``"--cycles"``})."""
    document = CommandLine(file=command, text="", data={"kind": kind, **data}, lines={}, options=options)
    problem_kind = get_kind(kind)
    return Problem(file=Path(command), text="", kind=problem_kind,
                   data=_validated(problem_kind, document.data, Cursor(document)))


def _validated(kind: ProblemKind, data: Any, root: Cursor) -> dict[str, Any]:
    """``data`` checked against the kind's schema and every check that needs no computation."""
    checked = kind.schema().check(data, root)
    payload = next((key for key in ("payload", "payloads") if key in kind.keys), None)
    if payload and "payload_mass" in checked["model"]["parameters"]:
        raise root.child("model").child("parameters").child("payload_mass").error(
            f"the payload is set by {root.document.origin((payload,))} in a {kind.name} problem; "
            "remove payload_mass from the model's parameters")
    payloads = checked.get("payloads") if "payloads" in kind.keys else None
    if isinstance(payloads, list) and len(set(payloads)) != len(payloads):
        repeated = next(m for m in payloads if payloads.count(m) > 1)
        raise root.child("payloads").error(f"{repeated:g} kg is given twice; expected distinct payloads")
    if kind.check is not None:
        kind.check(checked, root)
    return checked


def _merged(base: Any, overrides: Any) -> Any:
    """``overrides`` over ``base``: mappings merged key by key, anything else replaced."""
    if isinstance(base, dict) and isinstance(overrides, dict):
        return {**base, **{key: _merged(base.get(key), value) for key, value in overrides.items()}}
    return overrides


def _quick_form(document: Document, kind: ProblemKind) -> dict[str, Any]:
    """The validated quick form; its keys report the lines they were written on in the quick section."""
    quick = document.data["quick"]
    data = _merged({k: v for k, v in document.data.items() if k != "quick"}, quick)
    lines = dict(document.lines)
    lines.update({path[1:]: line for path, line in document.lines.items() if path[:1] == ("quick",) and path[1:]})
    merged = Document(file=document.file, text=document.text, data=data, lines=lines)
    try:
        return _validated(kind, data, Cursor(merged))
    except ProblemError as err:
        raise ProblemError(f"{err.detail} (in the quick form)", file=err.file, line=err.line, key=err.key) from None


def load_parameters(path: str | Path, robot: str | None = None) -> dict[str, Any]:
    """Read a YAML mapping of a robot's parameter overrides (default Cargo's; an empty file means none),
    checked by its plugin."""
    from cargo_opt.problems.yaml_reader import read_document

    document = read_document(path)
    return (ParameterOverrides(robot) if robot else ParameterOverrides()).check(document.data, Cursor(document))


def output_directory(problem: Problem, override: str | Path | None = None) -> Path:
    """Where results go: ``override`` (``--out``), else ``outputs.directory``, else results/<stem>/
    (results/<stem>_quick/ for the quick form)."""
    chosen = override or problem.data["outputs"]["directory"]
    return Path(chosen) if chosen else Path("results") / (problem.name + ("_quick" if problem.quick else ""))


def solve(problem: Problem, out: str | Path | None = None, resume: bool = False) -> tuple[Path, Solved]:
    """Solve ``problem`` into its output folder (created if needed); returns the folder and the result.

    ``resume`` continues the logged work of an earlier, unfinished solve; only
    kinds that keep such a log (``ProblemKind.resumable``) accept it.
    """
    if resume and not problem.kind.resumable:
        resumable = ", ".join(k.name for k in kinds() if k.resumable)
        raise ProblemError(f"--resume applies to the kinds that log their progress ({resumable}), "
                           f"not to {problem.kind.name}")
    directory = output_directory(problem, out)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ProblemError(f"cannot create the output folder {directory}: {err.strerror or err}") from None
    with locked(directory):
        resuming = {"resume": resume} if problem.kind.resumable else {}
        solved = problem.kind.part("solve")(problem, directory, **resuming)
        if solved.record is not None:
            solved = _with_result(problem, directory, solved)
        return directory, _with_reports(directory, solved)


def _with_result(problem: Problem, directory: Path, solved: Solved) -> Solved:
    """``solved`` with its record written to result.json in the common envelope (kind, schema version, record,
    checks, provenance)."""
    from cargo_opt.problems.provenance import provenance
    from cargo_opt.report.page.folder import RESULT
    from cargo_opt.report.records import Envelope

    envelope = Envelope(problem.kind.name, solved.record, solved.checks, provenance(problem, dict(solved.timings)))
    return dataclasses.replace(solved, files=(*solved.files, envelope.write(directory / RESULT)))


def _with_reports(directory: Path, solved: Solved) -> Solved:
    """``solved`` with the folder's report.md and report.html written (kinds that write a result.json).

    A page over the size cap is a failed solve (report.md is still written), and so is a result.json its
    page builder cannot read.
    """
    from cargo_opt.report.page.folder import RESULT, write_reports
    from cargo_opt.report.page.html import PageTooLarge

    if not (directory / RESULT).is_file():
        return solved
    try:
        reports = write_reports(directory)
    except PageTooLarge as err:
        return dataclasses.replace(solved, files=(*solved.files, directory / "report.md"),
                                   failure=solved.failure or f"report.html not written: {err}")
    except ProblemError as err:
        return dataclasses.replace(solved, failure=solved.failure or f"no report written: {err}")
    return dataclasses.replace(solved, files=(*solved.files, *reports))
