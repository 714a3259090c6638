"""Robust minimum-TCOT gaits: one torque shared by the periodic orbits at several conditions, each verified."""

import json
from pathlib import Path

import numpy as np
import pytest

from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode
from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.options import ProtocolFilter
from cargo_opt.optimisation.scenarios import ScenarioOptions, robust_optimum

REPO = Path(__file__).resolve().parents[1]
NOMINAL = {"friction_coefficient": 0.28, "payload_mass": 100.0}
#: The re-solved orbit's hop against the NLP's bound [m]: IPOPT meets the row to its tolerance, and the orbit's
#: Newton re-solve moves the apex by far less than a micrometre.
HOP_TOLERANCE = 1e-6
FRICTION_AND_PAYLOAD = (("friction_coefficient", (0.25, 0.28, 0.31)), ("payload_mass", (95.0, 100.0, 105.0)))


def test_the_scenarios_are_the_product_of_the_lists_with_the_nominal_conditions_first():
    points = ScenarioOptions(FRICTION_AND_PAYLOAD).points(NOMINAL)
    assert points[0] == NOMINAL
    assert len(points) == 9  # the nominal point is one of the product's and is not repeated
    assert {(p["friction_coefficient"], p["payload_mass"]) for p in points} == {
        (f, m) for f in (0.25, 0.28, 0.31) for m in (95.0, 100.0, 105.0)}
    assert len(ScenarioOptions((("payload_mass", (90.0, 110.0)),)).points({"payload_mass": 100.0})) == 3


@pytest.mark.parametrize("values, objective, margin, message", [
    ((), "nominal", 0.0, "at least one parameter"),
    ((("payload_mass", ()),), "nominal", 0.0, "has no values"),
    ((("payload_mass", (95.0,)), ("payload_mass", (105.0,))), "nominal", 0.0, "named twice"),
    ((("payload_mass", (float("nan"),)),), "nominal", 0.0, "finite"),
    ((("payload_mass", (95.0,)),), "best", 0.0, "best"),
    ((("payload_mass", (95.0,)),), "nominal", -1e-3, "hop_margin"),
])
def test_bad_scenario_options_are_refused(values, objective, margin, message):
    with pytest.raises(ValueError, match=message):
        ScenarioOptions(values, objective, margin)


def test_a_scenario_over_the_torque_or_an_unknown_name_is_refused():
    model = cargo_model()
    with pytest.raises(ValueError, match="actuation"):
        ScenarioOptions((("amplitude", (10.0, 20.0)),)).check(model)
    with pytest.raises(ValueError, match="not a parameter"):
        ScenarioOptions((("leg_colour", (1.0,)),)).check(model)


@pytest.mark.heavy
def test_with_the_nominal_conditions_alone_the_robust_gait_is_the_nominal_optimum():
    """One scenario, the nominal one: the joint NLP is the one-gait NLP, so its optimum is the finder's."""
    model = cargo_model()
    options = MinTcotOptions()
    nominal = find_optimum(model, 100.0, MinTcotOptions(protocol_filter=ProtocolFilter.REPORT.value))
    robust = robust_optimum(model, 100.0, ScenarioOptions((("payload_mass", (100.0,)),)), options, nominal=nominal)
    assert robust.verified, robust.message
    assert len(robust.scenarios) == 1
    assert robust.tcot == pytest.approx(nominal.result.tcot, rel=1e-6)
    assert robust.actuation == pytest.approx(nominal.result.actuation, rel=1e-4)
    assert abs(robust.price_of_robustness) < 1e-6


@pytest.fixture(scope="module")
def robust_100kg():
    return robust_optimum(cargo_model(), 100.0, ScenarioOptions(FRICTION_AND_PAYLOAD), MinTcotOptions())


