"""Pages of one gait and its neighbours: ``orbit``, ``floquet`` (its multipliers checked) and ``continuation``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cargo_opt.report.branch_summary import direction_line, event_table, piece_table
from cargo_opt.report.orbit_summary import GaitRecord, OrbitRecord, limit_lines, status_text
from cargo_opt.report.page.model import Block, Content, Figure, Items, Section, Table, number, pointer, text
from cargo_opt.report.records import ResultRecord

if TYPE_CHECKING:
    from cargo_opt.problems.continuation_solve import ContinuationRecord
    from cargo_opt.problems.floquet_solve import FloquetRecord


def _gait_blocks(record: ResultRecord, gait: GaitRecord, at: str, full: bool) -> list[Block]:
    """Status, mode sequence and stability verdict of the gait at pointer ``at`` of ``record`` (``""``: the
    record itself); with ``full`` also its multipliers, exact metrics and the robot's named limits."""
    blocks: list[Block] = [f"Status: {status_text(gait.status, gait.message)}."]
    if gait.period is not None:
        blocks.append(f"Mode sequence over one period of {gait.period:.6g} s from the section at "
                      f"t = {gait.t_section:.6g} s: `{gait.sequence.description}`.")
    if gait.verdict is not None:
        blocks.append(f"Stability (information, not a check): {gait.verdict}.")
    if not full:
        return blocks
    if gait.multipliers:
        blocks.append(Table(["multiplier", "real", "imag", "modulus", "kind"], [
            [text(f"μ{i + 1}"), number(record, f"{at}/multipliers/{i}/real", "{:+.6f}"),
             number(record, f"{at}/multipliers/{i}/imag", "{:+.6f}"),
             number(record, f"{at}/multipliers/{i}/modulus", "{:.6f}"), text(m.kind)]
            for i, m in enumerate(gait.multipliers)], "Floquet multipliers (eigenvalues of the monodromy)"))
    if gait.metrics:
        blocks.append(Table(["quantity", "value", "unit"], [
            [text(name), number(record, at + pointer("metrics", name), "{:.6g}"),
             text(gait.metric_units.get(name) or "")]
            for name in gait.metrics], "Exact per-period metrics of the orbit"))
        blocks.append(Items(limit_lines(gait.metrics, gait.limits)))
    return blocks


def orbit_page(record: OrbitRecord) -> Content:
    """The orbit over one period, its multipliers, then the gait's numbers."""
    return Content("Periodic orbit", [Figure("orbit", "The periodic orbit over one period"),
                                      Figure("multipliers", "Floquet multipliers and the unit circle")],
                   [Section("The gait", _gait_blocks(record, record, "", full=True))])


def _section_rows(record: FloquetRecord) -> list[Block]:
    """The multipliers with the section moved, and the checks that were not run."""
    floquet = record.floquet
    blocks: list[Block] = []
    moved = floquet.get("sections", {}).get("results", [])
    if moved:
        base = "/floquet/sections/results"
        blocks.append(Table(["offset [periods]", "t_section [s]", "status", "largest change of a multiplier"], [
            [number(record, f"{base}/{i}/offset", "{:g}"), number(record, f"{base}/{i}/t_section", "{:.6g}"),
             text(r["status"]), number(record, f"{base}/{i}/distance", "{:.2e}")] for i, r in enumerate(moved)],
            "Multipliers with the section moved"))
    blocks += [f"The {name.replace('_', ' ')} check was not run: {why}."
               for name, why in floquet.get("skipped", {}).items()]
    return blocks


def floquet_page(record: FloquetRecord) -> Content:
    """The orbit, every set of multipliers and the long simulation's convergence; the gait; the checks' numbers."""
    return Content("Floquet analysis", [
        Figure("orbit", "The periodic orbit over one period"),
        Figure("multipliers", "Floquet multipliers: saltation matrices, finite differences, moved sections"),
        Figure("convergence", "A long simulation from standstill approaching the orbit")], [
        Section("The gait", _gait_blocks(record, record, "", full=True)),
        Section("Independent checks of the multipliers", _section_rows(record))])


def continuation_page(record: ContinuationRecord) -> Content:
    """The bifurcation diagram and the multipliers along the branch; the starting gait, the events, the pieces."""
    parameter, unit, directions = record.parameter, record.unit, record.directions
    sections = [Section("The starting gait", _gait_blocks(record, record.start_gait, "/start_gait", full=False))]
    if directions:
        events = event_table(record)
        sections += [
            Section("", ["Directions (a branch that ends before its target is a result, not a failure):",
                         Items([direction_line(d, unit) for d in directions])]),
            Section("What happens along the branch", [events] if events.rows else [
                "Nothing: no stability change, fold, mode-sequence change or end between the points."]),
            Section(f"Pieces of the branch ({parameter}" + (f" [{unit}])" if unit else ")"), [piece_table(record)])]
    return Content(f"Continuation in {parameter}", [
        Figure("bifurcation", f"Speed and TCOT against {parameter}"),
        Figure("branch_moduli", "Non-trivial multipliers along the branch"),
        Figure("branch_multipliers", "Floquet multipliers along the branch in the complex plane")], sections)
