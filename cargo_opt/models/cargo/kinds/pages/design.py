"""Pages of the design kinds ``design_study`` and ``co_design``, built from their records
(:mod:`~cargo_opt.models.cargo.kinds.design_records`).

The pages show the figures the solves wrote (``tcot_min_maps``,
``capacity_map``, ``co_design_tcot``) and draw only what no solve draws:
the Pareto fronts and the compared designs against payload. The entries of
the records' mappings they read are listed here.

``design_study`` (a grid over spring_stiffness × foot_radius × payloads)::

    grid:          {spring_stiffness: [k...], foot_radius: [r...], payloads: [m...]}
    paper_design:  {spring_stiffness, foot_radius}
    co_design:     null, or the co-design over the grid's box run after the grid: the keys of a
                   co_design result below (its ``design`` marked on the maps), with
                   best_grid_design, best_grid_objective and best_grid_payloads; shown as a
                   section of its own, the paper's, best grid and co-designed robots side by side
    designs:       one per (k, r), stiffness-major: {spring_stiffness, foot_radius,
                   capacity (the largest payload with a verified gait, or null),
                   mean_tcot, mean_speed (over the payloads it carries, or null),
                   payloads: [{payload, tcot (TCOT_min or null), speed, verified}]}
    pareto:        {capacity: [design indices], speed: [design indices]}
                   (mean TCOT against capacity, and against mean speed, both non-dominated)

``co_design`` (one design optimised over the payloads)::

    design:              {spring_stiffness, foot_radius, ...}: the co-designed parameters
    objective, baseline_objective, improvement: the mean TCOT of the co-design, of the paper's
                         design, and the relative improvement (best_grid_objective too, when given)
    payloads:            [{payload, tcot, amplitude, frequency, spectral_radius, verified}], and speed
                         when every row has it
    baseline_payloads, best_grid_payloads: the same rows for the paper's design and the best design of
                         a design study's grid (optional: drawn and tabled beside the co-design)
    sensitivities:       {name: d objective / d name} (optional)

Both carry ``checks`` and ``provenance`` like every result.
"""

from __future__ import annotations

from typing import Any
from collections.abc import Sequence

from cargo_opt.report.figures import figure_svg, new_figure
from cargo_opt.report.page.model import Block, Content, Figure, Section, Table, number, pointer, resolve, text
from cargo_opt.models.cargo.kinds.design_records import CoDesignRecord, DesignStudyRecord
from cargo_opt.models.cargo.kinds.design_robustness_keys import ENDS, flat_column
from cargo_opt.models.cargo.robustness.range_parameters import RANGE_UNITS
from cargo_opt.models.cargo.robustness.text import measured_keys

#: Display names and units of the design parameters.
DESIGN_AXES = {"spring_stiffness": ("spring stiffness", "N m/rad"), "foot_radius": ("foot radius", "m")}
#: How the two marked designs are drawn: (key of result.json, label, marker, colour).
MARKED = (("paper_design", "paper's design", "*", "red"), ("co_design", "co-designed", "D", "white"))


def _axis(name: str) -> str:
    label, unit = DESIGN_AXES[name]
    return f"{label} [{unit}]"


def _pareto_figure(result: dict) -> str:
    """Mean TCOT against capacity and against mean speed over every design, the fronts joined; SVG text."""
    designs = result.designs
    figure, axes = new_figure(8.4, 3.6)
    figure.delaxes(axes)
    panels = figure.subplots(1, 2)
    for ax, (key, label) in zip(panels, (("capacity", "payload capacity [kg]"), ("mean_speed", "mean speed [m/s]"))):
        ax.grid(True, alpha=0.3)
        shown = [d for d in designs if d[key] is not None and d["mean_tcot"] is not None]
        ax.plot([d[key] for d in shown], [d["mean_tcot"] for d in shown], "o", color="0.7", label="designs")
        front = sorted((designs[i] for i in result.pareto["capacity" if key == "capacity" else "speed"]),
                       key=lambda d: d[key])
        ax.plot([d[key] for d in front], [d["mean_tcot"] for d in front], "o-", color="tab:blue", label="Pareto front")
        for marked, name, marker, colour in MARKED:
            design = _find(result, _marked(result, marked))
            if design is not None and design[key] is not None:
                ax.plot(design[key], design["mean_tcot"], marker, color=colour, markeredgecolor="black",
                        markersize=11, label=name)
        ax.set_xlabel(label)
        ax.set_ylabel("mean TCOT_min [-]")
    panels[0].legend(fontsize=8)
    return figure_svg(figure)


