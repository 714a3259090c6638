"""Reading a YAML file into plain Python data while remembering where each key was.

PyYAML's ``compose`` gives the node tree with start marks; this module turns
it into dicts, lists and scalars (with the safe loader's scalar rules, so
``2.5`` is a float and ``yes`` a bool) and records, for every key path, the
line it was written on. Validation can then report the line of the
offending key, not just its name. Duplicate keys, which PyYAML would
silently resolve to the last one, are rejected. The merge key ``<<`` works as
in YAML 1.1 (``<<: *defaults`` brings in the keys of the anchored mapping
that the mapping does not set itself).

Every way a text can fail to be a problem's data ends in one
:class:`ProblemError` with a one-line message: a syntax error, a character
YAML does not allow, a scalar a tag cannot construct (``!!float abc``, an
integer of thousands of digits), nesting deeper than :data:`MAX_DEPTH`, an
alias that contains itself, or aliases that expand to more than
:data:`MAX_VALUES` values (a "billion laughs" document).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.source import Document, KeyPath, format_path, short_repr

#: Deepest nesting of mappings and lists accepted (problem files need a handful of levels).
MAX_DEPTH = 50
#: Most values (scalars, mappings, lists) a document may expand to, counting each use of an alias.
MAX_VALUES = 100_000

#: The tag YAML gives the merge key ``<<``.
MERGE_TAG = "tag:yaml.org,2002:merge"


def read_document(path: str | Path) -> Document:
    """Parse ``path``; unreadable files and YAML syntax errors become :class:`ProblemError`."""
    name = str(path)
    try:
        text = _read_text(Path(path))
    except (OSError, UnicodeDecodeError) as err:
        raise ProblemError(f"cannot read the file: {getattr(err, 'strerror', None) or err}", file=name) from None
    return parse_document(text, name)


#: The largest problem or parameter file read [bytes] (the shipped ones are about 1 kB).
MAX_FILE_SIZE = 1_000_000


def _read_text(path: Path) -> str:
    """The UTF-8 text of ``path``, a regular file or a pipe (``validate <(...)``): a device (/dev/zero), a folder
    or a socket is refused, and so is more than :data:`MAX_FILE_SIZE` bytes. A named pipe is opened without
    waiting for a writer: with none, it reads as empty (an open would otherwise wait for ever)."""
    import fcntl
    import stat

    mode = path.stat().st_mode
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
        raise OSError(f"{'a folder' if stat.S_ISDIR(mode) else 'not a regular file'}; expected a YAML file")
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    fcntl.fcntl(descriptor, fcntl.F_SETFL, fcntl.fcntl(descriptor, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    with open(descriptor, "rb") as stream:
        data = stream.read(MAX_FILE_SIZE + 1)
    if len(data) > MAX_FILE_SIZE:
        raise OSError(f"larger than {MAX_FILE_SIZE // 1000} kB; expected a YAML problem file")
    return data.decode("utf-8")


def parse_document(text: str, file: str) -> Document:
    """Parse YAML ``text`` (named ``file`` in messages) into a :class:`Document`."""
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # checks the characters already
        root = loader.get_single_node()
        builder = _Builder(loader, file)
        data = None if root is None else builder.build(root, ())
    except yaml.reader.ReaderError as err:  # a character YAML does not allow (NUL, most control characters)
        line = text.count("\n", 0, err.position) + 1
        raise ProblemError(f"YAML syntax error: unacceptable character #x{err.character:04x} (column "
                           f"{err.position - text.rfind(chr(10), 0, err.position)})", file=file, line=line) from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = mark.line + 1 if mark else None
        column = f" (column {mark.column + 1})" if mark else ""
        reason = ", ".join(_one_line(part) for part in (err.context, err.problem) if part)
        raise ProblemError(f"YAML syntax error: {reason}{column}", file=file, line=line) from None
    except yaml.YAMLError as err:
        raise ProblemError(f"YAML syntax error: {_one_line(str(err))}", file=file) from None
    except RecursionError:  # PyYAML's composer recurses once per nesting level
        raise ProblemError(f"the document is nested too deeply (at most {MAX_DEPTH} levels)", file=file) from None
    finally:
        if loader is not None:
            loader.dispose()
    return Document(file=file, text=text, data=data, lines=builder.lines)


def _one_line(text: str) -> str:
    """``text`` with its line breaks and runs of blanks folded into single spaces."""
    return " ".join(text.split())


class _Builder:
    """Turns a composed node tree into plain data, recording the line of every key path."""

    def __init__(self, loader: yaml.SafeLoader, file: str):
        self.loader = loader
        self.file = file
        self.lines: dict[KeyPath, int] = {}
        self.values = 0
        self.open: set[int] = set()  # ids of the nodes being built: an alias inside itself recurses

    def error(self, node: yaml.Node, path: KeyPath, message: str) -> ProblemError:
        return ProblemError(message, file=self.file, line=node.start_mark.line + 1, key=format_path(path))

    def build(self, node: yaml.Node, path: KeyPath) -> Any:
        """Plain data of ``node``; records the line of every key and item below ``path``."""
        self.lines.setdefault(path, node.start_mark.line + 1)
        self.values += 1
        if self.values > MAX_VALUES:
            raise self.error(node, path, f"the document expands to more than {MAX_VALUES} values "
                                         "(aliases used many times over?)")
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, path)
        if len(path) >= MAX_DEPTH:
            raise self.error(node, path, f"nested too deeply (at most {MAX_DEPTH} levels)")
        if id(node) in self.open:
            raise self.error(node, path, "an alias refers to a value that contains it")
        self.open.add(id(node))
        try:
            if isinstance(node, yaml.MappingNode):
                return self.mapping(node, path)
            return [self.build(item, path + (i,)) for i, item in enumerate(node.value)]
        finally:
            self.open.discard(id(node))

    def mapping(self, node: yaml.MappingNode, path: KeyPath) -> dict[str, Any]:
        inherited = self.merged(node, path)
        result: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if key_node.tag == MERGE_TAG:
                continue
            key = self.scalar(key_node, path) if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str):
                shown = ("a mapping" if isinstance(key_node, yaml.MappingNode) else "a list") if key is None \
                    else short_repr(key)
                raise self.error(key_node, path, f"keys must be names, got {shown}")
            if key in result:
                raise self.error(key_node, path + (key,),
                                 f"duplicate key (first written on line {self.lines[path + (key,)]})")
            self.lines[path + (key,)] = key_node.start_mark.line + 1
            result[key] = self.build(value_node, path + (key,))
        return {**{key: value for key, value in inherited.items() if key not in result}, **result}

    def merged(self, node: yaml.MappingNode, path: KeyPath) -> dict[str, Any]:
        """The entries the mapping's merge keys (``<<: *defaults``, ``<<: [*a, *b]``) bring in, the first source
        winning; the mapping's own keys override them (YAML's merge-key rule). Their lines are the sources'."""
        inherited: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if key_node.tag != MERGE_TAG:
                continue
            sources = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
            for source in sources:
                if not isinstance(source, yaml.MappingNode):
                    raise self.error(key_node, path, "the merge key << takes a mapping or a list of mappings (e.g. "
                                                     "<<: *defaults), got " + ("a list" if isinstance(
                                                         source, yaml.SequenceNode) else short_repr(source.value)))
                for key, value in self.build(source, path).items():
                    inherited.setdefault(key, value)
        return inherited

    def scalar(self, node: yaml.ScalarNode, path: KeyPath) -> Any:
        """The scalar's value by the safe loader's rules; a tag that cannot construct it is a ProblemError."""
        try:
            return self.loader.construct_object(node, deep=True)
        except (ValueError, TypeError, AttributeError, OverflowError, LookupError) as err:
            # how PyYAML's constructors fail on !!float abc, an empty !!float, !!bool maybe, a 5000-digit int
            raise self.error(node, path, f"cannot read {short_repr(node.value, 40)} as {node.tag.rsplit(':', 1)[-1]}: "
                                         f"{_one_line(str(err))[:120]}") from None
