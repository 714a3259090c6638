"""TCOT_min against robustness over a design study's designs: the Pareto fronts, and the designs side by side.

At each payload the study's ``robustness:`` section measures, and for each
of its measures, a design's point is (TCOT_min at that payload, its margin):
the width of the success range [the range's unit] or the mean hops to
failure. The **fronts** are the designs no other beats in both (TCOT_min no
higher and margin no smaller). **Compared** puts side by side, per payload,
the paper's design, the cheapest design, the most robust design by each
measure (the widest success range, the most hops; the cheaper of a tie) and
the co-designed robot; one row per robot (a grid design that is several of
them carries all its names), with its parameters, TCOT_min and every
measured quantity (the flat columns of
:func:`~cargo_opt.models.cargo.kinds.design_robustness.flat_columns`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from collections.abc import Iterable, Sequence

from cargo_opt.models.cargo.robustness.range_parameters import RANGE_PARAMETERS, RANGE_UNITS
from cargo_opt.models.cargo.robustness.text import VERDICTS, measured_keys
from cargo_opt.optimisation.design_tables import non_dominated
from cargo_opt.report.figures import new_figure, save_figure


def margins(row: dict) -> dict[str, dict[str, float]]:
    """{range: {verdict: width of its range}} and {"mfpt": {"success": hops}} of a measured payload row."""
    measured = row.get("robustness") or {}
    found = {key: {verdict: value[verdict][1] - value[verdict][0] for verdict in VERDICTS}
             for key, value in measured.items() if key in RANGE_PARAMETERS}
    if measured.get("mfpt") is not None:
        found["mfpt"] = {"success": measured["mfpt"]["mfpt"]}
    return found


def measured_rows(designs: Sequence[dict], payload: float) -> list[tuple[int, dict]]:
    """(design index, payload row) of every design measured at ``payload`` with a TCOT_min."""
    return [(i, row) for i, design in enumerate(designs) for row in design["payloads"]
            if row["payload"] == payload and row.get("tcot") is not None and margins(row)]


def tradeoffs(designs: Sequence[dict], paper: dict[str, float], co_design: dict[str, float] | None,
              co_designed: Sequence[dict], spec: dict[str, Any], columns: Sequence[str]) -> dict[str, list[dict]]:
    """``fronts`` [{payload, measure, designs: [grid indices]}] and ``compared`` [{payload, rows}] (module docs).

    ``paper`` is the paper's design (the parameters a row shows), ``co_design``
    the co-designed parameters (None without a co-design; a parameter it
    leaves out keeps the paper's value) and ``co_designed`` its measured
    gaits, ``columns`` the flat quantities a row copies.
    """
    fronts, compared = [], []
    for payload in spec["payloads"]:
        points = measured_rows(designs, payload)
        width = {i: margins(row) for i, row in points}
        for key in measured_keys(spec):
            scored = [(i, row["tcot"], width[i][key]["success"]) for i, row in points if key in width[i]]
            fronts.append({"payload": payload, "measure": key, "designs": non_dominated(scored)})
        names: dict[int, list[str]] = {}
        paper_index = next((i for i, _ in points if _is(designs[i], paper)), None)
        if paper_index is not None:
            names.setdefault(paper_index, []).append("paper's design")
        if points:
            names.setdefault(min(points, key=lambda point: point[1]["tcot"])[0], []).append("cheapest")
        for key in measured_keys(spec):
            scored = [(i, row) for i, row in points if key in width[i]]
            if scored:
                best = max(scored, key=lambda point: (width[point[0]][key]["success"], -point[1]["tcot"]))[0]
                names.setdefault(best, []).append(f"most robust by {key}")
        rows = dict(points)
        table = [_compared_row(", ".join(label), {n: designs[i][n] for n in paper}, rows[i], columns)
                 for i, label in names.items()]
        table += [_compared_row("co-designed", {n: co_design.get(n, v) for n, v in paper.items()}, row, columns)
                  for row in co_designed if co_design is not None and row["payload"] == payload]
        compared.append({"payload": payload, "rows": table})
    return {"fronts": fronts, "compared": compared}


def _is(design: dict, parameters: dict[str, float]) -> bool:
    """Whether ``design`` has these parameter values (the paper's design, say)."""
    return all(design.get(name) == value for name, value in parameters.items())


def _compared_row(name: str, design: dict[str, float], row: dict, columns: Sequence[str]) -> dict[str, Any]:
    return {"design": name, **design, "tcot": row["tcot"], **{key: row.get(key) for key in columns}}


def plot_tcot_against_margin(designs: Sequence[dict], paper: dict[str, float], co_designed: Sequence[dict],
                             spec: dict[str, Any], fronts: Sequence[dict], stem: Path, formats: Iterable[str]
                             ) -> tuple[Path, ...]:
    """TCOT_min against each margin, one panel per payload and measure: every design's success width (filled)
    and hopping width (open) or hops to failure, the Pareto front of ``fronts`` joined, the paper's design and
    the co-design marked; the files."""
    keys = measured_keys(spec)
    front_of = {(front["payload"], front["measure"]): front["designs"] for front in fronts}
    figure, axes = new_figure(4.2 * len(keys), 3.4 * len(spec["payloads"]))
    figure.delaxes(axes)
    panels = figure.subplots(len(spec["payloads"]), len(keys), squeeze=False).ravel()
    for ax, (payload, key) in zip(panels, [(payload, key) for payload in spec["payloads"] for key in keys]):
        ax.grid(True, alpha=0.3)
        points = [(i, row) for i, row in measured_rows(designs, payload) if key in margins(row)]
        for filled, verdict in ((True, "success"), (False, "hopping")):
            if key == "mfpt" and not filled:
                continue
            ax.plot([margins(row)[key][verdict] for _, row in points], [row["tcot"] for _, row in points], "o",
                    color="tab:blue", fillstyle="full" if filled else "none",
                    label="designs" if key == "mfpt" else f"designs, {verdict}")
        front = sorted((margins(row)[key]["success"], row["tcot"]) for i, row in points
                       if i in front_of.get((payload, key), ()))
        ax.plot([m for m, _ in front], [c for _, c in front], "-", color="tab:blue", alpha=0.6,
                label="Pareto front" + ("" if key == "mfpt" else " (success)"))
        marked = [(row, "*", "red", 13, "paper's design") for i, row in points if _is(designs[i], paper)]
        marked += [(row, "D", "white", 9, "co-designed") for row in co_designed
                   if row["payload"] == payload and key in margins(row)]
        for row, marker, colour, size, label in marked:  # at each verdict's width the row has
            for verdict, width in margins(row)[key].items():
                ax.plot(width, row["tcot"], marker, color=colour, markeredgecolor="black", markersize=size,
                        label=label if verdict == "success" else None)
        unit = RANGE_UNITS.get(key)
        ax.set_xlabel("mean hops to failure (σ = {:g} mm)".format(spec["rough_ground_sigma"] * 1e3) if key == "mfpt"
                      else f"width of {key} [{unit or '-'}]")
        shown = [margins(row)[key]["success"] for _, row in points]
        if key == "mfpt" and shown and max(shown) > 10 * min(shown):  # hops to failure span decades
            ax.set_xscale("log")
        ax.set_ylabel(f"TCOT_min at {payload:g} kg")
        ax.legend(fontsize=7)
    return save_figure(figure, stem, formats)


