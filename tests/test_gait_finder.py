"""The gait finder: starts, paths with step control, branches, and one answer per design whatever the path."""

import dataclasses
from types import SimpleNamespace

import pytest

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.analysis.sweep import Executor
from cargo_opt.optimisation import design_path
from cargo_opt.optimisation.design_capacity import Capacity, good
from cargo_opt.optimisation.design_grid import DesignGrid
from cargo_opt.optimisation.design_path import PathEnd, PathOptions, carry_optimum
from cargo_opt.optimisation.design_repair import EDGE_JUMP, JUMP, axis_neighbours, flagged, next_source, source_key
from cargo_opt.optimisation.design_study import design_study
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.start_scan import BACKWARDS, FORWARDS, direction_of

#: The shipped design study's settings: every optimum at the 2 mm hop bound, held to rho <= 0.95.
STUDY_OPTIONS = MinTcotOptions(max_spectral_radius=0.95, protocol_filter="report")


def _cell(tcot, sequence="s", good=True, design=None):
    return {"tcot": tcot, "verified": good, "within_margin": good, "sequence": sequence, "optimal": True,
            "design": design or {"spring_stiffness": tcot}, "payload_mass": 150.0}


def test_a_cell_above_the_chord_of_its_neighbours_is_flagged_and_a_convex_one_is_not():
    lower, upper = _cell(0.30), _cell(0.40)
    assert not flagged(_cell(0.34), [(lower, upper, 0.5)])  # below the chord (0.35): a convex surface
    assert not flagged(_cell(0.35 * (1 + JUMP * 0.9)), [(lower, upper, 0.5)])
    assert flagged(_cell(0.35 * (1 + JUMP * 1.1)), [(lower, upper, 0.5)])
    # one good neighbour on the axis: the edge rule, with its larger tolerance
    assert not flagged(_cell(0.30 * (1 + EDGE_JUMP * 0.9)), [(lower, None, 0.5)])
    assert flagged(_cell(0.30 * (1 + EDGE_JUMP * 1.1)), [(lower, _cell(0.1, good=False), 0.5)])
    # a cheaper neighbour on another mode sequence, and a cell without a good gait beside a good one
    assert flagged(_cell(0.35), [(_cell(0.349, sequence="other"), None, 0.5)])
    assert flagged(_cell(0.2, good=False), [(None, upper, 0.5)])
    assert not flagged(_cell(0.2, good=False), [(None, None, 0.5)])


def test_a_flagged_cell_takes_its_cheapest_untried_source_and_the_axes_are_read_from_the_grid():
    cell = _cell(0.5)
    sources = [_cell(0.3), _cell(0.2), _cell(0.6), _cell(0.1, good=False)]
    assert next_source(cell, sources, set())["tcot"] == 0.2
    assert next_source(cell, sources, {source_key(sources[1])})["tcot"] == 0.3
    assert next_source(cell, sources, {source_key(s) for s in sources[:2]}) is None  # 0.6 cannot improve it
    values = ((1.0, 2.0, 4.0), (0.3, 0.4))
    records = {(i, j): _cell(0.1 * i + j) for i in range(3) for j in range(2)}
    (lower, upper, position), (left, right, _) = axis_neighbours(values, (1, 0), records.get)
    assert lower is records[(0, 0)] and upper is records[(2, 0)] and position == pytest.approx(1 / 3)
    assert left is None and right is records[(1, 1)]