def _marked(result: dict, key: str) -> dict | None:
    """The parameters of a marked design: ``paper_design`` as it stands, ``co_design``'s solved ``design``."""
    design = getattr(result, key)
    if key == "co_design":
        return design.design if design is not None and design.status == "optimal" else None
    return design


def _find(result: dict, design: dict | None) -> dict | None:
    """The grid design with the parameters of ``design`` (None when not on the grid)."""
    if not design:
        return None
    return next((d for d in result.designs if all(d[name] == design[name] for name in DESIGN_AXES)), None)


def _design_rows(result: dict, indices: Sequence[int]) -> list[list]:
    return [[number(result, pointer("designs", i, "spring_stiffness"), "{:g}"),
             number(result, pointer("designs", i, "foot_radius"), "{:g}"),
             number(result, pointer("designs", i, "capacity"), "{:g}", missing="none"),
             number(result, pointer("designs", i, "mean_tcot"), "{:.4f}"),
             number(result, pointer("designs", i, "mean_speed"), "{:.4f}")] for i in indices]


def _tcot_grid_table(result: dict, j: int) -> Table:
    """TCOT_min of every design at payload ``j``: a row per stiffness, a column per foot radius."""
    grid = result.grid
    radii = len(grid["foot_radius"])
    rows = [[number(result, pointer("grid", "spring_stiffness", i), "{:g}"),
             *(number(result, pointer("designs", i * radii + c, "payloads", j, "tcot"), "{:.4f}")
               for c in range(radii))] for i in range(len(grid["spring_stiffness"]))]
    return Table([f"{_axis('spring_stiffness')} \\ foot radius [m]", *(f"{r:g}" for r in grid["foot_radius"])],
                 rows, f"TCOT_min at {grid['payloads'][j]:g} kg (-: no verified gait)")


_DESIGN_HEADERS = [_axis("spring_stiffness"), _axis("foot_radius"), "capacity [kg]", "mean TCOT_min",
                   "mean speed [m/s]"]


def design_study_page(result: DesignStudyRecord) -> Content:
    """TCOT_min maps per payload, the capacity map, the Pareto fronts; the marked designs, the fronts and the
    TCOT_min grids as tables."""
    payloads = result.grid["payloads"]
    figures = [
        Figure("tcot_min_maps", "TCOT_min over the design grid per payload, the paper's and the co-designed design "
                                "marked"),
        Figure("capacity_map", "Payload capacity over the design grid: the largest payload with a verified gait"),
        Figure("design_pareto", "Mean TCOT_min against payload capacity and against mean speed; the Pareto fronts",
               _pareto_figure(result))]
    if result.robustness is not None:
        figures.append(Figure("tcot_against_margin", "TCOT_min against the width of each measured range (filled: "
                                                     "success, open: hopping) and the mean hops to failure, one "
                                                     "point per design"))
    marked = [(name, result.designs.index(design)) for key, name, _, _ in MARKED
              if (design := _find(result, _marked(result, key))) is not None]
    blocks: list[Block] = [
        f"{len(result.designs)} designs ({len(result.grid['spring_stiffness'])} spring stiffnesses × "
        f"{len(result.grid['foot_radius'])} foot radii), each at {len(payloads)} payloads.",
        Table(["design", *_DESIGN_HEADERS], [[text(name), *row] for (name, _), row in
                                              zip(marked, _design_rows(result, [i for _, i in marked]))],
              "The marked designs"),
        Table(_DESIGN_HEADERS, _design_rows(result, result.pareto["capacity"]),
              "Pareto front: mean TCOT_min against payload capacity"),
        Table(_DESIGN_HEADERS, _design_rows(result, result.pareto["speed"]),
              "Pareto front: mean TCOT_min against mean speed"),
        *(_tcot_grid_table(result, j) for j in range(len(payloads)))]
    sections = [Section("Trade-offs over the designs", blocks)]
    if result.robustness is not None and "compared" in result.robustness:
        sections.append(Section("Robustness against TCOT_min", _robustness_blocks(result)))
    if result.co_design is not None:
        figure, section = _co_design_parts(result, "/co_design")
        figures.append(figure)
        sections.append(section)
    return Content("Design study", figures, sections)


