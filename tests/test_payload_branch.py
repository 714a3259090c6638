"""The optimum followed in the payload: one NLP re-solved at each payload, against fresh solves; the margin's onset."""

import math

import pytest

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.optimisation.design_capacity import Capacity, capacity_search
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions, minimise_tcot
from cargo_opt.optimisation.payload_branch import PayloadBranch

OPTIONS = MinTcotOptions(protocol_filter="report")


@pytest.fixture(scope="module")
def start():
    """The 100 kg optimum at Table I (the gait finder's)."""
    model = cargo_model()
    optimum = find_optimum(model, 100.0, OPTIONS, Protocol())
    assert optimum.good
    return model, optimum.result


def test_the_branch_re_solves_one_nlp_and_agrees_with_fresh_solves(start):
    """110 and 120 kg on the branch from 100 kg: the same NLP object each time (payload a parameter), the secant
    predictor at the second step, and the optima those of a fresh NLP at each payload to the solver's tolerance."""
    model, result = start
    branch = PayloadBranch(model, OPTIONS, Protocol())
    first = branch.start(100.0, result.gait.orbit.as_guess(), result.actuation)
    assert first.good and math.isclose(first.result.tcot, result.tcot, rel_tol=1e-7)
    on_branch = [branch.solve(m) for m in (110.0, 120.0)]
    assert all(o.good for o in on_branch)
    assert on_branch[0].result.problem is first.result.problem is on_branch[1].result.problem
    assert on_branch[1].start["predictor"] == "secant" and on_branch[0].start["predictor"] == "last optimum"
    for optimum in on_branch:
        m = optimum.payload_mass
        assert optimum.result.p[model.parameter_names.index("payload_mass")] == m
        previous = on_branch[0].result if m == 120.0 else first.result
        fresh = minimise_tcot(model, previous.gait.orbit.as_guess(),
                              model.parameter_vector(payload_mass=m, **previous.actuation), OPTIONS)
        assert fresh.success and math.isclose(optimum.result.tcot, fresh.tcot, rel_tol=1e-7)
        for name, value in fresh.actuation.items():
            assert math.isclose(optimum.result.actuation[name], value, rel_tol=1e-5)


def test_the_stability_margins_onset_is_located_between_two_payloads(start):
    """With rho_max just above the 100 kg optimum's rho, the margin row switches on by 110 kg: the event's payload
    lies between the two, where the free optimum's rho is rho_max (to the secant's error)."""
    model, result = start
    limit = result.spectral_radius + 0.004
    options = MinTcotOptions(protocol_filter="report", max_spectral_radius=limit)
    branch = PayloadBranch(model, options, Protocol())
    assert branch.start(100.0, result.gait.orbit.as_guess(), result.actuation).good
    after = branch.solve(110.0)
    assert after.result.success and after.result.ipopt["margin_row"]
    assert math.isclose(after.result.spectral_radius, limit, abs_tol=1e-6)
    (event,) = branch.events
    assert event["between"] == [100.0, 110.0] and 100.0 < event["payload_mass"] < 110.0 and event["multiplier"] > 0
    free = minimise_tcot(model, result.gait.orbit.as_guess(),
                         model.parameter_vector(payload_mass=event["payload_mass"], **result.actuation),
                         MinTcotOptions(protocol_filter="report"))
    assert free.success and abs(free.spectral_radius - limit) < 1e-3


def test_the_finder_confirms_the_first_failed_payload_and_a_good_gait_there_continues_the_search():
    """One branch ends above 137 kg; the finder finds another at 138 kg that holds up to 150 kg: the search goes on
    from it towards the first branch's failures above (each confirmed again), and ends at 150 kg."""
    def record(payload, good, other=False):
        return {"payload_mass": payload, "status": "verified" if good else "unverified", "verified": good,
                "within_margin": good, "stable": good, "optimal": True, "spectral_radius": 0.9, "tcot": 0.1,
                "active_constraints": [], "branch": "other" if other else "first"}

    def solve(payload, last):
        other = last["branch"] == "other"
        return record(payload, payload <= (150.0 if other else 137.0), other)

    confirmed = []

    def confirm(payload, last):  # every start: the other branch from 138 kg on, carried from its optima
        confirmed.append(payload)
        return record(payload, payload <= 150.0 and (payload == 138.0 or last["branch"] == "other"), True)

    found = capacity_search(Capacity(cap=300.0, step=25.0, resolution=1.0), record(100.0, True), solve, confirm)
    assert found["capacity"] == 150.0 and found["limited_by"]["payload_mass"] == 151.0
    assert confirmed[0] == 138.0 and confirmed[-1] == 151.0 and 150.0 in confirmed
    assert len(found["trials"]) < 30


@pytest.mark.heavy
def test_a_branch_started_where_the_margin_binds_skips_the_free_nlp_and_finds_the_same_optimum(start):
    """From an optimum that needed the margin row (rho_max below the free optimum's rho), the branch's first solve
    with ``margin_binds`` goes straight to the NLP with the row: the same optimum as the solve that tries the NLP
    without the row first (which ends outside the margin), without that NLP."""
    model, result = start
    options = MinTcotOptions(protocol_filter="report", max_spectral_radius=result.spectral_radius - 0.01)
    guess, p0 = result.gait.orbit.as_guess(), model.parameter_vector(payload_mass=100.0, **result.actuation)
    needed = minimise_tcot(model, guess, p0, options)
    assert needed.success and needed.ipopt["margin_row"] and "free_spectral_radius" in needed.ipopt
    starts = {}
    for binds in (False, True):
        branch = PayloadBranch(model, options, Protocol())
        starts[binds] = branch.start(100.0, needed.gait.orbit.as_guess(), needed.actuation, margin_binds=binds)
        assert starts[binds].good and starts[binds].result.ipopt["margin_row"]
    assert "free_spectral_radius" in starts[False].result.ipopt
    assert "free_spectral_radius" not in starts[True].result.ipopt
    assert math.isclose(starts[True].result.tcot, starts[False].result.tcot, rel_tol=1e-12)
    assert math.isclose(starts[True].result.spectral_radius, options.max_spectral_radius, abs_tol=1e-6)
