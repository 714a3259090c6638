"""Loading a problem file: YAML with line marks -> schema of its kind -> :class:`Problem`.

Also loads plain parameter files (a mapping of Cargo parameter overrides,
as ``cargo-opt info --parameters`` takes) with the same error reporting,
and runs a problem into its output folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from cargo_opt.models.cargo.parameters import CargoParameters
from cargo_opt.problems.common import ParameterOverrides
from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.registry import ProblemKind, Solved, get_kind, kind_names
from cargo_opt.problems.schema import Cursor, Text, shape
from cargo_opt.problems.source import read_document


@dataclass(frozen=True)
class Problem:
    """A validated problem file: its normalised data (defaults filled, ranges expanded) and its text."""

    file: Path
    text: str
    kind: ProblemKind
    data: dict[str, Any]

    @property
    def name(self) -> str:
        """The file's stem, which names the default output folder."""
        return self.file.stem

    @property
    def description(self) -> str:
        return self.data["description"] or ""

    @cached_property
    def parameters(self) -> CargoParameters:
        """Cargo parameters: Table I defaults with ``model.parameters`` applied."""
        return CargoParameters.from_mapping(self.data["model"]["parameters"])


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file; any mistake raises one :class:`ProblemError`."""
    document = read_document(path)
    root = Cursor(document)
    if not isinstance(document.data, dict):
        got = "an empty file" if document.data is None else shape(document.data)
        raise root.error(f"expected a mapping of keys, starting with `kind: <{'|'.join(kind_names())}>`, got {got}")
    if "kind" not in document.data:
        raise root.child("kind").error(f"required key missing: the problem kind, one of: {', '.join(kind_names())}")
    kind = get_kind(Text(kind_names()).check(document.data["kind"], root.child("kind")))
    data = kind.schema().check(document.data, root)
    return Problem(file=Path(path), text=document.text, kind=kind, data=data)


def load_parameters(path: str | Path) -> CargoParameters:
    """Read a YAML mapping of Cargo parameter overrides (an empty file means the defaults)."""
    document = read_document(path)
    return CargoParameters.from_mapping(ParameterOverrides().check(document.data, Cursor(document)))


def output_directory(problem: Problem, override: str | Path | None = None) -> Path:
    """Where results go: ``override`` (``--out``), else ``outputs.directory``, else results/<stem>/."""
    chosen = override or problem.data["outputs"]["directory"]
    return Path(chosen) if chosen else Path("results") / problem.name


def solve(problem: Problem, out: str | Path | None = None) -> tuple[Path, Solved]:
    """Solve ``problem`` into its output folder (created if needed); returns the folder and the result."""
    directory = output_directory(problem, out)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ProblemError(f"cannot create the output folder {directory}: {err.strerror or err}") from None
    return directory, problem.kind.solve(problem, directory)
