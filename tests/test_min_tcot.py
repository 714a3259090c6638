"""The minimum-TCOT NLP: optimality and feasibility at the solution, sensitivity, simulator proof, infeasibility.

The 100 kg optimum is solved once per module (two shooting nodes per
segment, as in the problem files' quick forms) and shared.
"""

import dataclasses
import json

import numpy as np
import pytest

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.optimisation.min_tcot import RETRY_START_VIOLATION, MinTcotOptions, MinTcotProblem, minimise_tcot
from cargo_opt.optimisation.nlp_layout import ConstraintKind
from cargo_opt.optimisation.nlp_solve import SECOND_MEMORY
from cargo_opt.optimisation.gait_finder import find_optimum, first_gait
from cargo_opt.optimisation.payload_sweep import payload_sweep

OPTIONS = MinTcotOptions(nodes_per_segment=2)


@pytest.fixture(scope="module")
def model():
    return cargo_model({})


@pytest.fixture(scope="module")
def start(model):
    gait, scan = first_gait(model, 100.0, Protocol(), OPTIONS)
    assert gait is not None, scan.tries
    return gait


@pytest.fixture(scope="module")
def optimum(model, start):
    return minimise_tcot(model, start.orbit.as_guess(), start.p, OPTIONS)


def test_the_solution_is_feasible_and_first_order_optimal_by_ipopts_measures(optimum, start):
    assert optimum.status == "optimal", optimum.message
    ipopt = optimum.ipopt
    assert ipopt["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # IPOPT's own final measures, and the same recomputed unscaled with the Functions IPOPT used
    assert ipopt["primal_infeasibility"] <= 1e-8 and ipopt["constraint_violation"] <= 1e-8
    assert ipopt["dual_infeasibility"] <= 1e-6 and ipopt["stationarity"] <= 1e-6
    assert ipopt["max_shooting_residual"] <= 1e-8
    # the orbit re-solved by Newton at the optimal (A, f) is consistent and has the NLP's TCOT
    assert optimum.gait.success
    assert optimum.metrics["tcot_gap"] <= 1e-6
    assert optimum.tcot < start.metrics["tcot"]  # it improved on the start
    # the Table II limits and the hop bound hold on the re-solved orbit's fine samples
    par = CargoParameters()
    assert optimum.metrics["max_motor_speed"] <= par.max_motor_speed
    assert optimum.metrics["max_hip_deflection"] <= par.max_hip_deflection
    assert optimum.metrics["mean_abs_current"] <= par.max_continuous_current
    assert optimum.metrics["hop_height"] >= OPTIONS.min_hop_height - 1e-10  # at the exact apex, as the NLP's row
    assert optimum.metrics["speed"] > 0


def test_the_objective_is_the_orbit_tcot_and_the_brute_force_best_is_not_better(optimum):
    # the paper's map at 100 kg: least successful TCOT 0.1546 (A = 18 N m) with this model
    assert optimum.tcot <= 0.1546
    assert optimum.actuation["amplitude"] < 18.0


def test_raising_the_hop_bound_cannot_lower_tcot_and_the_multiplier_predicts_it(model, optimum):
    assert any(a["kind"] == ConstraintKind.HOP_HEIGHT.name for a in optimum.active)
    assert optimum.metrics["hop_height"] == pytest.approx(OPTIONS.min_hop_height, abs=1e-10)  # on the bound
    slope = optimum.multipliers["dtcot_dmin_hop_height"]
    assert slope > 0
    raised = dataclasses.replace(OPTIONS, min_hop_height=OPTIONS.min_hop_height + 2e-4)
    higher = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p, raised, warm=optimum)
    assert higher.status == "optimal", higher.message
    assert higher.tcot >= optimum.tcot
    # first-order prediction from the multiplier, to within the curvature over 0.2 mm
    assert (higher.tcot - optimum.tcot) / 2e-4 == pytest.approx(slope, rel=0.1)
    # the same NLP solved again at the moved bound, as a NLP built for that bound (a warm start from elsewhere) does
    assert higher.problem is optimum.problem
    fresh = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p, raised)
    assert fresh.problem is not optimum.problem
    assert higher.tcot == pytest.approx(fresh.tcot, rel=1e-7)
    guess = optimum.gait.orbit.as_guess()
    assert optimum.problem.serves(model, guess, optimum.p, dataclasses.replace(raised, max_iterations=50))
    assert not optimum.problem.serves(model, guess, optimum.p, dataclasses.replace(raised, min_speed=1e-3))


