"""Page of the ``robustness`` kind: the gait, its margins with their limiting conditions, its sensitivity norm and
its hops to failure on rough ground (the record:
:class:`~cargo_opt.models.cargo.kinds.robustness_solve.RobustnessRecord`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cargo_opt.models.cargo.robustness.range_parameters import RANGES
from cargo_opt.models.cargo.robustness.text import MEASURES, confirmed_text, limits_text
from cargo_opt.report.page.model import Content, Figure, Section, Table, number, pointer, text

if TYPE_CHECKING:
    from cargo_opt.models.cargo.kinds.robustness_solve import RobustnessRecord

#: The measures that are ranges (an interval per verdict); the others are largest disturbances (a size).
RANGE_KEYS = tuple(key for key, _ in RANGES.values())


def _gait_table(record: RobustnessRecord) -> Table:
    gait = record.gait
    rows = [[text(f"{name} [{unit}]"), number(record, pointer("gait", "actuation", name), "{:.5g}")]
            for name, unit in (("amplitude", "N m"), ("frequency", "Hz")) if name in gait["actuation"]]
    rows += [[text(label), number(record, pointer("gait", key), fmt, scale)] for key, label, fmt, scale in (
        ("payload_mass", "payload [kg]", "{:g}", 1.0), ("tcot", "TCOT", "{:.4f}", 1.0),
        ("speed", "speed [m/s]", "{:.4f}", 1.0), ("hop_height", "hop height [mm]", "{:.3f}", 1e3),
        ("period", "period [s]", "{:.4f}", 1.0), ("spectral_radius", "spectral radius", "{:.4f}", 1.0))]
    return Table(["quantity", "value"], rows, "The gait measured")


def _ranges_table(record: RobustnessRecord) -> Table:
    rows = []
    for key in RANGE_KEYS:
        measure = getattr(record, key)
        rows.append([text(key), text(measure["unit"]), number(record, pointer(key, "nominal"), "{:.5g}"),
                     *(number(record, pointer(key, verdict, end), "{:.5g}") for verdict in ("success", "hopping")
                       for end in (0, 1)),
                     text(limits_text(measure, "success")), text(limits_text(measure, "hopping")),
                     text(confirmed_text(measure))])
    return Table(["range", "unit", "the gait's value", "success lo", "success hi", "hopping lo", "hopping hi",
                  "limit (success)", "limit (hopping)", "confirmed by runs"], rows,
                 "Parameter ranges by continuation of the gait's orbit, the torque held fixed")


def _disturbances_table(record: RobustnessRecord) -> Table:
    rows = [[text(key), text(getattr(record, key)["unit"]),
             *(number(record, pointer(key, verdict), "{:.4g}") for verdict in ("success", "hopping")),
             text(limits_text(getattr(record, key), "success")), text(limits_text(getattr(record, key), "hopping")),
             text(confirmed_text(getattr(record, key)))] for key in MEASURES if key not in RANGE_KEYS]
    runs = record.disturbance_runs
    return Table(["disturbance", "unit", "success", "hopping", "limit (success)", "limit (hopping)",
                  "confirmed by runs"], rows,
                 f"Largest disturbances survived, at the apex of the first flight of cycle {runs['cycle']} of a run "
                 f"started on the gait, {runs['cycles_after']} cycles after it")


def _norm_table(record: RobustnessRecord) -> Table:
    norm = record.gait_sensitivity_norm
    rows = [[text(f"{name} [{unit}]"), number(record, pointer("gait_sensitivity_norm", "norms", name), "{:.5g}"),
             number(record, pointer("gait_sensitivity_norm", "simulated", "norms", name), "{:.5g}")]
            for name, unit in norm["units"].items()]
    return Table(["indicator", "stride map", "simulated steps"], rows,
                 f"Gait sensitivity norm for a step of the ground, summed over {norm['cycles']} steps")


def _rough_table(record: RobustnessRecord) -> Table:
    rows = []
    for i, rough in enumerate(record.rough_ground):
        scale = 1e3 if rough["unit"] == "m" else 1.0
        at = pointer("rough_ground", i)
        rows.append([text(f"{rough['kind']} [{'mm' if scale == 1e3 else rough['unit']}]"),
                     number(record, at + "/sigma", "{:g}", scale), number(record, at + "/chain/mfpt", "{:.4g}"),
                     number(record, at + "/chain/system_mfpt", "{:.4g}"),
                     number(record, at + "/monte_carlo/mfpt", "{:.4g}"),
                     number(record, at + "/monte_carlo/ci95/0", "{:.4g}"),
                     number(record, at + "/monte_carlo/ci95/1", "{:.4g}"),
                     number(record, at + "/monte_carlo/runs", "{:d}"),
                     text({True: "yes", False: "no", None: "-"}[rough.get("chain_within_ci")])])
    return Table(["ground", "σ", "chain: from the gait", "chain: 1/(1 - λ)", "Monte Carlo mean", "95 % lo",
                  "95 % hi", "runs", "chain inside"], rows, "Mean hops to failure on rough ground")


def robustness_page(record: RobustnessRecord) -> Content:
    """The margins' figure and tables, the sensitivity norm, and with rough ground its figure and table."""
    if record.gait is None:
        return Content("Robustness of a gait", (), [Section("No gait", [record.failure])])
    gait = record.gait
    figures = [Figure("robustness_margins", "Each margin with the torque held fixed: hopping (light) and success "
                                            "(solid), the gait's value of a range as a black line")]
    sections = [
        Section("The gait", [f"The robustness of {gait['source']} (mode sequence: {gait['sequence']}). "
                             "**success**: the paper's four conditions still hold; **hopping**: the robot still "
                             "hops forward.", _gait_table(record)]),
        Section("Margins", [_ranges_table(record), _disturbances_table(record)]),
        Section("Gait sensitivity norm", [_norm_table(record)])]
    if record.rough_ground:
        figures.append(Figure("first_passage", "Mean hops to failure against σ: the Markov chain on the stride map "
                                               "and Monte Carlo's mean with its 95 % interval"))
        sections.append(Section("Rough ground", [_rough_table(record)]))
    return Content("Robustness of a gait", figures, sections)
