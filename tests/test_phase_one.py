"""Phase 1's stall rule: IPOPT is stopped where the least Σσ stops falling, and left alone while it falls."""

import casadi as ca
import numpy as np
import pytest

from cargo_opt.optimisation.phase_one import SIGMA_FLOOR, STALL_FRACTION, STALL_WINDOW, PhaseOneStop


def _run(stop: PhaseOneStop, values) -> list[int]:
    """The callback's answers to a sequence of objective values (x, g and multipliers empty)."""
    args = {name: ca.DM() for name in ca.nlpsol_out()}
    answers = []
    for value in values:
        args["f"] = ca.DM(float(value))
        answers.append(int(stop(*[args[name] for name in ca.nlpsol_out()])))
    return answers


def test_a_sum_that_keeps_falling_is_not_stopped():
    stop = PhaseOneStop(0, 0)
    assert not any(_run(stop, 0.5 * 0.9 ** np.arange(200)))
    assert not stop.stalled


@pytest.mark.parametrize("values", [
    0.3767 - 2.9e-5 * np.arange(100),  # a creeping Σσ: the margin row's phase 1 at (2050, 0.62), 150 kg
    np.full(100, -1.287e-8),  # Σσ at zero while the other rows creep
    np.r_[0.2 * 0.5 ** np.arange(10), np.full(90, 0.2 * 0.5 ** 9)],  # a fall, then none
], ids=["creeping", "at zero", "fall then none"])
def test_a_sum_that_stops_falling_is_stopped_after_the_window(values):
    stop = PhaseOneStop(0, 0)
    answers = _run(stop, values)
    first = answers.index(1)
    least = np.minimum.accumulate(values)
    before = least[first - STALL_WINDOW]
    assert before - least[first] <= STALL_FRACTION * max(abs(before), SIGMA_FLOOR)
    assert first >= STALL_WINDOW and not any(answers[:first]) and stop.stalled


def test_ipopt_ends_a_stalled_solve_at_the_window_and_a_converging_one_itself():
    x = ca.MX.sym("x", 2)
    rosenbrock = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
               "ipopt.hessian_approximation": "limited-memory", "error_on_fail": False}
    outcomes = {}
    for name, objective in (("flat", 1 + 1e-4 * rosenbrock), ("steep", rosenbrock)):
        stop = PhaseOneStop(2, 0)
        solver = ca.nlpsol(name, "ipopt", {"x": x, "f": objective}, {**options, "iteration_callback": stop})
        solver(x0=[-1.2, 1.0])
        outcomes[name] = (solver.stats()["return_status"], solver.stats()["iter_count"], stop.stalled)
    assert outcomes["flat"] == ("User_Requested_Stop", STALL_WINDOW, True)  # its Σ falls by < 1 % of itself
    status, iterations, stalled = outcomes["steep"]
    assert status == "Solve_Succeeded" and iterations > STALL_WINDOW and not stalled
