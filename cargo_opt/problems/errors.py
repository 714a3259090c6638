"""The one exception a user's input can cause: :class:`ProblemError`.

It carries the file, the line (1-based), the key path (``model.parameters.
payload_mass``, ``payloads[3]``) and what was expected, and formats them as
one line, ``FILE:LINE: KEY: MESSAGE``, the form compilers use so that editors
can jump to the spot. The command line prints it on stderr and exits with
code 2, without a traceback.
"""

from __future__ import annotations


class ProblemError(ValueError):
    """Bad input in a problem file (or a command-line value): one clear message.

    ``file`` and ``line`` are None when the input did not come from a file
    (e.g. a command-line option); ``key`` is the dotted key path, or "" when
    the whole file is at fault (a YAML syntax error, an empty file).
    """

    def __init__(self, message: str, file: str | None = None, line: int | None = None, key: str = ""):
        self.file = file
        self.line = line
        self.key = key
        self.detail = message
        where = ":".join(str(part) for part in (file, line) if part is not None)
        super().__init__(": ".join(part for part in (where, key, message) if part))
