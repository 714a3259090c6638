"""One answer per cell of a design study: the rule that compares a cell with its neighbours, and the branch marks.

The study's first pass carries each design's optimum from its neighbours
of the previous wave; which branch of optima a cell lands on then depends
on the walk. TCOT_min is continuous along a branch (the envelope theorem:
its change between neighbouring designs is the design sensitivity times
the step), and over the shipped grid it is convex along each design axis
where it is smooth: the cells of one branch lie on or below the chord of
their two neighbours on an axis, even where the surface is steep (at
0 kg it changes by up to 18 % over one grid step). A cell far above that
chord, or far above its only good neighbour on an axis, is not on its
neighbours' smooth branch: it sits on another branch, or is unconverged.

**The rule.** A cell c (a design and a payload) is *flagged* when

* it has no good optimum (verified by simulation and within the stability
  margin) and a grid neighbour at the same payload has one; or
* on some axis both neighbours are good and T_c exceeds their chord at c
  (linear in the axis value) by more than :data:`JUMP` (relative); or
* on some axis only one neighbour is good and T_c exceeds its TCOT by more
  than :data:`EDGE_JUMP`; or
* a cheaper good neighbour holds another mode sequence.

A flagged cell is solved again from its cheapest good neighbour (at the
same payload) whose optimum was never carried into it before, cheaper
than the cell or the cell having none; where the cell has none but lies in
the span of its design's capacity search (above the payload the search
started from, up to the capacity), the search's nearest good trial is a
source too. A capacity trial at exactly c's design and payload is itself a
solution of c and is adopted when good and cheaper.
A re-solve replaces the cell's answer when it is good and cheaper (or the
cell had none). Passes repeat until no flagged cell has an untried source,
so the answer is a fixed point: no neighbour's branch carried over gives a
cheaper gait where the rule sees a jump, whichever order the grid was
walked in.

Cells that still differ from every good neighbour after the passes hold a
branch of their own (:func:`branch_marks`): another mode sequence than all
of them, or a TCOT beyond :data:`EDGE_JUMP` from all of them (e.g. where
the stability margin makes TCOT_min climb steeply: a physical jump the
re-solves confirmed). The maps mark them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from cargo_opt.optimisation.design_capacity import good

#: How far above the chord of its two good neighbours on an axis a cell may lie (relative) before it is flagged.
JUMP = 0.02
#: How much dearer than its only good neighbour on an axis a cell may be (relative) before it is flagged: above the
#: largest one-step change of a smooth branch over the shipped grid (docs/design_studies.md).
EDGE_JUMP = 0.2


def source_key(record: dict) -> str:
    """The identity of a source optimum (design, payload, TCOT): carried into a cell once at most."""
    design = ",".join(f"{k}={v:.12g}" for k, v in sorted(record["design"].items()))
    return f"{design}@{record['payload_mass']:.12g}:{record['tcot']:.12g}"


def flagged(cell: dict, axes: Sequence[tuple[dict | None, dict | None, float]]) -> bool:
    """Whether the rule flags ``cell`` given, per grid axis, its lower and upper neighbours' records (None off the
    grid) and the cell's position between them (0 at the lower, 1 at the upper)."""
    neighbours = [n for lower, upper, _ in axes for n in (lower, upper) if good(n)]
    if not good(cell):
        return bool(neighbours)
    tcot = cell["tcot"]
    if any(n["tcot"] < tcot and n.get("sequence") != cell.get("sequence") for n in neighbours):
        return True
    for lower, upper, position in axes:
        if good(lower) and good(upper):
            chord = lower["tcot"] + position * (upper["tcot"] - lower["tcot"])
            if tcot > chord * (1 + JUMP):
                return True
        else:
            only = lower if good(lower) else upper if good(upper) else None
            if only is not None and tcot > only["tcot"] * (1 + EDGE_JUMP):
                return True
    return False


def next_source(cell: dict, sources: list[dict], tried: set[str]) -> dict | None:
    """The cheapest good source not tried yet that could improve ``cell`` (cheaper, or the cell has none)."""
    usable = [s for s in sources if good(s) and source_key(s) not in tried
              and (not good(cell) or s["tcot"] < cell["tcot"])]
    return min(usable, key=lambda s: s["tcot"], default=None)


def better(new: dict, old: dict | None) -> bool:
    """Whether ``new`` replaces ``old`` as a cell's answer: good, and ``old`` is not or is dearer."""
    return good(new) and (not good(old) or new["tcot"] < old["tcot"])


def merged_branches(kept: dict, other: dict | None) -> list[dict]:
    """The branches of ``kept`` and ``other`` (both a cell's records), the cheapest first, without repeats."""
    seen, out = set(), []
    for branch in sorted((kept.get("branches") or []) + ((other or {}).get("branches") or []),
                         key=lambda b: (b.get("tcot") is None, b.get("tcot") or 0.0)):
        key = (branch.get("direction"), branch.get("sequence"), round(branch.get("tcot") or 0.0, 9))
        if key not in seen:
            seen.add(key)
            out.append(branch)
    return out


def branch_marks(cell: dict, neighbours: list[dict]) -> dict:
    """How a cell's answer relates to its good neighbours' at the same payload (after the passes).

    ``other_sequence``: its mode sequence is none of theirs; ``jump``: its
    TCOT differs from every one of theirs by more than :data:`EDGE_JUMP`.
    """
    others = [n for n in neighbours if good(n)]
    if not good(cell) or not others:
        return {"other_sequence": False, "jump": False}
    return {"other_sequence": all(n.get("sequence") != cell.get("sequence") for n in others),
            "jump": all(abs(cell["tcot"] - n["tcot"]) / min(cell["tcot"], n["tcot"]) > EDGE_JUMP for n in others)}


def axis_neighbours(values: Sequence[Sequence[float]], index: Sequence[int],
                    record_at: Callable[[tuple[int, ...]], dict | None]) -> list[tuple[dict | None, dict | None,
                                                                                       float]]:
    """Per axis of a grid with ``values``, the records of ``index``'s lower and upper neighbours and its position."""
    axes = []
    for axis, axis_values in enumerate(values):
        k = index[axis]
        lower = record_at(tuple(index[:axis]) + (k - 1,) + tuple(index[axis + 1:])) if k > 0 else None
        upper = record_at(tuple(index[:axis]) + (k + 1,) + tuple(index[axis + 1:])) \
            if k + 1 < len(axis_values) else None
        position = ((axis_values[k] - axis_values[k - 1]) / (axis_values[k + 1] - axis_values[k - 1])
                    if 0 < k < len(axis_values) - 1 else 0.5)
        axes.append((lower, upper, position))
    return axes
