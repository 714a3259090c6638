"""Settings declared once: one definition of a bounded number, and option rows that the dataclasses, the problem
files and the command line all read (issue 21, item 4)."""

import argparse
import dataclasses

import pytest

from cargo_opt.analysis.gait_checks import LONG_SIMULATION_SETTINGS, LongSimulation
from cargo_opt.cli_options import bounded, count, number
from cargo_opt.hybrid.continuation_options import CONTINUATION_SETTINGS, ContinuationOptions
from cargo_opt.hybrid.shooting import SHOOTING_SETTINGS, ShootingOptions
from cargo_opt.models.cargo.kinds.keys import PROTOCOL
from cargo_opt.models.cargo.kinds.min_tcot import OPTIMISATION
from cargo_opt.models.cargo.paper.protocol import PROTOCOL_SETTINGS, Protocol
from cargo_opt.optimisation.options import OPTION_TABLE, MinTcotOptions
from cargo_opt.problems.continuation import CONTINUATION
from cargo_opt.problems.errors import ProblemError
from cargo_opt.problems.floquet import LONG_SIMULATION
from cargo_opt.problems.limits import MAX_LONG_SIMULATION_CYCLES
from cargo_opt.problems.orbit import SHOOTING
from cargo_opt.problems.schema import Cursor, Number
from cargo_opt.problems.yaml_reader import parse_document
from cargo_opt.settings import Bounds, OutOfBounds, defaults

TABLES = [(OPTION_TABLE, MinTcotOptions), (SHOOTING_SETTINGS, ShootingOptions),
          (CONTINUATION_SETTINGS, ContinuationOptions), (PROTOCOL_SETTINGS, Protocol),
          (LONG_SIMULATION_SETTINGS, LongSimulation)]
SECTIONS = [(OPTIMISATION, OPTION_TABLE, MinTcotOptions), (SHOOTING, SHOOTING_SETTINGS, ShootingOptions),
            (CONTINUATION, CONTINUATION_SETTINGS, ContinuationOptions), (PROTOCOL, PROTOCOL_SETTINGS, Protocol)]


@pytest.mark.parametrize("bounds, value, message", [
    (Bounds(low=0.0, low_open=True, unit="Hz"), 0.0, "expected a number in (0, inf) Hz, got 0"),
    (Bounds(low=1, high=100, integer=True), 2.5, "expected an integer in [1, 100], got 2.5"),
    (Bounds(low=1, high=100, integer=True), 101, "expected an integer in [1, 100], got 101"),
    (Bounds(unit="rad"), float("inf"), "expected a number [rad], got inf"),
    (Bounds(high=1.0, high_open=True), True, "expected a number in (-inf, 1), got True"),
])
def test_one_message_for_a_number_out_of_bounds(bounds, value, message):
    with pytest.raises(OutOfBounds) as raised:
        bounds.read(value)
    assert str(raised.value) == message


def test_the_problem_files_the_option_rows_and_the_command_line_say_the_same():
    bounds = Bounds(low=0.0, low_open=True, unit="Hz")
    document = parse_document("f: 0\n", "t.yaml")
    with pytest.raises(ProblemError, match=r"^t.yaml:1: f: expected a number in \(0, inf\) Hz, got 0$"):
        Number(**dataclasses.asdict(bounds)).check(0, Cursor(document, ("f",)))
    with pytest.raises(argparse.ArgumentTypeError, match=r"^expected a number in \(0, inf\) Hz, got '0'$"):
        bounded(bounds)("0")
    with pytest.raises(ValueError, match=r"^frequency_half_width: expected a number in \(0, inf\) Hz, got 0$"):
        MinTcotOptions(frequency_half_width=0)
    assert count(5)("5") == 5 and number("m")("0") == 0.0
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected an integer in \[1, 5\], got '2.5'"):
        count(5)("2.5")


@pytest.mark.parametrize("table, options", TABLES, ids=lambda t: getattr(t, "__name__", ""))
def test_every_row_is_checked_by_its_dataclass(table, options):
    for name, row in table.items():
        bad = "no such choice" if row.choices else row.bounds.low - 1
        with pytest.raises(ValueError, match=f"^{name}: expected"):
            dataclasses.replace(options(), **{name: bad})


@pytest.mark.parametrize("section, table, options", SECTIONS, ids=lambda t: getattr(t, "__name__", ""))
def test_problem_file_keys_take_the_rows_and_the_dataclass_defaults(section, table, options):
    fields = defaults(options)
    by_key = {row.key or name: name for name, row in table.items()}
    for key, spec in section.keys.items():
        name = by_key[key]
        assert spec.doc == table[name].description
        assert spec.default == fields[name]
    assert options(**{by_key[key]: value for key, value in section.check({}, None).items()}) == options()


def test_the_long_simulation_keys_are_its_switch_and_the_rows_of_its_settings():
    """The floquet kind's ``long_simulation:`` section: ``enabled``, then every setting of LongSimulation with its
    row's meaning, the dataclass's default, the periods capped by the input limit."""
    keys = dict(LONG_SIMULATION.keys)
    assert keys.pop("enabled").default is True
    assert list(keys) == list(LONG_SIMULATION_SETTINGS)
    assert all(keys[name].doc == row.description for name, row in LONG_SIMULATION_SETTINGS.items())
    values = LONG_SIMULATION.check({}, None)
    assert LongSimulation(**{name: values[name] for name in keys}) == LongSimulation()
    assert keys["cycles"].spec.high == MAX_LONG_SIMULATION_CYCLES


def test_a_commands_problem_is_validated_as_a_file_and_names_the_option(tmp_path):
    from cargo_opt.problems.loader import command_problem, load_problem

    file = tmp_path / "run.yaml"
    file.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.62\n"
                    "protocol: {cycles: 8, analysed: 4}\n")
    problem = command_problem("cargo-opt simulate", "simulation",
                              {"payload": 100, "amplitude": 18, "frequency": 2.62,
                               "protocol": {"cycles": 8, "analysed": 4}}, {("protocol", "analysed"): "--analysed"})
    assert problem.data == load_problem(file).data
    with pytest.raises(ProblemError, match=r"^--analysed: expected at most cycles = 8, got 9$"):
        command_problem("cargo-opt simulate", "simulation", {"payload": 100, "amplitude": 18, "frequency": 2.62,
                                                             "protocol": {"cycles": 8, "analysed": 9}},
                        {("protocol", "analysed"): "--analysed"})
    with pytest.raises(ProblemError, match=r"^protocol.rtol: expected a number in \(0, inf\), got 0$"):
        command_problem("cargo-opt simulate", "simulation", {"payload": 100, "amplitude": 18, "frequency": 2.62,
                                                             "protocol": {"rtol": 0}}, {})
