"""Problem kind ``running_map``: the protocol over a grid of hip torque amplitude and frequency (Figs. 5-7).

Keys (besides ``description``, ``model``, ``outputs``, ``quick``):
``payload`` [kg]; ``grid``, either ``paper`` (Eqs. 18-19, the default) or
``{amplitudes: ..., frequencies: ...}`` where amplitudes [N m] are a list or
a ``{start, stop, step}`` range and frequencies [Hz] a list, a range, or
``{centre: eq17 | eq17_with_motor | <Hz>, half_width: 1.0, step: 0.1}``;
the ``protocol`` section; the ``execution`` section (executor, workers,
address). Writes ``map.jsonl`` (the resumable log, one line per finished
run), ``map.csv``, ``map.npz``, ``patterns``/``tcot``/``speed`` figures,
``result.json`` (summary, per-amplitude lines, provenance) and ``report.md``.

An existing ``map.jsonl`` is never overwritten: ``cargo-opt solve --resume``
continues it (computing only the missing runs, then writing every output
anew), and without ``--resume`` the solve stops and says so.

This module holds the kind's entry and keys; the map is run and written by
:mod:`~cargo_opt.models.cargo.kinds.running_map_solve`.
"""

from __future__ import annotations

import copy
from typing import Any

from cargo_opt.models.cargo.paper.running_map import (CENTRES, PAPER_AMPLITUDES, PAPER_FREQUENCY_STEP,
                                                      PAPER_HALF_WIDTH, centred_frequencies, frequency_centre)
from cargo_opt.models.cargo.kinds.keys import AMPLITUDE, FREQUENCY, PAYLOAD_MASS, PROTOCOL, cargo_check, check_run_size
from cargo_opt.problems.common import EXECUTION, MAX_RANGE_LENGTH, number_range
from cargo_opt.problems.limits import grid_size_problem
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, ListOf, Number, OneOf, Record, Spec, Text

PAPER_FREQUENCIES = {"centre": "eq17", "half_width": PAPER_HALF_WIDTH, "step": PAPER_FREQUENCY_STEP}
PAPER_GRID = {"amplitudes": list(PAPER_AMPLITUDES), "frequencies": PAPER_FREQUENCIES}


class _PaperGrid(Text):
    """``paper``, normalised to the grid of Eqs. 18-19."""

    def __init__(self):
        super().__init__(("paper",))

    def check(self, value: Any, at: Cursor) -> dict[str, Any]:
        super().check(value, at)
        return copy.deepcopy(PAPER_GRID)


class _Centre(Spec):
    """The f_nat a frequency grid is centred on: a name of :data:`CENTRES` or a frequency [Hz]."""

    expected = f"one of {', '.join(CENTRES)}, or {FREQUENCY.expected}"

    def check(self, value: Any, at: Cursor) -> str | float:
        return Text(CENTRES).check(value, at) if isinstance(value, str) else FREQUENCY.check(value, at)

    def json_schema(self) -> dict[str, Any]:
        return {"anyOf": [Text(CENTRES).json_schema(), FREQUENCY.json_schema()]}


class _Centred(Record):
    """A ``{centre, half_width, step}`` mapping (told from a ``{start, stop, step}`` range by its ``centre``)."""

    def matches(self, value: Any) -> bool:
        return isinstance(value, dict) and "centre" in value


def _centred(values: dict[str, Any], at: Cursor) -> dict[str, Any]:
    """Bounds the frequencies a centred grid expands to (a mistyped step would ask for millions of runs)."""
    count = 2 * (values["half_width"] / values["step"]) + 1
    if count > MAX_RANGE_LENGTH:
        raise at.child("step").error(f"the grid has {count:.3g} frequencies; at most {MAX_RANGE_LENGTH} are accepted")
    return values


CENTRED = _Centred({
    "centre": Key(_Centre(), "f_nat: Eq. 17 without (eq17, the paper's Eq. 19) or with the motor inertia, or a "
                  "frequency"),
    "half_width": Key(Number(low=0.0, unit="Hz"), "frequencies reach centre ± this", default=PAPER_HALF_WIDTH),
    "step": Key(Number(low=0.0, low_open=True, unit="Hz"), "spacing", default=PAPER_FREQUENCY_STEP),
}, convert=_centred)

GRID = OneOf((_PaperGrid(), Record({
    "amplitudes": Key(OneOf((ListOf(AMPLITUDE), number_range(AMPLITUDE))), "hip torque amplitudes A_hip"),
    "frequencies": Key(OneOf((ListOf(FREQUENCY), CENTRED, number_range(FREQUENCY))), "hip torque frequencies f_hip"),
})))


def check_grid(data: dict[str, Any], root: Cursor) -> None:
    """The kind's check: the grid's size, and the run at its lowest frequency (listed, or of a centred grid, whose
    centre is Eq. 17 in closed form) must be computable (a frequency > 0, its duration)."""
    spec = data["grid"] or PAPER_GRID
    frequencies, at = spec["frequencies"], root.child("grid").child("frequencies")
    if isinstance(frequencies, dict):
        from cargo_opt.models.cargo.parameters import CargoParameters

        parameters = CargoParameters.from_mapping(data["model"]["parameters"])
        centre = frequency_centre(parameters, data["payload"], frequencies["centre"])
        frequencies = list(centred_frequencies(centre, frequencies["half_width"], frequencies["step"]))
        if min(frequencies) <= 0:
            raise at.error(f"the grid centred on {centre:.4g} Hz reaches {min(frequencies):.4g} Hz; expected "
                           "frequencies > 0 (a smaller half_width)")
    problem = grid_size_problem(len(set(spec["amplitudes"])) * len(set(frequencies)), "runs in the grid")
    if problem:
        raise root.child("grid").error(problem)
    protocol = data["protocol"]
    check_run_size(protocol["cycles"], min(frequencies), protocol["samples_per_cycle"], at, protocol)


KIND = ProblemKind(
    name="running_map",
    summary="the protocol over hip torque amplitude x frequency at one payload: motion patterns, TCOT, speed "
            "(Figs. 5-7)",
    keys={
        "payload": Key(PAYLOAD_MASS, "payload mass m_pl [kg]"),
        "grid": Key(GRID, "the (A, f) grid: `paper` (Eqs. 18-19: A = 0..55 N m, f = f_nat ± 1 Hz in 0.1 Hz steps, "
                    "f_nat from Eq. 17 without motor inertia), or amplitudes and frequencies", default=None),
        "protocol": Key(PROTOCOL, "the paper's running protocol (Section III-D), for every run", default=None),
        "execution": Key(EXECUTION, "where the runs are computed", default=None),
    },
    solve="cargo_opt.models.cargo.kinds.running_map_solve:solve",
    record="cargo_opt.models.cargo.kinds.running_map_solve:RunningMapRecord",
    page="cargo_opt.models.cargo.kinds.pages.runs:running_map_page",
    resumable=True,
    check=cargo_check(check_grid),
)