def test_the_nlp_jacobian_matches_finite_differences(model, start):
    problem = MinTcotProblem(model, start.orbit.as_guess(), start.p, OPTIONS)
    import casadi as ca

    jacobian = ca.Function("j", [problem.w], [ca.jacobian(problem.g, problem.w)])
    w = problem.w0
    exact = np.asarray(jacobian(w))
    rng = np.random.default_rng(0)
    direction = rng.standard_normal(w.size) * np.maximum(np.abs(w), 1e-2) * 1e-6
    central = (problem.values(w + direction)["g"] - problem.values(w - direction)["g"]) / 2
    assert np.max(np.abs(central - exact @ direction)) <= 1e-6 * max(1.0, np.max(np.abs(central)))


@pytest.mark.parametrize("verdict, start_violation, retried", [
    ("Infeasible_Problem_Detected", None, True),  # IPOPT's own verdict from a warm start: where its path went
    ("Maximum_Iterations_Exceeded", None, True),  # a stalled warm start
    ("Maximum_Iterations_Exceeded", 2 * RETRY_START_VIOLATION, False),  # from a point far from the rows: as it is
], ids=["infeasible", "stalled", "stalled far from the rows"])
def test_a_warm_start_that_fails_near_the_rows_is_solved_again_cold(model, optimum, monkeypatch, verdict,
                                                                     start_violation, retried):
    # the verdict forced on the warm solve of the optimum's own NLP (which starts on its rows); the cold retry with
    # the second L-BFGS memory solves it to the same optimum, unless the start is said to violate the rows by more
    # than a retry has ever recovered from
    solve, starts = MinTcotProblem.solve, []

    def failing_when_warm(problem, warm=None, x0=None, settings=None):
        starts.append(("warm" if problem.fits(warm) else "cold", dict(settings or {})))
        raw = solve(problem, warm, x0, settings)
        if problem.fits(warm):
            raw["return_status"] = verdict
            raw["start_infeasibility"] = start_violation if start_violation is not None else raw["start_infeasibility"]
        return raw

    monkeypatch.setattr(MinTcotProblem, "solve", failing_when_warm)
    result = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p, OPTIONS, warm=optimum)
    if not retried:
        assert [kind for kind, _ in starts] == ["warm"] and result.status != "optimal"
        assert "attempt 2" not in result.message
        return
    assert [kind for kind, _ in starts] == ["warm", "cold"] and starts[1][1] == SECOND_MEMORY
    assert result.status == "optimal", result.message
    assert f"attempt 2, a second L-BFGS memory; before: {verdict}" in result.message
    assert result.tcot == pytest.approx(optimum.tcot, rel=1e-7)


@pytest.mark.heavy
def test_an_nlp_that_stalls_from_phase_1s_point_is_solved_again_from_the_start(model, optimum, monkeypatch):
    # where phase 1 lands on the feasible set is sensitive to round-off in the start; a stall from its point
    # (here forced: one iteration) is followed by the NLP from the start itself. The margin rho <= 0.83, which
    # the free optimum (0.854) violates, makes the NLP start with phase 1
    least_violation, solve, landed, starts = MinTcotProblem.least_violation, MinTcotProblem.solve, [], []

    def recorded(problem, x0):
        raw = least_violation(problem, x0)
        landed.append(raw["w"])
        return raw

    def stalls_from_phase_1(problem, warm=None, x0=None, settings=None):
        from_phase_1 = any(x0 is w for w in landed)
        starts.append("phase 1" if from_phase_1 else "start" if x0 is None else "other")
        if from_phase_1:
            settings = {**(settings or {}), "ipopt.max_iter": 1}
        return solve(problem, warm, x0, settings)

    monkeypatch.setattr(MinTcotProblem, "least_violation", recorded)
    monkeypatch.setattr(MinTcotProblem, "solve", stalls_from_phase_1)
    margin = dataclasses.replace(OPTIONS, max_spectral_radius=0.83)
    result = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p, margin)
    assert starts[-2:] == ["phase 1", "start"], starts
    assert result.status == "optimal" and "attempt 2, from the start, without phase 1" in result.message
    assert result.spectral_radius <= 0.83 + 1e-6 and result.ipopt["phase1"]["sigma"] <= 1e-6


