"""Pages of the minimum-TCOT kinds: ``min_tcot`` (one payload) and ``payload_sweep`` (Fig. 9 by optimisation)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cargo_opt.models.cargo.kinds.min_tcot_report import optimum_table
from cargo_opt.report.page.model import Content, Figure, Section, Table, number, pointer, text

if TYPE_CHECKING:
    from cargo_opt.models.cargo.kinds.min_tcot_solve import MinTcotRecord, PayloadSweepRecord


def min_tcot_page(record: MinTcotRecord) -> Content:
    """The optimum's row and IPOPT's and the simulator's message; with scenarios, the robust gait first."""
    sections = [Section("The optimum" if record.robust is None else "The nominal optimum",
                        [optimum_table(record, ["/optimum"]), record.optimum["message"]])]
    if record.robust is not None:
        sections.insert(0, _robust_section(record))
    return Content("Minimum-TCOT gait" if record.robust is None else "Robust minimum-TCOT gait", (), sections)


def _robust_section(record: MinTcotRecord) -> Section:
    """The robust gait's torque, its nominal TCOT against the nominal optimum's, and a row per scenario."""
    robust = record.robust
    summary = Table(["", "value"], [
        [text("A [N m]"), number(record, "/robust/amplitude", "{:.4f}")],
        [text("f [Hz]"), number(record, "/robust/frequency", "{:.4f}")],
        [text("TCOT at the nominal conditions"), number(record, "/robust/tcot", "{:.5f}")],
        [text("TCOT of the nominal optimum"), number(record, "/robust/nominal_tcot", "{:.5f}")],
        [text("price of robustness [%]"), number(record, "/robust/price_of_robustness", "{:+.2f}", scale=100.0)],
        [text("hop margin [mm]"), number(record, "/robust/hop_margin", "{:g}", scale=1e3)]],
        f"One torque for every scenario ({robust['objective_kind']} TCOT minimised)")
    rows = [[text(", ".join(f"{name} {value:g}" for name, value in s["conditions"].items())),
             number(record, pointer("robust", "scenarios", i, "tcot"), "{:.5f}"),
             number(record, pointer("robust", "scenarios", i, "spectral_radius"), "{:.3f}"),
             number(record, pointer("robust", "scenarios", i, "hop_height"), "{:.3f}", scale=1e3),
             text("verified" if s["verified"] else "NOT verified")] for i, s in enumerate(robust["scenarios"])]
    scenarios = Table(["scenario", "TCOT", "rho", "hop [mm]", "simulation"], rows,
                      "Each scenario's gait at the shared torque (verified: a run from standstill settles onto it)")
    return Section("The robust gait", [summary, scenarios, robust["message"]])


def payload_sweep_page(record: PayloadSweepRecord) -> Content:
    """The Fig. 9-style figure, then one row per payload and the largest payload with a verified gait."""
    rows, largest = record.rows, record.largest_payload_with_verified_stable_gait
    conclusion = ("Largest payload with a verified, stable minimum-TCOT gait: "
                  + (f"**{largest:g} kg**." if largest is not None else "**none**."))
    return Content("Minimum-TCOT gaits against payload", [
        Figure("min_tcot_payload", "TCOT_min, COT_mech, speed, A and f against payload (open markers: not verified "
                                   "by simulation)")], [
        Section("The optimum at each payload", [
            f"Minimum-TCOT gaits by optimisation at {len(rows)} payloads ({record.computed} solved, "
            f"{record.reused} reused from the log).", conclusion,
            optimum_table(record, [pointer("rows", i) for i in range(len(rows))])])])