def _margin_columns(settings: dict) -> list[tuple[str, str, str]]:
    """(flat column, header, format) of each margin a ``robustness:`` section measures: a range's success ends,
    the mean hops to failure."""
    columns = []
    for key in measured_keys(settings):
        if key == "mfpt":
            columns.append(("mfpt", "mean hops to failure", "{:.4g}"))
            continue
        unit = RANGE_UNITS.get(key) or "-"
        columns += [(flat_column(key, "success", end), f"{key.replace('_', ' ')}, success {end} [{unit}]", "{:.4g}")
                    for end in ENDS]
    return columns


def _robustness_blocks(result: DesignStudyRecord) -> list[Block]:
    """Per measured payload: the paper's, the cheapest, the most robust and the co-designed robots side by side,
    then each measure's Pareto front of TCOT_min against its margin (the success range's width, or the hops)."""
    columns = _margin_columns(result.robustness["settings"])
    headers = [*(_axis(n) for n in DESIGN_AXES), "TCOT_min", *(header for _, header, _ in columns)]
    blocks: list[Block] = []
    for j, compared in enumerate(result.robustness["compared"]):
        at = pointer("robustness", "compared", j, "rows")
        rows = [[text(row["design"]), *(number(result, at + pointer(r, name), "{:g}") for name in DESIGN_AXES),
                 number(result, at + pointer(r, "tcot"), "{:.4f}"),
                 *(number(result, at + pointer(r, key), fmt) for key, _, fmt in columns)]
                for r, row in enumerate(compared["rows"])]
        blocks.append(Table(["robot", *headers], rows, f"The robots side by side at {compared['payload']:g} kg "
                                                       "(success margins, the torque held fixed)"))
    payloads = result.grid["payloads"]
    for front in result.robustness["fronts"]:
        j = payloads.index(front["payload"])
        shown = [column for column in columns if column[0] == front["measure"]
                 or column[0].startswith(front["measure"] + "_")]
        rows = [[*(number(result, pointer("designs", i, name), "{:g}") for name in DESIGN_AXES),
                 number(result, pointer("designs", i, "payloads", j, "tcot"), "{:.4f}"),
                 *(number(result, pointer("designs", i, "payloads", j, key), fmt) for key, _, fmt in shown)]
                for i in sorted(front["designs"], key=lambda i: result.designs[i]["payloads"][j]["tcot"])]
        blocks.append(Table([*headers[:3], *(header for _, header, _ in shown)], rows,
                            f"Pareto front at {front['payload']:g} kg: TCOT_min against {front['measure']}"))
    return blocks


_PAYLOAD_COLUMNS = (("tcot", "TCOT_min", "{:.4f}"), ("speed", "speed [m/s]", "{:.4f}"), ("amplitude", "A [N m]",
                                                                                         "{:.2f}"),
                    ("frequency", "f [Hz]", "{:.4f}"), ("spectral_radius", "rho", "{:.3f}"))
#: The designs a co-design compares, side by side: (key of result.json, name, line style); the first is required.
_COMPARED = (("payloads", "co-designed", "o-"), ("baseline_payloads", "paper's design", "s--"),
             ("best_grid_payloads", "best grid design", "^:"))


def _columns(record: dict) -> list[tuple[str, str, str]]:
    """The per-payload quantities the co-design's rows carry (speed is optional)."""
    return [column for column in _PAYLOAD_COLUMNS if all(column[0] in row for row in record.payloads)]