@pytest.mark.heavy
def test_a_stability_margin_is_met_and_costs_tcot(model, optimum):
    """ρ ≤ 0.83 at 100 kg (the free optimum has 0.854): the margin is active, held by the Floquet multipliers."""
    margin = 0.83
    assert optimum.spectral_radius > margin
    result = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p,
                           dataclasses.replace(OPTIONS, max_spectral_radius=margin))
    assert result.status == "optimal", result.message
    assert result.spectral_radius <= margin + 1e-6  # from the re-solved orbit's saltation monodromy
    assert any(a["kind"] == ConstraintKind.STABILITY.name for a in result.active)
    assert result.tcot >= optimum.tcot
    # an inactive margin returns the free optimum
    loose = minimise_tcot(model, optimum.gait.orbit.as_guess(), optimum.p,
                          dataclasses.replace(OPTIONS, max_spectral_radius=0.95))
    assert loose.tcot == pytest.approx(optimum.tcot, rel=1e-6) and "within the stability margin" in loose.message


@pytest.mark.heavy
@pytest.mark.parametrize("payload", [100.0, 150.0])
def test_the_optimum_is_verified_by_the_protocol_from_standstill(model, payload):
    result = find_optimum(model, payload, OPTIONS)
    assert result.verified, result.message
    ver = result.verification
    assert ver.classification == "successful_running"
    assert ver.tcot_error <= 0.005
    assert ver.state_deviation <= 0.01
    assert result.as_dict()["cyclic_deviation"] == ver.cyclic_deviation > 0


def test_a_current_limit_of_half_an_ampere_is_infeasible_with_a_clear_status(tmp_path, capsys):
    limits = tmp_path / "limits.yaml"
    limits.write_text("max_continuous_current: 0.5\n")
    code = main(["min-tcot", "--payload", "100", "--parameters", str(limits), "--json"])
    out, err = capsys.readouterr()
    assert code == ExitCode.SOLVE_FAILED
    record = json.loads(out)
    assert record["status"] == "infeasible" and record["verified"] is False
    assert "cycle-mean current limit" in record["message"]
    assert "infeasible" in err and "Traceback" not in err
    assert record["ipopt"]["phase1"]["sigma"] > 1  # the current cannot come within twice the limit


def test_the_payload_sweep_resumes_from_its_log(tmp_path):
    log = tmp_path / "sweep.jsonl"
    first = payload_sweep(cargo_model(), [100.0], OPTIONS, Protocol(), log, progress=False)
    assert first.computed == 1 and first.records[0]["verified"]
    again = payload_sweep(cargo_model(), [100.0], OPTIONS, Protocol(), log, progress=False)
    assert again.computed == 0 and again.reused == 1
    assert again.records == first.records
    assert again.largest_payload() == 100.0


def test_the_paper_filter_is_refined_for_or_reported_as_asked(model, optimum):
    """``refine`` raises the hop bound until the 50-cycle protocol passes; ``report`` keeps the NLP's optimum at the
    asked bound (verified by the long run) and reports the filter's verdict beside it."""
    refined = find_optimum(model, 100.0, OPTIONS)
    reported = find_optimum(model, 100.0, dataclasses.replace(OPTIONS, protocol_filter="report"))
    assert refined.verified and reported.verified, (refined.message, reported.message)
    assert len(reported.refinements) == 1 and reported.as_dict()["min_hop_height"] == OPTIONS.min_hop_height
    assert reported.result.tcot == pytest.approx(optimum.tcot, rel=1e-6)
    assert not reported.verification.protocol_passes and "does not pass" in reported.message
    assert len(refined.refinements) > 1 and refined.verification.protocol_passes
    assert refined.as_dict()["min_hop_height"] > OPTIONS.min_hop_height and refined.result.tcot > reported.result.tcot
    with pytest.raises(ValueError, match="protocol_filter"):
        MinTcotOptions(protocol_filter="ignore")
