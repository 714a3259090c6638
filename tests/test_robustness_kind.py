"""The ``robustness`` kind: its problem file's checks, its record's round trip, figures and page, and (heavy) its
shipped problem's quick form against :func:`robustness_record` of the same gait."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cargo_opt.problems import ProblemError, load_problem
from cargo_opt.report.page.folder import build_page
from cargo_opt.report.records import Envelope

from records_fixtures import robustness

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "problems" / "robustness_100kg.yaml"


def test_the_record_reads_back_equal_with_the_units_of_its_measures(tmp_path):
    record = robustness()
    path = Envelope(record.KIND, record).write(tmp_path / "result.json")
    again = type(record).from_json(path)
    assert again == record
    units = json.loads(path.read_text())["record"]["units"]
    for key in ("friction_range", "payload_range", "slope_range", "max_step_down", "max_push_forward"):
        assert units[key] == ("" if record.to_json()[key]["unit"] == "-" else record.to_json()[key]["unit"])
    assert units["gait"]["speed"] == "m/s" and units["gait_sensitivity_norm"]["norms"]["step_time"] == "s/m"


def test_the_page_tables_every_margin_with_its_limits_and_says_what_is_unconfirmed(tmp_path):
    from cargo_opt.models.cargo.kinds.robustness_report import plot_first_passage, plot_margins

    record = robustness()
    data = record.to_json()
    files = plot_margins(data, tmp_path / "robustness_margins", ["svg"])
    files += plot_first_passage(data["rough_ground"], tmp_path / "first_passage", ["svg"])
    assert all(path.stat().st_size > 0 for path in files)
    Envelope(record.KIND, record).write(tmp_path / "result.json")
    page = build_page(tmp_path)
    assert [f.stem for f in page.figures] == ["robustness_margins", "first_passage"]
    tables = [block for section in page.sections for block in section.blocks if hasattr(block, "rows")]
    ranges, disturbances = tables[1], tables[2]
    assert [row[0].text for row in ranges.rows] == ["friction_range", "payload_range", "slope_range"]
    friction = ranges.rows[0]
    assert [c.text for c in friction[3:7]] == ["0.12", "0.9", "0.1", "0.9"]
    assert friction[3].pointer == "/record/friction_range/success/0"
    assert friction[-1].text == "not: success hi" and "hop height" in friction[-3].text
    assert [row[0].text for row in disturbances.rows] == ["max_step_down", "max_step_up", "max_push_forward",
                                                          "max_push_backward"]
    assert disturbances.rows[0][4].text == "speed ratio"


def _problem(tmp_path, text: str):
    path = tmp_path / "robustness.yaml"
    path.write_text("kind: robustness\n" + text)
    return load_problem(path)


@pytest.mark.parametrize("text, message", [
    ("model: {name: cargo, parameters: {payload_mass: 100, amplitude: 30}}\n", "go together"),
    ("model: {name: cargo, parameters: {frequency: 2.6, sin_2: 1}}\n", "sine's amplitude and frequency"),
    ("rough_ground: {height: [-0.001]}\n", "height"),
    ("rough_ground: {chain: {points: 40}}\n", "points"),
    ("model: {name: simplest_walker}\n", "Cargo's"),
])
def test_a_problem_the_kind_cannot_compute_is_one_message(tmp_path, text, message):
    with pytest.raises(ProblemError, match=message) as error:
        _problem(tmp_path, text)
    assert "\n" not in str(error.value)


def test_without_a_torque_the_problem_asks_for_the_minimum_tcot_gait(tmp_path):
    problem = _problem(tmp_path, "model: {name: cargo, parameters: {payload_mass: 50}}\n")
    assert problem.data["rough_ground"] == {"height": [], "friction": [], "runs": 200,
                                           "chain": {"points": 9, "reach": 3.5, "nodes": 7, "pilot": 400}}


@pytest.mark.heavy
def test_the_quick_form_holds_the_record_of_its_gait_and_its_invariants(quick_solve):
    """Heavy (about 60 s: the quick solve, shared with the CLI and browser tests, and the record again)."""
    from cargo_opt.models.cargo.cache import cargo_model
    from cargo_opt.models.cargo.parameters import CargoParameters
    from cargo_opt.models.cargo.robustness.record import robustness_gait, robustness_record
    from cargo_opt.models.cargo.robustness.text import MEASURES
    from cargo_opt.report.jsonfile import json_safe

    code, _, folder = quick_solve(SHIPPED)
    assert code == 0
    result = json.loads((folder / "result.json").read_text())
    record = result["record"]
    model = cargo_model(CargoParameters.from_mapping({"payload_mass": 100}).as_dict())  # as the kind builds it
    gait, source, _ = robustness_gait(model, 100.0, 30.0, 2.6)
    again = json_safe(robustness_record(model, gait, source))
    for key in (*MEASURES, "gait", "disturbance_runs"):
        assert record[key] == again[key], key
    assert record["gait_sensitivity_norm"]["norms"] == again["gait_sensitivity_norm"]["norms"]
    for key in MEASURES:
        measure = record[key]
        if isinstance(measure["success"], list):  # a range: success inside hopping, the gait inside both
            (s_lo, s_hi), (h_lo, h_hi) = measure["success"], measure["hopping"]
            assert h_lo <= s_lo <= measure["nominal"] <= s_hi <= h_hi, key
        else:
            assert 0 < measure["success"] <= measure["hopping"], key
    (rough,) = record["rough_ground"]
    assert (rough["kind"], rough["sigma"], rough["monte_carlo"]["runs"]) == ("height", 0.004, 30)
    checks = {c["name"]: c["passed"] for c in result["checks"]}
    assert all(checks.values()) and len(checks) == len(MEASURES) + 2
    for name in ("robustness_margins.png", "robustness_margins.svg", "first_passage.png", "report.html"):
        assert (folder / name).exists(), name


def test_without_a_gait_the_record_and_page_say_why(tmp_path):
    from cargo_opt.models.cargo.kinds.robustness_solve import RobustnessRecord

    record = RobustnessRecord(failure="no gait to measure (the minimum-TCOT gait at 400 kg): infeasible")
    Envelope(record.KIND, record).write(tmp_path / "result.json")
    assert RobustnessRecord.from_json(tmp_path / "result.json") == record
    page = build_page(tmp_path)
    assert page.figures == () or list(page.figures) == []
    assert record.failure in page.sections[0].blocks