def _stand_in_path(monkeypatch, outcome):
    """A path from c = 1000 to 2000 N m/rad whose NLP at fraction s after the last optimum at s0 gives outcome(s, s0).
    """
    reached = [0.0]

    def nlp(model, guess, p0, options):
        fraction = (p0[0] - 1000.0) / 1000.0
        status = outcome(fraction, reached[0])
        if status == "optimal":
            reached[0] = fraction
        phase1 = {"violated": ["hop height (relative violation 0.3)"]} if status == "infeasible" else None
        return SimpleNamespace(success=status == "optimal", status=status, tcot=0.1, message=status,
                               actuation={"amplitude": 10.0}, ipopt={"iterations": 5, "phase1": phase1},
                               gait=SimpleNamespace(orbit=SimpleNamespace(as_guess=lambda: guess)))

    class Model:
        def with_parameters(self, spring_stiffness):
            model = Model()
            model.c = spring_stiffness
            return model

        def parameter_vector(self, payload_mass, amplitude):
            return [self.c]

    monkeypatch.setattr(design_path, "minimise_tcot", nlp)
    origin, target = (PathEnd({"spring_stiffness": c}, 100.0) for c in (1000.0, 2000.0))
    return carry_optimum(Model(), origin, (None, {"amplitude": 10.0}), target, MinTcotOptions(), PathOptions())


def test_a_path_halves_a_failed_step_and_doubles_after_a_good_one(monkeypatch):
    """The NLP converges only over steps of at most 0.3 of the way: 1 fails, 0.5 fails, 0.25 holds, then 0.5..."""
    path = _stand_in_path(monkeypatch, lambda s, s0: "optimal" if s - s0 <= 0.3 + 1e-9 else "not_converged")
    assert [round(step["fraction"], 6) for step in path.steps][:4] == [1.0, 0.5, 0.25, 0.75]
    assert path.success and path.reached == 1.0 and len(path.steps) <= PathOptions().max_solves
    assert all(step["fraction"] - before <= 0.3 + 1e-9 for step, before in zip(
        [s for s in path.steps if s["status"] == "optimal"],
        [0.0] + [s["fraction"] for s in path.steps if s["status"] == "optimal"]))


def test_a_path_ends_at_a_phase_1_certificate(monkeypatch):
    """Beyond 0.6 of the way the constraints cannot hold: the path stops at the certificate, not halving around it."""
    path = _stand_in_path(monkeypatch, lambda s, s0: "optimal" if s <= 0.6 else "infeasible")
    assert [s["status"] for s in path.steps] == ["infeasible"] and path.reached == 0.0
    assert not path.success and path.failure.status == "infeasible"
    assert "the next step's NLP: infeasible" in path.message


def test_the_scan_tells_forward_and_backward_runners_from_other_runs():
    protocol = Protocol()
    cycles = lambda speed, flight=True: [SimpleNamespace(speed=speed, has_flight=flight)] * protocol.analysed  # noqa
    run = lambda label, reason, speed, flight=True: SimpleNamespace(  # noqa
        classification=label, reason=reason, cycles=cycles(speed, flight))
    assert direction_of(run("successful_running", "", 0.2), protocol) == FORWARDS
    assert direction_of(run("unsteady_running", "3 steps with foot clearance below 2 mm", 0.2), protocol) == FORWARDS
    assert direction_of(run("in_place_swinging", "cycle 30 has mean forward speed -0.1", -0.1), protocol) == BACKWARDS
    assert direction_of(run("in_place_swinging", "", -0.1, flight=False), protocol) is None
    assert direction_of(run("unsteady_running", "fastest/slowest cycle speed 1.5", 0.2), protocol) is None


#: Rows of the issue's table (design, payload, the shipped study's verified TCOT_min there before the gait finder,
#: None where its cell was unverified): the single-point command failed at every one with no_start (or
#: not_converged); each must now find a verified gait no dearer than 0.5 % above the study's.
STUDY_CELLS = [
    ((1712.72, 0.457344), 150.0, 0.1218),  # the co-design's design
    ((1850.0, 0.49), 150.0, 0.1236),  # the best grid design
    ((2550.0, 0.62), 150.0, 0.1229),
    ((2050.0, 0.55), 150.0, 0.1684),
    ((2850.0, 0.70), 150.0, 0.1693),
    ((2050.0, 0.49), 150.0, None),  # the study's cell did not converge; its capacity search carried it to 185 kg
    ((2276.0, 0.42), 240.0, None),  # the paper's design beyond the start search's reach; capacity 246 kg
]


