"""Robustness of a gait: the stride map's exact ground derivative, the gait sensitivity norm against simulated
steps, the continuation's stop, the robustness records of the two 100 kg gaits (every edge confirmed by a run
just inside that survives and one just outside that fails, the limiting condition named), the mean
first-passage time of the Markov chain against Monte Carlo, and the command line's bad input."""

import json

import numpy as np
import pytest

from cargo_opt.cli import main
from cargo_opt.hybrid.continuation import ContinuationOptions, continue_orbit
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.models.cargo.robustness.first_passage import Hops, RoughGround, rough_ground
from cargo_opt.models.cargo.robustness.record import robustness_record
from cargo_opt.models.cargo.robustness.runs import gait_run, gait_start
from cargo_opt.models.cargo.robustness.sensitivity_norm import gait_sensitivity_norm
from cargo_opt.models.cargo.robustness.stride_map import stride_map
from cargo_opt.models.cargo.robustness.verdicts import run_verdicts

RANGE_KEYS = ("friction_range", "payload_range", "slope_range")
DISTURBANCE_KEYS = ("max_step_down", "max_step_up", "max_push_forward", "max_push_backward")


@pytest.fixture(scope="module")
def stride(cargo, reference_gait):
    return stride_map(cargo, reference_gait.orbit)


def test_the_ground_derivative_of_the_stride_map_is_the_height_shift_identity(stride):
    """The dynamics see y_C and h only through the gap, so ∂P/∂h = (I − M) e_y: the saltation-eliminated derivative
    by h (touchdown guard and reset both depend on it) must satisfy it."""
    identity = (np.eye(8) - stride.monodromy)[:, 1]
    np.testing.assert_allclose(stride.ground, identity, atol=1e-8 * np.abs(identity).max())
    assert stride.orbit.sequence.modes[0] == "flight" and stride.orbit.sequence.transitions[0].kind == "touchdown"


def test_the_gait_sensitivity_norm_agrees_with_simulated_small_steps(cargo, stride):
    record = gait_sensitivity_norm(cargo, stride)
    for indicator, difference in record["simulated"]["relative_difference"].items():
        assert difference < 0.05, (indicator, record)
    assert record["norms"]["step_time"] > 0 and record["norms"]["step_length"] > 0
    assert stride.spectral_radius ** record["cycles"] <= 1e-6


def test_a_continuation_stops_where_until_says(cargo, reference_gait):
    seen = []

    def until(point):
        seen.append(point.parameter)
        return "enough" if len(seen) == 3 else None

    branch = continue_orbit(cargo.system, reference_gait.orbit, "payload_mass", 150.0,
                            ContinuationOptions(max_points=20), until=until)
    assert branch.status == "stopped" and branch.message == "enough"
    assert len(branch.points) == 3 and list(branch.parameters) == seen


def test_a_run_started_on_the_gait_stays_on_it(cargo, reference_gait):
    """The robustness runs begin on the orbit, at the start of a torque cycle: no start-up transient."""
    protocol = Protocol(cycles=10, analysed=10)
    result = gait_run(cargo, reference_gait.p, protocol, gait_start(cargo, reference_gait.orbit))
    verdicts = run_verdicts(cargo, result, protocol, 0)
    assert verdicts["success"].survives and verdicts["hopping"].survives
    speeds = [c.speed for c in result.cycles]
    assert np.ptp(speeds) < 1e-6 * np.mean(speeds)
    assert result.summary["tcot"] == pytest.approx(reference_gait.metrics["tcot"], rel=1e-5)


def check_record(record: dict) -> None:
    """Every key of the issue, both verdicts, the limiting condition named, every edge confirmed by its runs."""
    for key in RANGE_KEYS:
        measure = record[key]
        assert set(measure) >= {"success", "hopping", "limiting_condition", "confirmation"}
        lo, hi = measure["hopping"]
        assert lo <= measure["success"][0] <= measure["nominal"] <= measure["success"][1] <= hi, (key, measure)
        for verdict in ("success", "hopping"):
            for end in ("lo", "hi"):
                assert measure["limiting_condition"][verdict][end]["condition"], (key, verdict, end)
                confirmation = measure["confirmation"][verdict][end]
                assert confirmation["confirmed"], (key, verdict, end, confirmation)
                assert confirmation["inside"]["survives"]
                if confirmation["outside"] is not None:
                    assert not confirmation["outside"]["survives"]
    for key in DISTURBANCE_KEYS:
        measure = record[key]
        assert 0 < measure["success"] <= measure["hopping"], (key, measure)
        for verdict in ("success", "hopping"):
            assert measure["limiting_condition"][verdict]["condition"], (key, verdict)
            confirmation = measure["confirmation"][verdict]
            assert confirmation["confirmed"], (key, verdict, confirmation)
            outside = confirmation["outside"]
            if outside is not None:
                assert outside["size"] > confirmation["inside"]["size"]
                assert (outside["size"] - confirmation["inside"]["size"]) <= 0.011 * outside["size"]


