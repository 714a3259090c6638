"""Outputs of the minimum-TCOT optimum: the Fig. 9-style figure, the CSV/JSON table, text and report lines.

Every row carries its simulator verdict: an optimum that the long run from
standstill did not confirm is marked ``NOT VERIFIED`` in the printed table, ``verified =
False`` in the CSV, and drawn as an open marker in the figure, so that it is
never read as if it held. Whether the paper's 50-cycle protocol also passes
is the column ``paper protocol`` (``protocol_passes`` in the CSV).
"""

from __future__ import annotations

from pathlib import Path
from collections.abc import Sequence

from cargo_opt.models.cargo.parameters import CargoParameters
from cargo_opt.report.figures import new_figure, save_figure
from cargo_opt.report.page.model import Table, number, pointer, resolve, text
from cargo_opt.report.tables import text_table, write_csv

#: Table columns: (record key, header, unit, format).
COLUMNS = (
    ("payload_mass", "payload", "kg", "{:g}"),
    ("tcot", "TCOT_min", "-", "{:.4f}"),
    ("cot_mech", "COT_mech", "-", "{:.4f}"),
    ("speed", "speed", "m/s", "{:.4f}"),
    ("amplitude", "A", "N m", "{:.2f}"),
    ("frequency", "f", "Hz", "{:.4f}"),
    ("f_nat", "f_nat", "Hz", "{:.4f}"),
    ("hop_height", "hop", "mm", "{:.3f}"),
    ("cyclic_deviation", "D_c", "rad", "{:.2e}"),
    ("spectral_radius", "rho", "-", "{:.3f}"),
)
#: Units of an optimum's quantities as stored (SI: the hop height in m; "" for ratios), for result.json.
OPTIMUM_UNITS = {**{key: "m" if key == "hop_height" else "" if unit == "-" else unit for key, _, unit, _ in COLUMNS},
                 "mean_abs_current": "A", "max_motor_speed": "rad/s", "max_hip_deflection": "rad",
                 "min_hop_height": "m", "tcot_gap": ""}
#: The units of a robust gait's record (its scenarios' rows have ``tcot``, ``speed`` and ``hop_height`` too).
ROBUST_UNITS = {"payload_mass": "kg", "hop_margin": "m", "amplitude": "N m", "frequency": "Hz", "tcot": "",
                "objective": "", "nominal_tcot": "", "price_of_robustness": "", "max_spectral_radius": "",
                "speed": "m/s", "hop_height": "m", "spectral_radius": ""}
#: Extra CSV columns beyond the table's.
CSV_EXTRA = ("status", "verified", "protocol_passes", "verification_cycles", "stable", "within_margin",
             "mean_abs_current", "max_motor_speed",
             "max_hip_deflection", "duty_factor", "min_hop_height", "tcot_gap", "at_sequence_boundary")


def _verdict(record: dict) -> str:
    if record.get("verified"):
        return "verified" + ("" if record.get("within_margin") else " (outside the stability margin)")
    if record.get("optimal"):
        return "NOT VERIFIED"
    return record.get("status", "failed")


def _protocol(record: dict) -> str:
    """The paper's 50-cycle filter (verification (a)), reported apart from the verdict (b)."""
    if record.get("protocol_passes") is None:
        return "-"
    return "passes" if record["protocol_passes"] else "fails"


def _active(record: dict) -> str:
    if not record.get("optimal"):
        return "-"
    names = [a["name"].split(" (")[0] for a in record.get("active_constraints") or []]
    return ", ".join(dict.fromkeys(names)) or "-"


def optimum_table(data: dict, at: Sequence[str]) -> Table:
    """One row per optimum at the JSON Pointers ``at`` of ``data`` (result.json): the columns, the verdict
    and the active constraints."""
    headers = [f"{header} [{unit}]" if unit != "-" else header for _, header, unit, _ in COLUMNS]
    rows = []
    for base in at:
        record = resolve(data, base)
        rows.append([number(data, f"{base}/{key}", fmt, 1e3 if key == "hop_height" else 1.0)
                     for key, _, _, fmt in COLUMNS] + [text(_verdict(record)), text(_protocol(record)),
                                                        text(_active(record))])
    return Table(headers + ["simulator", "paper protocol", "active constraints"], rows)


def summary_text(records: Sequence[dict], indent: str = "  ") -> str:
    table = optimum_table({"rows": list(records)}, [pointer("rows", i) for i in range(len(records))])
    return text_table(table.headers, table.plain_rows(), indent)


def search_text(record: dict, indent: str = "  ") -> str:
    """Where the gait finder's answer started, how many starts it tried, and every branch it found (a line each)."""
    start = record.get("start") or {}
    starts = (record.get("search") or {}).get("starts") or []
    lines = [f"{indent}gait finder: {len(starts)} starts tried; the answer's: "
             f"{start.get('label') or start.get('kind') or 'none'}"]
    for branch in record.get("branches") or []:
        what = (f"{branch['direction']} gait, not optimised" if not branch.get("optimised")
                else branch.get("status") or "-")
        lines.append(f"{indent * 2}branch: TCOT {branch['tcot']:.5f}, A {branch.get('amplitude') or 0:.2f} N m, "
                     f"f {branch.get('frequency') or 0:.4f} Hz, rho {branch.get('spectral_radius') or 0:.3f}: {what}")
    return "\n".join(lines)


