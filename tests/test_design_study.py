"""The design study: continuation over a design grid, agreement with the payload sweep, resume, the kind's files."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import result_of

from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.analysis.sweep import Executor
from cargo_opt.cli import main
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.optimisation.design_capacity import Capacity, capacity_search
from cargo_opt.optimisation.design_grid import DesignGrid
from cargo_opt.optimisation.design_study import _Run, best_design, design_study, grid_co_design
from cargo_opt.optimisation.design_tables import design_row, point_row
from cargo_opt.optimisation.co_design import no_higher
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.payload_sweep import payload_sweep

REPO = Path(__file__).resolve().parents[1]
OPTIONS = MinTcotOptions(nodes_per_segment=2)
TABLE_I = CargoParameters()
LIMITS = cargo_model().limits
GRID = DesignGrid(("spring_stiffness", "foot_radius"), ((TABLE_I.spring_stiffness, 2550.0), (TABLE_I.foot_radius,)))


def test_the_grid_is_continued_in_waves_from_the_seed_one_step_at_a_time():
    grid = DesignGrid(("spring_stiffness", "foot_radius"), ((1600.0, 2276.0, 3200.0), (0.3, 0.42, 0.55, 0.7)))
    seed = grid.seed(TABLE_I.as_dict())
    assert grid.design(seed) == {"spring_stiffness": 2276.0, "foot_radius": 0.42}
    waves = grid.waves(seed)
    assert sorted(i for wave in waves for i in wave) == sorted(grid.indices()) and waves[0] == [seed]
    for distance, wave in enumerate(waves[1:], 1):
        for index in wave:  # every point has a neighbour in the wave before it: its optima can be carried in
            assert any(n in waves[distance - 1] for n in grid.neighbours(index))
    with pytest.raises(ValueError, match="payload_mass cannot span a design grid of cargo"):
        design_study(cargo_model(), DesignGrid(("payload_mass",), ((0.0, 100.0),)), [100.0], OPTIONS, Protocol(),
                     "d.jsonl", "c.jsonl")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    return folder, design_study(cargo_model(), GRID, [100.0], OPTIONS, Protocol(), folder / "d.jsonl",
                                folder / "c.jsonl",
                                executor=Executor(workers=1), capacity=Capacity(cap=100.0), progress=False)


def test_at_the_papers_design_the_study_reproduces_the_payload_sweep(study, tmp_path):
    folder, result = study
    sweep = payload_sweep(cargo_model(), [100.0], OPTIONS, Protocol(), tmp_path / "sweep.jsonl", progress=False)
    seed_record = result.records[(result.seed, 100.0)]
    assert seed_record["tcot"] == pytest.approx(sweep.records[0]["tcot"], rel=1e-6)
    assert seed_record["verified"] and sweep.records[0]["verified"]


def test_the_next_design_starts_from_its_neighbours_optimum_and_keeps_the_physics(study):
    _, result = study
    other = result.records[((1, 0), 100.0)]
    row = point_row(other, LIMITS)
    seed_design = {**result.grid.design(result.seed), "hip_damping": TABLE_I.hip_damping,
                   "friction_coefficient": TABLE_I.friction_coefficient}
    assert row["start"] == "carried" and other["continued_from"]["design"] == seed_design
    assert other["search"]["scan"] is None  # no protocol search was needed
    assert other["optimal"] and other["design"]["spring_stiffness"] == 2550.0
    # the optimum at the stiffer spring is an orbit of that robot: its own Eq. 17 range, the NLP's bounds
    assert row["direction"] == "forwards" and row["speed"] > 0
    assert row["hop_height"] >= OPTIONS.min_hop_height * (1 - 1e-4)
    assert all(0 <= margin <= 1 for margin in row["margins"].values())
    summary = design_row(result, (1, 0), LIMITS)
    assert summary["mean_tcot"] == summary["worst_tcot"] == other["tcot"] == row["tcot"]  # one payload, verified
    assert summary["capacity"] == 100.0 and summary["capacity_reached_cap"]


def test_the_study_resumes_from_its_logs(study):
    folder, result = study
    again = design_study(cargo_model(), GRID, [100.0], OPTIONS, Protocol(), folder / "d.jsonl", folder / "c.jsonl",
                         executor=Executor(workers=1), capacity=Capacity(cap=100.0), progress=False)
    assert again.computed == 0 and again.reused == result.computed + result.reused
    assert again.records == result.records
    assert again.worker_peak_rss_mb == result.worker_peak_rss_mb > 0  # [MB] from the logged points, reused or not


def test_an_orbit_survives_its_log_form(study):
    _, result = study
    record = result.records[(result.seed, 100.0)]["orbit"]
    guess = OrbitGuess.from_record(json.loads(json.dumps(record)))
    assert guess.as_record() == record


@pytest.mark.heavy
def test_the_shipped_problem_writes_its_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["solve", str(REPO / "problems" / "design_study.yaml"), "--quick", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    result = result_of(out / "result.json")
    keys = {"grid", "paper_design", "designs", "pareto", "best", "sweep", "units", "checks", "provenance"}
    assert keys <= set(result)
    assert len(result["designs"]) == np.prod(result["grid"]["shape"])
    assert all(len(d["payloads"]) == len(result["grid"]["payloads"]) for d in result["designs"])
    assert result["grid"]["spring_stiffness"] == [d["spring_stiffness"] for d in result["designs"]]  # stiffness-major
    arrays = np.load(out / "design_study.npz")
    assert arrays["tcot"].shape == (*result["grid"]["shape"], len(result["grid"]["payloads"]))
    for name in ("points.csv", "designs.csv", "tcot_min_maps.png", "capacity_map.png", "report.md", "report.html"):
        assert (out / name).exists(), name
    co = result["co_design"]  # the co-design step, started from the best grid design, beside it
    assert co["start"] == "best grid design" and co["verified"]
    assert no_higher(co["objective"],
                     co["best_grid_objective"]) and len(co["best_grid_payloads"]) == len(co["payloads"])


@pytest.mark.heavy
def test_the_co_design_beats_the_best_grid_design_under_the_same_margin_and_every_gait_is_verified(tmp_path):
    """3 x 3 designs around Table I at 100 and 150 kg, every optimum held to rho <= 0.95 at the asked hop bound (as
    the co-design's), then the co-design in the grid's box from the best grid design: its objective is no higher (to
    IPOPT's tolerance), each gait verified."""
    options = MinTcotOptions(nodes_per_segment=2, max_spectral_radius=0.95, protocol_filter="report")
    payloads = (100.0, 150.0)
    grid = DesignGrid.around(TABLE_I.as_dict(), {"spring_stiffness": (0.9, 1.0, 1.1), "foot_radius": (0.9, 1.0, 1.1)})
    study = design_study(cargo_model(), grid, payloads, options, Protocol(), tmp_path / "d.jsonl", tmp_path / "c.jsonl",
                         executor=Executor(workers=1), capacity=Capacity(cap=max(payloads)), progress=False)
    best = best_design(study)
    assert best is not None, [r["status"] for r in study.records.values()]
    best_objective = np.mean([r["tcot"] for r in study.of_design(best)])
    assert best_objective == min(np.mean([r["tcot"] for r in study.of_design(i)]) for i in grid.indices()
                                 if all(r.get("verified") and r.get("within_margin") for r in study.of_design(i)))
    result, start = grid_co_design(study, cargo_model(), options, Protocol())
    assert start == best
    assert result.status == "optimal", result.message  # an IPOPT failure fails the test
    assert no_higher(result.objective, best_objective)
    assert result.verified and [g.payload for g in result.gaits] == list(payloads)
    assert all(g.spectral_radius <= 0.95 + 1e-6 for g in result.gaits)
    for name, values in zip(grid.names, grid.values):
        assert values[0] * (1 - 1e-9) <= result.design[name] <= values[-1] * (1 + 1e-9)  # bounds on θ/θ_paper


def test_no_gait_is_reported_with_its_evidence_and_a_backward_runner_is_named():
    """A point whose start scan finds only backward gaits ends 'no_start'; the row names the backward runners."""
    backward = [{"kind": "scan", "amplitude": a, "frequency": 2.6, "direction": "backwards", "optimised": False,
                 "speed": v, "tcot": 0.3, "spectral_radius": 0.8} for a, v in ((20.0, -0.13), (25.0, -0.4))]
    record = {"design": {"spring_stiffness": 2276.0, "foot_radius": 0.3}, "payload_mass": 100.0, "status": "no_start",
              "message": "no start to solve from: ...", "optimal": False, "verified": False,
              "start": {}, "branches": backward, "continued_from": None}
    row = point_row(record, LIMITS)
    assert row["tcot"] is None and row["direction"] is None and not row["verified"]
    assert "no start to solve from" in row["evidence"] and "2 backward gait(s)" in row["evidence"]
    assert "A = 25 N m" in row["evidence"] and "-0.4 m/s" in row["evidence"]


def test_the_capacity_search_steps_up_then_bisects_to_the_resolution():
    """With optima that turn unstable above 137 kg, the search ends at 137 kg and names 138 kg's spectral radius."""
    design = {"spring_stiffness": TABLE_I.spring_stiffness, "foot_radius": TABLE_I.foot_radius}

    def optimum(payload, last=None):
        good = payload <= 137.0
        return {"payload_mass": payload, "status": "verified" if good else "unverified", "verified": good,
                "within_margin": good, "stable": good, "optimal": True, "spectral_radius": 0.9 if good else 1.05,
                "tcot": 0.1, "amplitude": 15.0, "frequency": 2.3, "actuation": {"amplitude": 15.0, "frequency": 2.3},
                "orbit": {}, "design": design, "active_constraints": [{"name": "hop height"}]}

    found = capacity_search(Capacity(cap=300.0, step=25.0, resolution=1.0), optimum(100.0), optimum)
    tried = [t["payload_mass"] for t in found["trials"]]
    assert tried[:2] == [125.0, 150.0] and found["capacity"] == 137.0 and not found["reached_cap"]
    assert found["limited_by"]["payload_mass"] == 138.0 and "spectral radius 1.05" in found["limited_by"]["reason"]
    assert len(tried) <= 2 + 5  # the bisection halves the 25 kg gap down to 1 kg
    assert found["active_at_capacity"] == ["hop height"]
    assert [r["payload_mass"] for r in found["records"]] == tried  # every trial kept whole, for the study to adopt


def test_a_capacity_trial_is_a_repair_source_only_within_the_span_its_search_passed():
    """A search from 100 kg with good trials up to 175 kg (capacity 175 kg): the failed 150 kg cell gets the
    nearest trial (the search's own at 150 kg); the failed 0 kg cell gets none (the search never passed it: a
    light payload may have no gait where heavy ones do), nor does a cell above the capacity."""
    design = {"spring_stiffness": TABLE_I.spring_stiffness, "foot_radius": TABLE_I.foot_radius}

    def record(payload, ok):
        return {"payload_mass": payload, "verified": ok, "within_margin": ok, "active_constraints": [],
                "status": "verified" if ok else "infeasible", "design": design}

    found = capacity_search(Capacity(step=25.0, resolution=25.0), record(100.0, True),
                            lambda payload, last: record(payload, payload <= 175.0))
    assert found["start_payload"] == 100.0 and found["capacity"] == 175.0
    run = _Run(None, None, (0.0, 100.0, 150.0, 250.0), {}, "grid.jsonl", "capacity.jsonl", None, False)
    index = (0, 0)
    run.records = {(index, 0.0): record(0.0, False), (index, 100.0): record(100.0, True),
                   (index, 150.0): record(150.0, False), (index, 250.0): record(250.0, False)}
    run.capacities = {index: found}
    assert run._capacity_trial_near(index, 150.0)["payload_mass"] == 150.0
    assert run._capacity_trial_near(index, 0.0) is None
    assert run._capacity_trial_near(index, 100.0) is None  # a good cell
    assert run._capacity_trial_near(index, 250.0) is None


def test_a_capacity_search_that_stops_below_the_cap_does_not_say_it_reached_it():
    """cap 100 kg from a good 150 kg: the search does not run and 'reached the cap' is not claimed above the cap."""
    start = {"payload_mass": 100.0, "verified": True, "within_margin": True, "active_constraints": []}
    found = capacity_search(Capacity(cap=100.0), start, lambda payload, last: pytest.fail("no trial expected"))
    assert found["capacity"] == 100.0 and found["reached_cap"] and found["trials"] == []


@pytest.mark.heavy
def test_the_studys_robustness_measures_each_good_optimum_and_draws_tcot_against_margin(quick_solve, tmp_path):
    """Heavy (about 40 s): the quick form of problems/design_study_robustness.yaml, 2 x 1 designs at 100 kg, each
    good optimum's friction range and mean hops to failure, the fronts and the robots compared."""
    code, _, out = quick_solve(REPO / "problems" / "design_study_robustness.yaml")
    assert code == 0, (out / "report.md").read_text()
    result = json.loads((out / "result.json").read_text())
    record = result["record"]
    assert {c["name"]: c["passed"] for c in result["checks"]}["robustness: every good optimum at the asked payloads "
                                                               "measured"]
    rows = [row for design in record["designs"] for row in design["payloads"] if row["tcot"] is not None]
    assert rows and record["robustness"]["measured"] == len(rows)
    assert record["units"]["designs"]["friction_range_success_lo"] == "" and record["units"]["designs"]["mfpt"] == ""
    for row in rows:  # success inside hopping, the gait's friction inside both; the flat columns are the record's
        friction = row["robustness"]["friction_range"]
        (s_lo, s_hi), (h_lo, h_hi) = friction["success"], friction["hopping"]
        assert h_lo <= s_lo <= friction["nominal"] == TABLE_I.friction_coefficient <= s_hi <= h_hi
        assert (row["friction_range_success_lo"], row["friction_range_hopping_hi"]) == (s_lo, h_hi)
        assert 1 < row["mfpt"] == row["robustness"]["mfpt"]["mfpt"] < 1e6
        # an optimum on its hop bound keeps the success conditions (the apex clears 2 mm to the tolerance): its
        # success range is one-sided, not empty
        assert s_hi - s_lo > 0.1
    header = (out / "points.csv").read_text().splitlines()[0].split(",")
    assert {"friction_range_success_lo", "friction_range_hopping_hi", "mfpt"} <= set(header)
    assert (out / "tcot_against_margin.png").exists()
    # the trade-off: no measured design beats a front design in both TCOT_min and margin, and every design off the
    # front is beaten; the robots side by side are the cheapest and the most robust by each measure
    width = {i: row["friction_range_success_hi"] - row["friction_range_success_lo"]
             for i, design in enumerate(record["designs"]) for row in design["payloads"] if row["tcot"] is not None}
    tcot = {i: design["payloads"][0]["tcot"] for i, design in enumerate(record["designs"]) if i in width}
    fronts = {(f["payload"], f["measure"]): set(f["designs"]) for f in record["robustness"]["fronts"]}
    front = fronts[(100.0, "friction_range")]
    beaten = {i for i in width if any(tcot[j] <= tcot[i] and width[j] >= width[i] and (tcot[j], width[j]) !=
                                      (tcot[i], width[i]) for j in width)}
    assert front and front == set(width) - beaten
    rows = {r["design"]: r for r in record["robustness"]["compared"][0]["rows"]}
    named = {name: r for label, r in rows.items() for name in label.split(", ")}
    assert named["cheapest"]["tcot"] == min(tcot.values())
    robust = named["most robust by friction_range"]
    assert robust["friction_range_success_hi"] - robust["friction_range_success_lo"] == max(width.values())
    assert "paper's design" in named and (100.0, "mfpt") in fronts
    page = (out / "report.md").read_text()
    assert "The robots side by side at 100 kg" in page and "Pareto front at 100 kg: TCOT_min against mfpt" in page
    # the measured optima are logged as they finish: a resumed solve measures none again and gives the same record
    again = tmp_path / "again"
    shutil.copytree(out, again)
    log = again / "robustness.jsonl"
    assert len(log.read_text().splitlines()) == 1 + record["robustness"]["measured"]  # a header, a line per optimum
    before = log.read_text()
    assert main(["solve", str(REPO / "problems" / "design_study_robustness.yaml"), "--quick", "--resume", "--out",
                 str(again)]) == 0
    assert log.read_text() == before
    assert json.loads((again / "result.json").read_text())["record"]["robustness"] == record["robustness"]


def test_the_robustness_tradeoffs_are_the_non_dominated_designs_and_the_named_robots():
    """Four designs at 100 kg with (TCOT_min, friction range): the front leaves out the one beaten in both, the
    cheapest and the most robust are named, the paper's design and the co-design are put beside them."""
    from cargo_opt.models.cargo.kinds.robustness_tradeoffs import tradeoffs

    def design(k, tcot, lo, hi):
        ranges = {"success": [lo, hi], "hopping": [lo - 0.05, hi]}
        return {"spring_stiffness": k, "foot_radius": 0.42, "payloads": [{
            "payload": 100.0, "tcot": tcot, "robustness": {"friction_range": ranges},
            "friction_range_success_lo": lo, "friction_range_success_hi": hi}]}

    designs = [design(1600, 0.15, 0.27, 0.50), design(2276, 0.16, 0.20, 0.90),  # cheapest; most robust
               design(2850, 0.17, 0.25, 0.60), design(3200, 0.155, 0.26, 0.70)]  # beaten by 2276; on the front
    co_designed = [{"payload": 100.0, "tcot": 0.149, "robustness": designs[0]["payloads"][0]["robustness"],
                    "friction_range_success_lo": 0.27, "friction_range_success_hi": 0.50}]
    spec = {"payloads": [100.0], "measures": ["friction_range"], "rough_ground_sigma": None}
    found = tradeoffs(designs, {"spring_stiffness": 2276, "foot_radius": 0.42}, {"spring_stiffness": 1700.0},
                      co_designed, spec, ("friction_range_success_lo", "friction_range_success_hi"))
    assert found["fronts"] == [{"payload": 100.0, "measure": "friction_range", "designs": [0, 1, 3]}]
    rows = {row["design"]: row for row in found["compared"][0]["rows"]}
    assert set(rows) == {"paper's design, most robust by friction_range", "cheapest", "co-designed"}
    assert rows["cheapest"]["spring_stiffness"] == 1600 and rows["cheapest"]["tcot"] == 0.15
    assert rows["co-designed"] == {"design": "co-designed", "spring_stiffness": 1700.0, "foot_radius": 0.42,
                                   "tcot": 0.149, "friction_range_success_lo": 0.27, "friction_range_success_hi": 0.50}