@pytest.mark.heavy
def test_the_robust_gait_over_friction_and_payload_holds_every_constraint_and_is_verified_in_every_scenario(
        robust_100kg):
    robust = robust_100kg
    assert robust.verified, robust.message
    assert len(robust.scenarios) == 9
    model = cargo_model()
    names = model.parameter_names
    for s in robust.scenarios:
        # one torque: every scenario's parameter vector carries the shared actuation exactly (to IPOPT's tolerance)
        for name, value in robust.actuation.items():
            assert s.p[names.index(name)] == pytest.approx(value, rel=1e-8, abs=1e-10)
        for name, value in s.conditions.items():
            assert s.p[names.index(name)] == value
        assert s.gait.metrics["hop_height"] >= 0.002 - HOP_TOLERANCE
        assert s.spectral_radius < 1
        assert s.verification.verified
    # the nominal gait's conditions are a subset of the constraints: robustness costs, never pays
    assert robust.tcot >= robust.nominal_tcot * (1 - 1e-6)
    assert robust.price_of_robustness == pytest.approx(robust.tcot / robust.nominal_tcot - 1)
    # the hop bound binds somewhere (why the nominal optimum is not robust)
    assert any(a["kind"] == "HOP_HEIGHT" for a in robust.active)


@pytest.mark.heavy
def test_minimising_the_worst_scenario_gives_a_worst_tcot_no_higher_than_the_nominal_objectives(robust_100kg):
    worst = robust_optimum(cargo_model(), 100.0, ScenarioOptions(FRICTION_AND_PAYLOAD, "worst"), MinTcotOptions(),
                           nominal=robust_100kg.nominal)
    assert worst.verified, worst.message
    assert worst.objective == pytest.approx(max(s.tcot for s in worst.scenarios), rel=1e-6)
    assert worst.objective <= max(s.tcot for s in robust_100kg.scenarios) * (1 + 1e-6)
    assert worst.tcot >= robust_100kg.tcot * (1 - 1e-6)  # and pays for it at the nominal conditions


@pytest.mark.heavy
def test_a_hop_margin_raises_every_scenarios_hop(robust_100kg):
    margin = robust_optimum(cargo_model(), 100.0, ScenarioOptions(FRICTION_AND_PAYLOAD, hop_margin=0.001),
                            MinTcotOptions(), nominal=robust_100kg.nominal)
    assert margin.verified, margin.message
    assert min(s.gait.metrics["hop_height"] for s in margin.scenarios) >= 0.003 - HOP_TOLERANCE
    assert margin.tcot >= robust_100kg.tcot * (1 - 1e-6)


@pytest.mark.parametrize("argv, message", [
    (["--scenarios", "friction_coefficient"], "expected NAME=V1,V2"),
    (["--scenarios", "amplitude=10,20"], "not a Cargo parameter a scenario may vary"),
    (["--scenarios", "payload_mass=95,abc"], "expected a number"),
    (["--scenarios", "payload_mass=-5"], "payload_mass"),
    (["--scenarios", "payload_mass=95", "--scenarios", "payload_mass=105"], "given twice"),
    (["--hop-margin", "0.001"], "give scenarios too"),
    (["--scenario-objective", "worst"], "give scenarios too"),
    (["--scenarios", "payload_mass=95", "--sensitivities"], "not available for a robust gait"),
])
def test_bad_scenario_flags_are_one_message_and_exit_2(capsys, argv, message):
    try:
        code = main(["min-tcot", "--payload", "100", *argv])
    except SystemExit as exit_:  # argparse's own refusal of a flag's value
        code = exit_.code
    out, err = capsys.readouterr()
    assert code == ExitCode.INVALID_INPUT
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) <= 3  # argparse prints its usage line, then the one message


