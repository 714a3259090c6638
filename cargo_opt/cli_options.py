"""Option types of the command line shared by every command: counts, numbers with units, addresses, name lists;
and how a computing command ends (:func:`answer`).

A module of its own without the package's heavy imports, so that robot
plugins can declare their commands' options with the same types and
messages (:mod:`cargo_opt.cli`). A number's bounds and message are those of
:class:`~cargo_opt.settings.Bounds`, as in a problem file.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from cargo_opt.exit_codes import ExitCode
from cargo_opt.settings import Bounds, OutOfBounds


def answer(as_json: bool, record: dict, text: Callable[[], str], failure: str | None) -> int:
    """Print ``record`` as one JSON object (``--json``) or ``text()``; then, where the computation failed
    (``failure``: its one line, None when it did not), that line on stderr and exit code 3."""
    from cargo_opt.report.jsonfile import dumps

    print(dumps(record) if as_json else text())
    if failure is None:
        return ExitCode.OK
    print(f"cargo-opt: {failure}", file=sys.stderr)
    return ExitCode.SOLVE_FAILED


def bounded(bounds: Bounds):
    """argparse type for a number within ``bounds`` (:class:`~cargo_opt.settings.Bounds`: the same bounds and
    message as a problem file's key)."""
    def parse(text: str) -> float | int:
        try:
            return bounds.parse(text)
        except OutOfBounds as err:
            raise argparse.ArgumentTypeError(str(err)) from None
    return parse


def count(maximum: int | None = None):
    """argparse type for counts (``--cycles``, ``--workers``, ``--nodes``): a whole number from 1 to ``maximum``."""
    return bounded(Bounds(low=1, high=maximum, integer=True))


def number(unit: str, positive: bool = False):
    """argparse type for a non-negative (or positive) number in ``unit``."""
    return bounded(Bounds(low=0.0, low_open=positive, unit=unit))


def signed_number(unit: str):
    """argparse type for a finite number in ``unit``, of either sign."""
    return bounded(Bounds(unit=unit))


def address(text: str) -> str:
    """argparse type for ``--address``: a dask scheduler address
    (:func:`~cargo_opt.analysis.executor.address_problem`)."""
    from cargo_opt.analysis.executor import address_problem

    problem = address_problem(text)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return text


def names_among(allowed: tuple[str, ...]):
    """argparse type: a comma-separated list of names, each one of ``allowed``."""
    def names(text: str) -> tuple[str, ...]:
        chosen = tuple(n.strip() for n in text.split(",") if n.strip())
        unknown = [n for n in chosen if n not in allowed]
        if unknown or not chosen:
            raise argparse.ArgumentTypeError(f"expected comma-separated names among {', '.join(allowed)}, "
                                             f"got {text!r}")
        return chosen
    return names
