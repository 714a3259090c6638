"""Pages of the protocol's kinds: ``simulation`` (one run), ``running_map`` (a grid of runs, Figs. 5-7) and
``natural_frequency`` (the standing robot against payload, Fig. 8)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from cargo_opt.models.cargo.paper.natural_frequency import COLUMNS, NaturalFrequencyRecord
from cargo_opt.models.cargo.paper.natural_frequency_figures import cell
from cargo_opt.report.page.model import Content, Figure, Items, Section, Table, number, pointer, text
from cargo_opt.models.cargo.paper.running_map_figures import class_table, summary_lines

if TYPE_CHECKING:
    from cargo_opt.models.cargo.kinds.running_map_solve import RunningMapRecord
    from cargo_opt.models.cargo.kinds.simulation_solve import SimulationRecord

#: Summary entries of a run that are words, not numbers (told in the paragraph above the table).
_WORDS = ("classification", "reason")


def simulation_page(record: SimulationRecord) -> Content:
    """The run's figures and animation, its classification and its summary metrics."""
    run, protocol, units = record.run, record.protocol, record.units()["run"]
    table = Table(["quantity", "value", "unit"], [
        [text(f.name), number(record, pointer("run", f.name), "{:.4g}"), text(units.get(f.name) or "")]
        for f in dataclasses.fields(run) if f.name not in _WORDS], "Summary metrics of the analysed cycles")
    return Content("Simulation", [
        Figure("phase_plot", "Phase plots of the analysed cycles (cf. Fig. 4)"),
        Figure("com_path", "COM path and foot clearance (cf. Fig. 12)"),
        Figure("time_series", "Time series of the run"),
        Figure("run", "The robot, animated over the last cycles")], [
        Section("The run", [
            f"The paper's running protocol at {run.payload_mass:g} kg, A = {run.amplitude:g} N m, "
            f"f = {run.frequency:g} Hz, {protocol['cycles']} torque cycles from rest (the last "
            f"{protocol['analysed']} analysed): **{run.classification.replace('_', ' ')}** ({run.reason}).",
            table,
            "Per-step metrics: [steps.csv](steps.csv); per-cycle metrics: [cycles.csv](cycles.csv)."
            + (" Animation: [run.gif](run.gif)." if record.animated_cycles > 0 else "")])])


def running_map_page(record: RunningMapRecord) -> Content:
    """The motion patterns, TCOT and speed over the grid; the runs per pattern and the paper's numbers."""
    protocol, grid = record.protocol, record.grid
    return Content("Running map", [
        Figure("patterns", "Motion pattern of every run over hip torque amplitude and frequency (cf. Fig. 5)"),
        Figure("tcot", "TCOT of the successful runs (cf. Fig. 6A)"),
        Figure("speed", "Speed of the successful runs (cf. Fig. 7A)")], [
        Section("The map", [
            f"The paper's running protocol ({protocol['cycles']} torque cycles from rest, the last "
            f"{protocol['analysed']} analysed) at every hip torque amplitude and frequency of the grid "
            f"({len(grid.amplitudes)} × {len(grid.frequencies)} runs), payload {record.payload_mass:g} kg.",
            class_table(record), Items(summary_lines(record.summary))])])


def natural_frequency_page(record: NaturalFrequencyRecord) -> Content:
    """The Fig. 8-style figure; the table per payload and what each column is."""
    table = Table([f"{c.name} [{c.unit}]" for c in COLUMNS], [
        [number(record, pointer("rows", i, c.name), lambda v, unit=c.unit: cell(v, unit), missing="unstable")
         for c in COLUMNS] for i in range(len(record.rows))])
    return Content("Natural frequency against payload", [
        Figure("natural_frequency", "Natural frequency of the standing robot against payload (cf. Fig. 8)")], [
        Section("The natural frequencies", [
            "Natural frequency of the standing robot for each payload: Eq. 17 of the paper, with the inertia "
            "taken about the hip, and the full model linearised about its static equilibrium in rolling contact "
            "(which includes the motor inertia), and the simulated passive swing the paper uses.",
            table, Items([f"**{c.name}** [{c.unit}]: {c.description}" for c in COLUMNS])])])
