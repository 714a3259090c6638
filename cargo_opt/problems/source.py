"""Reading a YAML file into plain Python data while remembering where each key was.

PyYAML's ``compose`` gives the node tree with start marks; this module turns
it into dicts, lists and scalars (with the safe loader's scalar rules, so
``2.5`` is a float and ``yes`` a bool) and records, for every key path, the
line it was written on. Validation can then report the line of the
offending key, not just its name. Duplicate keys, which PyYAML would
silently resolve to the last one, are rejected.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from cargo_opt.problems.errors import ProblemError

#: A key path: mapping keys (str) and sequence indices (int), from the root.
KeyPath = tuple[str | int, ...]


def format_path(path: KeyPath) -> str:
    """``("model", "parameters", "c")`` -> ``model.parameters.c``; indices as ``[i]``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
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


def read_document(path: str | Path) -> Document:
    """Parse ``path``; unreadable files and YAML syntax errors become :class:`ProblemError`."""
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ProblemError(f"cannot read the file: {getattr(err, 'strerror', None) or err}", file=name) from None
    return parse_document(text, name)


def parse_document(text: str, file: str) -> Document:
    """Parse YAML ``text`` (named ``file`` in messages) into a :class:`Document`."""
    loader = yaml.SafeLoader(text)
    lines: dict[KeyPath, int] = {}
    try:
        root = loader.get_single_node()
        data = None if root is None else _build(loader, root, (), lines, file)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = mark.line + 1 if mark else None
        column = f" (column {mark.column + 1})" if mark else ""
        reason = ", ".join(part for part in (err.context, err.problem) if part)
        raise ProblemError(f"YAML syntax error: {reason}{column}", file=file, line=line) from None
    except yaml.YAMLError as err:
        raise ProblemError(f"YAML syntax error: {err}", file=file) from None
    finally:
        loader.dispose()
    return Document(file=file, text=text, data=data, lines=lines)


def _build(loader: yaml.SafeLoader, node: yaml.Node, path: KeyPath, lines: dict[KeyPath, int], file: str) -> Any:
    """Plain data of ``node``; records the line of every key and item below ``path``."""
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        result: dict[str, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            if not isinstance(key, str):
                raise ProblemError(f"keys must be names, got {key!r}", file=file, line=line, key=format_path(path))
            if key in result:
                raise ProblemError(f"duplicate key (first written on line {lines[path + (key,)]})", file=file,
                                   line=line, key=format_path(path + (key,)))
            lines[path + (key,)] = line
            result[key] = _build(loader, value_node, path + (key,), lines, file)
        return result
    if isinstance(node, yaml.SequenceNode):
        return [_build(loader, item, path + (i,), lines, file) for i, item in enumerate(node.value)]
    return loader.construct_object(node, deep=True)