@pytest.mark.heavy
def test_the_robust_co_design_holds_each_payloads_torque_at_every_scenario_and_improves_on_the_paper(quick_solve):
    """The co-design with scenarios (the quick form of problems/co_design_robust.yaml: 50 and 100 kg, friction 0.25
    and 0.31): one design, per payload one torque that holds at both frictions; its margins against the paper's."""
    code, _, folder = quick_solve(REPO / "problems" / "co_design_robust.yaml")
    assert code == ExitCode.OK, (folder / "report.md").read_text()
    record = json.loads((folder / "result.json").read_text())["record"]
    assert record["verified"] is True
    for rows in (record["payloads"], record["baseline_payloads"]):
        for row in rows:
            assert [s["conditions"]["friction_coefficient"] for s in row["scenarios"]] == [0.25, 0.31]
            for s in row["scenarios"]:
                assert s["amplitude"] == pytest.approx(row["amplitude"], rel=1e-7)
                assert s["frequency"] == pytest.approx(row["frequency"], rel=1e-7)
                assert s["verified"] and s["spectral_radius"] <= 0.95 + 1e-6
    assert record["objective"] == pytest.approx(np.mean([row["tcot"] for row in record["payloads"]]), rel=1e-6)
    assert record["objective"] <= record["baseline_objective"] * (1 + 1e-6)
    for name, (low, high) in record["design_bounds"].items():
        assert low <= record["design"][name] <= high
    # both designs' 100 kg gaits measured: the scenarios' frictions inside each success range (the orbit keeps the
    # success conditions over them with the torque held), its low edge confirmed by runs
    margins = record["robustness"]
    for key in ("co_designed", "paper_design"):
        (row,) = margins[key]
        friction = row["robustness"]["friction_range"]
        assert row["payload"] == 100.0
        assert friction["success"][0] <= 0.25 + 1e-6 and friction["success"][1] >= 0.31
        assert (row["friction_range_success_lo"], row["friction_range_success_hi"]) == tuple(friction["success"])
        assert friction["confirmation"]["success"]["lo"]["confirmed"]  # the low-friction edge, next to 0.25
    assert "Margins of the co-designed robot's gaits against the paper's design's" in (folder / "report.md").read_text()


def test_the_co_design_refuses_scenarios_of_its_own_payload_axis(capsys):
    code = main(["co-design", "--payloads", "50", "--scenarios", "payload_mass=40,60"])
    err = capsys.readouterr().err
    assert code == ExitCode.INVALID_INPUT
    assert "--scenarios: payload_mass:" in err and "its own axis" in err and "Traceback" not in err


@pytest.mark.parametrize("optimisation, message", [
    ("{scenarios: {friction_coefficient: []}}", "optimisation.scenarios.friction_coefficient: expected a list"),
    ("{scenarios: {amplitude: [10, 20]}}", "optimisation.scenarios.amplitude: unknown key"),
    ("{scenarios: {friction_coefficient: [0.25, -1]}}", "optimisation.scenarios.friction_coefficient"),
    ("{hop_margin: 0.001}", "optimisation.hop_margin: shapes a robust gait: give scenarios too"),
    ("{scenario_objective: worst, scenarios: {friction_coefficient: null}}", "give scenarios too"),
])
def test_a_problem_files_bad_scenarios_are_one_message_with_the_key(tmp_path, capsys, optimisation, message):
    problem = tmp_path / "robust.yaml"
    problem.write_text(f"kind: min_tcot\npayload: 100\noptimisation: {optimisation}\n")
    assert main(["validate", str(problem)]) == ExitCode.INVALID_INPUT
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.heavy
def test_the_robust_gait_of_a_problem_file_is_the_commands(quick_solve, capsys):
    """``min-tcot --scenarios`` (its JSON: the shared torque, each scenario verified) and the quick form of
    problems/min_tcot_robust_100kg.yaml with the same lists give the same robust gait; the page shows it beside the
    nominal optimum."""
    code, _, folder = quick_solve(REPO / "problems" / "min_tcot_robust_100kg.yaml")
    assert code == ExitCode.OK
    record = json.loads((folder / "result.json").read_text())["record"]
    assert main(["min-tcot", "--payload", "100", "--scenarios", "friction_coefficient=0.25,0.31", "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    command = json.loads(out)
    assert command["verified"] is True
    assert {"amplitude", "frequency", "tcot", "nominal_tcot", "price_of_robustness"} <= command.keys()
    assert [s["conditions"]["friction_coefficient"] for s in command["scenarios"]] == [0.28, 0.25, 0.31]
    assert all(s["verified"] for s in command["scenarios"])
    assert np.isclose(command["tcot"], command["scenarios"][0]["tcot"])
    assert record["robust"]["amplitude"] == pytest.approx(command["amplitude"], rel=1e-9)
    assert record["robust"]["tcot"] == pytest.approx(command["tcot"], rel=1e-9)
    assert record["optimum"]["tcot"] == pytest.approx(command["nominal"]["tcot"], rel=1e-9)
    assert record["robust"]["price_of_robustness"] > 0
    page = (folder / "report.md").read_text()
    assert "## The robust gait" in page and "## The nominal optimum" in page