def sensitivity_text(record: dict, indent: str = "  ") -> str:
    """The optimum's sensitivities, one line per parameter θ: dTCOT_min/dθ, dA*/dθ, df*/dθ with units."""
    units = {row["name"]: row["unit"] for row in CargoParameters.describe()}
    lines = [f"{indent}sensitivities of the optimum (active set: "
             f"{', '.join(record['sensitivity_analysis']['active_set']) or 'none'}):"]
    for name, value in record["sensitivities"].items():
        per = f" per {units.get(name, '-')}" if units.get(name, "-") != "-" else ""
        parts = [f"dTCOT_min/d{name} = {value:.6g}{per}"]
        for key, label, unit in (("amplitude_sensitivities", "dA", "N m"), ("frequency_sensitivities", "df", "Hz")):
            if record.get(key):
                parts.append(f"{label}/d{name} = {record[key][name]:.6g} {unit}{per}")
        lines.append(indent * 2 + ", ".join(parts))
    lines += [indent * 2 + "note: " + note for note in record["sensitivity_analysis"]["notes"]]
    return "\n".join(lines)


def write_table_csv(records: Sequence[dict], path: Path) -> Path:
    """One row per payload at full precision (SI units; hop height in m)."""
    keys = [key for key, *_ in COLUMNS] + list(CSV_EXTRA)
    return write_csv(path, keys, [["" if r.get(k) is None else r.get(k) for k in keys] for r in records])


def plot_payload_sweep(records: Sequence[dict], directory: Path, formats: Sequence[str],
                       stem: str = "min_tcot_payload") -> tuple[Path, ...]:
    """Fig. 9 style: TCOT_min (and COT_mech), speed, A and f (with f_nat) against payload.

    Filled markers: verified optima; open markers: optima the simulator did not confirm.
    """
    figure, axes = new_figure(7.5, 6.5)
    figure.delaxes(axes)
    grid = figure.subplots(2, 2, sharex=True)
    panels = [(grid[0, 0], ("tcot", "cot_mech"), "TCOT_min, COT_mech [-]"),
              (grid[0, 1], ("speed",), "speed [m/s]"),
              (grid[1, 0], ("amplitude",), "A_hip [N m]"),
              (grid[1, 1], ("frequency", "f_nat"), "f_hip, f_nat (Eq. 17) [Hz]")]
    optimal = [r for r in records if r.get("optimal")]
    for ax, keys, label in panels:
        ax.grid(True, alpha=0.3)
        for key, style in zip(keys, ("o-", "s--")):
            data = [r for r in (optimal if key != "f_nat" else records) if r.get(key) is not None]
            xs = [r["payload_mass"] for r in data]
            line, = ax.plot(xs, [r[key] for r in data], style[1:], label=key, alpha=0.7)
            if key != "f_nat":
                for flag, face in ((True, line.get_color()), (False, "none")):
                    pts = [r for r in data if bool(r.get("verified")) == flag]
                    ax.plot([r["payload_mass"] for r in pts], [r[key] for r in pts], style[0], color=line.get_color(),
                            markerfacecolor=face, linestyle="none")
        ax.set_ylabel(label)
        if len(keys) > 1:
            ax.legend(fontsize=8)
    for ax in grid[1]:
        ax.set_xlabel("payload [kg]")
    figure.suptitle("Minimum-TCOT gaits by optimisation (open markers: not verified by simulation)", fontsize=10)
    return save_figure(figure, directory / stem, formats)


def robust_text(record: dict, indent: str = "  ") -> str:
    """A robust gait (:meth:`~cargo_opt.optimisation.scenarios.RobustResult.as_dict`) in brief: the shared torque,
    the price of robustness, and one line per scenario (its conditions, TCOT, ρ, hop, verdict)."""
    lines = [f"{indent}robust gait at {record['payload_mass']:g} kg ({record['objective_kind']} TCOT, hop margin "
             f"{record['hop_margin'] * 1e3:g} mm): {record['status']}"]
    if record["tcot"] is not None:
        lines.append(f"{indent}A = {record['amplitude']:.4f} N m, f = {record['frequency']:.4f} Hz; nominal TCOT "
                     f"{record['tcot']:.5f} against {record['nominal_tcot']:.5f} for the nominal optimum "
                     f"(price of robustness {100 * record['price_of_robustness']:+.2f} %)")
    rows = []
    for s in record["scenarios"]:
        hop = s["hop_height"]
        rows.append([", ".join(f"{k} {v:g}" for k, v in s["conditions"].items()), f"{s['tcot']:.5f}",
                     f"{s['spectral_radius']:.3f}", "-" if hop is None else f"{hop * 1e3:.3f}",
                     "verified" if s["verified"] else "NOT verified"])
    if rows:
        lines.append(text_table(["scenario", "TCOT", "rho", "hop [mm]", "simulation"], rows, indent))
    lines.append(f"{indent}{record['message']}")
    return "\n".join(lines)
