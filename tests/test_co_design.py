"""Co-design: several gaits with a shared design in one NLP, its exact derivatives, its answer verified by simulation.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

import cargo_opt.optimisation.co_design as co_design_module
from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.models.cargo.robot import design_bounds as default_bounds
from cargo_opt.optimisation.co_design import CoDesignOptions, CoDesignProblem, _baselines, co_design
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.nlp_layout import ConstraintKind, VariableKind

FREE = MinTcotOptions(max_spectral_radius=None)
PAYLOADS = (100.0, 150.0)
PAPER = CargoParameters()
DESIGN = {name: float(getattr(PAPER, name)) for name in default_bounds(PAPER)}
#: Every test here starts from solved optima (a start search and NLPs: longer than the heavy threshold).
pytestmark = pytest.mark.heavy


@pytest.fixture(scope="module")
def model():
    return cargo_model(PAPER.as_dict())


@pytest.fixture(scope="module")
def baselines(model):
    found = _baselines(model, PAYLOADS, FREE, Protocol())
    assert all(not isinstance(b, str) and b.optimal for b in found), found
    return [b.result for b in found]


def _problem(model, baselines, bounds, objective="mean"):
    return CoDesignProblem(model, [(b.gait.orbit.as_guess(), b.p) for b in baselines], DESIGN, bounds, objective,
                           FREE)


def test_with_the_design_held_the_joint_nlp_gives_each_payloads_own_optimum(model, baselines):
    """Gaits coupled only through a fixed design are independent: the mean of the separate minima, each one's."""
    problem = _problem(model, baselines, {name: (value, value) for name, value in DESIGN.items()})
    raw = problem.solve()
    assert raw["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert problem.tcots_at(raw["w"]) == pytest.approx([b.tcot for b in baselines], rel=1e-6)
    assert raw["f"] == pytest.approx(np.mean([b.tcot for b in baselines]), rel=1e-6)
    for gait, b in zip(problem.gaits, baselines):
        assert gait.actuation_at(raw["w"]) == pytest.approx(b.actuation, rel=1e-5)
    assert len(problem.layout.find(ConstraintKind.HOP_HEIGHT)) == len(PAYLOADS)


def test_the_joint_jacobian_in_the_design_and_every_gait_matches_finite_differences(model, baselines):
    problem = _problem(model, baselines, default_bounds(PAPER), objective="max")
    layout = problem.layout
    assert layout.find(VariableKind.EPIGRAPH) and len(layout.find(ConstraintKind.EPIGRAPH)) == len(PAYLOADS)
    jacobian = ca.Function("j", [layout.w], [ca.jacobian(problem.g, layout.w)])
    w = layout.w0
    exact = np.asarray(jacobian(w))
    design = layout.one(VariableKind.DESIGN).slice
    for column in range(design.start, design.stop):  # the shared columns: every gait's rows depend on them
        step = 1e-6
        shifted = [w.copy(), w.copy()]
        shifted[0][column] += step
        shifted[1][column] -= step
        central = (problem.g_at(shifted[0]) - problem.g_at(shifted[1])) / (2 * step)
        assert np.max(np.abs(central - exact[:, column])) <= 1e-5 * max(1.0, np.max(np.abs(central)))
        for gait in problem.gaits:
            rows = layout.one(ConstraintKind.SHOOTING, gait=gait.gait).slice
            assert np.any(exact[rows, column] != 0)


def test_the_co_design_is_no_worse_than_the_paper_and_every_gait_is_verified():
    """Two payloads, the stability margin, a design box within 10 % of the paper's: solved, no worse, verified."""
    box = {name: (0.9 * value, 1.1 * value) for name, value in DESIGN.items()}
    options = CoDesignOptions(payloads=PAYLOADS, bounds=box, nlp=MinTcotOptions(max_spectral_radius=0.95))
    result = co_design(cargo_model(PAPER.as_dict()), options)
    record = result.as_dict()
    assert record["status"] == "optimal", record["message"]
    assert record["objective"] <= record["baseline_objective"]
    assert record["improvement"] == pytest.approx(1 - record["objective"] / record["baseline_objective"])
    for row in record["payloads"]:
        assert row["spectral_radius"] <= 0.95 + 1e-6  # the re-solved orbit's Floquet multipliers
        assert row["verified"], row["verification"]["reasons"]
    assert record["objective"] == pytest.approx(np.mean([row["tcot"] for row in record["payloads"]]), rel=1e-9)
    low, high = record["design_bounds"]["foot_radius"]
    assert low <= record["design"]["foot_radius"] <= high
    assert dataclasses.asdict(options.nlp)["max_spectral_radius"] == record["max_spectral_radius"]


def test_over_the_whole_design_box_the_joint_nlp_converges_and_every_gait_is_verified():
    """100 and 150 kg in the robot's default design box (0.5-2x the stiffness, R 0.25-0.7 m): a path through
    negative curvature of the Lagrangian, where BFGS skips its updates and crawls (both BFGS attempts ended at
    the iteration limit on an AVX-512 machine); the SR1 update, tried first, converges to an interior design
    cheaper than the paper's, every gait verified."""
    options = CoDesignOptions(payloads=PAYLOADS, nlp=MinTcotOptions(max_spectral_radius=0.95))
    record = co_design(cargo_model(PAPER.as_dict()), options).as_dict()
    assert record["ipopt"]["attempts"][0]["settings"] == co_design_module.SR1_UPDATE
    assert record["status"] == "optimal" and record["verified"], record["message"]
    assert record["objective"] < record["baseline_objective"]
    for name, (low, high) in record["design_bounds"].items():
        assert low < record["design"][name] < high
    for row in record["payloads"]:
        assert row["spectral_radius"] <= 0.95 + 1e-6


def test_a_joint_nlp_that_does_not_converge_is_solved_again_with_the_next_settings(monkeypatch):
    """The first settings stop IPOPT after 3 iterations (as a stalled path ends): the second solve from the same
    start, with the settings the co-design tries first, converges to the co-design those alone reach, and both
    attempts are reported."""
    box = {name: (0.9 * value, 1.1 * value) for name, value in DESIGN.items()}
    options = CoDesignOptions(payloads=PAYLOADS, bounds=box, nlp=MinTcotOptions(max_spectral_radius=0.95))
    direct = co_design(cargo_model(PAPER.as_dict()), options)
    first = co_design_module.JOINT_NLP_SETTINGS[0]
    monkeypatch.setattr(co_design_module, "JOINT_NLP_SETTINGS", ({"ipopt.max_iter": 3}, first))
    retried = co_design(cargo_model(PAPER.as_dict()), options)
    assert [a["return_status"] for a in retried.ipopt["attempts"]] == ["Maximum_Iterations_Exceeded",
                                                                       direct.ipopt["return_status"]]
    assert retried.status == direct.status == "optimal" and "attempt 2" in retried.message
    assert retried.objective == pytest.approx(direct.objective, rel=1e-9)


def test_the_co_design_command_runs_end_to_end(capsys):
    """``cargo-opt co-design`` end to end (it once handed the parameters where the model belongs): one JSON record,
    exit 0 exactly when it is verified, else 3 with its status on stderr; no traceback either way. (Which answer
    the one-payload NLP reaches is sensitive to round-off: docs/optimisation.md.)"""
    import json

    from cargo_opt.cli import main

    code = main(["co-design", "--payloads", "100", "--json"])
    out, err = capsys.readouterr()
    record = json.loads(out)
    assert record["status"] and "Traceback" not in err
    assert code == (0 if record["verified"] else 3), err
    if record["verified"]:
        assert record["objective"] <= record["baseline_objective"] * (1 + 1e-6)
    else:
        assert err.startswith(f"cargo-opt: co-design: {record['status']}: ")