def _payload_figure(record: dict) -> str:
    """Each per-payload quantity against payload, one panel each, every compared design in each panel."""
    columns = _columns(record)
    figure, axes = new_figure(7.5, 2.6 * -(-len(columns) // 2))
    figure.delaxes(axes)
    panels = figure.subplots(-(-len(columns) // 2), 2, squeeze=False).ravel()
    for ax, (key, label, _) in zip(panels, columns):
        ax.grid(True, alpha=0.3)
        for series, name, style in _COMPARED:
            shown = [r for r in getattr(record, series) or () if r.get(key) is not None]
            if shown:
                ax.plot([r["payload"] for r in shown], [r[key] for r in shown], style, label=name)
        ax.set_ylabel(label)
        ax.set_xlabel("payload [kg]")
    for ax in panels[len(columns):]:
        ax.set_visible(False)
    panels[0].legend(fontsize=8)
    return figure_svg(figure)


def _payload_table(result: dict, at: str, key: str, caption: str) -> Table:
    """The rows ``key`` of the co-design record at pointer ``at`` of ``result``, one per payload."""
    record = resolve(result, at) if at else result
    columns = _columns(record)
    rows = [[number(result, at + pointer(key, i, "payload"), "{:g}"),
             *(number(result, at + pointer(key, i, name), fmt) for name, _, fmt in columns),
             text("verified" if row["verified"] else "NOT VERIFIED")] for i, row in enumerate(getattr(record, key))]
    return Table(["payload [kg]", *(label for _, label, _ in columns), "simulator"], rows, caption)


def _co_design_parts(result: dict, at: str) -> tuple[Figure, Section]:
    """The figure and section of the co-design record at JSON pointer ``at`` of ``result`` ("" for the root):
    the design, the objective against the paper's (and the best grid design's), a table per compared design
    (each payload's verification in its last column), the sensitivities."""
    record = resolve(result, at) if at else result
    design: dict[str, Any] = record.design
    objectives = [[text("co-designed"), number(result, at + "/objective", "{:.4f}")],
                  [text("paper's design"), number(result, at + "/baseline_objective", "{:.4f}")]]
    if record.best_grid_objective is not None:
        objectives.append([text("best grid design"), number(result, at + "/best_grid_objective", "{:.4f}")])
    objectives.append([text("improvement [%]"), number(result, at + "/improvement", "{:.2f}", scale=100.0)])
    blocks: list[Block] = [
        Table(["parameter", "value"], [[text(name), number(result, at + pointer("design", name), "{:.6g}")]
                                       for name in design], "The co-designed parameters"),
        Table(["", f"{record.objective_kind} TCOT_min"], objectives, "The objective")]
    blocks += [_payload_table(result, at, key, f"The {name} robot at each payload" if key == "payloads" else
                              f"The {name} at each payload") for key, name, _ in _COMPARED if getattr(record, key)]
    if record.robustness is not None:
        blocks.append(_co_design_margins(result, at, record))
    if record.sensitivities:
        blocks.append(Table(["parameter", "d objective / d parameter"], [
            [text(name), number(result, at + pointer("sensitivities", name), "{:.4g}")]
            for name in record.sensitivities], "Sensitivities of the objective at the co-design"))
    figure = Figure("co_design_payloads", "TCOT_min, speed, A, f and spectral radius against payload, the compared "
                                          "designs side by side", _payload_figure(record))
    return figure, Section("The co-designed robot", blocks)


def _co_design_margins(result: dict, at: str, record: CoDesignRecord) -> Table:
    """The co-designed and the paper's design's measured gaits side by side, payload by payload."""
    columns = _margin_columns(record.robustness["settings"])
    sides = (("co_designed", "co-designed"), ("paper_design", "paper's design"))  # result.json's key, the name
    measured = sorted((row["payload"], k, i) for k, (key, _) in enumerate(sides)
                      for i, row in enumerate(record.robustness[key]))
    rows = []
    for _, k, i in measured:
        key, name = sides[k]
        row_at = at + pointer("robustness", key, i)
        rows.append([number(result, row_at + "/payload", "{:g}"), text(name),
                     number(result, row_at + "/tcot", "{:.4f}"),
                     *(number(result, row_at + pointer(column), fmt) for column, _, fmt in columns)])
    return Table(["payload [kg]", "design", "TCOT_min", *(header for _, header, _ in columns)], rows,
                 "Margins of the co-designed robot's gaits against the paper's design's (success, the torque held "
                 "fixed)")


def co_design_page(result: CoDesignRecord) -> Content:
    """The solve's TCOT figure, the comparison figure and the section (:func:`_co_design_parts` of the record)."""
    figure, section = _co_design_parts(result, "")
    return Content("Co-design", [Figure("co_design_tcot", "TCOT_min per payload at the paper's and at the "
                                        "co-designed design (open bars: not verified)"), figure], [section])
