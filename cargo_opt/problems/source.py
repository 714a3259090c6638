"""Where a problem's data came from, for messages: a file's :class:`Document` (the line of every key), the
:class:`CommandLine` a command built its data from (the option that set each key), key paths as text.

Reading a YAML file into a :class:`Document` is :mod:`cargo_opt.problems.yaml_reader`'s (PyYAML is
imported only there, so that a command building its problem in memory does not load it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from cargo_opt.problems.errors import ProblemError

#: A key path: mapping keys (str) and sequence indices (int), from the root.
KeyPath = tuple[str | int, ...]

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
def format_path(path: KeyPath) -> str:
    """``("model", "parameters", "c")`` -> ``model.parameters.c``; indices as ``[i]``.

    A key that is not a plain name (spaces, dots, line breaks) is quoted, ``['a b']``,
    so the path stays one unambiguous line.
    """
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        elif _NAME.fullmatch(part):
            text += f".{part}" if text else part
        else:
            text += f"[{part!r}]"
    return text


@dataclass(frozen=True)
class Document:
    """A parsed YAML file: its data, its text and the line of every key path."""

    file: str  # as the user named it, for messages
    text: str
    data: Any
    lines: dict[KeyPath, int]  # 1-based line of each key (or sequence item)

    def line(self, path: KeyPath) -> int:
        """Line of ``path``, or of its nearest ancestor that exists (for a missing key)."""
        while path not in self.lines and path:
            path = path[:-1]
        return self.lines.get(path, 1)

    def error(self, path: KeyPath, message: str) -> ProblemError:
        """A :class:`ProblemError` located at ``path`` in this file."""
        return ProblemError(message, file=self.file, line=self.line(path), key=format_path(path))

    def origin(self, path: KeyPath) -> str:
        """Where the value at ``path`` was set, for a message about another key: the key and its line."""
        return f"`{format_path(path)}:` (line {self.line(path)})"


@dataclass(frozen=True)
class CommandLine(Document):
    """The data a command built from its options, checked as a file's would be: a mistake is reported under the
    option that set the value (``options`` {key path: ``"--cycles"``}), else under its key path, without a line."""

    options: dict[KeyPath, str] = field(default_factory=dict)

    def error(self, path: KeyPath, message: str) -> ProblemError:
        """The error under the option that set ``path`` or the mapping holding it (the longest such prefix)."""
        option = next((self.options[path[:n]] for n in range(len(path), 0, -1) if path[:n] in self.options), None)
        return ProblemError(message, key=option or format_path(path))

    def origin(self, path: KeyPath) -> str:
        """The option that set the value at ``path`` (else its key)."""
        return f"`{self.options[path]}`" if path in self.options else f"`{format_path(path)}`"


def short_repr(value: Any, width: int = 60) -> str:
    """``repr(value)`` for messages, cut to ``width`` characters (a pasted essay, a 4000-digit number)."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