@pytest.mark.heavy
def test_the_robustness_record_of_the_30_Nm_gait(cargo, reference_gait):
    record = robustness_record(cargo, reference_gait, "A = 30 N m, f = 2.6 Hz")
    check_record(record)
    assert record["max_step_up"]["limiting_condition"]["hopping"]["condition"] == "clearance"
    assert record["max_step_up"]["hopping"] < record["disturbance_runs"]["clearance_at_moment"]


@pytest.mark.heavy
def test_the_robustness_record_of_the_minimum_tcot_gait_at_100_kg(capsys):
    """Through the command line: the minimum-TCOT gait found, its record as JSON, nothing on stderr."""
    code = main(["robustness", "--payload", "100", "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    record = json.loads(out)
    check_record(record)
    assert record["gait"]["source"] == "the minimum-TCOT gait at 100 kg"
    # on the 2 mm hop bound: the paper's conditions break long before the robot stops hopping
    assert record["payload_range"]["limiting_condition"]["success"]["hi"]["condition"] == "hop height"
    assert record["max_step_down"]["success"] < 0.1 * record["max_step_down"]["hopping"]


def test_hops_simulated_as_one_batch_end_as_each_hop_alone(cargo, reference_gait):
    """The chain and Monte Carlo hop in batches: a batch's ends and failures are each hop's alone, bit for bit."""
    hops = Hops(cargo, reference_gait.orbit, RoughGround("height", 0.004))
    rng = np.random.default_rng(3)
    starts = [(hops.start, "roll")]
    for _ in range(5):  # states of a hop sequence, off the gait
        end, failure = hops.hops([starts[-1]], [hops.draw(rng)])[0]
        starts.append(end if failure is None else (hops.start, "roll"))
    draws = [0.004 * k for k in (-3, -1, 0, 1, 2, 40)]  # the last a trip
    batched = hops.hops(starts, draws)
    assert batched[-1] == (None, "trip") and sum(failure is None for _, failure in batched) >= 4
    for start, draw, (end, failure) in zip(starts, draws, batched):
        alone, why = hops.hops([start], [draw])[0]
        assert failure == why
        if failure is None:
            assert np.array_equal(end[0], alone[0]) and end[1] == alone[1]


@pytest.mark.heavy
@pytest.mark.parametrize("sigma", [0.0035, 0.004, 0.0045])
def test_the_chains_mean_first_passage_time_lies_in_the_monte_carlo_interval(cargo, reference_gait, sigma):
    record = rough_ground(cargo, reference_gait.orbit, RoughGround("height", sigma), runs=200)
    chain, check = record["chain"], record["monte_carlo"]
    assert chain["status"] == "solved" and check["censored"] == 0
    assert check["ci95"][0] <= chain["mfpt"] <= check["ci95"][1], record
    assert 5 < chain["mfpt"] < 200  # a σ where failures are neither certain nor out of the runs' reach


@pytest.mark.parametrize("argv, message", [
    (["--payload", "100", "--amplitude", "30"], "--amplitude and --frequency go together"),
    (["--payload", "100", "--rough-ground", "gravel=0.01"], "argument --rough-ground: expected KIND=SIGMA"),
    (["--payload", "100", "--rough-ground", "height=-0.01"], "argument --rough-ground: expected KIND=SIGMA"),
    (["--payload", "-5"], "argument --payload"),
])
def test_robustness_refuses_bad_input_in_one_line(capsys, argv, message):
    try:
        code = main(["robustness", *argv])
    except SystemExit as exit:  # argparse's refusal
        code = exit.code
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
