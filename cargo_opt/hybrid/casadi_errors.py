"""What a CasADi error says, in one line.

CasADi passes an error up through every Function call it was nested in,
each adding a line that names its source file and frame
(``.../casadi/core/function.cpp:1458: Error in Function::call for 'flow' ...``);
the last line is the failing call's own message (CVODES's ``CV_TOO_MUCH_WORK``,
a callback's exception, a compiler's complaint). Messages meant for users
(a shooting failure, a compilation fallback, an integrator stop, a
continuation that ended on an error) carry that line alone.
"""

from __future__ import annotations

import re

#: The source location CasADi puts before a message (``.../callback_internal.cpp:118: ``).
_WHERE = re.compile(r"^\S+:\d+: ")


def last_line(err: BaseException) -> str:
    """The last non-empty line of ``err``'s message without its source location, or its type's name if empty."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return _WHERE.sub("", lines[-1]) if lines else type(err).__name__