@pytest.mark.heavy
@pytest.mark.parametrize("design, payload, study_tcot", STUDY_CELLS, ids=[f"{d}-{m:g}kg" for d, m, _ in STUDY_CELLS])
def test_the_single_point_finder_finds_the_studys_gait(design, payload, study_tcot):
    model = cargo_model({"spring_stiffness": design[0], "foot_radius": design[1]})
    optimum = find_optimum(model, payload, STUDY_OPTIONS, Protocol())
    assert optimum.verified and optimum.within_margin, optimum.message
    if study_tcot is not None:
        assert optimum.result.tcot <= study_tcot * 1.005 + 5e-5  # the study's value is printed to 4 digits
    assert optimum.branches and optimum.branches[0]["tcot"] <= optimum.result.tcot * (1 + 1e-9)
    assert optimum.search["starts"]


@pytest.fixture(scope="module")
def two_walks(tmp_path_factory):
    """A 3 x 3 grid at 150 kg in the shipped study's box, walked from two different seeds."""
    folder = tmp_path_factory.mktemp("walks")
    grid = DesignGrid(("spring_stiffness", "foot_radius"), ((2050.0, 2276.0, 2550.0), (0.49, 0.55, 0.62)))
    return grid, [design_study(cargo_model(), grid, [150.0], STUDY_OPTIONS, Protocol(), folder / f"{i}.jsonl",
                               folder / f"{i}c.jsonl", executor=Executor(workers=2), capacity=Capacity(cap=150.0),
                               progress=False, seed=seed)
                  for i, seed in enumerate(((1, 0), (2, 2)))]


@pytest.mark.heavy
def test_the_study_gives_the_same_cells_whichever_order_the_grid_is_walked_in(two_walks):
    grid, (first, second) = two_walks
    assert first.seed != second.seed
    # the maps are the same: the same cells hold a good gait, at the same TCOT; a cell without one may give
    # another reason in each walk (its evidence is what each walk tried: a certificate from a neighbour's optimum
    # that the other walk had not yet, or the start scan alone)
    for key, a in first.records.items():
        b = second.records[key]
        assert good(a) == good(b), (key, a["message"], b["message"])
        if good(a):
            assert b["tcot"] == pytest.approx(a["tcot"], rel=1e-6), key


@pytest.mark.heavy
def test_the_single_point_finder_is_no_dearer_than_the_study_at_its_cells(two_walks):
    grid, (study, _) = two_walks
    for (index, payload), record in study.records.items():
        if not (record["verified"] and record["within_margin"]):
            continue
        model = cargo_model(grid.design(index))
        optimum = find_optimum(model, payload, STUDY_OPTIONS, Protocol())
        assert optimum.verified, (index, optimum.message)
        assert optimum.result.tcot <= record["tcot"] * 1.005, (index, optimum.result.tcot, record["tcot"])


@pytest.mark.heavy
def test_an_nlp_that_stalls_from_the_scans_start_is_tried_again_from_the_groups_next_run(monkeypatch):
    # IPOPT's path is sensitive to its start: the first scan start's NLP made to stall (one iteration), the
    # finder solves the NLP once more from the same group's next run that shoots, and finds the optimum
    from cargo_opt.optimisation import gait_finder

    real, calls = gait_finder.minimise_tcot, []

    def first_stalls(model, guess, p, options, *args, **kwargs):
        calls.append(options.max_iterations)
        if len(calls) == 1:
            options = dataclasses.replace(options, max_iterations=1)
        return real(model, guess, p, options, *args, **kwargs)

    monkeypatch.setattr(gait_finder, "minimise_tcot", first_stalls)
    model = cargo_model({})
    optimum = find_optimum(model, 100.0, MinTcotOptions(nodes_per_segment=2), Protocol())
    scans = [s for s in optimum.search["starts"] if s["kind"] == "scan"]
    assert [s["status"] for s in scans[:2]] == ["not_converged", "optimal"], scans
    assert scans[0]["label"] != scans[1]["label"]
    assert optimum.verified, optimum.message
